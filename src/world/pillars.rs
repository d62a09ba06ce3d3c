//! Pillars for the random galleries: closed walls (pillars, islands) standing free inside the
//! corridor of an open straight stretch, passed on the left, the right or both.
//!
//! Coordinates are the stretch's: arc length `s` along the centre line and offset `v` across it
//! (+ left). A pillar lies within a box across the hall, at least `WALL_GAP_M` from either wall,
//! and leaves on its passing side (both, for some) a band `2·band_half` wide between its edge
//! and the hall's wall, the band's middle within `reach` of the centre line. Difficulty pushes
//! the passing side's edge out past the centre line (a larger shift, the band nearer the wall),
//! makes pillars wider across and longer, more of them, and fewer passable on both sides.

use rand::{Rng, RngExt};
use std::f64::consts::PI;

/// Least gap between a pillar and the hall's walls (m): the two never touch.
const WALL_GAP_M: f64 = 0.05;
/// Least extent of a pillar across and along the line (m).
const LEAST_M: f64 = 0.1;
/// Most extent of a pillar across the line (m).
const WIDEST_M: f64 = 1.0;
/// Most pillars on one stretch.
const MOST: usize = 3;
/// Vertices of a round pillar's outline.
const ROUND_VERTICES: usize = 12;
/// Largest offset of a pillar's way from the centre line when `reach_m` is unset (m): within
/// the certificate's default lateral reach (0.6 m) with room to spare.
pub(crate) const DEFAULT_REACH_M: f64 = 0.45;

/// The hall a stretch runs through and what each pillar must leave.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Room {
    /// Open half-width (m).
    pub open: f64,
    /// Half-width of the way past a pillar (m).
    pub band_half: f64,
    /// Largest offset of the way's middle from the centre line (m).
    pub reach: f64,
    /// Free length kept between two pillars (m).
    pub chamber: f64,
}

/// A pillar's outline `[s, v]`: closed (its last vertex its first), counter-clockwise (solid
/// on the left).
pub(crate) type Outline = Vec<[f64; 2]>;

/// Pillars between arc lengths `lo` and `hi` at difficulty `d`: up to `1 + round(d·(MOST − 1))`,
/// a chamber apart.
pub(crate) fn place(rng: &mut impl Rng, lo: f64, hi: f64, room: Room, d: f64) -> Vec<Outline> {
    let mut out = Vec::new();
    if hi - lo < LEAST_M {
        return out;
    }
    let most = 1 + (d * (MOST as f64 - 1.0)).round() as usize;
    let mut cursor = lo;
    for _ in 0..rng.random_range(1..=most) {
        let s0 = cursor + rng.random_range(0.0..0.5);
        let Some(p) = pillar(rng, s0, room, d) else { break };
        let (_, s1) = extent(&p);
        if s1 > hi {
            break;
        }
        out.push(p);
        cursor = s1 + room.chamber;
    }
    out
}

/// A draw in `[0.3·d, min(1, 0.45 + d)]`: how far towards its hardest a pillar goes.
fn hardness(rng: &mut impl Rng, d: f64) -> f64 {
    let hi = (0.45 + d).min(1.0);
    rng.random_range((0.3 * d).min(hi)..=hi)
}

/// One pillar from `s0` on, or `None` if the hall has no room for one and its way.
fn pillar(rng: &mut impl Rng, s0: f64, room: Room, d: f64) -> Option<Outline> {
    let Room { open, band_half: h, reach, .. } = room;
    // In the frame of the way (`u = side · v`): the pillar spans [far, near] across, the way
    // [near, near + 2h] lies beyond its near edge.
    let side = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let near_most = (open - 2.0 * h).min(reach - h);
    let near_least = near_most.min(0.0);
    let near = near_least + hardness(rng, d) * (near_most - near_least);
    let both = rng.random_bool(0.6 * (1.0 - d));
    // A way on the far side too: a band below the far edge, its middle within reach.
    let far_both = (-open + 2.0 * h).max(h - reach);
    let far_least = if both && near - far_both >= LEAST_M { far_both } else { -open + WALL_GAP_M };
    let widest = (near - far_least).min(WIDEST_M);
    if widest < LEAST_M {
        return None;
    }
    let width = LEAST_M + hardness(rng, d) * (widest - LEAST_M);
    let length = rng.random_range(LEAST_M..=(0.3 + 1.5 * d));
    let (v0, v1) = if side > 0.0 { (near - width, near) } else { (-near, width - near) };
    let shape = rng.random_range(0..3usize);
    Some(outline(shape, [s0, s0 + length], [v0, v1]))
}

