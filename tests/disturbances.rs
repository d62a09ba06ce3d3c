//! Each disturbance and fault, on the paper's scenarios: its effect is visible in the run,
//! the formation feedback holds the shape within a bound, and nothing becomes NaN or infinite.

use vl_gym::scenario::{Scenario, ScenarioConfig, Trajectory};

const GALLERY: &str = include_str!("../configs/scenarios/gallery_2link.toml");
const CIRCLE: &str = include_str!("../configs/scenarios/circle_9.toml");

/// `base` with a `[disturbances]` table, run whole.
fn run(base: &str, disturbances: &str) -> Trajectory {
    let text = format!("{base}\n[disturbances]\n{disturbances}\n");
    Scenario::new(ScenarioConfig::from_toml(&text).unwrap()).unwrap().run()
}

fn all_finite(tr: &Trajectory) -> bool {
    [&tr.positions, &tr.placeholders, &tr.pose_fitted, &tr.pose_commanded, &tr.theta_real, &tr.tracking_max]
        .iter()
        .all(|v| v.iter().all(|x| x.is_finite()))
}

fn position(tr: &Trajectory, step: usize, agent: usize) -> (f64, f64) {
    let i = (step * tr.n + agent) * 2;
    (tr.positions[i], tr.positions[i + 1])
}

/// Largest tracking error (agent to placeholder) after `from_s` (m).
fn tracking_after(tr: &Trajectory, from_s: f64) -> f64 {
    tr.t.iter().zip(&tr.tracking_max).filter(|(t, _)| **t >= from_s).map(|(_, e)| *e).fold(0.0, f64::max)
}

#[test]
fn no_disturbance_is_the_paper() {
    let plain = Scenario::new(ScenarioConfig::from_toml(GALLERY).unwrap()).unwrap().run();
    let empty = run(GALLERY, "");
    assert_eq!(plain.positions, empty.positions);
}

#[test]
fn velocity_noise_is_held_by_the_feedback() {
    let nominal = tracking_after(&run(CIRCLE, ""), 5.0);
    let noisy = run(CIRCLE, "velocity_noise_mps = 0.05");
    assert!(all_finite(&noisy));
    let e = tracking_after(&noisy, 5.0);
    // Each step kicks an agent by ~0.05·dt = 0.5 mm; kp = 10/s pulls it back: the error is a
    // few mm, bounded, not drifting (measured 4.5 mm on the circle; 4e-15 m without noise).
    assert!(e > 10.0 * nominal.max(1e-6) && e < 0.01, "tracking {e} m against {nominal} m without noise");
}

#[test]
fn localisation_noise_moves_the_fit_not_the_truth_alone() {
    let tr = run(CIRCLE, "localisation_noise_m = 0.01");
    assert!(all_finite(&tr));
    let e = tracking_after(&tr, 5.0);
    assert!(e > 1e-3 && e < 0.05, "tracking {e} m"); // measured 9.0 mm at 1 cm of noise
}

#[test]
fn drift_is_a_constant_push_the_feedback_absorbs() {
    let tr = run(CIRCLE, "drift_mps = [0.05, 0.0]");
    assert!(all_finite(&tr));
    // u = ff + kp·e with a constant push d settles at e = d/kp = 5 mm.
    let e = tracking_after(&tr, 5.0);
    assert!((e - 0.005).abs() < 1e-3, "tracking {e} m");
}

#[test]
fn failures_stop_drift_or_vanish() {
    let stop = run(GALLERY, "failures = [{ agent = 0, time_s = 2.0, mode = \"stop\" }]");
    let (a, b) = (position(&stop, 201, 0), position(&stop, 1500, 0));
    assert_eq!(a, b, "a stopped agent holds still");
    let drift = run(GALLERY, "drift_mps = [0.0, 0.1]\nfailures = [{ agent = 0, time_s = 2.0, mode = \"drift\" }]");
    let (a, b) = (position(&drift, 300, 0), position(&drift, 400, 0));
    assert!((b.0 - a.0).abs() < 1e-12 && (b.1 - a.1 - 0.1).abs() < 1e-9, "carried at 0.1 m/s: {a:?} -> {b:?}");
    // A lost agent keeps flying to its placeholder; the others are fitted without it.
    let lost = run(GALLERY, "failures = [{ agent = 0, time_s = 2.0, mode = \"lost\" }]");
    assert!(all_finite(&stop) && all_finite(&drift) && all_finite(&lost));
    assert!(tracking_after(&lost, 5.0) < 0.02); // measured 14 mm
    assert!(tracking_after(&stop, 5.0) > 1.0, "the stopped agent is left behind");
}

#[test]
fn dropouts_and_late_or_lost_broadcasts() {
    let nominal = run(GALLERY, "");
    for d in [
        "broadcast_delay_s = 0.5",
        "broadcast_loss_prob = 0.5",
        "velocity_noise_mps = 0.05\nlocalisation_noise_m = 0.01\ndrift_mps = [0.02, -0.02]\nspeed_limit_mps = 0.5\naccel_limit_mps2 = 2.0\ndropout_prob = 0.02\nbroadcast_loss_prob = 0.3\nbroadcast_delay_s = 0.2",
    ] {
        let tr = run(GALLERY, d);
        assert!(all_finite(&tr), "{d}");
        assert_ne!(tr.positions, nominal.positions, "{d} changed nothing");
    }
    // Dropouts leave the fit with fewer agents: with noisy localisation, a noisier fit. (The fit
    // steers only through the lead limit, so with perfect agents a dropout changes nothing.)
    let attitude = |tr: &Trajectory| tr.attitude_error.iter().map(|a| a.abs()).sum::<f64>() / tr.t.len() as f64;
    let noisy = run(GALLERY, "localisation_noise_m = 0.01");
    let fewer = run(GALLERY, "localisation_noise_m = 0.01\ndropout_prob = 0.2\ndropout_s = 0.3");
    assert!(
        all_finite(&fewer) && attitude(&fewer) > 1.2 * attitude(&noisy),
        "{} vs {}",
        attitude(&fewer),
        attitude(&noisy)
    );
    // A late broadcast: the measured joint angle follows the command half a second late.
    let late = run(GALLERY, "broadcast_delay_s = 0.5");
    let at = |tr: &Trajectory, t: f64| tr.theta_real[(t / 0.01).round() as usize].to_degrees();
    assert!(at(&late, 7.5) - at(&nominal, 7.0) < 2.0 && at(&late, 7.0) - at(&nominal, 7.0) > 5.0);
}
