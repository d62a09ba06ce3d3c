//! THE table of the env's interface: every observation, info and action entry once, with its
//! name, unit and bounds or dtype. Names, bounds, dimensions and the write order all follow
//! from [`OBSERVATION`], [`INFO`] and [`ACTION`]; adding an entry is one row.
//!
//! An entry reads [`Readings`], what one env step measured; [`EnvSpec`] sizes the table for a
//! config (joints, stations) and writes observation and info rows in table order.

use crate::sim::controller::Controller;
use crate::task::config::{ActionLimits, EnvConfig};
use std::f64::consts::PI;

/// How many instances of an entry there are.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Per {
    /// One.
    Once,
    /// One per joint (k − 1).
    Joint,
    /// One per look-ahead station.
    Station,
    /// One per action entry.
    Action,
}

/// What one env step measured: everything an observation or info entry may read.
pub struct Readings<'a> {
    /// Smallest joint angle θ_min (rad).
    pub theta_min: f64,
    /// Metres along the centre line from the fitted tip to the exit.
    pub tip_to_exit: f64,
    /// Fitted tip's offset from the centre line, + left (m).
    pub tip_lateral: f64,
    /// Reference heading minus the centre line's direction at the fitted tip (rad).
    pub heading_error: f64,
    /// Commanded joint angles (rad).
    pub theta_cmd: &'a [f64],
    /// The controller of the last control period (measured joint angles).
    pub controller: &'a Controller,
    /// Fitted minus commanded tip along and across the heading (m), and attitude (rad).
    pub pose_error: [f64; 3],
    /// Max agent-to-placeholder distance over the step (m).
    pub tracking: f64,
    /// Edges of the nearest free run across the heading line at each station, to the left
    /// and to the right (m; see `Gallery::station_rays`).
    pub rays: &'a [(f64, f64)],
    /// The previous action, clipped to [−1, 1].
    pub prev_action: &'a [f32],
    /// Every agent is past the exit.
    pub success: bool,
    /// Agents touching a wall.
    pub wall_collisions: usize,
    /// Overlapping agent pairs.
    pub agent_collisions: usize,
    /// Smallest agent-to-wall clearance, read up to the gallery's query reach (m).
    pub min_clearance: f64,
    /// Formation width across the centre line (m).
    pub coverage: f64,
    /// Agents' mean arc length from start (0) to exit (1).
    pub progress: f64,
    /// Bits broadcast this episode.
    pub bits: f64,
    /// Episode time (s).
    pub time_s: f64,
    /// This step's reward terms.
    pub reward: RewardTerms,
}

/// The reward's terms, each already weighted; the reward is their sum.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RewardTerms {
    /// Progress of the agents' mean arc length.
    pub progress: f64,
    /// Area swept: width across the centre line times progress.
    pub coverage: f64,
    /// Collisions (negative).
    pub collision: f64,
    /// Clearance below the margin (negative).
    pub clearance: f64,
    /// Tracking error (negative).
    pub tracking: f64,
    /// Mean squared action change (negative).
    pub smoothness: f64,
    /// The success bonus.
    pub success: f64,
}

impl RewardTerms {
    /// The reward: the terms summed in order.
    pub fn sum(&self) -> f64 {
        [self.progress, self.coverage, self.collision, self.clearance, self.tracking, self.smoothness, self.success]
            .iter()
            .sum()
    }
}

/// One observation entry: `names.len()` values per instance (e.g. left and right at a
/// station), each clipped to its bounds.
pub struct ObsEntry {
    /// Name of each value of an instance.
    pub names: &'static [&'static str],
    /// Instances.
    pub per: Per,
    /// Unit.
    pub unit: &'static str,
    /// What it is.
    pub doc: &'static str,
    /// Lower and upper bound for a config's spec; values are clipped to them.
    pub bounds: fn(&EnvSpec) -> (f64, f64),
    /// Value `part` of instance `i`.
    pub read: fn(&Readings, usize, usize) -> f64,
}

fn norm_theta(r: &Readings, t: f64) -> f64 {
    let scale = PI - r.theta_min;
    if scale > 0.0 { (t - r.theta_min) / scale } else { 1.0 }
}

const fn obs(
    names: &'static [&'static str],
    per: Per,
    unit: &'static str,
    doc: &'static str,
    bounds: fn(&EnvSpec) -> (f64, f64),
    read: fn(&Readings, usize, usize) -> f64,
) -> ObsEntry {
    ObsEntry { names, per, unit, doc, bounds, read }
}

