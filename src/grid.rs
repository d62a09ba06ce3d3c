//! A uniform grid over line segments, so that distance and ray queries test only the
//! segments near the query instead of every segment of a gallery.

use crate::geometry::Vec2;

/// Segments bucketed into square cells. A segment is listed in every cell it comes within
/// `reach` of, so every segment within `reach` of a query point is among that point's cell's
/// candidates.
#[derive(Clone, Debug)]
pub struct SegmentGrid {
    lo: Vec2,
    cell: f64,
    nx: usize,
    ny: usize,
    starts: Vec<u32>,
    items: Vec<u32>,
    reach: f64,
}

/// Distance from `p` to segment `a`–`b`.
fn point_segment_distance(p: Vec2, a: Vec2, b: Vec2) -> f64 {
    let d = b - a;
    let t = ((p - a).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
    (p - (a + t * d)).norm()
}

/// Most cells a grid allocates (the cell side grows beyond it).
const MAX_CELLS: f64 = 4e6;

impl SegmentGrid {
    /// Buckets `segments` (`(a, b)` pairs, m) into cells of side `cell` (m), each listing at
    /// least the segments within `reach` (m) of it (those within `reach` of the cell's centre
    /// plus half its diagonal: a cheap, slightly generous test).
    pub fn new(segments: &[(Vec2, Vec2)], cell: f64, reach: f64) -> Self {
        let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
        let mut hi = -lo;
        for (a, b) in segments {
            lo = lo.inf(a).inf(b);
            hi = hi.sup(a).sup(b);
        }
        // Coarser cells for huge extents, so the grid stays within MAX_CELLS.
        let cell = cell.max(((hi.x - lo.x + 4.0 * reach) * (hi.y - lo.y + 4.0 * reach) / MAX_CELLS).sqrt());
        let pad = reach + cell;
        lo -= Vec2::new(pad, pad);
        hi += Vec2::new(pad, pad);
        let nx = ((hi.x - lo.x) / cell).ceil().max(1.0) as usize;
        let ny = ((hi.y - lo.y) / cell).ceil().max(1.0) as usize;
        // (cell, segment) pairs, then a counting sort by cell: two allocations, not one per cell.
        let mut pairs: Vec<(u32, u32)> = Vec::new();
        let within = reach + cell * std::f64::consts::FRAC_1_SQRT_2;
        for (s, (a, b)) in segments.iter().enumerate() {
            // Only cells inside the segment's bounding box grown by `within` can qualify.
            let (blo, bhi) = (a.inf(b) - Vec2::new(within, within), a.sup(b) + Vec2::new(within, within));
            let (i0, j0) = (((blo.x - lo.x) / cell).floor() as usize, ((blo.y - lo.y) / cell).floor() as usize);
            let (i1, j1) = (((bhi.x - lo.x) / cell) as usize, ((bhi.y - lo.y) / cell) as usize);
            for j in j0..=j1.min(ny - 1) {
                for i in i0..=i1.min(nx - 1) {
                    let centre = lo + Vec2::new((i as f64 + 0.5) * cell, (j as f64 + 0.5) * cell);
                    if point_segment_distance(centre, *a, *b) <= within {
                        pairs.push(((j * nx + i) as u32, s as u32));
                    }
                }
            }
        }
        let mut starts = vec![0u32; nx * ny + 1];
        for &(c, _) in &pairs {
            starts[c as usize + 1] += 1;
        }
        for c in 0..nx * ny {
            starts[c + 1] += starts[c];
        }
        let mut fill = starts.clone();
        let mut items = vec![0u32; pairs.len()];
        for &(c, s) in &pairs {
            items[fill[c as usize] as usize] = s;
            fill[c as usize] += 1;
        }
        Self { lo, cell, nx, ny, starts, items, reach }
    }

    /// The distance within which every segment near a point is among its candidates (m).
    pub fn reach(&self) -> f64 {
        self.reach
    }

    /// Cell side (m).
    pub fn cell(&self) -> f64 {
        self.cell
    }

    /// The cell holding `p`, if inside the grid.
    pub fn cell_of(&self, p: Vec2) -> Option<usize> {
        let (fx, fy) = ((p.x - self.lo.x) / self.cell, (p.y - self.lo.y) / self.cell);
        if fx >= 0.0 && fy >= 0.0 && (fx as usize) < self.nx && (fy as usize) < self.ny {
            Some(fy as usize * self.nx + fx as usize)
        } else {
            None
        }
    }

    /// Segment indices listed in cell `c`.
    pub fn in_cell(&self, c: usize) -> &[u32] {
        &self.items[self.starts[c] as usize..self.starts[c + 1] as usize]
    }

    /// Candidates for `p`: every segment within `reach` of it, or `None` outside the grid.
    pub fn candidates(&self, p: Vec2) -> Option<&[u32]> {
        self.cell_of(p).map(|c| self.in_cell(c))
    }

    /// Cells per row.
    pub fn nx(&self) -> usize {
        self.nx
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    /// Whether the grid has no cells (never: it always has at least one).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Centre of cell `c`.
    pub fn cell_center(&self, c: usize) -> Vec2 {
        let (i, j) = (c % self.nx, c / self.nx);
        self.lo + Vec2::new((i as f64 + 0.5) * self.cell, (j as f64 + 0.5) * self.cell)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn candidates_cover_every_segment_in_reach() {
        let segs: Vec<(Vec2, Vec2)> = (0..20)
            .map(|i| {
                let x = i as f64 * 0.37;
                (Vec2::new(x, (x * 1.3).sin()), Vec2::new(x + 0.37, ((x + 0.37) * 1.3).sin()))
            })
            .collect();
        let g = SegmentGrid::new(&segs, 0.2, 0.5);
        let mut p = Vec2::new(-0.5, -1.5);
        while p.x < 8.0 {
            p.y = -1.5;
            while p.y < 1.5 {
                let cand = g.candidates(p).unwrap();
                for (s, (a, b)) in segs.iter().enumerate() {
                    let d = b - a;
                    let t = ((p - a).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
                    if (p - (a + t * d)).norm() <= 0.5 {
                        assert!(cand.contains(&(s as u32)), "segment {s} missing at {p:?}");
                    }
                }
                p.y += 0.07;
            }
            p.x += 0.07;
        }
    }
}
