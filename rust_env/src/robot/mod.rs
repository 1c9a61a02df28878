//! The robot as the paper models it, with no physics engine: its configuration (motors,
//! gains, tracks, h_t), the D-H kinematics of Table I, the centre-of-mass stability criterion
//! and the DC-motor energy model (eqs. 3-8). Depends only on [`crate::error`] and
//! [`crate::yaml`].
//! Its statics (the contact forces that balance a stance, generalising the stability
//! criterion to non-coplanar contacts, and those of least motor heat) are small LPs and QPs
//! solved with `clarabel`.

pub mod config;
pub mod energy;
pub mod kinematics;
pub mod stability;
pub mod statics;
