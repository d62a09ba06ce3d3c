//! Scenario configs (TOML or JSON, serde with `deny_unknown_fields`) → a validated
//! simulation, and the run of a whole scenario with its per-step records and metrics
//! (the paper's §4 simulations).

use crate::error::{ConfigError, Result, from_json, from_value, require_non_negative, require_positive};
use crate::sim::agents::{AgentConfig, Robots};
use crate::sim::communication::{Communication, CommunicationConfig};
use crate::sim::controller::{Controller, ControllerConfig, FitMode};
use crate::sim::disturbances::{DisturbanceConfig, Disturbances};
use crate::sim::geometry::{Pose2, Vec2, rigid_fit_by, wrap_angle};
use crate::sim::linkage::{Linkage, LinkageConfig};
use crate::sim::schedules::{Reference, Schedule, ScheduleConfig};
use crate::task::budget;
use crate::world::build::build_gallery;
use crate::world::config::GalleryConfig;
use crate::world::course::Course;
use crate::world::gallery::{Gallery, agent_collisions};
use rand::{RngExt, SeedableRng, rngs::StdRng};
use serde::{Deserialize, Serialize};

fn default_dt() -> f64 {
    0.01
}
fn default_duration() -> f64 {
    20.0
}
fn default_size() -> [f64; 2] {
    [1.0, 1.0]
}

/// Where the agents start.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", rename_all = "snake_case", deny_unknown_fields)]
pub enum StartConfig {
    /// Exactly on their placeholders at t = 0 (default).
    Formation {},
    /// Uniformly at random in an axis-aligned rectangle.
    Random {
        /// Centre of the rectangle (m). Default: the centroid of the t = 0 placeholders.
        #[serde(default)]
        center: Option<[f64; 2]>,
        /// Width and height (m). Default 1 × 1.
        #[serde(default = "default_size")]
        size_m: [f64; 2],
    },
}
crate::tagged::kind_tagged!(StartConfig);

impl Default for StartConfig {
    fn default() -> Self {
        StartConfig::Formation {}
    }
}

/// Metric settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct MetricsConfig {
    /// Max tracking error that counts as "in formation" (m). Default 1e-3.
    pub formation_tolerance_m: f64,
    /// Errors reported "after settling" ignore the first `settle_s` seconds. Default 2.
    pub settle_s: f64,
}

impl Default for MetricsConfig {
    fn default() -> Self {
        Self { formation_tolerance_m: 1e-3, settle_s: 2.0 }
    }
}

/// A whole scenario.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ScenarioConfig {
    /// Short name, used for output files.
    #[serde(default)]
    pub name: String,
    /// One line on what the scenario shows.
    #[serde(default)]
    pub description: String,
    /// Control period and Euler step (s). Default 0.01.
    #[serde(default = "default_dt")]
    pub dt: f64,
    /// Simulated time (s). Default 20.
    #[serde(default = "default_duration")]
    pub duration_s: f64,
    /// Seed of the random start and the noise. Default 0.
    #[serde(default)]
    pub seed: u64,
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
    /// Initial positions.
    #[serde(default)]
    pub start: StartConfig,
    /// The linkage.
    pub linkage: LinkageConfig,
    /// The reference schedule.
    pub schedule: ScheduleConfig,
    /// Obstacles.
    #[serde(default)]
    pub gallery: GalleryConfig,
    /// Communication accounting.
    #[serde(default)]
    pub communication: CommunicationConfig,
    /// Metric settings.
    #[serde(default)]
    pub metrics: MetricsConfig,
}

impl ScenarioConfig {
    /// Parses TOML text; errors name the key.
    pub fn from_toml(text: &str) -> Result<Self> {
        let value: serde_json::Value =
            toml::from_str(text).map_err(|e| ConfigError::new("", format!("invalid TOML: {e}")))?;
        from_value(value, "")
    }

    /// Parses JSON text; errors name the key.
    pub fn from_json(text: &str) -> Result<Self> {
        from_json(text, "")
    }

    /// Number of simulator steps.
    pub fn steps(&self) -> usize {
        (self.duration_s / self.dt).round() as usize
    }
}

