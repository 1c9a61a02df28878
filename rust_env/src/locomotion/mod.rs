//! Locomotion, scripted on top of the physics: quintic joint trajectories (eq. 2), Cartesian
//! stance control, the paper's movement loops and climbing gait, rolling with flipper
//! reconfiguration, and the Fig. 7 mode-switch rule. Depends on [`crate::physics`] and
//! [`crate::robot`].

pub mod climb;
pub mod gait;
pub mod mode_switch;
pub mod params;
pub mod planner;
pub mod posture;
pub mod rolling;
pub mod stance;
pub mod trajectory;
