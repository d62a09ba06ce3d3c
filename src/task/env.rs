//! ONE gallery RL episode: the policy schedules what the paper's Eqs. 13–15 hard-code — the
//! formation's trajectory, heading and joint angles — through an obstacle gallery.
//!
//! Each env step holds the action for `frame_skip` simulator steps. The action (float32 in
//! [−1, 1]) is [`ACTION`](crate::task::spec::ACTION): forward speed, lateral speed, heading
//! rate and a rate per joint, scaled to the configured limits and integrated into the
//! reference (position of the tip, heading h, joint angles θ clamped to [θ_min, 180°]); the
//! attitude follows Eq. (14). When the agents cannot follow (the controller holds the linkage
//! back, §3.3's formation feedback), the reference waits where it was held, so it never leads
//! the fitted formation by more than `controller.max_lead_m`. The observation and info rows are written as
//! [`spec`](crate::task::spec) lays them out, from the [`Readings`] of the step.
//!
//! This file knows nothing of batching or Python: it writes into slices it is given.

use crate::error::{ConfigError, Result};
use crate::sim::agents::{RobotModel, Robots};
use crate::sim::controller::Controller;
use crate::sim::disturbances::Disturbances;
use crate::sim::geometry::{Pose2, Vec2, wrap_angle};
use crate::sim::linkage::Linkage;
use crate::sim::schedules::attitude_from_heading;
use crate::task::config::{EnvConfig, RandomizeConfig};
use crate::task::lanes::{self, Kinematics};
use crate::task::spec::{Command, EnvSpec, Readings, RewardTerms};
use crate::world::build::CourseSource;
use crate::world::config::CourseConfig;
use crate::world::course::{Course, Placement};
use crate::world::gallery::{agent_collisions, first_overlap};
use crate::world::generator::Footprint;
use rand::{RngExt, SeedableRng, rngs::StdRng};
use rand_distr::{Distribution, StandardNormal};
use std::f64::consts::PI;
use std::sync::Arc;

pub use crate::task::spec::INFO_KEYS;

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

/// Why a step was refused; nothing changed.
#[derive(Clone, Debug, PartialEq)]
pub enum StepError {
    /// The action is malformed: names the entry and what is wrong.
    BadAction(String),
    /// The episode has not started or has ended: reset first.
    ResetNeeded(String),
}

impl std::fmt::Display for StepError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::BadAction(m) | Self::ResetNeeded(m) => f.write_str(m),
        }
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
    /// The formation straight (every joint at 180°), its tip at `position`, facing `heading`.
    fn straight(position: Vec2, heading: f64, n_joints: usize) -> Self {
        Self { position, heading, theta: vec![PI; n_joints] }
    }

    fn pose(&self) -> Pose2 {
        Pose2::new(self.position.x, self.position.y, attitude_from_heading(self.heading, &self.theta))
    }
}

/// Agents touching a wall, overlapping pairs, and the smallest clearance (m, read up to the
/// gallery's query reach).
#[derive(Clone, Copy, Debug)]
struct Contacts {
    wall: usize,
    pair: usize,
    min_clear: f64,
}

/// How an env step (or a reset) ended, as its observation and info report it.
struct StepEnd {
    success: bool,
    contacts: Contacts,
    /// Largest tracking error over the step (m).
    tracking: f64,
    /// Formation width across the centre line (m).
    coverage: f64,
    reward: RewardTerms,
}

/// What every env of one config shares, read-only: the validated config, its linkage, its
/// interface and where its courses come from. Built without an env (e.g. to read the spec).
#[derive(Debug)]
pub struct Task {
    /// The config.
    pub cfg: EnvConfig,
    /// The formation.
    pub linkage: Linkage,
    /// The observation, info and action layout.
    pub spec: EnvSpec,
    /// The configured courses.
    pub courses: CourseSource,
    /// θ_min (rad).
    pub theta_min: f64,
    /// Half-span at θ_min plus the agent radius: the narrowest half-corridor it fits (m).
    pub passable_half_width: f64,
    /// The formation folded at θ_min, as the random galleries leave room for it.
    pub footprint: Footprint,
    /// Single integrators, nothing disturbed or randomised: the simulator steps keep the
    /// agents in their lanes through an env step (see [`crate::task::lanes`]).
    pub undisturbed: bool,
    /// The cross-lines the stations read and each one's station (`SensingConfig::cross_lines`).
    pub cross_lines: (Vec<f64>, Vec<usize>),
}

