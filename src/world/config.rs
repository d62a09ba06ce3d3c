//! The world's configs, validated: walls, the scenarios' gallery, the RL task's course
//! and the random-gallery generator's settings.

use crate::error::{ConfigError, Result, require_non_negative, require_positive};
use crate::world::gallery::Side;
use serde::{Deserialize, Serialize};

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
            return Err(ConfigError::new(
                format!("{key}.difficulty"),
                format!("must lie in [0, 1], got {}", self.difficulty),
            ));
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
    /// A gallery of the hand-designed benchmark suite (`configs/galleries/NAME.toml`).
    Suite {
        /// Its name.
        name: String,
    },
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
