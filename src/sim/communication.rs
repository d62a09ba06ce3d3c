//! Communication cost of reconfiguration (paper §3.4, §4.4) and per-server load.
//!
//! A virtual structure refreshes every agent's relative position, 3·K bits each:
//! B_VS = 3·K·N / T. A virtual linkage broadcasts one angle per link server: B_VL = k·K / T.

use crate::error::{Result, require_up_to};
use serde::{Deserialize, Serialize};

/// Communication parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CommunicationConfig {
    /// K, bits per transmitted coordinate or angle. Default 32.
    pub bits_per_coordinate: u32,
    /// T, the reconfiguration period used for the bandwidth figures (s). Default 1.
    pub reconfig_period_s: f64,
}

impl Default for CommunicationConfig {
    fn default() -> Self {
        Self { bits_per_coordinate: 32, reconfig_period_s: 1.0 }
    }
}

impl CommunicationConfig {
    /// Checks every field.
    pub fn validate(&self) -> Result<()> {
        if !(1..=64).contains(&self.bits_per_coordinate) {
            return Err(crate::error::ConfigError::new("communication.bits_per_coordinate", "must lie in 1..=64"));
        }
        require_up_to("communication.reconfig_period_s", self.reconfig_period_s, 1e6, "s")
    }
}

/// Communication figures for N agents in k links.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Communication {
    /// Links k.
    pub k: usize,
    /// Agents N.
    pub n: usize,
    /// Bits to reconfigure the linkage once, k·K.
    pub bits_per_reconfig_linkage: u64,
    /// Bits to reconfigure a virtual structure once, 3·K·N.
    pub bits_per_reconfig_vs: u64,
    /// B_VL = k·K / T (bit/s).
    pub bandwidth_linkage_bps: f64,
    /// B_VS = 3·K·N / T (bit/s).
    pub bandwidth_vs_bps: f64,
    /// B_VL / B_VS = k / (3N).
    pub ratio: f64,
    /// Most agents one link server talks to.
    pub linkage_server_load: usize,
    /// Agents the single virtual-structure server talks to, N.
    pub vs_server_load: usize,
}

impl Communication {
    /// The figures for `k` links over `n` agents whose largest link has `largest_link` agents.
    pub fn new(k: usize, n: usize, largest_link: usize, cfg: &CommunicationConfig) -> Self {
        let kb = cfg.bits_per_coordinate as u64;
        let vl = k as u64 * kb;
        let vs = 3 * kb * n as u64;
        Self {
            k,
            n,
            bits_per_reconfig_linkage: vl,
            bits_per_reconfig_vs: vs,
            bandwidth_linkage_bps: vl as f64 / cfg.reconfig_period_s,
            bandwidth_vs_bps: vs as f64 / cfg.reconfig_period_s,
            ratio: vl as f64 / vs as f64,
            linkage_server_load: largest_link,
            vs_server_load: n,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_ratios() {
        let c = Communication::new(2, 9, 5, &CommunicationConfig::default());
        assert!((c.ratio - 2.0 / 27.0).abs() < 1e-15);
        assert_eq!((c.bits_per_reconfig_linkage, c.bits_per_reconfig_vs), (64, 864));
        let full = Communication::new(9, 9, 2, &CommunicationConfig::default());
        assert!((full.ratio - 1.0 / 3.0).abs() < 1e-15);
    }
}
