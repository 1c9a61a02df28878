//! The robot as the paper models it, with no physics engine: its configuration (motors,
//! gains, tracks, h_t), the D-H kinematics of Table I, the centre-of-mass stability criterion
//! and the DC-motor energy model (eqs. 3-8). Depends only on [`crate::error`] and
//! [`crate::yaml`].

pub mod config;
pub mod energy;
pub mod kinematics;
pub mod stability;
