//! Timing shared by the Rust benches.

use std::time::Instant;

/// Seconds per call of `f`, doubling the repetitions until a batch takes over `budget` seconds.
pub fn per_call<F: FnMut()>(budget: f64, mut f: F) -> f64 {
    f();
    let mut reps = 1usize;
    loop {
        let t = Instant::now();
        for _ in 0..reps {
            f();
        }
        let s = t.elapsed().as_secs_f64();
        if s > budget {
            return s / reps as f64;
        }
        reps *= 2;
    }
}
