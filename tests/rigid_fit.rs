//! The closed-form rigid fit: exact recovery and least-squares optimality.

use rand::{RngExt, SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, Normal};
use vl_gym::sim::geometry::{Pose2, Vec2, fit_cost, rigid_fit, wrap_angle};

fn random_points(rng: &mut StdRng, n: usize) -> Vec<Vec2> {
    (0..n).map(|_| Vec2::new(rng.random_range(-2.0..2.0), rng.random_range(-2.0..2.0))).collect()
}

#[test]
fn recovers_random_exact_transforms() {
    let mut rng = StdRng::seed_from_u64(1);
    let mut worst = 0.0f64;
    for _ in 0..1000 {
        let n = rng.random_range(2..12);
        let body = random_points(&mut rng, n);
        let truth = Pose2::new(
            rng.random_range(-10.0..10.0),
            rng.random_range(-10.0..10.0),
            rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
        );
        let world: Vec<Vec2> = body.iter().map(|b| truth.apply(*b)).collect();
        let weights: Vec<f64> = (0..n).map(|_| rng.random_range(0.1..3.0)).collect();
        for w in [None, Some(&weights[..])] {
            let fit = rigid_fit(&body, &world, w).expect("non-degenerate");
            worst = worst
                .max((fit.x - truth.x).abs())
                .max((fit.y - truth.y).abs())
                .max(wrap_angle(fit.theta() - truth.theta()).abs());
        }
    }
    assert!(worst < 1e-12, "worst error {worst:e}");
}

#[test]
fn is_the_least_squares_optimum_under_noise() {
    let mut rng = StdRng::seed_from_u64(2);
    let noise = Normal::new(0.0, 0.05).unwrap();
    for trial in 0..200 {
        let n = rng.random_range(3..10);
        let body = random_points(&mut rng, n);
        let truth = Pose2::new(rng.random_range(-5.0..5.0), rng.random_range(-5.0..5.0), rng.random_range(-3.0..3.0));
        let world: Vec<Vec2> =
            body.iter().map(|b| truth.apply(*b) + Vec2::new(noise.sample(&mut rng), noise.sample(&mut rng))).collect();
        let weights: Vec<f64> = (0..n).map(|_| rng.random_range(0.1..3.0)).collect();
        for w in [None, Some(&weights[..])] {
            let fit = rigid_fit(&body, &world, w).unwrap();
            let best = fit_cost(&fit, &body, &world, w);
            for step in [1e-3, 1e-5] {
                for d in [
                    [step, 0.0, 0.0],
                    [-step, 0.0, 0.0],
                    [0.0, step, 0.0],
                    [0.0, -step, 0.0],
                    [0.0, 0.0, step],
                    [0.0, 0.0, -step],
                ] {
                    let p = Pose2::new(fit.x + d[0], fit.y + d[1], fit.theta() + d[2]);
                    let c = fit_cost(&p, &body, &world, w);
                    assert!(
                        c >= best - 1e-15 * best.max(1.0),
                        "trial {trial}: perturbation {d:?} lowers the cost {best} -> {c}"
                    );
                }
            }
            // Random joint perturbations too.
            for _ in 0..20 {
                let p = Pose2::new(
                    fit.x + rng.random_range(-1e-2..1e-2),
                    fit.y + rng.random_range(-1e-2..1e-2),
                    fit.theta() + rng.random_range(-1e-2..1e-2),
                );
                assert!(fit_cost(&p, &body, &world, w) >= best - 1e-15 * best.max(1.0));
            }
        }
    }
}
