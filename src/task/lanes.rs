//! An env step's simulator steps, written once for one env and for groups of up to
//! [`LANES`] envs of one task: each simulator step advances the references, asks each env's
//! disturbances what its link servers sense, runs one control period of every lane
//! ([`LaneBlock::control`]) and moves the agents through the disturbances and the robot model.
//! A single env is a group of one; a group is bit-identical to stepping its envs alone. The
//! rest of an env step (action, collisions, reward, observation) is the env's.

// Lane loops index several arrays with one lane index.
#![allow(clippy::needless_range_loop)]

use crate::sim::agents::Robots;
use crate::sim::controller::{Controller, Gains, LaneBlock, Sensing};
use crate::sim::disturbances::Disturbances;
use crate::sim::geometry::{Pose2, Vec2, wrap_angle};
use crate::sim::lanes::{Lane, Poses};
use crate::sim::schedules::{attitude_from_heading, heading_from_attitude};
use crate::task::env::Task;
use crate::task::spec::Command;
use rand::rngs::StdRng;
use std::cell::RefCell;
use std::f64::consts::PI;

/// Envs per group: four f64 lanes fill a 256-bit register.
pub const LANES: usize = 4;

/// What an env's simulator steps read and change.
pub(crate) struct Kinematics<'a> {
    /// The agents' positions (m) and the velocities they were last given (m/s).
    pub positions: &'a mut [Vec2],
    pub u: &'a mut [Vec2],
    pub ctrl: &'a mut Controller,
    pub dist: &'a mut Disturbances,
    pub robots: &'a mut Robots,
    pub rng: &'a mut StdRng,
    /// The reference: tip position (m), heading (rad), joint angles (rad).
    pub position: &'a mut Vec2,
    pub heading: &'a mut f64,
    pub theta: &'a mut [f64],
    /// What this step's action commands.
    pub cmd: &'a Command,
    /// Simulator steps before this env step (the disturbances' clock).
    pub periods_done: usize,
}

/// A thread's scratch for groups of `L` envs, sized for one linkage.
struct Scratch<const L: usize> {
    block: LaneBlock<L>,
    theta: Vec<Lane<L>>,
    theta_next: Vec<Lane<L>>,
    rates: Vec<Lane<L>>,
    shape: (usize, usize),
}

thread_local! {
    static ONE: RefCell<Option<Scratch<1>>> = const { RefCell::new(None) };
    static GROUP: RefCell<Option<Scratch<LANES>>> = const { RefCell::new(None) };
}

/// The simulator steps of one env's step; returns the largest tracking error (m).
pub(crate) fn periods_one(task: &Task, env: Kinematics) -> f64 {
    ONE.with(|cell| run(task, scratch(task, &mut cell.borrow_mut()), &mut [Some(env)])[0])
}

/// The simulator steps of an env step of each env in `envs` (`None`: not stepped), up to
/// [`LANES`] envs of one task; returns each one's largest tracking error (m). Two or more
/// run as lanes; a lone one runs alone, as the other lanes would only repeat it.
pub(crate) fn periods(task: &Task, envs: [Option<Kinematics>; LANES]) -> [f64; LANES] {
    let mut tracking = [0.0; LANES];
    if envs.iter().filter(|e| e.is_some()).count() < 2 {
        for (l, env) in envs.into_iter().enumerate() {
            if let Some(env) = env {
                tracking[l] = periods_one(task, env);
            }
        }
        return tracking;
    }
    let mut envs = envs;
    GROUP.with(|cell| run(task, scratch(task, &mut cell.borrow_mut()), &mut envs))
}

/// The thread's scratch in `cell`, made for `task`'s linkage.
fn scratch<'a, const L: usize>(task: &Task, cell: &'a mut Option<Scratch<L>>) -> &'a mut Scratch<L> {
    let lk = &task.linkage;
    let shape = (lk.n_agents(), lk.k());
    match cell {
        Some(s) if s.shape == shape => {}
        _ => {
            *cell = Some(Scratch {
                block: LaneBlock::new(lk),
                theta: vec![[PI; L]; lk.n_joints()],
                theta_next: vec![[PI; L]; lk.n_joints()],
                rates: vec![[0.0; L]; lk.n_joints()],
                shape,
            })
        }
    }
    cell.as_mut().expect("made above")
}

fn run<const L: usize>(task: &Task, sc: &mut Scratch<L>, envs: &mut [Option<Kinematics>; L]) -> [f64; L] {
    #[cfg(target_arch = "x86_64")]
    if use_avx2() {
        // SAFETY: the CPU has AVX2 (checked by `use_avx2`).
        return unsafe { run_avx2(task, sc, envs) };
    }
    run_lanes(task, sc, envs)
}