impl Task {
    /// Validates `cfg`; a fixed course (and explicit walls) is built here, once.
    pub fn new(cfg: EnvConfig) -> Result<Self> {
        let linkage = cfg.validate()?;
        let theta_min = cfg.limits.theta_min_deg.to_radians();
        let passable_half_width = half_span(&linkage, theta_min) + cfg.agents.radius_m;
        let footprint = Footprint {
            half_width_m: passable_half_width,
            length_m: length_along(&linkage, theta_min) + 2.0 * cfg.agents.radius_m,
        };
        let start = placeholders(&linkage, &Reference::straight(Vec2::zeros(), 0.0, linkage.n_joints()));
        if let Some((i, j)) = first_overlap(&start, cfg.agents.radius_m) {
            return Err(ConfigError::new(
                "agents.radius_m",
                format!(
                    "agents {i} and {j} start {:.3} m apart, closer than two radii ({} m): every episode would collide at its first step",
                    (start[i] - start[j]).norm(),
                    2.0 * cfg.agents.radius_m
                ),
            ));
        }
        let courses = CourseSource::new(&cfg.gallery, &footprint)?;
        let spec = EnvSpec::new(&cfg, linkage.n_joints());
        let undisturbed = cfg.agents.robot_model() == RobotModel::SingleIntegrator
            && cfg.disturbances.is_off()
            && cfg.randomize == RandomizeConfig::default();
        let cross_lines = cfg.sensing.cross_lines();
        let task =
            Self { cfg, linkage, spec, courses, theta_min, passable_half_width, footprint, undisturbed, cross_lines };
        task.check_start(&task.courses)?;
        Ok(task)
    }

    /// A course config for single episodes, validated (fixed ones built) for this formation.
    pub fn course_source(&self, cfg: &CourseConfig) -> Result<CourseSource> {
        let source = CourseSource::new(cfg, &self.footprint)?;
        self.check_start(&source)?;
        Ok(source)
    }

    /// A fixed course must leave the formation room at its start (random ones are made so).
    fn check_start(&self, source: &CourseSource) -> Result<()> {
        let CourseSource::Fixed(course) = source else { return Ok(()) };
        let (position, heading) = course.point_at(course.start_s);
        let at = placeholders(&self.linkage, &Reference::straight(position, heading, self.linkage.n_joints()));
        let radius = self.cfg.agents.radius_m;
        // The query the episode's collisions use, so that the two agree.
        let mut clearance = vec![0.0; at.len()];
        course.gallery.clearances_capped(&at, radius, &mut clearance);
        match at.iter().zip(&clearance).enumerate().find(|(_, (_, c))| **c <= 0.0) {
            Some((i, (p, c))) => Err(ConfigError::new(
                "gallery",
                format!(
                    "the formation does not fit at the start (arc length {}, θ = 180°): agent {i} at ({:.3}, {:.3}) has clearance {c:.3} m (radius {radius} m; a wall through the start, or a wall's solid side reversed?)",
                    course.start_s, p.x, p.y,
                ),
            )),
            None => Ok(()),
        }
    }

    /// The formation's half-span across its heading at joint angle θ₁ = `theta` (m).
    pub fn half_span(&self, theta: f64) -> f64 {
        half_span(&self.linkage, theta)
    }

    /// The time limit of an episode on `course` (env steps): `max_episode_steps`, or
    /// `time_per_metre_s` for each metre from start to exit.
    pub fn time_limit(&self, course: &Course) -> usize {
        let metres = course.exit_s - course.start_s;
        // Less a nanosecond, so that a whole number of steps is not rounded up by one.
        let steps = self.cfg.time_per_metre_s * metres / self.spec.env_step_s - 1e-9;
        self.cfg.max_episode_steps.unwrap_or(steps.ceil().max(1.0) as usize)
    }
}

/// One gallery episode at a time.
#[derive(Debug)]
pub struct GalleryEnv {
    task: Arc<Task>,
    course: Arc<Course>,
    ctrl: Controller,
    /// The agents' robot model and its state.
    robots: Robots,
    /// This episode's disturbances and faults (the config's, with `randomize`'s draws).
    dist: Disturbances,
    rng: StdRng,
    positions: Vec<Vec2>,
    u: Vec<Vec2>,
    clearance: Vec<f64>,
    /// Each station's reading, and each of the task's cross-lines' (`Task::cross_lines`).
    rays: Vec<(f64, f64)>,
    line_rays: Vec<(f64, f64)>,
    exits: Vec<(f64, f64)>,
    reference: Reference,
    theta_start: Vec<f64>,
    prev_action: Vec<f32>,
    action: Vec<f32>,
    /// What the last action commands.
    cmd: Command,
    steps: usize,
    /// This episode's time limit (env steps).
    max_steps: usize,
    mean_s: f64,
    bits: f64,
    needs_reset: bool,
}

