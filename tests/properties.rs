//! Properties over configs, actions, seeds, masks and batch sizes: no panic, no NaN or
//! infinity in an observation, reward or info, every refusal a named error that changes
//! nothing, and every batch row equal to a single env.
//!
//! `PROPTEST_CASES=N cargo test --test properties` sets the case count (default 48 each). The
//! fuzz run draws fresh cases of the same properties for a bounded time:
//! `VL_GYM_FUZZ_SECONDS=60 cargo test --release --test properties -- --ignored --nocapture`.

use proptest::prelude::*;
use proptest::test_runner::{Config, RngAlgorithm, TestCaseError, TestRng, TestRunner};
use serde_json::{Value, json};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};
use vl_gym::task::config::EnvConfig;
use vl_gym::task::env::{GalleryEnv, INFO_KEYS, StepError, Task};
use vl_gym::task::vec_env::{AutoresetMode, Outputs, VecEnv};

/// The numeric keys a config may perturb.
const KEYS: [&str; 28] = [
    "dt",
    "frame_skip",
    "max_episode_steps",
    "time_per_metre_s",
    "start_noise_m",
    "agents.radius_m",
    "disturbances.velocity_noise_mps",
    "disturbances.speed_limit_mps",
    "controller.kp",
    "controller.max_lead_m",
    "controller.max_lead_deg",
    "limits.max_speed_mps",
    "limits.min_speed_mps",
    "limits.max_lateral_mps",
    "limits.max_heading_rate_deg",
    "limits.max_joint_rate_deg",
    "limits.theta_min_deg",
    "reward.progress",
    "reward.collision",
    "reward.clearance_margin_m",
    "reward.smoothness",
    "sensing.max_range_m",
    "communication.reconfig_period_s",
    "gallery.difficulty",
    "gallery.margin_m",
    "gallery.max_offset_m",
    "gallery.max_turn_deg",
    "gallery.open_half_width_m",
];

/// Keys whose value another key's check reads (so an error may name either).
const COUPLED: [(&str, &str); 4] = [
    ("agents.radius_m", "reward.clearance_margin_m"),
    ("dt", "controller.kp"),
    ("limits.max_speed_mps", "limits.min_speed_mps"),
    ("limits.theta_min_deg", "gallery"),
];

/// A value for a numeric key: near the defaults, at the edges, huge, negative, or of the wrong type.
fn value() -> impl Strategy<Value = Value> {
    prop_oneof![
        4 => (0.0f64..2.0).prop_map(|v| json!(v)),
        2 => (-1e300f64..1e300).prop_map(|v| json!(v)),
        1 => prop_oneof![Just(0.0), Just(-1.0), Just(1e-300), Just(1e300), Just(f64::MAX)].prop_map(|v| json!(v)),
        1 => (0u64..2000).prop_map(|v| json!(v)),
        1 => prop_oneof![Just(json!("1")), Just(json!(null)), Just(json!([1.0, 2.0])), Just(json!(true))],
    ]
}

/// A default config (random galleries, short courses) with up to four keys perturbed.
fn perturbed() -> impl Strategy<Value = (Value, Vec<&'static str>)> {
    prop::collection::vec((prop::sample::select(&KEYS[..]), value()), 0..4).prop_map(|edits| {
        let mut cfg = json!({"gallery": {"kind": "random", "length_m": [3.0, 5.0]}});
        let mut keys = vec![];
        for (key, v) in edits {
            let (head, tail) = key.split_once('.').map_or((key, None), |(h, t)| (h, Some(t)));
            let v = if key == "gallery.open_half_width_m" { json!([v, v]) } else { v };
            match tail {
                None => cfg[head] = v,
                Some(t) => {
                    if !cfg[head].is_object() {
                        cfg[head] = json!({});
                    }
                    cfg[head][t] = v;
                }
            }
            keys.push(key);
        }
        (cfg, keys)
    })
}

fn env_config(v: Value) -> vl_gym::error::Result<EnvConfig> {
    vl_gym::error::from_value(v, "")
}

