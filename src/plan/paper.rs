//! The paper's planner, Eqs. 13–15, replayed in time: the reference moves along the centre line
//! at 0.2 m/s (Eq. 13), the heading and the tip line are steered onto the centre line, and the
//! first joint angle follows the θ keyframes of Eq. 15 (180° held for 4 s, folded to 60° by
//! 10 s). It ignores the walls, so it fails where a gallery narrows early or off-centre.

use crate::error::{ConfigError, Result};
use crate::plan::layout::Layout;
use crate::sim::schedules::{PAPER_SPEED_MPS, paper_theta_keyframes};
use serde::{Deserialize, Serialize};

/// PaperSchedule's settings.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct PaperConfig {
    /// Forward speed (m/s). Default 0.2, Eq. 13.
    pub speed: f64,
    /// θ keyframes `[t_s, deg]`, times increasing. Default Eq. 15's.
    pub keyframes: Vec<[f64; 2]>,
    /// Heading-error gain (1/s). Default 2.
    pub k_heading: f64,
    /// Lateral-offset gain (1/s). Default 2.
    pub k_lateral: f64,
}

impl Default for PaperConfig {
    fn default() -> Self {
        Self { speed: PAPER_SPEED_MPS, keyframes: paper_theta_keyframes(), k_heading: 2.0, k_lateral: 2.0 }
    }
}

/// PaperSchedule, ready to act.
#[derive(Clone, Debug)]
pub struct Paper {
    cfg: PaperConfig,
    kf_t: Vec<f64>,
    kf_theta: Vec<f64>,
}

impl Paper {
    /// Validates `cfg`.
    pub fn new(cfg: PaperConfig) -> Result<Self> {
        let kf = &cfg.keyframes;
        if kf.is_empty() || kf.iter().flatten().any(|v| !v.is_finite()) {
            return Err(ConfigError::new("planner.keyframes", "needs one or more finite [t_s, deg] pairs"));
        }
        if kf.windows(2).any(|w| w[1][0] < w[0][0]) {
            return Err(ConfigError::new("planner.keyframes", "times must not decrease"));
        }
        for (key, v) in [("speed", cfg.speed), ("k_heading", cfg.k_heading), ("k_lateral", cfg.k_lateral)] {
            crate::error::require_non_negative(&format!("planner.{key}"), v)?;
        }
        let kf_t = kf.iter().map(|k| k[0]).collect();
        let kf_theta = kf.iter().map(|k| k[1].to_radians()).collect();
        Ok(Self { cfg, kf_t, kf_theta })
    }

    /// Eq. 15 at time `t` (s): θ (rad).
    pub fn theta_d(&self, t: f64) -> f64 {
        interp(t, &self.kf_t, &self.kf_theta)
    }

    /// Its settings.
    pub fn config(&self) -> &PaperConfig {
        &self.cfg
    }

    /// The action for one observation row.
    pub fn act(&self, lay: &Layout, o: &[f64], out: &mut [f32]) {
        let c = &self.cfg;
        out[lay.speed] = lay.speed_action(c.speed) as f32;
        out[lay.lateral_rate] = lay.lateral_action(-c.k_lateral * o[lay.lateral]) as f32;
        out[lay.turn] = lay.turn_action(-c.k_heading * o[lay.heading]) as f32;
        if let Some(&a) = lay.joint_rate.first() {
            out[a] = lay.joint_action(self.theta_d(o[lay.time] + lay.env_dt), lay.theta_cmd(o, 0)) as f32;
        }
        lay.straighten_others(o, out);
    }
}

/// Piecewise-linear interpolation through `(xp, fp)`, constant beyond the ends, with numpy's
/// `interp` arithmetic (so the same bits).
fn interp(x: f64, xp: &[f64], fp: &[f64]) -> f64 {
    let n = xp.len();
    if x.is_nan() {
        return x;
    }
    if x < xp[0] {
        return fp[0];
    }
    if x >= xp[n - 1] {
        return fp[n - 1];
    }
    let j = xp.partition_point(|&v| v <= x) - 1;
    if xp[j] == x {
        return fp[j];
    }
    let slope = (fp[j + 1] - fp[j]) / (xp[j + 1] - xp[j]);
    let y = slope * (x - xp[j]) + fp[j];
    if !y.is_nan() {
        return y;
    }
    let y = slope * (x - xp[j + 1]) + fp[j + 1];
    if y.is_nan() && fp[j] == fp[j + 1] { fp[j] } else { y }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eq_15_is_interpolated_between_its_keyframes() {
        let p = Paper::new(PaperConfig::default()).unwrap();
        assert_eq!(p.theta_d(-1.0), std::f64::consts::PI);
        assert_eq!(p.theta_d(2.0), std::f64::consts::PI);
        assert!((p.theta_d(7.0) - 120f64.to_radians()).abs() < 1e-12);
        assert_eq!(p.theta_d(30.0), 60f64.to_radians());
        let bad = PaperConfig { keyframes: vec![[1.0, 90.0], [0.0, 60.0]], ..Default::default() };
        assert_eq!(Paper::new(bad).unwrap_err().key, "planner.keyframes");
    }
}
