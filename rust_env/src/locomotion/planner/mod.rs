//! A search-based climbing planner: a graph of stances searched with weighted A* for the
//! sequence of motions of least predicted energy, up or down any step, block or staircase.
//!
//! - [`model`]: the robot and the terrain as the planner sees them (where a track can rest,
//!   inverse kinematics, centre of mass, clearance, margin, least-heat contact forces).
//! - [`search`]: the stance graph and its search (`pathfinding`'s A*).
//! - [`execute`]: carrying a plan out through the simulation, re-planning when the measured
//!   state drifts from it.
//!
//! A node is a stance: the four tracks' placements and a body pose, every track down. An edge
//! is one motion: a **step** (the body shifts over the four planted tracks to a pose from
//! which one leg can lift with the configured margin, then that leg swings to a new placement:
//! lift, carry over the terrain, lower, the track carried at its own pitch or nose-up over
//! an edge), a **shift** (the body moves over the four planted tracks, the belts still), a
//! **slide** (one level track driven along its level by its belt while its leg follows, the
//! body still), or a **roll** (every track level, the belts drive the whole robot, the
//! joints still). An edge is feasible when every
//! configuration along it reaches its tracks by inverse kinematics within the joint limits,
//! clears the terrain and itself, and is in static equilibrium on the tracks that stay down
//! with the paper's stability margin at least the minimum (the least-heat contact-force QP of
//! [`crate::robot::statics`], which also bounds every joint torque by its motor's limit). Its
//! cost is its predicted energy (eqs. 3-8: the least-heat holding heat over the motion's
//! duration under the joint acceleration limit, plus positive mechanical work), plus a weight
//! times its duration.

pub mod execute;
pub mod model;
pub mod search;

use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::yaml::in_range;

/// The planner's parameters (`planner:` of `configs/gait/climb.yaml`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PlannerParams {
    /// Carry climbs out with this planner instead of the rule-based one.
    pub enabled: bool,
    /// Spacing of candidate track placements along x (m).
    pub lattice_m: f64,
    /// Longest swing of a track along x (m).
    pub max_step_m: f64,
    /// Longest backward swing of a track (m).
    pub max_back_step_m: f64,
    /// Tip-down tilts a planted track may take (rad; 0 = level, negative = wrist down).
    pub tilts_rad: Vec<f64>,
    /// Legs whose swings may flip the knee to the other branch, in the air (indices 0-3:
    /// fl, fr, rl, rr).
    pub knee_flip_legs: Vec<usize>,
    /// How far a swinging track lifts above the highest terrain under its path (m).
    pub clearance_m: f64,
    /// Minimum static stability margin of every stance and lift (m).
    pub min_margin_m: f64,
    /// Extra margin planned for a lift, eaten by the joints' compliance (m).
    pub lift_margin_m: f64,
    /// Least gap between the body and the terrain (m).
    pub body_clearance_m: f64,
    /// Least gap between an upper link and the terrain (m).
    pub link_clearance_m: f64,
    /// Least length of a level track resting on its level (m).
    pub min_support_m: f64,
    /// Body centre's preferred height above the mean of the tracks' axes (m).
    pub body_height_m: f64,
    /// Body heights tried around the preferred one (m).
    pub body_dz_m: Vec<f64>,
    /// Body pitches tried around the tracks' slope (rad).
    pub body_dpitch_rad: Vec<f64>,
    /// Sideways body shifts tried (m).
    pub side_shifts_m: Vec<f64>,
    /// Longest body shift along x before a lift (m).
    pub max_body_shift_m: f64,
    /// Spacing of the body shifts tried (m).
    pub body_step_m: f64,
    /// Slides tried (m).
    pub slides_m: Vec<f64>,
    /// Rolls tried (m).
    pub rolls_m: Vec<f64>,
    /// Body shifts over four planted tracks tried (m, +x forward).
    pub shifts_m: Vec<f64>,
    /// Least normal force on a planted contact (N).
    pub min_normal_n: f64,
    /// Energy-time trade: cost = energy (J) + this × duration (s).
    pub time_weight_j_per_s: f64,
    /// The heuristic's energy of the swing each track off the goal level still needs (J;
    /// fl, fr, rl, rr).
    pub heuristic_step_j: [f64; 4],
    /// Weighted A*'s heuristic weight (1 = A*).
    pub heuristic_weight: f64,
    /// Expansions before the search gives up.
    pub max_expansions: usize,
    /// Re-plan when a planted track is this far from its plan (m).
    pub replan_track_m: f64,
    /// Re-plans allowed in one climb.
    pub max_replans: usize,
    /// The belts' rolling resistance the planner predicts (share of the load).
    pub rolling_resistance: f64,
}

