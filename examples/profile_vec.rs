//! Steps a batch of envs (default 1024) on one thread with random actions, for profilers:
//! `profile_vec [batch steps] [envs]`; `LANES=0` steps one env at a time (groups of one).
use rand::{RngExt, SeedableRng};
use vl_gym::task::config::EnvConfig;
use vl_gym::task::vec_env::{AutoresetMode, Outputs, VecEnv};
fn main() {
    let b: usize = std::env::args().nth(2).and_then(|s| s.parse().ok()).unwrap_or(1024);
    let mut v = VecEnv::new(&EnvConfig::default(), b, 1, AutoresetMode::SameStep).unwrap();
    if std::env::var("LANES").is_ok_and(|s| s == "0") {
        v.set_lanes(false);
    }
    let ad = v.action_dim();
    let mut out = Outputs::new(&v);
    v.reset(&(0..b as u64).map(Some).collect::<Vec<_>>(), None, None, &mut out.obs, &mut out.info).unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(0);
    let mut a = vec![0.0f32; b * ad];
    let steps: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(100);
    for _ in 0..steps {
        a.iter_mut().for_each(|x| *x = rng.random_range(-1.0..1.0));
        v.step(&a, out.buffers()).unwrap();
    }
}
