//! The paper's simulations, reproduced: each test states one claim of the simulator issue.

use vl_gym::scenario::{BUILTIN_SCENARIOS, builtin};
use vl_gym::scenario::{Scenario, ScenarioConfig, Trajectory};

fn run(cfg: ScenarioConfig) -> Trajectory {
    Scenario::new(cfg).expect("valid scenario").run()
}

fn run_builtin(name: &str) -> Trajectory {
    run(builtin(name).unwrap())
}

/// Largest value of `v` (one per sample) at times t ≥ `from`.
fn max_from(tr: &Trajectory, v: &[f64], from: f64) -> f64 {
    tr.t.iter().zip(v).filter(|(t, _)| **t >= from - 1e-9).map(|(_, x)| x.abs()).fold(0.0, f64::max)
}

#[test]
fn every_builtin_parses_and_validates() {
    for (name, _) in BUILTIN_SCENARIOS {
        let cfg = builtin(name).unwrap();
        assert_eq!(cfg.name, name);
        Scenario::new(cfg).unwrap();
    }
}

#[test]
fn gallery_2link_tracks_passes_and_follows_the_joint_schedule() {
    let tr = run_builtin("gallery_2link");
    let m = tr.metrics.as_ref().unwrap();
    assert!(max_from(&tr, &tr.tracking_max, 2.0) <= 1e-3, "tracking {}", max_from(&tr, &tr.tracking_max, 2.0));
    assert_eq!(m.wall_collisions + m.agent_collisions, 0);
    assert!(m.min_clearance_m > 0.0, "min clearance {}", m.min_clearance_m);
    let nj = 1;
    let joint_err: Vec<f64> = tr.theta_real.iter().zip(&tr.theta_desired).map(|(r, d)| r - d).collect();
    assert_eq!(joint_err.len(), tr.t.len() * nj);
    assert!(max_from(&tr, &joint_err, 2.0).to_degrees() <= 0.5);
    // The schedule really folds the linkage: θ_d reaches 60° and the formation follows.
    let last = *tr.theta_real.last().unwrap();
    assert!((last.to_degrees() - 60.0).abs() < 0.5, "final joint angle {}", last.to_degrees());
    // The tip ends 4 m down the gallery.
    let end = &tr.pose_fitted[tr.pose_fitted.len() - 3..];
    assert!((end[0] - 4.0).abs() < 1e-3 && end[1].abs() < 1e-3);
}

#[test]
fn circles_from_random_starts_form_within_3s_and_stay() {
    for name in ["circle_9", "circle_5"] {
        let tr = run_builtin(name);
        let start = tr.tracking_max[0];
        assert!(start > 0.1, "{name}: the start should be far from formation, got {start}");
        let m = tr.metrics.as_ref().unwrap();
        let tf = m.formation_time_s.expect("settles");
        assert!(tf <= 3.0, "{name}: in formation only after {tf} s");
        assert!(max_from(&tr, &tr.tracking_max, 3.0) <= 1e-3);
    }
}

#[test]
fn circle_from_many_random_starts() {
    for seed in 0..20 {
        let mut cfg = builtin("circle_9").unwrap();
        cfg.seed = seed;
        let tr = run(cfg);
        let tf = tr.metrics.unwrap().formation_time_s.expect("settles");
        assert!(tf <= 3.0, "seed {seed}: formation time {tf}");
    }
}

#[test]
fn three_links_with_straight_second_joint_reproduce_two_links() {
    let two = run_builtin("gallery_2link");
    let mut cfg = builtin("gallery_3link").unwrap();
    if let vl_gym::sim::schedules::ScheduleConfig::Gallery { theta_keyframes, .. } = &mut cfg.schedule {
        theta_keyframes[1] = vec![[0.0, 180.0]];
    } else {
        panic!("gallery_3link uses the gallery schedule");
    }
    let three = run(cfg);
    assert_eq!(two.positions.len(), three.positions.len());
    let worst = two.positions.iter().zip(&three.positions).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    assert!(worst <= 1e-9, "3-link vs 2-link positions differ by {worst:e} m");
    // And the shipped 3-link schedule really uses its second joint.
    let shipped = run_builtin("gallery_3link");
    let min_t2 = shipped.theta_real.iter().skip(1).step_by(2).fold(f64::INFINITY, |a, &b| a.min(b));
    assert!((min_t2.to_degrees() - 150.0).abs() < 0.5);
    let m = shipped.metrics.unwrap();
    assert_eq!(m.wall_collisions + m.agent_collisions, 0);
}

