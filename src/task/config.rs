//! The gallery environment's config: every key with its default and unit, validated once.

use crate::error::{ConfigError, Result, from_json, require_at_most, require_non_negative, require_up_to};
use crate::task::budget::{DEFAULT_MEMORY_BUDGET_MB, Estimate};

use crate::sim::agents::AgentConfig;
use crate::sim::communication::CommunicationConfig;
use crate::sim::controller::ControllerConfig;
use crate::sim::disturbances::DisturbanceConfig;
use crate::sim::linkage::{Linkage, LinkageConfig, named_linkage};
use crate::world::config::CourseConfig;
use crate::world::gallery::QUERY_REACH;
use serde::{Deserialize, Serialize};

/// Most simulator steps one env step may hold (each step holds the GIL for all of them).
pub const MAX_FRAME_SKIP: usize = 1000;
/// Most look-ahead stations (each is two rays per env step).
pub const MAX_STATIONS: usize = 64;
/// Most cross-lines a swept reading of all stations takes (`sensing.sweep_m`).
pub const MAX_SWEEP_LINES: usize = 1024;
/// Physical bounds on the config's numbers, so that a finite config keeps every reward and
/// observation finite: speeds (m/s), rates (deg/s), lengths (m), durations (s), weights.
const MAX_SPEED_MPS: f64 = 10.0;
const MAX_RATE_DEG: f64 = 3600.0;
const MAX_RANGE_M: f64 = 100.0;
const MAX_WEIGHT: f64 = 1e6;

/// Action scaling and joint limits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActionLimits {
    /// Forward speed at action +1 (m/s), and the limit of the reference's speed as a vector:
    /// forward and lateral speed together are scaled down to it. Default 0.4.
    pub max_speed_mps: f64,
    /// Forward speed at action −1 (m/s). Default 0 (no reversing).
    pub min_speed_mps: f64,
    /// Lateral speed at action ±1 (m/s). Default 0.2.
    pub max_lateral_mps: f64,
    /// Heading rate at action ±1 (deg/s). Default 45.
    pub max_heading_rate_deg: f64,
    /// Joint-angle rate at action ±1 (deg/s). Default 40.
    pub max_joint_rate_deg: f64,
    /// Smallest joint angle θ_min (deg); the largest is 180. Default 60.
    pub theta_min_deg: f64,
}

impl Default for ActionLimits {
    fn default() -> Self {
        Self {
            max_speed_mps: 0.4,
            min_speed_mps: 0.0,
            max_lateral_mps: 0.2,
            max_heading_rate_deg: 45.0,
            max_joint_rate_deg: 40.0,
            theta_min_deg: 60.0,
        }
    }
}

/// Reward weights; each term is reported separately in `info`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RewardConfig {
    /// Per metre of progress of the agents' mean arc length. Default 10.
    pub progress: f64,
    /// Per square metre swept: the formation's width across the centre line (the spread of
    /// the agents' lateral offsets, so that turning the heading does not inflate it) times the
    /// metres of progress made. Default 5.
    pub coverage: f64,
    /// Penalty per collision (agent touching a wall, or an overlapping pair). Default 10.
    pub collision: f64,
    /// Penalty per metre the smallest agent-to-wall clearance falls below
    /// `clearance_margin_m`, per step: near misses cost before they become collisions. Default 20.
    pub clearance: f64,
    /// The clearance below which `clearance` applies (m), at most 0.2 − the agent radius
    /// (clearances are read up to that). Default 0.03.
    pub clearance_margin_m: f64,
    /// Penalty per metre of max tracking error, per step. Default 10.
    pub tracking: f64,
    /// Penalty on the mean squared change of the action between steps. Default 0.05.
    pub smoothness: f64,
    /// Bonus once every agent is past the exit. Default 10.
    pub success: f64,
}

impl Default for RewardConfig {
    fn default() -> Self {
        Self {
            progress: 10.0,
            coverage: 5.0,
            collision: 10.0,
            clearance: 20.0,
            clearance_margin_m: 0.03,
            tracking: 10.0,
            smoothness: 0.05,
            success: 10.0,
        }
    }
}

