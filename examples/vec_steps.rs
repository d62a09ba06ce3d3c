//! Microseconds per env step of `VecEnv::step` from Rust, for comparing two builds side by
//! side (see `benches/side_by_side.py`):
//! `vec_steps THREADS [B,B,...]` (default B = 64,1024,8192), random actions, SameStep autoreset.
//! `PAPER=1`: the paper's gallery, collisions not ending episodes (no resets). `RSS=1`: also
//! print the memory per env after the reset. `FLUSH_KB=N`: write N KB of other memory between
//! batch steps (not timed), as a training loop's own work would evict the env's data.
//! `LANES=0`: every env's simulator steps one env at a time (groups of one).
//! `NO_RESETS=1`: collisions do not end episodes and there is no time limit (no resets).
//! `POOL=N`: galleries drawn from a pool of N built beforehand (`gallery = "pool:N"`).
//! `CONFIG=FILE`: the env config in the JSON file FILE instead of the default one.
//! `NEXT_STEP=1`: NextStep autoreset (a row that ended resets at the next batch step).
//! `STEPS=N`: N env steps per size (default 400,000), the first tenth untimed. `CHURN=k`
//! (`CHURN_SAME=1`): before timing, k rounds of resetting a random tenth of the envs to new
//! galleries (to the same ones).
use rand::{RngExt, SeedableRng};
use vl_gym::task::config::EnvConfig;
use vl_gym::task::vec_env::{AutoresetMode, Outputs, VecEnv};
use vl_gym::world::config::CourseConfig;

fn rss_bytes() -> f64 {
    let statm = std::fs::read_to_string("/proc/self/statm").unwrap_or_default();
    statm.split(' ').nth(1).and_then(|p| p.parse::<f64>().ok()).unwrap_or(f64::NAN) * 4096.0
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let threads: usize = args.get(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let sizes: Vec<usize> = match args.get(2) {
        Some(a) => a.split(',').map(|x| x.parse().expect("sizes: comma-separated integers")).collect(),
        None => vec![64, 1024, 8192],
    };
    let flush = std::env::var("FLUSH_KB").ok().and_then(|s| s.parse::<usize>().ok()).unwrap_or(0) * 1024 / 8;
    let mut junk = vec![1.0f64; flush.max(1)];
    for &b in &sizes {
        let mut cfg = match std::env::var("CONFIG") {
            Ok(path) => EnvConfig::from_json(&std::fs::read_to_string(path).expect("CONFIG: readable")).unwrap(),
            Err(_) => EnvConfig::default(),
        };
        if std::env::var("PAPER").is_ok() {
            cfg.gallery = CourseConfig::Paper {};
            cfg.terminate_on_collision = false;
            cfg.max_episode_steps = Some(100_000_000);
        }
        if std::env::var("NO_RESETS").is_ok() {
            cfg.terminate_on_collision = false;
            cfg.max_episode_steps = Some(100_000_000);
        }
        if let Some(size) = std::env::var("POOL").ok().and_then(|s| s.parse().ok()) {
            cfg.gallery = CourseConfig::Pool { size, seed: 0, random: Default::default() };
        }
        let rss0 = rss_bytes();
        let mode = if std::env::var("NEXT_STEP").is_ok() { AutoresetMode::NextStep } else { AutoresetMode::SameStep };
        let mut v = VecEnv::new(&cfg, b, threads, mode).unwrap();
        if std::env::var("LANES").is_ok_and(|s| s == "0") {
            v.set_lanes(false);
        }
        let ad = v.action_dim();
        let mut out = Outputs::new(&v);
        v.reset(&(0..b as u64).map(Some).collect::<Vec<_>>(), None, None, &mut out.obs, &mut out.info).unwrap();
        // CHURN=k: k rounds of resetting a random tenth of the envs first (untimed), to new
        // galleries, or with CHURN_SAME=1 to the ones they had.
        let churn: usize = std::env::var("CHURN").ok().and_then(|s| s.parse().ok()).unwrap_or(0);
        let mut crng = rand::rngs::StdRng::seed_from_u64(1);
        for k in 0..churn {
            let mask: Vec<bool> = (0..b).map(|_| crng.random_range(0.0..1.0) < 0.1).collect();
            let same = std::env::var("CHURN_SAME").is_ok();
            let seeds: Vec<Option<u64>> =
                (0..b).map(|i| Some(if same { i as u64 } else { (k * b + i) as u64 + 1_000_000 })).collect();
            v.reset(&seeds, Some(&mask), None, &mut out.obs, &mut out.info).unwrap();
        }
        if std::env::var("RSS").is_ok() {
            println!("B={b}: {:.1} KB per env after the reset", (rss_bytes() - rss0) / b as f64 / 1024.0);
        }
        let mut rng = rand::rngs::StdRng::seed_from_u64(0);
        let actions: Vec<Vec<f32>> =
            (0..16).map(|_| (0..b * ad).map(|_| rng.random_range(-1.0..1.0)).collect()).collect();
        let total = std::env::var("STEPS").ok().and_then(|s| s.parse().ok()).unwrap_or(400_000);
        let n = (total / b).max(20);
        let mut timed = std::time::Duration::ZERO;
        for k in 0..n + n / 10 {
            if flush > 0 {
                junk.iter_mut().step_by(8).for_each(|x| *x += 1.0);
            }
            let start = std::time::Instant::now();
            v.step(&actions[k % 16], out.buffers()).unwrap();
            // The first tenth warms up.
            if k >= n / 10 {
                timed += start.elapsed();
            }
        }
        std::hint::black_box(&junk);
        let us = timed.as_secs_f64() * 1e6 / (n * b) as f64;
        println!("B={b:5} threads={threads}: {us:.2} us/env step, {:.0} env steps/s", 1e6 / us);
    }
}
