//! L formations of one linkage advanced together, one f64 lane per formation (structure of
//! arrays): the control period of [`Controller::step`](crate::sim::controller::Controller::step)
//! in its common case (every agent seen and the planner's joint angles heard, the linkage
//! fit, formation feedback, placeholders, the local controller) and the single integrator.
//!
//! Each lane runs the scalar code's arithmetic operation for operation, in the same order, so
//! its results are bit-identical to the scalar path's; the loops over lanes are what the
//! compiler turns into SIMD. What has no lane form (sine, cosine, arctangent, the held-back
//! pose of a lead-limited lane) runs per lane as the scalar code does.

// Lane loops index several arrays with one lane index.
#![allow(clippy::needless_range_loop)]

use crate::sim::controller::ControllerConfig;
use crate::sim::geometry::Pose2;
use crate::sim::linkage::Linkage;
use std::f64::consts::PI;

/// One value per lane.
pub type Lane<const L: usize> = [f64; L];

/// A pose per lane, as [`Pose2`] holds it: origin (m), cosine and sine of the attitude.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Poses<const L: usize> {
    /// Origin, x (m).
    pub x: Lane<L>,
    /// Origin, y (m).
    pub y: Lane<L>,
    /// Cosine of the attitude.
    pub c: Lane<L>,
    /// Sine of the attitude.
    pub s: Lane<L>,
}

impl<const L: usize> Default for Poses<L> {
    fn default() -> Self {
        Self::splat(Pose2::IDENTITY)
    }
}

impl<const L: usize> Poses<L> {
    /// The same pose in every lane.
    pub fn splat(p: Pose2) -> Self {
        let (c, s) = p.cos_sin();
        Self { x: [p.x; L], y: [p.y; L], c: [c; L], s: [s; L] }
    }

    /// Lane `l`'s pose.
    #[inline(always)]
    pub fn get(&self, l: usize) -> Pose2 {
        Pose2::from_cos_sin(self.x[l], self.y[l], self.c[l], self.s[l])
    }

    /// Sets lane `l`'s pose.
    #[inline(always)]
    pub fn set(&mut self, l: usize, p: Pose2) {
        (self.c[l], self.s[l]) = p.cos_sin();
        (self.x[l], self.y[l]) = (p.x, p.y);
    }

    /// [`Pose2::apply`] of the body point `(bx, by)`, shared by every lane.
    #[inline(always)]
    fn apply(&self, bx: f64, by: f64) -> (Lane<L>, Lane<L>) {
        let (mut x, mut y) = ([0.0; L], [0.0; L]);
        for l in 0..L {
            x[l] = self.x[l] + self.c[l] * bx - self.s[l] * by;
            y[l] = self.y[l] + self.s[l] * bx + self.c[l] * by;
        }
        (x, y)
    }

    /// [`Pose2::compose`] lane by lane.
    #[inline(always)]
    fn compose(&self, o: &Poses<L>) -> Poses<L> {
        let mut r = Poses::default();
        for l in 0..L {
            r.x[l] = self.x[l] + self.c[l] * o.x[l] - self.s[l] * o.y[l];
            r.y[l] = self.y[l] + self.s[l] * o.x[l] + self.c[l] * o.y[l];
            r.c[l] = self.c[l] * o.c[l] - self.s[l] * o.s[l];
            r.s[l] = self.s[l] * o.c[l] + self.c[l] * o.s[l];
        }
        r
    }
}

/// The controller's constants, as [`Controller`](crate::sim::controller::Controller) derives them.
#[derive(Clone, Copy, Debug)]
pub struct LaneGains {
    kp: f64,
    max_lead_m: f64,
    max_lead_rad: f64,
    cos_max_lead: f64,
}

impl LaneGains {
    /// From a validated controller config.
    pub fn new(cfg: &ControllerConfig) -> Self {
        let (max_lead_rad, cos_max_lead) = cfg.max_lead_turn();
        Self { kp: cfg.kp, max_lead_m: cfg.max_lead_m, max_lead_rad, cos_max_lead }
    }
}