/// Whether the AVX2 build of the simulator steps runs: the CPU has AVX2 and `VL_GYM_NO_AVX2`
/// is unset (valgrind, which counts instructions, lacks some AVX encodings). Read once.
#[cfg(target_arch = "x86_64")]
fn use_avx2() -> bool {
    static ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ON.get_or_init(|| std::arch::is_x86_feature_detected!("avx2") && std::env::var_os("VL_GYM_NO_AVX2").is_none())
}

/// [`run_lanes`] compiled for AVX2: four f64 lanes per instruction. The same operations in
/// the same order as the baseline build (no fused multiply-add), so the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run_avx2<const L: usize>(task: &Task, sc: &mut Scratch<L>, envs: &mut [Option<Kinematics>; L]) -> [f64; L] {
    run_lanes(task, sc, envs)
}

#[inline(always)]
fn run_lanes<const L: usize>(task: &Task, sc: &mut Scratch<L>, envs: &mut [Option<Kinematics>; L]) -> [f64; L] {
    let (cfg, lk) = (&task.cfg, &task.linkage);
    let live = envs.each_ref().map(Option::is_some);
    let first = (0..L).find(|&l| live[l]).expect("a live env");
    let (dt, theta_min) = (cfg.dt, task.theta_min);
    // Undisturbed single integrators: the agents live in the block through the env step.
    let ideal = task.undisturbed;
    let gains = Gains::new(&cfg.controller);
    let b = &mut sc.block;
    b.forget_lookahead();
    // The other lanes repeat the first live env; their results are dropped.
    let src = |l: usize| if live[l] { l } else { first };
    let (mut rx, mut ry, mut rh) = ([0.0; L], [0.0; L], [0.0; L]);
    let (mut speed, mut lateral, mut turn) = ([0.0; L], [0.0; L], [0.0; L]);
    for l in 0..L {
        let e = envs[src(l)].as_ref().expect("live");
        (rx[l], ry[l], rh[l]) = (e.position.x, e.position.y, *e.heading);
        for (j, th) in e.theta.iter().enumerate() {
            sc.theta[j][l] = *th;
            sc.rates[j][l] = e.cmd.joint_rates[j];
        }
        for (i, p) in e.positions.iter().enumerate() {
            (b.px[i][l], b.py[i][l]) = (p.x, p.y);
        }
        b.load(l, e.ctrl);
        (speed[l], lateral[l], turn[l]) = (e.cmd.speed, e.cmd.lateral, e.cmd.turn);
    }
    // The heading turns by the same angle every simulator step of this env step: rotate
    // its direction instead of evaluating sin and cos each time.
    let (mut s, mut c, mut sd, mut cd) = ([0.0; L], [0.0; L], [0.0; L], [0.0; L]);
    let mut now = Poses::default();
    for l in 0..L {
        (s[l], c[l]) = rh[l].sin_cos();
        (sd[l], cd[l]) = (dt * turn[l]).sin_cos();
        now.set(l, pose(rx[l], ry[l], rh[l], &sc.theta, l));
    }
    let mut tracking = [0.0f64; L];
    let mut next = Poses::default();
    for m in 0..cfg.frame_skip {
        let (mut nx, mut ny, mut nh) = ([0.0; L], [0.0; L], [0.0; L]);
        for l in 0..L {
            let v = Vec2::new(c[l] * speed[l] - s[l] * lateral[l], s[l] * speed[l] + c[l] * lateral[l]);
            let p = Vec2::new(rx[l], ry[l]) + dt * v;
            (nx[l], ny[l]) = (p.x, p.y);
            nh[l] = wrap_angle(rh[l] + dt * turn[l]);
            (s[l], c[l]) = (s[l] * cd[l] + c[l] * sd[l], c[l] * cd[l] - s[l] * sd[l]);
        }
        for (j, th) in sc.theta_next.iter_mut().enumerate() {
            for l in 0..L {
                th[l] = (sc.theta[j][l] + dt * sc.rates[j][l]).clamp(theta_min, PI);
            }
        }
        for l in 0..L {
            next.set(l, pose(nx[l], ny[l], nh[l], &sc.theta_next, l));
        }
        if ideal {
            b.control(lk, &gains, &now, &sc.theta, &next, &sc.theta_next, dt, &Sensing::PERFECT);
        } else {
            // What each env's link servers sense now: into the block, the masks by reference.
            let mut sense = Sensing::PERFECT;
            for (l, e) in envs.iter_mut().enumerate() {
                let Some(e) = e else { continue };
                // The joint angles the planner broadcasts now.
                for (j, th) in e.theta.iter_mut().enumerate() {
                    *th = sc.theta[j][l];
                }
                let t = (e.periods_done + m) as f64 * dt;
                let sensed = e.dist.sense(t, e.positions, e.theta, e.rng);
                for (i, p) in sensed.positions.iter().enumerate() {
                    (b.px[i][l], b.py[i][l]) = (p.x, p.y);
                }
                (sense.seen[l], sense.heard[l]) = (sensed.seen, sensed.theta_heard);
            }
            for l in (0..L).filter(|&l| !live[l]) {
                for i in 0..b.px.len() {
                    (b.px[i][l], b.py[i][l]) = (b.px[i][first], b.py[i][first]);
                }
            }
            b.control(lk, &gains, &now, &sc.theta, &next, &sc.theta_next, dt, &sense);
        }
        for l in (0..L).filter(|&l| b.limited[l]) {
            // The agents cannot follow: the reference waits where the linkage was held.
            let held = b.commanded.get(l);
            (nx[l], ny[l]) = (held.x, held.y);
            let t1 = [sc.theta_next.first().map_or(PI, |t| t[l])];
            nh[l] = heading_from_attitude(held.theta(), &t1);
            (s[l], c[l]) = nh[l].sin_cos();
            next.set(l, pose(nx[l], ny[l], nh[l], &sc.theta_next, l));
        }
        if ideal {
            let t = tracking_of(&b.px, &b.py, &b.pdx, &b.pdy);
            for l in 0..L {
                tracking[l] = tracking[l].max(t[l]);
            }
            integrate(&mut b.px, &b.ux, dt);
            integrate(&mut b.py, &b.uy, dt);
        } else {
            for (l, e) in envs.iter_mut().enumerate() {
                let Some(e) = e else { continue };
                let worst = e.positions.iter().enumerate().map(|(i, p)| {
                    let (dx, dy) = (p.x - b.pdx[i][l], p.y - b.pdy[i][l]);
                    dx * dx + dy * dy
                });
                tracking[l] = tracking[l].max(worst.fold(0.0, f64::max).sqrt());
                for (i, u) in e.u.iter_mut().enumerate() {
                    *u = b.u(i, l);
                }
                let t = (e.periods_done + m) as f64 * dt;
                e.dist.apply(t, e.u, e.rng);
                e.robots.advance(e.positions, e.u, dt);
            }
        }
        (rx, ry, rh) = (nx, ny, nh);
        std::mem::swap(&mut sc.theta, &mut sc.theta_next);
        now = next;
    }
    for (l, e) in envs.iter_mut().enumerate() {
        let Some(e) = e else { continue };
        (*e.position, *e.heading) = (Vec2::new(rx[l], ry[l]), rh[l]);
        for (j, th) in e.theta.iter_mut().enumerate() {
            *th = sc.theta[j][l];
        }
        if ideal {
            for (i, (p, u)) in e.positions.iter_mut().zip(e.u.iter_mut()).enumerate() {
                (*p, *u) = (Vec2::new(b.px[i][l], b.py[i][l]), b.u(i, l));
            }
        }
        b.store(l, e.ctrl);
        e.ctrl.forget_lookahead();
    }
    tracking
}