/// Most agent-steps a run records (its arrays hold ~40 bytes each).
const MAX_AGENT_SAMPLES: f64 = 5e7;

/// A validated scenario, ready to run.
#[derive(Clone, Debug)]
pub struct Scenario {
    cfg: ScenarioConfig,
    linkage: Linkage,
    /// `None` for a policy, which has no reference of time.
    schedule: Option<Schedule>,
    gallery: Gallery,
    /// The paper's course on its gallery (for coverage and the exit), else none.
    course: Option<Course>,
}

impl Scenario {
    /// Validates every part of `cfg`; the first problem is returned naming its key.
    pub fn new(cfg: ScenarioConfig) -> Result<Self> {
        require_positive("dt", cfg.dt)?;
        require_positive("duration_s", cfg.duration_s)?;
        // Every step is recorded: keep the run's arrays to a few GB at most.
        if cfg.duration_s / cfg.dt > 2e6 {
            return Err(ConfigError::new("duration_s", "more than 2e6 recorded steps; raise dt or shorten the run"));
        }
        let linkage = Linkage::new(&cfg.linkage)?;
        // Each recorded step holds 5 numbers per agent (positions, placeholders, clearance).
        let samples = (cfg.duration_s / cfg.dt) * linkage.n_agents() as f64;
        if samples > MAX_AGENT_SAMPLES {
            return Err(ConfigError::new(
                "duration_s",
                format!(
                    "{} agents for {} steps would record {samples:.1e} agent-steps, more than {MAX_AGENT_SAMPLES:e} (~2 GB); shorten the run, raise dt or use fewer agents",
                    linkage.n_agents(),
                    cfg.steps()
                ),
            ));
        }
        cfg.controller.validate(cfg.dt)?;
        cfg.agents.validate()?;
        cfg.disturbances.validate(linkage.n_agents(), "disturbances")?;
        let ring = budget::delay_ring_bytes(cfg.disturbances.broadcast_delay_s, cfg.dt, linkage.n_joints());
        budget::check_bytes("disturbances.broadcast_delay_s", ring, budget::DEFAULT_MEMORY_BUDGET_MB)?;
        if let StartConfig::Random { center, size_m } = &cfg.start {
            require_non_negative("start.size_m[0]", size_m[0])?;
            require_non_negative("start.size_m[1]", size_m[1])?;
            if center.is_some_and(|c| c.iter().any(|v| !v.is_finite())) {
                return Err(ConfigError::new("start.center", "must be finite"));
            }
        }
        let schedule = match &cfg.schedule {
            ScheduleConfig::Policy { model } => {
                check_policy(&cfg, model)?;
                None
            }
            other => Some(Schedule::new(other, linkage.n_joints())?),
        };
        let course = matches!(cfg.gallery, GalleryConfig::Paper {}).then(Course::paper);
        let gallery = match &course {
            Some(c) => c.gallery.clone(),
            None => build_gallery(&cfg.gallery)?,
        };
        cfg.communication.validate()?;
        require_positive("metrics.formation_tolerance_m", cfg.metrics.formation_tolerance_m)?;
        require_non_negative("metrics.settle_s", cfg.metrics.settle_s)?;
        Ok(Self { cfg, linkage, schedule, gallery, course })
    }

    /// The config.
    pub fn config(&self) -> &ScenarioConfig {
        &self.cfg
    }

    /// The path of the policy that flies this scenario, if a policy does (see
    /// [`ScheduleConfig::Policy`]).
    pub fn policy_model(&self) -> Option<&str> {
        match &self.cfg.schedule {
            ScheduleConfig::Policy { model } => Some(model),
            _ => None,
        }
    }

    /// The linkage.
    pub fn linkage(&self) -> &Linkage {
        &self.linkage
    }

    /// The gallery.
    pub fn gallery(&self) -> &Gallery {
        &self.gallery
    }

    /// Communication figures for this scenario's linkage.
    pub fn communication(&self) -> Communication {
        let l = &self.linkage;
        Communication::new(l.k(), l.n_agents(), l.max_link_size(), &self.cfg.communication)
    }

    fn schedule(&self) -> &Schedule {
        self.schedule.as_ref().expect("a policy's scenario is flown by plan::policy::OnnxPolicy::fly_scenario")
    }

