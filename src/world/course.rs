//! A course for the RL task: a gallery plus its centre line (for progress and lateral
//! offset), a start and an exit. A data type: how courses are made is elsewhere
//! ([`generator`](super::generator), [`build`](super::build)).

use crate::error::{ConfigError, Result};
use crate::sim::geometry::{Vec2, from_f32, round_f32, to_f32};
use crate::world::gallery::{Gallery, PAPER_UPPER_WALL, check_polyline};
use crate::world::grid::{SegmentGrid, prefetch};

/// A gallery with its centre line, start and exit.
#[derive(Clone, Debug, Default)]
pub struct Course {
    /// The walls.
    pub gallery: Gallery,
    centerline: Vec<Vec2>,
    /// The centre line's segments, as the projection reads them.
    pieces: Vec<Piece>,
    /// Arc length of the start (m).
    pub start_s: f64,
    /// Arc length to pass for success (m).
    pub exit_s: f64,
    index: SegmentGrid,
}

/// One centre-line segment: start, unit direction, length and direction angle (f32, so
/// that two fit in a cache line), and arc length at the start.
#[derive(Clone, Copy, Debug)]
struct Piece {
    a: [f32; 2],
    dir: [f32; 2],
    len: f32,
    heading: f32,
    s0: f64,
}

impl Piece {
    fn a(&self) -> Vec2 {
        from_f32(self.a)
    }

    fn dir(&self) -> Vec2 {
        from_f32(self.dir)
    }
}

/// Projections farther than this from the centre line scan every segment (m); agents in
/// a random gallery's corridor are nearer.
const PROJECT_REACH: f64 = 0.75;

/// Where a point projects onto the centre line.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Projection {
    /// Arc length (m); extends linearly beyond both ends.
    pub s: f64,
    /// Signed offset, positive to the left of the direction of travel (m).
    pub lateral: f64,
    /// Direction of the centre line there (rad).
    pub heading: f64,
}

/// Agents on a course: their mean arc length (m), how many are past the exit, and the
/// formation's width across the centre line (the spread of their lateral offsets, m).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement {
    /// Mean arc length (m).
    pub mean_s: f64,
    /// Agents past the exit.
    pub past_exit: usize,
    /// Spread of the lateral offsets (m).
    pub width: f64,
}

impl Course {
    /// A course from its parts; `key` names it in errors.
    pub fn new(gallery: Gallery, centerline: Vec<Vec2>, start_s: f64, exit_s: f64, key: &str) -> Result<Self> {
        let mut c = Self::default();
        c.rebuild(gallery, &centerline, start_s, exit_s, key)?;
        Ok(c)
    }

    /// [`new`](Self::new) into this course's buffers (the next episode's course where the
    /// last one was in memory); on an error the course is left part-built, so only for
    /// courses that cannot fail (the generator's).
    pub(crate) fn rebuild(
        &mut self,
        gallery: Gallery,
        centerline: &[Vec2],
        start_s: f64,
        exit_s: f64,
        key: &str,
    ) -> Result<()> {
        let raw: Vec<[f64; 2]> = centerline.iter().map(|p| [p.x, p.y]).collect();
        check_polyline(&raw, &format!("{key}.centerline"))?;
        if centerline.len() < 2 {
            return Err(ConfigError::new(format!("{key}.centerline"), "needs at least 2 points"));
        }
        // Vertices to f32 precision, as the walls'.
        self.centerline.clear();
        self.centerline.extend(centerline.iter().map(|&p| round_f32(p)));
        self.pieces.clear();
        let mut length = 0.0;
        for w in self.centerline.windows(2) {
            let d = w[1] - w[0];
            let len = d.norm();
            if !(len > 0.0) {
                return Err(ConfigError::new(format!("{key}.centerline"), "has a zero-length segment"));
            }
            let dir = d / len;
            self.pieces.push(Piece {
                a: to_f32(w[0]),
                dir: to_f32(dir),
                len: len as f32,
                heading: dir.y.atan2(dir.x) as f32,
                s0: length,
            });
            length += len;
        }
        if !(start_s.is_finite() && (0.0..length).contains(&start_s)) {
            return Err(ConfigError::new(
                format!("{key}.start_s"),
                format!("must lie in [0, {length}), got {start_s}"),
            ));
        }
        if !(exit_s > start_s && exit_s <= length) {
            return Err(ConfigError::new(
                format!("{key}.exit_s"),
                format!("must lie in (start_s, centre-line length] = ({start_s}, {length}], got {exit_s}"),
            ));
        }
        let segs: Vec<(Vec2, Vec2)> = self.centerline.windows(2).map(|w| (w[0], w[1])).collect();
        self.index.rebuild(&segs, 0.5, PROJECT_REACH);
        (self.gallery, self.start_s, self.exit_s) = (gallery, start_s, exit_s);
        Ok(())
    }