/// The observation, in write order.
#[rustfmt::skip]
pub const OBSERVATION: &[ObsEntry] = &[
    obs(&["to_exit"], Per::Once, "m", "from the fitted tip to the exit along the centre line", |_| (-1.0, 3.0), |r, _, _| r.tip_to_exit),
    obs(&["lateral"], Per::Once, "m", "fitted tip's offset from the centre line, + left", |_| (-2.0, 2.0), |r, _, _| r.tip_lateral),
    obs(&["heading"], Per::Once, "rad", "reference heading minus centre-line direction at the tip", |_| (-PI, PI), |r, _, _| r.heading_error),
    obs(&["theta_cmd"], Per::Joint, "1", "commanded joint angle, (theta - theta_min)/(pi - theta_min)", |_| (0.0, 1.0), |r, j, _| norm_theta(r, r.theta_cmd[j])),
    obs(&["theta_real"], Per::Joint, "1", "measured joint angle, same scale", |_| (-1.0, 2.0), |r, j, _| norm_theta(r, r.controller.theta_real(j))),
    obs(&["pose_err_x"], Per::Once, "m", "fitted minus commanded tip, along the heading", |_| (-1.0, 1.0), |r, _, _| r.pose_error[0]),
    obs(&["pose_err_y"], Per::Once, "m", "fitted minus commanded tip, across the heading", |_| (-1.0, 1.0), |r, _, _| r.pose_error[1]),
    obs(&["pose_err_psi"], Per::Once, "rad", "fitted minus commanded attitude", |_| (-PI, PI), |r, _, _| r.pose_error[2]),
    obs(&["tracking"], Per::Once, "m", "max agent-to-placeholder distance over the last step", |_| (0.0, 1.0), |r, _, _| r.tracking),
    obs(&["wall_left", "wall_right"], Per::Station, "m", "edges of the nearest free run across the heading line, to the left / right (negative: the run lies to the other side)", |s| (-s.max_range_m, s.max_range_m), |r, k, side| if side == 0 { r.rays[k].0 } else { r.rays[k].1 }),
    obs(&["time"], Per::Once, "s", "episode time (the paper's schedule spans 20 s)", |_| (0.0, 20.0), |r, _, _| r.time_s),
    obs(&["prev_action"], Per::Action, "1", "the previous action, clipped", |_| (-1.0, 1.0), |r, i, _| r.prev_action[i] as f64),
];

/// How an info entry is typed in Python (the core writes every entry as f64).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Dtype {
    /// 0 or 1.
    Bool,
    /// A count.
    Int,
    /// A real number.
    Float,
}

/// One info entry.
pub struct InfoEntry {
    /// Key in the info dict.
    pub name: &'static str,
    /// Its Python type.
    pub dtype: Dtype,
    /// Unit.
    pub unit: &'static str,
    /// What it is.
    pub doc: &'static str,
    /// Its value.
    pub read: fn(&Readings) -> f64,
}

const fn info(
    name: &'static str,
    dtype: Dtype,
    unit: &'static str,
    doc: &'static str,
    read: fn(&Readings) -> f64,
) -> InfoEntry {
    InfoEntry { name, dtype, unit, doc, read }
}

/// The info entries, in write order.
#[rustfmt::skip]
pub const INFO: [InfoEntry; 18] = [
    info("success", Dtype::Bool, "", "every agent is past the exit", |r| r.success as u8 as f64),
    info("collisions", Dtype::Int, "", "agents touching a wall plus overlapping pairs", |r| (r.wall_collisions + r.agent_collisions) as f64),
    info("wall_collisions", Dtype::Int, "", "agents touching a wall", |r| r.wall_collisions as f64),
    info("agent_collisions", Dtype::Int, "", "overlapping agent pairs", |r| r.agent_collisions as f64),
    info("min_clearance", Dtype::Float, "m", "smallest agent-to-wall clearance, read up to 0.2 m minus the agent radius", |r| r.min_clearance),
    info("tracking_error", Dtype::Float, "m", "max agent-to-placeholder distance over the step", |r| r.tracking),
    info("coverage", Dtype::Float, "m", "formation width across the centre line (spread of the agents' offsets)", |r| r.coverage),
    info("progress", Dtype::Float, "1", "agents' mean arc length from start (0) to exit (1)", |r| r.progress),
    info("bits_broadcast", Dtype::Float, "bit", "joint-angle broadcasts this episode", |r| r.bits),
    info("time", Dtype::Float, "s", "episode time", |r| r.time_s),
    info("theta_min_reached", Dtype::Bool, "", "a commanded joint angle is at theta_min", |r| r.theta_cmd.iter().any(|&t| t <= r.theta_min + 1e-9) as u8 as f64),
    info("reward_progress", Dtype::Float, "", "reward term: progress", |r| r.reward.progress),
    info("reward_coverage", Dtype::Float, "", "reward term: coverage", |r| r.reward.coverage),
    info("reward_collision", Dtype::Float, "", "reward term: collisions", |r| r.reward.collision),
    info("reward_clearance", Dtype::Float, "", "reward term: near misses", |r| r.reward.clearance),
    info("reward_tracking", Dtype::Float, "", "reward term: tracking error", |r| r.reward.tracking),
    info("reward_smoothness", Dtype::Float, "", "reward term: action changes", |r| r.reward.smoothness),
    info("reward_success", Dtype::Float, "", "reward term: success bonus", |r| r.reward.success),
];

