//! Disturbances and faults (a project extension; the paper's agents are perfect): velocity
//! noise, localisation noise on what the link servers fit, a drift field, speed and
//! acceleration limits, agent failures, dropouts, and loss and delay of the joint-angle
//! broadcasts to the link servers. Every draw comes from the run's own RNG.
//!
//! One control period reads [`Disturbances::sense`] (what the link servers see and hear) before
//! the controller and [`Disturbances::apply`] (what the agents do with their commands) after it.

use crate::error::{ConfigError, Result, require_at_most, require_non_negative, require_up_to};
use crate::sim::geometry::Vec2;
use rand::{Rng, RngExt};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// How a failed agent behaves from its failure on.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureMode {
    /// Its motors stop and it holds still (default).
    #[default]
    Stop,
    /// Its motors stop and the drift field carries it.
    Drift,
    /// It keeps flying but its link server no longer sees it (it leaves the fit).
    Lost,
}

/// One agent failing at a time.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FailureConfig {
    /// The agent's index.
    pub agent: usize,
    /// When it fails (s from the start).
    pub time_s: f64,
    /// How. Default `stop`.
    #[serde(default)]
    pub mode: FailureMode,
}

/// Every disturbance, off by default. Units: m, s, m/s, m/s².
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DisturbanceConfig {
    /// Standard deviation of white noise on each agent's velocity, per axis (m/s). Default 0.
    pub velocity_noise_mps: f64,
    /// Standard deviation of the noise on the positions the link servers fit, per axis (m). Default 0.
    pub localisation_noise_m: f64,
    /// A constant velocity added to every agent, e.g. wind or a current (m/s). Default [0, 0].
    pub drift_mps: [f64; 2],
    /// Largest commanded speed an agent follows (m/s). Default unset (unlimited).
    pub speed_limit_mps: Option<f64>,
    /// Largest change of an agent's commanded velocity per second (m/s²). Default unset.
    pub accel_limit_mps2: Option<f64>,
    /// Agents failing at given times. Default none.
    pub failures: Vec<FailureConfig>,
    /// Chance per control period that an agent drops out of its link server's view. Default 0.
    pub dropout_prob: f64,
    /// How long a dropout lasts (s). Default 0.5.
    pub dropout_s: Option<f64>,
    /// Chance that a joint-angle broadcast misses a link server (each link, each period); it
    /// keeps the angles it last heard. Default 0.
    pub broadcast_loss_prob: f64,
    /// Delay of the joint-angle broadcasts (s); rounded to whole control periods. Default 0.
    pub broadcast_delay_s: f64,
}

/// Bounds that keep every output finite (m/s, m, s).
const MAX_SPEED_MPS: f64 = 10.0;
const MAX_DELAY_S: f64 = 10.0;

fn require_probability(key: &str, p: f64) -> Result<()> {
    if (0.0..=1.0).contains(&p) { Ok(()) } else { Err(ConfigError::new(key, format!("must lie in [0, 1], got {p}"))) }
}

impl DisturbanceConfig {
    /// Checks every field for `n` agents; `key` prefixes the names in errors.
    pub fn validate(&self, n: usize, key: &str) -> Result<()> {
        let k = |name: &str| format!("{key}.{name}");
        require_at_most(&k("velocity_noise_mps"), self.velocity_noise_mps, 1.0, "m/s")?;
        require_at_most(&k("localisation_noise_m"), self.localisation_noise_m, 1.0, "m")?;
        for (i, v) in self.drift_mps.iter().enumerate() {
            if !(v.abs() <= MAX_SPEED_MPS) {
                return Err(ConfigError::new(
                    k(&format!("drift_mps[{i}]")),
                    format!("must lie within ±{MAX_SPEED_MPS} m/s"),
                ));
            }
        }
        if let Some(v) = self.speed_limit_mps {
            require_up_to(&k("speed_limit_mps"), v, 100.0, "m/s")?;
        }
        if let Some(a) = self.accel_limit_mps2 {
            require_up_to(&k("accel_limit_mps2"), a, 1000.0, "m/s²")?;
        }
        for (i, f) in self.failures.iter().enumerate() {
            if f.agent >= n {
                return Err(ConfigError::new(
                    k(&format!("failures[{i}].agent")),
                    format!("agent index {} is out of range for {n} agents", f.agent),
                ));
            }
            require_non_negative(&k(&format!("failures[{i}].time_s")), f.time_s)?;
        }
        require_probability(&k("dropout_prob"), self.dropout_prob)?;
        if let Some(d) = self.dropout_s {
            require_up_to(&k("dropout_s"), d, 1e6, "s")?;
        }
        require_probability(&k("broadcast_loss_prob"), self.broadcast_loss_prob)?;
        require_at_most(&k("broadcast_delay_s"), self.broadcast_delay_s, MAX_DELAY_S, "s")
    }