    /// The paper's course.
    pub fn paper() -> Self {
        let cl = vec![Vec2::new(PAPER_UPPER_WALL[0][0], 0.0), Vec2::new(PAPER_UPPER_WALL[5][0], 0.0)];
        Self::new(Gallery::paper(), cl, 0.5, 4.4, "gallery").expect("the paper's course is valid")
    }

    /// A hash of everything that makes the course: walls and their solid sides, centre line,
    /// start and exit (for caches of what was computed for it).
    pub fn fingerprint(&self) -> u64 {
        use std::hash::{DefaultHasher, Hasher};
        let mut h = DefaultHasher::new();
        let mut points = |ps: &[Vec2]| {
            h.write_usize(ps.len());
            for p in ps {
                h.write_u64(p.x.to_bits());
                h.write_u64(p.y.to_bits());
            }
        };
        points(&self.centerline);
        for w in self.gallery.walls() {
            points(w.points());
        }
        for w in self.gallery.walls() {
            h.write_u8(w.solid_left().into());
        }
        h.write_u64(self.start_s.to_bits());
        h.write_u64(self.exit_s.to_bits());
        h.finish()
    }

    /// The first of the walls' open ends ([`Gallery::open_ends`]) that projects strictly
    /// between the start and the exit, with its arc length. Beyond an open end the wall's solid
    /// side runs on along its end segment ([`Gallery::signed_distance`]), so such an end puts an
    /// obstacle nobody drew in the course's way.
    pub fn open_end_inside(&self) -> Option<(usize, usize, Vec2, f64)> {
        let inside = |s: f64| self.start_s < s && s < self.exit_s;
        self.gallery.open_ends().into_iter().map(|(i, k, p)| (i, k, p, self.project(p).s)).find(|e| inside(e.3))
    }

    /// Where agents at `positions` are along the course.
    pub fn place(&self, positions: &[Vec2]) -> Placement {
        let (mut sum, mut past) = (0.0, 0);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in positions {
            let q = self.project(*p);
            sum += q.s;
            past += usize::from(q.s >= self.exit_s);
            lo = lo.min(q.lateral);
            hi = hi.max(q.lateral);
        }
        Placement { mean_s: sum / positions.len() as f64, past_exit: past, width: hi - lo }
    }

    /// Centre-line vertices (m).
    pub fn centerline(&self) -> &[Vec2] {
        &self.centerline
    }

    /// Total centre-line length (m).
    pub fn length(&self) -> f64 {
        let last = self.pieces.last().expect("a course has a segment");
        last.s0 + f64::from(last.len)
    }

    /// Position and direction of the centre line at arc length `s` (clamped to the line).
    pub fn point_at(&self, s: f64) -> (Vec2, f64) {
        let i = self.pieces.partition_point(|q| q.s0 <= s).max(1) - 1;
        let (q, a) = (&self.pieces[i], self.centerline[i]);
        let t = ((s - q.s0) / f64::from(q.len)).clamp(0.0, 1.0);
        (a + t * (self.centerline[i + 1] - a), f64::from(q.heading))
    }

