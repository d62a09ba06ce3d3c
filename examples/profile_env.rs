//! Steps one env for a fixed count, for profilers: `cargo run --release --example profile_env`.
use vl_gym::task::config::EnvConfig;
use vl_gym::task::env::{GalleryEnv, INFO_KEYS};
fn main() {
    let steps: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(20000);
    let mut env = GalleryEnv::new(EnvConfig::default(), Some(1)).unwrap();
    let (mut o, mut i) = (vec![0.0f32; env.observation_dim()], vec![0.0; INFO_KEYS.len()]);
    env.reset(Some(1), None, &mut o, &mut i);
    // Random actions, as in the throughput benchmark.
    use rand::{RngExt, SeedableRng};
    let mut rng = rand::rngs::StdRng::seed_from_u64(0);
    let (mut episodes, mut a) = (0, [0.0f32; 4]);
    for _ in 0..steps {
        a.iter_mut().for_each(|x| *x = rng.random_range(-1.0..1.0));
        let r = env.step(&a, &mut o, &mut i).unwrap();
        if r.terminated || r.truncated {
            env.reset(None, None, &mut o, &mut i);
            episodes += 1;
        }
    }
    println!("{steps} steps, {episodes} episodes");
}
