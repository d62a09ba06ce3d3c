//! The seeded generator of random galleries: a mixture of families ([`FamilyWeights`]) drawn
//! at a difficulty.
//!
//! A gallery is a centre line of straight runs and circular arcs with a corridor around it,
//! given by keyframes of the corridor's offset from the centre line and its half-width, joined
//! by straight wall segments (sharp corners) or cosine blends (smooth walls). Every corridor
//! is at least `2·(passable_half_width + margin)` wide, so a formation whose half-span at
//! θ_min is `passable_half_width` (agent radius included) always fits; its open parts are at
//! least as wide as the low end of `open_half_width_m`, which must hold the formation at 180°.
//!
//! [`FamilyWeights`]: crate::world::config::FamilyWeights

use crate::sim::geometry::Vec2;
use crate::world::config::RandomGalleryConfig;
use crate::world::course::Course;
use crate::world::gallery::{Side, Wall};
use rand::{Rng, RngExt};

/// Arc length of the start (m).
const START_S: f64 = 0.5;
/// Sampling of arcs and smooth ramps (m).
const STEP: f64 = 0.1;
/// Smallest radius of an inner wall on a curve (m).
const INNER_RADIUS: f64 = 0.8;

/// At arc length `s`, the corridor's centre is `offset` from the centre line (+ left) and
/// `half` wide on either side of it (m).
#[derive(Clone, Copy, Debug)]
struct Key {
    s: f64,
    offset: f64,
    half: f64,
}

/// A piece of the centre line: `length` m turning by `turn` rad (0: straight).
#[derive(Clone, Copy, Debug)]
struct Piece {
    length: f64,
    turn: f64,
}

fn uniform(rng: &mut impl Rng, r: [f64; 2]) -> f64 {
    if r[1] > r[0] { rng.random_range(r[0]..r[1]) } else { r[0] }
}

/// One gallery's draw: its difficulty and the widths it works between.
struct Draw<'a> {
    cfg: &'a RandomGalleryConfig,
    d: f64,
    open: f64,
    narrowest: f64,
    exit_s: f64,
}

impl Draw<'_> {
    /// A neck's half-width: narrower with difficulty, never below the narrowest.
    fn squeezed(&self, rng: &mut impl Rng, most: f64) -> f64 {
        let lo = (0.3 * self.d).min(most);
        let s = rng.random_range(lo..=(0.45 + self.d).min(most).max(lo));
        self.open - s * (self.open - self.narrowest)
    }

    /// Up to `1 + round(d·(max_necks − 1))` necks from `from` on, each possibly offset or
    /// one-sided, with chambers (back to the open width) between.
    fn necks(&self, rng: &mut impl Rng, from: f64, most_squeeze: f64, keys: &mut Vec<Key>) {
        let c = self.cfg;
        let most = 1 + (self.d * (c.max_necks as f64 - 1.0)).round() as usize;
        let count = rng.random_range(1..=most);
        let mut cursor = from;
        for i in 0..count {
            let start = cursor + if i == 0 { rng.random_range(0.1..1.5) } else { rng.random_range(0.3..1.5) };
            let (ramp_in, flat, ramp_out) =
                (uniform(rng, c.ramp_length_m), uniform(rng, c.neck_length_m), uniform(rng, c.ramp_length_m));
            if start + ramp_in > self.exit_s - 0.2 {
                break;
            }
            let half = self.squeezed(rng, most_squeeze);
            let room = self.open - half;
            let offset = if rng.random_bool(c.one_sided_prob * self.d) {
                if rng.random_bool(0.5) { room } else { -room }
            } else {
                rng.random_range(-1.0..=1.0) * (self.d * c.max_offset_m).min(room)
            };
            let (a, b) = (start + ramp_in, start + ramp_in + flat);
            keys.extend([
                Key { s: start, offset: 0.0, half: self.open },
                Key { s: a, offset, half },
                Key { s: b, offset, half },
                Key { s: b + ramp_out, offset: 0.0, half: self.open },
            ]);
            cursor = b + ramp_out;
        }
    }

    /// A long taper to a narrow half-width that holds to the end or opens again.
    fn funnel(&self, rng: &mut impl Rng, keys: &mut Vec<Key>) {
        let t0 = START_S + rng.random_range(0.3..1.5);
        let t1 = t0 + rng.random_range(2.0..6.0);
        let half = self.squeezed(rng, 1.0);
        keys.extend([Key { s: t0, offset: 0.0, half: self.open }, Key { s: t1, offset: 0.0, half }]);
        if rng.random_bool(0.5) {
            let t2 = t1 + uniform(rng, self.cfg.neck_length_m);
            keys.extend([
                Key { s: t2, offset: 0.0, half },
                Key { s: t2 + rng.random_range(0.3..1.5), offset: 0.0, half: self.open },
            ]);
        }
    }

    /// A curve or an S-bend turning `total` rad in all, after a straight run-in.
    fn bends(&self, rng: &mut impl Rng, length: f64, total: f64) -> Vec<Piece> {
        let run_in = rng.random_range(0.8..2.0);
        let room = (length - run_in - 0.5).max(0.0);
        let min_radius = self.open + INNER_RADIUS;
        // The arcs must fit in the room left: a tighter radius, down to the smallest, else less turn.
        let total = total.min(room / min_radius);
        let radius =
            if total > 0.0 { rng.random_range(min_radius..=(2.5 * min_radius)).min(room / total) } else { 0.0 };
        let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let turns =
            if rng.random_bool(0.4) { vec![sign * total] } else { vec![sign * total / 2.0, -sign * total / 2.0] };
        let mut pieces = vec![Piece { length: run_in, turn: 0.0 }];
        let mut used = run_in;
        for t in turns.into_iter().filter(|t| *t != 0.0) {
            pieces.push(Piece { length: radius * t.abs(), turn: t });
            used += radius * t.abs();
        }
        pieces.push(Piece { length: (length - used).max(1e-3), turn: 0.0 });
        pieces
    }
}