impl GalleryEnv {
    /// Validates `cfg` and builds an env seeded with `seed` (from entropy if `None`).
    /// Call [`reset`](Self::reset) before stepping.
    pub fn new(cfg: EnvConfig, seed: Option<u64>) -> Result<Self> {
        Ok(Self::with_task(Arc::new(Task::new(cfg)?), seed))
    }

    /// A fresh env of a shared task, seeded with `seed` (from entropy if `None`). Call
    /// [`reset`](Self::reset) before stepping.
    pub fn with_task(task: Arc<Task>, seed: Option<u64>) -> Self {
        let (n, nj) = (task.linkage.n_agents(), task.linkage.n_joints());
        let positions = vec![Vec2::zeros(); n];
        let reference = Reference { position: Vec2::zeros(), heading: 0.0, theta: vec![PI; nj] };
        let act_dim = task.spec.action_dim();
        // Until the first reset, the fixed course or (a placeholder) the paper's.
        let course = match &task.courses {
            CourseSource::Fixed(c) => c.clone(),
            CourseSource::Pool(_) | CourseSource::Random(..) => Arc::new(Course::paper()),
        };
        Self {
            ctrl: Controller::new(task.linkage.clone(), task.cfg.controller.clone(), &positions),
            robots: Robots::new(task.cfg.agents.robot_model(), n),
            dist: Disturbances::new(task.cfg.disturbances.clone(), n, task.linkage.k(), nj, task.cfg.dt),
            rng: StdRng::seed_from_u64(seed.unwrap_or_else(rand::random)),
            u: positions.clone(),
            clearance: vec![0.0; n],
            rays: vec![(0.0, 0.0); task.spec.stations_m.len()],
            line_rays: vec![(0.0, 0.0); task.cross_lines.0.len()],
            exits: vec![(0.0, 0.0); task.cross_lines.0.len()],
            theta_start: reference.theta.clone(),
            reference,
            positions,
            prev_action: vec![0.0; act_dim],
            action: vec![0.0; act_dim],
            cmd: Command::new(nj),
            steps: 0,
            max_steps: 0,
            mean_s: 0.0,
            bits: 0.0,
            needs_reset: true,
            course,
            task,
        }
    }

    /// Whether the formation feedback held the linkage back in the last simulator step.
    pub fn lead_limited(&self) -> bool {
        self.ctrl.lead_limited()
    }

    /// What this env shares with the others of its config.
    pub fn task(&self) -> &Arc<Task> {
        &self.task
    }

    /// The config.
    pub fn config(&self) -> &EnvConfig {
        &self.task.cfg
    }

    /// The observation, info and action layout.
    pub fn spec(&self) -> &EnvSpec {
        &self.task.spec
    }

    /// The current episode's course.
    pub fn course(&self) -> &Course {
        &self.course
    }

    /// The linkage.
    pub fn linkage(&self) -> &Linkage {
        &self.task.linkage
    }

    /// Agent positions (m).
    pub fn positions(&self) -> &[Vec2] {
        &self.positions
    }

    /// Placeholders of the last control period (m).
    pub fn placeholders(&self) -> &[Vec2] {
        self.ctrl.placeholders()
    }

    /// The formation controller (its fitted and commanded poses, link frames, θ_r).
    pub fn controller(&self) -> &Controller {
        &self.ctrl
    }

    /// The reference pose the controller tracks: the tip, its attitude by Eq. (14).
    pub fn reference_pose(&self) -> Pose2 {
        self.reference.pose()
    }

    /// The reference's tip position (m) and heading (rad).
    pub fn reference(&self) -> (Vec2, f64) {
        (self.reference.position, self.reference.heading)
    }

    /// Commanded joint angles (rad).
    pub fn theta(&self) -> &[f64] {
        &self.reference.theta
    }

    /// Env steps taken this episode.
    pub fn elapsed_steps(&self) -> usize {
        self.steps
    }

    /// This episode's time limit (env steps).
    pub fn max_steps(&self) -> usize {
        self.max_steps
    }

    /// Action dimension (see [`ACTION`](crate::task::spec::ACTION)).
    pub fn action_dim(&self) -> usize {
        self.task.spec.action_dim()
    }

    /// Observation dimension.
    pub fn observation_dim(&self) -> usize {
        self.task.spec.observation_dim()
    }

