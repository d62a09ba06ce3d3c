//! The RL task: one gallery episode ([`env`]), many at once ([`vec_env`]) and its frames
//! ([`render`]).

pub mod env;
pub mod render;
pub mod vec_env;
pub(crate) mod workers;
