//! cricket_env: the simulation core of cricket-gym.
//!
//! A leg-tracked quadruped (the Cricket) on stairs, simulated with rapier3d, with the motor
//! energy model of Wang & Ramirez-Serrano (AIM 2016, eqs. 3-8) and their centre-of-mass
//! stability criterion. Pure Rust; the Python bindings live in [`python`] behind the
//! `python` feature. See `docs/design.md` for which module owns what.

pub mod climb;
pub mod config;
pub mod energy;
pub mod env;
pub mod error;
pub mod gait;
pub mod kinematics;
pub mod mode_switch;
pub mod rolling;
pub mod sim;
pub mod stability;
pub mod stance;
pub mod terrain;
pub mod tracks;
pub mod trajectory;

#[cfg(feature = "python")]
pub mod python;

pub use config::{JointModel, MotorModel, RobotConfig, SimConfig};
pub use error::{Error, Result};
pub use sim::{Simulation, State, Termination, N_JOINTS, N_TRACKS};
pub use terrain::{Terrain, TerrainKind};
