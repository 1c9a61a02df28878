//! The scripted gait's parameters (`configs/gait/climb.yaml`): stride, clearance, body
//! shift, joint acceleration limit, stability margins, the climbing planner's body height,
//! clearances and edge margins, and the rear legs' step-up stance ([`StepUpParams`]).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::yaml::{in_range, parse_yaml, read_file};

/// Gait parameters (`configs/gait/climb.yaml`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitParams {
    /// Forward move of a leg in one loop (m).
    pub stride_m: f64,
    /// Lift height of a swinging leg (m).
    pub clearance_m: f64,
    /// Body shift before the front/rear legs move (m).
    pub body_shift_m: f64,
    /// Joint acceleration limit of every move (rad/s²).
    pub max_joint_acc_rad_s2: f64,
    /// Smallest three-leg stability margin that allows a lift (m).
    pub min_stability_margin_m: f64,
    /// Hold after each move (s).
    pub settle_s: f64,
    /// Front-left walking posture (rad); the other legs mirror it.
    pub walking_posture_fl: [f64; 4],
    /// Front-left posture the climb starts from (rad): tracks steep, tip down, standing on
    /// their ends like feet; the other legs mirror it.
    pub climb_posture_fl: [f64; 4],
    /// Preferred tip-down pitch of a planted track while climbing (rad, magnitude).
    pub track_pitch_rad: f64,
    /// Lateral distance of a planted tip from the body's centre line (m).
    pub foot_y_m: f64,
    /// Smallest gap along x between a rear tip and the front tip on the same side (m).
    pub min_foot_gap_m: f64,
    /// Body-centre height above the mean support level (m).
    pub body_height_m: f64,
    /// Gap kept between the body's underside and the terrain below it (m).
    pub body_clearance_m: f64,
    /// Distance a planted track keeps from a step edge (m).
    pub edge_margin_m: f64,
    /// Longest forward move of a leg in one loop (m).
    pub max_step_m: f64,
    /// Depth a touching-down track is aimed into the surface (m).
    pub press_m: f64,
    /// Margin beyond the minimum aimed for when the body shifts before a lift (m).
    pub lift_margin_m: f64,
    /// Gain of the planted belts' position hold (1/s); see [`crate::locomotion::stance::MoveRunner`].
    pub belt_hold_gain: f64,
    /// Longest stance allowed, front tip to rear tip along x (m).
    pub max_span_m: f64,
    /// Largest body shift tried to reach the minimum margin before a lift (m).
    pub max_body_shift_m: f64,
    /// Fraction of the body's height and tilt error corrected after each move.
    pub leveller_gain: f64,
    /// Along one level, how far a rear tip may step ahead of the other rear tip (m).
    #[serde(default = "default_level_step")]
    pub level_step_m: f64,
    /// A leg stepping onto a level lifts its tip at least this far above that level (m).
    #[serde(default = "default_edge_clearance")]
    pub edge_clearance_m: f64,
    /// Largest sideways body shift, tried only when forward/backward shifts cannot give
    /// the margin for a lift (m).
    #[serde(default = "default_side_shift")]
    pub max_side_shift_m: f64,
    /// Shortest length of a planted track that must rest on its level; the rest may
    /// overhang an edge behind it (m).
    #[serde(default = "default_supported_track")]
    pub min_supported_track_m: f64,
    /// [`GaitParams::lift_margin_m`] for the front legs (m): the prediction is closer for
    /// them, and a front leg stepping up needs the body as far forward as it can be.
    #[serde(default = "default_front_lift_margin")]
    pub front_lift_margin_m: f64,
    /// In Phase 1, walk the rear legs up close before the front legs step up.
    #[serde(default)]
    pub rear_first: bool,
    /// With [`GaitParams::rear_first`], the rear tracks close up by sliding along the ground
    /// (belt driven, the legs following, the front tracks planted) instead of stepping.
    #[serde(default)]
    pub rear_slide: bool,
    /// Phase 2 rolls: once the front tracks are up, all four belts drive the robot forward
    /// until the rear tracks reach the riser, and planted tracks are slid (belt driven, the
    /// leg following) to set the stance for the rear legs' step-up; false walks Phase 2 as
    /// the paper does.
    #[serde(default)]
    pub roll_phase2: bool,
    /// [`GaitParams::foot_y_m`] for the front legs (m): a wider front stance widens the
    /// triangles the rear legs lift over.
    #[serde(default)]
    pub front_foot_y_m: Option<f64>,
    /// Phase 3 of the rolling gait ([`GaitParams::roll_phase2`]): the rear legs' step-up.
    #[serde(default)]
    pub step_up: StepUpParams,
    /// The search-based planner ([`crate::locomotion::planner`]): its parameters, and whether
    /// climbs use it.
    #[serde(default)]
    pub planner: crate::locomotion::planner::PlannerParams,
    /// Peak belt speed of a sliding move, the legs following the belts (m/s); a roll with
    /// the joints still runs at [`GaitParams::roll_speed_m_s`] when that is set.
    #[serde(default = "default_slide_speed")]
    pub slide_speed_m_s: f64,
    /// Peak belt speed of a roll (all four tracks and the body by the same distance, the
    /// joints still) (m/s); `None` is [`GaitParams::slide_speed_m_s`].
    #[serde(default)]
    pub roll_speed_m_s: Option<f64>,
    /// Gap a rear track's front end keeps from the riser when the Phase 2 roll stops (m).
    #[serde(default = "default_riser_gap")]
    pub riser_gap_m: f64,
    /// A climbing swing passes its waypoints without stopping at each: its lift (the lift's
    /// parts and the rise; a rear leg stepping up still stops after its first part) is one
    /// [`crate::locomotion::trajectory::JointPath`] and its forward move another; false stops at every
    /// waypoint.
    #[serde(default)]
    pub swing_through: bool,
    /// A rear leg's step-up whose measured margin falls short after the body shift is
    /// planned again from where the robot stands (Phase 3 tries a few plans), instead of
    /// ending the climb at once; the lift is refused either way.
    #[serde(default)]
    pub retry_short_lifts: bool,
    /// A rear lift outside Phase 3 that no foothold and body position give its full
    /// `lift_margin_m` is planned with less, as a front lift is (the measured margin must
    /// still reach `min_stability_margin_m`).
    #[serde(default)]
    pub rear_lift_relief: bool,
}

