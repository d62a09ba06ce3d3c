//! GeometricPlanner: reads only the observation's look-ahead wall distances, picks the largest
//! joint angle whose formation fits the narrowest corridor ahead with a margin, steers the tip
//! line to the corridor's middle and the heading along the centre line, and slows down while
//! the formation does not fit yet.
//!
//! At station k (s_k metres along the heading from the tip) the rays give the free interval
//! [−R_k, L_k] across the tip line. At joint angle θ the arrow is w_k(θ) wide there: the full
//! half-span for stations ahead (the formation will pass them), growing from 0 at the tip for
//! stations behind. A lateral shift y of the tip line is safe at station k if
//! −R_k + w_k + r + margin ≤ y ≤ L_k − w_k − r − margin; stations ahead allow for the shift the
//! formation can still make before it gets there. The planner takes the largest θ for which
//! some shift is safe at every station, and steers to the middle of the safe shifts.

use crate::error::{Result, require_at_most, require_non_negative};
use crate::plan::layout::{Layout, THETA_STEPS};
use serde::{Deserialize, Serialize};

/// Stations up to this far ahead (m) tell whether the formation fits where it is now.
const NEAR_M: f64 = 0.3;

/// GeometricPlanner's settings.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct GeometricConfig {
    /// Clearance kept from the walls when planning (m). Default 0.03.
    pub margin_m: f64,
    /// Speed while the formation does not fit where it is (m/s). Default 0.08.
    pub slow_mps: f64,
    /// Heading-error gain (1/s). Default 2.
    pub k_heading: f64,
    /// Lateral gain (1/s). Default 3.
    pub k_lateral: f64,
    /// Slow down while the agents trail their placeholders. Default true.
    pub follow: bool,
}

impl Default for GeometricConfig {
    fn default() -> Self {
        Self { margin_m: 0.03, slow_mps: 0.08, k_heading: 2.0, k_lateral: 3.0, follow: true }
    }
}

/// GeometricPlanner, its tables built for a layout.
#[derive(Clone, Debug)]
pub struct Geometric {
    cfg: GeometricConfig,
    /// `width[k * THETA_STEPS + t]`: the arrow's half-width at station k for θ index t, plus
    /// the radius and the margin (m).
    width: Vec<f64>,
    /// Lateral shift still possible before reaching station k, at half the top rate (m).
    slack: Vec<f64>,
    /// The stations that tell whether the formation fits now.
    near: Vec<usize>,
    /// The station whose middle is steered to when nothing fits.
    middle: usize,
}

impl Geometric {
    /// Validates `cfg` and tabulates it for `lay`.
    pub fn new(cfg: GeometricConfig, lay: &Layout) -> Result<Self> {
        require_at_most("planner.margin_m", cfg.margin_m, 0.5, "m")?;
        for (key, v) in [("slow_mps", cfg.slow_mps), ("k_heading", cfg.k_heading), ("k_lateral", cfg.k_lateral)] {
            require_non_negative(&format!("planner.{key}"), v)?;
        }
        let tan_half: Vec<f64> = lay.thetas.iter().map(|t| (t / 2.0).tan()).collect();
        let mut width = Vec::with_capacity(lay.stations.len() * THETA_STEPS);
        for &s in &lay.stations {
            for (t, &span) in lay.spans.iter().enumerate() {
                let w = if s > 0.0 { span } else { ((-s).max(0.0) * tan_half[t]).min(span) };
                width.push(w + lay.radius + cfg.margin_m);
            }
        }
        let slack =
            lay.stations.iter().map(|&s| 0.5 * lay.lat_max * s.max(0.0) / lay.speed_range.1.max(1e-9)).collect();
        let mut near: Vec<usize> = (0..lay.stations.len()).filter(|&k| lay.stations[k] <= NEAR_M).collect();
        if near.is_empty() {
            // No station that near: the nearest one tells.
            near.extend((0..lay.stations.len()).min_by(|&a, &b| lay.stations[a].total_cmp(&lay.stations[b])));
        }
        let middle = 1.min(lay.stations.len().saturating_sub(1));
        Ok(Self { cfg, width, slack, near, middle })
    }

    /// Its settings.
    pub fn config(&self) -> &GeometricConfig {
        &self.cfg
    }

    /// The action for one observation row.
    pub fn act(&self, lay: &Layout, o: &[f64], out: &mut [f32]) {
        let c = &self.cfg;
        let left = |k: usize| o[lay.left[k]];
        let right = |k: usize| o[lay.right[k]];
        let w = |k: usize, t: usize| self.width[k * THETA_STEPS + t];
        // The largest θ for which some shift is safe at every station, and that shift's range.
        let mut best = None;
        for t in (0..THETA_STEPS).rev() {
            let (mut lo, mut hi, mut wide) = (f64::NEG_INFINITY, f64::INFINITY, true);
            for k in 0..lay.stations.len() {
                let (lo_k, hi_k) = (-right(k) + w(k, t), left(k) - w(k, t));
                wide &= lo_k <= hi_k;
                lo = lo.max(lo_k - self.slack[k]);
                hi = hi.min(hi_k + self.slack[k]);
            }
            if wide && lo <= hi {
                best = Some((t, lo, hi));
                break;
            }
        }
        let (goal, mut shift) = match best {
            Some((t, lo, hi)) => (lay.thetas[t], 0.5 * (lo + hi)),
            None => (lay.thetas[0], 0.5 * (left(self.middle) - right(self.middle))),
        };
        let theta = lay.theta_cmd(o, 0);
        // Whether the current shape is safe where the formation is and just ahead.
        let cur = lay.theta_index(theta);
        let (mut now_lo, mut now_hi) = (f64::NEG_INFINITY, f64::INFINITY);
        for &k in &self.near {
            now_lo = now_lo.max(-right(k) + w(k, cur));
            now_hi = now_hi.min(left(k) - w(k, cur));
        }
        // Half the margin may be used up here: the margin is for planning, not for stopping.
        let tol = 0.5 * c.margin_m;
        let safe_now = now_lo <= tol && now_hi >= -tol;
        // Never steer out of the room the arrow has where it is (a curve ahead moves the far
        // stations' corridor sideways; the heading, not a shift, follows it).
        if now_lo <= now_hi {
            shift = shift.max(now_lo).min(now_hi);
        }
        let v = if safe_now { lay.speed_range.1 } else { c.slow_mps };
        out[lay.speed] = lay.speed_action(if c.follow { lay.follow(o, v) } else { v }) as f32;
        out[lay.lateral_rate] = lay.lateral_action(c.k_lateral * shift) as f32;
        out[lay.turn] = lay.turn_action(-c.k_heading * o[lay.heading]) as f32;
        if let Some(&a) = lay.joint_rate.first() {
            out[a] = lay.joint_action(goal, theta) as f32;
        }
        lay.straighten_others(o, out);
    }
}