/// The state of L formations of one linkage, lane `l` being formation `l`. Allocated once.
#[derive(Clone, Debug)]
pub struct LaneBlock<const L: usize> {
    /// Agent positions (m), x and y, one row per agent.
    pub px: Vec<Lane<L>>,
    /// See `px`.
    pub py: Vec<Lane<L>>,
    /// Commanded velocities of the last period (m/s).
    pub ux: Vec<Lane<L>>,
    /// See `ux`.
    pub uy: Vec<Lane<L>>,
    /// Placeholders of the last period (m).
    pub pdx: Vec<Lane<L>>,
    /// See `pdx`.
    pub pdy: Vec<Lane<L>>,
    /// Fitted chain frames, one per link, kept between periods for degenerate fits.
    pub links: Vec<Poses<L>>,
    /// Fitted linkage pose.
    pub fitted: Poses<L>,
    /// Commanded linkage pose of the last period.
    pub commanded: Poses<L>,
    /// Whether the formation feedback held the commanded pose back in the last period.
    pub limited: [bool; L],
    // Scratch. `rel` holds the shape's relative frames, `rel_next` and `nd*` the frames and
    // placeholders one step ahead, valid in lane l for the pose `key` and shape `key_theta`
    // when `keyed[l]` (the scalar controller's look-ahead cache, lane by lane).
    ndx: Vec<Lane<L>>,
    ndy: Vec<Lane<L>>,
    rel: Vec<Poses<L>>,
    rel_next: Vec<Poses<L>>,
    frames: Vec<Poses<L>>,
    key: Poses<L>,
    key_theta: Vec<Lane<L>>,
    keyed: [bool; L],
}

impl<const L: usize> LaneBlock<L> {
    /// A block for formations of `linkage`, every value zero.
    pub fn new(linkage: &Linkage) -> Self {
        let (n, k) = (linkage.n_agents(), linkage.k());
        let rows = vec![[0.0; L]; n];
        Self {
            px: rows.clone(),
            py: rows.clone(),
            ux: rows.clone(),
            uy: rows.clone(),
            pdx: rows.clone(),
            pdy: rows.clone(),
            ndx: rows.clone(),
            ndy: rows,
            links: vec![Poses::default(); k],
            fitted: Poses::default(),
            commanded: Poses::default(),
            limited: [false; L],
            rel: vec![Poses::default(); k],
            rel_next: vec![Poses::default(); k],
            frames: vec![Poses::default(); k],
            key: Poses::default(),
            key_theta: vec![[0.0; L]; linkage.n_joints()],
            keyed: [false; L],
        }
    }

    /// Forgets the look-ahead of the last period, as
    /// [`Controller::forget_lookahead`](crate::sim::controller::Controller::forget_lookahead) does.
    pub fn forget_lookahead(&mut self) {
        self.keyed = [false; L];
    }

