//! ONE gallery RL episode: the policy schedules what the paper's Eqs. 13–15 hard-code — the
//! formation's trajectory, heading and joint angles — through an obstacle gallery.
//!
//! Each env step holds the action for `frame_skip` simulator steps. The action (float32 in
//! [−1, 1]) is `[forward speed, lateral speed, heading rate, joint rate 1, …]`, scaled to the
//! configured limits and integrated into the reference (position of the tip, heading h, joint
//! angles θ clamped to [θ_min, 180°]); the attitude follows Eq. (14). The observation layout
//! is [`GalleryEnv::observation_names`]; info entries are [`INFO_KEYS`].
//!
//! This file knows nothing of batching or Python: it writes into slices it is given.

use crate::sim::agents::AgentConfig;
use crate::sim::communication::CommunicationConfig;
use crate::sim::controller::{Controller, ControllerConfig};
use crate::world::build::build_course;
use crate::world::config::CourseConfig;
use crate::world::course::Course;
use crate::world::generator::random_course;
use crate::error::{ConfigError, Result, require_non_negative, require_positive};
use crate::world::gallery::{QUERY_REACH, agent_collisions};
use crate::sim::geometry::{Pose2, Vec2, wrap_angle};
use crate::sim::linkage::{Linkage, LinkageConfig};
use crate::sim::schedules::attitude_from_heading;
use rand::{SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;
use std::sync::Arc;

/// Action scaling and joint limits.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ActionLimits {
    /// Forward speed at action +1 (m/s). Default 0.4.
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
    /// Per square metre swept: the formation's width across the direction of travel times
    /// the metres of progress made. Default 5.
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
    /// Ray length; longer distances read as this (m). Default 1.
    pub max_range_m: f64,
}

impl Default for SensingConfig {
    fn default() -> Self {
        Self { stations_m: vec![-0.4, 0.0, 0.3, 0.6, 0.9, 1.2, 1.6, 2.0], max_range_m: 1.0 }
    }
}

fn paper_linkage() -> LinkageConfig {
    LinkageConfig::uniform(9, 2, 0.1).expect("the paper's linkage is valid")
}
fn default_dt() -> f64 {
    0.01
}
fn default_frame_skip() -> usize {
    10
}
fn default_max_steps() -> usize {
    400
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
    /// Env steps before truncation. Default 400 (40 s).
    #[serde(default = "default_max_steps")]
    pub max_episode_steps: usize,
    /// Formation controller.
    #[serde(default)]
    pub controller: ControllerConfig,
    /// Agent dynamics.
    #[serde(default)]
    pub agents: AgentConfig,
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
}

impl Default for EnvConfig {
    fn default() -> Self {
        serde_json::from_str("{}").expect("defaults deserialise")
    }
}

impl EnvConfig {
    /// Parses JSON text; errors name the key.
    pub fn from_json(text: &str) -> Result<Self> {
        let value: serde_json::Value =
            serde_json::from_str(text).map_err(|e| ConfigError::new("", format!("invalid JSON: {e}")))?;
        serde_path_to_error::deserialize(value).map_err(|e| {
            let key = e.path().to_string();
            ConfigError::new(if key == "." { String::new() } else { key }, e.into_inner().to_string())
        })
    }
}

/// Names of the info entries, in the order [`GalleryEnv::step`] writes them.
/// `min_clearance` is the smallest agent-to-wall clearance (m), read up to
/// [`QUERY_REACH`] minus the agent radius (0.17 m by default; larger reads as that).
pub const INFO_KEYS: [&str; 18] = [
    "success",
    "collisions",
    "wall_collisions",
    "agent_collisions",
    "min_clearance",
    "tracking_error",
    "coverage",
    "progress",
    "bits_broadcast",
    "time",
    "theta_min_reached",
    "reward_progress",
    "reward_coverage",
    "reward_collision",
    "reward_clearance",
    "reward_tracking",
    "reward_smoothness",
    "reward_success",
];

/// The outcome of one env step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutcome {
    /// Sum of the reward terms.
    pub reward: f64,
    /// Success, or a collision when collisions terminate.
    pub terminated: bool,
    /// Time limit reached.
    pub truncated: bool,
}

/// An invalid action: names the entry and what is wrong.
#[derive(Clone, Debug, PartialEq)]
pub struct ActionError(pub String);

