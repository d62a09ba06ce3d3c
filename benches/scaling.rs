//! How the simulator scales: `cargo bench --bench scaling [-- --json FILE]`. Every row is
//! measured in this run; `--json` also writes sections 1 and 2 for plotting
//! (`python benches/plot_scaling.py FILE`).
//!
//! 1. One control period (fit, feedback, placeholders, u, Euler step) against N, links of 5.
//! 2. The same at N = 1001 against the number of links k.
//! 3. The paper's claim that the linkage fit runs k times faster than the virtual structure's:
//!    the whole-body fit (k = 1) against the two-stage fit done serially, its critical path
//!    (the slowest link's fit plus stage B, what k parallel link servers would take), and
//!    stage A on a 2-thread rayon pool.

use rayon::prelude::*;
use serde_json::json;
use std::hint::black_box;
use vl_gym::sim::controller::{Controller, ControllerConfig};
use vl_gym::sim::disturbances::Sensed;
use vl_gym::sim::geometry::{Pose2, Vec2, rigid_fit_by, rigid_fit_row};
use vl_gym::sim::linkage::{Linkage, LinkageConfig};

#[path = "common.rs"]
mod common;
use common::per_call;

fn chain(n: usize, per_link: usize) -> Linkage {
    Linkage::new(&LinkageConfig::uniform(n, (n - 1) / (per_link - 1), 0.1).unwrap()).unwrap()
}

fn in_formation(l: &Linkage) -> (Vec<Vec2>, Vec<f64>) {
    let theta = vec![std::f64::consts::PI - 0.05; l.n_joints()];
    let mut frames = vec![Pose2::IDENTITY; l.k()];
    let mut p = vec![Vec2::zeros(); l.n_agents()];
    l.link_frames(&Pose2::new(0.0, 0.0, 0.3), &theta, &mut frames);
    l.placeholders_from_frames(&frames, &mut p);
    // A little off the placeholders, so the fits have work to do.
    for (i, q) in p.iter_mut().enumerate() {
        *q += 1e-3 * Vec2::new((i as f64 * 1.7).sin(), (i as f64 * 2.3).cos());
    }
    (p, theta)
}

fn control_period(l: Linkage) -> f64 {
    let (mut p, theta) = in_formation(&l);
    let n = l.n_agents();
    let mut ctrl = Controller::new(l, ControllerConfig::default(), &p);
    let mut u = vec![Vec2::zeros(); n];
    let mut k = 0u64;
    per_call(0.3, || {
        let x = 0.002 * k as f64;
        let (now, next) = (Pose2::new(x, 0.0, 0.3), Pose2::new(x + 0.002, 0.0, 0.3));
        ctrl.step(&Sensed::perfect(black_box(&p)), &now, &theta, &next, &theta, 0.01, &mut u);
        for (q, v) in p.iter_mut().zip(&u) {
            *q += 0.01 * v;
        }
        k += 1;
    })
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let json =
        args.iter().position(|a| a == "--json").map(|i| args.get(i + 1).expect("--json needs a file name").clone());
    println!("1. control period against N (links of 5 agents)");
    println!("{:>8} {:>6} {:>14} {:>16}", "N", "k", "period (us)", "per agent (ns)");
    let (mut by_n, mut per_agent) = (Vec::new(), Vec::new());
    for n in [9, 33, 101, 301, 1001, 3001, 10001] {
        let l = chain(n, 5);
        let k = l.k();
        let t = control_period(l);
        by_n.push(json!({"n": n, "k": k, "period_us": 1e6 * t}));
        per_agent.push(t / n as f64);
        println!("{n:>8} {k:>6} {:>14.2} {:>16.1}", 1e6 * t, 1e9 * t / n as f64);
    }
    let (lo, hi) = per_agent.iter().fold((f64::INFINITY, 0.0f64), |(a, b), &x| (a.min(x), b.max(x)));
    println!("per-agent cost max/min over N = 9..10001: {:.2}x", hi / lo);

    println!("\n2. control period against k at N = 1001");
    println!("{:>8} {:>10} {:>14}", "k", "link size", "period (us)");
    let mut by_k = Vec::new();
    for per_link in [1001, 501, 101, 51, 11, 5, 3] {
        let l = chain(1001, per_link);
        let k = l.k();
        let t = control_period(l);
        by_k.push(json!({"k": k, "link_size": per_link, "period_us": 1e6 * t}));
        println!("{k:>8} {per_link:>10} {:>14.2}", 1e6 * t);
    }
    if let Some(path) = json {
        let text = serde_json::to_string_pretty(&json!({"by_n": by_n, "by_k_at_n_1001": by_k})).unwrap();
        std::fs::write(&path, text + "\n").unwrap_or_else(|e| panic!("cannot write {path}: {e}"));
    }

    println!("\n3. fitting: virtual structure (k = 1) against the linkage's two stages");
    println!(
        "{:>8} {:>6} {:>12} {:>12} {:>14} {:>14} {:>10}",
        "N", "k", "VS (us)", "VL (us)", "crit. path", "A on 2 thr", "VS/crit"
    );
    let pool = rayon::ThreadPoolBuilder::new().num_threads(2).build().unwrap();
    for (n, per_link) in [(9, 5), (101, 11), (1001, 101), (1001, 11), (10001, 1001), (10001, 101)] {
        let l = chain(n, per_link);
        let (p, theta) = in_formation(&l);
        let mut rel = vec![Pose2::IDENTITY; l.k()];
        let mut frames = vec![Pose2::IDENTITY; l.k()];
        // Virtual structure: one rigid fit over every agent against the whole shape.
        let mut body = vec![Vec2::zeros(); n];
        l.link_frames(&Pose2::IDENTITY, &theta, &mut frames);
        l.placeholders_from_frames(&frames, &mut body);
        let vs = per_call(0.2, || {
            black_box(rigid_fit_by(n, |i| (body[i], p[i], 1.0)));
        });
        let vl = per_call(0.2, || {
            l.fit_links(black_box(&p), &mut frames);
            black_box(l.fit_linkage(&frames, &theta, &mut rel, Pose2::IDENTITY));
        });
        // Critical path: the slowest link's stage-A fit, then stage B.
        let links = l.links();
        let slowest = links
            .iter()
            .map(|link| {
                per_call(0.05, || {
                    black_box(rigid_fit_row(link.agents.len(), link.spacing, |m| p[link.agents[m]]));
                })
            })
            .fold(0.0f64, f64::max);
        l.fit_links(&p, &mut frames);
        let stage_b = per_call(0.05, || {
            black_box(l.fit_linkage(&frames, &theta, &mut rel, Pose2::IDENTITY));
        });
        let crit = slowest + stage_b;
        let par = per_call(0.2, || {
            pool.install(|| {
                frames.par_iter_mut().zip(links.par_iter()).with_min_len(8).for_each(|(f, link)| {
                    if let Some(x) = rigid_fit_row(link.agents.len(), link.spacing, |m| p[link.agents[m]]) {
                        *f = x;
                    }
                });
            });
            black_box(l.fit_linkage(&frames, &theta, &mut rel, Pose2::IDENTITY));
        });
        println!(
            "{n:>8} {:>6} {:>12.2} {:>12.2} {:>14.3} {:>14.2} {:>10.1}",
            l.k(),
            1e6 * vs,
            1e6 * vl,
            1e6 * crit,
            1e6 * par,
            vs / crit
        );
    }
}
