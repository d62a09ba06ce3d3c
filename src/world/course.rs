//! Courses for the RL task: a gallery plus its centre line (for progress and lateral offset),
//! a start and an exit; the paper's course and a seeded generator of random galleries.
//!
//! A random gallery is a smooth centre line with walls at half-widths from it. Narrow sections
//! squeeze the free corridor (and may shift it sideways); walls may be asymmetric. Every
//! generated corridor is at least `2·(passable_half_width + margin)` wide, so a formation
//! whose half-span at θ_min is `passable_half_width` (agent radius included) always fits.

use crate::error::{ConfigError, Result, require_non_negative, require_positive};
use crate::gallery::{Gallery, PAPER_UPPER_WALL, Side, Wall, WallConfig};
use crate::geometry::{Vec2, from_f32, round_f32, to_f32};
use crate::grid::SegmentGrid;
use rand::{Rng, RngExt};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Random-gallery generator settings. `difficulty` in [0, 1] scales every "hard" knob.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomGalleryConfig {
    /// 0 (easy) to 1 (hard). Default 0.5.
    pub difficulty: f64,
    /// If set, each gallery draws its difficulty uniformly from [`difficulty`, this]
    /// (a spread of difficulties for training). Default unset.
    pub difficulty_max: Option<f64>,
    /// Centre-line length range (m). Default [6, 8].
    pub length_m: [f64; 2],
    /// Half-width of the open corridor (m). Default 0.6.
    pub wide_half_width_m: f64,
    /// Most narrow sections; at difficulty d there are 1 + round(d·(max − 1)) of them. Default 3.
    pub max_narrow_sections: usize,
    /// Length range of a narrow section's flat part (m). Default [0.6, 1.5].
    pub narrow_length_m: [f64; 2],
    /// Length range of the ramps into and out of a narrow section (m). Default [0.5, 1.0].
    pub ramp_length_m: [f64; 2],
    /// Largest sideways shift of a narrow section's corridor, scaled by difficulty (m). Default 0.15.
    pub max_offset_m: f64,
    /// Largest heading swing of the centre line, scaled by difficulty (deg). Default 20.
    pub max_bend_deg: f64,
    /// Largest relative difference of the two walls' wide half-widths, scaled by difficulty. Default 0.2.
    pub asymmetry: f64,
    /// Extra free half-width kept beyond the formation's half-span at θ_min (m). Default 0.05.
    pub margin_m: f64,
}

impl Default for RandomGalleryConfig {
    fn default() -> Self {
        Self {
            difficulty: 0.5,
            difficulty_max: None,
            length_m: [6.0, 8.0],
            wide_half_width_m: 0.6,
            max_narrow_sections: 3,
            narrow_length_m: [0.6, 1.5],
            ramp_length_m: [0.5, 1.0],
            max_offset_m: 0.15,
            max_bend_deg: 20.0,
            asymmetry: 0.2,
            margin_m: 0.05,
        }
    }
}

fn check_range(key: &str, r: [f64; 2]) -> Result<()> {
    require_positive(&format!("{key}[0]"), r[0])?;
    if !(r[1].is_finite() && r[1] >= r[0]) {
        return Err(ConfigError::new(key, format!("needs [low, high] with high >= low, got {r:?}")));
    }
    Ok(())
}

impl RandomGalleryConfig {
    /// Checks every field; `key` prefixes the names in errors.
    pub fn validate(&self, key: &str) -> Result<()> {
        if !(0.0..=1.0).contains(&self.difficulty) {
            return Err(ConfigError::new(format!("{key}.difficulty"), format!("must lie in [0, 1], got {}", self.difficulty)));
        }
        if let Some(hi) = self.difficulty_max {
            if !(hi >= self.difficulty && hi <= 1.0) {
                return Err(ConfigError::new(
                    format!("{key}.difficulty_max"),
                    format!("must lie in [difficulty, 1] = [{}, 1], got {hi}", self.difficulty),
                ));
            }
        }
        check_range(&format!("{key}.length_m"), self.length_m)?;
        if self.length_m[0] < 2.0 {
            return Err(ConfigError::new(
                format!("{key}.length_m"),
                format!("must be at least 2 m (0.5 m run-in, 0.5 m past the exit), got {:?}", self.length_m),
            ));
        }
        if self.length_m[1] > 1000.0 || self.wide_half_width_m > 100.0 {
            return Err(ConfigError::new(key, "length_m up to 1000 m and wide_half_width_m up to 100 m"));
        }
        check_range(&format!("{key}.narrow_length_m"), self.narrow_length_m)?;
        check_range(&format!("{key}.ramp_length_m"), self.ramp_length_m)?;
        require_positive(&format!("{key}.wide_half_width_m"), self.wide_half_width_m)?;
        require_non_negative(&format!("{key}.max_offset_m"), self.max_offset_m)?;
        require_non_negative(&format!("{key}.max_bend_deg"), self.max_bend_deg)?;
        require_non_negative(&format!("{key}.margin_m"), self.margin_m)?;
        if !(0.0..0.9).contains(&self.asymmetry) {
            return Err(ConfigError::new(format!("{key}.asymmetry"), "must lie in [0, 0.9)"));
        }
        if self.max_narrow_sections == 0 {
            return Err(ConfigError::new(format!("{key}.max_narrow_sections"), "must be >= 1"));
        }
        Ok(())
    }
}

