//! cricket_env: the simulation core of cricket-gym.
//!
//! A leg-tracked quadruped (the Cricket) on stairs, simulated with rapier3d, with the motor
//! energy model of Wang & Ramirez-Serrano (AIM 2016, eqs. 3-8) and their centre-of-mass
//! stability criterion. Pure Rust; the Python bindings live in `python` behind the `python`
//! feature. The modules are layers, each depending only on the ones above it in this list:
//!
//! - [`error`], [`yaml`]: the error type and config-file reading;
//! - [`robot`]: the paper's robot model (config, kinematics, stability, energy);
//! - [`physics`]: terrain, tracks and the rapier [`Simulation`];
//! - [`locomotion`]: trajectories, stance control, the climbing gait, rolling, the mode switch;
//! - [`env`]: the reinforcement-learning environments and their vector form;
//! - `python` (feature `python`): the pyo3 bindings.
//!
//! See `docs/design.md` for which module owns what.

pub mod env;
pub mod error;
pub mod locomotion;
pub mod physics;
pub mod robot;
pub mod yaml;

#[cfg(feature = "python")]
pub mod python;

pub use error::{Error, Result};
pub use physics::config::{JointModel, SimConfig};
pub use physics::sim::{Simulation, State, Termination, N_JOINTS, N_TRACKS};
pub use physics::terrain::{Terrain, TerrainKind};
pub use robot::config::{MotorModel, RobotConfig};