impl Default for PlannerParams {
    fn default() -> Self {
        PlannerParams {
            enabled: false,
            lattice_m: 0.04,
            max_step_m: 0.45,
            max_back_step_m: 0.2,
            tilts_rad: vec![0.0, 0.3, 0.4, 0.5, 0.6, 0.9, 1.2, -0.3],
            knee_flip_legs: Vec::new(),
            clearance_m: 0.05,
            min_margin_m: 0.02,
            lift_margin_m: 0.03,
            body_clearance_m: 0.03,
            link_clearance_m: 0.01,
            min_support_m: 0.12,
            body_height_m: 0.17,
            body_dz_m: vec![0.0, 0.03, -0.03, 0.06, 0.09, -0.06, 0.12, 0.15],
            body_dpitch_rad: vec![0.0, 0.1, -0.1, 0.2, -0.2],
            side_shifts_m: vec![0.0],
            max_body_shift_m: 0.3,
            body_step_m: 0.02,
            slides_m: vec![0.1, 0.2, -0.1],
            rolls_m: vec![0.05, 0.1, 0.2, 0.4],
            shifts_m: vec![0.1, 0.2, -0.1],
            min_normal_n: 2.0,
            time_weight_j_per_s: 0.0,
            heuristic_step_j: [10.0, 10.0, 20.0, 20.0],
            heuristic_weight: 5.0,
            max_expansions: 3000,
            replan_track_m: 0.05,
            max_replans: 4,
            rolling_resistance: 0.03,
        }
    }
}

impl PlannerParams {
    /// Check every value's range; errors name the field (under `planner.`).
    pub fn validate(&self, source: &str) -> Result<()> {
        for (name, v, lo, hi) in [
            ("planner.lattice_m", self.lattice_m, 0.005, 0.5),
            ("planner.max_step_m", self.max_step_m, 0.01, 1.5),
            ("planner.max_back_step_m", self.max_back_step_m, -1e-12, 1.0),
            ("planner.clearance_m", self.clearance_m, -1e-12, 0.5),
            ("planner.min_margin_m", self.min_margin_m, -1e-12, 0.3),
            ("planner.lift_margin_m", self.lift_margin_m, -1e-12, 0.3),
            (
                "planner.body_clearance_m",
                self.body_clearance_m,
                -1e-12,
                0.3,
            ),
            (
                "planner.link_clearance_m",
                self.link_clearance_m,
                -1e-12,
                0.3,
            ),
            ("planner.min_support_m", self.min_support_m, -1e-12, 1.0),
            ("planner.body_height_m", self.body_height_m, 0.0, 1.0),
            (
                "planner.max_body_shift_m",
                self.max_body_shift_m,
                -1e-12,
                1.0,
            ),
            ("planner.body_step_m", self.body_step_m, 0.005, 0.5),
            ("planner.min_normal_n", self.min_normal_n, -1e-12, 100.0),
            (
                "planner.time_weight_j_per_s",
                self.time_weight_j_per_s,
                -1e-12,
                1e4,
            ),
            (
                "planner.heuristic_weight",
                self.heuristic_weight,
                1.0 - 1e-12,
                100.0,
            ),
            ("planner.replan_track_m", self.replan_track_m, 0.001, 1.0),
            (
                "planner.rolling_resistance",
                self.rolling_resistance,
                -1e-12,
                1.0,
            ),
        ] {
            in_range(source, name, v, lo, hi)?;
        }
        if self.max_expansions == 0 {
            return Err(crate::error::Error::config(
                source,
                "planner.max_expansions",
                "must be at least 1, got 0",
            ));
        }
        if let Some(l) = self.knee_flip_legs.iter().find(|&&l| l > 3) {
            return Err(crate::error::Error::config(
                source,
                "planner.knee_flip_legs",
                format!("leg indices are 0-3 (fl, fr, rl, rr), got {l}"),
            ));
        }
        if let Some(v) = self
            .heuristic_step_j
            .iter()
            .find(|v| !(v.is_finite() && (0.0..=1000.0).contains(*v)))
        {
            return Err(crate::error::Error::config(
                source,
                "planner.heuristic_step_j",
                format!("each of the four (fl, fr, rl, rr) must be in [0, 1000] J, got {v}"),
            ));
        }
        for (name, list) in [
            ("planner.slides_m", &self.slides_m),
            ("planner.rolls_m", &self.rolls_m),
            ("planner.shifts_m", &self.shifts_m),
        ] {
            if list.iter().any(|v| !v.is_finite() || v.abs() > 1.0) {
                return Err(crate::error::Error::config(
                    source,
                    name,
                    format!("must be a list of finite distances within ±1 m, got {list:?}"),
                ));
            }
        }
        for (name, list) in [
            ("planner.tilts_rad", &self.tilts_rad),
            ("planner.body_dz_m", &self.body_dz_m),
            ("planner.body_dpitch_rad", &self.body_dpitch_rad),
            ("planner.side_shifts_m", &self.side_shifts_m),
        ] {
            if list.is_empty() || list.iter().any(|v| !v.is_finite() || v.abs() > 1.5) {
                return Err(crate::error::Error::config(
                    source,
                    name,
                    format!("must be a non-empty list of finite values within ±1.5, got {list:?}"),
                ));
            }
        }
        Ok(())
    }
}
