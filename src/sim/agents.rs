//! Agent dynamics (paper §2.4): fully actuated point agents, single integrator ṗ = u,
//! explicit Euler. Project extension: [`RobotModel`]s beyond the single integrator (double
//! integrator, unicycle), each with a local controller that turns the formation controller's
//! velocity command into motion. Noise, limits and failures are in
//! [`disturbances`](crate::sim::disturbances).

use crate::error::{ConfigError, Result, require_up_to};
use crate::sim::geometry::{Vec2, wrap_angle};
use serde::de::IgnoredAny;
use serde::{Deserialize, Serialize};

/// Largest agent radius a config may ask for (m).
pub const MAX_RADIUS_M: f64 = 1.0;

/// Which robot model the agents are (`agents.model`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ModelKind {
    /// The paper's fully actuated point agent, ṗ = u (default).
    #[default]
    SingleIntegrator,
    /// p̈ = a, with a velocity loop and an acceleration limit.
    DoubleIntegrator,
    /// A differential-drive robot steered through a look-ahead point.
    Unicycle,
}

/// Agent parameters. Disturbances and faults (noise, limits, failures) are in
/// [`DisturbanceConfig`](crate::sim::disturbances::DisturbanceConfig).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AgentConfig {
    /// Body radius for collisions (m). Default 0.03.
    pub radius_m: f64,
    /// The robot model: `single_integrator` (default), `double_integrator` or `unicycle`.
    pub model: ModelKind,
    /// Double integrator: acceleration limit (m/s²). Default 2.
    pub max_accel_mps2: f64,
    /// Double integrator: gain of the velocity loop (1/s). Default 20.
    pub velocity_gain_per_s: f64,
    /// Unicycle: forward speed limit of the axle (m/s). Default 1.
    pub max_forward_mps: f64,
    /// Unicycle: turn-rate limit (deg/s). Default 360.
    pub max_turn_rate_deg: f64,
    /// Unicycle: distance from the wheel axle to the steered point, the agent's position (m). Default 0.02.
    pub lookahead_m: f64,
    // The keys that moved to `disturbances`: named in an error, never read.
    #[serde(skip_serializing)]
    noise_std: Option<IgnoredAny>,
    #[serde(skip_serializing)]
    speed_limit: Option<IgnoredAny>,
    #[serde(skip_serializing)]
    failed: Option<IgnoredAny>,
    #[serde(skip_serializing)]
    fail_time_s: Option<IgnoredAny>,
}

impl Default for AgentConfig {
    fn default() -> Self {
        Self {
            radius_m: 0.03,
            model: ModelKind::SingleIntegrator,
            max_accel_mps2: 2.0,
            velocity_gain_per_s: 20.0,
            max_forward_mps: 1.0,
            max_turn_rate_deg: 360.0,
            lookahead_m: 0.02,
            noise_std: None,
            speed_limit: None,
            failed: None,
            fail_time_s: None,
        }
    }
}

impl AgentConfig {
    /// Checks every field (the selected model's parameters included).
    pub fn validate(&self) -> Result<()> {
        let moved = [
            (self.noise_std.is_some(), "noise_std", "disturbances.velocity_noise_mps"),
            (self.speed_limit.is_some(), "speed_limit", "disturbances.speed_limit_mps"),
            (self.failed.is_some(), "failed", "disturbances.failures = [{ agent, time_s, mode }]"),
            (self.fail_time_s.is_some(), "fail_time_s", "disturbances.failures = [{ agent, time_s, mode }]"),
        ];
        if let Some((_, old, new)) = moved.iter().find(|m| m.0) {
            return Err(ConfigError::new(format!("agents.{old}"), format!("has moved: use {new}")));
        }
        require_up_to("agents.radius_m", self.radius_m, MAX_RADIUS_M, "m")?;
        // Every model's keys are checked, selected or not, so that a stored value is a valid
        // one whichever model a later config selects.
        for model in [ModelKind::DoubleIntegrator, ModelKind::Unicycle] {
            Self { model, ..self.clone() }.robot_model().validate("agents")?;
        }
        Ok(())
    }