    /// Starts an episode. `seed` reseeds the env's RNG; `course` replaces the configured
    /// courses for this episode only (random ones draw from the reseeded RNG). Writes the
    /// first observation and info.
    pub fn reset(&mut self, seed: Option<u64>, course: Option<&CourseSource>, obs: &mut [f32], info: &mut [f64]) {
        if let Some(s) = seed {
            self.rng = StdRng::seed_from_u64(s);
        }
        course.unwrap_or(&self.task.courses).draw_into(&mut self.rng, &mut self.course);
        // In place: an env's state stays where it is in memory from episode to episode.
        let (start, heading) = self.course.point_at(self.course.start_s);
        (self.reference.position, self.reference.heading) = (start, heading);
        self.reference.theta.fill(PI);
        placeholders_into(&self.task.linkage, &self.reference, &mut self.positions);
        // The agents start at their placeholders (kept in `u` until the controller has them),
        // scattered by the start noise.
        self.u.copy_from_slice(&self.positions);
        let noise = self.task.cfg.start_noise_m;
        if noise > 0.0 {
            for p in self.positions.iter_mut() {
                let (a, b): (f64, f64) = (StandardNormal.sample(&mut self.rng), StandardNormal.sample(&mut self.rng));
                *p += noise * Vec2::new(a, b);
            }
        }
        let randomize = &self.task.cfg.randomize;
        if let Some([lo, hi]) = randomize.disturbance_scale {
            self.dist.draw_scaled(lo, hi, &mut self.rng);
        }
        if let Some([lo, hi]) = randomize.noise_std_mps {
            self.dist.set_velocity_noise(if hi > lo { self.rng.random_range(lo..=hi) } else { lo });
        }
        if let Some([lo, hi]) = randomize.speed_limit_mps {
            self.dist.set_speed_limit(Some(if hi > lo { self.rng.random_range(lo..=hi) } else { lo }));
        }
        self.dist.reset(&self.reference.theta);
        self.robots.reset(&self.positions, heading);
        self.ctrl.reset(&self.positions, &self.u);
        self.ctrl.fit(&self.positions, &self.reference.theta);
        self.prev_action.iter_mut().for_each(|a| *a = 0.0);
        self.steps = 0;
        self.max_steps = self.task.time_limit(&self.course);
        self.bits = 0.0;
        let at = self.course.place(&self.positions);
        self.mean_s = at.mean_s;
        self.needs_reset = false;
        let end = StepEnd {
            success: false,
            contacts: self.collisions(),
            tracking: self.tracking_now(),
            coverage: at.width,
            reward: RewardTerms::default(),
        };
        self.write(obs, info, &end);
    }

    /// One env step: checks the action (every entry finite; values outside [−1, 1] are
    /// clipped), runs `frame_skip` simulator steps, writes observation and info. On a refused
    /// step nothing changes.
    pub fn step(
        &mut self,
        action: &[f32],
        obs: &mut [f32],
        info: &mut [f64],
    ) -> std::result::Result<StepOutcome, StepError> {
        self.begin_step(action)?;
        let (task, k) = self.kinematics();
        let tracking = lanes::periods_one(task, k);
        Ok(self.finish_step(tracking, obs, info))
    }

    /// Checks and takes an action (see [`step`](Self::step)): decodes what it commands.
    pub(crate) fn begin_step(&mut self, action: &[f32]) -> std::result::Result<(), StepError> {
        check_action(action, self.action_dim())?;
        if self.needs_reset {
            return Err(StepError::ResetNeeded(
                "step() called before reset() or after the episode ended; call reset()".into(),
            ));
        }
        for (a, &x) in self.action.iter_mut().zip(action) {
            *a = x.clamp(-1.0, 1.0);
        }
        self.task.spec.decode_action(&self.action, &mut self.cmd);
        self.theta_start.copy_from_slice(&self.reference.theta);
        Ok(())
    }

    /// The task and the state an env step's simulator steps read and change (see
    /// [`crate::task::lanes`]).
    pub(crate) fn kinematics(&mut self) -> (&Task, Kinematics<'_>) {
        let k = Kinematics {
            positions: &mut self.positions,
            u: &mut self.u,
            ctrl: &mut self.ctrl,
            dist: &mut self.dist,
            robots: &mut self.robots,
            rng: &mut self.rng,
            position: &mut self.reference.position,
            heading: &mut self.reference.heading,
            theta: &mut self.reference.theta,
            cmd: &self.cmd,
            periods_done: self.steps * self.task.cfg.frame_skip,
        };
        (&self.task, k)
    }

