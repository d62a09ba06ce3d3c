//! The paper's method, nothing about RL or galleries: planar poses and the rigid fit, the
//! virtual linkage, one control period, the agents and their disturbances, the reference
//! schedules and the cost of reconfiguration in bits.

pub mod agents;
pub mod communication;
pub mod controller;
pub mod disturbances;
pub mod geometry;
pub mod lanes;
pub mod linkage;
pub mod schedules;