/// What changes for the rear legs' step-up in Phase 3 of the rolling gait.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StepUpParams {
    /// [`GaitParams::lift_margin_m`] for the rear legs in Phase 3 (m); the gait-tuning
    /// environment's lift-margin action does not change it.
    pub lift_margin_m: f64,
    /// [`GaitParams::max_side_shift_m`] in Phase 3 (m).
    pub max_side_shift_m: f64,
    /// [`GaitParams::min_supported_track_m`] in Phase 3 (m).
    pub min_supported_track_m: f64,
    /// [`GaitParams::foot_y_m`] of a rear leg stepping up (m): nearer the centre line keeps
    /// the COM inside the triangle the other rear leg lifts over.
    pub foot_y_m: f64,
    /// [`GaitParams::body_height_m`] in Phase 3 (m); `None` keeps it.
    #[serde(default)]
    pub body_height_m: Option<f64>,
    /// Where the body centre stands before the rear legs step up: this far past the riser (m).
    pub body_ahead_m: f64,
    /// And the front tracks' tips this far ahead of the body centre (m).
    pub front_reach_m: f64,
}

impl Default for StepUpParams {
    fn default() -> Self {
        StepUpParams {
            lift_margin_m: 0.02,
            max_side_shift_m: 0.07,
            min_supported_track_m: 0.15,
            foot_y_m: 0.2,
            body_height_m: None,
            body_ahead_m: 0.25,
            front_reach_m: 0.4,
        }
    }
}

fn default_slide_speed() -> f64 {
    0.05
}

fn default_riser_gap() -> f64 {
    0.03
}

fn default_front_lift_margin() -> f64 {
    0.06
}

fn default_supported_track() -> f64 {
    0.22
}

fn default_side_shift() -> f64 {
    0.0
}

fn default_edge_clearance() -> f64 {
    0.03
}

fn default_level_step() -> f64 {
    0.12
}

