//! The world's configs, validated: walls, the scenarios' gallery, the RL task's course
//! and the random-gallery generator's settings.

use crate::error::{ConfigError, Result, require_at_most, require_non_negative, require_positive, require_up_to};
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
#[serde(remote = "Self", rename_all = "snake_case", deny_unknown_fields)]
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
crate::tagged::kind_tagged!(GalleryConfig);

impl Default for GalleryConfig {
    fn default() -> Self {
        GalleryConfig::None {}
    }
}

/// The generator's families, as `gallery.families` names them.
pub const FAMILY_NAMES: [&str; 5] = ["necks", "funnel", "bends", "open", "pillars"];

/// Relative weights of the generator's families of galleries.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct FamilyWeights {
    /// A straight corridor with one to `max_necks` necks (chambers between, offsets, one-sided
    /// constrictions). Default 0.4.
    pub necks: f64,
    /// A long taper to a narrow width, which may open again. Default 0.15.
    pub funnel: f64,
    /// Curves and S-bends turning up to `max_turn_deg` in all, with or without necks. Default 0.35.
    pub bends: f64,
    /// A wide corridor, at most one gentle turn and a mild neck. Default 0.1.
    pub open: f64,
    /// A corridor, straight or with one gentle bend, with one to three pillars or islands
    /// (closed walls standing free in it) on its straight stretches, each passed on one side or
    /// both; difficulty makes them wider and longer and pushes their way out from the centre
    /// line. Default 0.15 (0 draws what the four families drew before, seed for seed).
    pub pillars: f64,
}

impl FamilyWeights {
    /// The weights in [`FAMILY_NAMES`] order.
    pub fn weights(&self) -> [f64; 5] {
        [self.necks, self.funnel, self.bends, self.open, self.pillars]
    }

    /// Weight 1 for the family named `name` of [`FAMILY_NAMES`] and 0 for the others; `None`
    /// for an unknown name.
    pub fn only(name: &str) -> Option<Self> {
        let i = FAMILY_NAMES.iter().position(|n| *n == name)?;
        let w = |k: usize| if k == i { 1.0 } else { 0.0 };
        Some(Self { necks: w(0), funnel: w(1), bends: w(2), open: w(3), pillars: w(4) })
    }
}

impl Default for FamilyWeights {
    fn default() -> Self {
        Self { necks: 0.4, funnel: 0.15, bends: 0.35, open: 0.1, pillars: 0.15 }
    }
}

