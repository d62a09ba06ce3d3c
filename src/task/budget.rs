//! The memory budget: what an env or a batch will allocate, estimated from the config's sizes
//! before anything is allocated, and refused past `memory_budget_mb`, naming the key that
//! drives the estimate and the estimate itself.
//!
//! The per-item sizes are upper bounds of what this build allocates, from the peak resident
//! memory of batches of envs (`tests/python/test_budget.py` checks the estimate within 5×).

use crate::error::{ConfigError, Result};
use crate::task::config::EnvConfig;
use crate::world::config::CourseConfig;

/// The default budget (MB).
pub const DEFAULT_MEMORY_BUDGET_MB: f64 = 4096.0;
/// An env's fixed state and buffers (measured: 10 kB with a 4 m course).
const ENV_BYTES: f64 = 8_192.0;
/// Per agent of one env: state, placeholders, controller and disturbance scratch (measured 76 B).
const AGENT_BYTES: f64 = 128.0;
/// Per metre of an env's course: walls, centre line and distance index (measured 1.2 kB).
const COURSE_BYTES_PER_M: f64 = 1_536.0;
/// Per metre of a pool's gallery (measured 0.3 kB a metre of the longest).
const POOL_BYTES_PER_M: f64 = 512.0;
/// Per slot of the broadcast delay ring, over 8 bytes a joint (measured 56 B with one joint).
const DELAY_SLOT_BYTES: f64 = 48.0;
/// Per cross-line of a swept reading: its offset, station, ray and exit (f64 pairs).
const LINE_BYTES: f64 = 48.0;

/// What a config allocates: its largest terms, each with the key that drives it.
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// (key, bytes), one per env unless the key says otherwise.
    per_env: Vec<(&'static str, f64)>,
    /// (key, bytes) shared by every env of a batch (a pool's galleries).
    shared: Vec<(&'static str, f64)>,
}

impl Estimate {
    /// What one env of `cfg` allocates, for a linkage of `n_agents` and `n_joints`.
    pub fn env(cfg: &EnvConfig, n_agents: usize, n_joints: usize) -> Self {
        let mut per_env = vec![
            ("num_envs", ENV_BYTES),
            ("linkage", AGENT_BYTES * n_agents as f64),
            ("disturbances.broadcast_delay_s", delay_ring_bytes(cfg.disturbances.broadcast_delay_s, cfg.dt, n_joints)),
        ];
        if cfg.sensing.sweep_m > 0.0 {
            per_env.push(("sensing.sweep_m", LINE_BYTES * cfg.sensing.cross_lines().0.len() as f64));
        }
        let mut shared = vec![];
        match &cfg.gallery {
            CourseConfig::Random(r) => per_env.push(("gallery.length_m", COURSE_BYTES_PER_M * r.longest_m())),
            CourseConfig::Pool { size, random, .. } => {
                shared.push(("gallery.size", *size as f64 * POOL_BYTES_PER_M * random.longest_m()))
            }
            _ => {}
        }
        Self { per_env, shared }
    }

    /// Bytes for a batch of `num_envs`.
    pub fn bytes(&self, num_envs: usize) -> f64 {
        let sum = |terms: &[(&str, f64)]| terms.iter().map(|t| t.1).sum::<f64>();
        num_envs as f64 * sum(&self.per_env) + sum(&self.shared)
    }

    /// Fails past `budget_mb` for a batch of `num_envs`, naming the key whose term is largest
    /// (`num_envs` when more than one env makes the difference).
    pub fn check(&self, num_envs: usize, budget_mb: f64) -> Result<()> {
        let total = self.bytes(num_envs);
        if total <= budget_mb * 1e6 {
            return Ok(());
        }
        let (mut key, mut largest) = ("num_envs", 0.0);
        for &(k, b) in self.per_env.iter().chain(&self.shared) {
            if b > largest {
                (key, largest) = (k, b);
            }
        }
        if num_envs > 1 && self.bytes(1) <= budget_mb * 1e6 {
            key = "num_envs";
        }
        Err(refusal(key, total, num_envs, budget_mb))
    }
}

/// The broadcast delay ring's bytes for a delay of `delay_s` at simulator step `dt`.
pub fn delay_ring_bytes(delay_s: f64, dt: f64, n_joints: usize) -> f64 {
    ((delay_s / dt).round() + 1.0) * (DELAY_SLOT_BYTES + 8.0 * n_joints as f64)
}

/// Fails if `bytes` for one run, driven by `key`, pass `budget_mb`.
pub fn check_bytes(key: &str, bytes: f64, budget_mb: f64) -> Result<()> {
    if bytes <= budget_mb * 1e6 { Ok(()) } else { Err(refusal(key, bytes, 1, budget_mb)) }
}

fn refusal(key: &str, bytes: f64, num_envs: usize, budget_mb: f64) -> ConfigError {
    let envs = if num_envs == 1 { String::new() } else { format!(" for {num_envs} envs") };
    ConfigError::new(
        key,
        format!(
            "would allocate about {}{envs}, past the memory budget of {budget_mb} MB (`memory_budget_mb`)",
            human(bytes)
        ),
    )
}

/// `bytes` in MB, GB or TB.
fn human(bytes: f64) -> String {
    match bytes {
        b if b < 1e9 => format!("{:.1} MB", b / 1e6),
        b if b < 1e12 => format!("{:.1} GB", b / 1e9),
        b => format!("{:.3e} TB", b / 1e12),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(json: &str) -> EnvConfig {
        EnvConfig::from_json(json).unwrap()
    }

    #[test]
    fn the_largest_term_is_named() {
        let e = Estimate::env(&cfg(r#"{"dt": 1e-9, "disturbances": {"broadcast_delay_s": 10}}"#), 9, 1);
        let err = e.check(1, DEFAULT_MEMORY_BUDGET_MB).unwrap_err();
        assert_eq!(err.key, "disturbances.broadcast_delay_s", "{err}");
        assert!(err.reason.contains("560.0 GB"), "{err}"); // 1e10 slots of 56 B
        let e = Estimate::env(&EnvConfig::default(), 9, 1);
        assert!(e.check(4096, DEFAULT_MEMORY_BUDGET_MB).is_ok());
        assert_eq!(e.check(10_000_000, DEFAULT_MEMORY_BUDGET_MB).unwrap_err().key, "num_envs");
        let pool = Estimate::env(&cfg(r#"{"gallery": {"kind": "pool", "size": 1000}}"#), 9, 1);
        assert_eq!(
            pool.bytes(2) - pool.bytes(1),
            Estimate::env(&cfg(r#"{"gallery": {"kind": "paper"}}"#), 9, 1).bytes(1)
        );
        assert_eq!(pool.check(1, 1.0).unwrap_err().key, "gallery.size");
    }
}