    /// One control period of every lane: [`Controller::step`](crate::sim::controller::Controller::step)
    /// with perfect sensing, the desired pose and shape `desired`, `theta` (one row per joint,
    /// rad) and the same one step `dt` (s) later for the feed-forward; writes `ux`, `uy`.
    #[allow(clippy::too_many_arguments)] // the period's inputs, as Controller::step takes them
    #[inline(always)] // into the lane step compiled for each instruction set
    pub fn control(
        &mut self,
        lk: &Linkage,
        g: &LaneGains,
        desired: &Poses<L>,
        theta: &[Lane<L>],
        desired_next: &Poses<L>,
        theta_next: &[Lane<L>],
        dt: f64,
    ) {
        // The shape's frames: last period's look-ahead where it was for this shape.
        let mut hit = self.keyed;
        for (kt, th) in self.key_theta.iter().zip(theta) {
            for l in 0..L {
                hit[l] &= kt[l] == th[l];
            }
        }
        if hit.iter().all(|&h| h) {
            std::mem::swap(&mut self.rel, &mut self.rel_next);
        } else {
            relative_frames(lk, theta, &mut self.rel);
            for l in (0..L).filter(|&l| hit[l]) {
                for (r, n) in self.rel.iter_mut().zip(&self.rel_next) {
                    r.set(l, n.get(l));
                }
            }
        }
        self.fit_links(lk);
        self.fit_linkage(lk);
        // Formation feedback: the lanes whose desired pose leads too far are held back.
        let (f, d) = (&self.fitted, desired);
        let mut dist = [0.0; L];
        for l in 0..L {
            let (lx, ly) = (d.x[l] - f.x[l], d.y[l] - f.y[l]);
            dist[l] = (lx * lx + ly * ly).sqrt();
            let cos = f.c[l] * d.c[l] + f.s[l] * d.s[l];
            self.limited[l] = dist[l] > g.max_lead_m || cos < g.cos_max_lead;
        }
        self.commanded = *desired;
        for l in (0..L).filter(|&l| self.limited[l]) {
            let (fl, dl) = (f.get(l), d.get(l));
            let lead = dl.origin() - fl.origin();
            let o = fl.origin() + lead * (g.max_lead_m / dist[l]).min(1.0);
            let turn = fl.angle_to(&dl);
            let turn = turn * (g.max_lead_rad / turn.abs()).min(1.0);
            self.commanded.set(l, fl.compose(&Pose2::rotation(turn)).with_origin(o));
        }
        // The placeholders: last period's look-ahead where it asked for this pose.
        for l in 0..L {
            hit[l] &= self.key.get(l) == self.commanded.get(l);
        }
        if hit.iter().all(|&h| h) {
            std::mem::swap(&mut self.pdx, &mut self.ndx);
            std::mem::swap(&mut self.pdy, &mut self.ndy);
        } else {
            place(lk, &self.commanded, &self.rel, &mut self.frames, &mut self.pdx, &mut self.pdy);
            for l in (0..L).filter(|&l| hit[l]) {
                for i in 0..self.pdx.len() {
                    (self.pdx[i][l], self.pdy[i][l]) = (self.ndx[i][l], self.ndy[i][l]);
                }
            }
        }
        // The look-ahead, for the feed-forward of the lanes not held back.
        relative_frames(lk, theta_next, &mut self.rel_next);
        place(lk, desired_next, &self.rel_next, &mut self.frames, &mut self.ndx, &mut self.ndy);
        self.key = *desired_next;
        for (kt, th) in self.key_theta.iter_mut().zip(theta_next) {
            *kt = *th;
        }
        self.keyed = self.limited.map(|held| !held);
        let kp = g.kp;
        let held = self.limited;
        for i in 0..self.px.len() {
            let (px, py, pdx, pdy) = (self.px[i], self.py[i], self.pdx[i], self.pdy[i]);
            let (ndx, ndy) = (self.ndx[i], self.ndy[i]);
            let (mut ux, mut uy) = ([0.0; L], [0.0; L]);
            for l in 0..L {
                let (fbx, fby) = (kp * (pdx[l] - px[l]), kp * (pdy[l] - py[l]));
                let (ffx, ffy) = ((ndx[l] - pdx[l]) / dt + fbx, (ndy[l] - pdy[l]) / dt + fby);
                ux[l] = if held[l] { fbx } else { ffx };
                uy[l] = if held[l] { fby } else { ffy };
            }
            (self.ux[i], self.uy[i]) = (ux, uy);
        }
    }

    /// The largest agent-to-placeholder distance of each lane (m).
    #[inline(always)]
    pub fn tracking(&self) -> Lane<L> {
        let mut worst = [0.0f64; L];
        for (((px, py), pdx), pdy) in self.px.iter().zip(&self.py).zip(&self.pdx).zip(&self.pdy) {
            for l in 0..L {
                let (dx, dy) = (px[l] - pdx[l], py[l] - pdy[l]);
                worst[l] = worst[l].max(dx * dx + dy * dy);
            }
        }
        worst.map(f64::sqrt)
    }