    /// Ends an env step after its simulator steps (`tracking`: their largest tracking error,
    /// m): collisions, progress, reward and the end of the episode; writes observation and info.
    pub(crate) fn finish_step(&mut self, tracking: f64, obs: &mut [f32], info: &mut [f64]) -> StepOutcome {
        let cfg = &self.task.cfg;
        self.steps += 1;
        if self.reference.theta != self.theta_start {
            // One broadcast of the new joint angles to the k link servers.
            self.bits += (self.task.linkage.k() as u64 * cfg.communication.bits_per_coordinate as u64) as f64;
        }
        let contacts = self.collisions();
        let Contacts { wall, pair, min_clear } = contacts;
        let Placement { mean_s, past_exit, width: coverage } = self.course.place(&self.positions);
        let success = past_exit == self.positions.len();
        let cfg = &self.task.cfg;
        let w = &cfg.reward;
        let smooth: f32 = self.action.iter().zip(&self.prev_action).map(|(a, b)| (a - b) * (a - b)).sum::<f32>()
            / self.action.len() as f32;
        let terms = RewardTerms {
            progress: w.progress * (mean_s - self.mean_s),
            coverage: w.coverage * coverage * (mean_s - self.mean_s).max(0.0),
            collision: -w.collision * (wall + pair) as f64,
            clearance: -w.clearance * (w.clearance_margin_m - min_clear).max(0.0),
            tracking: -w.tracking * tracking,
            smoothness: -w.smoothness * smooth as f64,
            success: if success { w.success } else { 0.0 },
        };
        self.mean_s = mean_s;
        self.prev_action.copy_from_slice(&self.action);
        let collided = wall + pair > 0;
        let terminated = success || (collided && cfg.terminate_on_collision);
        let truncated = !terminated && self.steps >= self.max_steps;
        self.needs_reset = terminated || truncated;
        self.write(obs, info, &StepEnd { success, contacts, tracking, coverage, reward: terms });
        StepOutcome { reward: terms.sum(), terminated, truncated }
    }

    fn tracking_now(&self) -> f64 {
        let worst = self.positions.iter().zip(self.ctrl.placeholders()).map(|(p, d)| (p - d).norm_squared());
        worst.fold(0.0, f64::max).sqrt()
    }

    fn collisions(&mut self) -> Contacts {
        let r = self.task.cfg.agents.radius_m;
        let min_clear = self.course.gallery.clearances_capped(&self.positions, r, &mut self.clearance);
        let wall = self.clearance.iter().filter(|&&c| c < 0.0).count();
        Contacts { wall, pair: agent_collisions(&self.positions, r), min_clear }
    }

    /// Unit vector along the reference heading.
    fn heading_dir(&self) -> Vec2 {
        let (s, c) = self.reference.heading.sin_cos();
        Vec2::new(c, s)
    }

    /// Measures what the observation reads (the look-ahead rays, the fitted tip on the
    /// course) and writes the observation and info rows of a step that ended as `end` says.
    fn write(&mut self, obs: &mut [f32], info: &mut [f64], end: &StepEnd) {
        let dir = self.heading_dir();
        let task = &*self.task;
        let (cfg, c) = (&task.cfg, &*self.course);
        let sensing = &cfg.sensing;
        c.gallery.station_rays(
            self.reference.position,
            dir,
            &task.cross_lines.0,
            sensing.max_range_m,
            &mut self.line_rays,
            &mut self.exits,
        );
        // A station reads the run free across all of its cross-lines: the nearest edge each side.
        self.rays.fill((f64::INFINITY, f64::INFINITY));
        for (&(left, right), &k) in self.line_rays.iter().zip(&task.cross_lines.1) {
            let ray = &mut self.rays[k];
            *ray = (ray.0.min(left), ray.1.min(right));
        }
        let fitted = self.ctrl.fitted_pose();
        let tip = c.project(fitted.origin());
        let cmd = self.ctrl.commanded_pose();
        let d = fitted.origin() - cmd.origin();
        let r = Readings {
            theta_min: task.theta_min,
            tip_to_exit: c.exit_s - tip.s,
            tip_lateral: tip.lateral,
            heading_error: wrap_angle(self.reference.heading - tip.heading),
            theta_cmd: &self.reference.theta,
            controller: &self.ctrl,
            pose_error: [dir.x * d.x + dir.y * d.y, -dir.y * d.x + dir.x * d.y, cmd.angle_to(&fitted)],
            tracking: end.tracking,
            rays: &self.rays,
            prev_action: &self.prev_action,
            success: end.success,
            wall_collisions: end.contacts.wall,
            agent_collisions: end.contacts.pair,
            min_clearance: end.contacts.min_clear,
            coverage: end.coverage,
            progress: (self.mean_s - c.start_s) / (c.exit_s - c.start_s),
            bits: self.bits,
            time_s: self.steps as f64 * cfg.frame_skip as f64 * cfg.dt,
            reward: end.reward,
        };
        task.spec.write_info(&r, info);
        task.spec.write_observation(&r, obs);
    }
}

