//! # vl-gym core
//!
//! A simulator of multi-agent formation control by the *virtual linkage* method
//! ("Reconfigurable Formation Control of Multi-Agents Using Virtual Linkage Approach",
//! Applied Sciences 2018, 8(7), 1109). Agents are fitted into rigid virtual links joined by
//! virtual joints; changing a joint angle reconfigures the formation.
//!
//! Layers, each depending only on those before it:
//! - [`sim`]: the paper's method ([`geometry`] → [`linkage`] → [`controller`], with
//!   [`agents`], [`planner`] (the reference schedules) and [`communication`]);
//! - [`world`]: galleries and courses;
//! - [`scenario`]: a paper scenario (sim plus an optional gallery) run whole;
//! - [`task`]: the RL task over one and many episodes.
//!
//! The `python` feature adds the `vl_gym._core` extension module.
//! Units are SI (m, s, rad); degrees appear only in config keys ending in `_deg`.

pub mod error;
pub mod scenario;
pub mod sim;
pub mod task;
pub mod world;

#[cfg(feature = "python")]
mod python;

// The flat paths of earlier versions keep working.
pub use sim::schedules as planner;
pub use sim::{agents, communication, controller, geometry, linkage};
pub use task::{render, vec_env};

/// The flat path of earlier versions: [`task::env`] with its config.
pub mod env {
    pub use crate::task::config::*;
    pub use crate::task::env::*;
}

/// The flat path of earlier versions: [`world::course`] with its config and generator.
pub mod course {
    pub use crate::world::config::{CourseConfig, RandomGalleryConfig};
    pub use crate::world::course::*;
    pub use crate::world::generator::random_course;
}

/// The flat path of earlier versions: [`world::gallery`] with its config types.
pub mod gallery {
    pub use crate::world::config::{GalleryConfig, WallConfig};
    pub use crate::world::gallery::*;
}

pub use error::{ConfigError, Result};
pub use geometry::{Pose2, Vec2, rigid_fit};
pub use linkage::{Linkage, LinkageConfig};
pub use scenario::{Scenario, ScenarioConfig, Trajectory};
