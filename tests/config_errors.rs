//! Every bad config is an error naming the key and the reason.

use vl_gym::scenario::{Scenario, ScenarioConfig};

const GOOD: &str = include_str!("../configs/scenarios/gallery_2link.toml");

fn error_of(text: &str) -> vl_gym::error::ConfigError {
    match ScenarioConfig::from_toml(text).and_then(Scenario::new) {
        Ok(_) => panic!("config should be rejected:\n{text}"),
        Err(e) => e,
    }
}

/// `e` names `key` and says `reason_part`.
fn assert_names(e: &vl_gym::error::ConfigError, key: &str, reason_part: &str) {
    assert_eq!(e.key, key, "wrong key in: {e}");
    assert!(e.to_string().contains(reason_part), "'{e}' does not say '{reason_part}'");
}

fn check(text: &str, key: &str, reason_part: &str) {
    assert_names(&error_of(text), key, reason_part);
}

#[test]
fn good_config_is_accepted() {
    Scenario::new(ScenarioConfig::from_toml(GOOD).unwrap()).unwrap();
}

#[test]
fn unknown_key() {
    check(&GOOD.replace("dt = 0.01", "dt = 0.01\nspeed = 3"), "speed", "unknown field `speed`");
}

#[test]
fn link_of_one_agent() {
    let t = GOOD.replace("{ agents = [4, 5, 6, 7, 8], spacing_m = 0.1 }", "{ agents = [4], spacing_m = 0.1 }");
    check(&t, "linkage.links[1].agents", "at least 2 agents");
}

#[test]
fn links_not_sharing_their_joint() {
    let t =
        GOOD.replace("{ agents = [4, 5, 6, 7, 8], spacing_m = 0.1 }", "{ agents = [5, 6, 7, 8, 4], spacing_m = 0.1 }");
    check(&t, "linkage.links[1].agents", "joint agent");
    let t = GOOD.replace("[4, 5, 6, 7, 8]", "[4, 2, 6, 7, 8]");
    check(&t, "linkage.links[1].agents", "already belongs to link 0");
}

#[test]
fn non_positive_dt() {
    check(&GOOD.replace("dt = 0.01", "dt = 0.0"), "dt", "> 0");
    check(&GOOD.replace("dt = 0.01", "dt = -1.0"), "dt", "> 0");
}

#[test]
fn agent_index_out_of_range() {
    check(&GOOD.replace("[4, 5, 6, 7, 8]", "[4, 5, 6, 7, 9]"), "linkage.links[1].agents", "out of range");
}

#[test]
fn other_bad_values() {
    check(
        &GOOD.replace("spacing_m = 0.1 },\n  { agents = [4", "spacing_m = 0.0 },\n  { agents = [4"),
        "linkage.links[0].spacing_m",
        "> 0",
    );
    check(&GOOD.replace("n_agents = 9", "n_agents = 10"), "linkage.links", "agent 9 belongs to no link");
    check(&GOOD.replace("[20.0, 60.0]", "[20.0, 400.0]"), "schedule.theta_keyframes[0][3]", "(0, 360]");
    check(&GOOD.replace("dt = 0.01", "dt = \"fast\""), "dt", "invalid type");
    assert!(error_of("not = [toml").to_string().contains("invalid TOML"));
}

