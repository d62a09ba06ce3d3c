//! Reference schedules r_d(t), ψ_d(t), θ_d(t): the circle (§4.1, §4.3.1) and the paper's
//! gallery planner, Eqs. (13)–(15) as reconstructed in equations.md, with the 3-link variant
//! of §4.3.2 as extra joint-angle keyframes.
//!
//! Every schedule gives the position of the linkage frame (the tip), the heading h (the
//! direction of travel) and the joint angles; the attitude follows Eq. (14):
//! ψ = h + π − θ₁/2 (for k = 1, ψ = h + π/2: the link abreast of the direction of travel).

use crate::error::{ConfigError, Result, require_positive};
use crate::sim::geometry::{Pose2, Vec2, wrap_angle};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// The reference at one instant.
#[derive(Clone, Debug, PartialEq)]
pub struct Reference {
    /// Position of the linkage frame (m).
    pub position: Vec2,
    /// Direction of travel (rad).
    pub heading: f64,
    /// Joint angles θ_d (rad), k − 1 of them.
    pub theta: Vec<f64>,
}

impl Reference {
    /// A reference with `n_joints` straight joints at the origin, heading +x.
    pub fn straight(n_joints: usize) -> Self {
        Self { position: Vec2::zeros(), heading: 0.0, theta: vec![PI; n_joints] }
    }

    /// The linkage pose this reference asks for, by Eq. (14).
    pub fn pose(&self) -> Pose2 {
        Pose2::new(self.position.x, self.position.y, attitude_from_heading(self.heading, &self.theta))
    }
}

/// Eq. (14): the linkage attitude ψ = h + π − θ₁/2 that keeps the arrow symmetric about the
/// heading `h` (rad); with no joints, ψ = h + π/2.
pub fn attitude_from_heading(heading: f64, theta: &[f64]) -> f64 {
    let t1 = theta.first().copied().unwrap_or(PI);
    wrap_angle(heading + PI - 0.5 * t1)
}

/// The heading of a formation whose linkage frame has `attitude` at shape `theta` (rad): the
/// inverse of [`attitude_from_heading`].
pub fn heading_from_attitude(attitude: f64, theta: &[f64]) -> f64 {
    let t1 = theta.first().copied().unwrap_or(PI);
    wrap_angle(attitude - PI + 0.5 * t1)
}

/// Piecewise-linear keyframes `[t_s, theta_deg]`, held constant before the first and after
/// the last.
pub type Keyframes = Vec<[f64; 2]>;

/// Eq. (15): θ = 180° until 4 s, then −20°/s down to 60° at 10 s, then held to 20 s.
pub fn paper_theta_keyframes() -> Keyframes {
    vec![[0.0, 180.0], [4.0, 180.0], [10.0, 60.0], [20.0, 60.0]]
}

fn default_keyframes() -> Vec<Keyframes> {
    vec![paper_theta_keyframes()]
}
/// The paper's gallery speed along +x (m/s), Eq. (13).
pub const PAPER_SPEED_MPS: f64 = 0.2;

fn default_velocity() -> [f64; 2] {
    [PAPER_SPEED_MPS, 0.0]
}
fn default_center() -> [f64; 2] {
    [0.0, 1.0]
}
fn default_radius() -> f64 {
    1.0
}
fn default_period() -> f64 {
    10.0
}
fn default_start_angle() -> f64 {
    -90.0
}

