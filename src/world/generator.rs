//! The seeded generator of random galleries.
//!
//! A random gallery is a smooth centre line with walls at half-widths from it. Narrow sections
//! squeeze the free corridor (and may shift it sideways); walls may be asymmetric. Every
//! generated corridor is at least `2·(passable_half_width + margin)` wide, so a formation
//! whose half-span at θ_min is `passable_half_width` (agent radius included) always fits.

use crate::sim::geometry::Vec2;
use crate::world::config::RandomGalleryConfig;
use crate::world::course::Course;
use crate::world::gallery::{Gallery, Side, Wall};
use rand::{Rng, RngExt};
use std::f64::consts::PI;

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
    fn different_seeds_differ() {
        let cfg = RandomGalleryConfig::default();
        let a = random_course(&cfg, 0.23, &mut StdRng::seed_from_u64(1));
        let b = random_course(&cfg, 0.23, &mut StdRng::seed_from_u64(2));
        let a2 = random_course(&cfg, 0.23, &mut StdRng::seed_from_u64(1));
        assert_ne!(a.centerline(), b.centerline());
        assert_eq!(a.centerline(), a2.centerline());
    }
}
