//! The seeded generator of random galleries: a mixture of families ([`FamilyWeights`]) drawn
//! at a difficulty.
//!
//! A gallery is a centre line of straight runs and circular arcs with a corridor around it,
//! given by keyframes of the corridor's offset from the centre line and its half-width, joined
//! by straight wall segments (sharp corners) or cosine blends (smooth walls), and may hold thin
//! walls (`thin.rs`). Every corridor is at least `2·(passable_half_width + margin)`
//! wide, so a formation whose half-span at θ_min is `passable_half_width` (agent radius
//! included) always fits across it; its open parts are at least as wide as the low end of
//! `open_half_width_m`, which must hold the formation at 180°.
//!
//! With the coverage knobs (`short_ramp_prob`, `blade_prob`, `wide_hall_prob`, `max_sections`,
//! `min_inner_radius_m`, `reach_m`) at their defaults that width argument is the guarantee, and
//! the galleries are the ones the generator always drew, seed for seed. The features those knobs
//! turn on keep a sufficient condition for the formation folded at θ_min, taken as its bounding
//! box ([`Footprint`]): `ℓ` long and `2W` wide, `W` the passable half-width, with
//! `h = W + m` (`m` the margin) the half-width of the narrowest way:
//! - *Ways.* A neck's corridor holds the band of its own offset and half-width along its ramps as
//!   well as its flat part, whatever the ramps' length: each wall moves monotonically between the
//!   hall and the neck. A blade or a tooth leaves a band of half-width `h` beside it, between its
//!   end and the hall's wall. The box flown along a band's axis, heading along the centre line,
//!   clears both sides by `m`.
//! - *Chambers.* Before and after a short-ramp neck, a thin wall, any neck of a wide hall and the
//!   first neck of a later section, the hall is open for at least `ℓ + 0.2 m` (the start counts
//!   as open): the box, wholly in the open hall, shifts from one band's axis to the next standing
//!   (every axis lies within `open − h` of the centre line).
//! - *Bends.* A band of half-width `h` round an arc whose inner edge has radius `ρ` holds the box
//!   turning round the arc's centre, its inner side anywhere from the inner edge to `m / 2` off
//!   it, when `(ρ + 2W + m/2)² + ℓ²/4 ≤ (ρ + 2h)²` (its outer corners then clear the outer edge),
//!   that is `ρ ≥ ℓ²/(12m) − 2W − 1.25m`; it enters and leaves the arc from the straight tangent
//!   to it, which holds it wherever the arc does. With `min_inner_radius_m` other than the
//!   default every inner wall keeps at least that radius (a band's
//!   inner edge is never nearer the arc's centre than the hall's inner wall), and an S-bend has a
//!   straight of `ℓ + 0.2 m` between its arcs, where the box crosses from the inner side of one to
//!   that of the other. (The default 0.8 m is well above the need of the default formation,
//!   0.2 m.) Beyond 180° a bend is an S-bend of two arcs of at most 180° each, whose legs keep
//!   twice the inner radius apart.
//! - *Reach.* With `reach_m` set, every band's middle lies within it of the centre line.
//! - *Pillars* (`pillars.rs`) stand free in the open hall of a straight stretch, a chamber from
//!   its ends, from the section's start and from each other, and leave a band of half-width `h`
//!   on one side or both, its middle within `reach_m` of the centre line (0.45 m when unset).
//! - *Sections* join end to end only where the centre line keeps its corridor clear of the line
//!   before it (`centreline.rs`); a section that would not is drawn straight, else the gallery
//!   ends before it.
//!
//! [`FamilyWeights`]: crate::world::config::FamilyWeights

use crate::sim::geometry::Vec2;
use crate::world::centreline::{BendShape, Piece, bends, centre, clear_of_itself, straights};
use crate::world::config::RandomGalleryConfig;
use crate::world::corridor::{Key, side_walls};
use crate::world::course::Course;
use crate::world::gallery::{Side, Wall};
use crate::world::pillars::{self, DEFAULT_REACH_M, Outline, Room};
use crate::world::thin::{self, Hall, Thin};
use rand::{Rng, RngExt};