fn finite(obs: &[f32], info: &[f64]) -> bool {
    obs.iter().all(|x| x.is_finite()) && info.iter().all(|x| x.is_finite())
}

/// Actions with some entries out of range and some non-finite.
/// The default formation's action length.
fn act_dim() -> usize {
    vl_gym::task::spec::EnvSpec::new(&EnvConfig::default(), 1).action_dim()
}

fn action(dim: usize) -> impl Strategy<Value = Vec<f32>> {
    let entry = prop_oneof![8 => -1.5f32..1.5, 1 => Just(f32::NAN), 1 => Just(f32::INFINITY), 1 => any::<f32>()];
    prop::collection::vec(entry, dim)
}

/// Configs that passed validation (and were then run), for the fuzz run's report.
static ACCEPTED: AtomicU64 = AtomicU64::new(0);

/// A config is refused naming a key it perturbed, or it runs with finite outputs.
fn config_property(cfg: Value, keys: Vec<&str>, seed: u64) -> Result<(), TestCaseError> {
    let task = env_config(cfg.clone()).and_then(Task::new);
    let Ok(task) = task else {
        let e = task.unwrap_err();
        let named =
            |k: &str| e.key == k || e.key.starts_with(&format!("{k}[")) || k.starts_with(&format!("{}.", e.key));
        let coupled = COUPLED.iter().any(|(a, b)| keys.contains(a) && (e.key == *b || e.key.starts_with(b)));
        prop_assert!(keys.iter().any(|k| named(k)) || coupled, "{e} names no perturbed key of {keys:?}");
        return Ok(());
    };
    ACCEPTED.fetch_add(1, Ordering::Relaxed);
    let mut env = GalleryEnv::with_task(std::sync::Arc::new(task), None);
    let (mut obs, mut info) = (vec![0.0; env.observation_dim()], vec![0.0; INFO_KEYS.len()]);
    env.reset(Some(seed), None, &mut obs, &mut info);
    prop_assert!(finite(&obs, &info), "reset of {cfg} gave {obs:?} {info:?}");
    let dim = env.action_dim();
    for t in 0..40 {
        let a: Vec<f32> = (0..dim).map(|j| (((t * 7 + j * 3) % 11) as f32 / 5.0) - 1.0).collect();
        let out = env.step(&a, &mut obs, &mut info).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert!(out.reward.is_finite() && finite(&obs, &info), "step {t} of {cfg}: {out:?}");
        if out.terminated || out.truncated {
            break;
        }
    }
    Ok(())
}

/// Refused actions change nothing: an env that saw them steps as a twin that did not.
fn action_property(seed: u64, gallery: &str, actions: Vec<Vec<f32>>) -> Result<(), TestCaseError> {
    let cfg =
        env_config(json!({"gallery": gallery_config(gallery), "terminate_on_collision": false})).expect("valid config");
    let (mut env, mut twin) = (GalleryEnv::new(cfg.clone(), None).unwrap(), GalleryEnv::new(cfg, None).unwrap());
    let (mut o1, mut i1) = (vec![0.0; env.observation_dim()], vec![0.0; INFO_KEYS.len()]);
    let (mut o2, mut i2) = (o1.clone(), i1.clone());
    env.reset(Some(seed), None, &mut o1, &mut i1);
    twin.reset(Some(seed), None, &mut o2, &mut i2);
    for a in actions {
        match env.step(&a, &mut o1, &mut i1) {
            Err(StepError::BadAction(m)) => {
                prop_assert!(a.iter().any(|x| !x.is_finite()), "refused a finite action: {m}");
                prop_assert!(m.contains("action["), "{m}");
            }
            Err(e) => return Err(TestCaseError::fail(format!("{e}"))),
            Ok(out) => {
                let ref_out = twin.step(&a, &mut o2, &mut i2).unwrap();
                prop_assert_eq!(out, ref_out);
                prop_assert_eq!(bits(&o1), bits(&o2));
                prop_assert!(finite(&o1, &i1) && out.reward.is_finite());
                if out.terminated || out.truncated {
                    break;
                }
            }
        }
    }
    Ok(())
}