/// Random-gallery generator settings: a mixture of families of galleries. `difficulty` in
/// [0, 1] scales every "hard" knob: how narrow and how many the necks are, how far they are
/// offset, how often a constriction is one-sided and how much the corridor turns, and of the
/// coverage knobs (off by default) how often ramps are short and thin walls stand, how many
/// sections a gallery has and how tight its bends are.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomGalleryConfig {
    /// 0 (easy) to 1 (hard). Default 0.5.
    pub difficulty: f64,
    /// If set, each gallery draws its difficulty uniformly from [`difficulty`, this]
    /// (a spread of difficulties for training). Default unset.
    pub difficulty_max: Option<f64>,
    /// Centre-line length range (m); the start is 0.5 m from its beginning and the exit
    /// 0.5 m from its end. Default [4, 15].
    pub length_m: [f64; 2],
    /// Half-width range of the open corridor (m); its lower end must leave room for the
    /// formation at 180°. Default [0.5, 1.25] (corridors 1 to 2.5 m wide).
    pub open_half_width_m: [f64; 2],
    /// The families' weights.
    pub families: FamilyWeights,
    /// Most necks; at difficulty d a gallery has up to 1 + round(d·(max − 1)). Default 3.
    pub max_necks: usize,
    /// Length range of a neck's narrow part (m). Default [0.4, 3].
    pub neck_length_m: [f64; 2],
    /// Length range of the ramps into and out of a neck (m). Default [0.2, 1].
    pub ramp_length_m: [f64; 2],
    /// Largest sideways shift of a neck's corridor, scaled by difficulty (m). Default 0.35.
    pub max_offset_m: f64,
    /// Chance that a neck is one-sided (one wall stays), scaled by difficulty. Default 0.3.
    pub one_sided_prob: f64,
    /// Largest total turn of the centre line, scaled by difficulty (deg), at most 360: beyond
    /// 180° a bend is always an S-bend (two opposite arcs, each at most 180°). Default 90.
    pub max_turn_deg: f64,
    /// Chance that a gallery's walls have sharp corners (else smooth). Default 0.5.
    pub sharp_prob: f64,
    /// Free half-width kept beyond the formation's half-span at θ_min plus the agent radius
    /// at the narrowest (m). Default 0.02.
    pub margin_m: f64,
    /// Chance that a neck's ramps are short (each 0.02 to 0.1 m long: its offset is a near
    /// step), scaled by difficulty. Default 0 (off).
    pub short_ramp_prob: f64,
    /// Chance, scaled by difficulty, of each thin wall on an open straight stretch: a blade
    /// (0.02 m thick, free-standing across the centre line) or a tooth (a 0.02 m wall sticking
    /// out of one side across the centre line), passed on one side; up to 3 a stretch. Default 0 (off).
    pub blade_prob: f64,
    /// Chance that a gallery is a wide hall, its open half-width drawn from
    /// `wide_hall_half_width_m` instead (not scaled by difficulty: a wide hall is no harder by
    /// itself, what stands in it is). Default 0 (off).
    pub wide_hall_prob: f64,
    /// Half-width range of a wide hall (m). Default [1.5, 4].
    pub wide_hall_half_width_m: [f64; 2],
    /// Most sections, each a family's gallery of `length_m` joined end to end; at difficulty d a
    /// gallery has up to 1 + round(d·(max − 1)). Default 1 (one section, as the generator had).
    pub max_sections: usize,
    /// Inner wall radius of bends at difficulty 1 (m): at difficulty d it is 0.8 + d·(this − 0.8),
    /// and never below what the folded formation needs (see the generator's docs). Default 0.8
    /// (every bend's inner wall 0.8 m or more, as the generator had).
    pub min_inner_radius_m: f64,
    /// If set, the way past every constriction (a band of the passable width plus the margin)
    /// has its middle within this of the centre line (m): offsets and one-sided necks are pulled
    /// in, blades and teeth reach no further. The certificate searches within its
    /// `max_lateral_m` of the centre line (0.6 m by default), so 0.45 keeps every way in its
    /// reach. Default unset: no bound (a one-sided neck may lie as far out as the hall allows).
    pub reach_m: Option<f64>,
}

impl Default for RandomGalleryConfig {
    fn default() -> Self {
        Self {
            difficulty: 0.5,
            difficulty_max: None,
            length_m: [4.0, 15.0],
            open_half_width_m: [0.5, 1.25],
            families: FamilyWeights::default(),
            max_necks: 3,
            neck_length_m: [0.4, 3.0],
            ramp_length_m: [0.2, 1.0],
            max_offset_m: 0.35,
            one_sided_prob: 0.3,
            max_turn_deg: 90.0,
            sharp_prob: 0.5,
            margin_m: 0.02,
            short_ramp_prob: 0.0,
            blade_prob: 0.0,
            wide_hall_prob: 0.0,
            wide_hall_half_width_m: [1.5, 4.0],
            max_sections: 1,
            min_inner_radius_m: 0.8,
            reach_m: None,
        }
    }
}

impl RandomGalleryConfig {
    /// The longest course it draws (m): `max_sections` × `length_m[1]`.
    pub fn longest_m(&self) -> f64 {
        self.max_sections as f64 * self.length_m[1]
    }

    /// Every coverage knob turned up, at difficulty `difficulty`: short ramps and thin walls
    /// wherever they may go, wide halls half the time, up to three sections, inner radii down
    /// to 0.1 m, turns up to 360° and ways within 0.45 m of the centre line.
    pub fn knobs_up(difficulty: f64) -> Self {
        Self {
            difficulty,
            short_ramp_prob: 1.0,
            blade_prob: 1.0,
            wide_hall_prob: 0.5,
            max_sections: 3,
            min_inner_radius_m: 0.1,
            max_turn_deg: 360.0,
            reach_m: Some(0.45),
            ..Default::default()
        }
    }
}