/// Which course an environment drives through.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum CourseConfig {
    /// The paper's gallery (§4.2), start at (0, 0), exit at x = 3.9 (end of the constriction).
    Paper {},
    /// A fresh random gallery every episode.
    Random(RandomGalleryConfig),
    /// Explicit walls and centre line.
    Walls {
        /// The walls.
        walls: Vec<WallConfig>,
        /// Centre line `[x, y]` vertices (m), at least two, from start to end.
        centerline: Vec<[f64; 2]>,
        /// Arc length of the start along the centre line (m). Default 0.5.
        #[serde(default = "default_start_s")]
        start_s: f64,
        /// Arc length every agent must pass to succeed (m). Default: the centre line's end − 0.5.
        #[serde(default)]
        exit_s: Option<f64>,
    },
}

fn default_start_s() -> f64 {
    0.5
}

impl Default for CourseConfig {
    fn default() -> Self {
        CourseConfig::Random(RandomGalleryConfig::default())
    }
}

/// A gallery with its centre line, start and exit.
#[derive(Clone, Debug)]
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

impl Course {
    /// A course from its parts; `key` names it in errors.
    pub fn new(gallery: Gallery, centerline: Vec<Vec2>, start_s: f64, exit_s: f64, key: &str) -> Result<Self> {
        // Vertices to f32 precision, as the walls'.
        let centerline: Vec<Vec2> = centerline.iter().map(|&p| round_f32(p)).collect();
        if centerline.len() < 2 || centerline.iter().any(|p| !p.x.is_finite() || !p.y.is_finite()) {
            return Err(ConfigError::new(format!("{key}.centerline"), format!("needs at least 2 points within ±{:e}", f32::MAX)));
        }
        let mut pieces = Vec::with_capacity(centerline.len() - 1);
        let mut length = 0.0;
        for w in centerline.windows(2) {
            let d = w[1] - w[0];
            let len = d.norm();
            if !(len > 0.0) {
                return Err(ConfigError::new(format!("{key}.centerline"), "has a zero-length segment"));
            }
            let dir = d / len;
            pieces.push(Piece { a: to_f32(w[0]), dir: to_f32(dir), len: len as f32, heading: dir.y.atan2(dir.x) as f32, s0: length });
            length += len;
        }
        if !(start_s.is_finite() && (0.0..length).contains(&start_s)) {
            return Err(ConfigError::new(format!("{key}.start_s"), format!("must lie in [0, {length}), got {start_s}")));
        }
        if !(exit_s.is_finite() && exit_s > start_s) {
            return Err(ConfigError::new(format!("{key}.exit_s"), format!("must exceed start_s = {start_s}, got {exit_s}")));
        }
        let segs: Vec<(Vec2, Vec2)> = centerline.windows(2).map(|w| (w[0], w[1])).collect();
        let index = SegmentGrid::new(&segs, 0.5, PROJECT_REACH);
        Ok(Self { gallery, centerline, pieces, start_s, exit_s, index })
    }

    /// The paper's course.
    pub fn paper() -> Self {
        let cl = vec![Vec2::new(PAPER_UPPER_WALL[0][0], 0.0), Vec2::new(PAPER_UPPER_WALL[5][0], 0.0)];
        Self::new(Gallery::paper(), cl, 0.5, 4.4, "gallery").expect("the paper's course is valid")
    }