fn gallery_config(name: &str) -> Value {
    match name {
        "paper" => json!({"kind": "paper"}),
        "random" => json!({"kind": "random", "length_m": [3.0, 6.0], "difficulty": 1.0}),
        suite => json!({"kind": "suite", "name": suite}),
    }
}

fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Every row of a batch is the single env with the same seed and actions, until its first
/// episode ends; a masked reset gives the masked rows a fresh episode and leaves the others.
fn batch_property(b: usize, threads: usize, mode: usize, seed: u64, mask: Vec<bool>) -> Result<(), TestCaseError> {
    let mode = [AutoresetMode::NextStep, AutoresetMode::SameStep, AutoresetMode::Disabled][mode];
    let cfg =
        env_config(json!({"gallery": {"kind": "random", "length_m": [2.0, 3.0]}, "max_episode_steps": 30})).unwrap();
    let mut v = VecEnv::new(&cfg, b, threads, mode).unwrap();
    let (od, id, ad) = (v.observation_dim(), v.info_dim(), v.action_dim());
    let mut out = Outputs::new(&v);
    let seeds: Vec<Option<u64>> = (0..b as u64).map(|i| Some(seed.wrapping_add(i))).collect();
    v.reset(&seeds, None, None, &mut out.obs, &mut out.info).unwrap();
    let mut singles: Vec<GalleryEnv> = (0..b).map(|_| GalleryEnv::new(cfg.clone(), None).unwrap()).collect();
    let (mut o, mut inf) = (vec![0.0; od], vec![0.0; id]);
    let mut live = vec![true; b];
    for (i, env) in singles.iter_mut().enumerate() {
        env.reset(seeds[i], None, &mut o, &mut inf);
        prop_assert_eq!(bits(&out.obs[i * od..][..od]), bits(&o));
    }
    for t in 0..12 {
        let actions: Vec<f32> = (0..b * ad).map(|k| (((k * 5 + t * 3) % 9) as f32 / 4.0) - 1.0).collect();
        v.step(&actions, out.buffers()).unwrap();
        for (i, env) in singles.iter_mut().enumerate() {
            if !live[i] {
                continue;
            }
            let r = env.step(&actions[i * ad..][..ad], &mut o, &mut inf).unwrap();
            let ended = r.terminated || r.truncated;
            // SAME_STEP rows hold the next episode's first observation where one ended.
            if !(ended && mode == AutoresetMode::SameStep) {
                prop_assert_eq!(bits(&out.obs[i * od..][..od]), bits(&o), "row {} step {}", i, t);
            }
            prop_assert_eq!(out.rewards[i], r.reward);
            live[i] = !ended;
        }
        prop_assert!(out.obs.iter().all(|x| x.is_finite()) && out.rewards.iter().all(|x| x.is_finite()));
        // Without autoreset, a batch with an ended row refuses to step until it is reset.
        if mode == AutoresetMode::Disabled && live.contains(&false) {
            break;
        }
    }
    let before = out.obs.clone();
    let again: Vec<Option<u64>> = (0..b as u64).map(|i| Some(seed.wrapping_mul(3).wrapping_add(i))).collect();
    v.reset(&again, Some(&mask), None, &mut out.obs, &mut out.info).unwrap();
    for i in 0..b {
        let row = &out.obs[i * od..][..od];
        if mask[i] {
            singles[i].reset(again[i], None, &mut o, &mut inf);
            prop_assert_eq!(bits(row), bits(&o));
        } else {
            prop_assert_eq!(bits(row), bits(&before[i * od..][..od]));
        }
    }
    // A wrong-length mask or seed list is a named error that changes nothing.
    let e = v.reset(&again[1..], None, None, &mut out.obs, &mut out.info).unwrap_err();
    prop_assert_eq!(e.key.as_str(), "seed");
    Ok(())
}

const SUITE_NAMES: [&str; 4] = ["paper", "s_bend_neck", "early_neck", "wide_open_2_5m"];

fn gallery_choice() -> impl Strategy<Value = &'static str> {
    prop::sample::select(vec!["paper", "random", SUITE_NAMES[0], SUITE_NAMES[1], SUITE_NAMES[2], SUITE_NAMES[3]])
}