/// Which family a gallery comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Family {
    Necks,
    Funnel,
    Bends,
    Open,
}

fn family(rng: &mut impl Rng, cfg: &RandomGalleryConfig) -> Family {
    let f = &cfg.families;
    let weights =
        [(Family::Necks, f.necks), (Family::Funnel, f.funnel), (Family::Bends, f.bends), (Family::Open, f.open)];
    let mut x = rng.random_range(0.0..weights.iter().map(|w| w.1).sum::<f64>());
    for (fam, w) in weights {
        if x < w {
            return fam;
        }
        x -= w;
    }
    Family::Necks
}

/// Draws a random course (see the module docs).
pub fn random_course(cfg: &RandomGalleryConfig, passable_half_width: f64, rng: &mut impl Rng) -> Course {
    let mut course = Course::default();
    random_course_into(cfg, passable_half_width, rng, &mut course);
    course
}

/// [`random_course`] into `course`'s buffers: the same course for the same draws, kept where
/// the last one was in memory (so a batch's courses do not scatter over the heap as episodes
/// end).
pub fn random_course_into(
    cfg: &RandomGalleryConfig,
    passable_half_width: f64,
    rng: &mut impl Rng,
    course: &mut Course,
) {
    let d = match cfg.difficulty_max {
        Some(hi) if hi > cfg.difficulty => rng.random_range(cfg.difficulty..=hi),
        _ => cfg.difficulty,
    };
    let length = uniform(rng, cfg.length_m);
    let narrowest = passable_half_width + cfg.margin_m;
    let mut draw =
        Draw { cfg, d, open: uniform(rng, cfg.open_half_width_m).max(narrowest), narrowest, exit_s: length - 0.5 };
    let sharp = rng.random_bool(cfg.sharp_prob);
    let turn = d * cfg.max_turn_deg.to_radians() * rng.random_range(0.3..=1.0);
    let mut keys = Vec::new();
    let mut pieces = vec![Piece { length, turn: 0.0 }];
    match family(rng, cfg) {
        Family::Necks => draw.necks(rng, START_S, 1.0, &mut keys),
        Family::Funnel => draw.funnel(rng, &mut keys),
        Family::Bends => {
            pieces = draw.bends(rng, length, turn);
            if rng.random_bool(0.6) {
                draw.necks(rng, START_S, 1.0, &mut keys);
            }
        }
        Family::Open => {
            let [lo, hi] = cfg.open_half_width_m;
            draw.open = draw.open.max(rng.random_range(lo.max(0.8).min(hi)..=hi));
            if rng.random_bool(0.5) {
                pieces = draw.bends(rng, length, turn.min(20f64.to_radians()));
            }
            if rng.random_bool(0.5) {
                draw.necks(rng, START_S, 0.3, &mut keys);
            }
        }
    }
    keys.insert(0, Key { s: 0.0, offset: 0.0, half: draw.open });
    build(&pieces, &keys, sharp, length, draw.exit_s, course);
}

/// The corridor (offset, half-width) at `s`: keyframes joined linearly (sharp) or by a cosine.
fn corridor(keys: &[Key], s: f64, sharp: bool) -> (f64, f64) {
    let Some(i) = keys.iter().rposition(|k| k.s <= s) else { return (keys[0].offset, keys[0].half) };
    let Some(b) = keys.get(i + 1) else { return (keys[i].offset, keys[i].half) };
    let a = keys[i];
    let mut t = if b.s > a.s { (s - a.s) / (b.s - a.s) } else { 1.0 };
    if !sharp {
        t = 0.5 - 0.5 * (std::f64::consts::PI * t).cos();
    }
    (a.offset + t * (b.offset - a.offset), a.half + t * (b.half - a.half))
}

/// The centre line's point and heading at arc length `s`.
fn centre(pieces: &[Piece], s: f64) -> (Vec2, f64) {
    let (mut p, mut h, mut left) = (Vec2::zeros(), 0.0f64, s);
    for q in pieces {
        let ds = left.min(q.length);
        let k = q.turn / q.length;
        if k == 0.0 {
            p += ds * Vec2::new(h.cos(), h.sin());
        } else {
            p += Vec2::new((h + k * ds).sin() - h.sin(), h.cos() - (h + k * ds).cos()) / k;
        }
        h += k * ds;
        left -= ds;
        if left <= 0.0 {
            break;
        }
    }
    (p, h)
}