/// Arc length of the start (m).
const START_S: f64 = 0.5;
/// Smallest radius of an inner wall on a curve at the default knobs (m).
const INNER_RADIUS: f64 = 0.8;
/// Length range of a short ramp (m).
const SHORT_RAMP_M: [f64; 2] = [0.02, 0.1];
/// Open hall kept beyond the footprint's length in a chamber (m): room for the lattice of a
/// search and for the formation turned or unfolded.
const CHAMBER_SLACK_M: f64 = 0.2;

/// The room a formation needs, folded at θ_min with its heading along the corridor.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Footprint {
    /// Half-span across the heading, agent radius included: the narrowest half-corridor it
    /// fits (m).
    pub half_width_m: f64,
    /// Extent along the heading, tip to tail, agent radius included at either end (m).
    pub length_m: f64,
}

impl Footprint {
    /// Hall it needs between two ways to shift from one to the other (m).
    fn chamber(&self) -> f64 {
        self.length_m + CHAMBER_SLACK_M
    }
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
    foot: Footprint,
    /// Largest offset of a way's middle from the centre line (m); +∞ unbounded.
    reach: f64,
    /// Whether the hall is a wide one.
    wide: bool,
    /// The pillars drawn so far, in the line's coordinates.
    pillars: Vec<Outline>,
}

