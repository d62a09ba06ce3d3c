//! Obstacle galleries (paper §4.2): walls as polylines with a solid side, signed clearance,
//! and agent–wall / agent–agent collisions.

use crate::error::{ConfigError, Result};
use crate::sim::geometry::{Vec2, from_f32, round_f32, to_f32};
use crate::world::grid::{BoxGrid, SegmentGrid, prefetch};
use serde::{Deserialize, Serialize};
use std::f64::consts::FRAC_1_SQRT_2;

/// Which side of a wall polyline, walking from its first point to its last, is solid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// Solid to the left of the walking direction.
    Left,
    /// Solid to the right of the walking direction.
    Right,
}

/// Upper wall of the paper's gallery; the lower wall is its mirror in y = 0.
pub const PAPER_UPPER_WALL: [[f64; 2]; 6] = [[-0.5, 0.6], [1.0, 0.6], [2.0, 0.3], [3.4, 0.3], [3.9, 0.6], [4.5, 0.6]];

/// Largest coordinate of a wall or centre-line vertex (m): 10 km, so that the grids behind
/// the queries stay a few MB.
pub const MAX_COORD_M: f64 = 1e4;
/// Most vertices of one wall or centre line.
pub const MAX_POINTS: usize = 10_000;

/// Checks a polyline's vertex count and coordinates (m) for `key`.
pub fn check_polyline(points: &[[f64; 2]], key: &str) -> Result<()> {
    if points.len() > MAX_POINTS {
        return Err(ConfigError::new(key, format!("at most {MAX_POINTS} points, got {}", points.len())));
    }
    if let Some(p) = points.iter().find(|p| !(p[0].abs() <= MAX_COORD_M && p[1].abs() <= MAX_COORD_M)) {
        return Err(ConfigError::new(key, format!("coordinates must lie within ±{MAX_COORD_M} m, got {p:?}")));
    }
    Ok(())
}

/// The orientation of `c` from the line a→b: + left, − right, 0 on it.
fn orient(a: Vec2, b: Vec2, c: Vec2) -> f64 {
    (b - a).perp(&(c - a))
}

