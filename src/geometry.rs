//! Planar poses (SE(2)), the closed-form rigid fit and angle helpers.
//!
//! The rigid fit is the paper's fitting objective (§3.3.1, stage A and stage B): the pose
//! that minimises the (weighted) sum of squared distances between world points and body
//! points carried by the pose. In the plane it has a closed form: centroids, then one
//! `atan2` of the cross and dot sums of the centred point sets.

use nalgebra::Vector2;
use std::f64::consts::PI;

/// A point or vector in the plane, metres.
pub type Vec2 = Vector2<f64>;

/// Wraps an angle to (−π, π], radians.
pub fn wrap_angle(a: f64) -> f64 {
    let mut w = a.rem_euclid(2.0 * PI);
    if w > PI {
        w -= 2.0 * PI;
    }
    w
}

/// A rigid planar transform: rotation by `theta` (rad) then translation by `(x, y)` (m).
/// As a frame it is the frame's origin and the direction of its x-axis in the world.
#[derive(Clone, Copy, Debug, PartialEq, Default)]
pub struct Pose2 {
    /// Origin, x (m).
    pub x: f64,
    /// Origin, y (m).
    pub y: f64,
    /// Attitude of the x-axis (rad).
    pub theta: f64,
}

impl Pose2 {
    /// A pose from its origin (m) and attitude (rad).
    pub const fn new(x: f64, y: f64, theta: f64) -> Self {
        Self { x, y, theta }
    }

    /// The identity transform.
    pub const IDENTITY: Pose2 = Pose2::new(0.0, 0.0, 0.0);

    /// A pure translation along the frame's x-axis by `d` metres.
    pub const fn along_x(d: f64) -> Self {
        Self::new(d, 0.0, 0.0)
    }

    /// A pure rotation by `a` radians.
    pub const fn rotation(a: f64) -> Self {
        Self::new(0.0, 0.0, a)
    }

    /// The origin as a vector (m).
    pub fn origin(&self) -> Vec2 {
        Vec2::new(self.x, self.y)
    }

    /// Maps a body-frame point to the world.
    pub fn apply(&self, p: Vec2) -> Vec2 {
        let (s, c) = self.theta.sin_cos();
        Vec2::new(self.x + c * p.x - s * p.y, self.y + s * p.x + c * p.y)
    }

    /// The pose as a point map with its rotation precomputed, for applying it to many points.
    pub fn map(&self) -> PointMap {
        let (s, c) = self.theta.sin_cos();
        PointMap { x: self.x, y: self.y, c, s }
    }

    /// Composition `self · other`: first `other`, then `self` (frames chained left to right).
    pub fn compose(&self, other: &Pose2) -> Pose2 {
        let o = self.apply(other.origin());
        Pose2::new(o.x, o.y, wrap_angle(self.theta + other.theta))
    }

    /// The inverse transform.
    pub fn inverse(&self) -> Pose2 {
        let (s, c) = self.theta.sin_cos();
        Pose2::new(-(c * self.x + s * self.y), s * self.x - c * self.y, wrap_angle(-self.theta))
    }
}

/// A rigid map with cached cos/sin of its rotation ([`Pose2::map`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PointMap {
    x: f64,
    y: f64,
    c: f64,
    s: f64,
}

impl PointMap {
    /// Maps a body-frame point to the world.
    #[inline]
    pub fn apply(&self, p: Vec2) -> Vec2 {
        Vec2::new(self.x + self.c * p.x - self.s * p.y, self.y + self.s * p.x + self.c * p.y)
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
    // One pass of weighted sums, shifted by the first pair to keep the cancellation small.
    let (b0, q0, _) = pair(0);
    let (mut total, mut sb, mut sq) = (0.0, Vec2::zeros(), Vec2::zeros());
    let (mut dot, mut cross, mut bb, mut qq) = (0.0, 0.0, 0.0, 0.0);
    for i in 0..n {
        let (b, q, w) = pair(i);
        let (b, q) = (b - b0, q - q0);
        total += w;
        sb += w * b;
        sq += w * q;
        dot += w * b.dot(&q);
        cross += w * (b.x * q.y - b.y * q.x);
        bb += w * b.norm_squared();
        qq += w * q.norm_squared();
    }
    if !(total > 0.0) {
        return None;
    }
    let (cb, cq) = (sb / total, sq / total);
    // Centred sums: Σw(b−cb)·(q−cq) = Σw b·q − W cb·cq, and likewise for the others.
    dot -= total * cb.dot(&cq);
    cross -= total * (cb.x * cq.y - cb.y * cq.x);
    let spread = ((bb - total * cb.norm_squared()).max(0.0) * (qq - total * cq.norm_squared()).max(0.0)).sqrt();
    // Below this relative size the rotation is numerically undefined (coincident points).
    if !(spread > 0.0) || dot.hypot(cross) <= 1e-12 * spread {
        return None;
    }
    let theta = cross.atan2(dot);
    let t = (cq + q0) - Pose2::rotation(theta).apply(cb + b0);
    Some(Pose2::new(t.x, t.y, theta))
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
    }

    #[test]
    fn compose_and_inverse() {
        let a = Pose2::new(1.0, -2.0, 0.7);
        let b = Pose2::new(-0.3, 0.5, -2.1);
        let p = Vec2::new(0.2, 0.9);
        let ab = a.compose(&b);
        assert!((ab.apply(p) - a.apply(b.apply(p))).norm() < 1e-14);
        assert!((a.map().apply(p) - a.apply(p)).norm() < 1e-15);
        let id = a.compose(&a.inverse());
        assert!(id.origin().norm() < 1e-14 && id.theta.abs() < 1e-14);
    }

    #[test]
    fn degenerate_fit_is_none() {
        let body = [Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0)];
        let world = [Vec2::new(2.0, 2.0), Vec2::new(2.0, 2.0)];
        assert!(rigid_fit(&body, &world, None).is_none());
        assert!(rigid_fit(&body, &world[..], Some(&[0.0, 0.0])).is_none());
    }
}