    /// Initial positions: on the t = 0 placeholders, or drawn from the start rectangle.
    ///
    /// # Panics
    /// For a policy's scenario (see [`policy_model`](Self::policy_model)).
    pub fn initial_positions(&self, rng: &mut StdRng) -> Vec<Vec2> {
        let l = &self.linkage;
        let mut reference = Reference::straight(l.n_joints());
        self.schedule().reference(0.0, &mut reference);
        let mut frames = vec![Default::default(); l.k()];
        let mut p = vec![Vec2::zeros(); l.n_agents()];
        l.link_frames(&reference.pose(), &reference.theta, &mut frames);
        l.placeholders_from_frames(&frames, &mut p);
        if let StartConfig::Random { center, size_m } = &self.cfg.start {
            let c = center.map_or_else(|| p.iter().sum::<Vec2>() / p.len() as f64, |c| Vec2::new(c[0], c[1]));
            for q in p.iter_mut() {
                let (a, b): (f64, f64) = (rng.random(), rng.random());
                *q = c + Vec2::new((a - 0.5) * size_m[0], (b - 0.5) * size_m[1]);
            }
        }
        p
    }

    /// Runs the whole scenario.
    ///
    /// # Panics
    /// For a policy's scenario, which `plan::policy::OnnxPolicy::fly_scenario` flies.
    pub fn run(&self) -> Trajectory {
        let cfg = &self.cfg;
        let l = &self.linkage;
        let (n, k, nj) = (l.n_agents(), l.k(), l.n_joints());
        let steps = cfg.steps();
        let samples = steps + 1;
        let mut rng = StdRng::seed_from_u64(cfg.seed);
        let mut positions = self.initial_positions(&mut rng);
        let mut ctrl = Controller::new(l.clone(), cfg.controller.clone(), &positions);
        let mut tr = Trajectory::with_capacity(n, k, samples);
        let (mut now, mut next) = (Reference::straight(nj), Reference::straight(nj));
        let mut u = vec![Vec2::zeros(); n];
        let mut clear = vec![0.0; n];
        let mut dist = Disturbances::new(cfg.disturbances.clone(), n, k, nj, cfg.dt);
        let mut robots = Robots::new(cfg.agents.robot_model(), n);
        let schedule = self.schedule();
        schedule.reference(0.0, &mut now);
        schedule.reference(cfg.dt, &mut next);
        dist.reset(&now.theta);
        // Unicycles start facing the reference's direction of travel.
        let heading = (next.position - now.position).y.atan2((next.position - now.position).x);
        robots.reset(&positions, heading);
        for i in 0..samples {
            let t = i as f64 * cfg.dt;
            schedule.reference(t, &mut now);
            schedule.reference(t + cfg.dt, &mut next);
            let desired = now.pose();
            let sensed = dist.sense(t, &positions, &now.theta, &mut rng);
            ctrl.step(&sensed, &desired, &now.theta, &next.pose(), &next.theta, cfg.dt, &mut u);
            let min_clear = self.gallery.clearances(&positions, cfg.agents.radius_m, &mut clear);
            tr.record(t, &positions, &ctrl, &desired, &now.theta, &clear, min_clear, cfg.agents.radius_m);
            tr.record_course(self.course.as_ref(), &positions);
            if i < steps {
                dist.apply(t, &mut u, &mut rng);
                robots.advance(&mut positions, &mut u, cfg.dt);
            }
        }
        tr.metrics = Some(self.metrics(&tr));
        tr
    }