/// Drops vertices in line with their neighbours.
fn simplify(points: Vec<Vec2>) -> Vec<Vec2> {
    let mut out: Vec<Vec2> = Vec::with_capacity(points.len());
    for p in points {
        if let [.., a, b] = out[..] {
            let (u, v) = (b - a, p - b);
            if (u.x * v.y - u.y * v.x).abs() < 1e-9 && u.dot(&v) > 0.0 {
                *out.last_mut().expect("two points") = p;
                continue;
            }
        }
        if out.last().is_none_or(|q| (q - p).norm() > 1e-6) {
            out.push(p);
        }
    }
    out
}

fn build(pieces: &[Piece], keys: &[Key], sharp: bool, length: f64, exit_s: f64, course: &mut Course) {
    let mut stations: Vec<f64> = vec![0.0, length];
    let mut s0 = 0.0;
    for q in pieces {
        let n = if q.turn == 0.0 { 1 } else { (q.length / STEP).ceil() as usize };
        stations.extend((1..=n).map(|i| s0 + q.length * i as f64 / n as f64));
        s0 += q.length;
    }
    for w in keys.windows(2) {
        stations.push(w[0].s);
        if !sharp {
            let n = ((w[1].s - w[0].s) / STEP).ceil() as usize;
            stations.extend((1..n).map(|i| w[0].s + (w[1].s - w[0].s) * i as f64 / n as f64));
        }
    }
    stations.retain(|s| (0.0..=length).contains(s));
    stations.sort_by(f64::total_cmp);
    stations.dedup_by(|a, b| (*a - *b).abs() < 1e-6);
    let (mut centre_line, mut up, mut lo) = (Vec::new(), Vec::new(), Vec::new());
    for &s in &stations {
        let (p, h) = centre(pieces, s);
        let normal = Vec2::new(-h.sin(), h.cos());
        let (offset, half) = corridor(keys, s, sharp);
        centre_line.push(p);
        up.push(p + normal * (offset + half));
        lo.push(p + normal * (offset - half));
    }
    let to_cfg = |v: Vec<Vec2>| simplify(v).iter().map(|p| [p.x, p.y]).collect::<Vec<_>>();
    let walls = vec![
        Wall::new(&to_cfg(up), Side::Left, "random").expect("generated wall is valid"),
        Wall::new(&to_cfg(lo), Side::Right, "random").expect("generated wall is valid"),
    ];
    let centre_line = simplify(centre_line);
    let mut gallery = std::mem::take(&mut course.gallery);
    gallery.rebuild(walls);
    course.rebuild(gallery, &centre_line, START_S, exit_s, "random").expect("generated course is valid");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::config::FamilyWeights;
    use rand::{SeedableRng, rngs::StdRng};

    fn free_width(c: &Course, s: f64) -> f64 {
        c.free_interval(s, 3.0, 0.01).map_or(0.0, |(lo, hi)| hi - lo + 0.01)
    }

    #[test]
    fn every_family_keeps_the_passable_width_and_room_at_the_start() {
        let passable = 0.4 * (std::f64::consts::PI / 6.0).sin() + 0.03;
        let only = |w: [f64; 4]| FamilyWeights { necks: w[0], funnel: w[1], bends: w[2], open: w[3] };
        let families = [
            only([1.0, 0.0, 0.0, 0.0]),
            only([0.0, 1.0, 0.0, 0.0]),
            only([0.0, 0.0, 1.0, 0.0]),
            only([0.0, 0.0, 0.0, 1.0]),
        ];
        for (f, families) in families.into_iter().enumerate() {
            for seed in 0..30 {
                let mut rng = StdRng::seed_from_u64(seed);
                let cfg = RandomGalleryConfig {
                    difficulty: (seed % 5) as f64 / 4.0,
                    families: families.clone(),
                    ..Default::default()
                };
                let c = random_course(&cfg, passable, &mut rng);
                assert!(c.exit_s < c.length() && (3.9..=15.1).contains(&c.length()), "family {f} seed {seed}");
                let mut s = 0.1;
                while s < c.length() - 0.1 {
                    let width = free_width(&c, s);
                    assert!(width >= 2.0 * (passable + cfg.margin_m) - 0.025, "family {f} seed {seed} s {s}: {width}");
                    s += 0.1;
                }
                assert!(free_width(&c, c.start_s) >= 0.99, "family {f} seed {seed}: no room for the line at the start");
            }
        }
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

    #[test]
    fn the_centre_line_follows_its_arcs() {
        let pieces = [
            Piece { length: 1.0, turn: 0.0 },
            Piece { length: std::f64::consts::FRAC_PI_2, turn: std::f64::consts::FRAC_PI_2 },
        ];
        let (p, h) = centre(&pieces, 1.0 + std::f64::consts::FRAC_PI_2);
        assert!((p - Vec2::new(2.0, 1.0)).norm() < 1e-12 && (h - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }
}
