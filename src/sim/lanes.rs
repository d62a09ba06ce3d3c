//! Lanes: the values of L formations of one linkage side by side, one f64 lane per formation
//! (structure of arrays), and the linkage's primitives in that form: poses, the rigid fits of
//! stage A and stage B, chain frames and placeholders. The control period over lanes is
//! [`LaneBlock`](crate::sim::controller::LaneBlock).
//!
//! Each lane runs the scalar code's arithmetic (geometry.rs, linkage.rs) operation for
//! operation, in the same order, so its results are bit-identical to the scalar functions';
//! the loops over lanes are what the compiler turns into SIMD.

// Lane loops index several arrays with one lane index.
#![allow(clippy::needless_range_loop)]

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
    pub(crate) fn apply(&self, bx: f64, by: f64) -> (Lane<L>, Lane<L>) {
        let (mut x, mut y) = ([0.0; L], [0.0; L]);
        for l in 0..L {
            x[l] = self.x[l] + self.c[l] * bx - self.s[l] * by;
            y[l] = self.y[l] + self.s[l] * bx + self.c[l] * by;
        }
        (x, y)
    }

    /// [`Pose2::compose`] lane by lane.
    #[inline(always)]
    pub(crate) fn compose(&self, o: &Poses<L>) -> Poses<L> {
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

/// The weighted sums of a rigid fit lane by lane ([`FitSums`](crate::sim::geometry::FitSums)),
/// kept relative to a body point `b0` and a world point `q0` per lane.
pub(crate) struct Sums<const L: usize> {
    b0: (Lane<L>, Lane<L>),
    q0: (Lane<L>, Lane<L>),
    total: Lane<L>,
    sb: (Lane<L>, Lane<L>),
    sq: (Lane<L>, Lane<L>),
    dot: Lane<L>,
    cross: Lane<L>,
    bb: Lane<L>,
    qq: Lane<L>,
}

impl<const L: usize> Sums<L> {
    /// Empty sums relative to `b0` and `q0`.
    #[inline(always)]
    pub(crate) fn new(b0: (Lane<L>, Lane<L>), q0: (Lane<L>, Lane<L>)) -> Self {
        let z = [0.0; L];
        Self { b0, q0, total: z, sb: (z, z), sq: (z, z), dot: z, cross: z, bb: z, qq: z }
    }

    /// Adds the pair body point `b`, world point `q`, weight `w`, lane by lane.
    #[inline(always)]
    pub(crate) fn add(&mut self, b: (Lane<L>, Lane<L>), q: (Lane<L>, Lane<L>), w: Lane<L>) {
        for l in 0..L {
            let (bx, by) = (b.0[l] - self.b0.0[l], b.1[l] - self.b0.1[l]);
            let (qx, qy) = (q.0[l] - self.q0.0[l], q.1[l] - self.q0.1[l]);
            let w = w[l];
            self.total[l] += w;
            self.sb.0[l] += w * bx;
            self.sb.1[l] += w * by;
            self.sq.0[l] += w * qx;
            self.sq.1[l] += w * qy;
            self.dot[l] += w * (bx * qx + by * qy);
            self.cross[l] += w * (bx * qy - by * qx);
            self.bb[l] += w * (bx * bx + by * by);
            self.qq[l] += w * (qx * qx + qy * qy);
        }
    }

    /// The best pose into the lanes of `out` that are `active` and whose fit is defined.
    #[inline(always)]
    pub(crate) fn solve(&self, active: [bool; L], out: &mut Poses<L>) {
        let z = [0.0; L];
        let (mut d, mut c, mut spread2, mut cb, mut cq) = (z, z, z, (z, z), (z, z));
        let mut ok = active;
        for l in 0..L {
            let t = self.total[l];
            ok[l] &= t > 0.0;
            let (cbx, cby, cqx, cqy) = (self.sb.0[l] / t, self.sb.1[l] / t, self.sq.0[l] / t, self.sq.1[l] / t);
            d[l] = self.dot[l] - t * (cbx * cqx + cby * cqy);
            c[l] = self.cross[l] - t * (cbx * cqy - cby * cqx);
            spread2[l] = (self.bb[l] - t * (cbx * cbx + cby * cby)).max(0.0)
                * (self.qq[l] - t * (cqx * cqx + cqy * cqy)).max(0.0);
            (cb.0[l], cb.1[l]) = (cbx + self.b0.0[l], cby + self.b0.1[l]);
            (cq.0[l], cq.1[l]) = (cqx + self.q0.0[l], cqy + self.q0.1[l]);
        }
        solve(d, c, spread2, cb, cq, ok, out);
    }
}

/// Stage A ([`Linkage::fit_links`]) in the lanes that are `active`: each chain frame fitted
/// to its agents at `(px, py)` (a row of body points), kept where the fit is degenerate.
#[inline(always)]
pub(crate) fn fit_rows<const L: usize>(
    lk: &Linkage,
    px: &[Lane<L>],
    py: &[Lane<L>],
    active: [bool; L],
    frames: &mut [Poses<L>],
) {
    for (link, frame) in lk.links().iter().zip(frames.iter_mut()) {
        let a = &link.agents;
        let (q0x, q0y) = (px[a[0]], py[a[0]]);
        let z = [0.0; L];
        let (mut sx, mut sy, mut tx, mut ty, mut qq) = (z, z, z, z, z);
        for (m, &agent) in a.iter().enumerate().skip(1) {
            let mf = m as f64;
            let (wx, wy) = (px[agent], py[agent]);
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
        let (mut vx, mut vy, mut spread2, mut cqx, mut cqy) = (z, z, z, z, z);
        for l in 0..L {
            let (mx, my) = (sx[l] / nf, sy[l] / nf);
            (vx[l], vy[l]) = (tx[l] - mid * sx[l], ty[l] - mid * sy[l]);
            spread2[l] = body * (qq[l] - nf * (mx * mx + my * my)).max(0.0);
            (cqx[l], cqy[l]) = (mx + q0x[l], my + q0y[l]);
        }
        solve(vx, vy, spread2, ([mid * link.spacing; L], z), (cqx, cqy), active, frame);
    }
}

/// Stage A from the agents each lane sees ([`Linkage::fit_links_seen`]), in the lanes with a
/// mask: a link with fewer than two seen agents keeps its frame.
#[inline(always)]
pub(crate) fn fit_rows_seen<const L: usize>(
    lk: &Linkage,
    px: &[Lane<L>],
    py: &[Lane<L>],
    seen: &[Option<&[bool]>; L],
    frames: &mut [Poses<L>],
) {
    for (link, frame) in lk.links().iter().zip(frames.iter_mut()) {
        let (a, body) = (&link.agents, &link.body);
        let mut sums = Sums::new(([body[0].x; L], [body[0].y; L]), (px[a[0]], py[a[0]]));
        let mut count = [0usize; L];
        for (&agent, b) in a.iter().zip(body) {
            let mut w = [0.0; L];
            for l in 0..L {
                let s = seen[l].is_some_and(|s| s[agent]);
                (w[l], count[l]) = (if s { 1.0 } else { 0.0 }, count[l] + s as usize);
            }
            sums.add(([b.x; L], [b.y; L]), (px[agent], py[agent]), w);
        }
        let mut active = [false; L];
        for l in 0..L {
            active[l] = seen[l].is_some() && count[l] >= 2;
        }
        sums.solve(active, frame);
    }
}

/// Stage B ([`Linkage::fit_linkage_from`]): the linkage pose through the tetrahedra's planar
/// vertices of the relative frames `rel` and the fitted chain frames `links`; kept where
/// degenerate.
#[inline(always)]
pub(crate) fn fit_linkage<const L: usize>(lk: &Linkage, rel: &[Poses<L>], links: &[Poses<L>], out: &mut Poses<L>) {
    let (r0, f0) = (&rel[0], &links[0]);
    let mut sums = Sums::new((r0.x, r0.y), (f0.x, f0.y));
    let one = [1.0; L];
    for (r, f) in rel.iter().zip(links).take(lk.k()) {
        // The tetrahedron's planar vertices (0, 0), (1, 0), (0, 1) in each frame.
        let (mut v1, mut w1, mut v2, mut w2) = (r.x, f.x, r.x, f.x);
        let (mut u1, mut z1, mut u2, mut z2) = (r.y, f.y, r.y, f.y);
        for l in 0..L {
            (v1[l], u1[l], w1[l], z1[l]) = (r.x[l] + r.c[l], r.y[l] + r.s[l], f.x[l] + f.c[l], f.y[l] + f.s[l]);
            (v2[l], u2[l], w2[l], z2[l]) = (r.x[l] + -r.s[l], r.y[l] + r.c[l], f.x[l] + -f.s[l], f.y[l] + f.c[l]);
        }
        sums.add((r.x, r.y), (f.x, f.y), one);
        sums.add((v1, u1), (w1, z1), one);
        sums.add((v2, u2), (w2, z2), one);
    }
    sums.solve([true; L], out);
}

/// The rigid fit's last step lane by lane (`rotation_and_shift` of geometry.rs): the pose
/// whose rotation has the direction `(dot, cross)` and carries `cb` onto `cq`, written into
/// the lanes of `out` that are `active` and where it is defined (the others keep theirs).
#[inline(always)]
fn solve<const L: usize>(
    dot: Lane<L>,
    cross: Lane<L>,
    spread2: Lane<L>,
    cb: (Lane<L>, Lane<L>),
    cq: (Lane<L>, Lane<L>),
    active: [bool; L],
    out: &mut Poses<L>,
) {
    let mut p = *out;
    for l in 0..L {
        let h2 = dot[l] * dot[l] + cross[l] * cross[l];
        let ok = active[l] && spread2[l] > 0.0 && !(h2 <= 1e-24 * spread2[l]);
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
pub(crate) fn relative_frames<const L: usize>(lk: &Linkage, theta: &[Lane<L>], out: &mut [Poses<L>]) {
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
pub(crate) fn place<const L: usize>(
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
