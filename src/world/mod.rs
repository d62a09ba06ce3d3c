//! Where the agents fly: walls and their queries (clearance, collisions, look-ahead rays)
//! and courses (a gallery with a centre line, start and exit), fixed or generated.

pub mod bound;
pub mod build;
pub(crate) mod centreline;
pub mod config;
pub(crate) mod corridor;
pub mod course;
pub mod gallery;
pub mod generator;
pub(crate) mod grid;
pub(crate) mod pillars;
pub mod suite;
pub(crate) mod thin;