fn check_range(key: &str, r: [f64; 2], max: f64) -> Result<()> {
    require_positive(&format!("{key}[0]"), r[0])?;
    if !(r[1] >= r[0] && r[1] <= max) {
        return Err(ConfigError::new(key, format!("needs [low, high] with low <= high <= {max}, got {r:?}")));
    }
    Ok(())
}

fn check_fraction(key: &str, v: f64) -> Result<()> {
    if (0.0..=1.0).contains(&v) { Ok(()) } else { Err(ConfigError::new(key, format!("must lie in [0, 1], got {v}"))) }
}

impl RandomGalleryConfig {
    /// Checks every field, with bounds that keep a gallery's size sane; `key` prefixes the
    /// names in errors.
    pub fn validate(&self, key: &str) -> Result<()> {
        check_fraction(&format!("{key}.difficulty"), self.difficulty)?;
        if let Some(hi) = self.difficulty_max {
            if !(hi >= self.difficulty && hi <= 1.0) {
                return Err(ConfigError::new(
                    format!("{key}.difficulty_max"),
                    format!("must lie in [difficulty, 1] = [{}, 1], got {hi}", self.difficulty),
                ));
            }
        }
        check_range(&format!("{key}.length_m"), self.length_m, 1000.0)?;
        if self.length_m[0] < 2.0 {
            return Err(ConfigError::new(
                format!("{key}.length_m"),
                format!("must be at least 2 m (0.5 m run-in, 0.5 m past the exit), got {:?}", self.length_m),
            ));
        }
        check_range(&format!("{key}.open_half_width_m"), self.open_half_width_m, 100.0)?;
        check_range(&format!("{key}.neck_length_m"), self.neck_length_m, 100.0)?;
        check_range(&format!("{key}.ramp_length_m"), self.ramp_length_m, 100.0)?;
        let f = &self.families;
        for (k, w) in FAMILY_NAMES.into_iter().zip(f.weights()) {
            require_at_most(&format!("{key}.families.{k}"), w, 1e6, "")?;
        }
        if !(f.weights().iter().sum::<f64>() > 0.0) {
            return Err(ConfigError::new(format!("{key}.families"), "needs a positive weight"));
        }
        if !(1..=20).contains(&self.max_necks) {
            return Err(ConfigError::new(format!("{key}.max_necks"), "must lie in 1..=20"));
        }
        require_non_negative(&format!("{key}.max_offset_m"), self.max_offset_m)?;
        if self.max_offset_m > 100.0 {
            return Err(ConfigError::new(format!("{key}.max_offset_m"), "must be at most 100 m"));
        }
        check_fraction(&format!("{key}.one_sided_prob"), self.one_sided_prob)?;
        check_fraction(&format!("{key}.sharp_prob"), self.sharp_prob)?;
        if !(0.0..=360.0).contains(&self.max_turn_deg) {
            return Err(ConfigError::new(format!("{key}.max_turn_deg"), "must lie in [0, 360]"));
        }
        require_non_negative(&format!("{key}.margin_m"), self.margin_m)?;
        if self.margin_m > 10.0 {
            return Err(ConfigError::new(format!("{key}.margin_m"), "must be at most 10 m"));
        }
        check_fraction(&format!("{key}.short_ramp_prob"), self.short_ramp_prob)?;
        check_fraction(&format!("{key}.blade_prob"), self.blade_prob)?;
        check_fraction(&format!("{key}.wide_hall_prob"), self.wide_hall_prob)?;
        check_range(&format!("{key}.wide_hall_half_width_m"), self.wide_hall_half_width_m, 100.0)?;
        if !(1..=20).contains(&self.max_sections) {
            return Err(ConfigError::new(format!("{key}.max_sections"), "must lie in 1..=20"));
        }
        let longest = self.longest_m();
        if longest > 1000.0 {
            return Err(ConfigError::new(
                format!("{key}.max_sections"),
                format!("max_sections × length_m[1] must be at most 1000 m, got {longest} m"),
            ));
        }
        if !(0.1..=10.0).contains(&self.min_inner_radius_m) {
            return Err(ConfigError::new(
                format!("{key}.min_inner_radius_m"),
                format!("must lie in [0.1, 10] m, got {}", self.min_inner_radius_m),
            ));
        }
        if let Some(r) = self.reach_m {
            require_up_to(&format!("{key}.reach_m"), r, 100.0, "m")?;
        }
        Ok(())
    }
}

