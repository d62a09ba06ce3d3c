//! # vl-gym core
//!
//! A simulator of multi-agent formation control by the *virtual linkage* method
//! ("Reconfigurable Formation Control of Multi-Agents Using Virtual Linkage Approach",
//! Applied Sciences 2018, 8(7), 1109). Agents are fitted into rigid virtual links joined by
//! virtual joints; changing a joint angle reconfigures the formation.
//!
//! Layers, each depending only on those before it: [`geometry`] (SE(2), rigid fit) →
//! [`linkage`] (links, kinematics, two-stage fit) → [`controller`] (one control period);
//! beside the controller sit [`agents`], [`gallery`] and [`planner`]; [`scenario`] turns a
//! config into a run. The `python` feature adds the `vl_gym._core` extension module.
//!
//! Units are SI (m, s, rad); degrees appear only in config keys ending in `_deg`.

pub mod agents;
pub mod communication;
pub mod controller;
pub mod course;
pub mod env;
pub mod error;
pub mod gallery;
pub mod geometry;
pub mod grid;
pub mod linkage;
pub mod planner;
pub mod render;
pub mod scenario;
pub mod vec_env;
pub mod workers;

#[cfg(feature = "python")]
mod python;

pub use error::{ConfigError, Result};
pub use geometry::{Pose2, Vec2, rigid_fit};
pub use linkage::{Linkage, LinkageConfig};
pub use scenario::{Scenario, ScenarioConfig, Trajectory};