    /// Whether nothing is disturbed: the paper's perfect agents and links.
    pub fn is_off(&self) -> bool {
        !self.disturbs_sensing()
            && self.velocity_noise_mps == 0.0
            && self.drift_mps == [0.0, 0.0]
            && self.speed_limit_mps.is_none()
            && self.accel_limit_mps2.is_none()
            && self.failures.is_empty()
    }

    /// Whether the link servers' inputs are disturbed (dropouts, lost agents, localisation
    /// noise, broadcast loss or delay): if not, the controller runs as in the paper.
    pub fn disturbs_sensing(&self) -> bool {
        self.localisation_noise_m > 0.0
            || self.dropout_prob > 0.0
            || self.broadcast_loss_prob > 0.0
            || self.broadcast_delay_s > 0.0
            || self.failures.iter().any(|f| f.mode == FailureMode::Lost)
    }
}

/// What the link servers have this period.
pub struct Sensed<'a> {
    /// The positions they fit (m): the agents' own, or with localisation noise.
    pub positions: &'a [Vec2],
    /// Which agents they see (`None`: all).
    pub seen: Option<&'a [bool]>,
    /// The joint angles each link server last heard, when one differs from the current
    /// broadcast (`None`: all heard it).
    pub theta_heard: Option<&'a [Vec<f64>]>,
}

impl<'a> Sensed<'a> {
    /// Undisturbed: the agents' own positions, all seen, the current broadcast heard.
    pub fn perfect(positions: &'a [Vec2]) -> Self {
        Self { positions, seen: None, theta_heard: None }
    }
}

/// The disturbances' state over one run: dropouts, the last applied velocities and the
/// broadcasts in flight. Allocated once; [`reset`](Self::reset) at each episode.
#[derive(Clone, Debug)]
pub struct Disturbances {
    /// This run's disturbances (the configured ones, or a draw scaled from them).
    cfg: DisturbanceConfig,
    /// As configured.
    base: DisturbanceConfig,
    dt: f64,
    /// Control periods a broadcast takes this run (at most the ring's length − 1).
    delay_periods: usize,
    seen: Vec<bool>,
    unseen_until: Vec<f64>,
    measured: Vec<Vec2>,
    last_applied: Vec<Vec2>,
    /// The broadcasts of the last delay + 1 control periods, a ring whose latest is at `newest`.
    sent: Vec<Vec<f64>>,
    newest: usize,
    heard: Vec<Vec<f64>>,
}

impl Disturbances {
    /// The state for `n` agents in `k` links with `n_joints` joints and control period `dt` (s).
    pub fn new(cfg: DisturbanceConfig, n: usize, k: usize, n_joints: usize, dt: f64) -> Self {
        let delay_periods = (cfg.broadcast_delay_s / dt).round() as usize;
        Self {
            base: cfg.clone(),
            cfg,
            dt,
            delay_periods,
            seen: vec![true; n],
            unseen_until: vec![f64::NEG_INFINITY; n],
            measured: vec![Vec2::zeros(); n],
            last_applied: vec![Vec2::zeros(); n],
            sent: vec![vec![0.0; n_joints]; delay_periods + 1],
            newest: 0,
            heard: vec![vec![0.0; n_joints]; k],
        }
    }

    /// The config.
    pub fn config(&self) -> &DisturbanceConfig {
        &self.cfg
    }