    /// The robot model with its parameters.
    pub fn robot_model(&self) -> RobotModel {
        match self.model {
            ModelKind::SingleIntegrator => RobotModel::SingleIntegrator,
            ModelKind::DoubleIntegrator => RobotModel::DoubleIntegrator {
                max_accel_mps2: self.max_accel_mps2,
                velocity_gain_per_s: self.velocity_gain_per_s,
            },
            ModelKind::Unicycle => RobotModel::Unicycle {
                max_speed_mps: self.max_forward_mps,
                max_turn_rate_deg: self.max_turn_rate_deg,
                lookahead_m: self.lookahead_m,
            },
        }
    }
}

/// A robot model: how an agent turns the velocity command `u` (m/s) of the formation
/// controller into motion (built from [`AgentConfig`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum RobotModel {
    /// ṗ = u: the paper's fully actuated point agent; the command is applied as is.
    #[default]
    SingleIntegrator,
    /// p̈ = a with a velocity loop a = k_v (u − v), |a| ≤ a_max; semi-implicit Euler.
    DoubleIntegrator {
        /// Acceleration limit |a| ≤ a_max (m/s²).
        max_accel_mps2: f64,
        /// Velocity-loop gain k_v (1/s), capped at 1/dt per step (dead-beat), so that a stiff
        /// gain reaches the command in one step instead of overshooting.
        velocity_gain_per_s: f64,
    },
    /// Differential drive: axle pose (x, y, h), steered by feedback linearisation through
    /// the look-ahead point `lookahead_m` ahead of the axle; that point is the agent's position.
    Unicycle {
        /// Forward speed limit |v| ≤ v_max of the axle (m/s).
        max_speed_mps: f64,
        /// Turn-rate limit |ω| ≤ ω_max (deg/s).
        max_turn_rate_deg: f64,
        /// Distance from the wheel axle to the controlled point (m).
        lookahead_m: f64,
    },
}

impl RobotModel {
    /// Checks the physical bounds of every parameter; errors name `key.field`, e.g.
    /// `agents.max_accel_mps2` for `key = "agents"`.
    pub fn validate(&self, key: &str) -> Result<()> {
        match *self {
            Self::SingleIntegrator => Ok(()),
            Self::DoubleIntegrator { max_accel_mps2, velocity_gain_per_s } => {
                require_up_to(&format!("{key}.max_accel_mps2"), max_accel_mps2, 1000.0, "m/s²")?;
                require_up_to(&format!("{key}.velocity_gain_per_s"), velocity_gain_per_s, 1000.0, "1/s")
            }
            Self::Unicycle { max_speed_mps, max_turn_rate_deg, lookahead_m } => {
                require_up_to(&format!("{key}.max_forward_mps"), max_speed_mps, 100.0, "m/s")?;
                require_up_to(&format!("{key}.max_turn_rate_deg"), max_turn_rate_deg, 3600.0, "deg/s")?;
                require_up_to(&format!("{key}.lookahead_m"), lookahead_m, MAX_RADIUS_M, "m")
            }
        }
    }
}

/// The per-agent state of a [`RobotModel`] (velocities for the double integrator, headings
/// for the unicycle), allocated once; [`Robots::advance`] does not allocate.
#[derive(Clone, Debug)]
pub struct Robots {
    model: RobotModel,
    /// Double integrator: velocity (m/s). Empty for other models.
    velocities: Vec<Vec2>,
    /// Unicycle: heading of the axle-to-point direction (rad, (−π, π]). Empty otherwise.
    headings: Vec<f64>,
}

impl Robots {
    /// State for `n` agents of `model`, at rest and facing +x.
    pub fn new(model: RobotModel, n: usize) -> Self {
        let (nv, nh) = match model {
            RobotModel::SingleIntegrator => (0, 0),
            RobotModel::DoubleIntegrator { .. } => (n, 0),
            RobotModel::Unicycle { .. } => (0, n),
        };
        Self { model, velocities: vec![Vec2::zeros(); nv], headings: vec![0.0; nh] }
    }

    /// The model these robots follow.
    pub fn model(&self) -> &RobotModel {
        &self.model
    }

    /// Puts the agents at `positions` at rest, all facing `heading` (rad); the state is
    /// resized to `positions.len()` agents (no allocation when the count is unchanged).
    pub fn reset(&mut self, positions: &[Vec2], heading: f64) {
        let n = positions.len();
        match self.model {
            RobotModel::SingleIntegrator => {}
            RobotModel::DoubleIntegrator { .. } => {
                self.velocities.clear();
                self.velocities.resize(n, Vec2::zeros());
            }
            RobotModel::Unicycle { .. } => {
                self.headings.clear();
                self.headings.resize(n, wrap_angle(heading));
            }
        }
    }

