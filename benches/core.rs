//! Core timings without Python: `cargo bench --bench core`. Each row is measured in this run.
//! (Issue-level comparisons against Gymnasium live in `benches/compare.py`.)

use rand::{RngExt, SeedableRng, rngs::StdRng};
use std::hint::black_box;
use vl_gym::sim::disturbances::Sensed;
use vl_gym::sim::geometry::{Pose2, Vec2, rigid_fit};
use vl_gym::task::config::EnvConfig;
use vl_gym::task::env::{GalleryEnv, INFO_KEYS};
use vl_gym::task::vec_env::{AutoresetMode, Outputs, VecEnv};

#[path = "common.rs"]
mod common;

/// Prints and returns the rate of `f`, which does `per` units of work per call.
fn time<F: FnMut()>(label: &str, per: f64, unit: &str, f: F) -> f64 {
    let s = common::per_call(0.5, f) / per;
    println!("{label:<48} {:>12.0} {unit}/s  ({:.3} us each)", 1.0 / s, 1e6 * s);
    1.0 / s
}

fn main() {
    let mut rng = StdRng::seed_from_u64(0);
    let body: Vec<Vec2> = (0..5).map(|i| Vec2::new(0.1 * i as f64, 0.0)).collect();
    let pose = Pose2::new(1.0, 2.0, 0.3);
    let world: Vec<Vec2> = body.iter().map(|b| pose.apply(*b)).collect();
    time("rigid fit, 5 points", 1.0, "fits", || {
        black_box(rigid_fit(black_box(&body), black_box(&world), None));
    });

    // One control period of the paper's 9-agent linkage, in formation, moving straight.
    let linkage =
        vl_gym::sim::linkage::Linkage::new(&vl_gym::sim::linkage::LinkageConfig::uniform(9, 2, 0.1).unwrap()).unwrap();
    let theta = [std::f64::consts::PI];
    let mut frames = [Pose2::IDENTITY; 2];
    let mut positions = [Vec2::zeros(); 9];
    let start = Pose2::new(0.0, 0.0, std::f64::consts::FRAC_PI_2);
    linkage.link_frames(&start, &theta, &mut frames);
    linkage.placeholders_from_frames(&frames, &mut positions);
    let mut ctrl = vl_gym::sim::controller::Controller::new(linkage, Default::default(), &positions);
    let mut u = [Vec2::zeros(); 9];
    let mut k = 0u64;
    time("control period, 9 agents in 2 links", 1.0, "periods", || {
        let x = 0.002 * k as f64;
        let (now, next) = (Pose2::new(x, 0.0, start.theta()), Pose2::new(x + 0.002, 0.0, start.theta()));
        ctrl.step(&Sensed::perfect(black_box(&positions)), &now, &theta, &next, &theta, 0.01, &mut u);
        for (p, v) in positions.iter_mut().zip(&u) {
            *p += 0.01 * v;
        }
        k += 1;
    });

    let mut env = GalleryEnv::new(EnvConfig::default(), Some(1)).unwrap();
    let (mut o, mut i) = (vec![0.0f32; env.observation_dim()], vec![0.0; INFO_KEYS.len()]);
    env.reset(Some(1), None, &mut o, &mut i);
    let action = [0.0f32, 0.0, 0.0, 0.0];
    time("single env step (frame_skip 10), straight", 1.0, "steps", || {
        let r = env.step(&action, &mut o, &mut i).unwrap();
        if r.terminated || r.truncated {
            env.reset(None, None, &mut o, &mut i);
        }
    });

    time("single env reset (new random gallery)", 1.0, "resets", || {
        env.reset(None, None, &mut o, &mut i);
    });
    let mut a = [0.0f32; 4];
    time("single env step, random actions", 1.0, "steps", || {
        a.iter_mut().for_each(|x| *x = rng.random_range(-1.0..1.0));
        let r = env.step(&a, &mut o, &mut i).unwrap();
        if r.terminated || r.truncated {
            env.reset(None, None, &mut o, &mut i);
        }
    });

    for threads in [1, 2] {
        let b = 1024;
        let mut v = VecEnv::new(&EnvConfig::default(), b, threads, AutoresetMode::SameStep).unwrap();
        let ad = v.action_dim();
        let mut out = Outputs::new(&v);
        v.reset(&(0..b as u64).map(Some).collect::<Vec<_>>(), None, None, &mut out.obs, &mut out.info).unwrap();
        let actions: Vec<Vec<f32>> =
            (0..64).map(|_| (0..b * ad).map(|_| rng.random_range(-1.0..1.0)).collect()).collect();
        let mut k = 0;
        time(&format!("vec env B={b}, random actions, {threads} thread(s)"), b as f64, "env steps", || {
            k = (k + 1) % actions.len();
            v.step(&actions[k], out.buffers()).unwrap();
        });
    }
}