    /// Builds the course a config names; random courses draw from `rng`. `passable_half_width`
    /// is the formation's half-span at θ_min plus the agent radius (m).
    pub fn from_config(cfg: &CourseConfig, passable_half_width: f64, rng: &mut impl Rng) -> Result<Self> {
        match cfg {
            CourseConfig::Paper {} => Ok(Self::paper()),
            CourseConfig::Random(r) => Ok(random_course(r, passable_half_width, rng)),
            CourseConfig::Walls { walls, centerline, start_s, exit_s } => {
                let walls = walls
                    .iter()
                    .enumerate()
                    .map(|(i, w)| Wall::new(&w.points, w.solid, &format!("gallery.walls[{i}]")))
                    .collect::<Result<Vec<_>>>()?;
                let cl: Vec<Vec2> = centerline.iter().map(|p| Vec2::new(p[0], p[1])).collect();
                let length: f64 = cl.windows(2).map(|w| (w[1] - w[0]).norm()).sum();
                Self::new(Gallery::from_walls(walls), cl, *start_s, exit_s.unwrap_or(length - 0.5), "gallery")
            }
        }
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

/// Smooth step 0 → 1 over [0, 1].
fn smooth(x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    x * x * (3.0 - 2.0 * x)
}

struct Narrow {
    start: f64,
    ramp_in: f64,
    flat: f64,
    ramp_out: f64,
    half_width: f64,
    offset: f64,
}

impl Narrow {
    /// Weight 0 (open) → 1 (fully narrow) at arc length s.
    fn weight(&self, s: f64) -> f64 {
        let a = self.start + self.ramp_in;
        let b = a + self.flat;
        smooth((s - self.start) / self.ramp_in).min(1.0 - smooth((s - b) / self.ramp_out))
    }

    fn end(&self) -> f64 {
        self.start + self.ramp_in + self.flat + self.ramp_out
    }
}

fn uniform(rng: &mut impl Rng, r: [f64; 2]) -> f64 {
    if r[1] > r[0] { rng.random_range(r[0]..r[1]) } else { r[0] }
}

/// Draws a random course (see the module docs). Sampling is every 0.4 m plus every narrow
/// section's breakpoints, so walls stay short polylines.
pub fn random_course(cfg: &RandomGalleryConfig, passable_half_width: f64, rng: &mut impl Rng) -> Course {
    let d = match cfg.difficulty_max {
        Some(hi) if hi > cfg.difficulty => rng.random_range(cfg.difficulty..=hi),
        _ => cfg.difficulty,
    };
    let length = uniform(rng, cfg.length_m);
    let start_s = 0.5;
    let exit_s = length - 0.5;
    let min_half = passable_half_width + cfg.margin_m;
    let wide = cfg.wide_half_width_m.max(min_half);
    // Wide half-widths of the two walls: asymmetric, never below the passable width.
    let skew = d * cfg.asymmetry * rng.random_range(-1.0..1.0);
    let (wide_up, wide_lo) = ((wide * (1.0 + skew)).max(min_half), (wide * (1.0 - skew)).max(min_half));

    // Narrow sections, placed one after another with random gaps, after a 0.5 m run-up.
    let count = 1 + (d * (cfg.max_narrow_sections as f64 - 1.0)).round() as usize;
    let mut narrows: Vec<Narrow> = Vec::new();
    let mut cursor = start_s + 0.5;
    for _ in 0..count {
        let ramp_in = uniform(rng, cfg.ramp_length_m);
        let flat = uniform(rng, cfg.narrow_length_m);
        let ramp_out = uniform(rng, cfg.ramp_length_m);
        let start = cursor + rng.random_range(0.0..0.6);
        if start + ramp_in + flat + ramp_out > exit_s - 0.3 {
            break;
        }
        // Narrower with difficulty (fully squeezed from d = 0.5 on at the most), never below
        // the passable half-width plus margin.
        let squeeze: f64 = rng.random_range(d..=(2.0 * d).clamp(1e-9, 1.0));
        let half_width = wide.min(wide_up.min(wide_lo)) - squeeze * (wide.min(wide_up.min(wide_lo)) - min_half);
        let offset = d * cfg.max_offset_m * rng.random_range(-1.0..1.0);
        let n = Narrow { start, ramp_in, flat, ramp_out, half_width: half_width.max(min_half), offset };
        cursor = n.end();
        narrows.push(n);
    }

    // Centre-line heading: two gentle sinusoids; the corridor stays within ±max_bend.
    let amp = d * cfg.max_bend_deg.to_radians();
    let (w1, w2) = (2.0 * PI / rng.random_range(3.0..6.0), 2.0 * PI / rng.random_range(4.0..8.0));
    let (p1, p2) = (rng.random_range(0.0..2.0 * PI), rng.random_range(0.0..2.0 * PI));
    let (a1, a2) = (amp * rng.random_range(0.3..0.7), amp * rng.random_range(0.0..0.3));
    let heading_at = |s: f64| a1 * ((w1 * s + p1).sin() - p1.sin()) + a2 * ((w2 * s + p2).sin() - p2.sin());

    let mut stations: Vec<f64> = (0..).map(|i| i as f64 * 0.4).take_while(|&s| s < length).collect();
    for n in &narrows {
        let a = n.start + n.ramp_in;
        let b = a + n.flat;
        stations.extend([n.start, n.start + 0.5 * n.ramp_in, a, b, b + 0.5 * n.ramp_out, n.end()]);
    }
    stations.push(length);
    stations.sort_by(f64::total_cmp);
    stations.dedup_by(|a, b| (*a - *b).abs() < 0.05);

    // Integrate the centre line from the start (origin, heading +x at s = start_s is not
    // required: the start sits at s = 0.5 wherever that lands).
    let mut center = Vec::with_capacity(stations.len());
    let (mut pos, mut prev_s) = (Vec2::new(-start_s, 0.0), 0.0);
    let mut up = Vec::with_capacity(stations.len());
    let mut lo = Vec::with_capacity(stations.len());
    for &s in &stations {
        // Midpoint rule for the heading over the step.
        let h = heading_at(0.5 * (s + prev_s));
        pos += (s - prev_s) * Vec2::new(h.cos(), h.sin());
        prev_s = s;
        let hs = heading_at(s);
        let normal = Vec2::new(-hs.sin(), hs.cos());
        let (mut hu, mut hl, mut off) = (wide_up, wide_lo, 0.0);
        for n in &narrows {
            let w = n.weight(s);
            if w > 0.0 {
                off = w * n.offset;
                hu = hu + w * (n.half_width - hu);
                hl = hl + w * (n.half_width - hl);
            }
        }
        center.push(pos);
        up.push(pos + normal * (off + hu));
        lo.push(pos + normal * (off - hl));
    }
    let to_cfg = |v: &[Vec2]| v.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>();
    let walls = vec![
        Wall::new(&to_cfg(&up), Side::Left, "random").expect("generated wall is valid"),
        Wall::new(&to_cfg(&lo), Side::Right, "random").expect("generated wall is valid"),
    ];
    Course::new(Gallery::from_walls(walls), center, start_s, exit_s, "random").expect("generated course is valid")
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{SeedableRng, rngs::StdRng};

    #[test]
    fn paper_projection() {
        let c = Course::paper();
        let p = c.project(Vec2::new(2.0, 0.1));
        assert!((p.s - 2.5).abs() < 1e-12 && (p.lateral - 0.1).abs() < 1e-12 && p.heading == 0.0);
        let (q, h) = c.point_at(0.5);
        assert!(q.norm() < 1e-12 && h == 0.0);
    }

    #[test]
    fn random_courses_keep_the_passable_width() {
        let passable = 0.4 * (PI / 6.0).sin() + 0.03;
        for seed in 0..100 {
            let mut rng = StdRng::seed_from_u64(seed);
            let cfg = RandomGalleryConfig { difficulty: (seed % 5) as f64 / 4.0, ..Default::default() };
            let c = random_course(&cfg, passable, &mut rng);
            // Sample the free width across the centre line every 5 cm.
            let mut s = 0.0;
            while s < c.length() - 0.05 {
                let (p, h) = c.point_at(s);
                let n = Vec2::new(-h.sin(), h.cos());
                let mut lo = -1.5;
                // The corridor may be shifted: find its free interval along the normal.
                let mut free = Vec::new();
                while lo < 1.5 {
                    if c.gallery.signed_distance(p + lo * n) > 0.0 {
                        free.push(lo);
                    }
                    lo += 0.01;
                }
                let width = free.last().unwrap() - free.first().unwrap();
                assert!(width >= 2.0 * (passable + 0.05) - 0.03, "seed {seed} s {s}: width {width}");
                s += 0.1;
            }
        }
    }

    #[test]
    fn centerline_beyond_f32_is_an_error() {
        let far = vec![Vec2::new(0.0, 0.0), Vec2::new(1e39, 0.0)];
        let e = Course::new(Gallery::paper(), far, 0.5, 1.0, "gallery").unwrap_err();
        assert_eq!(e.key, "gallery.centerline");
        let c = Course::new(Gallery::paper(), vec![Vec2::new(0.0, 0.1), Vec2::new(4.0, 0.1)], 0.5, 3.0, "g").unwrap();
        assert_eq!(c.centerline()[0].y, 0.1f32 as f64);
    }

    #[test]
    fn different_seeds_differ() {
        let cfg = RandomGalleryConfig::default();
        let a = random_course(&cfg, 0.23, &mut StdRng::seed_from_u64(1));
        let b = random_course(&cfg, 0.23, &mut StdRng::seed_from_u64(2));
        let a2 = random_course(&cfg, 0.23, &mut StdRng::seed_from_u64(1));
        assert_ne!(a.centerline(), b.centerline());
        assert_eq!(a.centerline(), a2.centerline());
    }
}
