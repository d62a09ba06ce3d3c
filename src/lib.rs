//! # vl-gym core
//!
//! A simulator of multi-agent formation control by the *virtual linkage* method
//! ("Reconfigurable Formation Control of Multi-Agents Using Virtual Linkage Approach",
//! Applied Sciences 2018, 8(7), 1109). Agents are fitted into rigid virtual links joined by
//! virtual joints; changing a joint angle reconfigures the formation.
//!
//! Layers, each depending only on those before it:
//! - [`sim`]: the paper's method ([`sim::geometry`] → [`sim::linkage`] → [`sim::controller`],
//!   with [`sim::agents`], [`sim::schedules`] (the reference schedules) and
//!   [`sim::communication`]);
//! - [`world`]: galleries and courses;
//! - [`scenario`]: a paper scenario (sim plus an optional gallery) run whole;
//! - [`task`]: the RL task over one and many episodes;
//! - [`plan`]: the analytic planners over a task, batched.
//!
//! Each type has one public path, through its layer's module.
//!
//! The `python` feature adds the `vl_gym._core` extension module.
//! Units are SI (m, s, rad); degrees appear only in config keys ending in `_deg`.

pub mod error;
pub mod plan;
pub mod scenario;
pub mod sim;
pub mod tagged;
pub mod task;
pub mod world;

#[cfg(feature = "python")]
mod python;