/// Which course an environment drives through.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", rename_all = "snake_case", deny_unknown_fields)]
pub enum CourseConfig {
    /// The paper's gallery (§4.2), start at (0, 0), exit at x = 3.9 (end of the constriction).
    Paper {},
    /// A fresh random gallery every episode.
    Random(RandomGalleryConfig),
    /// Random galleries built once, when the env is made; each episode draws one of them, so
    /// a reset builds nothing. Member `i` depends only on `seed` and `i` (a smaller pool is a
    /// prefix of a larger one).
    Pool {
        /// How many galleries, 1 to [`MAX_POOL`].
        size: usize,
        /// The pool's seed. Default 0.
        #[serde(default)]
        seed: u64,
        /// The generator's settings, as for `random`.
        #[serde(default)]
        random: RandomGalleryConfig,
    },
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
crate::tagged::kind_tagged!(CourseConfig);

/// The largest gallery pool (a generated course takes about 14 KB).
pub const MAX_POOL: usize = 65_536;

fn default_start_s() -> f64 {
    0.5
}

impl CourseConfig {
    /// Checks the generator's settings of `random` and `pool` courses (the others are checked
    /// when built), naming keys under `gallery`.
    pub fn validate(&self) -> Result<()> {
        match self {
            CourseConfig::Random(rc) => rc.validate("gallery"),
            CourseConfig::Pool { size, random, .. } => {
                if !(1..=MAX_POOL).contains(size) {
                    return Err(ConfigError::new("gallery.size", format!("must lie in 1..={MAX_POOL}, got {size}")));
                }
                random.validate("gallery.random")
            }
            _ => Ok(()),
        }
    }
}

impl Default for CourseConfig {
    fn default() -> Self {
        CourseConfig::Random(RandomGalleryConfig::default())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_coverage_knobs_are_checked_by_their_dotted_names() {
        let with = |f: fn(&mut RandomGalleryConfig)| {
            let mut c = RandomGalleryConfig::default();
            f(&mut c);
            c.validate("gallery.random").map_err(|e| e.key)
        };
        assert_eq!(with(|_| {}), Ok(()));
        assert_eq!(
            with(|c| *c = RandomGalleryConfig { wide_hall_prob: 1.0, ..RandomGalleryConfig::knobs_up(1.0) }),
            Ok(())
        );
        type Edit = fn(&mut RandomGalleryConfig);
        let bad: [(Edit, &str); 9] = [
            (|c| c.short_ramp_prob = 1.5, "short_ramp_prob"),
            (|c| c.blade_prob = -0.1, "blade_prob"),
            (|c| c.wide_hall_prob = f64::NAN, "wide_hall_prob"),
            (|c| c.wide_hall_half_width_m = [3.0, 2.0], "wide_hall_half_width_m"),
            (|c| c.max_sections = 0, "max_sections"),
            (|c| (c.max_sections, c.length_m) = (20, [4.0, 100.0]), "max_sections"),
            (|c| c.min_inner_radius_m = 0.05, "min_inner_radius_m"),
            (|c| c.max_turn_deg = 400.0, "max_turn_deg"),
            (|c| c.reach_m = Some(0.0), "reach_m"),
        ];
        for (f, key) in bad {
            assert_eq!(with(f), Err(format!("gallery.random.{key}")));
        }
        let unknown = serde_json::from_str::<RandomGalleryConfig>(r#"{"blades": 1.0}"#).unwrap_err();
        assert!(unknown.to_string().contains("unknown field `blades`"), "{unknown}");
    }
}