    /// Draws this run's disturbances: each fault class of the configured ones scaled by its
    /// own uniform draw in [`lo`, `hi`] ⊂ [0, 1] (noises, drift, dropout and loss chances and the
    /// delay; each failure kept with the probability of its draw; the speed and acceleration
    /// limits divided by their draw, so a draw of 0 lifts them).
    pub fn draw_scaled(&mut self, lo: f64, hi: f64, rng: &mut impl Rng) {
        let mut u = || if hi > lo { rng.random_range(lo..=hi) } else { lo };
        let b = &self.base;
        let mut c = b.clone();
        c.velocity_noise_mps = u() * b.velocity_noise_mps;
        c.localisation_noise_m = u() * b.localisation_noise_m;
        let k = u();
        c.drift_mps = [k * b.drift_mps[0], k * b.drift_mps[1]];
        c.dropout_prob = u() * b.dropout_prob;
        c.broadcast_loss_prob = u() * b.broadcast_loss_prob;
        c.broadcast_delay_s = u() * b.broadcast_delay_s;
        if b.speed_limit_mps.is_some() || b.accel_limit_mps2.is_some() {
            let k = u();
            let lift = |l: Option<f64>| l.map(|l| l / k).filter(|l| l.is_finite());
            (c.speed_limit_mps, c.accel_limit_mps2) = (lift(b.speed_limit_mps), lift(b.accel_limit_mps2));
        }
        let keep = u();
        c.failures = b.failures.iter().filter(|_| rng.random_bool(keep)).cloned().collect();
        self.delay_periods = ((c.broadcast_delay_s / self.dt).round() as usize).min(self.sent.len() - 1);
        self.cfg = c;
    }

    /// Sets the velocity noise (m/s), e.g. drawn per episode.
    pub fn set_velocity_noise(&mut self, std_mps: f64) {
        self.cfg.velocity_noise_mps = std_mps;
    }

    /// Sets the speed limit (m/s), e.g. drawn per episode.
    pub fn set_speed_limit(&mut self, limit_mps: Option<f64>) {
        self.cfg.speed_limit_mps = limit_mps;
    }

    /// A new run with the joint angles `theta` known to every link server, every agent seen
    /// and at rest.
    pub fn reset(&mut self, theta: &[f64]) {
        self.seen.iter_mut().for_each(|s| *s = true);
        self.unseen_until.iter_mut().for_each(|t| *t = f64::NEG_INFINITY);
        self.last_applied.iter_mut().for_each(|v| *v = Vec2::zeros());
        for row in self.sent.iter_mut().chain(self.heard.iter_mut()) {
            row.copy_from_slice(theta);
        }
        self.newest = 0;
    }

    /// What the link servers see at time `t` (s) of agents at `positions` while the planner
    /// broadcasts `theta`: localisation noise, dropouts and lost agents, lost and late broadcasts.
    pub fn sense<'a>(&'a mut self, t: f64, positions: &'a [Vec2], theta: &[f64], rng: &mut impl Rng) -> Sensed<'a> {
        if !self.cfg.disturbs_sensing() {
            return Sensed::perfect(positions);
        }
        let c = &self.cfg;
        for (i, seen) in self.seen.iter_mut().enumerate() {
            if c.dropout_prob > 0.0 && t >= self.unseen_until[i] && rng.random_bool(c.dropout_prob) {
                self.unseen_until[i] = t + c.dropout_s.unwrap_or(0.5);
            }
            *seen = t >= self.unseen_until[i];
        }
        for f in c.failures.iter().filter(|f| f.mode == FailureMode::Lost && t >= f.time_s) {
            self.seen[f.agent] = false;
        }
        let sigma = c.localisation_noise_m;
        for (m, p) in self.measured.iter_mut().zip(positions) {
            *m = *p;
            if sigma > 0.0 {
                let (a, b): (f64, f64) = (StandardNormal.sample(rng), StandardNormal.sample(rng));
                *m += sigma * Vec2::new(a, b);
            }
        }
        // The broadcast sent `delay_periods` ago arrives now, at each link server it is not lost to.
        self.newest = (self.newest + 1) % self.sent.len();
        self.sent[self.newest].copy_from_slice(theta);
        let arriving = &self.sent[(self.newest + self.sent.len() - self.delay_periods) % self.sent.len()];
        for heard in self.heard.iter_mut() {
            if c.broadcast_loss_prob == 0.0 || !rng.random_bool(c.broadcast_loss_prob) {
                heard.copy_from_slice(arriving);
            }
        }
        // Link servers that all heard the current broadcast place the linkage as the planner does.
        let stale = self.heard.iter().any(|h| h.as_slice() != theta);
        Sensed { positions: &self.measured, seen: Some(&self.seen), theta_heard: stale.then_some(&self.heard) }
    }