#[test]
fn a_line_held_straight_collides_with_the_gallery() {
    let mut cfg = builtin("gallery_2link").unwrap();
    if let vl_gym::sim::schedules::ScheduleConfig::Gallery { theta_keyframes, .. } = &mut cfg.schedule {
        *theta_keyframes = vec![vec![[0.0, 180.0]]];
    }
    let m = run(cfg).metrics.unwrap();
    assert!(m.wall_collisions > 0, "the 0.8 m line must hit the 0.6 m wide section");
    assert!(m.min_clearance_m < 0.0);
}

#[test]
fn communication_figures() {
    let nine = Scenario::new(builtin("circle_9").unwrap()).unwrap();
    let c = nine.communication();
    assert!((c.ratio - 2.0 / 27.0).abs() < 1e-15);
    assert_eq!(c.linkage_server_load, 5);
    let five = Scenario::new(builtin("circle_5").unwrap()).unwrap();
    assert_eq!(five.communication().linkage_server_load, 3);
    let vs = run_builtin("gallery_virtual_structure").metrics.unwrap();
    assert_eq!(vs.max_server_load, 9);
    let vl = run_builtin("gallery_2link").metrics.unwrap();
    assert_eq!(vl.reconfigurations, vs.reconfigurations);
    assert_eq!(vl.bits_broadcast * 27, vs.bits_broadcast * 2);
    // k = N: every agent its own link server (links of 2 agents sharing joints need N − 1
    // links, so compare the closed form directly).
    let full = vl_gym::sim::communication::Communication::new(9, 9, 2, &Default::default());
    assert!((full.ratio - 1.0 / 3.0).abs() < 1e-15);
    assert_eq!(vl.dof, 4);
}

#[test]
fn virtual_structure_passes_the_gallery_too() {
    let m = run_builtin("gallery_virtual_structure").metrics.unwrap();
    assert_eq!(m.wall_collisions + m.agent_collisions, 0);
    assert!(m.tracking_error_max_after_settle_m <= 1e-3);
}

#[test]
fn same_seed_same_run() {
    let a = run_builtin("circle_9");
    let b = run_builtin("circle_9");
    assert_eq!(a.positions, b.positions);
    let mut cfg = builtin("circle_9").unwrap();
    cfg.seed += 1;
    assert_ne!(a.positions, run(cfg).positions);
}

#[test]
fn every_robot_model_tracks_the_paper_circle() {
    // The circle from a random start, flown by each model through its own local controller.
    let mut errors = vec![];
    for model in ["single_integrator", "double_integrator", "unicycle"] {
        let mut cfg = builtin("circle_9").unwrap();
        cfg.agents = vl_gym::error::from_json(&format!(r#"{{"model": "{model}"}}"#), "agents").unwrap();
        let tr = run(cfg);
        assert!(tr.positions.iter().all(|x| x.is_finite()), "{model}");
        errors.push((model, max_from(&tr, &tr.tracking_max, 5.0)));
    }
    // Measured: 4e-15 m (single integrator: the feed-forward is exact), 2.2e-3 m (double
    // integrator: a velocity loop behind the position loop), 3.9e-6 m (unicycle: its look-ahead
    // point moves as a single integrator once turned, within its turn-rate limit).
    for ((model, e), bound) in errors.iter().zip([1e-6, 5e-3, 1e-4]) {
        assert!(*e <= bound, "{model}: tracking {e} m after 5 s");
    }
}