/// The info keys, in write order.
pub const INFO_KEYS: [&str; INFO.len()] = {
    let mut keys = [""; INFO.len()];
    let mut i = 0;
    while i < INFO.len() {
        keys[i] = INFO[i].name;
        i += 1;
    }
    keys
};

/// What one env step commands the reference, in SI units: each [`ACTION`] entry writes its field.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Command {
    /// Forward speed (m/s).
    pub speed: f64,
    /// Lateral speed, + left (m/s).
    pub lateral: f64,
    /// Heading rate (rad/s).
    pub turn: f64,
    /// Joint-angle rates (rad/s), one per joint.
    pub joint_rates: Vec<f64>,
}

impl Command {
    /// A zero command for `n_joints` joints.
    pub fn new(n_joints: usize) -> Self {
        Self { joint_rates: vec![0.0; n_joints], ..Default::default() }
    }
}

/// One action entry: the value in `unit` at action −1 and +1 (linear between), and the field
/// of the step's [`Command`] it writes.
pub struct ActionEntry {
    /// Name.
    pub name: &'static str,
    /// Instances.
    pub per: Per,
    /// Unit of the scaled value.
    pub unit: &'static str,
    /// What it drives.
    pub doc: &'static str,
    /// The scaled values at −1 and +1.
    pub scale: fn(&ActionLimits) -> (f64, f64),
    /// Writes instance `i`'s scaled value into the command.
    pub write: fn(&mut Command, usize, f64),
}

impl ActionEntry {
    /// The scaled value of action `a` in [−1, 1]: `a · high` for a symmetric range, else linear
    /// from `low` at −1 to `high` at +1.
    pub fn scaled(lo: f64, hi: f64, a: f64) -> f64 {
        if lo == -hi { a * hi } else { lo + 0.5 * (a + 1.0) * (hi - lo) }
    }

    /// The action in [−1, 1] whose scaled value is `v` (clipped): the inverse of [`scaled`](Self::scaled).
    pub fn unscaled(lo: f64, hi: f64, v: f64) -> f64 {
        let a = if lo == -hi { v / hi.max(1e-12) } else { 2.0 * (v - lo) / (hi - lo).max(1e-9) - 1.0 };
        a.clamp(-1.0, 1.0)
    }
}

/// The action, in order (float32 in [−1, 1]).
#[rustfmt::skip]
pub const ACTION: &[ActionEntry] = &[
    ActionEntry { name: "speed", per: Per::Once, unit: "m/s", doc: "forward speed of the reference", scale: |l| (l.min_speed_mps, l.max_speed_mps), write: |c, _, v| c.speed = v },
    ActionEntry { name: "lateral", per: Per::Once, unit: "m/s", doc: "lateral speed of the reference, + left", scale: |l| (-l.max_lateral_mps, l.max_lateral_mps), write: |c, _, v| c.lateral = v },
    ActionEntry { name: "heading_rate", per: Per::Once, unit: "rad/s", doc: "turn rate of the heading", scale: |l| (-l.max_heading_rate_deg.to_radians(), l.max_heading_rate_deg.to_radians()), write: |c, _, v| c.turn = v },
    ActionEntry { name: "joint_rate", per: Per::Joint, unit: "rad/s", doc: "rate of a commanded joint angle (clamped to [theta_min, pi])", scale: |l| (-l.max_joint_rate_deg.to_radians(), l.max_joint_rate_deg.to_radians()), write: |c, j, v| c.joint_rates[j] = v },
];

/// One value of the observation or action, as a user sees it.
#[derive(Clone, Debug, PartialEq)]
pub struct Value {
    /// Entry name (e.g. `wall_left`).
    pub name: &'static str,
    /// Label with its instance (`wall_left@+0.30m`, `theta_cmd[0]`, `progress`).
    pub label: String,
    /// Instance index.
    pub index: usize,
    /// The station (m), for per-station entries.
    pub station_m: Option<f64>,
    /// Unit.
    pub unit: &'static str,
    /// What it is.
    pub doc: &'static str,
    /// Bounds (observation) or the scaled values at −1 and +1 (action).
    pub low: f64,
    /// See `low`.
    pub high: f64,
}