    /// The summary of a run recorded as `tr`.
    pub(crate) fn metrics(&self, tr: &Trajectory) -> Metrics {
        let cfg = &self.cfg;
        let tol = cfg.metrics.formation_tolerance_m;
        let settled = |t: f64| t >= cfg.metrics.settle_s - 1e-9;
        let max_where = |v: &[f64], keep: &dyn Fn(usize) -> bool| {
            v.iter().enumerate().filter(|(i, _)| keep(*i)).map(|(_, x)| x.abs()).fold(0.0, f64::max)
        };
        let after = |i: usize| settled(tr.t[i]);
        let nj = self.linkage.n_joints().max(1);
        // Samples whose commanded shape differs from the one before.
        let shapes = tr.theta_desired.chunks(nj);
        let reconfigurations = shapes.clone().zip(shapes.skip(1)).filter(|(a, b)| a != b).count();
        let joint_err: Vec<f64> = tr.theta_real.iter().zip(&tr.theta_desired).map(|(r, d)| wrap_angle(r - d)).collect();
        let formation_time_s = match tr.tracking_max.iter().rposition(|&e| e > tol) {
            None => Some(0.0),
            Some(last) if last + 1 < tr.t.len() => Some(tr.t[last + 1]),
            Some(_) => None,
        };
        // The bandwidth figures always compare the linkage with a virtual structure; what the
        // run broadcast and its largest server load depend on the scheme it used.
        let comm = self.communication();
        let vs = cfg.controller.mode == FitMode::VirtualStructure;
        let per_reconfig = if vs { comm.bits_per_reconfig_vs } else { comm.bits_per_reconfig_linkage };
        Metrics {
            steps: tr.t.len() - 1,
            formation_time_s,
            tracking_error_max_m: max_where(&tr.tracking_max, &|_| true),
            tracking_error_max_after_settle_m: max_where(&tr.tracking_max, &after),
            tracking_error_final_m: *tr.tracking_max.last().unwrap_or(&0.0),
            attitude_error_max_after_settle_deg: max_where(&tr.attitude_error, &after).to_degrees(),
            joint_error_max_after_settle_deg: max_where(&joint_err, &|i| after(i / nj)).to_degrees(),
            min_clearance_m: tr.min_clearance.iter().copied().fold(f64::INFINITY, f64::min),
            wall_collisions: tr.wall_collisions.iter().map(|&c| c as u64).sum(),
            agent_collisions: tr.agent_collisions.iter().map(|&c| c as u64).sum(),
            collision_steps: tr.wall_collisions.iter().zip(&tr.agent_collisions).filter(|(a, b)| **a + **b > 0).count(),
            lead_limited_steps: tr.lead_limited.iter().filter(|&&b| b).count(),
            reconfigurations,
            bits_broadcast: reconfigurations as u64 * per_reconfig,
            max_server_load: if vs { comm.vs_server_load } else { comm.linkage_server_load },
            dof: self.linkage.dof(),
            communication: comm,
        }
    }
}

/// Summary figures of one run.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Metrics {
    /// Simulator steps.
    pub steps: usize,
    /// Earliest time after which the max tracking error stays within tolerance (s); `None`
    /// if it never settles.
    pub formation_time_s: Option<f64>,
    /// Largest agent-to-placeholder distance over the run (m).
    pub tracking_error_max_m: f64,
    /// Same, after `metrics.settle_s` (m).
    pub tracking_error_max_after_settle_m: f64,
    /// At the last step (m).
    pub tracking_error_final_m: f64,
    /// Largest |ψ̂ − ψ_d| after settling (deg).
    pub attitude_error_max_after_settle_deg: f64,
    /// Largest |θ_r − θ_d| after settling (deg).
    pub joint_error_max_after_settle_deg: f64,
    /// Smallest agent-to-wall clearance (m); +∞ without walls.
    pub min_clearance_m: f64,
    /// Sum over steps of agents touching a wall.
    pub wall_collisions: u64,
    /// Sum over steps of overlapping agent pairs.
    pub agent_collisions: u64,
    /// Steps with any collision.
    pub collision_steps: usize,
    /// Steps in which formation feedback held the reference back.
    pub lead_limited_steps: usize,
    /// Control periods in which the commanded shape changed.
    pub reconfigurations: usize,
    /// Bits broadcast for those reconfigurations by the scheme in use.
    pub bits_broadcast: u64,
    /// Largest per-server load of the scheme in use (agents).
    pub max_server_load: usize,
    /// Degrees of freedom, 3 + (k − 1).
    pub dof: usize,
    /// Bandwidth figures.
    pub communication: Communication,
}