fn batch_case() -> impl Strategy<Value = (usize, usize, usize, u64, Vec<bool>)> {
    (1usize..7, 1usize..4, 0usize..3, any::<u64>())
        .prop_flat_map(|(b, th, m, s)| (Just(b), Just(th), Just(m), Just(s), prop::collection::vec(any::<bool>(), b)))
}

/// `cases` cases, no failure files (a failure prints its shrunk input).
fn config(cases: u32) -> Config {
    Config { cases, failure_persistence: None, ..Config::default() }
}

fn cases() -> Config {
    config(std::env::var("PROPTEST_CASES").ok().and_then(|c| c.parse().ok()).unwrap_or(48))
}

proptest! {
    #![proptest_config(cases())]

    #[test]
    fn configs_are_refused_by_name_or_run_finite((cfg, keys) in perturbed(), seed in any::<u64>()) {
        config_property(cfg, keys, seed)?;
    }

    #[test]
    fn refused_actions_change_nothing(
        seed in any::<u64>(),
        gallery in gallery_choice(),
        actions in prop::collection::vec(action(act_dim()), 1..60),
    ) {
        action_property(seed, gallery, actions)?;
    }

    #[test]
    fn batch_rows_are_single_envs((b, threads, mode, seed, mask) in batch_case()) {
        batch_property(b, threads, mode, seed, mask)?;
    }
}

/// The same properties, fresh cases until `VL_GYM_FUZZ_SECONDS` have passed (default 30), on
/// a thread per core, with shrinking on failure; prints the case counts. Round r's cases are
/// seeded by r, whichever thread runs it.
#[test]
#[ignore = "a long run: VL_GYM_FUZZ_SECONDS=60 cargo test --release --test properties -- --ignored"]
fn fuzz() {
    let budget = std::env::var("VL_GYM_FUZZ_SECONDS").ok().and_then(|s| s.parse().ok()).unwrap_or(30.0);
    let (start, deadline) = (Instant::now(), Duration::from_secs_f64(budget));
    let counts = [AtomicU64::new(0), AtomicU64::new(0), AtomicU64::new(0)];
    let (next, failed) = (AtomicU64::new(0), AtomicBool::new(false));
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let fly = || {
        while start.elapsed() < deadline && !failed.load(Ordering::Relaxed) {
            let round = next.fetch_add(1, Ordering::Relaxed);
            let mut seed = [0u8; 32];
            seed[..8].copy_from_slice(&round.to_le_bytes());
            let mut runner = TestRunner::new_with_rng(config(32), TestRng::from_seed(RngAlgorithm::ChaCha, &seed));
            let which = (round % 3) as usize;
            let result = match which {
                0 => runner
                    .run(&(perturbed(), any::<u64>()), |((cfg, keys), s)| config_property(cfg, keys, s))
                    .map_err(|e| e.to_string()),
                1 => runner
                    .run(
                        &(any::<u64>(), gallery_choice(), prop::collection::vec(action(act_dim()), 1..60)),
                        |(s, g, a)| action_property(s, g, a),
                    )
                    .map_err(|e| e.to_string()),
                _ => runner
                    .run(&batch_case(), |(b, th, m, s, mask)| batch_property(b, th, m, s, mask))
                    .map_err(|e| e.to_string()),
            };
            if let Err(e) = result {
                failed.store(true, Ordering::Relaxed);
                panic!("fuzz round {round} failed: {e}");
            }
            counts[which].fetch_add(32, Ordering::Relaxed);
        }
    };
    std::thread::scope(|s| (0..threads).for_each(|_| drop(s.spawn(fly))));
    let count = |i: usize| counts[i].load(Ordering::Relaxed);
    println!(
        "fuzz: {} config ({} accepted and run), {} action and {} batch cases in {:.0} s on {threads} threads, no failure",
        count(0),
        ACCEPTED.load(Ordering::Relaxed),
        count(1),
        count(2),
        start.elapsed().as_secs_f64()
    );
}