/// A schedule in a config.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(remote = "Self", rename_all = "snake_case", deny_unknown_fields)]
pub enum ScheduleConfig {
    /// Counter-clockwise around a circle at constant speed (§4.1).
    Circle {
        /// Centre (m). Default (0, 1).
        #[serde(default = "default_center")]
        center: [f64; 2],
        /// Radius (m). Default 1.
        #[serde(default = "default_radius")]
        radius_m: f64,
        /// Time for one lap (s). Default 10 (v = ω·R = π/5 m/s).
        #[serde(default = "default_period")]
        period_s: f64,
        /// Angular position on the circle at t = 0 (deg). Default −90: the start is (0, 0)
        /// travelling +x.
        #[serde(default = "default_start_angle")]
        start_angle_deg: f64,
        /// Joint angles held throughout (deg), k − 1 of them. Default: all 180 (a line).
        #[serde(default)]
        theta_deg: Option<Vec<f64>>,
    },
    /// The paper's gallery planner: straight line at constant velocity, Eq. (13), attitude by
    /// Eq. (14), joint angles by keyframes, Eq. (15) (and Eq. (21) for a second joint).
    Gallery {
        /// r₀ (m). Default (0, 0).
        #[serde(default)]
        start: [f64; 2],
        /// v (m/s). Default (0.2, 0).
        #[serde(default = "default_velocity")]
        velocity: [f64; 2],
        /// One keyframe list per joint. Default: Eq. (15) for joint 1; joints without a list
        /// are held at 180°.
        #[serde(default = "default_keyframes")]
        theta_keyframes: Vec<Keyframes>,
    },
    /// A learned planner in place of a schedule: the graph `vl-gym export` wrote, flown
    /// through the env it was trained with, one action per env step (`plan::policy`). It has
    /// no reference of time, so [`Schedule::new`] refuses it.
    Policy {
        /// The graph's path (from Python also `pretrained` or `pretrained:NAME`).
        model: String,
    },
}
crate::tagged::kind_tagged!(ScheduleConfig);

/// A validated schedule for a linkage with `n_joints` joints.
#[derive(Clone, Debug)]
pub struct Schedule {
    cfg: ScheduleConfig,
    n_joints: usize,
}

fn validate_angle(key: &str, deg: f64) -> Result<()> {
    if deg.is_finite() && deg > 0.0 && deg <= 360.0 {
        Ok(())
    } else {
        Err(ConfigError::new(key, format!("a joint angle must lie in (0, 360] degrees, got {deg}")))
    }
}

impl Schedule {
    /// Validates `cfg` for a linkage with `n_joints` joint angles.
    pub fn new(cfg: &ScheduleConfig, n_joints: usize) -> Result<Self> {
        match cfg {
            ScheduleConfig::Circle { center, radius_m, period_s, start_angle_deg, theta_deg } => {
                if center.iter().chain([start_angle_deg]).any(|v| !v.is_finite()) {
                    return Err(ConfigError::new("schedule", "center and start_angle_deg must be finite"));
                }
                require_positive("schedule.radius_m", *radius_m)?;
                require_positive("schedule.period_s", *period_s)?;
                if let Some(th) = theta_deg {
                    if th.len() != n_joints {
                        return Err(ConfigError::new(
                            "schedule.theta_deg",
                            format!("needs one angle per joint ({n_joints}), got {}", th.len()),
                        ));
                    }
                    for (j, &d) in th.iter().enumerate() {
                        validate_angle(&format!("schedule.theta_deg[{j}]"), d)?;
                    }
                }
            }
            ScheduleConfig::Gallery { start, velocity, theta_keyframes } => {
                if start.iter().chain(velocity).any(|v| !v.is_finite()) {
                    return Err(ConfigError::new("schedule", "start and velocity must be finite"));
                }
                if theta_keyframes.len() > n_joints {
                    return Err(ConfigError::new(
                        "schedule.theta_keyframes",
                        format!("has {} lists but the linkage has {n_joints} joints", theta_keyframes.len()),
                    ));
                }
                for (j, kf) in theta_keyframes.iter().enumerate() {
                    let key = format!("schedule.theta_keyframes[{j}]");
                    if kf.is_empty() {
                        return Err(ConfigError::new(key, "needs at least one [t_s, theta_deg] keyframe"));
                    }
                    for (m, [t, d]) in kf.iter().enumerate() {
                        validate_angle(&format!("{key}[{m}]"), *d)?;
                        if !t.is_finite() || (m > 0 && *t < kf[m - 1][0]) {
                            return Err(ConfigError::new(
                                format!("{key}[{m}]"),
                                "keyframe times must be finite and non-decreasing",
                            ));
                        }
                    }
                }
            }
            ScheduleConfig::Policy { .. } => {
                return Err(ConfigError::new("schedule.kind", "a policy gives no reference of time; fly its scenario"));
            }
        }
        Ok(Self { cfg: cfg.clone(), n_joints })
    }

