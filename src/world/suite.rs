//! The hand-designed benchmark galleries, shipped as data (`configs/galleries/`, one TOML file
//! each, drawn by `configs/galleries/author.py`): the test set of generalisation, which no
//! generator makes and no training reads.

use crate::error::{ConfigError, Result, from_value};
use crate::world::config::{CourseConfig, WallConfig};
use serde::{Deserialize, Serialize};

/// One suite gallery as its file gives it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuiteGallery {
    /// Its name (the file's stem).
    pub name: String,
    /// One line on what it tests.
    pub description: String,
    /// Arc length of the start along the centre line (m).
    pub start_s: f64,
    /// Arc length every agent must pass to succeed (m).
    pub exit_s: f64,
    /// Centre-line vertices `[x, y]` (m).
    pub centerline: Vec<[f64; 2]>,
    /// The walls.
    pub walls: Vec<WallConfig>,
}

impl SuiteGallery {
    /// The gallery as an explicit course config.
    pub fn course_config(&self) -> CourseConfig {
        CourseConfig::Walls {
            walls: self.walls.clone(),
            centerline: self.centerline.clone(),
            start_s: self.start_s,
            exit_s: Some(self.exit_s),
        }
    }
}

/// The suite's files, `(name, TOML text)`, by name.
pub const SUITE: [(&str, &str); 32] = [
    ("curve_45", include_str!("../../configs/galleries/curve_45.toml")),
    ("curve_90", include_str!("../../configs/galleries/curve_90.toml")),
    ("double_neck", include_str!("../../configs/galleries/double_neck.toml")),
    ("double_neck_short_chamber", include_str!("../../configs/galleries/double_neck_short_chamber.toml")),
    ("early_neck", include_str!("../../configs/galleries/early_neck.toml")),
    ("early_neck_tight", include_str!("../../configs/galleries/early_neck_tight.toml")),
    ("late_neck", include_str!("../../configs/galleries/late_neck.toml")),
    ("late_neck_tight", include_str!("../../configs/galleries/late_neck_tight.toml")),
    ("long_course", include_str!("../../configs/galleries/long_course.toml")),
    ("long_neck", include_str!("../../configs/galleries/long_neck.toml")),
    ("long_neck_5m", include_str!("../../configs/galleries/long_neck_5m.toml")),
    ("offset_neck_down", include_str!("../../configs/galleries/offset_neck_down.toml")),
    ("offset_neck_down_far", include_str!("../../configs/galleries/offset_neck_down_far.toml")),
    ("offset_neck_up", include_str!("../../configs/galleries/offset_neck_up.toml")),
    ("offset_neck_up_far", include_str!("../../configs/galleries/offset_neck_up_far.toml")),
    ("one_sided_lower", include_str!("../../configs/galleries/one_sided_lower.toml")),
    ("one_sided_upper", include_str!("../../configs/galleries/one_sided_upper.toml")),
    ("paper", include_str!("../../configs/galleries/paper.toml")),
    ("pillar_centre", include_str!("../../configs/galleries/pillar_centre.toml")),
    ("pillar_slalom", include_str!("../../configs/galleries/pillar_slalom.toml")),
    ("s_bend", include_str!("../../configs/galleries/s_bend.toml")),
    ("s_bend_neck", include_str!("../../configs/galleries/s_bend_neck.toml")),
    ("short_course", include_str!("../../configs/galleries/short_course.toml")),
    ("slow_funnel", include_str!("../../configs/galleries/slow_funnel.toml")),
    ("slow_funnel_short", include_str!("../../configs/galleries/slow_funnel_short.toml")),
    ("theta_min_neck", include_str!("../../configs/galleries/theta_min_neck.toml")),
    ("theta_min_neck_long", include_str!("../../configs/galleries/theta_min_neck_long.toml")),
    ("triple_neck", include_str!("../../configs/galleries/triple_neck.toml")),
    ("triple_neck_narrow_chambers", include_str!("../../configs/galleries/triple_neck_narrow_chambers.toml")),
    ("wide_into_neck", include_str!("../../configs/galleries/wide_into_neck.toml")),
    ("wide_open", include_str!("../../configs/galleries/wide_open.toml")),
    ("wide_open_2_5m", include_str!("../../configs/galleries/wide_open_2_5m.toml")),
];

/// The suite gallery `name`; an unknown name is an error (key `gallery.name`) listing them.
pub fn suite_gallery(name: &str) -> Result<SuiteGallery> {
    let Some((_, text)) = SUITE.iter().find(|(n, _)| *n == name) else {
        let names: Vec<&str> = SUITE.iter().map(|(n, _)| *n).collect();
        return Err(ConfigError::new(
            "gallery.name",
            format!("no suite gallery '{name}'; the suite has {}", names.join(", ")),
        ));
    };
    let value: serde_json::Value =
        toml::from_str(text).map_err(|e| ConfigError::new("gallery", format!("suite file {name}: {e}")))?;
    from_value(value, &format!("suite:{name}"))
}
