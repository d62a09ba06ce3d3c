//! The random galleries' centre lines: straight runs and circular arcs, the bends the generator
//! draws from them, and the check that a line chained from sections keeps clear of itself.

use crate::sim::geometry::Vec2;
use rand::{Rng, RngExt};
use std::f64::consts::PI;

/// A piece of the centre line: `length` m turning by `turn` rad (0: straight).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Piece {
    pub length: f64,
    pub turn: f64,
}

/// How a bend is drawn: the least radius of its centre line, and the straight kept between the
/// two arcs of an S-bend (m).
#[derive(Clone, Copy, Debug)]
pub(crate) struct BendShape {
    pub min_radius: f64,
    pub link: f64,
}

/// A curve or an S-bend turning `total` rad in all over `length` m, after a straight run-in.
/// A turn beyond 180° is always an S-bend (each arc then turns at most 180°).
pub(crate) fn bends(rng: &mut impl Rng, length: f64, total: f64, shape: BendShape) -> Vec<Piece> {
    let BendShape { min_radius, link } = shape;
    let run_in = rng.random_range(0.8..2.0);
    let room = (length - run_in - 0.5).max(0.0);
    // The arcs must fit in the room left: a tighter radius, down to the smallest, else less turn.
    let total = total.min((room - link).max(0.0) / min_radius);
    let radius = if total > 0.0 { rng.random_range(min_radius..=(2.5 * min_radius)).min(room / total) } else { 0.0 };
    let sign = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let single = rng.random_bool(0.4) && total <= PI;
    let turns = if single { vec![sign * total] } else { vec![sign * total / 2.0, -sign * total / 2.0] };
    let mut pieces = vec![Piece { length: run_in, turn: 0.0 }];
    let mut used = run_in;
    for (i, t) in turns.into_iter().filter(|t| *t != 0.0).enumerate() {
        if i == 1 && link > 0.0 {
            pieces.push(Piece { length: link, turn: 0.0 });
            used += link;
        }
        pieces.push(Piece { length: radius * t.abs(), turn: t });
        used += radius * t.abs();
    }
    pieces.push(Piece { length: (length - used).max(1e-3), turn: 0.0 });
    pieces
}

/// The centre line's point and heading at arc length `s`.
pub(crate) fn centre(pieces: &[Piece], s: f64) -> (Vec2, f64) {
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

/// The straight stretches of the line, as arc-length intervals (m).
pub(crate) fn straights(pieces: &[Piece]) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    let mut s0 = 0.0;
    for q in pieces {
        if q.turn == 0.0 {
            match out.last_mut() {
                Some(last) if last.1 == s0 => last.1 = s0 + q.length,
                _ => out.push((s0, s0 + q.length)),
            }
        }
        s0 += q.length;
    }
    out
}

/// Sampling of the self-clearance check (m).
const SAMPLE: f64 = 0.1;

/// Whether the line from arc length `from` on keeps its corridor clear of the line before it:
/// every pair of points, one on either side of `from` and more than a half-turn of the
/// tightest corridor apart along the line, at least `2·half_width + 0.2` m apart (the walls,
/// at most `half_width` from the line, then keep 0.1 m apart, the sampling's error included).
/// Nearer pairs along the line are a bend's own (a bend of radius above `half_width` + 0.1
/// turning at most 180° there keeps its walls apart, see [`bends`]).
pub(crate) fn clear_of_itself(pieces: &[Piece], from: f64, half_width: f64) -> bool {
    let total: f64 = pieces.iter().map(|q| q.length).sum();
    let n = (total / SAMPLE).ceil() as usize;
    let points: Vec<(f64, Vec2)> = (0..=n)
        .map(|i| {
            let s = total * i as f64 / n as f64;
            (s, centre(pieces, s).0)
        })
        .collect();
    let gap = 2.0 * half_width + 0.2;
    let along = 0.5 * PI * gap;
    let split = points.partition_point(|(s, _)| *s < from);
    let (before, after) = points.split_at(split);
    after
        .iter()
        .all(|(sa, pa)| before.iter().take_while(|(sb, _)| sa - sb > along).all(|(_, pb)| (pa - pb).norm() >= gap))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_centre_line_follows_its_arcs() {
        let pieces = [Piece { length: 1.0, turn: 0.0 }, Piece { length: PI / 2.0, turn: PI / 2.0 }];
        let (p, h) = centre(&pieces, 1.0 + PI / 2.0);
        assert!((p - Vec2::new(2.0, 1.0)).norm() < 1e-12 && (h - PI / 2.0).abs() < 1e-12);
    }

    #[test]
    fn a_line_coming_back_over_itself_is_caught() {
        // Two U-turns the same way, 1 m radius: the line runs back over its start.
        let u = Piece { length: PI, turn: PI };
        let back = [Piece { length: 2.0, turn: 0.0 }, u, Piece { length: 2.0, turn: 0.0 }, u];
        assert!(!clear_of_itself(&back, 2.0 + PI + 2.0, 0.5));
        // An S-bend of two U-turns (a snake) keeps 2 m between its legs: clear for a 1.6 m corridor.
        let snake =
            [Piece { length: 2.0, turn: 0.0 }, u, Piece { length: PI, turn: -PI }, Piece { length: 3.0, turn: 0.0 }];
        assert!(clear_of_itself(&snake, 2.0 + PI, 0.8));
        assert!(!clear_of_itself(&snake, 2.0 + PI, 1.0));
        assert_eq!(straights(&snake), vec![(0.0, 2.0), (2.0 + 2.0 * PI, 5.0 + 2.0 * PI)]);
    }
}