/// Checks an action's length and that every entry is finite.
pub fn check_action(action: &[f32], dim: usize) -> std::result::Result<(), StepError> {
    if action.len() != dim {
        return Err(StepError::BadAction(format!("action has {} entries, expected {dim}", action.len())));
    }
    if let Some(i) = action.iter().position(|a| !a.is_finite()) {
        return Err(StepError::BadAction(format!("action[{i}] is {} (must be finite)", action[i])));
    }
    Ok(())
}

/// The formation's placeholders for `reference` (m).
fn placeholders(linkage: &Linkage, reference: &Reference) -> Vec<Vec2> {
    let mut p = vec![Vec2::zeros(); linkage.n_agents()];
    placeholders_into(linkage, reference, &mut p);
    p
}

/// [`placeholders`] into `out`.
fn placeholders_into(linkage: &Linkage, reference: &Reference, out: &mut [Vec2]) {
    let mut frames = vec![Pose2::IDENTITY; linkage.k()];
    linkage.link_frames(&reference.pose(), &reference.theta, &mut frames);
    linkage.placeholders_from_frames(&frames, out);
}

/// Half-span across the heading of the formation at joint angle θ₁ = `theta`, other joints
/// straight (m): the larger of the two sides of the symmetric arrow.
fn half_span(linkage: &Linkage, theta: f64) -> f64 {
    shape(linkage, theta).iter().map(|q| q.y.abs()).fold(0.0, f64::max)
}

/// The extent along the heading of the formation at first joint angle `theta`, the other
/// joints straight (m, agents' centres).
fn length_along(linkage: &Linkage, theta: f64) -> f64 {
    let p = shape(linkage, theta);
    p.iter().map(|q| q.x).fold(f64::NEG_INFINITY, f64::max) - p.iter().map(|q| q.x).fold(f64::INFINITY, f64::min)
}