impl std::fmt::Display for ActionError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// The reference the policy steers: tip position, heading and joint angles.
#[derive(Clone, Debug, PartialEq)]
struct Reference {
    position: Vec2,
    heading: f64,
    theta: Vec<f64>,
}

impl Reference {
    fn pose(&self) -> Pose2 {
        Pose2::new(self.position.x, self.position.y, attitude_from_heading(self.heading, &self.theta))
    }
}

/// One gallery episode at a time.
#[derive(Debug)]
pub struct GalleryEnv {
    // Config, linkage and a fixed course are shared with sibling envs (read-only).
    cfg: Arc<EnvConfig>,
    linkage: Linkage,
    course: Arc<Course>,
    fixed_course: Option<Arc<Course>>,
    ctrl: Controller,
    rng: StdRng,
    positions: Vec<Vec2>,
    u: Vec<Vec2>,
    clearance: Vec<f64>,
    rays: Vec<(f64, f64)>,
    reference: Reference,
    next: Reference,
    theta_start: Vec<f64>,
    prev_action: Vec<f32>,
    action: Vec<f32>,
    steps: usize,
    mean_s: f64,
    bits: f64,
    theta_min: f64,
    passable_half_width: f64,
    needs_reset: bool,
}

/// What sibling envs share.
struct Shared {
    cfg: Arc<EnvConfig>,
    linkage: Linkage,
    course: Arc<Course>,
    fixed_course: Option<Arc<Course>>,
    theta_min: f64,
    passable_half_width: f64,
}

/// Observation entries before the look-ahead rays (see [`GalleryEnv::observation_names`]).
const fn head_len(nj: usize) -> usize {
    3 + 2 * nj + 3 + 1
}