/// Whether the closed segments ab and cd share a point.
fn segments_meet(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> bool {
    let (o1, o2, o3, o4) = (orient(a, b, c), orient(a, b, d), orient(c, d, a), orient(c, d, b));
    let within = |p: Vec2, q: Vec2, r: Vec2| {
        r.x >= p.x.min(q.x) && r.x <= p.x.max(q.x) && r.y >= p.y.min(q.y) && r.y <= p.y.max(q.y)
    };
    (o1 * o2 < 0.0 && o3 * o4 < 0.0)
        || (o1 == 0.0 && within(a, b, c))
        || (o2 == 0.0 && within(a, b, d))
        || (o3 == 0.0 && within(c, d, a))
        || (o4 == 0.0 && within(c, d, b))
}

/// The first pair of non-adjacent segments of a polyline that meet (a closed polyline's first
/// and last segments are adjacent), by a sweep over x.
fn self_intersection(points: &[Vec2]) -> Option<(usize, usize)> {
    let m = points.len() - 1;
    let closed = points[0] == points[m];
    let mut order: Vec<usize> = (0..m).collect();
    let min_x = |i: usize| points[i].x.min(points[i + 1].x);
    order.sort_by(|&i, &j| min_x(i).total_cmp(&min_x(j)));
    for (k, &i) in order.iter().enumerate() {
        let max_x = points[i].x.max(points[i + 1].x);
        for &j in order[k + 1..].iter().take_while(|&&j| min_x(j) <= max_x) {
            let (lo, hi) = (i.min(j), i.max(j));
            if hi == lo + 1 || (closed && lo == 0 && hi == m - 1) {
                continue;
            }
            if segments_meet(points[lo], points[lo + 1], points[hi], points[hi + 1]) {
                return Some((lo, hi));
            }
        }
    }
    None
}

/// The first two segments of different walls that cross (each as (wall, segment), the first
/// wall the lower), by a sweep over x; walls that only touch do not cross.
pub fn walls_crossing(walls: &[Wall]) -> Option<((usize, usize), (usize, usize))> {
    let ends = |(w, s): (usize, usize)| (walls[w].points[s], walls[w].points[s + 1]);
    let min_x = |seg: (usize, usize)| ends(seg).0.x.min(ends(seg).1.x);
    let mut order: Vec<(usize, usize)> =
        walls.iter().enumerate().flat_map(|(w, wall)| (0..wall.points.len() - 1).map(move |s| (w, s))).collect();
    order.sort_by(|&p, &q| min_x(p).total_cmp(&min_x(q)));
    for (k, &p) in order.iter().enumerate() {
        let (a, b) = ends(p);
        for &q in order[k + 1..].iter().take_while(|&&q| min_x(q) <= a.x.max(b.x)) {
            let (c, d) = ends(q);
            let strict = orient(a, b, c) * orient(a, b, d) < 0.0 && orient(c, d, a) * orient(c, d, b) < 0.0;
            if p.0 != q.0 && strict {
                return Some(if p.0 < q.0 { (p, q) } else { (q, p) });
            }
        }
    }
    None
}

/// A validated wall: vertices (to f32 precision: ~1e-7 relative) and the unit normals of
/// its segments pointing into free space.
#[derive(Clone, Debug)]
pub struct Wall {
    points: Vec<Vec2>,
    free_normals: Vec<Vec2>,
}

impl Wall {
    /// A wall from vertices and its solid side; `key` names it in errors.
    pub fn new(points: &[[f64; 2]], solid: Side, key: &str) -> Result<Self> {
        if points.len() < 2 {
            return Err(ConfigError::new(key, format!("a wall needs at least 2 points, got {}", points.len())));
        }
        check_polyline(points, key)?;
        // Stored to f32 precision, so that the queries' segment records stay small.
        let points: Vec<Vec2> = points.iter().map(|p| round_f32(Vec2::new(p[0], p[1]))).collect();
        let mut free_normals = Vec::with_capacity(points.len() - 1);
        for (s, w) in points.windows(2).enumerate() {
            let d = w[1] - w[0];
            let len = d.norm();
            if !(len > 0.0) {
                return Err(ConfigError::new(key, format!("segment {s} has zero length")));
            }
            // Left normal of the walking direction; free space is opposite the solid side.
            let left = Vec2::new(-d.y, d.x) / len;
            free_normals.push(if solid == Side::Left { -left } else { left });
        }
        if let Some((i, j)) = self_intersection(&points) {
            return Err(ConfigError::new(key, format!("crosses itself: segments {i} and {j} meet")));
        }
        Ok(Self { points, free_normals })
    }

    /// Vertices (m).
    pub fn points(&self) -> &[Vec2] {
        &self.points
    }

    /// Whether the solid side is on the left of the walking direction.
    pub fn solid_left(&self) -> bool {
        let d = self.points[1] - self.points[0];
        self.free_normals[0].dot(&Vec2::new(-d.y, d.x)) < 0.0
    }

    /// Whether the wall closes on itself (its last vertex is its first): an obstacle's outline,
    /// with no open end.
    pub fn is_closed(&self) -> bool {
        self.points.len() > 2 && self.points.first() == self.points.last()
    }

    /// Distance along the unit ray `origin + t·dir` to its first crossing of the wall, or
    /// `max` if it crosses none within `max` (m).
    pub fn ray(&self, origin: Vec2, dir: Vec2, max: f64) -> f64 {
        self.points.windows(2).fold(max, |best, w| ray_segment(origin, dir, w[0], w[1] - w[0], best))
    }
}

/// Distance along the unit ray `origin + t·dir` to segment `a`–`a + d`, if below `best`;
/// else `best`.
fn ray_segment(origin: Vec2, dir: Vec2, a: Vec2, d: Vec2, best: f64) -> f64 {
    let denom = dir.x * d.y - dir.y * d.x;
    if denom.abs() < 1e-15 {
        return best;
    }
    let w = a - origin;
    let t = (w.x * d.y - w.y * d.x) / denom;
    let u = (w.x * dir.y - w.y * dir.x) / denom;
    if t >= 0.0 && t < best && (0.0..=1.0).contains(&u) { t } else { best }
}

/// One wall segment, oriented with free space on its left: `a` to `b`. Kept small (its
/// wall's vertices are f32 values), as the queries read many of them.
#[derive(Clone, Copy, Debug)]
struct Segment {
    a: [f32; 2],
    b: [f32; 2],
}

impl Segment {
    fn new(a: Vec2, b: Vec2) -> Self {
        Self { a: to_f32(a), b: to_f32(b) }
    }

    fn a(&self) -> Vec2 {
        from_f32(self.a)
    }

    fn b(&self) -> Vec2 {
        from_f32(self.b)
    }
}

/// The distance between the segments `a`–`b` and `c`–`d` (m): 0 if they cross.
fn segments_apart(a: Vec2, b: Vec2, c: Vec2, d: Vec2) -> f64 {
    if segments_meet(a, b, c, d) {
        return 0.0;
    }
    let to = |p: Vec2, s: Vec2, e: Vec2| {
        let v = e - s;
        let t = if v.norm_squared() > 0.0 { ((p - s).dot(&v) / v.norm_squared()).clamp(0.0, 1.0) } else { 0.0 };
        (p - (s + t * v)).norm()
    };
    to(a, c, d).min(to(b, c, d)).min(to(c, a, b)).min(to(d, a, b))
}

/// The left normal of `v` (not normalised): into free space for an oriented segment.
fn left_of(v: Vec2) -> Vec2 {
    Vec2::new(-v.y, v.x)
}

/// Distances beyond this are reported as this by the indexed queries (m): enough for
/// collisions and near misses, small enough that each grid cell lists few segments.
pub const QUERY_REACH: f64 = 0.2;
const CELL: f64 = 0.25;
const RAY_CELL: f64 = 0.5;

/// The grids behind the fast queries.
#[derive(Clone, Debug, Default)]
struct Index {
    /// Segments within reach of each cell, for clearances.
    near: SegmentGrid,
    /// Bit `c` set when cell `c`'s centre is inside an obstacle (a bit each, so that a
    /// course's sides take a cache line or two).
    inside: Vec<u64>,
    /// Segments by bounding box, for rays.
    boxes: BoxGrid,
}

/// A set of walls, with a grid index for fast clearance and ray queries.
#[derive(Clone, Debug, Default)]
pub struct Gallery {
    walls: Vec<Wall>,
    segments: Vec<Segment>,
    /// Side tests at each segment's `a` and `b` ends: the mean free normal at an interior
    /// vertex (read only for the nearest segment, so kept apart).
    end_normals: Vec<[[f32; 2]; 2]>,
    index: Option<Index>,
}

impl Gallery {
    /// The paper's gallery: the upper wall of [`PAPER_UPPER_WALL`] (solid above) and its mirror.
    pub fn paper() -> Self {
        let lower: Vec<[f64; 2]> = PAPER_UPPER_WALL.iter().map(|p| [p[0], -p[1]]).collect();
        Self::from_walls(vec![
            Wall::new(&PAPER_UPPER_WALL, Side::Left, "paper").expect("paper wall is valid"),
            Wall::new(&lower, Side::Right, "paper").expect("paper wall is valid"),
        ])
    }

    /// A gallery of the given walls, indexed for fast queries.
    pub fn from_walls(walls: Vec<Wall>) -> Self {
        let mut g = Self::default();
        g.rebuild(walls);
        g
    }

    /// [`from_walls`](Self::from_walls) into this gallery's buffers (a new gallery of an
    /// env's next episode stays where its last one was in memory).
    pub fn rebuild(&mut self, walls: Vec<Wall>) {
        let count: usize = walls.iter().map(|w| w.free_normals.len()).sum();
        let (segments, end_normals) = (&mut self.segments, &mut self.end_normals);
        segments.clear();
        end_normals.clear();
        segments.reserve(count);
        end_normals.reserve(count);
        for w in &walls {
            let m = w.free_normals.len();
            // A closed wall's first and last segments meet at an interior vertex.
            let closed = w.is_closed();
            for (s, pts) in w.points.windows(2).enumerate() {
                let n = w.free_normals[s];
                let n_a = if s > 0 || closed { w.free_normals[(s + m - 1) % m] + n } else { n };
                let n_b = if s + 1 < m || closed { n + w.free_normals[(s + 1) % m] } else { n };
                if left_of(pts[1] - pts[0]).dot(&n) > 0.0 {
                    segments.push(Segment::new(pts[0], pts[1]));
                    end_normals.push([to_f32(n_a), to_f32(n_b)]);
                } else {
                    segments.push(Segment::new(pts[1], pts[0]));
                    end_normals.push([to_f32(n_b), to_f32(n_a)]);
                }
            }
        }
        self.walls = walls;
        if self.segments.is_empty() {
            self.index = None;
            return;
        }
        let mut index = self.index.take().unwrap_or_default();
        let ends: Vec<(Vec2, Vec2)> = self.segments.iter().map(|s| (s.a(), s.b())).collect();
        index.near.rebuild(&ends, CELL, QUERY_REACH);
        let sides = cell_sides(&index.near, |c| {
            let cand = index.near.in_cell(c).iter().map(|&i| i as usize);
            if self.nearest(index.near.cell_center(c), cand) < 0.0 { -1 } else { 1 }
        });
        index.inside.clear();
        index.inside.resize(sides.len().div_ceil(64), 0);
        for (c, _) in sides.iter().enumerate().filter(|(_, s)| **s < 0) {
            index.inside[c / 64] |= 1 << (c % 64);
        }
        index.boxes.rebuild(&ends, RAY_CELL);
        self.index = Some(index);
    }

    /// Asks the CPU to bring what the queries read into its cache (for a batch, ahead of them).
    pub fn prefetch(&self) {
        prefetch(&self.segments);
        prefetch(&self.end_normals);
        if let Some(index) = &self.index {
            index.near.prefetch();
            prefetch(&index.inside);
            index.boxes.prefetch();
        }
    }

    /// The walls.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }

    /// The walls' open ends, as (wall, 0 for its first point or 1 for its last, the point): the
    /// ends of the walls that are not closed, unless they touch another wall.
    pub fn open_ends(&self) -> Vec<(usize, usize, Vec2)> {
        // Wall i's segments are `first[i]..first[i + 1]`.
        let first: Vec<usize> = std::iter::once(0)
            .chain(self.walls.iter().scan(0, |n, w| {
                *n += w.free_normals.len();
                Some(*n)
            }))
            .collect();
        let touches_another = |i: usize, p: Vec2| {
            let tolerance = 1e-6 * (1.0 + p.norm());
            let touches = |j: usize| {
                let sg = &self.segments[j];
                !(first[i]..first[i + 1]).contains(&j) && segments_apart(p, p, sg.a(), sg.b()) <= tolerance
            };
            // The grid lists every segment that near; outside it, every segment is a candidate.
            match self.index.as_ref().and_then(|x| x.near.cell_of(p).map(|c| x.near.in_cell(c))) {
                Some(listed) => listed.iter().any(|&j| touches(j as usize)),
                None => (0..self.segments.len()).any(touches),
            }
        };
        let mut ends = Vec::new();
        for (i, w) in self.walls.iter().enumerate().filter(|(_, w)| !w.is_closed()) {
            for (k, p) in [(0, w.points[0]), (1, w.points[w.points.len() - 1])] {
                if !touches_another(i, p) {
                    ends.push((i, k, p));
                }
            }
        }
        ends
    }

    /// Signed distance from `p` to the nearest of the `candidates` segments (+∞ if none).
    fn nearest(&self, p: Vec2, candidates: impl Iterator<Item = usize>) -> f64 {
        let (mut best, mut at) = (f64::INFINITY, None);
        for i in candidates {
            let sg = &self.segments[i];
            let (a, d) = (sg.a(), sg.b() - sg.a());
            let t = ((p - a).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
            let r = p - (a + t * d);
            let dist2 = r.norm_squared();
            if dist2 < best {
                (best, at) = (dist2, Some((i, t, r, d)));
            }
        }
        let Some((i, t, r, d)) = at else { return f64::INFINITY };
        let n = if t <= 0.0 {
            from_f32(self.end_normals[i][0])
        } else if t >= 1.0 {
            from_f32(self.end_normals[i][1])
        } else {
            left_of(d)
        };
        if r.dot(&n) < 0.0 { -best.sqrt() } else { best.sqrt() }
    }

    /// Signed distance from `p` to the nearest wall (m): positive on the free side; +∞ with
    /// no walls. Beyond a wall's open ends the side is that of its end segment. Scans every segment; see [`signed_distance_capped`](Self::signed_distance_capped).
    pub fn signed_distance(&self, p: Vec2) -> f64 {
        self.nearest(p, 0..self.segments.len())
    }

    /// [`signed_distance`](Self::signed_distance) clamped to ±[`QUERY_REACH`], from the grid:
    /// only the segments near `p` are tested.
    pub fn signed_distance_capped(&self, p: Vec2) -> f64 {
        let Some(Index { near: grid, inside, .. }) = &self.index else { return QUERY_REACH };
        let Some(c) = grid.cell_of(p) else {
            return self.signed_distance(p).clamp(-QUERY_REACH, QUERY_REACH);
        };
        let d = self.nearest(p, grid.in_cell(c).iter().map(|&i| i as usize));
        // Within reach the nearest candidate is the nearest wall.
        if d.abs() < QUERY_REACH {
            return d;
        }
        // Beyond it the point is on its cell centre's side, which the inside bit holds, when no
        // wall can cross the way there: in a listed cell when half a diagonal is within reach
        // (cells of the size asked for), in an unlisted one when the bits were spread from
        // cell to cell without crossing a wall (cells up to reach / (1 − 1/√2)).
        let cell = grid.cell();
        let bit_holds = if grid.in_cell(c).is_empty() {
            cell * (1.0 - FRAC_1_SQRT_2) <= QUERY_REACH
        } else {
            cell * FRAC_1_SQRT_2 < QUERY_REACH
        };
        if bit_holds {
            return if inside[c / 64] >> (c % 64) & 1 == 1 { -QUERY_REACH } else { QUERY_REACH };
        }
        // In the larger cells of a huge gallery: the nearest candidate's side when nothing
        // unlisted can be nearer, else that of the nearest of every segment.
        let unlisted_beyond = QUERY_REACH + cell * FRAC_1_SQRT_2 - (p - grid.cell_center(c)).norm();
        let d = if d.abs() < unlisted_beyond { d } else { self.signed_distance(p) };
        d.clamp(-QUERY_REACH, QUERY_REACH)
    }

    /// What a point moving straight from `a` to `b` keeps from the walls (m), capped at
    /// [`QUERY_REACH`]: the least distance between the segment and a wall, 0 if it crosses
    /// one, and the capped signed distance of `a` if `a` is inside an obstacle.
    pub fn sweep_distance(&self, a: Vec2, b: Vec2) -> f64 {
        let at_a = self.signed_distance_capped(a);
        let Some(index) = self.index.as_ref().filter(|_| at_a > 0.0) else { return at_a };
        let reach = Vec2::repeat(QUERY_REACH);
        let mut least = at_a;
        index.boxes.for_each_in(a.inf(&b) - reach, a.sup(&b) + reach, |l| {
            least = least.min(segments_apart(a, b, from_f32(l.a), from_f32(l.b)));
        });
        least
    }

    /// Distance along a unit ray to the nearest wall, capped at `max` (m); 0 if `origin`
    /// is inside an obstacle.
    pub fn ray(&self, origin: Vec2, dir: Vec2, max: f64) -> f64 {
        let (mut out, mut exits) = ([(max, max)], [(max, max)]);
        // One station whose left is `dir`.
        self.station_rays(origin, Vec2::new(dir.y, -dir.x), &[0.0], max, &mut out, &mut exits);
        let (left, right) = out[0];
        // Inside an obstacle one edge is negative, or both are 0.
        if right < 0.0 || left < 0.0 { 0.0 } else { left }
    }

    /// Look-ahead rays across a line: for each station `st` (m along the unit `dir` from
    /// `origin`, in increasing order), the free run across the line nearest to the point
    /// `origin + st·dir`, as `(left edge, right edge)` into `out`: the offset of its left edge
    /// to the left (`dir` turned +90°) and of its right edge to the right, each capped at
    /// `max` (m). At a free point these are the free distances to either side; at a point
    /// inside an obstacle the run lies to one side, so one edge is negative (−the distance to
    /// where the run begins), and both are 0 if no run begins within `max`. `exits` is scratch
    /// of the same length. The walls near the stations' band are gathered once.
    pub fn station_rays(
        &self,
        origin: Vec2,
        dir: Vec2,
        stations: &[f64],
        max: f64,
        out: &mut [(f64, f64)],
        exits: &mut [(f64, f64)],
    ) {
        debug_assert!(stations.windows(2).all(|w| w[0] < w[1]), "stations must increase");
        out.fill((max, max));
        exits.fill((max, max));
        let (Some(index), Some(&u0), Some(&u1)) = (&self.index, stations.first(), stations.last()) else { return };
        let left = Vec2::new(-dir.y, dir.x);
        let corners = [u0 * dir + max * left, u0 * dir - max * left, u1 * dir + max * left, u1 * dir - max * left];
        let lo = origin + corners.iter().fold(corners[0], |m, c| m.inf(c));
        let hi = origin + corners.iter().fold(corners[0], |m, c| m.sup(c));
        // Each side keeps its nearest crossing into an obstacle (`out`) and out of one (`exits`).
        index.boxes.for_each_in(lo, hi, |l| {
            let (ra, rb) = (from_f32(l.a) - origin, from_f32(l.b) - origin);
            let (ua, ub) = (ra.dot(&dir), rb.dot(&dir));
            let (umin, umax) = (ua.min(ub), ua.max(ub));
            let (va, vb) = (ra.dot(&left), rb.dot(&left));
            if umax < u0 || umin > u1 || ua == ub || va.min(vb) > max || va.max(vb) < -max {
                return;
            }
            let n_left = left_of(rb - ra).dot(&left);
            let first = stations.partition_point(|&st| st < umin);
            for ((&st, o), e) in stations[first..].iter().zip(&mut out[first..]).zip(&mut exits[first..]) {
                if st > umax {
                    break;
                }
                let v = va + (st - ua) / (ub - ua) * (vb - va);
                let (enter, exit, dist, leaves) = if v >= 0.0 {
                    (&mut o.0, &mut e.0, v, n_left > 0.0)
                } else {
                    (&mut o.1, &mut e.1, -v, n_left < 0.0)
                };
                let side = if leaves { exit } else { enter };
                *side = side.min(dist);
            }
        });
        for ((&st, o), e) in stations.iter().zip(out.iter_mut()).zip(exits.iter()) {
            // The nearest crossing tells whether the point is inside an obstacle.
            let nearest = o.0.min(o.1).min(e.0).min(e.1);
            let inside = if nearest < max {
                e.0 == nearest || e.1 == nearest
            } else {
                self.signed_distance_capped(origin + st * dir) < 0.0
            };
            if inside {
                // The run begins where the nearer exit is and ends at the next wall beyond it.
                *o = if nearest >= max {
                    (0.0, 0.0)
                } else if e.0 <= e.1 {
                    (o.0, -e.0)
                } else {
                    (-e.1, o.1)
                };
            }
        }
    }

    /// Per-agent clearance (signed distance minus `radius`, m) into `out`; returns the minimum.
    pub fn clearances(&self, positions: &[Vec2], radius: f64, out: &mut [f64]) -> f64 {
        self.fill_clearances(positions, radius, out, Self::signed_distance)
    }

    /// [`clearances`](Self::clearances) from the grid, each capped at [`QUERY_REACH`] − `radius`.
    pub fn clearances_capped(&self, positions: &[Vec2], radius: f64, out: &mut [f64]) -> f64 {
        self.fill_clearances(positions, radius, out, Self::signed_distance_capped)
    }

    fn fill_clearances(&self, positions: &[Vec2], radius: f64, out: &mut [f64], dist: fn(&Self, Vec2) -> f64) -> f64 {
        let mut min = f64::INFINITY;
        for (c, p) in out.iter_mut().zip(positions) {
            *c = dist(self, *p) - radius;
            min = min.min(*c);
        }
        min
    }
}

/// The side (±1) of every cell's centre. A cell listing segments lists every segment within
/// reach + half its diagonal of its centre, so the nearest of them is the nearest wall and
/// gives the side exactly. A cell listing none has no wall that near, so (in cells up to
/// reach / (1 − 1/√2)) no wall crosses the way to a neighbour's centre: it takes the side of
/// the nearest listing cell, found breadth
/// first (nearest, so that the side does not come round a wall's open end, where the sign
/// convention flips with no wall in between).
fn cell_sides(grid: &SegmentGrid, listed_side: impl Fn(usize) -> i8) -> Vec<i8> {
    let (nx, n) = (grid.nx(), grid.len());
    let mut sides = vec![0i8; n];
    let mut queue = std::collections::VecDeque::with_capacity(n);
    for (c, side) in sides.iter_mut().enumerate() {
        if !grid.in_cell(c).is_empty() {
            *side = listed_side(c);
            queue.push_back(c);
        }
    }
    while let Some(c) = queue.pop_front() {
        let (i, j, side) = (c % nx, c / nx, sides[c]);
        let mut visit = |d: usize| {
            if sides[d] == 0 {
                sides[d] = side;
                queue.push_back(d);
            }
        };
        if i > 0 {
            visit(c - 1);
        }
        if i + 1 < nx {
            visit(c + 1);
        }
        if j > 0 {
            visit(c - nx);
        }
        if c + nx < n {
            visit(c + nx);
        }
    }
    sides
}

/// Number of agent pairs closer than two radii (bodies overlapping).
pub fn agent_collisions(positions: &[Vec2], radius: f64) -> usize {
    let mut count = 0;
    overlapping_pairs(positions, radius, |_, _| {
        count += 1;
        true
    });
    count
}

/// The first overlapping pair found (closer than two radii), if any.
pub fn first_overlap(positions: &[Vec2], radius: f64) -> Option<(usize, usize)> {
    let mut found = None;
    overlapping_pairs(positions, radius, |i, j| {
        found = Some((i.min(j), i.max(j)));
        false
    });
    found
}

/// Calls `visit(i, j)` for each pair closer than two radii until it returns false: every pair
/// for a few agents; for many, a grid of cells two radii wide, sorted, each agent against its
/// own cell and the next four (O(N log N) plus the pairs found, wherever the agents stand).
fn overlapping_pairs(p: &[Vec2], radius: f64, mut visit: impl FnMut(usize, usize) -> bool) {
    let reach = 2.0 * radius;
    let limit = reach * reach;
    let close = |i: usize, j: usize| (p[i] - p[j]).norm_squared() < limit;
    if p.len() <= 64 {
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                if close(i, j) && !visit(i, j) {
                    return;
                }
            }
        }
        return;
    }
    // Non-finite positions fall in some cell; their distances are never below the limit.
    let cell = |v: Vec2| ((v.x / reach).floor() as i64, (v.y / reach).floor() as i64);
    let mut order: Vec<((i64, i64), usize)> = p.iter().enumerate().map(|(i, &v)| (cell(v), i)).collect();
    order.sort_unstable();
    let members = |c: (i64, i64)| {
        let start = order.partition_point(|e| e.0 < c);
        order[start..].iter().take_while(move |e| e.0 == c).map(|e| e.1)
    };
    for (k, &((cx, cy), i)) in order.iter().enumerate() {
        let same = order[k + 1..].iter().take_while(|e| e.0 == (cx, cy)).map(|e| e.1);
        let (x1, y0, y1) = (cx.saturating_add(1), cy.saturating_sub(1), cy.saturating_add(1));
        let next = [(cx, y1), (x1, y0), (x1, cy), (x1, y1)];
        for j in same.chain(next.into_iter().flat_map(members)) {
            if close(i, j) && !visit(i, j) {
                return;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_gallery_signed_distance() {
        let g = Gallery::paper();
        // Centre of the narrow section: 0.3 m to either wall (the walls are f32 values).
        assert!((g.signed_distance(Vec2::new(2.7, 0.0)) - 0.3).abs() < 1e-7);
        // Inside the upper obstacle.
        assert!((g.signed_distance(Vec2::new(2.7, 0.5)) + 0.2).abs() < 1e-7);
        // Near a convex corner from the free side and from inside.
        assert!(g.signed_distance(Vec2::new(1.0, 0.55)) > 0.0);
        assert!(g.signed_distance(Vec2::new(1.0, 0.65)) < 0.0);
        // Reflex corner at (2.0, 0.3): below is free, above is solid.
        assert!(g.signed_distance(Vec2::new(2.0, 0.29)) > 0.0);
        assert!(g.signed_distance(Vec2::new(2.0, 0.31)) < 0.0);
    }

    #[test]
    fn rays_hit_the_paper_walls() {
        let g = Gallery::paper();
        assert!((g.ray(Vec2::new(2.5, 0.0), Vec2::new(0.0, 1.0), 5.0) - 0.3).abs() < 1e-7);
        assert!((g.ray(Vec2::new(0.0, 0.1), Vec2::new(0.0, -1.0), 5.0) - 0.7).abs() < 1e-7);
        assert_eq!(g.ray(Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), 2.0), 2.0);
        assert_eq!(g.ray(Vec2::new(2.5, 0.5), Vec2::new(0.0, -1.0), 2.0), 0.0);
    }

    #[test]
    fn a_station_inside_an_obstacle_reads_the_nearest_free_run() {
        let g = Gallery::paper();
        let (mut out, mut exits) = ([(0.0, 0.0); 2], [(0.0, 0.0); 2]);
        // Above the constriction's upper wall (y = 0.3, solid above) and in the corridor.
        g.station_rays(Vec2::new(2.5, 0.4), Vec2::new(1.0, 0.0), &[0.0, 0.5], 2.0, &mut out, &mut exits);
        let ((l, r), (l2, r2)) = (out[0], out[1]);
        assert!((l + 0.1).abs() < 1e-6 && (r - 0.7).abs() < 1e-6, "{:?}", out[0]);
        assert!((l2 + 0.1).abs() < 1e-6 && (r2 - 0.7).abs() < 1e-6, "{:?}", out[1]);
        g.station_rays(Vec2::new(2.5, 0.0), Vec2::new(1.0, 0.0), &[0.0, 0.5], 2.0, &mut out, &mut exits);
        assert!((out[0].0 - 0.3).abs() < 1e-6 && (out[0].1 - 0.3).abs() < 1e-6);
    }

    #[test]
    fn capped_queries_agree_with_full_scans() {
        let random = (0..5u64).map(|seed| {
            // Straight corridors: the scan below stays within the walls' extent along x.
            let families = crate::world::config::FamilyWeights::only("necks").unwrap();
            let cfg = crate::world::config::RandomGalleryConfig {
                difficulty: seed as f64 / 4.0,
                families,
                ..Default::default()
            };
            let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(seed + 5);
            let foot = crate::world::generator::Footprint { half_width_m: 0.23, length_m: 0.41 };
            crate::world::generator::random_course(&cfg, &foot, &mut rng).gallery
        });
        for g in std::iter::once(Gallery::paper()).chain(random) {
            // Within the walls' extent: beyond their open ends the side is a convention.
            let x_end = g.walls().iter().map(|w| w.points().last().unwrap().x).fold(f64::INFINITY, f64::min);
            let x_start = g.walls().iter().map(|w| w.points()[0].x).fold(f64::NEG_INFINITY, f64::max);
            let mut p = Vec2::new(x_start + 0.05, -1.2);
            while p.x < x_end - 0.05 {
                p.y = -1.2;
                while p.y < 1.2 {
                    let exact = g.signed_distance(p).clamp(-QUERY_REACH, QUERY_REACH);
                    assert!((g.signed_distance_capped(p) - exact).abs() < 1e-12, "at {p:?}");
                    for dir in [Vec2::new(0.0, 1.0), Vec2::new(0.6, -0.8), Vec2::new(-1.0, 0.0)] {
                        let full = if g.signed_distance(p) < 0.0 {
                            0.0
                        } else {
                            g.walls().iter().map(|w| w.ray(p, dir, 1.3)).fold(1.3, f64::min)
                        };
                        assert!((g.ray(p, dir, 1.3) - full).abs() < 1e-12, "ray at {p:?} {dir:?}");
                        // Stations across `dir`, this point among them.
                        let heading = Vec2::new(dir.y, -dir.x);
                        let (mut out, mut exits) = ([(0.0, 0.0); 3], [(0.0, 0.0); 3]);
                        g.station_rays(p - 0.3 * heading, heading, &[-0.2, 0.3, 1.1], 1.3, &mut out, &mut exits);
                        let (l, r) = out[1];
                        if g.signed_distance(p) >= 0.0 {
                            assert!(
                                (l - full).abs() < 1e-12 && (r - g.ray(p, -dir, 1.3)).abs() < 1e-12,
                                "station at {p:?}"
                            );
                        } else {
                            assert!(l < 0.0 || r < 0.0 || (l, r) == (0.0, 0.0), "station inside at {p:?}");
                        }
                    }
                    p.y += 0.043;
                }
                p.x += 0.047;
            }
        }
    }

    #[test]
    fn capped_queries_agree_with_full_scans_in_a_huge_gallery() {
        // 10 km of extent coarsens the grid to 5 m cells, wider than the query's reach: a point
        // beyond reach may lie across a wall from its cell's centre. A wall with a zigzag of
        // 0.3 m steps along a diagonal, closed so that the sides are no convention anywhere.
        let mut pts: Vec<[f64; 2]> = (0..40).map(|k| [k as f64 * 0.3, if k % 2 == 0 { 0.0 } else { 0.3 }]).collect();
        pts.extend([[1e4, 1e4], [1e4, -1.0], [0.0, 0.0]]);
        let g = Gallery::from_walls(vec![Wall::new(&pts, Side::Left, "w").unwrap()]);
        assert!(g.index.as_ref().unwrap().near.cell() > 1.0);
        let mut rng = <rand::rngs::StdRng as rand::SeedableRng>::seed_from_u64(3);
        let mut beyond = 0;
        for _ in 0..20_000 {
            let p = Vec2::new(
                rand::RngExt::random_range(&mut rng, -1.0..13.0),
                rand::RngExt::random_range(&mut rng, -1.0..2.0),
            );
            let exact = g.signed_distance(p).clamp(-QUERY_REACH, QUERY_REACH);
            beyond += usize::from(exact.abs() == QUERY_REACH);
            assert_eq!(g.signed_distance_capped(p), exact, "at {p:?}");
        }
        assert!(beyond > 5_000, "{beyond} points beyond reach");
    }

    #[test]
    fn a_closed_wall_is_an_obstacle_with_no_open_end() {
        // An L closing at its reflex corner, counter-clockwise: solid inside.
        let l = [[1.0, 1.0], [1.0, 2.0], [0.0, 2.0], [0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 1.0]];
        let wall = Wall::new(&l, Side::Left, "l").unwrap();
        assert!(wall.is_closed() && !Wall::new(&l[..4], Side::Left, "l").unwrap().is_closed());
        let g = Gallery::from_walls(vec![wall]);
        for (p, inside) in [
            ([0.9, 0.9], true),
            ([0.99, 1.5], true),
            ([1.5, 0.99], true),
            ([1.05, 1.05], false),
            ([1.01, 1.5], false),
            ([1.5, 1.01], false),
            ([-0.05, 1.0], false),
            ([2.5, 2.5], false),
        ] {
            let p = Vec2::new(p[0], p[1]);
            let d = g.signed_distance(p);
            assert_eq!(d < 0.0, inside, "at {p:?}: {d}");
            assert!((g.signed_distance_capped(p) - d.clamp(-QUERY_REACH, QUERY_REACH)).abs() < 1e-12, "at {p:?}");
        }
    }

    #[test]
    fn agent_pairs() {
        let p = [Vec2::new(0.0, 0.0), Vec2::new(0.05, 0.0), Vec2::new(1.0, 0.0)];
        assert_eq!(agent_collisions(&p, 0.03), 1);
        assert_eq!(agent_collisions(&p, 0.02), 0);
        // Many agents take the sweep; it counts what testing every pair counts.
        let mut x = 0.5f64;
        let many: Vec<Vec2> = (0..2000)
            .map(|_| {
                x = (x * 3.9 * (1.0 - x)).clamp(1e-6, 1.0 - 1e-6);
                let y = (x * 7919.0).fract();
                Vec2::new(3.0 * x, 3.0 * y)
            })
            .collect();
        let every_pair = |r: f64| {
            (0..many.len())
                .flat_map(|i| (i + 1..many.len()).map(move |j| (i, j)))
                .filter(|&(i, j)| (many[i] - many[j]).norm_squared() < 4.0 * r * r)
                .count()
        };
        for r in [0.005, 0.03] {
            assert!(every_pair(r) > 0);
            assert_eq!(agent_collisions(&many, r), every_pair(r));
        }
        // A line across x (the start line of a formation heading along x), below zero in y.
        let line: Vec<Vec2> = (0..3000).map(|i| Vec2::new(1.0, -100.0 + 0.05 * i as f64)).collect();
        assert_eq!(agent_collisions(&line, 0.03), 2999);
        assert_eq!(agent_collisions(&line, 0.02), 0);
        assert_eq!(first_overlap(&p, 0.03), Some((0, 1)));
    }

    #[test]
    fn walls_that_cross_each_other_are_found_and_walls_that_touch_are_not() {
        let wall = |p: &[[f64; 2]]| Wall::new(p, Side::Left, "w").unwrap();
        let base = wall(&[[0.0, 0.0], [1.0, 0.0], [2.0, 0.0]]);
        let crossing = wall(&[[5.0, 5.0], [1.5, 1.0], [1.5, -1.0]]);
        assert_eq!(walls_crossing(&[base.clone(), crossing]), Some(((0, 1), (1, 1))));
        let touching = wall(&[[1.5, 1.0], [1.5, 0.0]]);
        let apart = wall(&[[0.0, 1.0], [2.0, 1.0]]);
        assert_eq!(walls_crossing(&[base, touching, apart]), None);
    }

    #[test]
    fn self_crossing_walls_are_refused() {
        let e = Wall::new(&[[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, -1.0]], Side::Left, "w").unwrap_err();
        assert!(e.reason.contains("segments 0 and 2 meet"), "{e}");
        // A closed loop meets itself only where it closes; a U-turn touching nothing is fine.
        Wall::new(&[[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 0.0]], Side::Left, "w").unwrap();
        Wall::new(&[[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [0.0, 1.0]], Side::Left, "w").unwrap();
        // Collinear overlap, and touching a vertex, count.
        assert!(Wall::new(&[[0.0, 0.0], [2.0, 0.0], [2.0, 1.0], [1.0, 0.0]], Side::Left, "w").is_err());
    }

    #[test]
    fn walls_are_stored_to_f32_precision() {
        let w = Wall::new(&[[0.1, 0.0], [1.0, 1e-9]], Side::Left, "w").unwrap();
        assert_eq!(w.points()[0].x, 0.1f32 as f64);
        let e = Wall::new(&[[0.0, 0.0], [1e39, 0.0]], Side::Left, "gallery.walls[2]").unwrap_err();
        assert_eq!(e.key, "gallery.walls[2]");
    }

    #[test]
    fn bad_walls_are_errors() {
        let e = Wall::new(&[[0.0, 0.0]], Side::Left, "gallery.walls[0]").unwrap_err();
        assert_eq!(e.key, "gallery.walls[0]");
        assert!(Wall::new(&[[0.0, 0.0], [0.0, 0.0]], Side::Left, "w").is_err());
    }
}