    /// One step of `dt` (s > 0): `u` holds the commanded velocities (m/s) on entry and the
    /// velocities actually applied over the step on exit; `positions` (m) integrate by
    /// explicit Euler (semi-implicit for the double integrator). Slices have one entry per
    /// agent.
    pub fn advance(&mut self, positions: &mut [Vec2], u: &mut [Vec2], dt: f64) {
        debug_assert_eq!(positions.len(), u.len());
        match self.model {
            RobotModel::SingleIntegrator => {
                for (p, v) in positions.iter_mut().zip(u.iter()) {
                    *p += dt * v;
                }
            }
            RobotModel::DoubleIntegrator { max_accel_mps2, velocity_gain_per_s } => {
                debug_assert_eq!(self.velocities.len(), u.len());
                let gain = velocity_gain_per_s.min(1.0 / dt);
                for ((p, c), v) in positions.iter_mut().zip(u.iter_mut()).zip(self.velocities.iter_mut()) {
                    let mut a = gain * (*c - *v);
                    let n = a.norm();
                    if n > max_accel_mps2 {
                        a *= max_accel_mps2 / n;
                    }
                    *v += dt * a;
                    *p += dt * *v;
                    *c = *v;
                }
            }
            RobotModel::Unicycle { max_speed_mps, max_turn_rate_deg, lookahead_m } => {
                debug_assert_eq!(self.headings.len(), u.len());
                let w_max = max_turn_rate_deg.to_radians();
                for ((p, c), h) in positions.iter_mut().zip(u.iter_mut()).zip(self.headings.iter_mut()) {
                    let (s, co) = h.sin_cos();
                    let e = Vec2::new(co, s);
                    let speed = c.dot(&e).clamp(-max_speed_mps, max_speed_mps);
                    let turn = (c.dot(&Vec2::new(-s, co)) / lookahead_m).clamp(-w_max, w_max);
                    let axle = *p - lookahead_m * e + (dt * speed) * e;
                    *h = wrap_angle(*h + dt * turn);
                    let (s, co) = h.sin_cos();
                    let q = axle + lookahead_m * Vec2::new(co, s);
                    *c = if dt > 0.0 { (q - *p) / dt } else { Vec2::zeros() };
                    *p = q;
                }
            }
        }
    }

    /// Unicycle headings (rad, (−π, π]), one per agent; `None` for other models.
    pub fn headings(&self) -> Option<&[f64]> {
        matches!(self.model, RobotModel::Unicycle { .. }).then_some(self.headings.as_slice())
    }