impl GalleryEnv {
    /// Validates `cfg` and builds an env seeded with `seed` (from entropy if `None`).
    /// Call [`reset`](Self::reset) before stepping.
    pub fn new(cfg: EnvConfig, seed: Option<u64>) -> Result<Self> {
        require_positive("dt", cfg.dt)?;
        if cfg.frame_skip == 0 {
            return Err(ConfigError::new("frame_skip", "must be >= 1"));
        }
        if cfg.max_episode_steps == 0 {
            return Err(ConfigError::new("max_episode_steps", "must be >= 1"));
        }
        let linkage = Linkage::new(&cfg.linkage)?;
        cfg.controller.validate(cfg.dt)?;
        cfg.agents.validate(linkage.n_agents())?;
        let l = &cfg.limits;
        require_positive("limits.max_speed_mps", l.max_speed_mps)?;
        require_non_negative("limits.min_speed_mps", l.min_speed_mps)?;
        if l.min_speed_mps > l.max_speed_mps {
            return Err(ConfigError::new("limits.min_speed_mps", "must not exceed max_speed_mps"));
        }
        require_non_negative("limits.max_lateral_mps", l.max_lateral_mps)?;
        require_non_negative("limits.max_heading_rate_deg", l.max_heading_rate_deg)?;
        require_non_negative("limits.max_joint_rate_deg", l.max_joint_rate_deg)?;
        if !(l.theta_min_deg > 0.0 && l.theta_min_deg <= 180.0) {
            return Err(ConfigError::new("limits.theta_min_deg", format!("must lie in (0, 180], got {}", l.theta_min_deg)));
        }
        let st = &cfg.sensing.stations_m;
        if st.iter().any(|s| !s.is_finite()) {
            return Err(ConfigError::new("sensing.stations_m", "must be finite"));
        }
        if st.windows(2).any(|w| w[0] >= w[1]) {
            return Err(ConfigError::new("sensing.stations_m", format!("must be increasing, got {st:?}")));
        }
        require_positive("sensing.max_range_m", cfg.sensing.max_range_m)?;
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
            if !v.is_finite() {
                return Err(ConfigError::new(k, "must be finite"));
            }
        }
        let read_up_to = QUERY_REACH - cfg.agents.radius_m;
        if r.clearance_margin_m > read_up_to {
            return Err(ConfigError::new(
                "reward.clearance_margin_m",
                format!("must not exceed {read_up_to:.3} m (clearances are read up to {QUERY_REACH} m minus the agent radius)"),
            ));
        }
        require_non_negative("start_noise_m", cfg.start_noise_m)?;
        cfg.communication.validate()?;
        if let CourseConfig::Random(rc) = &cfg.gallery {
            rc.validate("gallery")?;
        }
        let theta_min = cfg.limits.theta_min_deg.to_radians();
        let passable_half_width = half_span(&linkage, theta_min) + cfg.agents.radius_m;
        // Fixed courses are built (and explicit walls validated) once, here.
        let fixed_course = match &cfg.gallery {
            CourseConfig::Random(_) => None,
            fixed => Some(Arc::new(build_course(fixed, passable_half_width, &mut StdRng::seed_from_u64(0))?)),
        };
        // Until the first reset, the fixed course or (a placeholder) the paper's.
        let course = fixed_course.clone().unwrap_or_else(|| Arc::new(Course::paper()));
        let shared = Shared { cfg: Arc::new(cfg), linkage, course, fixed_course, theta_min, passable_half_width };
        Ok(Self::fresh(shared, seed))
    }

    /// A fresh env with this one's config, linkage and fixed course (shared, not copied),
    /// seeded with `seed` (from entropy if `None`). Call [`reset`](Self::reset) before stepping.
    pub fn sibling(&self, seed: Option<u64>) -> Self {
        let shared = Shared {
            cfg: self.cfg.clone(),
            linkage: self.linkage.clone(),
            course: self.course.clone(),
            fixed_course: self.fixed_course.clone(),
            theta_min: self.theta_min,
            passable_half_width: self.passable_half_width,
        };
        Self::fresh(shared, seed)
    }

    fn fresh(s: Shared, seed: Option<u64>) -> Self {
        let (n, nj) = (s.linkage.n_agents(), s.linkage.n_joints());
        let positions = vec![Vec2::zeros(); n];
        let reference = Reference { position: Vec2::zeros(), heading: 0.0, theta: vec![PI; nj] };
        Self {
            ctrl: Controller::new(s.linkage.clone(), s.cfg.controller.clone(), &positions),
            rng: StdRng::seed_from_u64(seed.unwrap_or_else(rand::random)),
            u: positions.clone(),
            clearance: vec![0.0; n],
            rays: vec![(0.0, 0.0); s.cfg.sensing.stations_m.len()],
            next: reference.clone(),
            theta_start: reference.theta.clone(),
            reference,
            positions,
            prev_action: vec![0.0; 3 + nj],
            action: vec![0.0; 3 + nj],
            steps: 0,
            mean_s: 0.0,
            bits: 0.0,
            theta_min: s.theta_min,
            passable_half_width: s.passable_half_width,
            needs_reset: true,
            cfg: s.cfg,
            linkage: s.linkage,
            course: s.course,
            fixed_course: s.fixed_course,
        }
    }

    /// The config.
    pub fn config(&self) -> &EnvConfig {
        &self.cfg
    }

    /// The current episode's course.
    pub fn course(&self) -> &Course {
        &self.course
    }

    /// The linkage.
    pub fn linkage(&self) -> &Linkage {
        &self.linkage
    }

    /// Agent positions (m).
    pub fn positions(&self) -> &[Vec2] {
        &self.positions
    }

    /// Placeholders of the last control period (m).
    pub fn placeholders(&self) -> &[Vec2] {
        self.ctrl.placeholders()
    }

    /// Commanded joint angles (rad).
    pub fn theta(&self) -> &[f64] {
        &self.reference.theta
    }

    /// Env steps taken this episode.
    pub fn elapsed_steps(&self) -> usize {
        self.steps
    }

    /// The formation's half-span across its heading at joint angle θ₁ = `theta` (m).
    pub fn half_span(&self, theta: f64) -> f64 {
        half_span(&self.linkage, theta)
    }

    /// Half-span at θ_min plus the agent radius: the narrowest half-corridor it fits (m).
    pub fn passable_half_width(&self) -> f64 {
        self.passable_half_width
    }

    /// Action dimension: 3 + (k − 1).
    pub fn action_dim(&self) -> usize {
        3 + self.linkage.n_joints()
    }

    /// Observation dimension.
    pub fn observation_dim(&self) -> usize {
        head_len(self.linkage.n_joints()) + 2 * self.cfg.sensing.stations_m.len() + 1 + self.action_dim()
    }

    /// Names of the observation entries, in order, with their units.
    pub fn observation_names(&self) -> Vec<String> {
        let nj = self.linkage.n_joints();
        let mut v = vec![
            "progress: tip arc length from start to exit, 0..1 (clipped to [-1, 2])".to_string(),
            "lateral: tip offset from the centre line, m, + left (clipped to [-2, 2])".to_string(),
            "heading: reference heading minus centre-line direction at the tip, rad".to_string(),
        ];
        v.extend((0..nj).map(|j| format!("theta_cmd[{j}]: commanded joint angle, (theta - theta_min)/(pi - theta_min), 0..1")));
        v.extend((0..nj).map(|j| format!("theta_real[{j}]: measured joint angle, same scale (clipped to [-1, 2])")));
        v.push("pose_err_x: fitted minus commanded tip, along the heading, m (clipped to [-1, 1])".into());
        v.push("pose_err_y: fitted minus commanded tip, across the heading, m (clipped to [-1, 1])".into());
        v.push("pose_err_psi: fitted minus commanded attitude, rad".into());
        v.push("tracking: max agent-to-placeholder distance over the last step, m (clipped to [0, 1])".into());
        for s in &self.cfg.sensing.stations_m {
            v.push(format!("wall_left@{s:+.2}m: free distance to the left of the heading line, m"));
            v.push(format!("wall_right@{s:+.2}m: free distance to the right, m"));
        }
        v.push("time_left: fraction of the time limit remaining".into());
        v.extend((0..self.action_dim()).map(|i| format!("prev_action[{i}]")));
        v
    }

    /// Lower and upper bounds of every observation entry.
    pub fn observation_bounds(&self) -> (Vec<f32>, Vec<f32>) {
        let nj = self.linkage.n_joints();
        let pi = PI as f32;
        let mut lo = vec![-1.0, -2.0, -pi];
        let mut hi = vec![2.0, 2.0, pi];
        lo.extend(std::iter::repeat_n(0.0, nj));
        hi.extend(std::iter::repeat_n(1.0, nj));
        lo.extend(std::iter::repeat_n(-1.0, nj));
        hi.extend(std::iter::repeat_n(2.0, nj));
        lo.extend([-1.0, -1.0, -pi, 0.0]);
        hi.extend([1.0, 1.0, pi, 1.0]);
        let m = 2 * self.cfg.sensing.stations_m.len();
        lo.extend(std::iter::repeat_n(0.0, m));
        hi.extend(std::iter::repeat_n(self.cfg.sensing.max_range_m as f32, m));
        lo.push(0.0);
        hi.push(1.0);
        lo.extend(std::iter::repeat_n(-1.0, self.action_dim()));
        hi.extend(std::iter::repeat_n(1.0, self.action_dim()));
        (lo, hi)
    }

    /// Reseeds the env's RNG (as `reset` with a seed does).
    pub fn reseed(&mut self, seed: u64) {
        self.rng = StdRng::seed_from_u64(seed);
    }

    /// Builds a course from `cfg` for this env's formation; random ones draw from its RNG.
    pub fn course_from_config(&mut self, cfg: &CourseConfig) -> Result<Course> {
        build_course(cfg, self.passable_half_width, &mut self.rng)
    }

    /// Starts an episode. `seed` reseeds the env's RNG; `course` replaces the configured
    /// gallery for this episode only. Writes the first observation and info.
    pub fn reset(&mut self, seed: Option<u64>, course: Option<Course>, obs: &mut [f32], info: &mut [f64]) {
        if let Some(s) = seed {
            self.rng = StdRng::seed_from_u64(s);
        }
        self.course = match (course, &self.fixed_course, &self.cfg.gallery) {
            (Some(c), _, _) => Arc::new(c),
            (None, Some(fixed), _) => fixed.clone(),
            (None, None, CourseConfig::Random(rc)) => Arc::new(random_course(rc, self.passable_half_width, &mut self.rng)),
            (None, None, _) => unreachable!("non-random courses are fixed at construction"),
        };
        let (start, heading) = self.course.point_at(self.course.start_s);
        let nj = self.linkage.n_joints();
        self.reference = Reference { position: start, heading, theta: vec![PI; nj] };
        self.next = self.reference.clone();
        let mut frames = vec![Pose2::IDENTITY; self.linkage.k()];
        self.linkage.link_frames(&self.reference.pose(), &self.reference.theta, &mut frames);
        self.linkage.placeholders_from_frames(&frames, &mut self.positions);
        if self.cfg.start_noise_m > 0.0 {
            for p in self.positions.iter_mut() {
                let (a, b): (f64, f64) = (StandardNormal.sample(&mut self.rng), StandardNormal.sample(&mut self.rng));
                *p += self.cfg.start_noise_m * Vec2::new(a, b);
            }
        }
        self.ctrl.reset(&self.positions);
        self.ctrl.fit(&self.positions, &self.reference.theta);
        self.prev_action.iter_mut().for_each(|a| *a = 0.0);
        self.steps = 0;
        self.bits = 0.0;
        self.mean_s = self.arc_lengths().0;
        self.needs_reset = false;
        let tracking = self.tracking_now();
        let (wall, pair, min_clear) = self.collisions();
        let terms = [0.0; 7];
        let dir = self.heading_dir();
        self.write_info(info, false, wall, pair, min_clear, tracking, self.coverage(dir), &terms);
        self.write_observation(obs, tracking, dir);
    }

    /// One env step: checks the action (every entry finite; values outside [−1, 1] are
    /// clipped), runs `frame_skip` simulator steps, writes observation and info. On a bad
    /// action nothing changes.
    pub fn step(&mut self, action: &[f32], obs: &mut [f32], info: &mut [f64]) -> std::result::Result<StepOutcome, ActionError> {
        check_action(action, self.action_dim())?;
        if self.needs_reset {
            return Err(ActionError("step() called before reset() or after the episode ended; call reset()".into()));
        }
        for (a, &x) in self.action.iter_mut().zip(action) {
            *a = x.clamp(-1.0, 1.0);
        }
        let lim = &self.cfg.limits;
        let a = &self.action;
        let speed = lim.min_speed_mps + 0.5 * (a[0] as f64 + 1.0) * (lim.max_speed_mps - lim.min_speed_mps);
        let lateral = a[1] as f64 * lim.max_lateral_mps;
        let turn = a[2] as f64 * lim.max_heading_rate_deg.to_radians();
        let joint_rate = lim.max_joint_rate_deg.to_radians();
        let dt = self.cfg.dt;
        self.theta_start.copy_from_slice(&self.reference.theta);
        let mut tracking = 0.0f64;
        // The heading turns by the same angle every simulator step of this env step: rotate
        // its direction instead of evaluating sin and cos each time.
        let (mut s, mut c) = self.reference.heading.sin_cos();
        let (sd, cd) = (dt * turn).sin_cos();
        let mut now = self.reference.pose();
        for _ in 0..self.cfg.frame_skip {
            self.next.position = self.reference.position + dt * Vec2::new(c * speed - s * lateral, s * speed + c * lateral);
            self.next.heading = wrap_angle(self.reference.heading + dt * turn);
            (s, c) = (s * cd + c * sd, c * cd - s * sd);
            for (j, th) in self.next.theta.iter_mut().enumerate() {
                *th = (self.reference.theta[j] + dt * joint_rate * self.action[3 + j] as f64).clamp(self.theta_min, PI);
            }
            let next = self.next.pose();
            self.ctrl.step(&self.positions, &now, &self.reference.theta, &next, &self.next.theta, dt, &mut self.u);
            tracking = tracking.max(self.tracking_now());
            let t = self.steps as f64 * self.cfg.frame_skip as f64 * dt;
            self.cfg.agents.integrate(&mut self.positions, &mut self.u, t, dt, &mut self.rng);
            std::mem::swap(&mut self.reference, &mut self.next);
            now = next;
        }
        self.steps += 1;
        if self.reference.theta != self.theta_start {
            // One broadcast of the new joint angles to the k link servers.
            self.bits += (self.linkage.k() as u64 * self.cfg.communication.bits_per_coordinate as u64) as f64;
        }
        let (wall, pair, min_clear) = self.collisions();
        let (mean_s, success) = self.arc_lengths();
        let dir = self.heading_dir();
        let coverage = self.coverage(dir);
        let w = &self.cfg.reward;
        let smooth: f32 = self.action.iter().zip(&self.prev_action).map(|(a, b)| (a - b) * (a - b)).sum::<f32>()
            / self.action.len() as f32;
        let terms = [
            w.progress * (mean_s - self.mean_s),
            w.coverage * coverage * (mean_s - self.mean_s).max(0.0),
            -w.collision * (wall + pair) as f64,
            -w.clearance * (w.clearance_margin_m - min_clear).max(0.0),
            -w.tracking * tracking,
            -w.smoothness * smooth as f64,
            if success { w.success } else { 0.0 },
        ];
        self.mean_s = mean_s;
        self.prev_action.copy_from_slice(&self.action);
        let collided = wall + pair > 0;
        let terminated = success || (collided && self.cfg.terminate_on_collision);
        let truncated = !terminated && self.steps >= self.cfg.max_episode_steps;
        self.needs_reset = terminated || truncated;
        self.write_info(info, success, wall, pair, min_clear, tracking, coverage, &terms);
        self.write_observation(obs, tracking, dir);
        Ok(StepOutcome { reward: terms.iter().sum(), terminated, truncated })
    }

    fn tracking_now(&self) -> f64 {
        let worst = self.positions.iter().zip(self.ctrl.placeholders()).map(|(p, d)| (p - d).norm_squared());
        worst.fold(0.0, f64::max).sqrt()
    }

    fn collisions(&mut self) -> (usize, usize, f64) {
        let r = self.cfg.agents.radius_m;
        let min = self.course.gallery.clearances_capped(&self.positions, r, &mut self.clearance);
        let wall = self.clearance.iter().filter(|&&c| c < 0.0).count();
        (wall, agent_collisions(&self.positions, r), min)
    }

    /// Mean arc length of the agents, and whether every agent is past the exit.
    fn arc_lengths(&self) -> (f64, bool) {
        let (mut sum, mut all_past) = (0.0, true);
        for p in &self.positions {
            let s = self.course.project(*p).s;
            sum += s;
            all_past &= s >= self.course.exit_s;
        }
        (sum / self.positions.len() as f64, all_past)
    }

    /// Unit vector along the reference heading.
    fn heading_dir(&self) -> Vec2 {
        let (s, c) = self.reference.heading.sin_cos();
        Vec2::new(c, s)
    }

    /// Width of the formation across the reference heading `dir` (a unit vector), m.
    fn coverage(&self, dir: Vec2) -> f64 {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in &self.positions {
            let y = dir.x * p.y - dir.y * p.x;
            lo = lo.min(y);
            hi = hi.max(y);
        }
        hi - lo
    }

    #[allow(clippy::too_many_arguments)]
    fn write_info(
        &self,
        info: &mut [f64],
        success: bool,
        wall: usize,
        pair: usize,
        min_clear: f64,
        tracking: f64,
        coverage: f64,
        terms: &[f64; 7],
    ) {
        let c = &self.course;
        let progress = (self.mean_s - c.start_s) / (c.exit_s - c.start_s);
        let time = self.steps as f64 * self.cfg.frame_skip as f64 * self.cfg.dt;
        let at_min = self.reference.theta.iter().any(|&t| t <= self.theta_min + 1e-9);
        let head = [
            success as u8 as f64,
            (wall + pair) as f64,
            wall as f64,
            pair as f64,
            min_clear,
            tracking,
            coverage,
            progress,
            self.bits,
            time,
            at_min as u8 as f64,
        ];
        info[..head.len()].copy_from_slice(&head);
        info[head.len()..INFO_KEYS.len()].copy_from_slice(terms);
    }

    /// Writes the observation; `dir` is the unit vector along the reference heading.
    fn write_observation(&mut self, obs: &mut [f32], tracking: f64, dir: Vec2) {
        let (co, s) = (dir.x, dir.y);
        let range = self.cfg.sensing.max_range_m;
        self.course.gallery.station_rays(self.reference.position, dir, &self.cfg.sensing.stations_m, range, &mut self.rays);
        let nj = self.linkage.n_joints();
        let c = &self.course;
        let fitted = self.ctrl.fitted_pose();
        let tip = c.project(fitted.origin());
        let scale = PI - self.theta_min;
        let norm_theta = |t: f64| if scale > 0.0 { (t - self.theta_min) / scale } else { 1.0 };
        let mut i = 0;
        let mut put = |v: f64, lo: f64, hi: f64| {
            obs[i] = v.clamp(lo, hi) as f32;
            i += 1;
        };
        put((tip.s - c.start_s) / (c.exit_s - c.start_s), -1.0, 2.0);
        put(tip.lateral, -2.0, 2.0);
        put(wrap_angle(self.reference.heading - tip.heading), -PI, PI);
        for j in 0..nj {
            put(norm_theta(self.reference.theta[j]), 0.0, 1.0);
        }
        for j in 0..nj {
            put(norm_theta(self.ctrl.theta_real(j)), -1.0, 2.0);
        }
        let cmd = self.ctrl.commanded_pose();
        let d = fitted.origin() - cmd.origin();
        put(co * d.x + s * d.y, -1.0, 1.0);
        put(-s * d.x + co * d.y, -1.0, 1.0);
        put(cmd.angle_to(&fitted), -PI, PI);
        put(tracking, 0.0, 1.0);
        for &(l, r) in &self.rays {
            put(l, 0.0, range);
            put(r, 0.0, range);
        }
        put(1.0 - self.steps as f64 / self.cfg.max_episode_steps as f64, 0.0, 1.0);
        for &a in &self.prev_action {
            put(a as f64, -1.0, 1.0);
        }
        debug_assert_eq!(i, obs.len());
    }
}

