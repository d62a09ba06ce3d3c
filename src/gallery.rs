//! Obstacle galleries (paper §4.2): walls as polylines with a solid side, signed clearance,
//! and agent–wall / agent–agent collisions.

use crate::error::{ConfigError, Result};
use crate::geometry::Vec2;
use serde::{Deserialize, Serialize};

/// Which side of a wall polyline, walking from its first point to its last, is solid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Side {
    /// Solid to the left of the walking direction.
    Left,
    /// Solid to the right of the walking direction.
    Right,
}

/// One wall as given in a config.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WallConfig {
    /// Polyline vertices `[x, y]` (m), at least two.
    pub points: Vec<[f64; 2]>,
    /// The solid side.
    pub solid: Side,
}

/// Gallery choice in a config.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum GalleryConfig {
    /// Open plane: no walls.
    None {},
    /// The paper's gallery (§4.2, as reconstructed in equations.md).
    Paper {},
    /// Walls given explicitly.
    Walls {
        /// The walls.
        walls: Vec<WallConfig>,
    },
}

impl Default for GalleryConfig {
    fn default() -> Self {
        GalleryConfig::None {}
    }
}

/// Upper wall of the paper's gallery; the lower wall is its mirror in y = 0.
pub const PAPER_UPPER_WALL: [[f64; 2]; 6] =
    [[-0.5, 0.6], [1.0, 0.6], [2.0, 0.3], [3.4, 0.3], [3.9, 0.6], [4.5, 0.6]];

/// A validated wall: vertices and the unit normals of its segments pointing into free space.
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
        if points.iter().flatten().any(|c| !c.is_finite()) {
            return Err(ConfigError::new(key, "wall coordinates must be finite"));
        }
        let points: Vec<Vec2> = points.iter().map(|p| Vec2::new(p[0], p[1])).collect();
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
        Ok(Self { points, free_normals })
    }

    /// Vertices (m).
    pub fn points(&self) -> &[Vec2] {
        &self.points
    }

    /// Signed distance from `p` to the wall (m): positive on the free side.
    pub fn signed_distance(&self, p: Vec2) -> f64 {
        let mut best = f64::INFINITY;
        let mut nearest = self.points[0];
        let mut normal = self.free_normals[0];
        for (s, w) in self.points.windows(2).enumerate() {
            let d = w[1] - w[0];
            let t = ((p - w[0]).dot(&d) / d.norm_squared()).clamp(0.0, 1.0);
            let q = w[0] + t * d;
            let dist = (p - q).norm();
            if dist < best {
                best = dist;
                nearest = q;
                // Nearest to an interior vertex: its side follows the two segments' mean normal.
                normal = if t <= 0.0 && s > 0 {
                    self.free_normals[s - 1] + self.free_normals[s]
                } else if t >= 1.0 && s + 1 < self.free_normals.len() {
                    self.free_normals[s] + self.free_normals[s + 1]
                } else {
                    self.free_normals[s]
                };
            }
        }
        if (p - nearest).dot(&normal) < 0.0 { -best } else { best }
    }

    /// Distance along the unit ray `origin + t·dir` to its first crossing of the wall, or
    /// `max` if it crosses none within `max` (m).
    pub fn ray(&self, origin: Vec2, dir: Vec2, max: f64) -> f64 {
        let mut best = max;
        for w in self.points.windows(2) {
            let e = w[1] - w[0];
            let denom = dir.x * e.y - dir.y * e.x;
            if denom.abs() < 1e-15 {
                continue;
            }
            let d = w[0] - origin;
            let t = (d.x * e.y - d.y * e.x) / denom;
            let u = (d.x * dir.y - d.y * dir.x) / denom;
            if t >= 0.0 && t < best && (0.0..=1.0).contains(&u) {
                best = t;
            }
        }
        best
    }
}

/// A set of walls.
#[derive(Clone, Debug, Default)]
pub struct Gallery {
    walls: Vec<Wall>,
}

impl Gallery {
    /// Builds and validates the gallery a config names.
    pub fn from_config(cfg: &GalleryConfig) -> Result<Self> {
        match cfg {
            GalleryConfig::None {} => Ok(Self::default()),
            GalleryConfig::Paper {} => Ok(Self::paper()),
            GalleryConfig::Walls { walls } => {
                let walls = walls
                    .iter()
                    .enumerate()
                    .map(|(i, w)| Wall::new(&w.points, w.solid, &format!("gallery.walls[{i}]")))
                    .collect::<Result<Vec<_>>>()?;
                Ok(Self { walls })
            }
        }
    }