    /// One explicit-Euler step of `dt` (s) of single integrators at the commanded velocities.
    #[inline(always)]
    pub fn integrate(&mut self, dt: f64) {
        for (p, u) in self.px.iter_mut().zip(&self.ux).chain(self.py.iter_mut().zip(&self.uy)) {
            let (mut q, v) = (*p, *u);
            for l in 0..L {
                q[l] += dt * v[l];
            }
            *p = q;
        }
    }

    /// Stage A ([`Linkage::fit_links`]): each chain frame fitted to its agents (a row of
    /// body points), kept where the fit is degenerate.
    #[inline(always)]
    fn fit_links(&mut self, lk: &Linkage) {
        for (link, frame) in lk.links().iter().zip(self.links.iter_mut()) {
            let a = &link.agents;
            let (q0x, q0y) = (self.px[a[0]], self.py[a[0]]);
            let (mut sx, mut sy, mut tx, mut ty, mut qq) = ([0.0; L], [0.0; L], [0.0; L], [0.0; L], [0.0; L]);
            for (m, &agent) in a.iter().enumerate().skip(1) {
                let mf = m as f64;
                let (wx, wy) = (self.px[agent], self.py[agent]);
                for l in 0..L {
                    let (qx, qy) = (wx[l] - q0x[l], wy[l] - q0y[l]);
                    sx[l] += qx;
                    sy[l] += qy;
                    tx[l] += mf * qx;
                    ty[l] += mf * qy;
                    qq[l] += qx * qx + qy * qy;
                }
            }
            let nf = a.len() as f64;
            let mid = 0.5 * (nf - 1.0);
            let body = nf * (nf * nf - 1.0) / 12.0;
            let (mut vx, mut vy, mut spread2, mut cqx, mut cqy) = ([0.0; L], [0.0; L], [0.0; L], [0.0; L], [0.0; L]);
            for l in 0..L {
                let (mx, my) = (sx[l] / nf, sy[l] / nf);
                (vx[l], vy[l]) = (tx[l] - mid * sx[l], ty[l] - mid * sy[l]);
                spread2[l] = body * (qq[l] - nf * (mx * mx + my * my)).max(0.0);
                (cqx[l], cqy[l]) = (mx + q0x[l], my + q0y[l]);
            }
            solve(vx, vy, spread2, ([mid * link.spacing; L], [0.0; L]), (cqx, cqy), frame);
        }
    }

    /// Stage B ([`Linkage::fit_linkage_from`]): the linkage pose through the tetrahedra's
    /// planar vertices; kept where degenerate.
    #[inline(always)]
    fn fit_linkage(&mut self, lk: &Linkage) {
        let (r0, f0) = (&self.rel[0], &self.links[0]);
        let (b0x, b0y, q0x, q0y) = (r0.x, r0.y, f0.x, f0.y);
        let z = [0.0; L];
        let (mut total, mut sbx, mut sby, mut sqx, mut sqy) = (z, z, z, z, z);
        let (mut dot, mut cross, mut bb, mut qq) = (z, z, z, z);
        for (r, f) in self.rel.iter().zip(&self.links).take(lk.k()) {
            let (r, f) = (*r, *f);
            for l in 0..L {
                // The tetrahedron's planar vertices (0, 0), (1, 0), (0, 1) in each frame.
                let (rox, roy, rcx, rcy) = (r.x[l], r.y[l], r.c[l], r.s[l]);
                let (fox, foy, fcx, fcy) = (f.x[l], f.y[l], f.c[l], f.s[l]);
                let pairs = [
                    (rox, roy, fox, foy),
                    (rox + rcx, roy + rcy, fox + fcx, foy + fcy),
                    (rox + -rcy, roy + rcx, fox + -fcy, foy + fcx),
                ];
                for (bx, by, qx, qy) in pairs {
                    let (bx, by, qx, qy) = (bx - b0x[l], by - b0y[l], qx - q0x[l], qy - q0y[l]);
                    total[l] += 1.0;
                    sbx[l] += 1.0 * bx;
                    sby[l] += 1.0 * by;
                    sqx[l] += 1.0 * qx;
                    sqy[l] += 1.0 * qy;
                    dot[l] += 1.0 * (bx * qx + by * qy);
                    cross[l] += 1.0 * (bx * qy - by * qx);
                    bb[l] += 1.0 * (bx * bx + by * by);
                    qq[l] += 1.0 * (qx * qx + qy * qy);
                }
            }
        }
        let (mut d, mut c, mut spread2, mut cb, mut cq) = (z, z, z, (z, z), (z, z));
        for l in 0..L {
            let t = total[l];
            let (cbx, cby, cqx, cqy) = (sbx[l] / t, sby[l] / t, sqx[l] / t, sqy[l] / t);
            d[l] = dot[l] - t * (cbx * cqx + cby * cqy);
            c[l] = cross[l] - t * (cbx * cqy - cby * cqx);
            spread2[l] =
                (bb[l] - t * (cbx * cbx + cby * cby)).max(0.0) * (qq[l] - t * (cqx * cqx + cqy * cqy)).max(0.0);
            (cb.0[l], cb.1[l], cq.0[l], cq.1[l]) = (cbx + b0x[l], cby + b0y[l], cqx + q0x[l], cqy + q0y[l]);
        }
        solve(d, c, spread2, cb, cq, &mut self.fitted);
    }
}

