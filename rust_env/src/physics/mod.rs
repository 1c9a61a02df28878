//! The physics: the terrain (height map and boxes), the track drives as conveyor contacts,
//! and [`sim::Simulation`], which builds the rapier world from the URDF and the configs and
//! steps it. Depends on [`crate::robot`]; the only layer that touches rapier's pipeline.

pub mod config;
pub mod sim;
pub mod terrain;
pub mod tracks;