    /// The widest free run across the centre line's normal at arc length `s`, as offsets from
    /// the line (m, + left) within ±`reach`, sampled every `step` m (so exact to `step`);
    /// `None` where no sample is free.
    pub fn free_interval(&self, s: f64, reach: f64, step: f64) -> Option<(f64, f64)> {
        let (p, h) = self.point_at(s);
        let n = Vec2::new(-h.sin(), h.cos());
        let (mut best, mut run): (Option<(f64, f64)>, Option<f64>) = (None, None);
        let count = (2.0 * reach / step).round() as usize;
        let mut i = 0;
        while i <= count {
            let d = self.gallery.signed_distance(p + (-reach + i as f64 * step) * n);
            // The distance is 1-Lipschitz: the samples nearer than |d| are on the same side, so
            // they are taken as one block (the result is that of testing each).
            let last = (i + ((d.abs() / step) * (1.0 - 1e-9)).floor() as usize).min(count);
            let t = -reach + last as f64 * step;
            if d > 0.0 {
                let lo = *run.get_or_insert(-reach + i as f64 * step);
                if best.is_none_or(|(a, b)| t - lo > b - a) {
                    best = Some((lo, t));
                }
            } else {
                run = None;
            }
            i = last + 1;
        }
        best
    }

    /// Asks the CPU to bring what an env step's queries read into its cache, so that a batch
    /// can ask for an env's course ahead of the queries.
    pub fn prefetch(&self) {
        self.gallery.prefetch();
        prefetch(&self.pieces);
        self.index.prefetch();
    }

    /// Projects `p` onto the nearest point of the centre line.
    pub fn project(&self, p: Vec2) -> Projection {
        if let Some(cand) = self.index.candidates(p) {
            let (dist, proj) = self.project_among(p, cand.iter().map(|&i| i as usize));
            if dist <= PROJECT_REACH {
                return proj;
            }
        }
        self.project_among(p, 0..self.centerline.len() - 1).1
    }

    fn project_among(&self, p: Vec2, segments: impl Iterator<Item = usize>) -> (f64, Projection) {
        let last = self.centerline.len() - 2;
        let (mut best, mut at) = (f64::INFINITY, (0, 0.0));
        for i in segments {
            let q = &self.pieces[i];
            let (a, dir, len) = (q.a(), q.dir(), f64::from(q.len));
            let along = (p - a).dot(&dir);
            // The first and last segments extend beyond the ends of the line.
            let t = match (i == 0, i == last) {
                (true, true) => along,
                (true, false) => along.min(len),
                (false, true) => along.max(0.0),
                _ => along.clamp(0.0, len),
            };
            let dist2 = (p - (a + t * dir)).norm_squared();
            if dist2 < best {
                (best, at) = (dist2, (i, t));
            }
        }
        let (i, t) = at;
        let q = &self.pieces[i];
        let (r, dir) = (p - q.a(), q.dir());
        let lateral = dir.x * r.y - dir.y * r.x;
        (best.sqrt(), Projection { s: q.s0 + t, lateral, heading: f64::from(q.heading) })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_projection() {
        let c = Course::paper();
        let p = c.project(Vec2::new(2.0, 0.1));
        assert!((p.s - 2.5).abs() < 1e-12 && (p.lateral - 0.1).abs() < 1e-12 && p.heading == 0.0);
        let (q, h) = c.point_at(0.5);
        assert!(q.norm() < 1e-12 && h == 0.0);
    }

    #[test]
    fn centerline_beyond_10_km_is_an_error() {
        let far = vec![Vec2::new(0.0, 0.0), Vec2::new(1e12, 0.0)];
        let e = Course::new(Gallery::paper(), far, 0.5, 1.0, "gallery").unwrap_err();
        assert_eq!(e.key, "gallery.centerline");
        let c = Course::new(Gallery::paper(), vec![Vec2::new(0.0, 0.1), Vec2::new(4.0, 0.1)], 0.5, 3.0, "g").unwrap();
        assert_eq!(c.centerline()[0].y, 0.1f32 as f64);
    }
}
