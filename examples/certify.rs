//! Searches N random galleries of the default env for profilers:
//! `cargo run --release --example certify [N] [DIFFICULTY] [CAP_M] [COVERAGE_WEIGHT]` (N = 1: the
//! paper's gallery); `CHECK='{...}'` sets the lattice, `PATH_OUT=1` prints each path.
use rand::SeedableRng;
use std::sync::Arc;
use vl_gym::plan::certificate::{CheckConfig, Formation, Goal, search_path};
use vl_gym::task::config::EnvConfig;
use vl_gym::task::env::Task;
use vl_gym::world::course::Course;
fn main() {
    let mut args = std::env::args().skip(1);
    let n: u64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(3);
    let difficulty: f64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(0.8);
    let cap: f64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(0.17);
    let weight: f64 = args.next().and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let mut cfg = EnvConfig::default();
    if let vl_gym::world::config::CourseConfig::Random(r) = &mut cfg.gallery {
        r.difficulty = difficulty;
    }
    let task = Task::new(cfg).unwrap();
    let check: CheckConfig = serde_json::from_str(&std::env::var("CHECK").unwrap_or("{}".into())).unwrap();
    let mut course = Arc::new(Course::paper());
    for seed in 0..n {
        if n > 1 {
            task.courses.draw_into(&mut rand::rngs::StdRng::seed_from_u64(seed), &mut course);
        }
        let t = std::time::Instant::now();
        let goal = Goal { cap_m: cap, coverage_weight: weight, centring_weight: 0.0, stop_weight: 0.1, rates: None };
        let c = search_path(&course, &Formation::of(&task), &check, goal).unwrap();
        println!(
            "seed {seed}: {:.2} s, passable {}, margin {:.4} m, {} measured",
            t.elapsed().as_secs_f64(),
            c.passable,
            c.margin_m,
            c.measured
        );
        if std::env::var("PATH_OUT").is_ok() {
            for q in &c.path {
                println!(
                    "{:.2} {:+.2} {:+.0} {:.0}",
                    q.s,
                    q.lateral_m,
                    q.heading_offset.to_degrees(),
                    q.theta.to_degrees()
                );
            }
        }
    }
}