    /// The velocities the agents fly at time `t` (s) for the commanded `u` (m/s), in place:
    /// failures, the speed and acceleration limits, velocity noise and the drift field.
    pub fn apply(&mut self, t: f64, u: &mut [Vec2], rng: &mut impl Rng) {
        let c = &self.cfg;
        let acts = c.speed_limit_mps.is_some() || c.accel_limit_mps2.is_some() || !c.failures.is_empty();
        if !acts && c.velocity_noise_mps == 0.0 && c.drift_mps == [0.0, 0.0] {
            return;
        }
        if let Some(vmax) = c.speed_limit_mps {
            for v in u.iter_mut() {
                let s = v.norm();
                if s > vmax {
                    *v *= vmax / s;
                }
            }
        }
        if let Some(amax) = c.accel_limit_mps2 {
            let dv_max = amax * self.dt;
            for (v, last) in u.iter_mut().zip(self.last_applied.iter_mut()) {
                let dv = *v - *last;
                let n = dv.norm();
                if n > dv_max {
                    *v = *last + dv * (dv_max / n);
                }
                *last = *v;
            }
        }
        let drift = Vec2::new(c.drift_mps[0], c.drift_mps[1]);
        for (i, v) in u.iter_mut().enumerate() {
            let mut modes = c.failures.iter().filter(|f| f.agent == i && t >= f.time_s).map(|f| f.mode);
            let failed = modes.rfind(|m| *m != FailureMode::Lost);
            if failed.is_some() {
                *v = Vec2::zeros();
            }
            // Drawn for every agent, so that a failure shifts no other agent's noise.
            if c.velocity_noise_mps > 0.0 {
                let (nx, ny): (f64, f64) = (StandardNormal.sample(rng), StandardNormal.sample(rng));
                *v += c.velocity_noise_mps * Vec2::new(nx, ny);
            }
            match failed {
                Some(FailureMode::Stop) => *v = Vec2::zeros(),
                _ if drift != Vec2::zeros() => *v += drift,
                _ => {}
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand::rngs::StdRng;

    fn run(cfg: DisturbanceConfig, t: f64, u: Vec2) -> Vec<Vec2> {
        let mut d = Disturbances::new(cfg, 3, 1, 0, 0.01);
        d.reset(&[]);
        let mut v = vec![u; 3];
        d.apply(t, &mut v, &mut StdRng::seed_from_u64(1));
        v
    }

    #[test]
    fn failures_limits_and_drift() {
        let drift = DisturbanceConfig { drift_mps: [0.1, 0.0], ..Default::default() };
        let fail = |mode| FailureConfig { agent: 1, time_s: 1.0, mode };
        let cfg = DisturbanceConfig { failures: vec![fail(FailureMode::Stop)], ..drift.clone() };
        let v = run(cfg.clone(), 2.0, Vec2::new(0.0, 0.3));
        assert_eq!(v, vec![Vec2::new(0.1, 0.3), Vec2::zeros(), Vec2::new(0.1, 0.3)]);
        assert_eq!(run(cfg, 0.5, Vec2::new(0.0, 0.3))[1], Vec2::new(0.1, 0.3), "not failed yet");
        let cfg = DisturbanceConfig { failures: vec![fail(FailureMode::Drift)], ..drift };
        assert_eq!(run(cfg, 2.0, Vec2::new(0.0, 0.3))[1], Vec2::new(0.1, 0.0), "carried by the drift");
        let cfg = DisturbanceConfig { speed_limit_mps: Some(0.2), ..Default::default() };
        assert!((run(cfg, 0.0, Vec2::new(0.0, 0.3))[0].norm() - 0.2).abs() < 1e-15);
        // 1 m/s² over 0.01 s: 0.01 m/s of change per period, from rest.
        let cfg = DisturbanceConfig { accel_limit_mps2: Some(1.0), ..Default::default() };
        assert!((run(cfg, 0.0, Vec2::new(0.0, 0.3))[0].norm() - 0.01).abs() < 1e-15);
    }

    #[test]
    fn broadcasts_arrive_late_or_not_at_all() {
        let cfg = DisturbanceConfig { broadcast_delay_s: 0.03, ..Default::default() };
        let mut d = Disturbances::new(cfg, 2, 2, 1, 0.01);
        d.reset(&[1.0]);
        let p = [Vec2::zeros(), Vec2::new(0.1, 0.0)];
        let rng = &mut StdRng::seed_from_u64(3);
        let heard: Vec<f64> =
            (0..5).map(|i| d.sense(0.01 * i as f64, &p, &[2.0 + i as f64], rng).theta_heard.unwrap()[1][0]).collect();
        assert_eq!(heard, vec![1.0, 1.0, 1.0, 2.0, 3.0], "three periods late");
        let cfg = DisturbanceConfig { broadcast_loss_prob: 1.0, ..Default::default() };
        let mut d = Disturbances::new(cfg, 2, 2, 1, 0.01);
        d.reset(&[1.0]);
        assert_eq!(d.sense(0.0, &p, &[2.0], rng).theta_heard.unwrap()[0], vec![1.0], "never heard");
    }

    #[test]
    fn dropouts_and_lost_agents_leave_the_fit() {
        let lost = FailureConfig { agent: 0, time_s: 0.0, mode: FailureMode::Lost };
        let cfg =
            DisturbanceConfig { failures: vec![lost], dropout_prob: 1.0, dropout_s: Some(0.05), ..Default::default() };
        let mut d = Disturbances::new(cfg, 2, 1, 0, 0.01);
        d.reset(&[]);
        let p = [Vec2::zeros(), Vec2::new(0.1, 0.0)];
        let rng = &mut StdRng::seed_from_u64(3);
        assert_eq!(d.sense(0.0, &p, &[], rng).seen.unwrap(), &[false, false]);
        // Still out before 0.05 s; dropped again (probability 1) the moment it is back.
        assert_eq!(d.sense(0.04, &p, &[], rng).seen.unwrap(), &[false, false]);
        let cfg = DisturbanceConfig { dropout_prob: 0.0, localisation_noise_m: 0.01, ..Default::default() };
        let mut d = Disturbances::new(cfg, 2, 1, 0, 0.01);
        d.reset(&[]);
        let s = d.sense(0.0, &p, &[], rng);
        assert_eq!(s.seen.unwrap(), &[true, true]);
        assert!(s.positions.iter().zip(&p).all(|(m, q)| (m - q).norm() > 0.0 && (m - q).norm() < 0.1));
    }

    #[test]
    fn scaled_draws_span_off_to_as_configured() {
        let lost = FailureConfig { agent: 0, time_s: 0.0, mode: FailureMode::Lost };
        let base = DisturbanceConfig {
            velocity_noise_mps: 0.05,
            drift_mps: [0.0, 0.1],
            speed_limit_mps: Some(0.2),
            broadcast_delay_s: 0.05,
            failures: vec![lost],
            ..Default::default()
        };
        let mut d = Disturbances::new(base.clone(), 2, 1, 1, 0.01);
        let rng = &mut StdRng::seed_from_u64(5);
        d.draw_scaled(1.0, 1.0, rng);
        assert_eq!((d.config(), d.delay_periods), (&base, 5));
        d.draw_scaled(0.0, 0.0, rng);
        let c = d.config();
        assert!(
            c.velocity_noise_mps == 0.0
                && c.drift_mps == [0.0, 0.0]
                && c.failures.is_empty()
                && d.delay_periods == 0
                && c.speed_limit_mps.is_none()
        );
        d.draw_scaled(0.0, 1.0, rng);
        let c = d.config();
        assert!(c.velocity_noise_mps > 0.0 && c.velocity_noise_mps < 0.05 && d.delay_periods <= 5);
        assert!(c.speed_limit_mps.is_some_and(|v| v > 0.2) && c.accel_limit_mps2.is_none());
    }

    #[test]
    fn bad_values_name_the_key() {
        let e = DisturbanceConfig { velocity_noise_mps: 1e300, ..Default::default() }
            .validate(9, "disturbances")
            .unwrap_err();
        assert_eq!(e.key, "disturbances.velocity_noise_mps");
        let bad = FailureConfig { agent: 9, time_s: 0.0, mode: FailureMode::Stop };
        let e =
            DisturbanceConfig { failures: vec![bad], ..Default::default() }.validate(9, "disturbances").unwrap_err();
        assert_eq!(e.key, "disturbances.failures[0].agent");
        let e = DisturbanceConfig { dropout_prob: 1.5, ..Default::default() }.validate(9, "d").unwrap_err();
        assert_eq!(e.key, "d.dropout_prob");
    }
}
