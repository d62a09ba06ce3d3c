//! What a planner reads of its task: the observation's columns and the action's entries by
//! name (from the spec, so no planner knows a position), the action scaling, and the
//! formation's half-span against the first joint angle, tabulated once.

use crate::error::{ConfigError, Result};
use crate::task::env::Task;
use crate::task::spec::{ACTION, ActionEntry};
use std::f64::consts::PI;

/// Joint angles tabulated from θ_min to π (the planners choose among them).
pub const THETA_STEPS: usize = 121;
/// Agents trailing their placeholders by up to this much are nominal (m): see [`Layout::follow`].
const LAG_FREE_M: f64 = 0.02;
/// Beyond [`LAG_FREE_M`], the lag over which the speed falls to [`LAG_MIN`] of it (m).
const LAG_SPAN_M: f64 = 0.05;
/// The smallest share of its speed that [`Layout::follow`] leaves a planner.
const LAG_MIN: f64 = 0.25;

/// A task's layout as the planners read it.
#[derive(Clone, Debug)]
pub struct Layout {
    /// Observation length.
    pub obs_dim: usize,
    /// Action length.
    pub act_dim: usize,
    /// Observation columns.
    pub lateral: usize,
    /// See `lateral`.
    pub heading: usize,
    /// See `lateral`.
    pub time: usize,
    /// See `lateral`.
    pub tracking: usize,
    /// Column of each commanded joint angle (normalised to [0, 1]).
    pub theta_cmd: Vec<usize>,
    /// Columns of the free distance left and right at each station.
    pub left: Vec<usize>,
    /// See `left`.
    pub right: Vec<usize>,
    /// The stations (m ahead of the tip; negative: behind).
    pub stations: Vec<f64>,
    /// Action entries.
    pub speed: usize,
    /// See `speed`.
    pub lateral_rate: usize,
    /// See `speed`.
    pub turn: usize,
    /// Action entry of each joint rate.
    pub joint_rate: Vec<usize>,
    /// Forward speed at action −1 and +1 (m/s).
    pub speed_range: (f64, f64),
    /// Lateral speed at action +1 (m/s).
    pub lat_max: f64,
    /// Heading rate at action +1 (rad/s).
    pub turn_max: f64,
    /// Joint rate at action +1 (rad/s).
    pub rate_max: f64,
    /// θ_min (rad).
    pub theta_min: f64,
    /// Duration of one env step (s).
    pub env_dt: f64,
    /// Duration of one simulator step (s).
    pub sim_dt: f64,
    /// Simulator steps per env step.
    pub frame_skip: usize,
    /// Agent radius (m).
    pub radius: f64,
    /// [`THETA_STEPS`] joint angles from θ_min to π (rad).
    pub thetas: Vec<f64>,
    /// The formation's half-span at each of `thetas` (m).
    pub spans: Vec<f64>,
    /// The agent at the arrow's tip (the first link's last).
    pub tip_agent: usize,
}