/// The largest agent-to-placeholder distance of each lane (m).
#[inline(always)]
fn tracking_of<const L: usize>(px: &[Lane<L>], py: &[Lane<L>], pdx: &[Lane<L>], pdy: &[Lane<L>]) -> Lane<L> {
    let mut worst = [0.0f64; L];
    for (((px, py), pdx), pdy) in px.iter().zip(py).zip(pdx).zip(pdy) {
        for l in 0..L {
            let (dx, dy) = (px[l] - pdx[l], py[l] - pdy[l]);
            worst[l] = worst[l].max(dx * dx + dy * dy);
        }
    }
    worst.map(f64::sqrt)
}

/// One explicit-Euler step of `dt` (s) of single integrators: `p += dt · u`, lane by lane.
#[inline(always)]
fn integrate<const L: usize>(p: &mut [Lane<L>], u: &[Lane<L>], dt: f64) {
    for (p, u) in p.iter_mut().zip(u) {
        for l in 0..L {
            p[l] += dt * u[l];
        }
    }
}

/// The reference pose of lane `l` (tip at `(x, y)`, `heading`, joint angles `theta[..][l]`)
/// as the env computes it (the attitude depends on the first joint angle only).
fn pose<const L: usize>(x: f64, y: f64, heading: f64, theta: &[Lane<L>], l: usize) -> Pose2 {
    Pose2::new(x, y, attitude_from_heading(heading, &[theta.first().map_or(PI, |t| t[l])]))
}