/// The agents at first joint angle `theta`, the other joints straight, heading +x from the origin.
fn shape(linkage: &Linkage, theta: f64) -> Vec<Vec2> {
    let nj = linkage.n_joints();
    let mut th = vec![PI; nj];
    if nj > 0 {
        th[0] = theta;
    }
    let mut frames = vec![Pose2::IDENTITY; linkage.k()];
    let mut p = vec![Vec2::zeros(); linkage.n_agents()];
    linkage.link_frames(&Pose2::new(0.0, 0.0, attitude_from_heading(0.0, &th)), &th, &mut frames);
    linkage.placeholders_from_frames(&frames, &mut p);
    p
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env(cfg: EnvConfig) -> (GalleryEnv, Vec<f32>, Vec<f64>) {
        let e = GalleryEnv::new(cfg, Some(3)).unwrap();
        let (o, i) = (vec![0.0; e.observation_dim()], vec![0.0; INFO_KEYS.len()]);
        (e, o, i)
    }

    /// `e`'s action with these values by label, the others 0.
    fn act(e: &GalleryEnv, values: &[(&str, f32)]) -> Vec<f32> {
        e.spec().action_with(values).expect("labels of the action")
    }

    #[test]
    fn dims_and_names_agree() {
        let (e, _, _) = env(EnvConfig::default());
        assert_eq!(e.spec().observation_names().len(), e.observation_dim());
        let (lo, hi) = e.spec().observation_bounds();
        assert_eq!((lo.len(), hi.len()), (e.observation_dim(), e.observation_dim()));
        assert_eq!((e.observation_dim(), e.action_dim()), (30, 4));
        assert!((e.task().half_span(PI) - 0.4).abs() < 1e-12);
        assert!((e.task().half_span(PI / 3.0) - 0.2).abs() < 1e-12);
    }

    #[test]
    fn bad_action_changes_nothing() {
        let (mut e, mut o, mut i) = env(EnvConfig::default());
        e.reset(Some(1), None, &mut o, &mut i);
        let before = (e.positions.clone(), o.clone(), e.steps);
        assert!(e.step(&act(&e, &[("lateral", f32::NAN)]), &mut o, &mut i).is_err());
        assert!(e.step(&act(&e, &[])[1..], &mut o, &mut i).is_err());
        assert_eq!((e.positions.clone(), o.clone(), e.steps), before);
    }

    #[test]
    fn straight_ahead_on_the_paper_gallery_collides_as_a_line() {
        let cfg = EnvConfig { gallery: CourseConfig::Paper {}, ..Default::default() };
        let (mut e, mut o, mut i) = env(cfg);
        e.reset(None, None, &mut o, &mut i);
        let mut out = None;
        for _ in 0..400 {
            let r = e.step(&act(&e, &[("speed", 1.0)]), &mut o, &mut i).unwrap();
            if r.terminated || r.truncated {
                out = Some(r);
                break;
            }
        }
        assert!(out.unwrap().terminated);
        assert!(i[1] > 0.0 && i[0] == 0.0, "ended by a collision, not success");
    }

    #[test]
    fn coverage_is_the_width_across_the_centre_line() {
        let cfg = EnvConfig { gallery: CourseConfig::Paper {}, ..Default::default() };
        let (mut e, mut o, mut i) = env(cfg);
        e.reset(Some(0), None, &mut o, &mut i);
        let cov = INFO_KEYS.iter().position(|&k| k == "coverage").unwrap();
        // At the start the line (theta = 180 deg) lies across the centre line: 0.8 m.
        assert!((i[cov] - 0.8).abs() < 1e-9, "{}", i[cov]);
        // Turning the heading 27 deg on the spot turns the line: 0.8 cos 27 deg across the
        // corridor, though still 0.8 m across its own heading.
        let (turn, stop) = (act(&e, &[("speed", -1.0), ("heading_rate", 1.0)]), act(&e, &[("speed", -1.0)]));
        for _ in 0..6 {
            e.step(&turn, &mut o, &mut i).unwrap();
        }
        for _ in 0..10 {
            e.step(&stop, &mut o, &mut i).unwrap();
        }
        let want = 0.8 * 27f64.to_radians().cos();
        assert!((i[cov] - want).abs() < 1e-3, "{} vs {want}", i[cov]);
    }

    #[test]
    fn the_time_limit_scales_with_the_course() {
        let paper = EnvConfig { gallery: CourseConfig::Paper {}, ..Default::default() };
        let (mut e, mut o, mut i) = env(paper.clone());
        e.reset(Some(0), None, &mut o, &mut i);
        assert_eq!(e.max_steps(), 390, "3.9 m from start to exit at 10 s per metre, 0.1 s steps");
        let long = e.task().course_source(&CourseConfig::Suite { name: "long_course".into() }).unwrap();
        e.reset(Some(0), Some(&long), &mut o, &mut i);
        assert_eq!(e.max_steps(), 1400);
        let (mut e, mut o, mut i) = env(EnvConfig { max_episode_steps: Some(7), ..paper });
        e.reset(Some(0), None, &mut o, &mut i);
        let stop = act(&e, &[("speed", -1.0)]);
        let steps = (1..).find(|_| e.step(&stop, &mut o, &mut i).unwrap().truncated).unwrap();
        assert_eq!(steps, 7);
    }

    #[test]
    fn a_new_random_course_is_built_where_the_last_one_was() {
        let (mut e, mut o, mut i) = env(EnvConfig::default());
        e.reset(Some(0), None, &mut o, &mut i);
        let first = std::ptr::from_ref(e.course());
        let theta = e.reference.theta.as_ptr();
        let o0 = o.clone();
        e.reset(Some(1), None, &mut o, &mut i);
        assert_ne!(o, o0, "another seed draws another course");
        assert!(std::ptr::eq(first, e.course()) && theta == e.reference.theta.as_ptr());
        // The same as a course built afresh.
        let (mut fresh, mut o2, mut i2) = env(EnvConfig::default());
        fresh.reset(Some(1), None, &mut o2, &mut i2);
        assert!(o == o2 && i.iter().zip(&i2).all(|(a, b)| a.to_bits() == b.to_bits()));
    }

    #[test]
    fn a_pool_is_built_once_and_each_episode_draws_from_it() {
        let pool = |size| CourseConfig::Pool { size, seed: 3, random: Default::default() };
        let (mut e, mut o, mut i) = env(EnvConfig { gallery: pool(5), ..Default::default() });
        let CourseSource::Pool(built) = &e.task().courses else { panic!("a pool") };
        assert!(!built.is_built(), "a pool is built when first drawn from, not before");
        let built = built.clone();
        let mut drawn = std::collections::BTreeSet::new();
        for seed in 0..40 {
            e.reset(Some(seed), None, &mut o, &mut i);
            let at = built.members().iter().position(|m| Arc::ptr_eq(m, &e.course)).expect("a member of the pool");
            drawn.insert(at);
        }
        assert_eq!(drawn.len(), 5, "40 episodes draw every member of 5");
        // Member i depends on the seed and i only: a smaller pool is a prefix of a larger one.
        let small = Task::new(EnvConfig { gallery: pool(2), ..Default::default() }).unwrap();
        let CourseSource::Pool(prefix) = &small.courses else { panic!("a pool") };
        let members = built.members();
        for (a, b) in prefix.members().iter().zip(members) {
            assert_eq!(a.centerline(), b.centerline());
        }
        assert_ne!(members[0].centerline(), members[1].centerline());
    }

    #[test]
    fn a_pool_of_no_galleries_or_bad_settings_is_refused_by_key() {
        for (size, difficulty, key) in
            [(0, 0.5, "gallery.size"), (70_000, 0.5, "gallery.size"), (4, 2.0, "gallery.random.difficulty")]
        {
            let random = crate::world::config::RandomGalleryConfig { difficulty, ..Default::default() };
            let err =
                Task::new(EnvConfig { gallery: CourseConfig::Pool { size, seed: 0, random }, ..Default::default() })
                    .unwrap_err();
            assert_eq!(err.key, key, "{err}");
        }
    }

    #[test]
    fn the_reference_waits_for_agents_that_cannot_follow() {
        let disturbances =
            crate::sim::disturbances::DisturbanceConfig { speed_limit_mps: Some(0.1), ..Default::default() };
        let cfg = EnvConfig { gallery: CourseConfig::Paper {}, disturbances, ..Default::default() };
        let max_lead = cfg.controller.max_lead_m;
        let (mut e, mut o, mut i) = env(cfg);
        e.reset(Some(0), None, &mut o, &mut i);
        let start = e.reference.position;
        for _ in 0..30 {
            e.step(&act(&e, &[("speed", 1.0)]), &mut o, &mut i).unwrap();
            let lead = (e.reference.position - e.ctrl.fitted_pose().origin()).norm();
            assert!(lead <= max_lead + 1e-9, "the reference leads the fitted formation by {lead} m");
        }
        // 3 s at the top speed (0.4 m/s) would be 1.2 m; the agents went 0.3 m.
        let went = (e.reference.position - start).norm();
        assert!(went < 0.3 + max_lead, "{went}");
    }

    #[test]
    fn randomized_dynamics_are_drawn_per_episode() {
        use crate::task::config::RandomizeConfig;
        let randomize = RandomizeConfig {
            noise_std_mps: Some([0.0, 0.1]),
            speed_limit_mps: Some([0.05, 0.5]),
            ..Default::default()
        };
        let (mut e, mut o, mut i) = env(EnvConfig { randomize, ..Default::default() });
        let mut draws = Vec::new();
        for seed in 0..4 {
            e.reset(Some(seed), None, &mut o, &mut i);
            let d = e.dist.config();
            draws.push((d.velocity_noise_mps, d.speed_limit_mps.unwrap()));
            assert!((0.0..=0.1).contains(&draws[seed as usize].0) && (0.05..=0.5).contains(&draws[seed as usize].1));
        }
        assert!(draws.windows(2).all(|w| w[0] != w[1]), "{draws:?}");
        e.reset(Some(0), None, &mut o, &mut i);
        let d = e.dist.config();
        assert_eq!((d.velocity_noise_mps, d.speed_limit_mps.unwrap()), draws[0], "the same seed, the same draw");
        // Every fault class scaled per episode from the configured disturbances.
        let disturbances = crate::sim::disturbances::DisturbanceConfig {
            localisation_noise_m: 0.02,
            broadcast_loss_prob: 0.6,
            ..Default::default()
        };
        let randomize = RandomizeConfig { disturbance_scale: Some([0.0, 1.0]), ..Default::default() };
        let (mut e, mut o, mut i) = env(EnvConfig { disturbances, randomize, ..Default::default() });
        let mut draws = Vec::new();
        for seed in [0, 1, 2, 0] {
            e.reset(Some(seed), None, &mut o, &mut i);
            let d = e.dist.config();
            assert!(d.localisation_noise_m <= 0.02 && d.broadcast_loss_prob <= 0.6);
            draws.push((d.localisation_noise_m, d.broadcast_loss_prob));
        }
        assert!(draws[0] != draws[1] && draws[1] != draws[2] && draws[0] == draws[3], "{draws:?}");
        let bad = RandomizeConfig { noise_std_mps: Some([0.2, 0.1]), ..Default::default() };
        assert_eq!(
            GalleryEnv::new(EnvConfig { randomize: bad, ..Default::default() }, None).unwrap_err().key,
            "randomize.noise_std_mps"
        );
    }
}
