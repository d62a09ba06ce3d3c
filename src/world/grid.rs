//! Uniform grids over line segments, so that distance and ray queries test only the
//! segments near the query instead of every segment of a gallery.
//!
//! [`SegmentGrid`] lists in each cell the segments within a reach of it (point queries:
//! one cell's list answers them); [`BoxGrid`] lists each segment in the cells its bounding
//! box overlaps (box queries: every segment in a box, once per cell of the box listing it).

use crate::sim::geometry::{Vec2, to_f32};

/// Most cells a grid allocates (the cell side grows beyond it).
const MAX_CELLS: f64 = 4e6;

/// Where a grid's cells are: lower corner, side and counts.
#[derive(Clone, Copy, Debug, Default)]
struct Layout {
    lo: Vec2,
    cell: f64,
    nx: usize,
    ny: usize,
}

impl Layout {
    /// Cells of side `cell` covering `segments` with `pad` to spare on every side; coarser
    /// for huge extents so that there are at most MAX_CELLS.
    fn covering(segments: &[(Vec2, Vec2)], cell: f64, pad: f64) -> Self {
        let mut lo = Vec2::new(f64::INFINITY, f64::INFINITY);
        let mut hi = -lo;
        for (a, b) in segments {
            lo = lo.inf(a).inf(b);
            hi = hi.sup(a).sup(b);
        }
        let (w, h) = (hi.x - lo.x + 4.0 * pad, hi.y - lo.y + 4.0 * pad);
        // Both bounds: the area's, and the perimeter's for thin extents (where cells round up).
        let cell = cell.max((w * h / MAX_CELLS).sqrt()).max((w + h) / MAX_CELLS);
        let pad = pad + cell;
        lo -= Vec2::new(pad, pad);
        hi += Vec2::new(pad, pad);
        let nx = ((hi.x - lo.x) / cell).ceil().max(1.0) as usize;
        let ny = ((hi.y - lo.y) / cell).ceil().max(1.0) as usize;
        Self { lo, cell, nx, ny }
    }

    /// Column and row of `p`, clamped into the grid.
    fn clamped(&self, p: Vec2) -> (usize, usize) {
        let f = |v: f64, n: usize| ((v / self.cell).max(0.0) as usize).min(n - 1);
        (f(p.x - self.lo.x, self.nx), f(p.y - self.lo.y, self.ny))
    }
}

/// ⌈x⌉ as an index, 0 below 0 (without a libm call).
fn ceil_index(x: f64) -> usize {
    if x > 0.0 {
        let t = x as usize;
        t + usize::from((t as f64) < x)
    } else {
        0
    }
}

