//! A lower bound on the way from a course's start to its exit: the length no collision-free
//! path of a point can undercut. The time-to-exit bound of the evaluation is this length over
//! the reference's top speed, which the env limits as a vector.
//!
//! Why it holds. The reference starts on the centre line at `start_s`, and an agent sits at
//! it (the first joint), so a success means that point has reached the exit's cross-section.
//! Every cross-section of the corridor (the centre line's normal at some arc length, from
//! wall to wall) separates the start from the exit, so a collision-free path crosses each in
//! turn; where the kept cross-sections are pairwise apart, the path between two of them is at
//! least their distance, and the bound is the sum of those distances. Only open walls bound
//! the cross-sections: leaving out closed walls (pillars, islands) only widens the free space,
//! so the bound stays one. On a curve the inner side is shorter than the centre line, and so
//! is the bound.

use crate::sim::geometry::Vec2;
use crate::world::course::Course;

/// How far a cross-section reaches where no open wall bounds it (m): beyond any way an
/// episode's time limit allows.
const OPEN_REACH_M: f64 = 100.0;

/// Spacing of the cross-sections along the centre line (m): the bound approaches the shortest
/// way as it shrinks.
const STEP_M: f64 = 0.02;

/// How many cross-sections a chain may skip at once (2 m at `STEP_M`).
const WINDOW: usize = 100;

/// A lower bound (m) on the length of any collision-free path of a point from the centre line
/// at `start_s` to the exit's cross-section: the longest chain of pairwise-apart cross-sections
/// from the start to the exit (longest by the sum of their gaps), at least the straight
/// distance from the start to the exit's cross-section.
pub fn shortest_way_bound(course: &Course) -> f64 {
    let section = |s: f64| {
        let (p, h) = course.point_at(s);
        let n = Vec2::new(-h.sin(), h.cos());
        let reach = |dir: Vec2| {
            let open = course.gallery.walls().iter().filter(|w| !w.is_closed());
            open.fold(OPEN_REACH_M, |best, w| w.ray(p, dir, best))
        };
        (p - reach(-n) * n, p + reach(n) * n)
    };
    let (start, exit) = (course.start_s, course.exit_s);
    let n = ((exit - start) / STEP_M).ceil().max(1.0) as usize;
    let (p0, _) = course.point_at(start);
    let mut sections = vec![(p0, p0)];
    sections.extend((1..=n).map(|k| section(start + (exit - start) * k as f64 / n as f64)));
    // best[j]: the longest chain from the start to section j whose neighbours are apart. Two
    // that meet (normals converging inside a bend) could be crossed out of turn: never linked.
    let mut best = vec![f64::NEG_INFINITY; n + 1];
    best[0] = 0.0;
    for j in 1..=n {
        for i in std::iter::once(0).chain(j.saturating_sub(WINDOW).max(1)..j) {
            let d = segment_distance(sections[i], sections[j]);
            if d > 0.0 && best[i] + d > best[j] {
                best[j] = best[i] + d;
            }
        }
    }
    best[n].max(0.0)
}

/// The distance between two closed segments (m); 0 where they meet.
fn segment_distance(a: (Vec2, Vec2), b: (Vec2, Vec2)) -> f64 {
    let cross = |o: Vec2, p: Vec2, q: Vec2| (p - o).perp(&(q - o));
    let (d1, d2) = (cross(a.0, a.1, b.0), cross(a.0, a.1, b.1));
    let (d3, d4) = (cross(b.0, b.1, a.0), cross(b.0, b.1, a.1));
    if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
        return 0.0;
    }
    let to = |p: Vec2, (s, e): (Vec2, Vec2)| {
        let d = e - s;
        let t = if d.norm_squared() > 0.0 { ((p - s).dot(&d) / d.norm_squared()).clamp(0.0, 1.0) } else { 0.0 };
        (p - (s + t * d)).norm()
    };
    to(a.0, b).min(to(a.1, b)).min(to(b.0, a)).min(to(b.1, a))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::world::gallery::{Gallery, Side, Wall};

    fn course(upper: &[[f64; 2]], lower: &[[f64; 2]], centre: &[[f64; 2]], start: f64, exit: f64) -> Course {
        let walls =
            vec![Wall::new(upper, Side::Left, "upper").unwrap(), Wall::new(lower, Side::Right, "lower").unwrap()];
        let line = centre.iter().map(|p| Vec2::new(p[0], p[1])).collect();
        Course::new(Gallery::from_walls(walls), line, start, exit, "c").unwrap()
    }

    #[test]
    fn a_straight_corridor_s_bound_is_its_length() {
        let c = course(&[[-1.0, 0.5], [6.0, 0.5]], &[[-1.0, -0.5], [6.0, -0.5]], &[[-1.0, 0.0], [6.0, 0.0]], 1.0, 5.0);
        assert!((shortest_way_bound(&c) - 4.0).abs() < 1e-9, "{}", shortest_way_bound(&c));
    }

    #[test]
    fn a_bend_s_bound_cuts_the_inside_corner_and_no_more() {
        // A right angle of width 1 m: the centre line runs 2 m, turns left, runs 2 m; a point can
        // cut the inside corner at (1.5, 0.5) and reach the exit's cross-section (y = 2) at
        // (1.5, 2).
        let upper = [[-1.0, 0.5], [1.5, 0.5], [1.5, 3.0]];
        let lower = [[-1.0, -0.5], [2.5, -0.5], [2.5, 3.0]];
        let c = course(&upper, &lower, &[[-1.0, 0.0], [2.0, 0.0], [2.0, 3.0]], 1.0, 5.0);
        let shortest = 0.5f64.hypot(1.5) + 1.5;
        let b = shortest_way_bound(&c);
        assert!(b <= shortest + 1e-9 && b > 0.8 * shortest, "bound {b}, shortest {shortest}, centre line 4");
    }

    #[test]
    fn segments_meet_or_keep_apart() {
        let s = |a: [f64; 2], b: [f64; 2]| (Vec2::new(a[0], a[1]), Vec2::new(b[0], b[1]));
        assert_eq!(segment_distance(s([0.0, -1.0], [0.0, 1.0]), s([-1.0, 0.0], [1.0, 0.0])), 0.0);
        assert!((segment_distance(s([0.0, -1.0], [0.0, 1.0]), s([2.0, -1.0], [3.0, 5.0])) - 2.0).abs() < 1e-12);
    }
}