/// The table sized for one config.
#[derive(Clone, Debug, PartialEq)]
pub struct EnvSpec {
    /// Joints k − 1.
    pub n_joints: usize,
    /// Look-ahead stations (m).
    pub stations_m: Vec<f64>,
    /// Ray length (m).
    pub max_range_m: f64,
    /// Action scaling.
    pub limits: ActionLimits,
    /// Duration of one env step (s).
    pub env_step_s: f64,
    /// Env steps before truncation, if fixed (else scaled with the course).
    pub max_episode_steps: Option<usize>,
}

impl EnvSpec {
    /// The spec of `cfg` for a linkage with `n_joints` joints.
    pub fn new(cfg: &EnvConfig, n_joints: usize) -> Self {
        Self {
            n_joints,
            stations_m: cfg.sensing.stations_m.clone(),
            max_range_m: cfg.sensing.max_range_m,
            limits: cfg.limits.clone(),
            env_step_s: cfg.frame_skip as f64 * cfg.dt,
            max_episode_steps: cfg.max_episode_steps,
        }
    }

    /// Instances of an entry.
    pub fn count(&self, per: Per) -> usize {
        match per {
            Per::Once => 1,
            Per::Joint => self.n_joints,
            Per::Station => self.stations_m.len(),
            Per::Action => self.action_dim(),
        }
    }

    /// Action length.
    pub fn action_dim(&self) -> usize {
        ACTION.iter().map(|e| self.count(e.per)).sum()
    }

    /// Observation length.
    pub fn observation_dim(&self) -> usize {
        OBSERVATION.iter().map(|e| self.count(e.per) * e.names.len()).sum()
    }

    /// Info length.
    pub fn info_dim(&self) -> usize {
        INFO.len()
    }

    fn label(&self, name: &str, per: Per, i: usize) -> (String, Option<f64>) {
        match per {
            Per::Once => (name.to_string(), None),
            Per::Station => (format!("{name}@{:+.2}m", self.stations_m[i]), Some(self.stations_m[i])),
            Per::Joint | Per::Action => (format!("{name}[{i}]"), None),
        }
    }

    /// Every observation value, in order.
    pub fn observation(&self) -> Vec<Value> {
        let mut out = Vec::with_capacity(self.observation_dim());
        for e in OBSERVATION {
            let (low, high) = (e.bounds)(self);
            for i in 0..self.count(e.per) {
                for &name in e.names {
                    let (label, station_m) = self.label(name, e.per, i);
                    out.push(Value { name, label, index: i, station_m, unit: e.unit, doc: e.doc, low, high });
                }
            }
        }
        out
    }

    /// Every action value, in order.
    pub fn action(&self) -> Vec<Value> {
        let mut out = Vec::with_capacity(self.action_dim());
        for e in ACTION {
            let (low, high) = (e.scale)(&self.limits);
            for i in 0..self.count(e.per) {
                let (label, station_m) = self.label(e.name, e.per, i);
                out.push(Value { name: e.name, label, index: i, station_m, unit: e.unit, doc: e.doc, low, high });
            }
        }
        out
    }

    /// An action with the given values by label (`("speed", 1.0)`, `("joint_rate[0]", -1.0)`)
    /// and every other value 0; `None` if a label is not one of the action's.
    pub fn action_with(&self, values: &[(&str, f32)]) -> Option<Vec<f32>> {
        let labels = self.action();
        let mut a = vec![0.0; labels.len()];
        for (label, v) in values {
            a[labels.iter().position(|x| x.label == *label)?] = *v;
        }
        Some(a)
    }

    /// Observation labels with unit and meaning, in order.
    pub fn observation_names(&self) -> Vec<String> {
        let unit = |u: &str| if u == "1" { String::new() } else { format!(", {u}") };
        self.observation()
            .iter()
            .map(|v| format!("{}: {}{} (clipped to [{}, {}])", v.label, v.doc, unit(v.unit), v.low, v.high))
            .collect()
    }

    /// Observation bounds (f32, as the observation).
    pub fn observation_bounds(&self) -> (Vec<f32>, Vec<f32>) {
        self.observation().iter().map(|v| (v.low as f32, v.high as f32)).unzip()
    }