/// Asks the CPU to bring `data` into its (second-level) cache, a cache line at a time, without
/// waiting for it; nothing on other targets.
pub(crate) fn prefetch<T>(data: &[T]) {
    #[cfg(target_arch = "x86_64")]
    {
        use std::arch::x86_64::{_MM_HINT_T1, _mm_prefetch};
        let (start, bytes) = (data.as_ptr().cast::<i8>(), std::mem::size_of_val(data));
        for off in (0..bytes).step_by(64) {
            // SAFETY: a prefetch reads nothing and cannot fault; the address lies in `data`.
            unsafe { _mm_prefetch::<_MM_HINT_T1>(start.add(off)) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = data;
}

/// ⌊x⌋ as an index, `None` below 0.
fn floor_index(x: f64) -> Option<usize> {
    (x >= 0.0).then_some(x as usize)
}

/// Each cell's list of items (segment indices, or segments), stored back to back.
#[derive(Clone, Debug, Default)]
struct Buckets<T = u32> {
    /// Where each cell's list starts in `items` (one more entry than cells).
    starts: Vec<u32>,
    items: Vec<T>,
}

impl<T: Copy + Default> Buckets<T> {
    /// The lists of `cells` cells from (cell, item) pairs, by a counting sort into the two
    /// buffers already held (not one allocation per cell).
    fn refill(&mut self, cells: usize, pairs: &[(u32, T)]) {
        let Self { starts, items } = self;
        starts.clear();
        starts.resize(cells + 1, 0);
        for &(c, _) in pairs {
            starts[c as usize + 1] += 1;
        }
        for c in 0..cells {
            starts[c + 1] += starts[c];
        }
        let mut fill = starts.clone();
        items.clear();
        items.resize(pairs.len(), T::default());
        for &(c, s) in pairs {
            items[fill[c as usize] as usize] = s;
            fill[c as usize] += 1;
        }
    }

    /// Asks the CPU to bring both buffers into its cache.
    fn prefetch(&self) {
        prefetch(&self.starts);
        prefetch(&self.items);
    }

    /// Cell `c`'s list.
    fn get(&self, c: usize) -> &[T] {
        &self.items[self.starts[c] as usize..self.starts[c + 1] as usize]
    }
}

/// Segments bucketed into square cells. A segment is listed in every cell it comes within
/// `reach` of, so every segment within `reach` of a query point is among that point's cell's
/// candidates.
#[derive(Clone, Debug, Default)]
pub struct SegmentGrid {
    layout: Layout,
    lists: Buckets,
}

/// The x-interval of the line y = `yc` within distance `r` of segment `a`–`b` (the line
/// meets the segment's capsule, a convex set, in one interval), widened by a hair so that
/// points at exactly `r` are in; `None` if they do not meet.
fn capsule_row(a: Vec2, b: Vec2, r: f64, yc: f64) -> Option<(f64, f64)> {
    let r = r * (1.0 + 1e-12) + 1e-12;
    let (mut x0, mut x1) = (f64::INFINITY, f64::NEG_INFINITY);
    // The discs at the ends.
    for e in [a, b] {
        let dy = yc - e.y;
        if dy.abs() <= r {
            let h = (r * r - dy * dy).sqrt();
            (x0, x1) = (x0.min(e.x - h), x1.max(e.x + h));
        }
    }
    // The band along the segment: 0 <= (p − a)·d <= |d|² and |(p − a) × d| <= r |d|, each
    // an x-interval on the line (or all of it, or none, when d is axis-parallel).
    let d = b - a;
    let (len2, w) = (d.norm_squared(), yc - a.y);
    let mut band = (f64::NEG_INFINITY, f64::INFINITY);
    let mut clip = |lo: f64, hi: f64, slope: f64, offset: f64| {
        // slope·(x − a.x) + offset ∈ [lo, hi]
        if slope != 0.0 {
            let (u, v) = ((lo - offset) / slope, (hi - offset) / slope);
            band = (band.0.max(a.x + u.min(v)), band.1.min(a.x + u.max(v)));
        } else if !(lo <= offset && offset <= hi) {
            band = (f64::INFINITY, f64::NEG_INFINITY);
        }
    };
    clip(0.0, len2, d.x, w * d.y);
    let rl = r * len2.sqrt();
    clip(-rl, rl, d.y, -w * d.x);
    if band.0 <= band.1 {
        (x0, x1) = (x0.min(band.0), x1.max(band.1));
    }
    (x0 <= x1).then_some((x0, x1))
}

impl SegmentGrid {
    /// Asks the CPU to bring the lists into its cache.
    pub fn prefetch(&self) {
        self.lists.prefetch();
    }

    /// Buckets `segments` (`(a, b)` pairs, m) into cells of side `cell` (m), each listing at
    /// least the segments within `reach` (m) of it (those within `reach` of the cell's centre
    /// plus half its diagonal: a cheap, slightly generous test). Reuses the grid's buffers.
    pub fn rebuild(&mut self, segments: &[(Vec2, Vec2)], cell: f64, reach: f64) {
        let layout = Layout::covering(segments, cell, reach);
        let Layout { lo, cell, nx, ny } = layout;
        let within = reach + cell * std::f64::consts::FRAC_1_SQRT_2;
        // About the cells a segment's capsule of radius `within` covers.
        let length: f64 = segments.iter().map(|(a, b)| (b - a).norm()).sum();
        let area = 2.0 * within * length + segments.len() as f64 * std::f64::consts::PI * within * within;
        let estimate = 1.25 * area / (cell * cell) + 8.0 * segments.len() as f64;
        let mut pairs: Vec<(u32, u32)> = Vec::with_capacity(estimate.min(1e7) as usize);
        for (s, (a, b)) in segments.iter().enumerate() {
            // Row by row, the cells whose centres lie within `within` of the segment: the
            // row's line meets the segment's capsule in one interval.
            let (y0, y1) = (a.y.min(b.y) - within, a.y.max(b.y) + within);
            let (j0, Some(j1)) = (ceil_index((y0 - lo.y) / cell - 0.5), floor_index((y1 - lo.y) / cell - 0.5)) else {
                continue;
            };
            for j in j0..=j1.min(ny - 1) {
                let yc = lo.y + (j as f64 + 0.5) * cell;
                if let Some((x0, x1)) = capsule_row(*a, *b, within, yc) {
                    if let Some(i1) = floor_index((x1 - lo.x) / cell - 0.5) {
                        for i in ceil_index((x0 - lo.x) / cell - 0.5)..=i1.min(nx - 1) {
                            pairs.push(((j * nx + i) as u32, s as u32));
                        }
                    }
                }
            }
        }
        self.layout = layout;
        self.lists.refill(nx * ny, &pairs);
    }

    /// The cell holding `p`, if inside the grid.
    pub fn cell_of(&self, p: Vec2) -> Option<usize> {
        let Layout { lo, cell, nx, ny } = self.layout;
        let (fx, fy) = ((p.x - lo.x) / cell, (p.y - lo.y) / cell);
        (fx >= 0.0 && fy >= 0.0 && (fx as usize) < nx && (fy as usize) < ny).then(|| fy as usize * nx + fx as usize)
    }

    /// Segment indices listed in cell `c`.
    pub fn in_cell(&self, c: usize) -> &[u32] {
        self.lists.get(c)
    }

    /// Candidates for `p`: every segment within `reach` of it, or `None` outside the grid.
    pub fn candidates(&self, p: Vec2) -> Option<&[u32]> {
        self.cell_of(p).map(|c| self.in_cell(c))
    }

    /// A cell's side (m): the one asked for, or larger where the extent was huge.
    pub fn cell(&self) -> f64 {
        self.layout.cell
    }

    /// Cells per row.
    pub fn nx(&self) -> usize {
        self.layout.nx
    }

    /// Number of cells.
    pub fn len(&self) -> usize {
        self.layout.nx * self.layout.ny
    }

    /// Centre of cell `c`.
    pub fn cell_center(&self, c: usize) -> Vec2 {
        let Layout { lo, cell, nx, .. } = self.layout;
        lo + Vec2::new(((c % nx) as f64 + 0.5) * cell, ((c / nx) as f64 + 0.5) * cell)
    }
}

/// A segment as a [`BoxGrid`] lists it: its ends (m, f32 as the galleries keep them) and the
/// lowest column and row of its box (so that a box query visits it once). Kept in the cell's
/// list itself, so a query reads its cells' lists in order and nothing else.
#[derive(Clone, Copy, Debug, Default)]
pub struct Listed {
    /// One end.
    pub a: [f32; 2],
    /// The other end.
    pub b: [f32; 2],
    first_cell: [u32; 2],
}

/// Segments bucketed into every cell their bounding box overlaps, for box queries.
#[derive(Clone, Debug, Default)]
pub struct BoxGrid {
    layout: Layout,
    lists: Buckets<Listed>,
}

impl BoxGrid {
    /// Asks the CPU to bring the lists into its cache.
    pub fn prefetch(&self) {
        self.lists.prefetch();
    }

    /// Buckets `segments` (`(a, b)` pairs, m) into cells of side `cell` (m), reusing the
    /// grid's buffers.
    pub fn rebuild(&mut self, segments: &[(Vec2, Vec2)], cell: f64) {
        let layout = Layout::covering(segments, cell, 0.0);
        let mut pairs = Vec::with_capacity(4 * segments.len());
        for (a, b) in segments {
            let ((i0, j0), (i1, j1)) = (layout.clamped(a.inf(b)), layout.clamped(a.sup(b)));
            let listed = Listed { a: to_f32(*a), b: to_f32(*b), first_cell: [i0 as u32, j0 as u32] };
            for j in j0..=j1 {
                for i in i0..=i1 {
                    pairs.push(((j * layout.nx + i) as u32, listed));
                }
            }
        }
        self.layout = layout;
        self.lists.refill(layout.nx * layout.ny, &pairs);
    }

    /// Calls `f` once with every segment whose bounding box overlaps the box `lo`..`hi` (and
    /// perhaps a few more nearby), in no particular order.
    pub fn for_each_in(&self, lo: Vec2, hi: Vec2, mut f: impl FnMut(&Listed)) {
        let ((i0, j0), (i1, j1)) = (self.layout.clamped(lo), self.layout.clamped(hi));
        for j in j0..=j1 {
            for i in i0..=i1 {
                for l in self.lists.get(j * self.layout.nx + i) {
                    // Only in the first cell the segment's box and the query's share.
                    let [si, sj] = l.first_cell;
                    if (si as usize == i || i == i0) && (sj as usize == j || j == j0) {
                        f(l);
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance from `p` to segment `a`–`b`, by projection.
    fn distance(p: Vec2, a: Vec2, b: Vec2) -> f64 {
        let d = b - a;
        let t = ((p - a).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
        (p - (a + t * d)).norm()
    }

    #[test]
    fn candidates_cover_every_segment_in_reach() {
        let segs: Vec<(Vec2, Vec2)> = (0..20)
            .map(|i| {
                let x = i as f64 * 0.37;
                (Vec2::new(x, (x * 1.3).sin()), Vec2::new(x + 0.37, ((x + 0.37) * 1.3).sin()))
            })
            .collect();
        let mut g = SegmentGrid::default();
        g.rebuild(&segs, 0.2, 0.5);
        let mut p = Vec2::new(-0.5, -1.5);
        while p.x < 8.0 {
            p.y = -1.5;
            while p.y < 1.5 {
                let cand = g.candidates(p).unwrap();
                for (s, (a, b)) in segs.iter().enumerate() {
                    if distance(p, *a, *b) <= 0.5 {
                        assert!(cand.contains(&(s as u32)), "segment {s} missing at {p:?}");
                    }
                }
                p.y += 0.07;
            }
            p.x += 0.07;
        }
    }

    #[test]
    fn listing_matches_the_distance_rule() {
        // Diagonal, horizontal, vertical and tiny segments.
        let segs = [
            (Vec2::new(0.1, 0.2), Vec2::new(1.3, 0.9)),
            (Vec2::new(-0.5, 0.4), Vec2::new(0.7, 0.4)),
            (Vec2::new(0.3, -0.6), Vec2::new(0.3, 0.8)),
            (Vec2::new(0.9, -0.2), Vec2::new(0.9001, -0.2)),
        ];
        let (cell, reach) = (0.23, 0.31);
        let mut g = SegmentGrid::default();
        g.rebuild(&segs, cell, reach);
        let within = reach + cell * std::f64::consts::FRAC_1_SQRT_2;
        for c in 0..g.len() {
            let centre = g.cell_center(c);
            for (s, (a, b)) in segs.iter().enumerate() {
                let dist = distance(centre, *a, *b);
                let listed = g.in_cell(c).contains(&(s as u32));
                assert!(listed || dist > within, "segment {s} missing from cell {c} at {dist}");
                assert!(!listed || dist <= within + 1e-9, "segment {s} listed in cell {c} at {dist}");
            }
        }
    }

    #[test]
    fn box_queries_visit_each_overlapping_segment_once() {
        let segs: Vec<(Vec2, Vec2)> = (0..30)
            .map(|i| {
                let x = i as f64 * 0.29;
                (Vec2::new(x, (x * 0.9).cos()), Vec2::new(x + 0.5, ((x + 0.5) * 1.7).sin()))
            })
            .collect();
        let mut g = BoxGrid::default();
        g.rebuild(&segs, 0.4);
        for (lo, hi) in [
            ((-1.0, -2.0), (10.0, 2.0)),
            ((1.0, -0.3), (2.2, 0.4)),
            ((3.3, 0.5), (3.4, 0.6)),
            ((20.0, 5.0), (21.0, 6.0)),
        ] {
            let (lo, hi) = (Vec2::new(lo.0, lo.1), Vec2::new(hi.0, hi.1));
            let mut seen = vec![0; segs.len()];
            g.for_each_in(lo, hi, |l| seen[segs.iter().position(|(a, _)| to_f32(*a) == l.a).unwrap()] += 1);
            for (s, (a, b)) in segs.iter().enumerate() {
                // Once if some cell of the box lists it, else not at all.
                let (q0, q1) = (g.layout.clamped(lo), g.layout.clamped(hi));
                let (s0, s1) = (g.layout.clamped(a.inf(b)), g.layout.clamped(a.sup(b)));
                let listed = q0.0.max(s0.0) <= q1.0.min(s1.0) && q0.1.max(s0.1) <= q1.1.min(s1.1);
                assert_eq!(seen[s], usize::from(listed), "segment {s} in box {lo:?}..{hi:?}");
                let overlaps = a.inf(b).x <= hi.x && a.sup(b).x >= lo.x && a.inf(b).y <= hi.y && a.sup(b).y >= lo.y;
                assert!(!overlaps || listed, "segment {s} missed in box {lo:?}..{hi:?}");
            }
        }
    }
}
