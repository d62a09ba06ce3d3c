//! Agent dynamics (paper §2.4): fully actuated point agents, single integrator ṗ = u,
//! explicit Euler. Project extensions: a speed limit, velocity noise and failed agents.

use crate::error::{ConfigError, Result, require_at_most, require_non_negative, require_up_to};
use crate::sim::geometry::Vec2;
use rand::Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Largest agent radius a config may ask for (m).
pub const MAX_RADIUS_M: f64 = 1.0;

/// Agent parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AgentConfig {
    /// Body radius for collisions (m). Default 0.03.
    pub radius_m: f64,
    /// Speed limit |u| ≤ u_max (m/s); `None` (default) is unlimited.
    pub speed_limit: Option<f64>,
    /// Standard deviation of white velocity noise added to u on each axis (m/s). Default 0.
    pub noise_std: f64,
    /// Agents that stop moving (u = 0) from `fail_time_s` on. Default none.
    pub failed: Vec<usize>,
    /// When the `failed` agents stop (s). Default 0.
    pub fail_time_s: f64,
}

impl Default for AgentConfig {
    fn default() -> Self {
        Self { radius_m: 0.03, speed_limit: None, noise_std: 0.0, failed: Vec::new(), fail_time_s: 0.0 }
    }
}

impl AgentConfig {
    /// Checks every field; `n` is the number of agents.
    pub fn validate(&self, n: usize) -> Result<()> {
        require_up_to("agents.radius_m", self.radius_m, MAX_RADIUS_M, "m")?;
        if let Some(v) = self.speed_limit {
            require_up_to("agents.speed_limit", v, 100.0, "m/s")?;
        }
        require_at_most("agents.noise_std", self.noise_std, 1.0, "m/s")?;
        require_non_negative("agents.fail_time_s", self.fail_time_s)?;
        if let Some(&a) = self.failed.iter().find(|&&a| a >= n) {
            return Err(ConfigError::new("agents.failed", format!("agent index {a} is out of range for {n} agents")));
        }
        Ok(())
    }

    /// Applies limits, failures and noise to the commanded velocities `u` at time `t` (s),
    /// then integrates positions over `dt` (s) by explicit Euler. `u` is left as applied.
    pub fn integrate(&self, positions: &mut [Vec2], u: &mut [Vec2], t: f64, dt: f64, rng: &mut impl Rng) {
        if let Some(vmax) = self.speed_limit {
            for v in u.iter_mut() {
                let s = v.norm();
                if s > vmax {
                    *v *= vmax / s;
                }
            }
        }
        if t >= self.fail_time_s {
            for &a in &self.failed {
                u[a] = Vec2::zeros();
            }
        }
        if self.noise_std > 0.0 {
            for v in u.iter_mut() {
                let nx: f64 = StandardNormal.sample(rng);
                let ny: f64 = StandardNormal.sample(rng);
                *v += self.noise_std * Vec2::new(nx, ny);
            }
        }
        for (p, v) in positions.iter_mut().zip(u.iter()) {
            *p += dt * v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn speed_limit_and_failure() {
        let cfg = AgentConfig { speed_limit: Some(1.0), failed: vec![1], ..Default::default() };
        let mut p = [Vec2::zeros(); 2];
        let mut u = [Vec2::new(3.0, 4.0), Vec2::new(1.0, 0.0)];
        let mut rng = rand::rngs::StdRng::seed_from_u64(0);
        cfg.integrate(&mut p, &mut u, 0.0, 0.1, &mut rng);
        assert!((p[0] - Vec2::new(0.06, 0.08)).norm() < 1e-15);
        assert_eq!(p[1], Vec2::zeros());
    }
}
