//! CentreLinePlanner: sees the whole gallery (the free corridor along the centre line and where
//! the formation is on it), plans the widest joint angle that fits at every arc length, and flies
//! as fast as it can still fold and shift in time. A heuristic that sees the map: it keeps the
//! heading on the centre line, so it is a baseline, not an upper bound (see [`super::oracle`]).
//!
//! At arc length s the corridor is free across the centre line from lo(s) to hi(s). The arrow at
//! joint angle θ is w(θ) wide on either side, narrowing to 0 at the tip for the part behind it;
//! the tip line at offset y fits at s if every station the formation covers leaves room for it
//! with `margin_m`; θ_fit(s) is the largest θ for which some y fits. The planner commands the
//! largest θ from which θ_fit can still be reached at every station ahead (folding at the top
//! joint rate) and that fits where the tip line is now; steers into the room it will need 0.3 m
//! ahead without leaving the room it has; and flies at the top speed unless folding or shifting
//! in time needs it slower. Folds and shifts below a slack do not slow it: the joint and lateral
//! actions finish them within a step or two, and without the slack a fold of a degree left at
//! the station the tip is on would stop the formation.

use crate::error::{ConfigError, Result, require_at_most, require_non_negative};
use crate::plan::layout::{Layout, THETA_STEPS};
use crate::task::env::GalleryEnv;
use crate::world::course::Course;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// How far across the centre line the corridor is looked for (m).
const CORRIDOR_REACH_M: f64 = 3.0;
/// How far ahead of the tip the formation covers stations (m).
const AHEAD_M: f64 = 0.06;
/// The planner steers into the room it will need this far ahead (m).
const STEER_AHEAD_M: f64 = 0.3;

/// CentreLinePlanner's settings.
#[derive(Clone, Debug, Deserialize, Serialize)]
#[serde(deny_unknown_fields, default)]
pub struct CentreLineConfig {
    /// Clearance kept from the walls (m). Default 0.02.
    pub margin_m: f64,
    /// How far ahead it plans (m). Default 3.
    pub horizon_m: f64,
    /// Lateral gain (1/s). Default 3.
    pub k_lateral: f64,
    /// Heading-error gain (1/s). Default 2.
    pub k_heading: f64,
    /// Arc length between planned stations (m). Default 0.02.
    pub step_m: f64,
    /// Slow down while the agents trail their placeholders. Default true.
    pub follow: bool,
    /// Fold the speed rule lets pass (deg): the joint action finishes a fold this small
    /// within a step or two, so it need not stop the formation at the station it is on.
    /// Default 3.
    pub fold_slack_deg: f64,
    /// Shift the speed rule lets pass, as a share of `margin_m`. Default 0.5.
    pub shift_slack: f64,
    /// Folds finish this far before the station that needs them, not at it (m): slack in
    /// time for a student that imitates the rule. Default 0.
    pub lead_m: f64,
}

impl Default for CentreLineConfig {
    fn default() -> Self {
        Self {
            margin_m: 0.02,
            horizon_m: 3.0,
            k_lateral: 3.0,
            k_heading: 2.0,
            step_m: 0.02,
            follow: true,
            fold_slack_deg: 3.0,
            shift_slack: 0.5,
            lead_m: 0.0,
        }
    }
}

/// One course's plan.
#[derive(Clone, Debug)]
pub struct Plan {
    /// Arc length of each station (m).
    s: Vec<f64>,
    /// `low/high[k * THETA_STEPS + t]`: the room of the tip line (offsets, m) with the tip at
    /// station k and the joint angle at θ index t; empty where `low > high`.
    low: Vec<f64>,
    high: Vec<f64>,
    /// The widest θ index that fits at each station (0 where none does).
    fit: Vec<usize>,
}

/// CentreLinePlanner, its tables built for a layout.
#[derive(Clone, Debug)]
pub struct CentreLine {
    cfg: CentreLineConfig,
    tan_half: Vec<f64>,
    /// Station offsets from the tip that the arrow covers: `-behind..=ahead`.
    window: (i64, i64),
    /// Radius plus margin (m).
    clear: f64,
}

impl CentreLine {
    /// Validates `cfg` and tabulates it for `lay`.
    pub fn new(cfg: CentreLineConfig, lay: &Layout) -> Result<Self> {
        require_at_most("planner.margin_m", cfg.margin_m, 0.5, "m")?;
        if !(0.005..=0.2).contains(&cfg.step_m) {
            return Err(ConfigError::new("planner.step_m", format!("must be in [0.005, 0.2] m, got {}", cfg.step_m)));
        }
        if !(cfg.step_m..=100.0).contains(&cfg.horizon_m) {
            return Err(ConfigError::new(
                "planner.horizon_m",
                format!("must be in [step_m, 100] m, got {}", cfg.horizon_m),
            ));
        }
        for (key, v) in [("k_heading", cfg.k_heading), ("k_lateral", cfg.k_lateral)] {
            require_non_negative(&format!("planner.{key}"), v)?;
        }
        require_at_most("planner.fold_slack_deg", cfg.fold_slack_deg, 10.0, "deg")?;
        require_at_most("planner.shift_slack", cfg.shift_slack, 1.0, "")?;
        require_at_most("planner.lead_m", cfg.lead_m, 2.0, "m")?;
        let tan_half: Vec<f64> = lay.thetas.iter().map(|t| (t / 2.0).tan()).collect();
        // The arrow u metres behind its tip is min(u tan(θ/2), span) wide on either side: it
        // covers stations from its depth behind the tip to AHEAD_M ahead.
        let depth = lay.spans.iter().zip(&tan_half).map(|(s, t)| s / t.max(1e-9)).fold(f64::NEG_INFINITY, f64::max);
        let depth = depth.clamp(0.0, 1.0);
        let window =
            (-((depth / cfg.step_m).round_ties_even() as i64), (AHEAD_M / cfg.step_m).round_ties_even() as i64);
        Ok(Self { clear: lay.radius + cfg.margin_m, cfg, tan_half, window })
    }

