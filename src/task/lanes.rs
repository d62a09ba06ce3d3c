//! Lanes of envs stepped together: the simulator steps of up to [`LANES`] envs of one task run
//! as one [`LaneBlock`] (their references, the control period and the integration advance
//! lane by lane); the rest of each env step (action, collisions, reward, observation) runs per
//! env as [`GalleryEnv::step`] does. Bit-identical to stepping each env alone.

// Lane loops index several arrays with one lane index.
#![allow(clippy::needless_range_loop)]

use crate::sim::geometry::{Pose2, Vec2, wrap_angle};
use crate::sim::lanes::{Lane, LaneBlock, LaneGains, Poses};
use crate::sim::schedules::{attitude_from_heading, heading_from_attitude};
use crate::task::env::{GalleryEnv, Task};
use std::cell::RefCell;
use std::f64::consts::PI;

/// Envs per lane block: four f64 lanes fill a 256-bit register.
pub const LANES: usize = 4;

/// A thread's scratch for lane steps, sized for one linkage.
struct Scratch {
    block: LaneBlock<LANES>,
    theta: Vec<Lane<LANES>>,
    theta_next: Vec<Lane<LANES>>,
    rates: Vec<Lane<LANES>>,
    shape: (usize, usize),
}

thread_local! {
    static SCRATCH: RefCell<Option<Scratch>> = const { RefCell::new(None) };
}

/// The simulator steps of an env step for the envs `envs[l]` with `live[l]` (up to [`LANES`]
/// envs of one task, each after [`GalleryEnv::begin_step`]);
/// returns each one's largest tracking error (m), as [`GalleryEnv::step`]'s own loop would.
/// Two or more live envs (of a lane-ready task) run as lanes; a lone one runs alone, as the
/// other lanes would only repeat it. The other envs are left alone.
pub(crate) fn periods(task: &Task, envs: &mut [GalleryEnv], live: &[bool]) -> [f64; LANES] {
    let mut tracking = [0.0; LANES];
    let mut alive = (0..envs.len()).filter(|&l| live[l]);
    match (alive.next(), alive.next()) {
        (None, _) => return tracking,
        (Some(l), None) => {
            tracking[l] = envs[l].periods();
            return tracking;
        }
        _ => {}
    }
    let lk = &task.linkage;
    let shape = (lk.n_agents(), lk.k());
    SCRATCH.with(|cell| {
        let mut cell = cell.borrow_mut();
        let scratch = match cell.as_mut() {
            Some(s) if s.shape == shape => s,
            _ => cell.insert(Scratch {
                block: LaneBlock::new(lk),
                theta: vec![[PI; LANES]; lk.n_joints()],
                theta_next: vec![[PI; LANES]; lk.n_joints()],
                rates: vec![[0.0; LANES]; lk.n_joints()],
                shape,
            }),
        };
        run(task, scratch, envs, live)
    })
}

fn run(task: &Task, sc: &mut Scratch, envs: &mut [GalleryEnv], live: &[bool]) -> [f64; LANES] {
    #[cfg(target_arch = "x86_64")]
    if use_avx2() {
        // SAFETY: the CPU has AVX2 (checked by `use_avx2`).
        return unsafe { run_avx2(task, sc, envs, live) };
    }
    run_lanes(task, sc, envs, live)
}

/// Whether the AVX2 build of the lane step runs: the CPU has AVX2 and `VL_GYM_NO_AVX2` is
/// unset (valgrind, which counts instructions, lacks some AVX encodings). Read once.
#[cfg(target_arch = "x86_64")]
fn use_avx2() -> bool {
    static ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ON.get_or_init(|| std::arch::is_x86_feature_detected!("avx2") && std::env::var_os("VL_GYM_NO_AVX2").is_none())
}

/// [`run_lanes`] compiled for AVX2: four f64 lanes per instruction. The same operations in
/// the same order as the baseline build (no fused multiply-add), so the same bits.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn run_avx2(task: &Task, sc: &mut Scratch, envs: &mut [GalleryEnv], live: &[bool]) -> [f64; LANES] {
    run_lanes(task, sc, envs, live)
}

