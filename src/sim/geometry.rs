//! Planar poses (SE(2)), the closed-form rigid fit and angle helpers.
//!
//! The rigid fit is the paper's fitting objective (§3.3.1, stage A and stage B): the pose
//! that minimises the (weighted) sum of squared distances between world points and body
//! points carried by the pose. In the plane it has a closed form: centroids, then the
//! rotation's cosine and sine from the normalised dot and cross sums of the centred point sets.

use nalgebra::Vector2;
use std::f64::consts::PI;

/// A point or vector in the plane, metres.
pub type Vec2 = Vector2<f64>;

/// `v` as two f32 values (each rounded to the nearest), for compact records.
pub fn to_f32(v: Vec2) -> [f32; 2] {
    [v.x as f32, v.y as f32]
}

/// Two f32 values as a vector.
pub fn from_f32(v: [f32; 2]) -> Vec2 {
    Vec2::new(f64::from(v[0]), f64::from(v[1]))
}

/// `v` rounded to f32 precision.
pub fn round_f32(v: Vec2) -> Vec2 {
    from_f32(to_f32(v))
}

/// Wraps an angle to (−π, π], radians.
pub fn wrap_angle(a: f64) -> f64 {
    if a > -PI && a <= PI {
        return a;
    }
    let w = a - 2.0 * PI * ((a + PI) / (2.0 * PI)).floor();
    if w <= -PI { w + 2.0 * PI } else { w }
}

/// A rigid planar transform: rotation by an angle θ then translation by `(x, y)` (m).
/// As a frame it is the frame's origin and the direction of its x-axis in the world.
///
/// The rotation is kept as its cosine and sine, so composing, applying and fitting poses
/// needs no trigonometry; [`theta`](Pose2::theta) recovers the angle when it is wanted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose2 {
    /// Origin, x (m).
    pub x: f64,
    /// Origin, y (m).
    pub y: f64,
    c: f64,
    s: f64,
}

impl Default for Pose2 {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl Pose2 {
    /// A pose from its origin (m) and attitude (rad).
    pub fn new(x: f64, y: f64, theta: f64) -> Self {
        let (s, c) = theta.sin_cos();
        Self { x, y, c, s }
    }

    /// A pose from its origin (m) and the cosine and sine of its attitude (a unit vector).
    pub fn from_cos_sin(x: f64, y: f64, c: f64, s: f64) -> Self {
        Self { x, y, c, s }
    }

    /// The cosine and sine of the attitude.
    pub fn cos_sin(&self) -> (f64, f64) {
        (self.c, self.s)
    }

    /// The identity transform.
    pub const IDENTITY: Pose2 = Pose2 { x: 0.0, y: 0.0, c: 1.0, s: 0.0 };

    /// A pure rotation by `a` radians.
    pub fn rotation(a: f64) -> Self {
        Self::new(0.0, 0.0, a)
    }

    /// The attitude of the x-axis (rad), in (−π, π].
    pub fn theta(&self) -> f64 {
        self.s.atan2(self.c)
    }

    /// The angle that turns this pose's x-axis onto `other`'s (rad), in (−π, π].
    pub fn angle_to(&self, other: &Pose2) -> f64 {
        (self.c * other.s - self.s * other.c).atan2(self.c * other.c + self.s * other.s)
    }

    /// Cosine of [`angle_to`](Self::angle_to), without trigonometry.
    pub fn cos_angle_to(&self, other: &Pose2) -> f64 {
        self.c * other.c + self.s * other.s
    }

    /// The same attitude at another origin (m).
    pub fn with_origin(&self, o: Vec2) -> Pose2 {
        Pose2 { x: o.x, y: o.y, ..*self }
    }

    /// The origin as a vector (m).
    pub fn origin(&self) -> Vec2 {
        Vec2::new(self.x, self.y)
    }

    /// The unit x-axis, (cos θ, sin θ).
    pub fn axis(&self) -> Vec2 {
        Vec2::new(self.c, self.s)
    }

    /// Maps a body-frame point to the world.
    #[inline]
    pub fn apply(&self, p: Vec2) -> Vec2 {
        Vec2::new(self.x + self.c * p.x - self.s * p.y, self.y + self.s * p.x + self.c * p.y)
    }