    /// Decodes an action (each value in [−1, 1]) into `cmd` in table order: every entry scales
    /// its values and writes its own field. Then the reference's velocity is limited as a
    /// vector, as a robot's is: where forward and lateral speed together exceed
    /// `limits.max_speed_mps`, both are scaled down by the same factor (the direction kept), so
    /// no action moves the reference faster than that.
    pub fn decode_action(&self, action: &[f32], cmd: &mut Command) {
        let mut i = 0;
        for e in ACTION {
            let (lo, hi) = (e.scale)(&self.limits);
            for k in 0..self.count(e.per) {
                (e.write)(cmd, k, ActionEntry::scaled(lo, hi, action[i] as f64));
                i += 1;
            }
        }
        debug_assert_eq!(i, action.len());
        let norm = cmd.speed.hypot(cmd.lateral);
        if norm > self.limits.max_speed_mps {
            let k = self.limits.max_speed_mps / norm;
            (cmd.speed, cmd.lateral) = (cmd.speed * k, cmd.lateral * k);
        }
    }

    /// Writes the observation row in table order, each value clipped to its bounds.
    pub fn write_observation(&self, r: &Readings, obs: &mut [f32]) {
        let mut i = 0;
        for e in OBSERVATION {
            let (lo, hi) = (e.bounds)(self);
            for k in 0..self.count(e.per) {
                for part in 0..e.names.len() {
                    obs[i] = (e.read)(r, k, part).clamp(lo, hi) as f32;
                    i += 1;
                }
            }
        }
        debug_assert_eq!(i, obs.len());
    }

    /// Writes the info row in table order.
    pub fn write_info(&self, r: &Readings, info: &mut [f64]) {
        for (v, e) in info.iter_mut().zip(&INFO) {
            *v = (e.read)(r);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_table_sizes_names_and_bounds_every_value() {
        let cfg = EnvConfig {
            sensing: crate::task::config::SensingConfig {
                stations_m: vec![-0.5, 0.25, 1.0],
                max_range_m: 2.5,
                ..Default::default()
            },
            ..Default::default()
        };
        let spec = EnvSpec::new(&cfg, 2);
        let obs = spec.observation();
        assert_eq!((obs.len(), spec.observation_dim(), spec.action_dim()), (3 + 4 + 4 + 6 + 1 + 5, 23, 5));
        let labels: Vec<&str> = obs.iter().map(|v| v.label.as_str()).collect();
        assert_eq!(&labels[..5], ["to_exit", "lateral", "heading", "theta_cmd[0]", "theta_cmd[1]"]);
        assert_eq!(
            &labels[11..17],
            [
                "wall_left@-0.50m",
                "wall_right@-0.50m",
                "wall_left@+0.25m",
                "wall_right@+0.25m",
                "wall_left@+1.00m",
                "wall_right@+1.00m"
            ]
        );
        assert_eq!((obs[12].station_m, obs[12].high), (Some(-0.5), 2.5));
        assert_eq!(labels.last(), Some(&"prev_action[4]"));
        let act = spec.action();
        assert_eq!((act[0].low, act[0].high, act[1].low), (0.0, 0.4, -0.2));
        assert_eq!((act[4].label.as_str(), act[4].high), ("joint_rate[1]", 40f64.to_radians()));
        assert_eq!(spec.action_with(&[("speed", 1.0), ("joint_rate[1]", -0.5)]), Some(vec![1.0, 0.0, 0.0, 0.0, -0.5]));
        assert_eq!(spec.action_with(&[("joint_rate[2]", 1.0)]), None);
        assert_eq!(INFO_KEYS[..2], ["success", "collisions"]);
        assert_eq!(INFO_KEYS.len(), spec.info_dim());
        let (lo, hi) = spec.observation_bounds();
        assert!(lo.iter().zip(&hi).all(|(l, h)| l < h));
    }

    #[test]
    fn the_reference_velocity_is_limited_as_a_vector() {
        let spec = EnvSpec::new(&EnvConfig::default(), 1);
        let mut cmd = Command::new(1);
        // Full forward and full lateral: 0.4 and 0.2 m/s one by one, 0.447 m/s together.
        spec.decode_action(&[1.0, 1.0, 0.0, 0.0], &mut cmd);
        assert!((cmd.speed.hypot(cmd.lateral) - 0.4).abs() < 1e-12, "{cmd:?}");
        assert!((cmd.speed - 2.0 * cmd.lateral).abs() < 1e-12, "the direction is kept: {cmd:?}");
        // Within the limit nothing is scaled.
        spec.decode_action(&[0.0, -1.0, 0.0, 0.0], &mut cmd);
        assert_eq!((cmd.speed, cmd.lateral), (0.2, -0.2));
    }
}
