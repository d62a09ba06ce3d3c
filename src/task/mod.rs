//! The RL task: its config ([`config`]), the table of its interface ([`spec`]), one gallery
//! episode ([`env`]), many at once ([`vec_env`]), the simulator steps of both ([`lanes`]) and
//! its frames ([`render`]).

pub mod budget;
pub mod config;
pub mod env;
pub(crate) mod lanes;
pub mod render;
pub mod spec;
pub mod vec_env;
pub(crate) mod workers;