impl Draw<'_> {
    /// A neck's half-width: narrower with difficulty, never below the narrowest.
    fn squeezed(&self, rng: &mut impl Rng, most: f64) -> f64 {
        let lo = (0.3 * self.d).min(most);
        let s = rng.random_range(lo..=(0.45 + self.d).min(most).max(lo));
        self.open - s * (self.open - self.narrowest)
    }

    /// Up to `1 + round(d·(max_necks − 1))` necks from `from` on, each possibly offset or
    /// one-sided, with chambers (back to the open width) between; `chamber`: the first keeps
    /// a chamber's length from `from`.
    fn necks(&self, rng: &mut impl Rng, from: f64, most_squeeze: f64, keys: &mut Vec<Key>, chamber: bool) {
        let c = self.cfg;
        let most = 1 + (self.d * (c.max_necks as f64 - 1.0)).round() as usize;
        let count = rng.random_range(1..=most);
        let mut cursor = from;
        let mut after_short = false;
        for i in 0..count {
            let mut start = cursor + if i == 0 { rng.random_range(0.1..1.5) } else { rng.random_range(0.3..1.5) };
            let (mut ramp_in, flat, mut ramp_out) =
                (uniform(rng, c.ramp_length_m), uniform(rng, c.neck_length_m), uniform(rng, c.ramp_length_m));
            if (i == 0 && chamber) || (i > 0 && (after_short || self.wide)) {
                start = start.max(cursor + self.foot.chamber());
            }
            if start + ramp_in > self.exit_s - 0.2 {
                break;
            }
            let (mut half, room) = {
                let half = self.squeezed(rng, most_squeeze);
                (half, self.open - half)
            };
            let offset = if rng.random_bool(c.one_sided_prob * self.d) {
                let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
                // The way's middle within reach; the far wall stays in the hall's.
                let mid = room.min(self.reach);
                if mid < room {
                    half = (self.open - mid + half) / 2.0;
                    side * (self.open - half)
                } else {
                    side * room
                }
            } else {
                rng.random_range(-1.0..=1.0) * (self.d * c.max_offset_m).min(room).min(self.reach)
            };
            after_short = c.short_ramp_prob > 0.0 && rng.random_bool(c.short_ramp_prob * self.d);
            if after_short {
                (ramp_in, ramp_out) = (uniform(rng, SHORT_RAMP_M), uniform(rng, SHORT_RAMP_M));
                if i > 0 || chamber {
                    start = start.max(cursor + self.foot.chamber());
                }
                if start + ramp_in > self.exit_s - 0.2 {
                    break;
                }
            }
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

    /// A long taper from `from` on to a narrow half-width that holds to the end or opens again.
    fn funnel(&self, rng: &mut impl Rng, from: f64, keys: &mut Vec<Key>) {
        let t0 = from + rng.random_range(0.3..1.5);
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

    /// How a bend is drawn: at the default inner radius as the generator always drew, else
    /// tighter with difficulty down to what the folded formation needs (see the module docs).
    fn bend_shape(&self) -> BendShape {
        let knob = self.cfg.min_inner_radius_m;
        if knob == INNER_RADIUS {
            return BendShape { min_radius: self.open + INNER_RADIUS, link: 0.0 };
        }
        let (l, w, m) = (self.foot.length_m, self.foot.half_width_m, self.narrowest - self.foot.half_width_m);
        let needs = if m > 0.0 { l * l / (12.0 * m) - 2.0 * w - 1.25 * m } else { f64::INFINITY };
        let inner = (INNER_RADIUS + self.d * (knob - INNER_RADIUS)).max(needs);
        BendShape { min_radius: self.open + inner, link: self.foot.chamber() }
    }

    /// One section of family `fam` after `pieces`: its centre line, or `None` (and no keys)
    /// when it would not keep clear of the line before it even straight; its keys into `keys`.
    fn section(
        &mut self,
        rng: &mut impl Rng,
        fam: Family,
        span: Span,
        pieces: &[Piece],
        keys: &mut Vec<Key>,
    ) -> Option<Vec<Piece>> {
        let Span { s0, length, turn, from, chamber } = span;
        let straight = vec![Piece { length, turn: 0.0 }];
        // A later section's line is kept only if it keeps clear of the line before it.
        let clear = |own: Vec<Piece>, open: f64| {
            if pieces.is_empty() {
                return Some(own);
            }
            [own, straight.clone()].into_iter().find(|own| {
                let all: Vec<Piece> = pieces.iter().chain(own).copied().collect();
                clear_of_itself(&all, s0, open)
            })
        };
        Some(match fam {
            Family::Necks => {
                let own = clear(straight.clone(), self.open)?;
                self.necks(rng, from, 1.0, keys, chamber);
                own
            }
            Family::Funnel => {
                let own = clear(straight.clone(), self.open)?;
                self.funnel(rng, if chamber { from + self.foot.chamber() } else { from }, keys);
                own
            }
            Family::Bends => {
                let own = clear(bends(rng, length, turn, self.bend_shape()), self.open)?;
                if rng.random_bool(0.6) {
                    self.necks(rng, from, 1.0, keys, chamber);
                }
                own
            }
            Family::Open => {
                self.widen(rng, pieces, 0.8);
                let mut own = straight.clone();
                if rng.random_bool(0.5) {
                    own = bends(rng, length, turn.min(20f64.to_radians()), self.bend_shape());
                }
                let own = clear(own, self.open)?;
                if rng.random_bool(0.5) {
                    self.necks(rng, from, 0.3, keys, chamber);
                }
                own
            }
            Family::Pillars => {
                self.widen(rng, pieces, 0.7);
                let mut own = straight.clone();
                if rng.random_bool(0.4) {
                    own = bends(rng, length, turn.min(30f64.to_radians()), self.bend_shape());
                }
                let own = clear(own, self.open)?;
                self.pillars(rng, s0, &own, from, keys);
                own
            }
        })
    }

    /// Widens the hall to at least `least` (within `open_half_width_m`) in a first section:
    /// only the first section sets the hall's width.
    fn widen(&mut self, rng: &mut impl Rng, pieces: &[Piece], least: f64) {
        let [lo, hi] = self.cfg.open_half_width_m;
        let wider = self.open.max(rng.random_range(lo.max(least).min(hi)..=hi));
        if pieces.is_empty() {
            self.open = wider;
        }
    }

    /// Pillars on the straight stretches of the section `own` from arc length `s0`, the hall
    /// opened again after `from` if the line before left it narrow.
    fn pillars(&mut self, rng: &mut impl Rng, s0: f64, own: &[Piece], mut from: f64, keys: &mut Vec<Key>) {
        if keys.last().is_some_and(|k| k.offset != 0.0 || k.half != self.open) {
            from += uniform(rng, self.cfg.ramp_length_m);
            keys.push(Key { s: from, offset: 0.0, half: self.open });
        }
        let (chamber, reach) = (self.foot.chamber(), self.cfg.reach_m.unwrap_or(DEFAULT_REACH_M));
        let room = Room { open: self.open, band_half: self.narrowest, reach, chamber };
        for (a, b) in straights(own) {
            let (lo, hi) = ((s0 + a).max(from) + chamber, (s0 + b).min(self.exit_s) - chamber);
            self.pillars.extend(pillars::place(rng, lo, hi, room, self.d));
        }
    }
}

/// Where a section lies: from arc length `s0`, `length` m long, turning up to `turn` rad, its
/// keys from `from` on (`chamber`: its first constriction a chamber's length after `from`).
#[derive(Clone, Copy, Debug)]
struct Span {
    s0: f64,
    length: f64,
    turn: f64,
    from: f64,
    chamber: bool,
}

/// Which family a gallery comes from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Family {
    Necks,
    Funnel,
    Bends,
    Open,
    Pillars,
}

fn family(rng: &mut impl Rng, cfg: &RandomGalleryConfig) -> Family {
    let f = &cfg.families;
    let families = [Family::Necks, Family::Funnel, Family::Bends, Family::Open, Family::Pillars];
    let weights = families.into_iter().zip(f.weights());
    let mut x = rng.random_range(0.0..f.weights().iter().sum::<f64>());
    for (fam, w) in weights {
        if x < w {
            return fam;
        }
        x -= w;
    }
    Family::Necks
}

/// Draws a random course for a formation of this footprint (see the module docs).
pub fn random_course(cfg: &RandomGalleryConfig, foot: &Footprint, rng: &mut impl Rng) -> Course {
    let mut course = Course::default();
    random_course_into(cfg, foot, rng, &mut course);
    course
}

/// [`random_course`] into `course`'s buffers: the same course for the same draws, kept where
/// the last one was in memory (so a batch's courses do not scatter over the heap as episodes
/// end).
pub fn random_course_into(cfg: &RandomGalleryConfig, foot: &Footprint, rng: &mut impl Rng, course: &mut Course) {
    let plan = plan(cfg, foot, rng);
    build(&plan, cfg.blade_prob > 0.0, course);
}

/// What a gallery is drawn as: its centre line, corridor, blades and pillars.
struct Plan {
    pieces: Vec<Piece>,
    keys: Vec<Key>,
    blades: Vec<Thin>,
    pillars: Vec<Outline>,
    sharp: bool,
    length: f64,
    exit_s: f64,
}

fn plan(cfg: &RandomGalleryConfig, foot: &Footprint, rng: &mut impl Rng) -> Plan {
    let d = match cfg.difficulty_max {
        Some(hi) if hi > cfg.difficulty => rng.random_range(cfg.difficulty..=hi),
        _ => cfg.difficulty,
    };
    let length = uniform(rng, cfg.length_m);
    let narrowest = foot.half_width_m + cfg.margin_m;
    let mut open = uniform(rng, cfg.open_half_width_m);
    let wide = cfg.wide_hall_prob > 0.0 && rng.random_bool(cfg.wide_hall_prob);
    if wide {
        open = uniform(rng, cfg.wide_hall_half_width_m);
    }
    let reach = cfg.reach_m.unwrap_or(f64::INFINITY);
    let open = open.max(narrowest);
    let mut draw =
        Draw { cfg, d, open, narrowest, exit_s: length - 0.5, foot: *foot, reach, wide, pillars: Vec::new() };
    let sharp = rng.random_bool(cfg.sharp_prob);
    let turn = d * cfg.max_turn_deg.to_radians() * rng.random_range(0.3..=1.0);
    let mut keys = Vec::new();
    let fam = family(rng, cfg);
    let span = Span { s0: 0.0, length, turn, from: START_S, chamber: false };
    let first = draw.section(rng, fam, span, &[], &mut keys);
    let mut pieces = first.expect("a first section has nothing to keep clear of");
    let mut total = length;
    if cfg.max_sections > 1 {
        let most = 1 + (d * (cfg.max_sections as f64 - 1.0)).round() as usize;
        for _ in 1..rng.random_range(1..=most) {
            let length = uniform(rng, cfg.length_m);
            let turn = d * cfg.max_turn_deg.to_radians() * rng.random_range(0.3..=1.0);
            let fam = family(rng, cfg);
            draw.exit_s = total + length - 0.5;
            let from = keys.last().map_or(total, |k: &Key| k.s.max(total));
            let span = Span { s0: total, length, turn, from, chamber: true };
            let Some(own) = draw.section(rng, fam, span, &pieces, &mut keys) else { break };
            pieces.extend(own);
            total += length;
        }
    }
    let exit_s = total - 0.5;
    keys.insert(0, Key { s: 0.0, offset: 0.0, half: draw.open });
    let blades = if cfg.blade_prob > 0.0 {
        let hall = Hall { open: draw.open, band_half: narrowest, reach, chamber: foot.chamber() };
        let busy: Vec<(f64, f64)> = draw.pillars.iter().map(|p| pillars::extent(p)).collect();
        thin::thin_walls(rng, (&pieces, &mut keys), hall, cfg.blade_prob * d, (START_S + 0.1, exit_s), &busy)
    } else {
        Vec::new()
    };
    Plan { pieces, keys, blades, pillars: draw.pillars, sharp, length: total, exit_s }
}

/// The point at arc length `s` and offset `v` across the line.
fn at(pieces: &[Piece], s: f64, v: f64) -> Vec2 {
    let (p, h) = centre(pieces, s);
    p + v * Vec2::new(-h.sin(), h.cos())
}

/// The walls and centre line of a gallery into `course`; `exact_end`: a station at the last key.
fn build(plan: &Plan, exact_end: bool, course: &mut Course) {
    let Plan { pieces, keys, blades, pillars, sharp, length, exit_s } = plan;
    let (centre_line, up, lo) = side_walls(pieces, keys, *sharp, *length, exact_end);
    let points = |v: &[Vec2]| v.iter().map(|p| [p.x, p.y]).collect::<Vec<_>>();
    let mut walls = vec![
        Wall::new(&points(&up), Side::Left, "random").expect("generated wall is valid"),
        Wall::new(&points(&lo), Side::Right, "random").expect("generated wall is valid"),
    ];
    for t in blades {
        if let Thin::Blade(outline) = t {
            let outline: Vec<Vec2> = outline.iter().map(|q| at(pieces, q[0], q[1])).collect();
            walls.push(Wall::new(&points(&outline), Side::Left, "random").expect("generated blade is valid"));
        }
    }
    for p in pillars {
        let outline: Vec<Vec2> = p.iter().map(|q| at(pieces, q[0], q[1])).collect();
        walls.push(Wall::new(&points(&outline), Side::Left, "random").expect("generated pillar is valid"));
    }
    let mut gallery = std::mem::take(&mut course.gallery);
    gallery.rebuild(walls);
    course.rebuild(gallery, &centre_line, START_S, *exit_s, "random").expect("generated course is valid");
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::config::{FAMILY_NAMES, FamilyWeights};
    use crate::world::thin::TOOTH_RAMP_M;
    use rand::{SeedableRng, rngs::StdRng};

    /// The default formation's: the arrow of two 0.4 m links folded to 60°, agents 0.03 m.
    const FOOT: Footprint = Footprint { half_width_m: 0.23, length_m: 0.4 * 0.866_025_403_784_438_6 + 0.06 };

    fn free_width(c: &Course, s: f64) -> f64 {
        c.free_interval(s, 3.0, 0.01).map_or(0.0, |(lo, hi)| hi - lo + 0.01)
    }

    #[test]
    fn every_family_keeps_the_passable_width_and_room_at_the_start() {
        let passable = 0.4 * (std::f64::consts::PI / 6.0).sin() + 0.03;
        for f in FAMILY_NAMES {
            let families = FamilyWeights::only(f).unwrap();
            for seed in 0..30 {
                let mut rng = StdRng::seed_from_u64(seed);
                let cfg = RandomGalleryConfig {
                    difficulty: (seed % 5) as f64 / 4.0,
                    families: families.clone(),
                    ..Default::default()
                };
                let c = random_course(&cfg, &Footprint { half_width_m: passable, ..FOOT }, &mut rng);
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
    fn the_coverage_knobs_draw_what_they_say() {
        let h = FOOT.half_width_m + 0.02;
        let (mut short, mut teeth, mut blades, mut wide, mut sections, mut tight, mut long_turns) =
            (0, 0, 0, 0, 0, 0, 0);
        for seed in 0..80 {
            let cfg = RandomGalleryConfig::knobs_up(if seed % 2 == 0 { 1.0 } else { 0.6 });
            let p = plan(&cfg, &FOOT, &mut StdRng::seed_from_u64(seed));
            let open = p.keys[0].half;
            wide += usize::from(open >= 1.5);
            sections += usize::from(p.length > 15.0);
            blades += p.blades.len();
            for w in p.keys.windows(2) {
                let ds = w[1].s - w[0].s;
                assert!(ds >= 0.0, "seed {seed}: keys out of order");
                // A tooth's near-vertical sides, and the short ramps from the hall into necks.
                let (from_hall, narrows) = (w[0].half == open, w[1].half < open);
                teeth += usize::from(ds > 0.0 && ds <= TOOTH_RAMP_M + 1e-9 && narrows);
                short += usize::from((SHORT_RAMP_M[0]..=SHORT_RAMP_M[1]).contains(&ds) && from_hall && narrows);
            }
            // Every narrowing leaves a band of half-width h with its middle within reach.
            for k in &p.keys {
                let (lo, hi) = ((k.offset - k.half).max(-0.45 - h), (k.offset + k.half).min(0.45 + h));
                assert!(hi - lo >= 2.0 * h - 1e-9, "seed {seed}: {k:?} leaves no way in reach");
            }
            for q in p.pieces.iter().filter(|q| q.turn != 0.0) {
                let inner = q.length / q.turn.abs() - open;
                // The folded box's need: ℓ²/(12m) − 2W − 1.25m with m = 0.02.
                let needs = FOOT.length_m.powi(2) / 0.24 - 2.0 * FOOT.half_width_m - 0.025;
                assert!(inner >= needs - 1e-9, "seed {seed}: inner radius {inner}");
                tight += usize::from(inner < INNER_RADIUS);
                long_turns += usize::from(q.turn.abs() > 0.5 * std::f64::consts::PI);
            }
        }
        let seen = [short, teeth, blades, wide, sections, tight, long_turns];
        assert!(
            seen.iter().all(|&n| n >= 5),
            "short ramps, teeth, blades, wide halls, sections, tight bends, long arcs: {seen:?}"
        );
    }

    #[test]
    fn every_turned_up_gallery_keeps_a_way_within_reach() {
        // Across the centre line, the free run within reach of it holds the folded formation.
        let need = 2.0 * (FOOT.half_width_m + 0.02);
        for seed in 0..40 {
            let cfg = RandomGalleryConfig::knobs_up([0.0, 0.5, 1.0][seed as usize % 3]);
            let c = random_course(&cfg, &FOOT, &mut StdRng::seed_from_u64(seed));
            let mut s = 0.1;
            while s < c.length() - 0.1 {
                let width = c.free_interval(s, 0.45 + need / 2.0, 0.005).map_or(0.0, |(lo, hi)| hi - lo + 0.005);
                assert!(width >= need - 0.011, "seed {seed} s {s}: {width}");
                s += 0.05;
            }
            assert!(free_width(&c, c.start_s) >= 0.99, "seed {seed}: no room for the line at the start");
        }
    }

    #[test]
    fn different_seeds_differ() {
        let cfg = RandomGalleryConfig::default();
        let a = random_course(&cfg, &FOOT, &mut StdRng::seed_from_u64(1));
        let b = random_course(&cfg, &FOOT, &mut StdRng::seed_from_u64(2));
        let a2 = random_course(&cfg, &FOOT, &mut StdRng::seed_from_u64(1));
        assert_ne!(a.centerline(), b.centerline());
        assert_eq!(a.centerline(), a2.centerline());
    }
}