/// Per-step records of a run, flat row-major arrays (time first).
#[derive(Clone, Debug, Default)]
pub struct Trajectory {
    /// Agents N.
    pub n: usize,
    /// Links k.
    pub k: usize,
    /// Time (s) `[T]`.
    pub t: Vec<f64>,
    /// Agent positions (m) `[T, N, 2]`.
    pub positions: Vec<f64>,
    /// Placeholders (m) `[T, N, 2]`.
    pub placeholders: Vec<f64>,
    /// Desired linkage pose x, y (m), ψ (rad) `[T, 3]`.
    pub pose_desired: Vec<f64>,
    /// Commanded linkage pose `[T, 3]`.
    pub pose_commanded: Vec<f64>,
    /// Fitted linkage pose `[T, 3]`.
    pub pose_fitted: Vec<f64>,
    /// Fitted chain frames `[T, k, 3]`.
    pub link_frames: Vec<f64>,
    /// θ_d (rad) `[T, k − 1]`.
    pub theta_desired: Vec<f64>,
    /// θ_r (rad) `[T, k − 1]`.
    pub theta_real: Vec<f64>,
    /// Max agent-to-placeholder distance (m) `[T]`.
    pub tracking_max: Vec<f64>,
    /// Mean agent-to-placeholder distance (m) `[T]`.
    pub tracking_mean: Vec<f64>,
    /// The planner's commanded shape (`theta_desired`) fitted rigidly onto the agents: its
    /// largest residual `[T]` (m). The shape's error, whatever the pose's.
    pub formation_error: Vec<f64>,
    /// ψ̂ − ψ_d wrapped (rad) `[T]`.
    pub attitude_error: Vec<f64>,
    /// Per-agent clearance (m) `[T, N]`.
    pub clearance: Vec<f64>,
    /// Min clearance (m) `[T]`.
    pub min_clearance: Vec<f64>,
    /// Agents touching a wall `[T]`.
    pub wall_collisions: Vec<u32>,
    /// Overlapping agent pairs `[T]`.
    pub agent_collisions: Vec<u32>,
    /// Formation feedback active `[T]`.
    pub lead_limited: Vec<bool>,
    /// The formation's width across the course's centre line, the spread of the agents'
    /// lateral offsets (m) `[T]`; NaN without a course (a scenario has one on the paper's gallery).
    pub coverage: Vec<f64>,
    /// Agents past the course's exit `[T]`; 0 without a course.
    pub past_exit: Vec<u32>,
    /// Run summary.
    pub metrics: Option<Metrics>,
}

impl Trajectory {
    pub(crate) fn with_capacity(n: usize, k: usize, samples: usize) -> Self {
        let v = |per: usize| Vec::with_capacity(samples * per);
        Self {
            n,
            k,
            t: v(1),
            positions: v(2 * n),
            placeholders: v(2 * n),
            pose_desired: v(3),
            pose_commanded: v(3),
            pose_fitted: v(3),
            link_frames: v(3 * k),
            theta_desired: v(k - 1),
            theta_real: v(k - 1),
            tracking_max: v(1),
            tracking_mean: v(1),
            formation_error: v(1),
            attitude_error: v(1),
            clearance: v(n),
            min_clearance: v(1),
            wall_collisions: Vec::with_capacity(samples),
            agent_collisions: Vec::with_capacity(samples),
            lead_limited: Vec::with_capacity(samples),
            coverage: v(1),
            past_exit: Vec::with_capacity(samples),
            metrics: None,
        }
    }

    #[allow(clippy::too_many_arguments)]
    pub(crate) fn record(
        &mut self,
        t: f64,
        positions: &[Vec2],
        ctrl: &Controller,
        desired: &Pose2,
        theta_desired: &[f64],
        clearance: &[f64],
        min_clearance: f64,
        radius: f64,
    ) {
        self.t.push(t);
        let (mut emax, mut esum) = (0.0f64, 0.0);
        for (p, d) in positions.iter().zip(ctrl.placeholders()) {
            self.positions.extend([p.x, p.y]);
            self.placeholders.extend([d.x, d.y]);
            let e = (p - d).norm();
            emax = emax.max(e);
            esum += e;
        }
        self.tracking_max.push(emax);
        self.tracking_mean.push(esum / positions.len() as f64);
        self.formation_error.push(formation_error(ctrl, theta_desired, positions));
        let (c, f) = (ctrl.commanded_pose(), ctrl.fitted_pose());
        self.pose_desired.extend([desired.x, desired.y, desired.theta()]);
        self.pose_commanded.extend([c.x, c.y, c.theta()]);
        self.pose_fitted.extend([f.x, f.y, f.theta()]);
        self.attitude_error.push(desired.angle_to(&f));
        for fr in ctrl.link_frames() {
            self.link_frames.extend([fr.x, fr.y, fr.theta()]);
        }
        self.theta_desired.extend_from_slice(theta_desired);
        self.theta_real.extend((0..theta_desired.len()).map(|j| ctrl.theta_real(j)));
        self.clearance.extend_from_slice(clearance);
        self.min_clearance.push(min_clearance);
        self.wall_collisions.push(clearance.iter().filter(|&&c| c < 0.0).count() as u32);
        self.agent_collisions.push(agent_collisions(positions, radius) as u32);
        self.lead_limited.push(ctrl.lead_limited());
    }

