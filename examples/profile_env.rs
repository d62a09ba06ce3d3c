//! Steps one env for a fixed count, for profilers: `cargo run --release --example profile_env`.
use vl_gym::env::{EnvConfig, GalleryEnv, INFO_KEYS};
fn main() {
    let steps: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(20000);
    let mut env = GalleryEnv::new(EnvConfig::default(), Some(1)).unwrap();
    let (mut o, mut i) = (vec![0.0f32; env.observation_dim()], vec![0.0; INFO_KEYS.len()]);
    env.reset(Some(1), None, &mut o, &mut i);
    for _ in 0..steps {
        let r = env.step(&[0.0, 0.0, 0.0, 0.0], &mut o, &mut i).unwrap();
        if r.terminated || r.truncated {
            env.reset(None, None, &mut o, &mut i);
        }
    }
}