    /// Composition `self · other`: first `other`, then `self` (frames chained left to right).
    pub fn compose(&self, other: &Pose2) -> Pose2 {
        let o = self.apply(other.origin());
        let c = self.c * other.c - self.s * other.s;
        let s = self.s * other.c + self.c * other.s;
        Pose2 { x: o.x, y: o.y, c, s }
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Pose2 {
        let (c, s) = (self.c, self.s);
        Pose2 { x: -(c * self.x + s * self.y), y: s * self.x - c * self.y, c, s: -s }
    }
}

/// Closed-form weighted least-squares rigid fit in the plane.
///
/// Returns the pose `T` minimising `Σ w_i ‖world_i − T·body_i‖²`, or `None` when the problem
/// has no unique rotation (coincident points, or no positive weight). `weights` defaults to
/// all ones. Panics only if the slices differ in length (a caller bug).
pub fn rigid_fit(body: &[Vec2], world: &[Vec2], weights: Option<&[f64]>) -> Option<Pose2> {
    assert_eq!(body.len(), world.len(), "rigid_fit: body and world point counts differ");
    if let Some(w) = weights {
        assert_eq!(w.len(), body.len(), "rigid_fit: weight count differs from point count");
    }
    rigid_fit_by(body.len(), |i| (body[i], world[i], weights.map_or(1.0, |w| w[i])))
}

/// [`rigid_fit`] over `n` pairs produced on demand as `(body, world, weight)`, each called
/// once: lets callers fit gathered or computed points without building temporary arrays.
pub fn rigid_fit_by(n: usize, mut pair: impl FnMut(usize) -> (Vec2, Vec2, f64)) -> Option<Pose2> {
    if n == 0 {
        return None;
    }
    let (b0, q0, _) = pair(0);
    let mut sums = FitSums::new(b0, q0);
    for i in 0..n {
        let (b, q, w) = pair(i);
        sums.add(b, q, w);
    }
    sums.solve()
}

/// The weighted sums of a rigid fit, accumulated pair by pair (see [`rigid_fit`]).
#[derive(Clone, Copy, Debug)]
pub struct FitSums {
    b0: Vec2,
    q0: Vec2,
    total: f64,
    sb: Vec2,
    sq: Vec2,
    dot: f64,
    cross: f64,
    bb: f64,
    qq: f64,
}

impl FitSums {
    /// Empty sums, kept relative to a body point `b0` and a world point `q0` near the data
    /// (the first pair, say) to keep the cancellation small.
    pub fn new(b0: Vec2, q0: Vec2) -> Self {
        let z = Vec2::zeros();
        Self { b0, q0, total: 0.0, sb: z, sq: z, dot: 0.0, cross: 0.0, bb: 0.0, qq: 0.0 }
    }

    /// Adds the pair body point `b`, world point `q`, weight `w`.
    #[inline]
    pub fn add(&mut self, b: Vec2, q: Vec2, w: f64) {
        let (b, q) = (b - self.b0, q - self.q0);
        self.total += w;
        self.sb += w * b;
        self.sq += w * q;
        self.dot += w * b.dot(&q);
        self.cross += w * (b.x * q.y - b.y * q.x);
        self.bb += w * b.norm_squared();
        self.qq += w * q.norm_squared();
    }