#[test]
fn physical_bounds_name_the_key_and_the_limit() {
    // Values that used to be accepted and then panicked or ran for minutes in the env.
    check(
        &GOOD.replace("spacing_m = 0.1 },\n  { agents = [4", "spacing_m = 1e300 },\n  { agents = [4"),
        "linkage.links[0].spacing_m",
        "at most 10 m",
    );
    check_env(r#"{"agents": {"radius_m": 1e300}}"#, "agents.radius_m", "at most 1 m");
    check_env(r#"{"frame_skip": 1000000000}"#, "frame_skip", "1..=1000");
    env_ok(r#"{"frame_skip": 1000}"#);
}

/// The env's config error for `json` (validated and its course built, as at construction).
fn env_error(json: &str) -> vl_gym::error::ConfigError {
    use vl_gym::task::{config::EnvConfig, env::Task};
    match EnvConfig::from_json(json).and_then(Task::new) {
        Ok(_) => panic!("env config should be rejected: {json}"),
        Err(e) => e,
    }
}

fn check_env(json: &str, key: &str, reason_part: &str) {
    assert_names(&env_error(json), key, reason_part);
}

#[test]
fn every_env_number_has_a_physical_bound() {
    // Each was accepted and made rewards -inf, hung, or allocated without bound.
    check_env(r#"{"limits": {"max_lateral_mps": 1e300}}"#, "limits.max_lateral_mps", "at most 10 m/s");
    check_env(r#"{"limits": {"max_heading_rate_deg": 1e300}}"#, "limits.max_heading_rate_deg", "at most 3600");
    check_env(r#"{"disturbances": {"velocity_noise_mps": 1e300}}"#, "disturbances.velocity_noise_mps", "at most 1 m/s");
    check_env(r#"{"start_noise_m": 1e300}"#, "start_noise_m", "at most 1 m");
    check_env(r#"{"dt": 5.0}"#, "dt", "at most 1 s");
    check_env(r#"{"reward": {"progress": 1e300}}"#, "reward.progress", "within ±1e6");
    check_env(r#"{"sensing": {"max_range_m": 1e300}}"#, "sensing.max_range_m", "at most 100 m");
    let many: Vec<String> = (0..65).map(|i| format!("{}", i as f64 * 0.01)).collect();
    check_env(&format!(r#"{{"sensing": {{"stations_m": [{}]}}}}"#, many.join(",")), "sensing.stations_m", "at most 64");
    // A radius the gallery's clearance queries cannot read is blamed on the radius, not the margin.
    check_env(r#"{"agents": {"radius_m": 0.2}}"#, "agents.radius_m", "below 0.2 m");
    // Agents closer than two radii at the start would collide at every first step.
    check_env(r#"{"agents": {"radius_m": 0.06}}"#, "agents.radius_m", "closer than two radii");
}

#[test]
fn a_refusal_of_two_keys_names_both() {
    // The radius leaves clearances read up to 0.01 m, below the default margin: the radius is
    // blamed, and the margin named beside it.
    let e = env_error(r#"{"agents": {"radius_m": 0.19}}"#);
    assert_names(&e, "agents.radius_m", "reward.clearance_margin_m = 0.03 m must not exceed 0.010 m");
    // The margin alone past what the default radius leaves is blamed on the margin, the radius named.
    let e = env_error(r#"{"reward": {"clearance_margin_m": 0.3}}"#);
    assert_names(&e, "reward.clearance_margin_m", "what agents.radius_m = 0.03 m leaves");
}

/// A chain of `n` agents in `k` links (as even as whole agents allow), 0.1 m apart, as JSON.
fn chain(n: usize, k: usize) -> String {
    let bounds: Vec<usize> = (0..=k).map(|j| j * (n - 1) / k).collect();
    let links: Vec<String> = (0..k)
        .map(|j| {
            let agents: Vec<String> = (bounds[j]..=bounds[j + 1]).map(|a| a.to_string()).collect();
            format!(r#"{{"agents": [{}], "spacing_m": 0.1}}"#, agents.join(","))
        })
        .collect();
    format!(r#"{{"n_agents": {n}, "links": [{}]}}"#, links.join(","))
}

#[test]
fn a_formation_too_large_for_the_world_is_refused_by_key() {
    // Each built, then panicked in the generator at the first reset: a wall 10 km out or more.
    for (n, k) in [(100_001, 1), (1_000_000, 2)] {
        for gallery in [r#""random""#, r#"{"kind": "pool", "size": 4}"#] {
            let json = format!(r#"{{"linkage": {}, "gallery": {gallery}}}"#, chain(n, k));
            let json = json.replace(r#""random""#, r#"{"kind": "random"}"#);
            check_env(&json, "linkage", "too wide for the world");
        }
    }
    // A large formation that fits still gets its galleries.
    use vl_gym::task::{config::EnvConfig, env::Task};
    Task::new(EnvConfig::from_json(&format!(r#"{{"linkage": {}}}"#, chain(2_001, 2))).unwrap()).unwrap();
}

/// An explicit course with these walls (a 1.2 m corridor along x by default).
fn walls(walls: &str, extra: &str) -> String {
    format!(r#"{{"gallery": {{"kind": "walls", "walls": {walls}, "centerline": [[0, 0], [5, 0]]{extra}}}}}"#)
}

const CORRIDOR: &str =
    r#"[{"points": [[0, 0.6], [5, 0.6]], "solid": "left"}, {"points": [[0, -0.6], [5, -0.6]], "solid": "right"}]"#;

#[test]
fn explicit_courses_that_make_no_sense_are_refused() {
    env_ok(&walls(CORRIDOR, ""));
    // The geometry is bounded (the process used to abort allocating a 20 GB grid).
    check_env(
        r#"{"gallery": {"kind": "walls", "walls": [], "centerline": [[-1, 0], [1e12, 0]]}}"#,
        "gallery.centerline",
        "within ±10000 m",
    );
    check_env(&walls(r#"[{"points": [[-1e30, 1], [1e30, 1]], "solid": "left"}]"#, ""), "gallery.walls[0]", "±10000 m");
    check_env(&walls(CORRIDOR, r#", "exit_s": 50"#), "gallery.exit_s", "centre-line length");
    check_env(
        &walls(r#"[{"points": [[0, 0.6], [5, 0.6], [5, 1.6], [2, -0.5]], "solid": "left"}]"#, ""),
        "gallery.walls[0]",
        "crosses itself",
    );
    // A wall through the start, and the solid sides swapped: the formation does not fit.
    check_env(
        &walls(r#"[{"points": [[0.5, -1], [0.5, 1]], "solid": "left"}]"#, ""),
        "gallery",
        "does not fit at the start",
    );
    let swapped = CORRIDOR.replace("left", "tmp").replace("right", "left").replace("tmp", "right");
    check_env(&walls(&swapped, ""), "gallery", "solid side reversed");
    // Walls that cross each other are refused (walls of contradictory solid sides crossing
    // once made the start check and the collision query disagree).
    let crossing = r#"{"gallery": {"kind": "walls", "start_s": 0.0,
        "centerline": [[0, 0], [0.8988, 0.4384], [1.7976, 0.8767], [5.3928, 2.6302]],
        "walls": [{"points": [[-1.3151, 2.6964], [-0.4163, 3.1348], [0.4825, 3.5731], [4.0777, 5.3266]], "solid": "left"},
                  {"points": [[0.4384, -0.8988], [1.3372, -0.4604], [2.236, -0.0221], [5.8311, 1.7314]], "solid": "right"},
                  {"points": [[3.8585, 5.776], [0.6576, -1.3482]], "solid": "right"}]}}"#;
    check_env(crossing, "gallery.walls[2]", "crosses gallery.walls[1]");
    // A wall ending in the open inside the course: its solid side would run on along its end
    // segment, across the way, with nothing drawn there. Closed into an outline it is accepted.
    let upper_lower = CORRIDOR.trim_end_matches(']');
    let baffle = format!(r#"{upper_lower}, {{"points": [[2, 0.6], [2, 0.1]], "solid": "left"}}]"#);
    check_env(&walls(&baffle, ""), "gallery.walls[2]", "last point (2.000, 0.100) ends the wall in the open at s = 2");
    let closed =
        format!(r#"{upper_lower}, {{"points": [[2, 0.4], [2.2, 0.4], [2.1, 0.1], [2, 0.4]], "solid": "right"}}]"#);
    env_ok(&walls(&closed, ""));
    let late =
        r#"[{"points": [[1, 0.6], [5, 0.6]], "solid": "left"}, {"points": [[0, -0.6], [5, -0.6]], "solid": "right"}]"#;
    check_env(&walls(late, ""), "gallery.walls[0]", "first point (1.000, 0.600)");
    // Family weights each finite but summing to infinity panicked in the generator at reset.
    check_env(
        r#"{"gallery": {"kind": "random", "families": {"necks": 1e308, "funnel": 1e308}}}"#,
        "gallery.families.necks",
        "at most 1000000",
    );
}

/// `json` is a valid env config (validated and its course built).
fn env_ok(json: &str) {
    use vl_gym::task::{config::EnvConfig, env::Task};
    EnvConfig::from_json(json).and_then(Task::new).unwrap();
}

#[test]
fn a_scenario_records_a_bounded_number_of_agent_steps() {
    // 10^6 agents for 100 s used to allocate ~32 GB for the trajectory; 5000 agents for 20 s
    // (2000 steps) record 10^7 agent-steps, 10^5 s would record 5·10^10.
    let (a, b): (Vec<String>, Vec<String>) =
        ((0..2500).map(|i| i.to_string()).collect(), (2499..5000).map(|i| i.to_string()).collect());
    let many = GOOD
        .replace("n_agents = 9", "n_agents = 5000")
        .replace("[0, 1, 2, 3, 4]", &format!("[{}]", a.join(", ")))
        .replace("[4, 5, 6, 7, 8]", &format!("[{}]", b.join(", ")))
        .replace("spacing_m = 0.1", "spacing_m = 0.001")
        .replace("kind = \"paper\"", "kind = \"none\"");
    Scenario::new(ScenarioConfig::from_toml(&many).unwrap()).unwrap();
    check(
        &many.replace("dt = 0.01", "dt = 1.0").replace("duration_s = 20.0", "duration_s = 1e5"),
        "duration_s",
        "agent-steps",
    );
}

#[test]
fn errors_inside_a_kind_tagged_table_name_the_field() {
    use vl_gym::task::config::EnvConfig;
    let key_of = |json: &str| EnvConfig::from_json(json).unwrap_err().key;
    assert_eq!(key_of(r#"{"gallery": {"kind": "random", "max_necks": "many"}}"#), "gallery.max_necks");
    assert_eq!(
        key_of(r#"{"gallery": {"kind": "pool", "size": 2, "random": {"difficulty": "hard"}}}"#),
        "gallery.random.difficulty"
    );
    assert_eq!(key_of(r#"{"gallery": {"kind": "pool", "size": -2}}"#), "gallery.size");
    assert_eq!(
        key_of(
            r#"{"gallery": {"kind": "walls", "walls": [{"points": [[0, 0], [1, "y"]], "solid": "left"}], "centerline": []}}"#
        ),
        "gallery.walls[0].points[1][1]"
    );
    assert_eq!(key_of(r#"{"gallery": {"kind": 3}}"#), "gallery.kind");
    assert_eq!(key_of(r#"{"gallery": {"difficulty": 0.5}}"#), "gallery");
    assert_eq!(key_of(r#"{"gallery": {"kind": "maze"}}"#), "gallery.kind");
    check(
        &GOOD.replace("kind = \"paper\"", "kind = \"paper\"\ncolour = 1"),
        "gallery.colour",
        "unknown field `colour`",
    );
}

#[test]
fn a_policy_scenario_leaves_the_course_and_the_start_to_the_env() {
    let learned = include_str!("../configs/scenarios/gallery_learned.toml");
    let sc = Scenario::new(ScenarioConfig::from_toml(learned).unwrap()).unwrap();
    assert_eq!(sc.policy_model(), Some("pretrained"));
    check(&learned.replace("model = \"pretrained\"", "model = \"\""), "schedule.model", "vl-gym export");
    check(&learned.replace("kind = \"paper\"", "kind = \"none\""), "gallery", "centre line");
    check(&learned.replace("kind = \"formation\"", "kind = \"random\""), "start", "where its env does");
    check(&learned.replace("model = \"pretrained\"", "model = 3"), "schedule.model", "invalid type");
    // A schedule scenario has no policy; a policy gives no reference of time to a schedule.
    assert_eq!(Scenario::new(ScenarioConfig::from_toml(GOOD).unwrap()).unwrap().policy_model(), None);
    let policy = vl_gym::sim::schedules::ScheduleConfig::Policy { model: "p.onnx".into() };
    assert_eq!(vl_gym::sim::schedules::Schedule::new(&policy, 1).unwrap_err().key, "schedule.kind");
}