    /// Records where `positions` are on `course`, if there is one.
    pub(crate) fn record_course(&mut self, course: Option<&Course>, positions: &[Vec2]) {
        let Some(c) = course else {
            self.coverage.push(f64::NAN);
            self.past_exit.push(0);
            return;
        };
        let at = c.place(positions);
        self.coverage.push(at.width);
        self.past_exit.push(at.past_exit as u32);
    }
}

/// The paper's scenarios, shipped with the crate, then its gallery flown by the shipped learned
/// planner: `(name, TOML text)`.
pub const BUILTIN_SCENARIOS: [(&str, &str); 6] = [
    ("circle_9", include_str!("../configs/scenarios/circle_9.toml")),
    ("gallery_2link", include_str!("../configs/scenarios/gallery_2link.toml")),
    ("circle_5", include_str!("../configs/scenarios/circle_5.toml")),
    ("gallery_3link", include_str!("../configs/scenarios/gallery_3link.toml")),
    ("gallery_virtual_structure", include_str!("../configs/scenarios/gallery_virtual_structure.toml")),
    ("gallery_learned", include_str!("../configs/scenarios/gallery_learned.toml")),
];

/// Loads a built-in scenario by name.
pub fn builtin(name: &str) -> Result<ScenarioConfig> {
    let (_, text) = BUILTIN_SCENARIOS.iter().find(|(n, _)| *n == name).ok_or_else(|| {
        let names: Vec<&str> = BUILTIN_SCENARIOS.iter().map(|(n, _)| *n).collect();
        ConfigError::new("scenario", format!("no built-in scenario '{name}'; choose one of {names:?}"))
    })?;
    ScenarioConfig::from_toml(text)
}

/// What a policy's scenario must leave to the env: a course with a centre line (the paper's)
/// and the env's start.
fn check_policy(cfg: &ScenarioConfig, model: &str) -> Result<()> {
    if model.is_empty() {
        return Err(ConfigError::new("schedule.model", "needs the path of a graph written by `vl-gym export`"));
    }
    if !matches!(cfg.gallery, GalleryConfig::Paper {}) {
        return Err(ConfigError::new(
            "gallery",
            "a policy flies a course with a centre line: set kind = \"paper\" (for a course of your own, fly the env: vl_gym.policy.rust_flight)",
        ));
    }
    if !matches!(cfg.start, StartConfig::Formation {}) {
        return Err(ConfigError::new("start", "a policy starts where its env does: leave kind = \"formation\""));
    }
    Ok(())
}

/// The largest residual of the shape `theta` (the linkage's placeholders for it) fitted rigidly
/// onto `positions` (m).
fn formation_error(ctrl: &Controller, theta: &[f64], positions: &[Vec2]) -> f64 {
    let l = ctrl.linkage();
    let mut frames = vec![Pose2::IDENTITY; l.k()];
    let mut shape = vec![Vec2::zeros(); l.n_agents()];
    l.link_frames(&Pose2::IDENTITY, theta, &mut frames);
    l.placeholders_from_frames(&frames, &mut shape);
    let Some(fit) = rigid_fit_by(shape.len(), |i| (shape[i], positions[i], 1.0)) else { return 0.0 };
    shape.iter().zip(positions).map(|(q, p)| (fit.apply(*q) - p).norm()).fold(0.0, f64::max)
}
