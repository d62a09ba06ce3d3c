//! A grid of exact wall distances, each measured when first read, for cheap bounds: the
//! signed distance is 1-Lipschitz, so at a point δ from a node it lies within δ of the node's.
//! Beyond a wall's open end it is not (the side there is that of the end segment, so the sign
//! flips across the segment's extension): nodes beyond an end, or nearly, give no bounds (a
//! closed wall, an obstacle's outline, has no end). The searches test only
//! the agents whose bounds could make them the nearest to a wall.

use crate::sim::geometry::Vec2;
use crate::world::gallery::{Gallery, QUERY_REACH};

/// The grid's spacing (m), unless that would need more than [`MAX_NODES`].
const CELL_M: f64 = 0.02;
/// Most nodes one field holds (4 bytes each).
const MAX_NODES: f64 = 4e6;
/// Slack for the nodes' f32 rounding (m).
const ROUNDING_M: f64 = 1e-6;

/// Bounds of [`Gallery::signed_distance_capped`] over one gallery.
pub struct DistanceField<'a> {
    gallery: &'a Gallery,
    origin: Vec2,
    cell: f64,
    nx: usize,
    ny: usize,
    /// Node `(x, y)` at `y * nx + x`; NaN until measured, +∞ near an open end.
    values: Vec<f32>,
    /// The walls' open ends, each with its end segment's outward direction.
    ends: Vec<(Vec2, Vec2)>,
}

impl<'a> DistanceField<'a> {
    /// A field over the box `lo`..`hi` (m) of `gallery`.
    pub fn new(gallery: &'a Gallery, lo: Vec2, hi: Vec2) -> Self {
        let (w, h) = ((hi.x - lo.x).max(0.0), (hi.y - lo.y).max(0.0));
        let cell = CELL_M.max((w * h / MAX_NODES).sqrt()).max((w + h) / MAX_NODES);
        let (nx, ny) = ((w / cell).ceil() as usize + 1, (h / cell).ceil() as usize + 1);
        let ends = gallery
            .walls()
            .iter()
            .filter(|w| !w.is_closed())
            .flat_map(|w| {
                let (p, n) = (w.points(), w.points().len());
                [(p[0], (p[0] - p[1]).normalize()), (p[n - 1], (p[n - 1] - p[n - 2]).normalize())]
            })
            .collect();
        Self { gallery, origin: lo, cell, nx, ny, values: vec![f32::NAN; nx * ny], ends }
    }

    /// Bounds `(low, high)` of the capped signed distance at `p` (m) from its nearest node;
    /// `high` is +∞ where the node is beyond reach, and both are infinite outside the grid.
    pub fn bounds(&mut self, p: Vec2) -> (f64, f64) {
        let (fx, fy) = ((p.x - self.origin.x) / self.cell, (p.y - self.origin.y) / self.cell);
        if !(-0.5..self.nx as f64 - 0.5).contains(&fx) || !(-0.5..self.ny as f64 - 0.5).contains(&fy) {
            return (f64::NEG_INFINITY, f64::INFINITY);
        }
        // The nearest node (a cast, not a rounding call: both are at least −0.5 here).
        let (ix, iy) = ((fx + 0.5) as usize, (fy + 0.5) as usize);
        let at = iy * self.nx + ix;
        let node = Vec2::new(self.origin.x + ix as f64 * self.cell, self.origin.y + iy as f64 * self.cell);
        if self.values[at].is_nan() {
            let near_end = self.ends.iter().any(|(e, out)| (node - e).dot(out) > -(QUERY_REACH + 2.0 * self.cell));
            self.values[at] = if near_end { f32::INFINITY } else { self.gallery.signed_distance_capped(node) as f32 };
        }
        let d = f64::from(self.values[at]);
        if d.is_infinite() {
            return (f64::NEG_INFINITY, f64::INFINITY);
        }
        let off = (p - node).norm() + ROUNDING_M;
        (d - off, if d >= QUERY_REACH - ROUNDING_M { f64::INFINITY } else { d + off })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_hold_the_exact_distance() {
        let g = Gallery::paper();
        let mut f = DistanceField::new(&g, Vec2::new(-1.0, -1.0), Vec2::new(5.0, 1.0));
        for i in 0..2000 {
            let p = Vec2::new(-0.9 + (i as f64 * 0.7371) % 5.8, -0.9 + (i as f64 * 0.2917) % 1.8);
            let (lo, hi) = f.bounds(p);
            let d = g.signed_distance_capped(p);
            assert!(lo <= d && d <= hi && hi - lo <= 2.0 * 0.0142 + 1e-5 || hi.is_infinite(), "{p:?}: {lo} {d} {hi}");
        }
        assert_eq!(f.bounds(Vec2::new(9.0, 0.0)), (f64::NEG_INFINITY, f64::INFINITY));
    }
}