/// The rigid fit's last step lane by lane (`rotation_and_shift` of geometry.rs): the pose
/// whose rotation has the direction `(dot, cross)` and carries `cb` onto `cq`, written into
/// `out` where it is defined (the lanes with a degenerate fit keep theirs).
#[inline(always)]
fn solve<const L: usize>(
    dot: Lane<L>,
    cross: Lane<L>,
    spread2: Lane<L>,
    cb: (Lane<L>, Lane<L>),
    cq: (Lane<L>, Lane<L>),
    out: &mut Poses<L>,
) {
    let mut p = *out;
    for l in 0..L {
        let h2 = dot[l] * dot[l] + cross[l] * cross[l];
        let ok = spread2[l] > 0.0 && !(h2 <= 1e-24 * spread2[l]);
        let h = h2.sqrt();
        let (c, s) = (dot[l] / h, cross[l] / h);
        let (bx, by) = (cb.0[l], cb.1[l]);
        let (tx, ty) = (cq.0[l] - (c * bx - s * by), cq.1[l] - (s * bx + c * by));
        p.x[l] = if ok { tx } else { p.x[l] };
        p.y[l] = if ok { ty } else { p.y[l] };
        p.c[l] = if ok { c } else { p.c[l] };
        p.s[l] = if ok { s } else { p.s[l] };
    }
    *out = p;
}

/// [`Linkage::relative_frames`] of every lane's joint angles `theta` (one row per joint).
#[inline(always)]
fn relative_frames<const L: usize>(lk: &Linkage, theta: &[Lane<L>], out: &mut [Poses<L>]) {
    let links = lk.links();
    let mut frame = Poses::splat(lk.first_frame());
    out[0] = frame;
    for j in 1..links.len() {
        let mut joint = Poses::default();
        for l in 0..L {
            joint.set(l, Pose2::new(links[j - 1].length, 0.0, theta[j - 1][l] - PI));
        }
        frame = frame.compose(&joint);
        out[j] = frame;
    }
}

/// [`Linkage::link_frames_from`] then [`Linkage::placeholders_from_frames`]: the placeholders
/// of every lane's formation at `base` with relative frames `rel`, into `(x, y)`.
#[inline(always)]
fn place<const L: usize>(
    lk: &Linkage,
    base: &Poses<L>,
    rel: &[Poses<L>],
    frames: &mut [Poses<L>],
    x: &mut [Lane<L>],
    y: &mut [Lane<L>],
) {
    for (f, r) in frames.iter_mut().zip(rel) {
        *f = base.compose(r);
    }
    for (link, frame) in lk.links().iter().zip(frames.iter()) {
        for (&a, b) in link.agents.iter().zip(&link.body) {
            (x[a], y[a]) = frame.apply(b.x, b.y);
        }
    }
}
