//! Recorded behaviour: hashes of the exact bits of observations, rewards, flags, infos and
//! agent positions over seeded episodes and scenario runs, checked against
//! `tests/fixtures/bit_identity.json` (recorded before the re-layout by layer). A refactor
//! that changes any bit fails here. `VL_GYM_RECORD=1 cargo test --test bit_identity`
//! rewrites the file (only for an intended change of behaviour; say so in the commit).

use rand::{RngExt, SeedableRng, rngs::StdRng};
use std::collections::BTreeMap;
use vl_gym::scenario::{BUILTIN_SCENARIOS, Scenario, ScenarioConfig};
use vl_gym::task::config::EnvConfig;
use vl_gym::task::env::GalleryEnv;
use vl_gym::task::vec_env::{AutoresetMode, Outputs, VecEnv};
use vl_gym::world::config::CourseConfig;

/// FNV-1a over the bit patterns of everything fed to it.
struct Hash(u64);

impl Hash {
    fn new() -> Self {
        Self(0xcbf2_9ce4_8422_2325)
    }
    fn bytes(&mut self, b: &[u8]) {
        for &x in b {
            self.0 = (self.0 ^ x as u64).wrapping_mul(0x0100_0000_01b3);
        }
    }
    fn f32s(&mut self, v: &[f32]) {
        v.iter().for_each(|x| self.bytes(&x.to_bits().to_le_bytes()));
    }
    fn f64s(&mut self, v: &[f64]) {
        v.iter().for_each(|x| self.bytes(&x.to_bits().to_le_bytes()));
    }
    fn bools(&mut self, v: &[bool]) {
        v.iter().for_each(|&x| self.bytes(&[x as u8]));
    }
    fn hex(&self) -> String {
        format!("{:016x}", self.0)
    }
}

fn config(json: &str) -> EnvConfig {
    EnvConfig::from_json(json).unwrap()
}

fn actions(rng: &mut StdRng, n: usize) -> Vec<f32> {
    // Some entries outside [-1, 1], to cover the clipping.
    (0..n).map(|_| rng.random_range(-1.2f32..1.2)).collect()
}

/// Episodes of one env: seeded resets, random actions, until each ends (or 150 steps).
fn single_env(cfg: EnvConfig, seeds: &[u64], course: Option<&CourseConfig>) -> String {
    let mut env = GalleryEnv::new(cfg, Some(7)).unwrap();
    let (od, ad) = (env.observation_dim(), env.action_dim());
    let mut obs = vec![0.0f32; od];
    let mut info = vec![0.0f64; vl_gym::task::env::INFO_KEYS.len()];
    let mut h = Hash::new();
    let mut rng = StdRng::seed_from_u64(99);
    for &s in seeds {
        let source = course.map(|c| env.task().course_source(c).unwrap());
        env.reset(Some(s), source.as_ref(), &mut obs, &mut info);
        h.f32s(&obs);
        h.f64s(&info);
        for _ in 0..150 {
            let a = actions(&mut rng, ad);
            let out = env.step(&a, &mut obs, &mut info).unwrap();
            h.f32s(&obs);
            h.f64s(&info);
            h.f64s(&[out.reward]);
            h.bools(&[out.terminated, out.truncated]);
            for p in env.positions() {
                h.f64s(&[p.x, p.y]);
            }
            if out.terminated || out.truncated {
                break;
            }
        }
    }
    h.hex()
}

/// A batch in one autoreset mode, with a masked reset halfway (DISABLED resets what ended).
fn batch(cfg: &EnvConfig, b: usize, threads: usize, mode: AutoresetMode, steps: usize) -> String {
    let mut v = VecEnv::new(cfg, b, threads, mode).unwrap();
    let (od, ad, id) = (v.observation_dim(), v.action_dim(), v.info_dim());
    let mut out = Outputs::new(&v);
    let seeds: Vec<Option<u64>> = (0..b as u64).map(|i| Some(100 + i)).collect();
    v.reset(&seeds, None, None, &mut out.obs, &mut out.info).unwrap();
    let mut h = Hash::new();
    h.f32s(&out.obs);
    h.f64s(&out.info);
    let mut rng = StdRng::seed_from_u64(5);
    for t in 0..steps {
        if mode == AutoresetMode::Disabled || t == steps / 2 {
            let mask: Vec<bool> = (0..b).map(|i| v.needs_reset(i) || (t == steps / 2 && i % 3 == 0)).collect();
            if mask.iter().any(|&m| m) {
                let s: Vec<Option<u64>> = (0..b as u64).map(|i| Some(1000 + t as u64 * 31 + i)).collect();
                v.reset(&s, Some(&mask), None, &mut out.obs, &mut out.info).unwrap();
            }
        }
        let a = actions(&mut rng, b * ad);
        v.step(&a, out.buffers()).unwrap();
        h.f32s(&out.obs);
        h.f64s(&out.info);
        h.f64s(&out.rewards);
        h.bools(&out.terminated);
        h.bools(&out.truncated);
        h.bools(&out.has_final);
        for i in (0..b).filter(|&i| out.has_final[i]) {
            h.f32s(&out.final_obs[i * od..(i + 1) * od]);
            h.f64s(&out.final_info[i * id..(i + 1) * id]);
        }
    }
    h.hex()
}

fn scenario(text: &str) -> String {
    let tr = Scenario::new(ScenarioConfig::from_toml(text).unwrap()).unwrap().run();
    let mut h = Hash::new();
    for v in [&tr.positions, &tr.placeholders, &tr.pose_fitted, &tr.pose_commanded, &tr.theta_real, &tr.clearance] {
        h.f64s(v);
    }
    h.bytes(serde_json::to_string(&tr.metrics).unwrap().as_bytes());
    h.hex()
}