impl GaitParams {
    /// Load and validate a gait YAML file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::from_yaml(&read_file(path)?, &path.display().to_string())
    }

    /// Parse and validate gait YAML text.
    pub fn from_yaml(text: &str, source_name: &str) -> Result<Self> {
        let p: GaitParams = parse_yaml(text, source_name)?;
        p.planner.validate(source_name)?;
        let bad = |field: &str, v: f64, what: &str| {
            Err(Error::config(
                source_name,
                field,
                format!("must be {what}, got {v}"),
            ))
        };
        for (field, v, lo, hi) in [
            ("stride_m", p.stride_m, 0.0, 0.3),
            ("clearance_m", p.clearance_m, 0.0, 0.5),
            ("body_shift_m", p.body_shift_m, 0.0, 0.2),
            ("max_joint_acc_rad_s2", p.max_joint_acc_rad_s2, 0.0, 100.0),
            ("settle_s", p.settle_s, -1e-12, 10.0),
            ("body_height_m", p.body_height_m, 0.0, 0.6),
            ("body_clearance_m", p.body_clearance_m, -1e-12, 0.3),
            ("edge_margin_m", p.edge_margin_m, -1e-12, 0.2),
            ("max_step_m", p.max_step_m, 0.0, 0.6),
            ("press_m", p.press_m, -1e-12, 0.05),
            ("max_body_shift_m", p.max_body_shift_m, 0.0, 0.3),
            ("lift_margin_m", p.lift_margin_m, -1e-12, 0.2),
            ("track_pitch_rad", p.track_pitch_rad, -1e-12, 1.571),
            ("min_foot_gap_m", p.min_foot_gap_m, -1e-12, 1.0),
            ("foot_y_m", p.foot_y_m, 0.0, 0.6),
            ("max_span_m", p.max_span_m, 0.3, 1.5),
            ("belt_hold_gain", p.belt_hold_gain, -1e-12, 100.0),
            ("leveller_gain", p.leveller_gain, -1e-12, 1.0),
            ("level_step_m", p.level_step_m, 0.0, 0.6),
            ("edge_clearance_m", p.edge_clearance_m, -1e-12, 0.3),
            ("max_side_shift_m", p.max_side_shift_m, -1e-12, 0.3),
            ("min_supported_track_m", p.min_supported_track_m, 0.0, 1.0),
            ("front_lift_margin_m", p.front_lift_margin_m, -1e-12, 0.2),
            ("slide_speed_m_s", p.slide_speed_m_s, 0.001, 1.0),
            (
                "roll_speed_m_s",
                p.roll_speed_m_s.unwrap_or(p.slide_speed_m_s),
                0.001,
                1.0,
            ),
            ("riser_gap_m", p.riser_gap_m, -1e-12, 0.3),
            (
                "step_up.lift_margin_m",
                p.step_up.lift_margin_m,
                -1e-12,
                0.2,
            ),
            (
                "step_up.max_side_shift_m",
                p.step_up.max_side_shift_m,
                -1e-12,
                0.3,
            ),
            (
                "step_up.min_supported_track_m",
                p.step_up.min_supported_track_m,
                0.0,
                1.0,
            ),
            ("step_up.foot_y_m", p.step_up.foot_y_m, 0.0, 0.6),
            ("step_up.body_ahead_m", p.step_up.body_ahead_m, -0.5, 0.5),
            ("step_up.front_reach_m", p.step_up.front_reach_m, 0.1, 0.7),
            (
                "step_up.body_height_m",
                p.step_up.body_height_m.unwrap_or(0.3),
                0.0,
                0.6,
            ),
        ] {
            in_range(source_name, field, v, lo, hi)?;
        }
        if !p.min_stability_margin_m.is_finite() || p.min_stability_margin_m < 0.0 {
            return bad("min_stability_margin_m", p.min_stability_margin_m, ">= 0");
        }
        if p.climb_posture_fl.iter().any(|q| !q.is_finite()) {
            return Err(Error::config(
                source_name,
                "climb_posture_fl",
                "must be 4 finite angles",
            ));
        }
        if p.walking_posture_fl.iter().any(|q| !q.is_finite()) {
            return Err(Error::config(
                source_name,
                "walking_posture_fl",
                "must be 4 finite angles",
            ));
        }
        Ok(p)
    }
}