/// The outline of a box (`shape` 0), a diamond (1) or a round pillar (2) inscribed in the box
/// `s` × `v`, counter-clockwise, closing in the middle of its lower side (or at its lowest
/// vertex).
fn outline(shape: usize, s: [f64; 2], v: [f64; 2]) -> Outline {
    let (sm, vm) = ((s[0] + s[1]) / 2.0, (v[0] + v[1]) / 2.0);
    let mut out = match shape {
        0 => vec![[sm, v[0]], [s[1], v[0]], [s[1], v[1]], [s[0], v[1]], [s[0], v[0]]],
        1 => vec![[sm, v[0]], [s[1], vm], [sm, v[1]], [s[0], vm]],
        _ => (0..ROUND_VERTICES)
            .map(|k| {
                let a = -0.5 * PI + 2.0 * PI * k as f64 / ROUND_VERTICES as f64;
                [sm + 0.5 * (s[1] - s[0]) * a.cos(), vm + 0.5 * (v[1] - v[0]) * a.sin()]
            })
            .collect(),
    };
    out.push(out[0]);
    out
}

/// The arc-length extent of an outline (m).
pub(crate) fn extent(p: &[[f64; 2]]) -> (f64, f64) {
    p.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| (a.min(q[0]), b.max(q[0])))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sim::geometry::Vec2;
    use crate::world::config::{FamilyWeights, RandomGalleryConfig};
    use crate::world::course::Course;
    use crate::world::generator::{Footprint, random_course};
    use rand::{SeedableRng, rngs::StdRng};

    /// The offset extent of an outline across the line (m).
    fn across(p: &[[f64; 2]]) -> (f64, f64) {
        p.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| (a.min(q[1]), b.max(q[1])))
    }

    #[test]
    fn pillars_stand_free_in_the_hall_and_leave_a_way_in_reach() {
        let room = Room { open: 1.0, band_half: 0.25, reach: 0.45, chamber: 0.6 };
        let (mut found, mut both, mut on_line, mut wide) = (0, 0, 0, 0);
        for seed in 0..300 {
            let d = (seed % 5) as f64 / 4.0;
            let pillars = place(&mut StdRng::seed_from_u64(seed), 1.0, 9.0, room, d);
            for w in pillars.windows(2) {
                assert!(extent(&w[1]).0 >= extent(&w[0]).1 + room.chamber);
            }
            for p in &pillars {
                found += 1;
                let ((s0, s1), (lo, hi)) = (extent(p), across(p));
                assert!(s0 >= 1.0 && s1 <= 9.0 && s1 - s0 >= LEAST_M - 1e-12);
                assert!(lo >= -room.open + WALL_GAP_M - 1e-12 && hi <= room.open - WALL_GAP_M + 1e-12, "{p:?}");
                assert_eq!(p[0], p[p.len() - 1]);
                let area: f64 = p.windows(2).map(|e| e[0][0] * e[1][1] - e[1][0] * e[0][1]).sum();
                assert!(area > 0.0, "clockwise: {p:?}");
                // A band of 2h beside it, its middle within reach, on one side at least.
                let h = room.band_half;
                let left = room.open - hi >= 2.0 * h - 1e-12 && hi + h <= room.reach + 1e-12;
                let right = lo + room.open >= 2.0 * h - 1e-12 && -lo + h <= room.reach + 1e-12;
                assert!(left || right, "no way past {p:?}");
                both += usize::from(left && right);
                on_line += usize::from(lo < 0.0 && hi > 0.0);
                wide += usize::from(hi - lo > 0.5);
            }
        }
        assert!(found > 300 && both > 30 && on_line > 100 && wide > 30, "{found} {both} {on_line} {wide}");
        // A hall too narrow for a way beside a pillar gets none.
        let narrow = Room { open: 0.3, ..room };
        assert!((0..20).all(|seed| place(&mut StdRng::seed_from_u64(seed), 1.0, 9.0, narrow, 1.0).is_empty()));
    }

    #[test]
    fn harder_pillars_push_the_way_out_and_stand_wider() {
        let room = Room { open: 1.25, band_half: 0.25, reach: 0.45, chamber: 0.6 };
        let mean = |d: f64| {
            let (mut shift, mut width, mut n) = (0.0, 0.0, 0.0);
            for seed in 0..200 {
                for p in place(&mut StdRng::seed_from_u64(seed), 1.0, 9.0, room, d) {
                    let (lo, hi) = across(&p);
                    // The way's middle: beyond the nearer-to-the-line edge that leaves one.
                    shift += if room.open - hi >= 0.5 && hi + 0.25 <= 0.45 + 1e-12 { hi } else { -lo } + 0.25;
                    width += hi - lo;
                    n += 1.0;
                }
            }
            (shift / n, width / n)
        };
        let (easy, hard) = (mean(0.0), mean(1.0));
        assert!(hard.0 > easy.0 + 0.05 && hard.1 > easy.1 + 0.1, "easy {easy:?}, hard {hard:?}");
    }

    fn drawn(seed: u64, d: f64) -> Course {
        let cfg = RandomGalleryConfig {
            difficulty: d,
            families: FamilyWeights::only("pillars").unwrap(),
            ..Default::default()
        };
        random_course(&cfg, &FOOT, &mut StdRng::seed_from_u64(seed))
    }

    const FOOT: Footprint = Footprint { half_width_m: 0.23, length_m: 0.41 };

    #[test]
    fn the_pillars_family_stands_pillars_in_the_way_and_is_the_same_per_seed() {
        let (mut pillars, mut blocking) = (0, 0);
        for seed in 0..40 {
            let c = drawn(seed, (seed % 3) as f64 / 2.0);
            let again = drawn(seed, (seed % 3) as f64 / 2.0);
            let walls = |c: &Course| c.gallery.walls().iter().map(|w| w.points().to_vec()).collect::<Vec<_>>();
            assert_eq!((walls(&c), c.centerline()), (walls(&again), again.centerline()), "seed {seed}");
            let closed = c.gallery.walls().iter().filter(|w| w.is_closed()).count();
            pillars += closed;
            // Some pillar stands on the centre line: the line runs through solid there.
            let mut s = c.start_s;
            let mut on_line = false;
            while s < c.exit_s {
                on_line |= c.gallery.signed_distance(c.point_at(s).0) < 0.0;
                s += 0.02;
            }
            blocking += usize::from(on_line);
            assert!(c.gallery.signed_distance(c.point_at(c.start_s).0) > 0.3, "seed {seed}: the start is blocked");
        }
        assert!(pillars >= 40 && blocking >= 25, "{pillars} pillars, {blocking} galleries blocked on the line");
        assert_ne!(drawn(1, 0.5).gallery.walls()[2].points(), drawn(2, 0.5).gallery.walls()[2].points());
    }

    #[test]
    fn a_station_inside_a_pillar_reads_the_free_run_beside_it() {
        let (mut inside, max) = (0, 2.0);
        let (mut out, mut exits) = ([(0.0, 0.0)], [(0.0, 0.0)]);
        for seed in 0..20 {
            let c = drawn(seed, 1.0);
            let mut s = c.start_s;
            while s < c.exit_s {
                let (p, h) = c.point_at(s);
                s += 0.05;
                if c.gallery.signed_distance(p) >= -0.01 {
                    continue;
                }
                inside += 1;
                let (dir, left) = (Vec2::new(h.cos(), h.sin()), Vec2::new(-h.sin(), h.cos()));
                c.gallery.station_rays(p, dir, &[0.0], max, &mut out, &mut exits);
                // The run is [−right, left] across (+ left), beside the pillar: not where the
                // station is, free inside, solid just beyond both its edges.
                let (l, r) = out[0];
                assert!(l.is_finite() && r.is_finite() && (l < 0.0 || r < 0.0), "seed {seed} s {s}: {:?}", out[0]);
                assert!(l + r > 0.0, "seed {seed} s {s}: an empty run {:?}", out[0]);
                let at = |x: f64| c.gallery.signed_distance(p + x * left);
                for k in 1..10 {
                    let x = -r + (l + r) * k as f64 / 10.0;
                    assert!(at(x) > 0.0, "seed {seed} s {s}: solid at {x} in {:?}", out[0]);
                }
                assert!(at(-r - 1e-3) < 0.0 && (l == max || at(l + 1e-3) < 0.0), "seed {seed} s {s}: {:?}", out[0]);
            }
        }
        assert!(inside > 20, "{inside} stations inside pillars");
    }
}