#[inline(always)]
fn run_lanes(task: &Task, sc: &mut Scratch, envs: &mut [GalleryEnv], live: &[bool]) -> [f64; LANES] {
    let (cfg, lk) = (&task.cfg, &task.linkage);
    let n = envs.len();
    let is_live = |l: usize| l < n && live[l];
    let first = (0..LANES).find(|&l| is_live(l)).expect("two or more live envs");
    let (dt, theta_min) = (cfg.dt, task.theta_min);
    let gains = LaneGains::new(&cfg.controller);
    let b = &mut sc.block;
    b.forget_lookahead();
    // The other lanes repeat the first live env; their results are dropped.
    let src = |l: usize| if is_live(l) { l } else { first };
    let (mut rx, mut ry, mut rh) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
    let (mut speed, mut lateral, mut turn) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
    for l in 0..LANES {
        let e = envs[src(l)].kinematics();
        (rx[l], ry[l], rh[l]) = (e.position.x, e.position.y, *e.heading);
        for (j, th) in e.theta.iter().enumerate() {
            sc.theta[j][l] = *th;
            sc.rates[j][l] = e.cmd.joint_rates[j];
        }
        for (i, p) in e.positions.iter().enumerate() {
            (b.px[i][l], b.py[i][l]) = (p.x, p.y);
        }
        for (f, frame) in b.links.iter_mut().zip(e.ctrl.link_frames()) {
            f.set(l, *frame);
        }
        b.fitted.set(l, e.ctrl.fitted_pose());
        (speed[l], lateral[l], turn[l]) = (e.cmd.speed, e.cmd.lateral, e.cmd.turn);
    }
    let (mut s, mut c, mut sd, mut cd) = ([0.0; LANES], [0.0; LANES], [0.0; LANES], [0.0; LANES]);
    let mut now = Poses::default();
    for l in 0..LANES {
        (s[l], c[l]) = rh[l].sin_cos();
        (sd[l], cd[l]) = (dt * turn[l]).sin_cos();
        now.set(l, pose(rx[l], ry[l], rh[l], &sc.theta, l));
    }
    let mut tracking = [0.0f64; LANES];
    let mut next = Poses::default();
    for _ in 0..cfg.frame_skip {
        let (mut nx, mut ny, mut nh) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
        for l in 0..LANES {
            let v = Vec2::new(c[l] * speed[l] - s[l] * lateral[l], s[l] * speed[l] + c[l] * lateral[l]);
            let p = Vec2::new(rx[l], ry[l]) + dt * v;
            (nx[l], ny[l]) = (p.x, p.y);
            nh[l] = wrap_angle(rh[l] + dt * turn[l]);
            (s[l], c[l]) = (s[l] * cd[l] + c[l] * sd[l], c[l] * cd[l] - s[l] * sd[l]);
        }
        for (j, th) in sc.theta_next.iter_mut().enumerate() {
            for l in 0..LANES {
                th[l] = (sc.theta[j][l] + dt * sc.rates[j][l]).clamp(theta_min, PI);
            }
        }
        for l in 0..LANES {
            next.set(l, pose(nx[l], ny[l], nh[l], &sc.theta_next, l));
        }
        b.control(lk, &gains, &now, &sc.theta, &next, &sc.theta_next, dt);
        for l in (0..LANES).filter(|&l| b.limited[l]) {
            // The agents cannot follow: the reference waits where the linkage was held.
            let held = b.commanded.get(l);
            (nx[l], ny[l]) = (held.x, held.y);
            let t1 = [sc.theta_next.first().map_or(PI, |t| t[l])];
            nh[l] = heading_from_attitude(held.theta(), &t1);
            (s[l], c[l]) = nh[l].sin_cos();
            next.set(l, pose(nx[l], ny[l], nh[l], &sc.theta_next, l));
        }
        let t = b.tracking();
        for l in 0..LANES {
            tracking[l] = tracking[l].max(t[l]);
        }
        b.integrate(dt);
        (rx, ry, rh) = (nx, ny, nh);
        std::mem::swap(&mut sc.theta, &mut sc.theta_next);
        now = next;
    }
    for (l, env) in envs.iter_mut().enumerate().filter(|&(l, _)| is_live(l)) {
        let e = env.kinematics();
        (*e.position, *e.heading) = (Vec2::new(rx[l], ry[l]), rh[l]);
        for (j, th) in e.theta.iter_mut().enumerate() {
            *th = sc.theta[j][l];
        }
        for (i, (p, u)) in e.positions.iter_mut().zip(e.u.iter_mut()).enumerate() {
            (*p, *u) = (Vec2::new(b.px[i][l], b.py[i][l]), Vec2::new(b.ux[i][l], b.uy[i][l]));
        }
        let st = e.ctrl.period_state();
        for (frame, f) in st.link_frames.iter_mut().zip(&b.links) {
            *frame = f.get(l);
        }
        (*st.fitted, *st.commanded, *st.lead_limited) = (b.fitted.get(l), b.commanded.get(l), b.limited[l]);
        for (i, p) in st.placeholders.iter_mut().enumerate() {
            *p = Vec2::new(b.pdx[i][l], b.pdy[i][l]);
        }
    }
    tracking
}

/// The reference pose of lane `l` (tip at `(x, y)`, `heading`, joint angles `theta[..][l]`)
/// as the env computes it (the attitude depends on the first joint angle only).
fn pose<const L: usize>(x: f64, y: f64, heading: f64, theta: &[Lane<L>], l: usize) -> Pose2 {
    Pose2::new(x, y, attitude_from_heading(heading, &[theta.first().map_or(PI, |t| t[l])]))
}