    /// The best pose, or `None` if the rotation is undefined (see [`rigid_fit`]).
    pub fn solve(self) -> Option<Pose2> {
        let total = self.total;
        if !(total > 0.0) {
            return None;
        }
        let (cb, cq) = (self.sb / total, self.sq / total);
        // Centred sums: Σw(b−cb)·(q−cq) = Σw b·q − W cb·cq, and likewise for the others.
        let dot = self.dot - total * cb.dot(&cq);
        let cross = self.cross - total * (cb.x * cq.y - cb.y * cq.x);
        let spread2 = (self.bb - total * cb.norm_squared()).max(0.0) * (self.qq - total * cq.norm_squared()).max(0.0);
        rotation_and_shift(dot, cross, spread2, cb + self.b0, cq + self.q0)
    }
}

/// The pose whose rotation has the direction `(dot, cross)` and carries the body centroid
/// `cb` onto the world centroid `cq`; `None` when `dot² + cross²` is negligible against
/// `spread2` (the product of the two point sets' spreads): coincident points.
fn rotation_and_shift(dot: f64, cross: f64, spread2: f64, cb: Vec2, cq: Vec2) -> Option<Pose2> {
    let h2 = dot * dot + cross * cross;
    if !(spread2 > 0.0) || h2 <= 1e-24 * spread2 {
        return None;
    }
    let h = h2.sqrt();
    let (c, s) = (dot / h, cross / h);
    let t = cq - Vec2::new(c * cb.x - s * cb.y, s * cb.x + c * cb.y);
    Some(Pose2::from_cos_sin(t.x, t.y, c, s))
}

/// [`rigid_fit`] of the unweighted body points `(m·spacing, 0)`, m = 0..n (a link's
/// agents in its chain frame) onto world points produced on demand: such a row needs only
/// the sums of the world points and of their index-weighted values.
pub fn rigid_fit_row(n: usize, spacing: f64, mut world: impl FnMut(usize) -> Vec2) -> Option<Pose2> {
    if n < 2 || !(spacing > 0.0) {
        return None;
    }
    let q0 = world(0);
    let (mut s, mut t, mut qq) = (Vec2::zeros(), Vec2::zeros(), 0.0);
    for m in 1..n {
        let q = world(m) - q0;
        s += q;
        t += m as f64 * q;
        qq += q.norm_squared();
    }
    let nf = n as f64;
    let mid = 0.5 * (nf - 1.0);
    let cq = s / nf;
    // (dot, cross) over spacing: Σ(m − mid)(q − cq) = t − mid·s. The body spread is
    // spacing²·n(n² − 1)/12; spacing² cancels against that of (dot, cross).
    let v = t - mid * s;
    let spread2 = nf * (nf * nf - 1.0) / 12.0 * (qq - nf * cq.norm_squared()).max(0.0);
    rotation_and_shift(v.x, v.y, spread2, Vec2::new(mid * spacing, 0.0), cq + q0)
}

/// Weighted sum of squared residuals `Σ w_i ‖world_i − T·body_i‖²` (m²).
pub fn fit_cost(pose: &Pose2, body: &[Vec2], world: &[Vec2], weights: Option<&[f64]>) -> f64 {
    body.iter()
        .zip(world)
        .enumerate()
        .map(|(i, (b, q))| weights.map_or(1.0, |w| w[i]) * (q - pose.apply(*b)).norm_squared())
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_range() {
        assert!((wrap_angle(3.0 * PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(-PI) - PI).abs() < 1e-12);
        assert!((wrap_angle(0.5) - 0.5).abs() < 1e-15);
        assert!((wrap_angle(-0.5 - 4.0 * PI) + 0.5).abs() < 1e-12);
        assert_eq!(wrap_angle(PI), PI);
        assert!((wrap_angle(-3.0 * PI) - PI).abs() < 1e-12);
        for i in -100..100 {
            let a = i as f64 * 0.173;
            let w = wrap_angle(a);
            assert!(w > -PI && w <= PI && ((a - w) / (2.0 * PI)).fract().abs() < 1e-9);
        }
    }

    #[test]
    fn compose_and_inverse() {
        let a = Pose2::new(1.0, -2.0, 0.7);
        let b = Pose2::new(-0.3, 0.5, -2.1);
        let p = Vec2::new(0.2, 0.9);
        let ab = a.compose(&b);
        assert!((ab.apply(p) - a.apply(b.apply(p))).norm() < 1e-14);
        let id = a.compose(&a.inverse());
        assert!(id.origin().norm() < 1e-14 && id.theta().abs() < 1e-14);
    }

    #[test]
    fn row_fit_matches_the_general_fit() {
        let truth = Pose2::new(0.4, -1.3, 2.2);
        for n in 2..8 {
            let body: Vec<Vec2> = (0..n).map(|m| Vec2::new(m as f64 * 0.1, 0.0)).collect();
            // World points off the exact transform, so the fit has something to average.
            let world: Vec<Vec2> = body
                .iter()
                .enumerate()
                .map(|(m, b)| truth.apply(*b) + 0.01 * Vec2::new((m as f64).sin(), (2.0 * m as f64).cos()))
                .collect();
            let (a, b) = (rigid_fit(&body, &world, None).unwrap(), rigid_fit_row(n, 0.1, |m| world[m]).unwrap());
            assert!((a.origin() - b.origin()).norm() < 1e-12 && a.angle_to(&b).abs() < 1e-12, "n = {n}");
        }
        assert!(rigid_fit_row(3, 0.1, |_| Vec2::new(1.0, 1.0)).is_none());
    }

    #[test]
    fn degenerate_fit_is_none() {
        let body = [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0)];
        let world = [Vec2::new(2.0, 2.0), Vec2::new(2.0, 2.0)];
        assert!(rigid_fit(&body, &world, None).is_none());
        assert!(rigid_fit(&body, &world[..], Some(&[0.0, 0.0])).is_none());
    }
}