fn record() -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    let seeds = [0, 1, 2, 3, 4, 5, 6, 7];
    m.insert("random_default".into(), single_env(EnvConfig::default(), &seeds, None));
    for d in ["0.0", "1.0"] {
        let cfg = config(&format!(r#"{{"gallery": {{"kind": "random", "difficulty": {d}}}, "start_noise_m": 0.02}}"#));
        m.insert(format!("random_d{d}_noise"), single_env(cfg, &seeds, None));
    }
    let paper = config(r#"{"gallery": {"kind": "paper"}, "terminate_on_collision": false}"#);
    m.insert("paper_no_termination".into(), single_env(paper, &[0, 1], None));
    let three = config(
        r#"{"linkage": {"n_agents": 9, "links": [{"agents": [0,1,2,3,4], "spacing_m": 0.1},
            {"agents": [4,5,6], "spacing_m": 0.1}, {"agents": [6,7,8], "spacing_m": 0.1}]},
            "disturbances": {"velocity_noise_mps": 0.01}, "gallery": {"kind": "random", "difficulty": 0.5, "difficulty_max": 1.0}}"#,
    );
    m.insert("three_link_noise".into(), single_env(three.clone(), &seeds, None));
    let walls: CourseConfig = serde_json::from_str(
        r#"{"kind": "walls", "walls": [{"points": [[-1, 0.6], [6, 0.6]], "solid": "left"},
            {"points": [[-1, -0.6], [2, -0.6], [2.5, -0.3], [3.5, -0.3], [4, -0.6], [6, -0.6]], "solid": "right"}],
            "centerline": [[-0.5, 0], [5.5, 0]]}"#,
    )
    .unwrap();
    m.insert("explicit_walls_per_episode".into(), single_env(EnvConfig::default(), &[3, 4], Some(&walls)));
    let random_course: CourseConfig = serde_json::from_str(r#"{"kind": "random", "difficulty": 0.8}"#).unwrap();
    m.insert("random_course_per_episode".into(), single_env(EnvConfig::default(), &[5, 6, 7], Some(&random_course)));
    let cfg = EnvConfig::default();
    for (name, mode) in [
        ("next_step", AutoresetMode::NextStep),
        ("same_step", AutoresetMode::SameStep),
        ("disabled", AutoresetMode::Disabled),
    ] {
        for threads in [1, 2, 3] {
            m.insert(format!("vec_{name}_b13_t{threads}"), batch(&cfg, 13, threads, mode, 90));
        }
    }
    m.insert("vec_three_link_same_step_b6".into(), batch(&three, 6, 2, AutoresetMode::SameStep, 120));
    // Every disturbance, each robot model and the virtual structure, alone and in batches
    // (whose groups of four mix envs that see and hear differently).
    let faults = r#""disturbances": {"velocity_noise_mps": 0.02, "localisation_noise_m": 0.01, "drift_mps": [0.02, -0.01],
        "speed_limit_mps": 1.0, "accel_limit_mps2": 6.0, "dropout_prob": 0.02, "dropout_s": 0.2,
        "broadcast_loss_prob": 0.2, "broadcast_delay_s": 0.03, "failures": [{"agent": 2, "time_s": 1.0, "mode": "lost"},
        {"agent": 7, "time_s": 2.0, "mode": "drift"}]}"#;
    let cases = [
        ("faults", format!("{{{faults}}}")),
        (
            "faults_randomized",
            format!(
                r#"{{{faults}, "randomize": {{"disturbance_scale": [0.0, 1.0], "noise_std_mps": [0.0, 0.02], "speed_limit_mps": [0.5, 1.0]}}}}"#
            ),
        ),
        ("unicycle", r#"{"agents": {"model": "unicycle"}, "start_noise_m": 0.02}"#.into()),
        (
            "double_integrator",
            r#"{"agents": {"model": "double_integrator"}, "disturbances": {"dropout_prob": 0.05}}"#.into(),
        ),
        ("virtual_structure", format!(r#"{{"controller": {{"mode": "virtual_structure"}}, {faults}}}"#)),
    ];
    for (name, json) in cases {
        let cfg = config(&json);
        m.insert(format!("{name}_single"), single_env(cfg.clone(), &[0, 1, 2], None));
        m.insert(format!("vec_{name}_b9_t2"), batch(&cfg, 9, 2, AutoresetMode::SameStep, 120));
    }
    // The paper's scenarios (the learned planner's depends on its graph, tested on its own).
    for (name, text) in BUILTIN_SCENARIOS.iter().filter(|(_, t)| !t.contains("kind = \"policy\"")) {
        m.insert(format!("scenario_{name}"), scenario(text));
    }
    m
}

const FIXTURE: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/fixtures/bit_identity.json");

#[test]
fn behaviour_is_bit_identical_to_the_recording() {
    let now = record();
    if std::env::var_os("VL_GYM_RECORD").is_some() {
        std::fs::write(FIXTURE, serde_json::to_string_pretty(&now).unwrap() + "\n").unwrap();
        return;
    }
    let text = std::fs::read_to_string(FIXTURE).expect("fixture recorded");
    let want: BTreeMap<String, String> = serde_json::from_str(&text).unwrap();
    assert_eq!(want.keys().collect::<Vec<_>>(), now.keys().collect::<Vec<_>>(), "cases differ from the recording");
    let changed: Vec<&String> = want.keys().filter(|k| want[*k] != now[*k]).collect();
    assert!(changed.is_empty(), "behaviour changed in {changed:?}");
    // The thread count never changes a batch's results.
    for mode in ["next_step", "same_step", "disabled"] {
        assert_eq!(now[&format!("vec_{mode}_b13_t1")], now[&format!("vec_{mode}_b13_t3")]);
    }
}