/// Look-ahead sensing: at each station (m along the heading from the tip; negative is
/// behind) a ray to the left and one to the right measure the free distance to the walls.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SensingConfig {
    /// Stations along the heading (m), in increasing order. Default [−0.4, 0, 0.3, 0.6, 0.9, 1.2, 1.6, 2.0].
    pub stations_m: Vec<f64>,
    /// Ray length; longer distances read as this (m). Default 2 (the walls of a 2.5 m corridor
    /// are in reach from its middle with room to spare).
    pub max_range_m: f64,
    /// 0 (default): each station reads the cross-line through it. Otherwise each station reads
    /// the run free across every cross-line from it to the next station (the last: its own),
    /// taken every `sweep_m` metres, so a wall thinner than the stations' spacing cannot hide
    /// between them (m).
    #[serde(skip_serializing_if = "is_zero")]
    pub sweep_m: f64,
}

fn is_zero(v: &f64) -> bool {
    *v == 0.0
}

impl Default for SensingConfig {
    fn default() -> Self {
        Self { stations_m: vec![-0.4, 0.0, 0.3, 0.6, 0.9, 1.2, 1.6, 2.0], max_range_m: 2.0, sweep_m: 0.0 }
    }
}

impl SensingConfig {
    /// The cross-lines the stations read (m along the heading, increasing) and each one's
    /// station: the stations themselves, or with `sweep_m`, every `sweep_m` metres between.
    pub fn cross_lines(&self) -> (Vec<f64>, Vec<usize>) {
        let (mut lines, mut station) = (vec![], vec![]);
        for (i, &st) in self.stations_m.iter().enumerate() {
            let next = self.stations_m.get(i + 1).copied().unwrap_or(st);
            let n = if self.sweep_m > 0.0 { ((next - st) / self.sweep_m).ceil() as usize } else { 0 };
            for j in 0..n.max(1) {
                lines.push(st + j as f64 * (next - st) / n.max(1) as f64);
                station.push(i);
            }
        }
        (lines, station)
    }
}

fn paper_linkage() -> LinkageConfig {
    named_linkage("2link").expect("the paper's linkage is named")
}
fn default_dt() -> f64 {
    0.01
}
fn default_frame_skip() -> usize {
    10
}
fn default_time_per_metre() -> f64 {
    10.0
}
fn default_true() -> bool {
    true
}

/// The gallery environment's config. Every key has a default.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvConfig {
    /// The formation. Default: the paper's 9 agents in 2 links of 0.4 m.
    #[serde(default = "paper_linkage")]
    pub linkage: LinkageConfig,
    /// Simulator step (s). Default 0.01.
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Simulator steps per env step. Default 10.
    #[serde(default = "default_frame_skip")]
    pub frame_skip: usize,
    /// Env steps before truncation. Default unset: the limit scales with the course,
    /// `time_per_metre_s` for each metre from start to exit.
    #[serde(default)]
    pub max_episode_steps: Option<usize>,
    /// Seconds allowed per metre from start to exit when `max_episode_steps` is unset: an
    /// average speed of 0.1 m/s (the paper's planner flies at 0.2 m/s). Default 10.
    #[serde(default = "default_time_per_metre")]
    pub time_per_metre_s: f64,
    /// Formation controller.
    #[serde(default)]
    pub controller: ControllerConfig,
    /// Agent dynamics.
    #[serde(default)]
    pub agents: AgentConfig,
    /// Disturbances and faults (noise, drift, limits, failures, dropouts, broadcast loss and
    /// delay). Default none.
    #[serde(default)]
    pub disturbances: DisturbanceConfig,
    /// Action scaling.
    #[serde(default)]
    pub limits: ActionLimits,
    /// The course: `paper`, `random` (default) or explicit `walls`.
    #[serde(default)]
    pub gallery: CourseConfig,
    /// Look-ahead sensing.
    #[serde(default)]
    pub sensing: SensingConfig,
    /// Reward weights.
    #[serde(default)]
    pub reward: RewardConfig,
    /// End the episode at the first collision. Default true.
    #[serde(default = "default_true")]
    pub terminate_on_collision: bool,
    /// Standard deviation of the agents' start positions around their placeholders (m). Default 0.
    #[serde(default)]
    pub start_noise_m: f64,
    /// Bit accounting for the joint-angle broadcasts.
    #[serde(default)]
    pub communication: CommunicationConfig,
    /// Domain randomisation of the agents' dynamics, drawn per episode.
    #[serde(default)]
    pub randomize: RandomizeConfig,
    /// The most memory an env or a batch may allocate (MB), estimated before it is (see
    /// `task::budget`). Default 4096.
    #[serde(default = "default_memory_budget")]
    pub memory_budget_mb: f64,
}