    /// Number of joint angles the schedule gives.
    pub fn n_joints(&self) -> usize {
        self.n_joints
    }

    /// Writes the reference at time `t` (s) into `out` (whose `theta` has `n_joints` entries).
    pub fn reference(&self, t: f64, out: &mut Reference) {
        match &self.cfg {
            ScheduleConfig::Circle { center, radius_m, period_s, start_angle_deg, theta_deg } => {
                let phase = start_angle_deg.to_radians() + 2.0 * PI * t / period_s;
                let (s, c) = phase.sin_cos();
                out.position = Vec2::new(center[0] + radius_m * c, center[1] + radius_m * s);
                out.heading = wrap_angle(phase + 0.5 * PI);
                for (j, th) in out.theta.iter_mut().enumerate() {
                    *th = theta_deg.as_ref().map_or(PI, |v| v[j].to_radians());
                }
            }
            ScheduleConfig::Gallery { start, velocity, theta_keyframes } => {
                out.position = Vec2::new(start[0] + velocity[0] * t, start[1] + velocity[1] * t);
                out.heading = velocity[1].atan2(velocity[0]);
                for (j, th) in out.theta.iter_mut().enumerate() {
                    *th = theta_keyframes.get(j).map_or(PI, |kf| interpolate(kf, t).to_radians());
                }
            }
            ScheduleConfig::Policy { .. } => unreachable!("Schedule::new refuses a policy"),
        }
    }
}

/// Piecewise-linear interpolation of `[t, value]` keyframes, held at the ends.
pub fn interpolate(kf: &[[f64; 2]], t: f64) -> f64 {
    if t <= kf[0][0] {
        return kf[0][1];
    }
    for w in kf.windows(2) {
        let ([t0, v0], [t1, v1]) = (w[0], w[1]);
        if t <= t1 {
            return if t1 > t0 { v0 + (v1 - v0) * (t - t0) / (t1 - t0) } else { v1 };
        }
    }
    kf[kf.len() - 1][1]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq15_schedule() {
        let kf = paper_theta_keyframes();
        assert_eq!(interpolate(&kf, 2.0), 180.0);
        assert!((interpolate(&kf, 7.0) - 120.0).abs() < 1e-12);
        assert_eq!(interpolate(&kf, 15.0), 60.0);
        assert_eq!(interpolate(&kf, 30.0), 60.0);
    }

    #[test]
    fn eq14_attitude_starts_vertical() {
        assert!((attitude_from_heading(0.0, &[PI]) - PI / 2.0).abs() < 1e-12);
        assert!((attitude_from_heading(0.0, &[PI / 3.0]) - 5.0 * PI / 6.0).abs() < 1e-12);
    }

    #[test]
    fn circle_speed() {
        let cfg = ScheduleConfig::Circle {
            center: [0.0, 1.0],
            radius_m: 1.0,
            period_s: 10.0,
            start_angle_deg: -90.0,
            theta_deg: None,
        };
        let s = Schedule::new(&cfg, 1).unwrap();
        let (mut a, mut b) = (Reference::straight(1), Reference::straight(1));
        s.reference(0.0, &mut a);
        s.reference(1e-6, &mut b);
        assert!(a.position.norm() < 1e-12 && a.heading.abs() < 1e-12);
        assert!(((b.position - a.position).norm() / 1e-6 - PI / 5.0).abs() < 1e-6);
    }
}
