//! Thin walls for the random galleries: free-standing blades and teeth sticking out of a side
//! wall, each across the centre line of an open straight stretch and passed on one side.
//!
//! Coordinates are the stretch's: arc length `s` along the centre line and offset `v` across
//! it (+ left). Each thin wall leaves a way on its passing side: a band `2·band_half` wide
//! between its end and the hall's wall, its middle within `reach` of the centre line.

use crate::world::centreline::{Piece, straights};
use crate::world::corridor::Key;
use rand::{Rng, RngExt};

/// Thickness of a blade or a tooth (m).
const THICKNESS_M: f64 = 0.02;
/// Least gap between a blade's far end and the hall's wall (m): the two never touch.
const WALL_GAP_M: f64 = 0.05;
/// Most thin walls on one stretch.
const MOST: usize = 3;
/// Length of the near-vertical ramps on either side of a tooth (m).
pub(crate) const TOOTH_RAMP_M: f64 = 0.002;

/// The hall a stretch runs through and what each thin wall must leave.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Hall {
    /// Open half-width (m).
    pub open: f64,
    /// Half-width of the way past a thin wall (m).
    pub band_half: f64,
    /// Largest offset of the way's middle from the centre line (m).
    pub reach: f64,
    /// Free length kept between two thin walls (m).
    pub chamber: f64,
}

/// A thin wall, in the stretch's coordinates.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Thin {
    /// A closed polygon `[s, v]`, counter-clockwise, closing in the middle of a long side.
    Blade(Vec<[f64; 2]>),
    /// A wall from `s0` to `s1` out of the hall's wall on the side opposite `way` (+1: the way
    /// is to the left), its end at offset `end` (m).
    Tooth { s0: f64, s1: f64, way: f64, end: f64 },
}

/// Thin walls on the open straight stretches of a gallery's centre line `pieces` whose corridor
/// `keys` are the hall's, each with chance `chance` and a chamber clear of the keys and bends
/// around it, between arc lengths `first` and `last` less a chamber, and clear of the spans
/// `busy` (pillars') by a chamber: the teeth go into `keys` (in order), the blades are returned.
pub(crate) fn thin_walls(
    rng: &mut impl Rng,
    (pieces, keys): (&[Piece], &mut Vec<Key>),
    hall: Hall,
    chance: f64,
    (first, last): (f64, f64),
    busy: &[(f64, f64)],
) -> Vec<Thin> {
    let (open, chamber) = (hall.open, hall.chamber);
    let is_open = |k: &Key| k.offset == 0.0 && k.half == open;
    // Open between keys that both are, and beyond the last if it is.
    let mut open_runs: Vec<(f64, f64)> =
        keys.windows(2).filter(|w| is_open(&w[0]) && is_open(&w[1])).map(|w| (w[0].s, w[1].s)).collect();
    if let Some(k) = keys.last().filter(|k| is_open(k)) {
        open_runs.push((k.s, f64::INFINITY));
    }
    // Cut out the busy spans (the chamber around each follows from the runs' ends).
    for &(p0, p1) in busy {
        open_runs = open_runs
            .into_iter()
            .flat_map(|(c, e)| if p1 <= c || p0 >= e { vec![(c, e)] } else { vec![(c, p0), (p1, e)] })
            .filter(|(c, e)| e > c)
            .collect();
    }
    let mut blades = Vec::new();
    for (a, b) in straights(pieces) {
        for &(c, e) in &open_runs {
            let (lo, hi) = ((a.max(c) + chamber).max(first), (b.min(e) - chamber).min(last - chamber));
            if hi - lo < 0.1 {
                continue;
            }
            for t in place(rng, lo, hi, hall, chance) {
                let Thin::Tooth { s0, s1, way, end } = t else {
                    blades.push(t);
                    continue;
                };
                let (offset, half) = (way * (open + end.abs()) / 2.0, (open - end.abs()) / 2.0);
                let at = keys.partition_point(|k| k.s <= s0);
                let tooth = [
                    Key { s: s0 - TOOTH_RAMP_M, offset: 0.0, half: open },
                    Key { s: s0, offset, half },
                    Key { s: s1, offset, half },
                    Key { s: s1 + TOOTH_RAMP_M, offset: 0.0, half: open },
                ];
                keys.splice(at..at, tooth);
            }
        }
    }
    blades
}