fn default_memory_budget() -> f64 {
    DEFAULT_MEMORY_BUDGET_MB
}

/// Domain randomisation: the agents' dynamics drawn per episode from the env's RNG (to train
/// a policy that does not depend on perfect agents). Unset ranges keep the `agents` values.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct RandomizeConfig {
    /// Range of the agents' velocity noise standard deviation (m/s). Default unset.
    pub noise_std_mps: Option<[f64; 2]>,
    /// Range of the agents' speed limit (m/s). Default unset.
    pub speed_limit_mps: Option<[f64; 2]>,
    /// Range of the scale drawn per episode for each fault class of `disturbances` (0: off,
    /// 1: as configured), e.g. [0, 1] trains across every severity up to the configured one.
    /// Default unset (the `disturbances` as configured).
    pub disturbance_scale: Option<[f64; 2]>,
}

impl RandomizeConfig {
    /// Checks both ranges.
    pub fn validate(&self) -> Result<()> {
        let check = |key: &str, r: Option<[f64; 2]>, lo_min: f64, hi_max: f64| match r {
            Some([lo, hi]) if !(lo >= lo_min && lo <= hi && hi <= hi_max) => Err(ConfigError::new(
                key,
                format!("needs [low, high] with {lo_min} <= low <= high <= {hi_max}, got [{lo}, {hi}]"),
            )),
            _ => Ok(()),
        };
        check("randomize.noise_std_mps", self.noise_std_mps, 0.0, 1.0)?;
        check("randomize.speed_limit_mps", self.speed_limit_mps, 1e-3, 100.0)?;
        check("randomize.disturbance_scale", self.disturbance_scale, 0.0, 1.0)
    }
}

impl Default for EnvConfig {
    fn default() -> Self {
        serde_json::from_str("{}").expect("defaults deserialise")
    }
}

impl EnvConfig {
    /// Parses JSON text; errors name the key.
    pub fn from_json(text: &str) -> Result<Self> {
        from_json(text, "")
    }

    /// What one env of this config allocates (see [`Estimate`]).
    pub fn estimate(&self) -> Estimate {
        Estimate::env(self, self.linkage.n_agents, self.linkage.links.len().saturating_sub(1))
    }