/// Checks an action's length and that every entry is finite.
pub fn check_action(action: &[f32], dim: usize) -> std::result::Result<(), ActionError> {
    if action.len() != dim {
        return Err(ActionError(format!("action has {} entries, expected {dim}", action.len())));
    }
    if let Some(i) = action.iter().position(|a| !a.is_finite()) {
        return Err(ActionError(format!("action[{i}] is {} (must be finite)", action[i])));
    }
    Ok(())
}

/// Half-span across the heading of the formation at joint angle θ₁ = `theta`, other joints
/// straight (m): the larger of the two sides of the symmetric arrow.
fn half_span(linkage: &Linkage, theta: f64) -> f64 {
    let nj = linkage.n_joints();
    let mut th = vec![PI; nj];
    if nj > 0 {
        th[0] = theta;
    }
    let mut frames = vec![Pose2::IDENTITY; linkage.k()];
    let mut p = vec![Vec2::zeros(); linkage.n_agents()];
    linkage.link_frames(&Pose2::new(0.0, 0.0, attitude_from_heading(0.0, &th)), &th, &mut frames);
    linkage.placeholders_from_frames(&frames, &mut p);
    p.iter().map(|q| q.y.abs()).fold(0.0, f64::max)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(cfg: EnvConfig) -> (GalleryEnv, Vec<f32>, Vec<f64>) {
        let e = GalleryEnv::new(cfg, Some(3)).unwrap();
        let (o, i) = (vec![0.0; e.observation_dim()], vec![0.0; INFO_KEYS.len()]);
        (e, o, i)
    }

    #[test]
    fn dims_and_names_agree() {
        let (e, _, _) = env(EnvConfig::default());
        assert_eq!(e.observation_names().len(), e.observation_dim());
        let (lo, hi) = e.observation_bounds();
        assert_eq!((lo.len(), hi.len()), (e.observation_dim(), e.observation_dim()));
        assert_eq!(e.action_dim(), 4);
        assert!((e.half_span(PI) - 0.4).abs() < 1e-12);
        assert!((e.half_span(PI / 3.0) - 0.2).abs() < 1e-12);
    }

    #[test]
    fn bad_action_changes_nothing() {
        let (mut e, mut o, mut i) = env(EnvConfig::default());
        e.reset(Some(1), None, &mut o, &mut i);
        let before = (e.positions.clone(), o.clone(), e.steps);
        assert!(e.step(&[0.0, f32::NAN, 0.0, 0.0], &mut o, &mut i).is_err());
        assert!(e.step(&[0.0, 0.0, 0.0], &mut o, &mut i).is_err());
        assert_eq!((e.positions.clone(), o.clone(), e.steps), before);
    }

    #[test]
    fn straight_ahead_on_the_paper_gallery_collides_as_a_line() {
        let cfg = EnvConfig { gallery: CourseConfig::Paper {}, ..Default::default() };
        let (mut e, mut o, mut i) = env(cfg);
        e.reset(None, None, &mut o, &mut i);
        let mut out = None;
        for _ in 0..400 {
            let r = e.step(&[1.0, 0.0, 0.0, 0.0], &mut o, &mut i).unwrap();
            if r.terminated || r.truncated {
                out = Some(r);
                break;
            }
        }
        assert!(out.unwrap().terminated);
        assert!(i[1] > 0.0 && i[0] == 0.0, "ended by a collision, not success");
    }
}