    /// The plan of `course`.
    pub fn plan(&self, lay: &Layout, course: &Course) -> Plan {
        let step = self.cfg.step_m;
        let n = (course.length() / step).floor() as usize + 1;
        let s: Vec<f64> = (0..n).map(|i| i as f64 * step).collect();
        let (lo, hi): (Vec<f64>, Vec<f64>) =
            s.iter().map(|&s| course.free_interval(s, CORRIDOR_REACH_M, step / 4.0).unwrap_or((0.0, 0.0))).unzip();
        let mut low = vec![f64::NEG_INFINITY; n * THETA_STEPS];
        let mut high = vec![f64::INFINITY; n * THETA_STEPS];
        for o in self.window.0..=self.window.1 {
            let behind = (-o as f64 * step).max(0.0);
            for k in 0..n {
                let kk = (k as i64 + o).clamp(0, n as i64 - 1) as usize;
                for t in 0..THETA_STEPS {
                    let span = lay.spans[t];
                    let w = if o < 0 { (behind * self.tan_half[t]).min(span) } else { span } + self.clear;
                    let at = k * THETA_STEPS + t;
                    low[at] = low[at].max(lo[kk] + w);
                    high[at] = high[at].min(hi[kk] - w);
                }
            }
        }
        let fit = (0..n)
            .map(|k| {
                (0..THETA_STEPS).rev().find(|&t| low[k * THETA_STEPS + t] <= high[k * THETA_STEPS + t]).unwrap_or(0)
            })
            .collect();
        Plan { s, low, high, fit }
    }

    /// Its settings.
    pub fn config(&self) -> &CentreLineConfig {
        &self.cfg
    }

    /// The action for `env`'s observation row `o` (the tip's arc length read from `env`).
    pub fn act(&self, lay: &Layout, o: &[f64], plan: &Plan, env: &GalleryEnv, out: &mut [f32]) {
        let s_tip = env.course().project(env.positions()[lay.tip_agent]).s;
        let c = &self.cfg;
        let (s, nt) = (&plan.s, THETA_STEPS);
        let k0 = ((s_tip / c.step_m).round_ties_even().max(0.0) as usize).min(s.len() - 1);
        let end = s.len().min(k0 + (c.horizon_m / c.step_m) as usize + 1);
        let theta = lay.theta_cmd(o, 0);
        let y = o[lay.lateral];
        let (v_max, now) = (lay.speed_range.1, lay.theta_index(theta));
        let room = |k: usize| {
            let it = plan.fit[k].min(now);
            (plan.low[k * nt + it], plan.high[k * nt + it])
        };
        // Slow enough to fold and to shift before each station ahead; the widest angle from
        // which every station ahead can still be reached at top speed.
        let (mut v, mut goal) = (v_max, PI);
        let (fold_slack, shift_slack) = (c.fold_slack_deg.to_radians(), c.shift_slack * c.margin_m);
        for (k, &s_k) in s.iter().enumerate().take(end).skip(k0) {
            let dist = (s_k - s_tip).max(1e-3);
            let theta_fit = lay.thetas[plan.fit[k]];
            let fold = theta - theta_fit - fold_slack;
            if fold > 1e-3 {
                v = v.min(lay.rate_max * (dist - c.lead_m).max(1e-3) / fold);
            }
            let (low, high) = room(k);
            let shift = (low - y).max(y - high) - shift_slack;
            if shift > 1e-3 {
                v = v.min(0.5 * lay.lat_max * dist / shift);
            }
            goal = goal.min(theta_fit + lay.rate_max * (dist - c.lead_m).max(0.0) / v_max);
        }
        goal = goal.min(lay.thetas[plan.fit[k0]]);
        // Open no wider than fits where the tip line is now (shift first, then open).
        let here = k0 * nt;
        if let Some(t) = (0..nt).rev().find(|&t| plan.low[here + t] <= y + 1e-3 && y - 1e-3 <= plan.high[here + t]) {
            goal = goal.min(lay.thetas[t]);
        }
        let j = (end - k0 - 1).min((STEER_AHEAD_M / c.step_m) as usize);
        let (low_j, high_j) = room(k0 + j);
        let mut y_goal = if low_j <= high_j { y.max(low_j).min(high_j) } else { 0.5 * (low_j + high_j) };
        let (low_0, high_0) = room(k0);
        if low_0 <= high_0 {
            // Never leave the room the arrow has where it is.
            y_goal = y_goal.max(low_0).min(high_0);
        }
        out[lay.speed] = lay.speed_action(if c.follow { lay.follow(o, v) } else { v }) as f32;
        out[lay.lateral_rate] = lay.lateral_action(c.k_lateral * (y_goal - y)) as f32;
        out[lay.turn] = lay.turn_action(-c.k_heading * o[lay.heading]) as f32;
        if let Some(&a) = lay.joint_rate.first() {
            out[a] = lay.joint_action(goal, theta) as f32;
        }
        lay.straighten_others(o, out);
    }
}