    /// Checks every key (except explicit walls, checked when the course is built); returns
    /// the validated linkage.
    pub fn validate(&self) -> Result<Linkage> {
        let cfg = self;
        require_up_to("dt", cfg.dt, 1.0, "s")?;
        if !(1..=MAX_FRAME_SKIP).contains(&cfg.frame_skip) {
            return Err(ConfigError::new(
                "frame_skip",
                format!("must be in 1..={MAX_FRAME_SKIP}, got {}", cfg.frame_skip),
            ));
        }
        if cfg.max_episode_steps.is_some_and(|n| !(1..=100_000_000).contains(&n)) {
            return Err(ConfigError::new("max_episode_steps", "must lie in 1..=100000000"));
        }
        require_up_to("time_per_metre_s", cfg.time_per_metre_s, 3600.0, "s")?;
        require_up_to("memory_budget_mb", cfg.memory_budget_mb, 1e9, "MB")?;
        cfg.disturbances.validate(cfg.linkage.n_agents, "disturbances")?;
        cfg.gallery.validate()?;
        self.estimate().check(1, cfg.memory_budget_mb)?;
        let linkage = Linkage::new(&cfg.linkage)?;
        cfg.controller.validate(cfg.dt)?;
        cfg.agents.validate()?;
        let l = &cfg.limits;
        require_up_to("limits.max_speed_mps", l.max_speed_mps, MAX_SPEED_MPS, "m/s")?;
        require_non_negative("limits.min_speed_mps", l.min_speed_mps)?;
        if l.min_speed_mps > l.max_speed_mps {
            return Err(ConfigError::new("limits.min_speed_mps", "must not exceed max_speed_mps"));
        }
        require_at_most("limits.max_lateral_mps", l.max_lateral_mps, MAX_SPEED_MPS, "m/s")?;
        require_at_most("limits.max_heading_rate_deg", l.max_heading_rate_deg, MAX_RATE_DEG, "deg/s")?;
        require_at_most("limits.max_joint_rate_deg", l.max_joint_rate_deg, MAX_RATE_DEG, "deg/s")?;
        if !(l.theta_min_deg > 0.0 && l.theta_min_deg <= 180.0) {
            return Err(ConfigError::new(
                "limits.theta_min_deg",
                format!("must lie in (0, 180], got {}", l.theta_min_deg),
            ));
        }
        let st = &cfg.sensing.stations_m;
        if st.len() > MAX_STATIONS {
            return Err(ConfigError::new(
                "sensing.stations_m",
                format!("at most {MAX_STATIONS} stations, got {}", st.len()),
            ));
        }
        if st.iter().any(|s| !(s.abs() <= MAX_RANGE_M)) {
            return Err(ConfigError::new("sensing.stations_m", format!("must lie within ±{MAX_RANGE_M} m")));
        }
        if st.windows(2).any(|w| w[0] >= w[1]) {
            return Err(ConfigError::new("sensing.stations_m", format!("must be increasing, got {st:?}")));
        }
        require_up_to("sensing.max_range_m", cfg.sensing.max_range_m, MAX_RANGE_M, "m")?;
        if cfg.sensing.sweep_m != 0.0 {
            let sweep = cfg.sensing.sweep_m;
            require_up_to("sensing.sweep_m", sweep, MAX_RANGE_M, "m")?;
            // As many as `cross_lines` makes, counted before any is made.
            let lines = 1.0 + st.windows(2).map(|w| ((w[1] - w[0]) / sweep).ceil()).sum::<f64>();
            if lines > MAX_SWEEP_LINES as f64 {
                return Err(ConfigError::new(
                    "sensing.sweep_m",
                    format!("takes {lines} cross-lines across the stations, at most {MAX_SWEEP_LINES}"),
                ));
            }
        }
        let r = &cfg.reward;
        for (k, v) in [
            ("reward.progress", r.progress),
            ("reward.coverage", r.coverage),
            ("reward.collision", r.collision),
            ("reward.clearance", r.clearance),
            ("reward.clearance_margin_m", r.clearance_margin_m),
            ("reward.tracking", r.tracking),
            ("reward.smoothness", r.smoothness),
            ("reward.success", r.success),
        ] {
            if !(v.abs() <= MAX_WEIGHT) {
                return Err(ConfigError::new(k, format!("must be a number within ±{MAX_WEIGHT:e}, got {v}")));
            }
        }
        if cfg.agents.radius_m >= QUERY_REACH {
            return Err(ConfigError::new(
                "agents.radius_m",
                format!("must be below {QUERY_REACH} m in the gallery env (clearances are read up to {QUERY_REACH} m)"),
            ));
        }
        let read_up_to = QUERY_REACH - cfg.agents.radius_m;
        if r.clearance_margin_m > read_up_to {
            // Two keys make this refusal: blame the radius when it is not its default (what limits
            // the margin), else the margin; the reason names both either way.
            let key = if cfg.agents.radius_m != AgentConfig::default().radius_m {
                "agents.radius_m"
            } else {
                "reward.clearance_margin_m"
            };
            return Err(ConfigError::new(
                key,
                format!(
                    "reward.clearance_margin_m = {} m must not exceed {read_up_to:.3} m, what agents.radius_m = {} m \
                     leaves of the {QUERY_REACH} m clearances are read up to; lower either",
                    r.clearance_margin_m, cfg.agents.radius_m
                ),
            ));
        }
        require_at_most("start_noise_m", cfg.start_noise_m, 1.0, "m")?;
        cfg.communication.validate()?;
        cfg.randomize.validate()?;
        Ok(linkage)
    }
}