/// Thin walls between arc lengths `lo` and `hi`, each with chance `chance` while room is left.
fn place(rng: &mut impl Rng, lo: f64, hi: f64, hall: Hall, chance: f64) -> Vec<Thin> {
    let mut out = Vec::new();
    let mut cursor = lo;
    // How far past the centre line a thin wall may reach: its way must fit and stay in reach.
    let most = (hall.open - 2.0 * hall.band_half).min(hall.reach - hall.band_half);
    while out.len() < MOST && rng.random_bool(chance) {
        let way = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
        let end = if most > 0.02 { rng.random_range(0.02..=most) } else { 0.0 };
        let s0 = cursor + rng.random_range(0.0..0.5);
        let thin = if rng.random_bool(0.5) {
            let far = rng.random_range(0.1f64.min(hall.open - WALL_GAP_M)..=(hall.open - WALL_GAP_M));
            blade(s0, end, far, rng.random_range(-40f64..=40.0).to_radians(), way)
        } else {
            Thin::Tooth { s0, s1: s0 + THICKNESS_M, way, end: way * end }
        };
        let s1 = extent(&thin).1;
        if most <= 0.02 || s1 > hi {
            break;
        }
        out.push(thin);
        cursor = s1 + hall.chamber;
    }
    out
}

/// The arc-length extent of a thin wall (m).
pub(crate) fn extent(thin: &Thin) -> (f64, f64) {
    match thin {
        Thin::Blade(p) => p.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| (a.min(q[0]), b.max(q[0]))),
        Thin::Tooth { s0, s1, .. } => (*s0, *s1),
    }
}

/// A blade from `s0` on, reaching `end` past the centre line on the `way` side and `far` past
/// it on the other, its axis `tilt` rad off the centre line's normal (its outline, thickness
/// included, within those offsets).
fn blade(s0: f64, end: f64, far: f64, tilt: f64, way: f64) -> Thin {
    let (sin, cos) = tilt.sin_cos();
    let t = 0.5 * THICKNESS_M;
    // The axis from the far end to the near one, across the line (offsets on the way side > 0).
    let (a_v, b_v) = (-far + t * sin.abs(), end - t * sin.abs());
    let (a, b) = ([0.0, a_v], [(b_v - a_v) * sin / cos, b_v]);
    let n = [t * cos, -t * sin];
    let corners = [
        [a[0] + n[0], a[1] + n[1]],
        [b[0] + n[0], b[1] + n[1]],
        [b[0] - n[0], b[1] - n[1]],
        [a[0] - n[0], a[1] - n[1]],
    ];
    let shift = s0 - corners.iter().map(|c| c[0]).fold(f64::INFINITY, f64::min);
    let mut pts: Vec<[f64; 2]> = corners.iter().map(|c| [c[0] + shift, way * c[1]]).collect();
    // Counter-clockwise (solid on the left), starting and closing in the middle of a long side.
    let area: f64 = (0..4).map(|i| pts[i][0] * pts[(i + 1) % 4][1] - pts[(i + 1) % 4][0] * pts[i][1]).sum();
    if area < 0.0 {
        pts.reverse();
    }
    let mid = [(pts[0][0] + pts[1][0]) / 2.0, (pts[0][1] + pts[1][1]) / 2.0];
    let mut outline = vec![mid];
    outline.extend_from_slice(&pts[1..]);
    outline.extend([pts[0], mid]);
    Thin::Blade(outline)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{SeedableRng, rngs::StdRng};

    #[test]
    fn thin_walls_cross_the_line_and_leave_their_way_free() {
        let hall = Hall { open: 1.5, band_half: 0.25, reach: 0.45, chamber: 0.6 };
        let mut found = (0, 0);
        for seed in 0..200 {
            let thins = place(&mut StdRng::seed_from_u64(seed), 1.0, 9.0, hall, 0.8);
            for w in thins.windows(2) {
                assert!(extent(&w[1]).0 >= extent(&w[0]).1 + hall.chamber);
            }
            for thin in &thins {
                let (s0, s1) = extent(thin);
                assert!(s0 >= 1.0 && s1 <= 9.0);
                match thin {
                    Thin::Blade(p) => {
                        found.0 += 1;
                        assert_eq!((p.len(), p[0]), (6, p[5]));
                        let (lo, hi) =
                            p.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), q| (a.min(q[1]), b.max(q[1])));
                        // One end past the line, the other short of the far wall, and a way on one side.
                        assert!(lo < 0.0 && hi > 0.0 && lo > -hall.open && hi < hall.open);
                        let most = hall.reach - hall.band_half + 1e-12;
                        assert!(hi <= most || -lo <= most, "{p:?}");
                        let area: f64 = p.windows(2).map(|e| e[0][0] * e[1][1] - e[1][0] * e[0][1]).sum();
                        assert!(area > 0.0 && s1 - s0 < 2.0);
                    }
                    Thin::Tooth { end, way, .. } => {
                        found.1 += 1;
                        assert!(end * way > 0.0 && end.abs() <= hall.reach - hall.band_half + 1e-12);
                    }
                }
            }
        }
        assert!(found.0 > 20 && found.1 > 20, "{found:?}");
        // A hall too narrow for a way beside a thin wall gets none.
        let narrow = Hall { open: 0.5, ..hall };
        assert!((0..20).all(|seed| place(&mut StdRng::seed_from_u64(seed), 1.0, 9.0, narrow, 1.0).is_empty()));
    }
}