    /// The paper's gallery: the upper wall of [`PAPER_UPPER_WALL`] (solid above) and its mirror.
    pub fn paper() -> Self {
        let lower: Vec<[f64; 2]> = PAPER_UPPER_WALL.iter().map(|p| [p[0], -p[1]]).collect();
        let walls = vec![
            Wall::new(&PAPER_UPPER_WALL, Side::Left, "paper").expect("paper wall is valid"),
            Wall::new(&lower, Side::Right, "paper").expect("paper wall is valid"),
        ];
        Self { walls }
    }

    /// The walls.
    pub fn walls(&self) -> &[Wall] {
        &self.walls
    }

    /// Signed distance from `p` to the nearest wall (m); +∞ with no walls.
    pub fn signed_distance(&self, p: Vec2) -> f64 {
        self.walls.iter().map(|w| w.signed_distance(p)).fold(f64::INFINITY, f64::min)
    }

    /// Distance along a unit ray to the nearest wall, capped at `max` (m); 0 if `origin`
    /// is inside an obstacle.
    pub fn ray(&self, origin: Vec2, dir: Vec2, max: f64) -> f64 {
        if self.signed_distance(origin) < 0.0 {
            return 0.0;
        }
        self.walls.iter().map(|w| w.ray(origin, dir, max)).fold(max, f64::min)
    }

    /// A gallery of the given walls.
    pub fn from_walls(walls: Vec<Wall>) -> Self {
        Self { walls }
    }

    /// Per-agent clearance (signed distance minus `radius`, m) into `out`; returns the minimum.
    pub fn clearances(&self, positions: &[Vec2], radius: f64, out: &mut [f64]) -> f64 {
        let mut min = f64::INFINITY;
        for (c, p) in out.iter_mut().zip(positions) {
            *c = self.signed_distance(*p) - radius;
            min = min.min(*c);
        }
        min
    }
}

/// Number of agent pairs closer than two radii (bodies overlapping).
pub fn agent_collisions(positions: &[Vec2], radius: f64) -> usize {
    let limit = (2.0 * radius) * (2.0 * radius);
    let mut count = 0;
    for i in 0..positions.len() {
        for j in i + 1..positions.len() {
            if (positions[i] - positions[j]).norm_squared() < limit {
                count += 1;
            }
        }
    }
    count
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_gallery_signed_distance() {
        let g = Gallery::paper();
        // Centre of the narrow section: 0.3 m to either wall.
        assert!((g.signed_distance(Vec2::new(2.7, 0.0)) - 0.3).abs() < 1e-12);
        // Inside the upper obstacle.
        assert!((g.signed_distance(Vec2::new(2.7, 0.5)) + 0.2).abs() < 1e-12);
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
        assert!((g.ray(Vec2::new(2.5, 0.0), Vec2::new(0.0, 1.0), 5.0) - 0.3).abs() < 1e-12);
        assert!((g.ray(Vec2::new(0.0, 0.1), Vec2::new(0.0, -1.0), 5.0) - 0.7).abs() < 1e-12);
        assert_eq!(g.ray(Vec2::new(0.0, 0.0), Vec2::new(1.0, 0.0), 2.0), 2.0);
        assert_eq!(g.ray(Vec2::new(2.5, 0.5), Vec2::new(0.0, -1.0), 2.0), 0.0);
    }

    #[test]
    fn agent_pairs() {
        let p = [Vec2::new(0.0, 0.0), Vec2::new(0.05, 0.0), Vec2::new(1.0, 0.0)];
        assert_eq!(agent_collisions(&p, 0.03), 1);
        assert_eq!(agent_collisions(&p, 0.02), 0);
    }

    #[test]
    fn bad_walls_are_errors() {
        let e = Wall::new(&[[0.0, 0.0]], Side::Left, "gallery.walls[0]").unwrap_err();
        assert_eq!(e.key, "gallery.walls[0]");
        assert!(Wall::new(&[[0.0, 0.0], [0.0, 0.0]], Side::Left, "w").is_err());
    }
}