    /// Double-integrator velocities (m/s), one per agent; `None` for other models.
    pub fn velocities(&self) -> Option<&[Vec2]> {
        matches!(self.model, RobotModel::DoubleIntegrator { .. }).then_some(self.velocities.as_slice())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn double(max_accel_mps2: f64, velocity_gain_per_s: f64) -> RobotModel {
        RobotModel::DoubleIntegrator { max_accel_mps2, velocity_gain_per_s }
    }

    fn unicycle(max_speed_mps: f64, max_turn_rate_deg: f64, lookahead_m: f64) -> RobotModel {
        RobotModel::Unicycle { max_speed_mps, max_turn_rate_deg, lookahead_m }
    }

    /// Tracks the paper's circle (§4.1: radius 1 m in 10 s, v = π/5 m/s) with
    /// u = ṗ_d + k_p (p_d − p), k_p = 10 s⁻¹, dt = 0.01 s, for 20 s from rest on the circle.
    /// Returns the largest tracking error (m) over the last 10 s and over the whole run.
    fn track_circle(model: RobotModel, heading: f64) -> (f64, f64) {
        let (r, w, kp, dt) = (1.0, std::f64::consts::PI / 5.0, 10.0, 0.01);
        let pd = |t: f64| r * Vec2::new((w * t).cos(), (w * t).sin());
        let vd = |t: f64| r * w * Vec2::new(-(w * t).sin(), (w * t).cos());
        let mut robots = Robots::new(model, 1);
        let mut p = [pd(0.0)];
        robots.reset(&p, heading);
        let (mut settled, mut worst) = (0.0f64, 0.0f64);
        for k in 0..2000 {
            let t = k as f64 * dt;
            let mut u = [vd(t) + kp * (pd(t) - p[0])];
            robots.advance(&mut p, &mut u, dt);
            let err = (p[0] - pd(t + dt)).norm();
            worst = worst.max(err);
            if k >= 1000 {
                settled = settled.max(err);
            }
        }
        (settled, worst)
    }

    #[test]
    fn single_integrator_is_euler_bit_for_bit() {
        let mut robots = Robots::new(RobotModel::default(), 3);
        let mut p = [Vec2::new(0.1, -0.3), Vec2::new(1.0 / 3.0, 2.0), Vec2::new(-7.5, 1e-9)];
        let mut want = p;
        robots.reset(&p, 0.0);
        for k in 0..100 {
            let c = [Vec2::new(0.7, -0.1 * k as f64), Vec2::new(1.0 / 7.0, 0.3), Vec2::new(-2.0, 1e-3 * k as f64)];
            let mut u = c;
            robots.advance(&mut p, &mut u, 0.01);
            for (q, v) in want.iter_mut().zip(c.iter()) {
                *q += 0.01 * v;
            }
            assert_eq!(u, c);
            assert_eq!(p, want);
        }
        assert!(robots.headings().is_none() && robots.velocities().is_none());
    }

    #[test]
    fn double_integrator_limits_acceleration_and_converges() {
        let (a_max, dt) = (2.0, 0.01);
        let mut robots =
            Robots::new(RobotModel::DoubleIntegrator { max_accel_mps2: a_max, velocity_gain_per_s: 20.0 }, 2);
        let mut p = [Vec2::zeros(); 2];
        robots.reset(&p, 0.0);
        let c = [Vec2::new(0.5, -0.3), Vec2::new(-3.0, 4.0)];
        let mut before = [Vec2::zeros(); 2];
        for _ in 0..500 {
            let mut u = c;
            robots.advance(&mut p, &mut u, dt);
            for (v, b) in u.iter().zip(before.iter()) {
                assert!((v - b).norm() / dt <= a_max * (1.0 + 1e-12));
            }
            assert_eq!(robots.velocities().unwrap(), &u);
            before = u;
        }
        for (v, c) in before.iter().zip(c.iter()) {
            assert!((v - c).norm() < 1e-9, "{v} vs {c}");
        }
    }

    #[test]
    fn unicycle_respects_speed_and_turn_rate() {
        let (v_max, w_deg, l, dt) = (1.0, 360.0, 0.02, 0.01);
        let mut robots = Robots::new(unicycle(v_max, w_deg, l), 3);
        let mut p = [Vec2::zeros(), Vec2::new(1.0, 0.0), Vec2::new(0.0, 1.0)];
        robots.reset(&p, 0.3);
        let axle = |p: Vec2, h: f64| p - l * Vec2::new(h.cos(), h.sin());
        for k in 0..300 {
            let h0: Vec<f64> = robots.headings().unwrap().to_vec();
            let a0: Vec<Vec2> = p.iter().zip(&h0).map(|(&p, &h)| axle(p, h)).collect();
            let t = k as f64 * 0.05;
            let mut u = [Vec2::new(5.0, -3.0), Vec2::new(-0.1 * t.cos(), 4.0 * t.sin()), Vec2::new(0.0, -2.0)];
            robots.advance(&mut p, &mut u, dt);
            let h1 = robots.headings().unwrap();
            for i in 0..3 {
                let speed = (axle(p[i], h1[i]) - a0[i]).norm() / dt;
                let turn = wrap_angle(h1[i] - h0[i]).abs() / dt;
                assert!(speed <= v_max * (1.0 + 1e-12), "speed {speed}");
                assert!(turn <= w_deg.to_radians() * (1.0 + 1e-12), "turn {turn}");
            }
        }
    }

    #[test]
    fn every_model_tracks_the_circle() {
        // Bounds are about 2x the measured (settled over 10..20 s, worst over 0..20 s) errors.
        let tangent = std::f64::consts::FRAC_PI_2;
        // Measured 1.970e-4, 1.970e-4: the Euler residual dt·Rω²/(2 k_p) = 1.97e-4 m.
        let (settled, worst) = track_circle(RobotModel::default(), tangent);
        assert!(settled < 4e-4 && worst < 4e-4, "single integrator {settled} {worst}");
        // Measured 1.776e-3, 9.55e-2 (the start from rest, at 2 m/s², up to 0.63 m/s); the
        // loop ë + k_v ė + k_v k_p e = p̈_d predicts |e| ≈ Rω²/(k_v k_p) = 2.0e-3 m.
        let (settled, worst) = track_circle(double(2.0, 20.0), tangent);
        assert!(settled < 3.5e-3 && worst < 0.2, "double integrator {settled} {worst}");
        // Measured 1.970e-4, 1.970e-4: with no limit active the look-ahead point is a single
        // integrator up to O(dt²).
        let (settled, worst) = track_circle(unicycle(1.0, 360.0, 0.02), tangent);
        assert!(settled < 4e-4 && worst < 4e-4, "unicycle {settled} {worst}");
        // Facing outward, it first turns at the rate limit: measured 1.970e-4, 6.84e-2.
        let (settled, worst) = track_circle(unicycle(1.0, 360.0, 0.02), 0.0);
        assert!(settled < 4e-4 && worst < 0.14, "unicycle facing outward {settled} {worst}");
    }

    #[test]
    fn extreme_parameters_stay_finite() {
        let tiny = f64::MIN_POSITIVE;
        let models = [
            RobotModel::default(),
            double(1000.0, 1000.0),
            double(tiny, tiny),
            double(1000.0, tiny),
            unicycle(100.0, 3600.0, tiny),
            unicycle(tiny, tiny, MAX_RADIUS_M),
            unicycle(100.0, 3600.0, MAX_RADIUS_M),
            unicycle(tiny, 3600.0, tiny),
        ];
        for model in models {
            model.validate("agents.model").unwrap();
            let mut robots = Robots::new(model, 2);
            let mut p = [Vec2::zeros(), Vec2::new(1.0, 1.0)];
            robots.reset(&p, 3.0);
            for k in 0..1000 {
                let t = k as f64;
                let mut u = [Vec2::new(1e3 * t.sin(), -1e3 * t.cos()), Vec2::new(0.0, 1e-300)];
                robots.advance(&mut p, &mut u, 0.01);
                assert!(p.iter().chain(u.iter()).all(|v| v.x.is_finite() && v.y.is_finite()), "{model:?}");
            }
        }
    }

    #[test]
    fn model_config_defaults_keys_and_bounds() {
        let cfg = |json: &str| crate::error::from_json::<AgentConfig>(json, "agents");
        assert_eq!(cfg(r#"{"model": "double_integrator"}"#).unwrap().robot_model(), double(2.0, 20.0));
        let m = cfg(r#"{"model": "unicycle", "lookahead_m": 0.05}"#).unwrap().robot_model();
        assert_eq!(m, unicycle(1.0, 360.0, 0.05));
        assert_eq!(cfg("{}").unwrap().robot_model(), RobotModel::default());
        assert_eq!(cfg(r#"{"model": "boat"}"#).unwrap_err().key, "agents.model");
        let bad = cfg(r#"{"model": "double_integrator", "max_accel_mps2": -1}"#).unwrap();
        assert_eq!(bad.validate().unwrap_err().key, "agents.max_accel_mps2");
        let bad = cfg(r#"{"model": "unicycle", "lookahead_m": 2}"#).unwrap();
        assert_eq!(bad.validate().unwrap_err().key, "agents.lookahead_m");
        assert!(unicycle(1.0, f64::NAN, 0.02).validate("m").is_err());
        // The keys of a model that is not selected are checked as well.
        let bad = cfg(r#"{"model": "single_integrator", "max_accel_mps2": -5}"#).unwrap();
        assert_eq!(bad.validate().unwrap_err().key, "agents.max_accel_mps2");
        let bad = cfg(r#"{"model": "double_integrator", "max_turn_rate_deg": 0}"#).unwrap();
        assert_eq!(bad.validate().unwrap_err().key, "agents.max_turn_rate_deg");
        // The keys that moved to `disturbances` say where.
        let e = cfg(r#"{"noise_std": 0.01}"#).unwrap().validate().unwrap_err();
        assert_eq!(
            (e.key.as_str(), e.reason.as_str()),
            ("agents.noise_std", "has moved: use disturbances.velocity_noise_mps")
        );
    }
}