impl Layout {
    /// The layout of `task`'s spec.
    pub fn new(task: &Task) -> Result<Self> {
        let spec = &task.spec;
        let obs = spec.observation();
        let col = |label: &str| {
            obs.iter().position(|v| v.label == label).ok_or_else(|| {
                ConfigError::new("planner", format!("the observation has no entry {label:?}, which planners read"))
            })
        };
        let by_name = |name: &'static str| obs.iter().enumerate().filter(move |(_, v)| v.name == name).map(|(i, _)| i);
        let act = spec.action();
        let entry = |name: &'static str| act.iter().enumerate().filter(move |(_, v)| v.name == name);
        let first = |name: &'static str| {
            entry(name).map(|(i, v)| (i, v.low, v.high)).next().ok_or_else(|| {
                ConfigError::new("planner", format!("the action has no entry {name:?}, which planners write"))
            })
        };
        let (speed, speed_lo, speed_hi) = first("speed")?;
        let (lateral_rate, _, lat_max) = first("lateral")?;
        let (turn, _, turn_max) = first("heading_rate")?;
        let joint_rate: Vec<usize> = entry("joint_rate").map(|(i, _)| i).collect();
        let joint = ACTION.iter().find(|e| e.name == "joint_rate").expect("the joint rate is an action entry");
        let n = spec.n_joints;
        let theta_cmd = (0..n).map(|j| col(&format!("theta_cmd[{j}]"))).collect::<Result<Vec<_>>>()?;
        let theta_min = task.theta_min;
        // As numpy's linspace: i · step + θ_min, the last one π exactly.
        let step = (PI - theta_min) / (THETA_STEPS - 1) as f64;
        let thetas: Vec<f64> =
            (0..THETA_STEPS).map(|i| if i + 1 == THETA_STEPS { PI } else { i as f64 * step + theta_min }).collect();
        Ok(Self {
            obs_dim: spec.observation_dim(),
            act_dim: spec.action_dim(),
            lateral: col("lateral")?,
            heading: col("heading")?,
            time: col("time")?,
            tracking: col("tracking")?,
            theta_cmd,
            left: by_name("wall_left").collect(),
            right: by_name("wall_right").collect(),
            stations: spec.stations_m.clone(),
            speed,
            lateral_rate,
            turn,
            joint_rate,
            speed_range: (speed_lo, speed_hi),
            lat_max,
            turn_max,
            rate_max: (joint.scale)(&spec.limits).1,
            theta_min,
            env_dt: spec.env_step_s,
            sim_dt: task.cfg.dt,
            frame_skip: task.cfg.frame_skip,
            radius: task.cfg.agents.radius_m,
            spans: thetas.iter().map(|&t| task.half_span(t)).collect(),
            thetas,
            tip_agent: *task.linkage.links()[0].agents.last().expect("a link has agents"),
        })
    }

    /// Commanded joint angle `j` of an observation row (rad); π for a linkage without joints.
    pub fn theta_cmd(&self, o: &[f64], j: usize) -> f64 {
        self.theta_cmd.get(j).map_or(PI, |&c| self.theta_min + o[c] * (PI - self.theta_min))
    }

    /// Index of the first tabulated joint angle at or above `theta` (as numpy's `searchsorted`).
    pub fn theta_index(&self, theta: f64) -> usize {
        self.thetas.partition_point(|&t| t < theta - 1e-9).min(THETA_STEPS - 1)
    }

    /// The speed action for `v` m/s.
    pub fn speed_action(&self, v: f64) -> f64 {
        ActionEntry::unscaled(self.speed_range.0, self.speed_range.1, v)
    }

    /// The lateral-speed action for `v` m/s.
    pub fn lateral_action(&self, v: f64) -> f64 {
        ActionEntry::unscaled(-self.lat_max, self.lat_max, v)
    }

    /// The heading-rate action for `w` rad/s.
    pub fn turn_action(&self, w: f64) -> f64 {
        ActionEntry::unscaled(-self.turn_max, self.turn_max, w)
    }

    /// The joint-rate action that brings `current` to `target` in one env step, as far as the
    /// top rate allows.
    pub fn joint_action(&self, target: f64, current: f64) -> f64 {
        ((target - current) / (self.rate_max * self.env_dt + 1e-12)).clamp(-1.0, 1.0)
    }

    /// Speed `v` scaled down while the agents trail their placeholders by more than
    /// [`LAG_FREE_M`] (the observation's `tracking`), linearly to [`LAG_MIN`] of it at
    /// [`LAG_SPAN_M`] more: the formation feedback reaches the planner, so a speed limit, drift
    /// or a stuck agent slows the formation instead of tearing its shape.
    pub fn follow(&self, o: &[f64], v: f64) -> f64 {
        let lag = (o[self.tracking] - LAG_FREE_M).max(0.0);
        v * (1.0 - lag / LAG_SPAN_M).clamp(LAG_MIN, 1.0)
    }

    /// Writes the joint actions that hold every joint but the first straight.
    pub fn straighten_others(&self, o: &[f64], out: &mut [f32]) {
        for (j, &a) in self.joint_rate.iter().enumerate().skip(1) {
            out[a] = self.joint_action(PI, self.theta_cmd(o, j)) as f32;
        }
    }
}
