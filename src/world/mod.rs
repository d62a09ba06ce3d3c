//! Where the agents fly: walls and their queries (clearance, collisions, look-ahead rays)
//! and courses (a gallery with a centre line, start and exit), fixed or generated.

pub mod build;
pub mod config;
pub mod course;
pub mod gallery;
pub mod generator;
pub(crate) mod grid;
pub mod suite;
