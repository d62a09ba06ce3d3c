//! Every bad config is an error naming the key and the reason.

use vl_gym::{Scenario, ScenarioConfig};

const GOOD: &str = include_str!("../configs/scenarios/gallery_2link.toml");

fn error_of(text: &str) -> vl_gym::ConfigError {
    match ScenarioConfig::from_toml(text).and_then(Scenario::new) {
        Ok(_) => panic!("config should be rejected:\n{text}"),
        Err(e) => e,
    }
}

fn check(text: &str, key: &str, reason_part: &str) {
    let e = error_of(text);
    assert_eq!(e.key, key, "wrong key in: {e}");
    assert!(e.to_string().contains(reason_part), "'{e}' does not say '{reason_part}'");
}

#[test]
fn good_config_is_accepted() {
    Scenario::new(ScenarioConfig::from_toml(GOOD).unwrap()).unwrap();
}

#[test]
fn unknown_key() {
    check(&GOOD.replace("dt = 0.01", "dt = 0.01\nspeed = 3"), "speed", "unknown field `speed`");
    check(&GOOD.replace("kind = \"paper\"", "kind = \"paper\"\ncolour = 1"), "gallery", "unknown field `colour`");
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
    use vl_gym::task::config::EnvConfig;
    let env = |json: &str| EnvConfig::from_json(json).and_then(|c| c.validate()).unwrap_err();
    let e = env(r#"{"agents": {"radius_m": 1e300}}"#);
    assert_eq!((e.key.as_str(), e.to_string().contains("at most 1 m")), ("agents.radius_m", true), "{e}");
    let e = env(r#"{"frame_skip": 1000000000}"#);
    assert_eq!((e.key.as_str(), e.to_string().contains("1..=1000")), ("frame_skip", true), "{e}");
    assert!(EnvConfig::from_json(r#"{"frame_skip": 1000}"#).unwrap().validate().is_ok());
}
