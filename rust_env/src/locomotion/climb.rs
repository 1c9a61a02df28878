//! The stair-climbing gait of Section III and Fig. 4, for any rise and any number of steps.
//!
//! The gait is planned in Cartesian space in the world frame: where each track rests, and
//! where the body centre is. Each move turns that plan into body-frame tip targets, then joint
//! targets by inverse kinematics, carried out by quintic joint trajectories under the joint
//! acceleration limit ([`MoveRunner::move_joints`]). One cycle is the paper's pair of moves:
//! body backward, front legs forward (front right, then front left); body forward, rear legs
//! forward (rear left, then rear right). The phases of Fig. 4 come out of the same cycle:
//!
//! - **Phase 1**: the rear tracks slide up close on the ground (`rear_slide`; or the rear legs
//!   walk up in short leapfrogging steps), then each front leg
//!   steps to the nearest place on the tread where its track lies level (at least
//!   `min_supported_track_m` of it on the tread, the rest overhanging the edge behind it).
//!   The front swing backs off the riser, lifts above the tread, rises, swings forward in
//!   short Cartesian steps (joint-space moves between far-apart poses sag into the edge),
//!   and puts the track down.
//! - **Phase 2** (`roll_phase2: true`, the default): front tracks on the tread, rear tracks
//!   below. The legs hold still and all four belts roll the robot forward until the leading
//!   rear track's front end is `riser_gap_m` from the riser; the other rear track then slides
//!   up beside it (belt driven while its leg follows, [`Climber::slide`]). This departs from
//!   the paper, which walks Phase 2 (body forward with the rear legs, body back with the
//!   front legs): on our assumed robot that walk stalls, because the level-track stance is
//!   0.94 m long and, with the front tracks on the tread, the rear legs' three-leg triangles
//!   are too narrow for any body shift the legs can reach (measured: a predicted margin of
//!   at most 0.03-0.06 m against the 0.08 m asked). `roll_phase2: false` keeps the paper's
//!   walk.
//! - **Phase 3**: the step-up stance first (planted tracks slide, the body goes
//!   `step_up.body_ahead_m` past the riser with the front tips `step_up.front_reach_m` ahead
//!   of it, and centres on the climb's line), then each rear leg (left, then right) steps up
//!   with the `step_up` parameters (its own margin, side shift, support and landing width);
//!   when no body shift gives a lift its margin, the front tracks slide forward or back first.
//!   Above about 2.2 h_t the rear legs cannot reach the ground lying level from a body high
//!   enough to clear the riser's edge: the rear tracks then stand steeply, tip down
//!   ([`STEEP_PITCHES`], [`Climber::steep_stance`]), the front reach and a rear slide toward the
//!   riser are searched for a stance every leg reaches (and whose slide every leg follows),
//!   the body standing less far past the riser if none does, and the body may stand lower,
//!   down to its clearance over the edge. Above about 3.2 h_t the roll to the riser would
//!   carry the body over the edge out of the rear legs' reach: it stops short
//!   ([`Climber::roll_within_reach`]), the rear tracks close up under the body, and the robot
//!   goes on with the body rising over the edge. A rear step-up that finds no body position
//!   for its lift also tries the front tracks staggered ([`STAGGERS`]).
//!
//! Everything that depends on the rise is computed from the terrain height map under and
//! ahead of the robot (the robot's perception of the step), never from a per-height table:
//! footholds are places where a track lies level on one surface; swing heights clear the
//! terrain under the swing; the body keeps `body_height_m` above its supports and
//! `body_clearance_m` above the terrain under it. When a track cannot reach lying flat, the
//! inverse kinematics tilts it, tip down, until it can. A step is planned with the body
//! position too: the nearest body position (forward/backward shifts first, then with a
//! sideways shift of at most `max_side_shift_m`) from which every planted leg holds, the
//! whole swing reaches, and the predicted three-leg margin, at lift-off and at touch-down
//! (the swinging leg's mass moves the COM), is at least `min_stability_margin_m` plus
//! `lift_margin_m` (`front_lift_margin_m` for a front leg). After the shift the margin is
//! measured; a lift below the minimum is refused with an error naming the leg. A leg for
//! which no such body position exists does not lift; when no leg can step the climb stops
//! with every leg's reason. After every move a leveller corrects part of the body's height,
//! roll and pitch error (the joints are PD-compliant and sag under load).
//!
//! Lifts that fail are recovered, not carried through: a front lift whose track has not left
//! the ground at the top of its rise (`LIFT_LAG_M`; the body slipped onto it, or it drags on
//! the riser) is first aimed higher by its shortfall (the joints' compliance sags a leg
//! reaching high), and if still short called off, the track put back, and the next lift of
//! that leg tries the sideways body shift first. A front track lifting over a high riser
//! tips up about its wrist when level it cannot reach (`LIFT_PITCHES`), and a lift higher
//! than `LIFT_STEP_M` goes up in parts (one joint-space move would sweep the tip into the
//! riser). In Phase 3 the centre line is re-taken from the tracks after the roll (which
//! drifts sideways), a rear leg whose track is still below may plan the body up to 4 cm
//! lower than the three raised tracks set it, and a step-up given up after the body shift
//! is planned again; a rear lift onto the step whose track stays pinned while the body slides
//! back (`REAR_LIFT_MIN_M`) is called off too, and planned again with the body lowest first.
//!
//! What it climbs (`cricket-gym climb`, `docs/results/README.md`): one step of every rise
//! from 0.5 to 3.2 h_t with no body contact and a positive margin at every control step but
//! 1.2 h_t, which dips to −0.006 m (1 h_t: 40.9 s, 2 h_t: 43.3 s, 3 h_t: 51.6 s; margins of at
//! least 0.021, 0.026 and 0.013 m). A swing passes its waypoints without stopping
//! (`swing_through`, [`crate::locomotion::trajectory::JointPath`]), a roll runs at
//! `roll_speed_m_s`, a Phase 3 rear lift whose measured margin falls short is planned again
//! (`retry_short_lifts`), and a rear lift may take less than its lift buffer
//! (`rear_lift_relief`). Rear tracks stand steeply in the step-up from about 2.2 h_t, and a
//! rear step-up may stagger the front tracks (`STAGGERS`). 3.3 h_t and up fail (4 h_t at its
//! first rear lift: no body position both gives it its margin and keeps every leg in
//! reach). Under the environments' domain randomisation (friction 0.8-1.2, masses and motor
//! constants 0.9-1.1) 30, 28, 28 and 13 of 30 random robots reach the top of 1, 2, 2.5 and
//! 3 h_t. `examples/stance_scan.rs` finds static stances for both rear lifts at 4 h_t with
//! margins of 0.12-0.2 m (staggered front tracks, the lifting rear track near the riser, legs
//! near full reach): the planner does not reach them. A staircase is climbed one step at a
//! time (`Climber::next_step`): three 1 h_t steps of 0.6 m treads (front and rear lifts fall
//! back to the minimum margin: `LIFT_RELIEF`) and of 0.8 m treads, but other treads and
//! rises fail on some step (58 of 84 staircases reach the top).

use nalgebra::{Isometry3, Quaternion, UnitQuaternion, Vector3};

use std::borrow::Cow;
use std::path::Path;
use std::sync::Arc;

use crate::error::{Error, Result};
use crate::locomotion::params::GaitParams;
use crate::locomotion::planner::execute::{PlanStats, SearchClimber};
use crate::locomotion::stance::{MoveRunner, StepHook, TracePoint};
use crate::locomotion::trajectory::{smoothstep, SMOOTHSTEP_PEAK};
use crate::physics::config::SimConfig;
use crate::physics::sim::{EnergyState, Simulation, UrdfModel, N_JOINTS};
use crate::physics::terrain::{StairsSpec, TerrainKind};
use crate::robot::config::RobotConfig;
use crate::robot::stability::stability_margin;

/// Half the body's length, width and height (m); `configs/robot/cricket.urdf`'s body box.
const BODY_HALF: [f64; 3] = [0.185, 0.1425, 0.075];
/// Offsets from the preferred track pitch tried, in order, when it cannot reach (rad).
const PITCH_OFFSETS: [f64; 11] = [0.0, -0.1, 0.1, -0.2, 0.2, -0.3, 0.3, -0.45, 0.45, -0.6, 0.6];
/// Further tip-down pitches a planted rear track may take in a steep step-up stance
/// ([`Climber::steep_rear`]): standing on its rear end with the wrist raised.
const STEEP_PITCHES: [f64; 5] = [0.8, 1.0, 1.2, 1.35, 1.5];
/// How far a steep rear track may creep back while the body shifts forward before a lift
/// (m; measured: 2-3 cm at 3 h_t).
const STEEP_CREEP_M: f64 = 0.03;
/// Track pitches (rad, tip up) tried in order for a front leg's lift-off pose: level first;
/// tipped up, a track lifted above its shoulder (a rise of 2 h_t and more) keeps its wrist
/// inside the leg's reach.
const LIFT_PITCHES: [f64; 6] = [0.0, 0.25, 0.5, 0.75, 1.0, 1.25];
/// How far short of the next riser a staircase's next step starts, front track tips to the
/// riser (m): the gap the climb starts with ([`START_BEFORE_RISER_M`] less the stance's front
/// reach).
const NEXT_RISER_GAP_M: f64 = 0.05;
/// Smallest knee bend accepted from the inverse kinematics (rad): keeps away from the
/// stretched-leg singularity, where the joints cannot hold the body.
const MIN_KNEE_RAD: f64 = 0.12;
/// Share of a body displacement that moves the robot's centre of mass when the tracks stay
/// planted (the body and the upper links move, the tracks stay): 8.6 kg body plus about half
/// of the 14 kg of legs, over 22.6 kg. Used only to predict how far to shift before a lift.
const COM_SHARE: f64 = 0.7;
/// Share of a swinging leg's tip displacement that moves the robot's centre of mass: about
/// 3.5 kg of leg over 22.6 kg, the leg's own centre moving somewhat less than its tip.
const LEG_SHARE: f64 = 0.12;
/// Longest forward move of a swinging tip in one joint-space move (m).
const SWING_STEP_M: f64 = 0.05;
/// Highest lift of a front tip in one joint-space move (m): a joint-space move from the
/// ground to high above it sweeps the tip forward into the riser, where it catches.
const LIFT_STEP_M: f64 = 0.2;
/// Shares of its lift buffer (`front_lift_margin_m`; with `rear_lift_relief`, a rear lift's
/// `lift_margin_m` outside Phase 3 too) a lift's plan tries in turn: the full buffer, then
/// less, down to the minimum margin alone (a short stance on a tread, after a step-up, leaves
/// the body little room to shift; measured on 2-step staircases of 0.6 m treads).
const LIFT_RELIEF: [f64; 2] = [1.0, 0.0];
/// How far behind the body centre the rear tracks close up when the roll to the riser
/// stops short (m; [`Climber::roll_within_reach`]): 8.5 cm behind the rear shoulders, whose
/// vertical axes a tip must stay 0.149 m from (the legs' lateral offset).
const REAR_UNDER_M: f64 = 0.22;
/// Front-track slides (m: the front track on the other side forward, the one on the lifting
/// rear leg's side back) a rear step-up tries when nothing else gives its lift a margin.
const STAGGERS: [(f64, f64); 4] = [(0.1, 0.1), (0.2, 0.1), (0.2, 0.2), (0.3, 0.2)];
/// Plans a rear leg's step-up tries before Phase 3 gives up.
const STEP_UP_ATTEMPTS: usize = 3;
/// A front leg's swing is called off when, at the top of its rise, the tip is this much lower
/// than its target, or (stepping up) below the level it steps onto: the track has not left
/// the ground or drags on the riser, and carrying on would push the robot back off the step.
/// The joints' compliance alone leaves 3-6 cm (measured on the 1 h_t climb), a failed lift
/// 10 cm or more.
const LIFT_LAG_M: f64 = 0.08;
/// A rear leg's lift onto the step (Phase 3) is called off when by the end of the lift its tip
/// has risen less than this (m; successful lifts rise 8-13 cm) and the body has slid back by
/// more than `REAR_SLIP_M`: the track is pinned, and carrying on drags the robot backward off
/// the tread (measured: 25 cm on a light, low-friction robot at 1 h_t).
const REAR_LIFT_MIN_M: f64 = 0.03;
/// See `REAR_LIFT_MIN_M` (m).
const REAR_SLIP_M: f64 = 0.02;
/// Largest change of a joint angle in one move (rad): keeps the IK on the seed's branch.
const MAX_JOINT_JUMP_RAD: f64 = 1.6;
/// Largest change of a joint angle in one move of a leg in the air (rad).
const MAX_AIR_JOINT_JUMP_RAD: f64 = 3.2;
/// Farthest a planted track's tip may stray mid-move from the straight line between the
/// move's two ends (m, body frame): see `Climber::check_planted_paths`.
const PLANTED_SWEEP_M: f64 = 0.05;
/// Largest change of the yaw joint (θ1) in one move (rad): the leg stays in its plane.
const MAX_YAW_JUMP_RAD: f64 = 0.5;
/// How far the wrist stays outboard of the shoulder along x (m).
const WRIST_OUTBOARD_M: f64 = -0.15;
/// Differential belt speed per radian of heading error while rolling, as a share of the
/// belt speed.
const YAW_GAIN: f64 = 5.0;
/// Least height of a leg's upper links above the terrain (m): their capsule radius, 0.025 m
/// (`configs/robot/cricket.urdf`), plus 1.5 cm.
const LINK_CLEARANCE_M: f64 = 0.04;
/// Sampling step of the height map along a footprint (m).
const SAMPLE_M: f64 = 0.01;

/// What a climb measured.
#[derive(Clone, Debug)]
pub struct ClimbReport {
    /// All four tracks rest on the top level at the end.
    pub success: bool,
    /// Why the climb stopped short, if it did.
    pub failure: Option<String>,
    /// Simulated time of the climb (s).
    pub time_s: f64,
    /// Energy counters at the end (eqs. 3-8).
    pub energy: EnergyState,
    /// Smallest stability margin over every control step (m).
    pub min_margin_m: f64,
    /// Control steps on which the body touched the terrain.
    pub body_contact_steps: usize,
    /// Rise sensed from the height map (m): top level minus the start level.
    pub rise_m: f64,
    /// Gait cycles run.
    pub cycles: usize,
    /// Seconds spent in phases 1, 2 and 3.
    pub phase_time_s: [f64; 3],
    /// Every control step.
    pub trace: Vec<TracePoint>,
    /// With the search-based planner: what its plans predicted and took.
    pub plan: Option<PlanStats>,
}

/// The climbing gait on one simulation.
pub struct Climber<'a> {
    r: MoveRunner<'a>,
    p: GaitParams,
    /// Planned world position of each track tip (m).
    feet: [Vector3<f64>; 4],
    /// Planned world position of the body centre (m); the body is planned level.
    body: Vector3<f64>,
    /// Leveller offsets: height (m), roll and pitch (rad) added to the commanded body pose.
    lev: Vector3<f64>,
    /// Measured heading of the body (rad); the plan is made in it.
    yaw: f64,
    track_len: f64,
    track_r: f64,
    /// The level this step of the climb ends on (m): the next tread up, then the next.
    top_z: f64,
    /// The level the whole climb ends on (m): the staircase's top (or an obstacle's).
    goal_z: f64,
    /// Print every move to stderr (for tuning).
    pub verbose: bool,
    /// The front leg whose lift-off pose is being solved (see [`Climber::leg_ik_from`]).
    lift_leg: std::cell::Cell<Option<usize>>,
    /// Why each leg's last planned step was not possible (for the stall message).
    why: std::cell::RefCell<[String; 4]>,
    /// The line the robot climbs along (world y of the body at the start, m): tracks land at
    /// fixed offsets from it, whatever side shift the body has at the time.
    centre_y: f64,
    /// Hypothetical slide of each leg's contacts along x (m) while a plan is tried.
    contact_shift: std::cell::Cell<[f64; 4]>,
    /// Legs whose last lift was called off because the track did not leave the ground
    /// (see [`LIFT_LAG_M`]): their next lift tries a sideways body shift first.
    lift_failed: [bool; 4],
    /// The rear tracks may stand steeply ([`STEEP_PITCHES`]) in the planner's searches too:
    /// set by a step-up stance the rear legs cannot reach lying level, or by a move that
    /// needed a steep pitch, and kept for the rest of the climb.
    steep_rear: std::cell::Cell<bool>,
    /// Share of its lift buffer a lift plans with (a front lift's `front_lift_margin_m`; with
    /// `rear_lift_relief`, a rear lift's `lift_margin_m` outside Phase 3): 1, or less once no
    /// body position gives the full buffer ([`LIFT_RELIEF`]; set by [`Climber::plan_step`]).
    lift_relief: std::cell::Cell<f64>,
}

/// A slide's longest move (m), its sub-steps (one per cm, at least one), and whether it is a
/// roll (every track and the body by the same distance: the joints keep still).
fn slide_span(dxs: [f64; 4], body_dx: f64) -> (f64, usize, bool) {
    let dist = dxs
        .iter()
        .chain([&body_dx])
        .fold(0.0f64, |m, d| m.max(d.abs()));
    let n = (dist / 0.01).ceil().max(1.0) as usize;
    let roll = dxs.iter().all(|d| (d - body_dx).abs() < 1e-9);
    (dist, n, roll)
}

fn body_rotation(quat: &[f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(quat[0], quat[1], quat[2], quat[3]))
}

fn is_front(leg: usize) -> bool {
    leg < 2
}

impl<'a> Climber<'a> {
    /// Start on a simulation whose robot stands in the walking posture; the planned feet are
    /// where the tracks are now.
    pub fn new(sim: &'a mut Simulation, params: GaitParams) -> Result<Self> {
        let top_z = sim.terrain().top_z_m;
        Self::with_top(sim, params, top_z)
    }

    /// [`Climber::new`] toward a level at height `top_z` instead of the terrain's top (an
    /// obstacle of a course).
    pub fn with_top(sim: &'a mut Simulation, params: GaitParams, top_z: f64) -> Result<Self> {
        let track_r = sim.robot_config().h_t_m / 2.0;
        let mut r = MoveRunner::new(sim, params.max_joint_acc_rad_s2).with_trace();
        r.belt_hold_gain = params.belt_hold_gain;
        let track_len = r.legs.legs[0].dh[3].a;
        let s = r.sim.state();
        let rot = body_rotation(&s.body_quat);
        let pos = Vector3::from(s.body_pos);
        let mut feet = [Vector3::zeros(); 4];
        for (leg, f) in feet.iter_mut().enumerate() {
            let ql: [f64; 4] = std::array::from_fn(|j| s.q_target[leg * 4 + j]);
            *f = pos + rot * r.legs.legs[leg].tip_body(&ql);
        }
        let mut c = Climber {
            r,
            p: params,
            feet,
            body: pos,
            lev: Vector3::zeros(),
            yaw: 0.0,
            track_len,
            track_r,
            top_z,
            goal_z: top_z,
            verbose: std::env::var_os("CRICKET_CLIMB_VERBOSE").is_some(),
            lift_leg: std::cell::Cell::new(None),
            lift_failed: [false; 4],
            why: Default::default(),
            contact_shift: std::cell::Cell::new([0.0; 4]),
            steep_rear: std::cell::Cell::new(false),
            lift_relief: std::cell::Cell::new(1.0),
            centre_y: pos.y,
        };
        c.aim_at_next_level();
        Ok(c)
    }

    /// Take each track as resting on the terrain under it (its planned height the surface's
    /// plus the track radius, less `press_m`), and find the next level again from there: a
    /// robot that took the climbing posture standing (the mode switch's walk) has sagged
    /// into it a few centimetres lower than the commanded joint angles put the tracks
    /// (measured: 2.5 cm after a roll, the commanded tips 2.7 cm below the ground), and would
    /// otherwise take its own level for a riser.
    pub fn rest_on_terrain(&mut self) {
        for f in &mut self.feet {
            f.z = self.r.sim.terrain().height_at(f.x, f.y) + self.track_r - self.p.press_m;
        }
        self.aim_at_next_level();
    }

    /// Roll on the four tracks, the joints still, to where a climb of the stairs task starts:
    /// the body [`START_BEFORE_RISER_M`] before the next riser (forward or back), if all four
    /// tracks are on one level. The
    /// climbing posture taken after a stalled roll leaves the front tips about 7 cm further
    /// from the riser than that, and Phase 1 then ends with the rear legs too far back to
    /// raise the body over the edge (measured at 3 h_t: body contact in the Phase 2 roll).
    pub fn roll_to_start(&mut self) -> Result<()> {
        // Only before a climb: with the tracks on different levels one is under way.
        let levels = (0..4).map(|l| self.level_of(l));
        let (lo, hi) = levels.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), z| {
            (lo.min(z), hi.max(z))
        });
        if hi - lo > 0.01 {
            return Ok(());
        }
        let level = self.level_of(2).max(self.level_of(3));
        if let Some(riser) = self.riser_ahead(self.body.x, self.centre_y, level) {
            let d = riser - START_BEFORE_RISER_M - self.body.x;
            if d.abs() > 0.01 {
                self.slide([d; 4], d)?;
                self.aim_at_next_level();
            }
        }
        Ok(())
    }

    /// Start the next step of a staircase, all four tracks on the tread below it. The step-up
    /// leaves a short stance (rear tracks at the riser behind, front tracks just ahead of
    /// them, about 0.47 m tip to tip), from which a front leg cannot lift with its margin: the
    /// front tracks first slide forward toward the next riser (to at most `min_foot_gap_m`
    /// ahead of the rear tips, the stance the first step's front lifts start from), and the
    /// robot rolls the rest of the way if the tread is longer; the front tips stop
    /// [`NEXT_RISER_GAP_M`] short of the riser, as the climb starts.
    fn next_step(&mut self) -> Result<()> {
        self.centre_body()?;
        let riser = self.next_riser();
        self.top_z = self.level_past(riser);
        if self.verbose {
            eprintln!("  next step: up to level {:.3}", self.top_z);
        }
        let Some(riser) = riser else {
            return Ok(());
        };
        let front = self.feet[0].x.max(self.feet[1].x);
        let rear = self.feet[2].x.max(self.feet[3].x);
        let goal = riser - NEXT_RISER_GAP_M;
        let df = (goal - front)
            .min(rear + self.p.min_foot_gap_m - front)
            .max(0.0);
        self.slide([df, df, 0.0, 0.0], df / 2.0)?;
        let roll = goal - (front + df);
        if roll > 0.0 {
            self.slide([roll; 4], roll)?;
        }
        Ok(())
    }

    /// x of the first riser ahead of the front tracks (scanned from the back end of the
    /// leading one, on the climb's centre line) above the level the rear tracks stand on (m).
    fn next_riser(&self) -> Option<f64> {
        let base = self.level_of(2).max(self.level_of(3));
        let x = self.feet[0].x.max(self.feet[1].x) - self.track_len;
        self.riser_ahead(x, self.centre_y, base)
    }

    /// Aim this step of the climb at the level past the next riser ([`Climber::top_z`]).
    fn aim_at_next_level(&mut self) {
        self.top_z = self.level_past(self.next_riser());
    }

    /// The level the next step of the climb ends on (m): the surface just past `riser` (see
    /// [`Climber::next_riser`]), never above the climb's goal; the goal if there is no riser.
    /// A staircase is climbed one step at a time, each step with the whole cycle of Fig. 4
    /// (on a single step this is the goal).
    fn level_past(&self, riser: Option<f64>) -> f64 {
        riser.map_or(self.goal_z, |xr| {
            let h = self.r.sim.terrain().height_at(xr + 0.02, self.centre_y);
            h.min(self.goal_z)
        })
    }

    /// Whether all four tracks rest on the climb's goal level (the last tread).
    pub fn at_goal(&self) -> bool {
        self.top_z >= self.goal_z - 1e-6 && (0..4).all(|l| self.on_top(l))
    }

    /// Surface height under a track tip, if the surface is level within `edge_margin_m` of
    /// it (the rest of the track is checked by [`Climber::leg_ik`]: it must not dip into the
    /// terrain, so a track that cannot lie flat tilts, tip down).
    fn tip_level(&self, x: f64, y: f64) -> Option<f64> {
        let m = self.p.edge_margin_m;
        let t = self.r.sim.terrain();
        let h0 = t.height_at(x, y);
        let n = (2.0 * m / SAMPLE_M).ceil() as usize;
        (0..=n)
            .map(|i| t.height_at((x - m + i as f64 * SAMPLE_M).min(x + m), y))
            .all(|h| (h - h0).abs() < 1e-9)
            .then_some(h0)
    }

    /// Surface height under the track of `leg` with its tip at x, if the track can lie level
    /// there: at least `min_supported_track_m` of it, at its outer end (front legs: the
    /// forward end; rear legs: the forward end too, which is the end toward the next level),
    /// rests on one level surface, `edge_margin_m` clear of that surface's far edge, and the
    /// rest of it is over terrain no higher (it may overhang an edge it has stepped past,
    /// but never rests across two levels).
    fn footprint_level(&self, leg: usize, x: f64, y: f64) -> Option<f64> {
        let m = self.p.edge_margin_m + self.track_r;
        let supp = self.min_supported_track().min(self.track_len);
        let (front_end, back_end) = if is_front(leg) {
            (x, x - self.track_len)
        } else {
            (x + self.track_len, x)
        };
        let (lo, hi) = (front_end - supp, front_end + m);
        let t = self.r.sim.terrain();
        let h0 = t.height_at(front_end, y);
        let n = ((hi - lo) / SAMPLE_M).ceil() as usize;
        let level = (0..=n)
            .map(|i| t.height_at((lo + i as f64 * SAMPLE_M).min(hi), y))
            .all(|h| (h - h0).abs() < 1e-9);
        let below = t.max_height_between(back_end - self.track_r, lo, y) <= h0 + 1e-9;
        (level && below).then_some(h0)
    }

    /// Whether the chain segments `segs` of a leg (segment i runs from frame i to frame i + 1
    /// of [`crate::robot::kinematics::LegKinematics::frames`]), sampled at `n` + 1 points each, on a body at
    /// `pos`/`rot`, stay at least `clearance` above the terrain. Segment 3 is the track (its
    /// underside may press `press_m` in); segments 1-2 are the upper links, which must stay
    /// `LINK_CLEARANCE_M` up: a leg whose link rests on a step's edge carries the robot on
    /// it, outside the tracks' support polygon.
    fn segments_clear(
        &self,
        frames: &[Isometry3<f64>; 5],
        segs: std::ops::Range<usize>,
        n: usize,
        clearance: f64,
        pos: &Vector3<f64>,
        rot: &UnitQuaternion<f64>,
    ) -> bool {
        let t = self.r.sim.terrain();
        segs.into_iter().all(|seg| {
            let (a, b) = (
                frames[seg].translation.vector,
                frames[seg + 1].translation.vector,
            );
            (0..=n).all(|i| {
                let p = pos + rot * (a + (b - a) * (i as f64 / n as f64));
                p.z >= t.height_at(p.x, p.y) + clearance
            })
        })
    }

    /// Highest terrain under a track swinging from tip x0 to tip x1.
    fn swing_ceiling(&self, leg: usize, x0: f64, x1: f64, y: f64) -> f64 {
        let m = self.p.edge_margin_m + self.track_r;
        let (lo, hi) = (x0.min(x1), x0.max(x1));
        let (lo, hi) = if is_front(leg) {
            (lo - self.track_len - m, hi + m)
        } else {
            (lo - m, hi + self.track_len + m)
        };
        self.r.sim.terrain().max_height_between(lo, hi, y)
    }

    /// The commanded body pose: the plan plus the leveller's offsets.
    fn body_cmd(&self, body: &Vector3<f64>) -> (Vector3<f64>, UnitQuaternion<f64>) {
        (
            body + Vector3::new(0.0, 0.0, self.lev.x),
            UnitQuaternion::from_euler_angles(self.lev.y, self.lev.z, self.yaw),
        )
    }

    /// Joint angles of one leg with its tip at `foot` (world) for a body at `body`: a level
    /// track if it reaches, else the least tip-down tilt that does.
    fn leg_ik(&self, leg: usize, foot: &Vector3<f64>, body: &Vector3<f64>) -> Result<[f64; 4]> {
        self.leg_ik_from(leg, foot, body, &self.leg_targets(leg))
    }

    /// `leg`'s present joint targets (the seed a move of it starts from).
    fn leg_targets(&self, leg: usize) -> [f64; 4] {
        std::array::from_fn(|j| self.r.targets[leg * 4 + j])
    }

    /// [`Climber::leg_ik`] from an explicit seed (the joint angles the move starts from).
    fn leg_ik_from(
        &self,
        leg: usize,
        foot: &Vector3<f64>,
        body: &Vector3<f64>,
        seed: &[f64; 4],
    ) -> Result<[f64; 4]> {
        self.leg_pose(leg, foot, body, seed, true)
    }

    /// [`Climber::leg_ik_from`]; with `explain` false a failure's error says only that (the
    /// planner's searches try many poses that fail and only ask whether one does).
    fn leg_pose(
        &self,
        leg: usize,
        foot: &Vector3<f64>,
        body: &Vector3<f64>,
        seed: &[f64; 4],
        explain: bool,
    ) -> Result<[f64; 4]> {
        let (pos, rot) = self.body_cmd(body);
        let tip_b = rot.inverse() * (foot - pos);
        let k = &self.r.legs.legs[leg];
        let seed = *seed;
        // A planted track tilts only tip down (it rests on its tip); one in the air may tilt
        // either way.
        let in_air = foot.z > self.r.sim.terrain().height_at(foot.x, foot.y) + self.track_r + 0.01;
        // A leg in the air may swing far (unfolding from a tuck to a long reach) but keeps
        // its elbow branch (the sign of θ3).
        let jump = if in_air {
            MAX_AIR_JOINT_JUMP_RAD
        } else {
            MAX_JOINT_JUMP_RAD
        };
        // How high the track's centre line must stay above the terrain: its radius, less the
        // press into the surface and 3 mm of slack.
        let track_floor = self.track_r - self.p.press_m - 0.003;
        // Why the level track (pitch 0) was rejected, for the error message.
        let mut flat_reason = String::new();
        // A front leg lifting off tilts its track tip up about the wrist, as far as it can,
        // rather than folding (a folded lift drags the track back along the ground).
        let lifting = in_air && self.lift_leg.get() == Some(leg);
        let mags: Vec<f64> = if lifting {
            LIFT_PITCHES.to_vec()
        } else {
            // Steep rear tracks: once a stance needs them, or in a move to be carried out
            // (`explain`; the searches leave them out until then).
            let steep = !is_front(leg) && (self.steep_rear.get() || explain);
            PITCH_OFFSETS
                .iter()
                .map(|off| (self.p.track_pitch_rad + off).clamp(0.0, 1.55))
                .chain(STEEP_PITCHES.iter().copied().filter(|_| steep))
                .collect()
        };
        for (i, &mag) in mags.iter().enumerate() {
            // Only the preferred pitch's reason is reported: the others are not formatted.
            let keep = explain && i == 0;
            for sign in [1.0, -1.0] {
                if mag == 0.0 && sign < 0.0 {
                    continue;
                }
                let reason: Cow<'static, str> = match k.solve(&tip_b, sign * mag, &seed) {
                    Ok(q) => {
                        let frames = k.frames(&q);
                        let wrist = frames[3].translation.vector;
                        // Stay on the seed's branch, with the wrist not far inboard of the
                        // shoulder along x (the walking configuration): a flip to another
                        // branch sweeps the leg through the ground.
                        let shoulder_x = k.base.translation.vector.x;
                        let outboard = if is_front(leg) {
                            wrist.x >= shoulder_x + WRIST_OUTBOARD_M
                        } else {
                            wrist.x <= shoulder_x - WRIST_OUTBOARD_M
                        };
                        if !(in_air || mag == 0.0 || wrist.z > tip_b.z) {
                            "the track would tilt tip up".into()
                        } else if lifting && mag > 0.0 && wrist.z > tip_b.z {
                            "a lifting track tilts tip up".into()
                        } else if !q.iter().zip(&seed).all(|(a, b)| (a - b).abs() <= jump)
                            || (q[0] - seed[0]).abs() > MAX_YAW_JUMP_RAD
                            || q[2] * seed[2] < 0.0
                        {
                            if keep {
                                format!("the solution {q:.2?} jumps branch from {seed:.2?}").into()
                            } else {
                                "".into()
                            }
                        } else if !outboard {
                            "the wrist would pass inboard of the shoulder".into()
                        } else if q[2].abs() < MIN_KNEE_RAD {
                            "the knee would be nearly straight".into()
                        } else if !self.segments_clear(&frames, 3..4, 8, track_floor, &pos, &rot) {
                            "the track would dip into the terrain".into()
                        } else if !self.segments_clear(
                            &frames,
                            1..3,
                            6,
                            LINK_CLEARANCE_M,
                            &pos,
                            &rot,
                        ) {
                            "a link would rest on the terrain".into()
                        } else {
                            if !lifting && i >= PITCH_OFFSETS.len() {
                                // A steep pitch was needed: from now on the searches try it.
                                self.steep_rear.set(true);
                            }
                            return Ok(q);
                        }
                    }
                    Err(m) if keep => m.into_error(k).to_string().into(),
                    Err(_) => "".into(),
                };
                if keep {
                    flat_reason = reason.into_owned();
                }
            }
        }
        if !explain {
            return Err(Error::gait("climb", "no safe pose (not explained)"));
        }
        Err(Error::gait(
            "climb",
            format!(
                "leg {}: no track pitch puts the tip at {:.3?} (body frame) in a safe pose; \
                 preferred pitch: {flat_reason}",
                k.name,
                tip_b.as_slice()
            ),
        ))
    }

    /// Whether every leg reaches its foot in `feet` from `body` ([`Climber::all_targets`]
    /// is `Ok`), without building error messages.
    fn all_reach(&self, feet: &[Vector3<f64>; 4], body: &Vector3<f64>) -> bool {
        (0..4).all(|leg| {
            self.leg_pose(leg, &feet[leg], body, &self.leg_targets(leg), false)
                .is_ok()
        })
    }

    fn all_targets(
        &self,
        feet: &[Vector3<f64>; 4],
        body: &Vector3<f64>,
    ) -> Result<[f64; N_JOINTS]> {
        let mut q = [0.0; N_JOINTS];
        for leg in 0..4 {
            let ql = self.leg_ik(leg, &feet[leg], body)?;
            q[leg * 4..leg * 4 + 4].copy_from_slice(&ql);
        }
        Ok(q)
    }

    /// [`Climber::all_targets`] from the present body with `leg`'s foot in `feet` raised by
    /// `dz` (a swing aimed above its path, see [`Climber::step_to`]).
    fn raised_targets(
        &self,
        feet: &[Vector3<f64>; 4],
        leg: usize,
        dz: f64,
    ) -> Result<[f64; N_JOINTS]> {
        let mut raised = *feet;
        raised[leg].z += dz;
        self.all_targets(&raised, &self.body)
    }

    /// Correct part of the body's height, roll and pitch error, and re-anchor the plan to
    /// where the tracks and the body really are in the plane (planted tracks creep and the
    /// compliant legs let the body drift; planning from the old positions would compound it).
    fn level(&mut self) {
        let s = self.r.sim.state();
        let rot = body_rotation(&s.body_quat);
        let pos = Vector3::from(s.body_pos);
        for leg in 0..4 {
            let ql: [f64; 4] = std::array::from_fn(|j| s.q[leg * 4 + j]);
            let t = pos + rot * self.r.legs.legs[leg].tip_body(&ql);
            self.feet[leg].x = t.x;
            self.feet[leg].y = t.y;
            // A track that slid off a level (over an edge) rests where it now is.
            let h = self.r.sim.terrain().height_at(t.x, t.y);
            let planned = self.level_of(leg);
            if (h - planned).abs() > 0.02 && (t.z - self.track_r - h).abs() < 0.03 {
                self.feet[leg].z = h + self.track_r - self.p.press_m;
            }
        }
        self.body.x = pos.x;
        self.body.y = pos.y;
        // The plan's heading turns part of the way back to the climbing direction (+x, square
        // to the risers): planning in the measured heading alone lets the body's yaw drift
        // through a long climb.
        self.yaw = (1.0 - self.p.leveller_gain) * rot.euler_angles().2;
        let (roll, pitch, _) = body_rotation(&s.body_quat).euler_angles();
        let g = self.p.leveller_gain;
        self.lev.x = (self.lev.x + g * (self.body.z - s.body_pos[2])).clamp(-0.05, 0.05);
        self.lev.y = (self.lev.y - g * roll).clamp(-0.1, 0.1);
        self.lev.z = (self.lev.z - g * pitch).clamp(-0.1, 0.1);
    }

    /// Move every leg to `feet` and the body to `body`.
    fn go(&mut self, feet: [Vector3<f64>; 4], body: Vector3<f64>, planted: bool) -> Result<()> {
        let q = self.checked_targets(&feet, &body)?;
        self.go_through(&q, feet, body, planted)
    }

    /// The joint targets of a move of every leg to `feet` and the body to `body`
    /// ([`Climber::all_targets`]) that swings no planted track off its foothold
    /// ([`Climber::check_planted_paths`]).
    fn checked_targets(
        &self,
        feet: &[Vector3<f64>; 4],
        body: &Vector3<f64>,
    ) -> Result<[f64; N_JOINTS]> {
        let q = self.all_targets(feet, body)?;
        self.check_planted_paths(&q)?;
        Ok(q)
    }

    /// [`Climber::go`] with its targets `q` already found by [`Climber::checked_targets`].
    fn go_through(
        &mut self,
        q: &[f64; N_JOINTS],
        feet: [Vector3<f64>; 4],
        body: Vector3<f64>,
        planted: bool,
    ) -> Result<()> {
        self.r.move_joints(q, self.p.settle_s)?;
        self.feet = feet;
        self.body = body;
        if planted {
            self.level();
        }
        if self.verbose {
            self.print_state(&body);
        }
        Ok(())
    }

    /// Refuse a body move (all four tracks planted) whose joint blend would swing a planted
    /// track's tip far off its foothold. A move's joints share one quintic time scaling, so
    /// mid-move each leg's angles are the straight blend of its two ends; from one IK branch
    /// to another that blend carries the tip through the air or the ground. The IK's jump limits do not
    /// exclude it: a rear track overhanging an edge has its tip over the lower level and is
    /// taken for a leg in the air (measured: a rear leg's θ2 turning 3.0 rad while planted,
    /// the tip 24-27 cm off its line mid-move, and the robot lurching 14 cm forward and 13 cm
    /// sideways; nominal climbs stay within 2.5 cm).
    fn check_planted_paths(&self, goal: &[f64; N_JOINTS]) -> Result<()> {
        for leg in 0..4 {
            let k = &self.r.legs.legs[leg];
            let from = self.leg_targets(leg);
            let to: [f64; 4] = std::array::from_fn(|j| goal[leg * 4 + j]);
            let (a, b) = (k.tip_body(&from), k.tip_body(&to));
            let worst = [0.25, 0.5, 0.75]
                .iter()
                .map(|&s| {
                    let q: [f64; 4] = std::array::from_fn(|j| from[j] + s * (to[j] - from[j]));
                    (k.tip_body(&q) - (a + (b - a) * s)).norm()
                })
                .fold(0.0, f64::max);
            if worst > PLANTED_SWEEP_M {
                return Err(Error::gait(
                    "climb",
                    format!(
                        "refusing a move that swings planted leg {}'s tip {worst:.3} m off its \
                         path (at most {PLANTED_SWEEP_M} m): joints {from:.2?} -> {to:.2?}",
                        k.name
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Print the planned and measured body and tracks (for tuning).
    fn print_state(&self, body: &Vector3<f64>) {
        let s = self.r.sim.state();
        let f = &self.feet;
        eprintln!(
            "t {:6.2} ph {} body plan ({:.3},{:.3},{:.3}) act ({:.3},{:.3},{:.3}) lev ({:.3},{:.3},{:.3}) margin {:.3} feet {}",
            s.time_s, self.r.phase, body.x, body.y, body.z, s.body_pos[0], s.body_pos[1], s.body_pos[2],
            self.lev.x, self.lev.y, self.lev.z, s.stability_margin_m,
            f.iter().map(|f| format!("({:.3},{:.3})", f.x, f.z)).collect::<Vec<_>>().join(" ")
        );
        let rot = body_rotation(&s.body_quat);
        let pos = Vector3::from(s.body_pos);
        let act: Vec<String> = (0..4)
            .map(|leg| {
                let ql: [f64; 4] = std::array::from_fn(|j| s.q[leg * 4 + j]);
                let t = pos + rot * self.r.legs.legs[leg].tip_body(&ql);
                format!("({:.3},{:.3},{:.3})", t.x, t.y, t.z)
            })
            .collect();
        eprintln!(
            "      actual tips {} belts {:?}",
            act.join(" "),
            s.track_speed
        );
    }

    /// The body height for a body centre at x: above its supports, and above the terrain.
    fn body_z(&self, x: f64) -> f64 {
        let support = self.feet.iter().map(|f| f.z).sum::<f64>() / 4.0 - self.track_r
            + self.p.press_m
            + self.body_height();
        support.max(self.body_floor(x))
    }

    /// How far below [`Climber::body_z`] the body may stand when the legs cannot reach from
    /// there (m): in the step-up, where three tracks up lift the nominal height out of the
    /// lower rear leg's reach.
    fn body_drops(&self) -> &'static [f64] {
        if self.stepping_up() && self.steep_rear.get() {
            // Standing steeply the lower rear legs reach only from lower still, down to
            // the body floor.
            &[0.0, 0.02, 0.04, 0.06, 0.08, 0.1, 0.12]
        } else if self.stepping_up() {
            &[0.0, 0.02, 0.04]
        } else {
            &[0.0]
        }
    }

    /// [`Climber::body_z`] at x lowered by `drop`, or `None` if that is below
    /// [`Climber::body_floor`] (the nominal height, `drop` 0, always stands).
    fn dropped_z(&self, x: f64, drop: f64) -> Option<f64> {
        let z = self.body_z(x) - drop;
        (drop == 0.0 || z >= self.body_floor(x)).then_some(z)
    }

    /// [`Climber::body_z`] at x, or lower by one of [`Climber::body_drops`] (see
    /// [`Climber::dropped_z`]) if only from there do all four legs reach `feet`.
    fn body_z_reaching(&self, feet: &[Vector3<f64>; 4], x: f64, y: f64) -> f64 {
        self.reaching_z(feet, x, y)
            .unwrap_or_else(|| self.body_z(x))
    }

    /// The height [`Climber::body_z_reaching`] picks at (x, y) if all four legs reach `feet`
    /// from one of the heights it tries, else `None`.
    fn reaching_z(&self, feet: &[Vector3<f64>; 4], x: f64, y: f64) -> Option<f64> {
        self.body_drops()
            .iter()
            .filter_map(|&d| self.dropped_z(x, d))
            .find(|&z| self.all_reach(feet, &Vector3::new(x, y, z)))
    }

    /// The lowest body-centre height at x that keeps `body_clearance_m` over the terrain
    /// under the body (with 5 cm to spare along x).
    fn body_floor(&self, x: f64) -> f64 {
        let m = 0.05;
        let under = self.r.sim.terrain().max_height_between(
            x - BODY_HALF[0] - m,
            x + BODY_HALF[0] + m,
            self.body.y,
        );
        under + BODY_HALF[2] + self.p.body_clearance_m
    }

    /// Move the body toward `target` (x, y); z follows [`Climber::body_z`]. If the legs
    /// cannot reach, a shorter move is tried. Returns the fraction moved.
    fn move_body(&mut self, x: f64, y: f64) -> Result<f64> {
        let start = self.body;
        let mut last_err = None;
        // Nearest the goal first; last, no move at all (at a height from which every leg
        // reaches, or where it is: a track that slipped may leave no shift toward the goal
        // in reach).
        for frac in [1.0, 0.75, 0.5, 0.25, 0.0] {
            let bx = start.x + frac * (x - start.x);
            let by = start.y + frac * (y - start.y);
            let target = match self.reaching_z(&self.feet, bx, by) {
                None if frac == 0.0 => start,
                z => Vector3::new(bx, by, z.unwrap_or_else(|| self.body_z(bx))),
            };
            match self.all_targets(&self.feet, &target) {
                Ok(_) => {
                    if self.verbose && frac == 0.0 {
                        eprintln!("  body kept at ({:.3}, {:.3}): no move toward ({x:.3}, {y:.3}) reaches", start.x, start.y);
                    }
                    self.go(self.feet, target, true)?;
                    return Ok(frac);
                }
                Err(e) => last_err = Some(e),
            }
        }
        Err(last_err.expect("tried at least one move"))
    }

    /// Predicted three-leg margin if the body moves by (dx, dy) and the lifted leg's tip
    /// then moves `leg_dx` forward: the smaller of the margins at lift-off and touch-down.
    fn predicted_margin(&self, leg: usize, dx: f64, dy: f64, leg_dx: f64) -> f64 {
        let s = self.r.sim.state();
        let shift = self.contact_shift.get();
        let contacts: Vec<[f64; 2]> = s
            .contact_points
            .iter()
            .zip(&s.contact_legs)
            .filter(|&(_, &l)| l != leg)
            .map(|(p, &l)| [p[0] + shift[l], p[1]])
            .collect();
        let slid: f64 = shift.iter().sum::<f64>() * LEG_SHARE;
        let com = [s.com[0] + COM_SHARE * dx + slid, s.com[1] + COM_SHARE * dy];
        let moved = [com[0] + LEG_SHARE * leg_dx, com[1]];
        stability_margin(com, &contacts).min(stability_margin(moved, &contacts))
    }

    /// Predicted margin beyond the minimum aimed for before lifting `leg` (m).
    fn lift_margin(&self, leg: usize) -> f64 {
        if is_front(leg) {
            self.p.front_lift_margin_m * self.lift_relief.get()
        } else if self.stepping_up() {
            self.p.step_up.lift_margin_m
        } else {
            self.p.lift_margin_m * self.lift_relief.get()
        }
    }

    /// Where a track of `leg` with its tip at x can rest, and at which surface height: the
    /// whole track on one level surface (see [`Climber::footprint_level`]); or, for a rear
    /// leg at the foot of a riser, standing on its rear end with the track rising over the
    /// higher level ahead (the inverse kinematics tilts it, and checks it clears the edge).
    fn surface(&self, leg: usize, x: f64, y: f64) -> Option<f64> {
        if let Some(h) = self.footprint_level(leg, x, y) {
            return Some(h);
        }
        if is_front(leg) {
            return None;
        }
        let h = self.tip_level(x, y)?;
        let t = self.r.sim.terrain();
        let ahead = t.max_height_between(x, x + self.track_len + self.p.edge_margin_m, y);
        let behind = t.max_height_between(x - self.p.edge_margin_m, x, y);
        (ahead > h + 1e-6 && behind <= h + 1e-9).then_some(h)
    }

    /// The four targets of a swing of `leg` to tip x on a surface at height h: lift (as
    /// high as clears the destination level's edge, at least `clearance_m` up; a front leg
    /// stepping up also backs off the riser), rise to a height clearing the terrain under
    /// the whole swing, forward, down.
    fn swing_points(&self, leg: usize, x: f64, h: f64) -> [Vector3<f64>; 4] {
        let f = self.feet[leg];
        let ceiling = self.swing_ceiling(leg, f.x, x, f.y);
        let z_air = (ceiling + self.track_r + self.p.clearance_m).max(f.z + self.p.clearance_m);
        let z_lift = (h + self.track_r + self.p.edge_clearance_m)
            .max(f.z + self.p.clearance_m)
            .min(z_air);
        let y1 = self.foot_y(leg);
        // A front track lifting toward a higher level first backs off the riser it faces.
        let back = if is_front(leg) && h > self.level_of(leg) + 0.01 {
            self.p.edge_clearance_m
        } else {
            0.0
        };
        [
            Vector3::new(f.x - back, f.y, z_lift),
            Vector3::new(f.x - back, f.y, z_air),
            Vector3::new(x, y1, z_air),
            Vector3::new(x, self.foot_y(leg), h + self.track_r - self.p.press_m),
        ]
    }

    /// The swing's targets in order: lift (in equal parts of at most `LIFT_STEP_M`), rise,
    /// the forward move in steps of at most `SWING_STEP_M` (joint-space moves between
    /// far-apart poses sag and can catch an edge), down; and the index of the rise (the
    /// waypoints before it are the lift's).
    fn swing_path(&self, leg: usize, x: f64, h: f64) -> (Vec<Vector3<f64>>, usize) {
        let [lift, rise, air, touch] = self.swing_points(leg, x, h);
        let z0 = self.feet[leg].z;
        let m = ((lift.z - z0) / LIFT_STEP_M).ceil().max(1.0) as usize;
        let mut path: Vec<Vector3<f64>> = (1..m)
            .map(|k| Vector3::new(lift.x, lift.y, z0 + (lift.z - z0) * (k as f64 / m as f64)))
            .collect();
        path.extend([lift, rise]);
        let n = ((air - rise).norm() / SWING_STEP_M).ceil().max(1.0) as usize;
        path.extend((1..=n).map(|k| rise + (air - rise) * (k as f64 / n as f64)));
        path.push(touch);
        (path, m)
    }

    /// Whether every move of a swing reaches from `body`.
    fn swing_reaches(&self, leg: usize, x: f64, h: f64, body: &Vector3<f64>) -> bool {
        self.swing_poses(leg, x, h, body, false).is_ok()
    }

    /// Walk the swing's waypoints from `body`, each pose seeded by the one before; on the
    /// first that no pose reaches, its index, the waypoint and why (with `explain`, else an
    /// unexplained error, see [`Climber::leg_pose`]).
    fn swing_poses(
        &self,
        leg: usize,
        x: f64,
        h: f64,
        body: &Vector3<f64>,
        explain: bool,
    ) -> std::result::Result<(), (usize, Vector3<f64>, Error)> {
        let mut q = self.leg_targets(leg);
        let (path, rise) = self.swing_path(leg, x, h);
        for (i, p) in path.into_iter().enumerate() {
            self.lift_leg
                .set((i < rise && is_front(leg)).then_some(leg));
            let r = self.leg_pose(leg, &p, body, &q, explain);
            self.lift_leg.set(None);
            q = r.map_err(|e| (i, p, e))?;
        }
        Ok(())
    }

    /// Body positions from which the other legs hold and lifting `leg` keeps a predicted
    /// margin of at least `need`, nearest the present body first: forward/backward shifts
    /// (the paper's), then the same with a sideways shift toward the other three feet.
    fn body_options(&self, leg: usize, need: f64, leg_dx: f64) -> Vec<Vector3<f64>> {
        let steps = (self.p.max_body_shift_m / 0.01).round() as i64;
        let x0 = self.body.x;
        let mut dxs: Vec<f64> = (-steps..=steps).map(|i| i as f64 * 0.01).collect();
        dxs.sort_by(|a, b| a.abs().total_cmp(&b.abs()));
        let gy = (0..4)
            .filter(|&l| l != leg)
            .map(|l| self.feet[l].y)
            .sum::<f64>()
            / 3.0;
        let side = self.max_side_shift();
        let dy_side = (gy - self.body.y).clamp(-side, side);
        let mut out = Vec::new();
        // After a called-off lift, the sideways shift is tried first.
        let order = if self.lift_failed[leg] {
            [dy_side, 0.0]
        } else {
            [0.0, dy_side]
        };
        // A rear leg stepping up whose track is still below may be out of reach from the
        // body height the other three (already up) set: the body then stands lower, down to
        // its clearance over the terrain.
        let drops = if is_front(leg) {
            &[0.0][..]
        } else {
            self.body_drops()
        };
        // After a called-off rear lift (a pinned track, the leg stretched), the lowest body
        // is tried first.
        let drops: Vec<f64> = if self.lift_failed[leg] && !is_front(leg) {
            drops.iter().rev().copied().collect()
        } else {
            drops.to_vec()
        };
        // Steep rear tracks creep back as the body shifts forward over them: the body must
        // also reach them from STEEP_CREEP_M further forward.
        let steep = self.steep_rear.get();
        let creep = Vector3::new(STEEP_CREEP_M, 0.0, 0.0);
        'search: for &drop in &drops {
            for dy in order {
                for &dx in &dxs {
                    let x = x0 + dx;
                    let Some(z) = self.dropped_z(x, drop) else {
                        continue;
                    };
                    let b = Vector3::new(x, self.body.y + dy, z);
                    if self.predicted_margin(leg, dx, dy, leg_dx) >= need
                        && self.all_reach(&self.feet, &b)
                        && (!steep || self.all_reach(&self.feet, &(b + creep)))
                    {
                        out.push(b);
                    }
                }
                if !out.is_empty() {
                    break 'search;
                }
            }
        }
        if out.is_empty() && std::env::var_os("CRICKET_CLIMB_DEBUG").is_some() {
            // Is it the margin or the reach? The best predicted margin of any shift, and of
            // a shift from which every leg reaches.
            let (mut any, mut reaching) = (f64::NEG_INFINITY, f64::NEG_INFINITY);
            for dy in [0.0, dy_side] {
                for &dx in &dxs {
                    let m = self.predicted_margin(leg, dx, dy, leg_dx);
                    any = any.max(m);
                    let reach = drops.iter().any(|&drop| {
                        self.dropped_z(x0 + dx, drop).is_some_and(|z| {
                            self.all_reach(&self.feet, &Vector3::new(x0 + dx, self.body.y + dy, z))
                        })
                    });
                    if reach {
                        reaching = reaching.max(m);
                    }
                }
            }
            eprintln!(
                "      leg {leg}: need {need:.3}; best predicted margin {any:.3}, {reaching:.3} where every leg reaches"
            );
        }
        out
    }

    /// With `CRICKET_CLIMB_DEBUG` set, why each body position fails a swing up to `h`.
    fn debug_swing(&self, leg: usize, x: f64, h: f64, cur_level: f64, bodies: &[Vector3<f64>]) {
        if std::env::var_os("CRICKET_CLIMB_DEBUG").is_none() || h <= cur_level + 0.01 {
            return;
        }
        for b in bodies {
            if let Err((i, p, e)) = self.swing_poses(leg, x, h, b, true) {
                eprintln!(
                    "      x {x:.3} body {:.3}: waypoint {i} ({:.3},{:.3}): {e}",
                    b.x, p.x, p.z
                );
            }
        }
    }

    /// Plan a step of `leg` to a foothold with tip x in [lo, hi]: a higher level wins, then
    /// the place nearest `want`; the body stands where the swing reaches and the margin
    /// allows. `None` if no foothold in range can be reached from any such body position.
    fn plan_step(
        &self,
        leg: usize,
        lo: f64,
        hi: f64,
        want: f64,
    ) -> Option<(f64, f64, Vector3<f64>)> {
        let f = self.feet[leg];
        let cur_level = self.level_of(leg);
        let n = ((hi - lo) / 0.01).floor().max(-1.0) as i64;
        let mut xs: Vec<(f64, f64)> = (0..=n)
            .map(|i| lo + i as f64 * 0.01)
            .filter_map(|x| self.surface(leg, x, f.y).map(|h| (x, h)))
            .collect();
        let up = |h: f64| h > cur_level + 0.01;
        xs.sort_by(|a, b| {
            up(b.1)
                .cmp(&up(a.1))
                .then((a.0 - want).abs().total_cmp(&(b.0 - want).abs()))
        });
        if xs.is_empty() {
            self.why.borrow_mut()[leg] = format!(
                "leg {}: no place in [{lo:.3}, {hi:.3}] m where its track rests level",
                self.r.legs.legs[leg].name
            );
            if self.verbose {
                eprintln!("    leg {leg}: no foothold in [{lo:.3}, {hi:.3}]");
            }
            return None;
        }
        // A front lift (and with `rear_lift_relief` a rear one outside Phase 3) plans with
        // its full buffer over the minimum margin first; only when no foothold and body
        // position give it, with less (the measured margin must still reach the minimum
        // before the lift).
        let reliefs: &[f64] = if is_front(leg) || (self.p.rear_lift_relief && !self.stepping_up()) {
            &LIFT_RELIEF
        } else {
            &[1.0]
        };
        let mut n_bodies = 0;
        let mut need = self.p.min_stability_margin_m;
        for &relief in reliefs {
            self.lift_relief.set(relief);
            need = self.p.min_stability_margin_m + self.lift_margin(leg);
            for &(x, h) in &xs {
                let bodies = self.body_options(leg, need, x - f.x);
                n_bodies = n_bodies.max(bodies.len());
                if let Some(b) = bodies.iter().find(|b| self.swing_reaches(leg, x, h, b)) {
                    if self.verbose && relief < 1.0 {
                        eprintln!("    leg {leg}: planned with {relief} of the lift buffer");
                    }
                    return Some((x, h, *b));
                }
                self.debug_swing(leg, x, h, cur_level, &bodies);
            }
        }
        self.lift_relief.set(1.0);
        let why = if n_bodies == 0 {
            format!(
                "refusing to lift leg {}: no body shift within {:.3} m (sideways {:.3} m) gives \
                 the other legs a predicted stability margin of {need:.3} m",
                self.r.legs.legs[leg].name,
                self.p.max_body_shift_m,
                self.max_side_shift()
            )
        } else {
            format!(
                "leg {}: no foothold in [{lo:.3}, {hi:.3}] m is reachable from a body position \
                 with the margin",
                self.r.legs.legs[leg].name
            )
        };
        self.why.borrow_mut()[leg] = why;
        if self.verbose {
            eprintln!(
                "    leg {leg}: no step in [{lo:.3}, {hi:.3}] ({} footholds, {} body positions)",
                xs.len(),
                n_bodies
            );
        }
        None
    }

    /// Step `leg` to a foothold in [lo, hi] nearest `want` (see [`Climber::plan_step`]):
    /// shift the body, check the measured margin over the other three legs (refusing the
    /// lift, with an error naming the leg, if it is below `min_stability_margin_m`), then
    /// lift, move forward and put down. Returns whether the leg moved.
    fn step_to(&mut self, leg: usize, lo: f64, hi: f64, want: f64) -> Result<bool> {
        self.r.clock.leg = Some(leg);
        self.r.clock.loops += 1;
        if let Some(h) = self.r.hook.as_mut() {
            h.loop_start(self.r.sim, leg, &mut self.p)?;
            self.r.max_joint_acc = self.p.max_joint_acc_rad_s2;
        }
        let need = self.p.min_stability_margin_m;
        let name = self.r.legs.legs[leg].name.clone();
        let Some(mut plan) = self.plan_step(leg, lo, hi, want) else {
            return Ok(false);
        };
        if self.verbose {
            eprintln!(
                "  step {name} to x {:.3} (level {:.3}) from body ({:.3}, {:.3})",
                plan.0, plan.1, plan.2.x, plan.2.y
            );
        }
        // The COM prediction is rough: shift, measure, shift again if short.
        for _ in 0..3 {
            let b = plan.2;
            if (b - self.body).norm() > 0.004 {
                if !self.all_reach(&self.feet, &b) {
                    break;
                }
                self.go(self.feet, b, true)?;
            }
            let now = crate::locomotion::stance::margin_without_leg(self.r.sim.state(), leg);
            let reach = self.swing_reaches(leg, plan.0, plan.1, &self.body);
            if now >= need + 0.5 * self.lift_margin(leg) && reach {
                break;
            }
            match self.plan_step(leg, lo, hi, want) {
                Some(p) => plan = p,
                None => break,
            }
        }
        let now = crate::locomotion::stance::margin_without_leg(self.r.sim.state(), leg);
        if now < need {
            let why = format!(
                "refusing to lift leg {name}: the other legs' stability margin is {now:.4} m, \
                 below the minimum {need:.4} m, and no body shift within {:.3} m raises it",
                self.p.max_body_shift_m
            );
            if self.p.retry_short_lifts && !is_front(leg) && self.stepping_up() {
                // Phase 3 plans the step-up again from where the robot now stands (a few
                // times, then gives up with this reason).
                self.why.borrow_mut()[leg] = why;
                return Ok(false);
            }
            return Err(Error::gait("gait", why));
        }
        let (x1, h) = (plan.0, plan.1);
        // The planted tracks may have crept during the shift: the others must still hold.
        if !self.swing_reaches(leg, x1, h, &self.body) || !self.all_reach(&self.feet, &self.body) {
            return Ok(false);
        }
        let (path, rise) = self.swing_path(leg, x1, h);
        let last = path.len() - 1;
        let mut feet = self.feet;
        let before = self.r.targets;
        let start_z = self.tip_now(leg).z;
        let start_x = self.r.sim.state().body_pos[0];
        // How far the air waypoints are aimed above the path to make up for the sag of a
        // front leg reaching up (see LIFT_LAG_M); zero unless a lift fell short.
        let mut sag = 0.0;
        for m in self.swing_moves(leg, rise, last) {
            // The waypoint this move stops at; the poses on the way are each sought from the
            // one before.
            let i = m.end - 1;
            let start = self.r.targets;
            let mut goals = Vec::with_capacity(m.len());
            for k in m.clone() {
                feet[leg] = path[k];
                self.lift_leg
                    .set((k < rise && is_front(leg)).then_some(leg));
                let q = if k < last {
                    self.swing_targets(&feet, leg, sag)
                } else {
                    self.all_targets(&feet, &self.body)
                };
                self.lift_leg.set(None);
                match q {
                    Ok(q) => {
                        self.r.targets = q;
                        goals.push(q);
                    }
                    Err(e) => {
                        self.r.targets = start;
                        return Err(e);
                    }
                }
            }
            self.r.targets = start;
            // Settle only where the leg stops: lifted, risen, over its foothold, down.
            let settle = if i <= rise || i + 2 > last {
                self.p.settle_s
            } else {
                0.0
            };
            match goals.as_slice() {
                [q] => self.r.move_joints(q, settle)?,
                _ => self.r.move_through(&goals, settle)?,
            };
            let p = path[i];
            let low = |c: &Self| {
                let z = c.tip_now(leg).z;
                p.z - z > LIFT_LAG_M || (h > c.level_of(leg) + 0.01 && z < h + c.track_r)
            };
            if i == rise && is_front(leg) && low(self) {
                // The joints' compliance lets a leg reaching high sag by more than the lift
                // clears: aim the rest of the swing higher by the shortfall and rise again.
                let short = p.z - self.tip_now(leg).z;
                // The raised pose is still the lift's: its track may tip up (LIFT_PITCHES).
                self.lift_leg.set(Some(leg));
                let raised = self.raised_targets(&feet, leg, short);
                self.lift_leg.set(None);
                if let Ok(q) = raised {
                    self.r.move_joints(&q, self.p.settle_s)?;
                    sag = short;
                    if self.verbose {
                        eprintln!(
                            "      lift of {name} {short:.3} m short: aimed higher, now {:.3} m",
                            p.z - self.tip_now(leg).z
                        );
                    }
                }
            }
            // A rear track that has not left the ground at the end of its lift is pinned (the
            // leg stretched back, or the body's weight on it): carrying on drags the robot
            // backward off the tread.
            let stuck = !is_front(leg)
                && self.stepping_up()
                && i == 0
                && self.tip_now(leg).z < start_z + REAR_LIFT_MIN_M
                && self.r.sim.state().body_pos[0] < start_x - REAR_SLIP_M;
            if stuck || (i == rise && is_front(leg) && low(self)) {
                // Put the track back where it was and let the caller plan again.
                if self.verbose {
                    eprintln!(
                        "      lift of {name} called off: tip {:.3} m below its target",
                        p.z - self.tip_now(leg).z
                    );
                }
                self.r.move_joints(&before, self.p.settle_s)?;
                self.lift_failed[leg] = true;
                self.level();
                return Ok(false);
            }
            if self.verbose {
                let st = self.r.sim.state();
                let t = self.tip_now(leg);
                let through = if m.len() > 1 {
                    format!("{}..", m.start)
                } else {
                    String::new()
                };
                eprintln!(
                    "      swing {through}{i}/{last} target ({:.3},{:.3}) tip ({:.3},{:.3},{:.3}) margin {:.3} body ({:.3},{:.3},{:.3}) link contact {}",
                    p.x, p.z, t.x, t.y, t.z, st.stability_margin_m, st.body_pos[0], st.body_pos[1], st.body_pos[2], st.link_contact
                );
            }
        }
        self.feet = feet;
        self.lift_failed[leg] = false;
        self.level();
        Ok(true)
    }

    /// The moves of a swing of `leg` whose rise is waypoint `rise` and touch-down `last`, each
    /// a range of waypoints passed without stopping and ending where the leg stops: one per
    /// waypoint; with `swing_through` the lift (its parts and the rise) is one move and the
    /// forward move up to the waypoint over the foothold another. A rear leg stepping up
    /// still stops after its first lift part, where a pinned track is caught.
    fn swing_moves(&self, leg: usize, rise: usize, last: usize) -> Vec<std::ops::Range<usize>> {
        if !self.p.swing_through {
            return (0..=last).map(|i| i..i + 1).collect();
        }
        let lift_from = usize::from(!is_front(leg) && self.stepping_up()).min(rise);
        let mut moves: Vec<_> = (0..lift_from).map(|i| i..i + 1).collect();
        moves.push(lift_from..rise + 1);
        if last > rise + 1 {
            moves.push(rise + 1..last);
        }
        moves.push(last..last + 1);
        moves
    }

    /// The targets of a swing waypoint before the last: aimed `sag` higher (see
    /// [`Climber::step_to`]) where that reaches.
    fn swing_targets(
        &self,
        feet: &[Vector3<f64>; 4],
        leg: usize,
        sag: f64,
    ) -> Result<[f64; N_JOINTS]> {
        if sag > 0.0 {
            self.raised_targets(feet, leg, sag)
                .or_else(|_| self.all_targets(feet, &self.body))
        } else {
            self.all_targets(feet, &self.body)
        }
    }

    /// Where `leg`'s track tip is now (world, m).
    fn tip_now(&self, leg: usize) -> Vector3<f64> {
        let st = self.r.sim.state();
        let ql: [f64; 4] = std::array::from_fn(|j| st.q[leg * 4 + j]);
        Vector3::from(st.body_pos)
            + body_rotation(&st.body_quat) * self.r.legs.legs[leg].tip_body(&ql)
    }

    /// Slide planted tracks along the ground: leg i's tip moves `dxs[i]` forward, its belt
    /// driving it at the tip's speed while the leg follows, and the body moves `body_dx`
    /// (its height from [`Climber::body_z`]). All four tracks stay on the ground, so the
    /// support polygon changes without a lift. With every `dxs[i] == body_dx` the joints do
    /// not move: the robot rolls.
    fn slide(&mut self, dxs: [f64; 4], body_dx: f64) -> Result<()> {
        self.slide_as(dxs, body_dx, false)
    }

    /// [`Climber::slide`]; with `follow` a roll (every track and the body by the same
    /// distance) too moves the joints, so that the body keeps its height over the terrain
    /// ([`Climber::body_z`]) instead of its present one.
    fn slide_as(&mut self, dxs: [f64; 4], body_dx: f64, follow: bool) -> Result<()> {
        let (dist, n, roll) = slide_span(dxs, body_dx);
        if dist < 1e-4 {
            return Ok(());
        }
        let roll = roll && !follow;
        let (qs, feet, body) = self.slide_targets(dxs, body_dx, n, roll)?;
        // Smoothstep in time: the belts and the joints start and stop together.
        let speed = match self.p.roll_speed_m_s {
            Some(v) if roll => v,
            _ => self.p.slide_speed_m_s,
        };
        let dur = SMOOTHSTEP_PEAK * dist / speed;
        let progress = move |t: f64| smoothstep(t, dur);
        let goal = qs[n];
        let targets_at = |t: f64, out: &mut [f64]| {
            let x = progress(t).0 * n as f64;
            let i = (x.floor() as usize).min(n - 1);
            let w = x - i as f64;
            for (j, o) in out.iter_mut().enumerate() {
                *o = qs[i][j] + w * (qs[i + 1][j] - qs[i][j]);
            }
        };
        // A roll steers square to the riser (heading 0): the tracks straddling the edge grip
        // unevenly and would turn the robot.
        let speeds_at = |t: f64, s: &crate::physics::sim::State| {
            let v = progress(t).1;
            let mut out = dxs.map(|d| d * v);
            if roll {
                let yaw = body_rotation(&s.body_quat).euler_angles().2;
                let dv = (YAW_GAIN * yaw).clamp(-0.5, 0.5) * (body_dx * v).abs();
                for (leg, o) in out.iter_mut().enumerate() {
                    *o += if leg % 2 == 0 { dv } else { -dv };
                }
            }
            out
        };
        self.r.drive(dur, targets_at, &speeds_at, &goal)?;
        self.r.hold(self.p.settle_s)?;
        self.feet = feet;
        self.body = body;
        self.level();
        if self.verbose {
            eprintln!("  slid {dxs:.3?}, body {body_dx:.3}");
            self.print_state(&self.body);
        }
        Ok(())
    }

    /// The longest roll of at most `roll` m after which every leg still reaches with the body
    /// at its height there ([`Climber::body_z`]; rear tracks standing steeply if they must).
    /// A roll keeps the joints still, so the body ends it as far ahead of the rear tracks as
    /// it started; over a high riser (measured: 4 h_t) the full roll to the riser carries the
    /// body over the edge, where it must rise out of the rear legs' reach. The rear tracks
    /// then close up to the riser by sliding, the body staying behind the edge.
    fn roll_within_reach(&self, roll: f64) -> f64 {
        // With the body up to STEEP_CREEP_M further on (it creeps over the planted tracks).
        let reach_after = |d: f64| {
            let mut feet = self.feet;
            for f in feet.iter_mut() {
                f.x += d;
            }
            [0.0, STEEP_CREEP_M].iter().all(|&creep| {
                let x = self.body.x + d + creep;
                self.all_reach(&feet, &Vector3::new(x, self.body.y, self.body_z(x)))
            })
        };
        // Only a roll that ends with the body over an edge it must rise to clear is shortened.
        if self.body_floor(self.body.x + roll) <= self.body.z || reach_after(roll) {
            return roll;
        }
        let was = self.steep_rear.replace(true);
        let n = (roll / 0.02).floor() as usize;
        // No shorter roll reaching either (a staircase's next riser also sets the body's
        // height): the full roll, as a lower riser has it.
        let d = (0..n)
            .map(|i| roll - i as f64 * 0.02)
            .find(|&d| reach_after(d))
            .unwrap_or(roll);
        self.steep_rear.set(was);
        if self.verbose {
            eprintln!("  roll {d:.3} m of {roll:.3} m: the rear legs reach from there");
        }
        d
    }

    /// The joint targets of [`Climber::slide_as`] at each of its `n` sub-steps (the present
    /// targets first; all of them with `roll`), and the planned tracks and body at its end.
    /// An error names the first leg that cannot follow.
    #[allow(clippy::type_complexity)]
    fn slide_targets(
        &self,
        dxs: [f64; 4],
        body_dx: f64,
        n: usize,
        roll: bool,
    ) -> Result<(Vec<[f64; N_JOINTS]>, [Vector3<f64>; 4], Vector3<f64>)> {
        let mut qs = vec![self.r.targets];
        let mut feet = self.feet;
        let mut body = self.body;
        for k in 1..=n {
            let f = k as f64 / n as f64;
            for leg in 0..4 {
                feet[leg].x = self.feet[leg].x + f * dxs[leg];
            }
            body.x = self.body.x + f * body_dx;
            if roll {
                qs.push(self.r.targets);
                continue;
            }
            body.z = self.body_z_reaching(&feet, body.x, body.y);
            let mut q = [0.0; N_JOINTS];
            for leg in 0..4 {
                let seed: [f64; 4] = std::array::from_fn(|j| qs[k - 1][leg * 4 + j]);
                let ql = self.leg_ik_from(leg, &feet[leg], &body, &seed)?;
                q[leg * 4..leg * 4 + 4].copy_from_slice(&ql);
            }
            qs.push(q);
        }
        Ok((qs, feet, body))
    }

    /// Whether [`Climber::slide`] by `dxs` and `body_dx` can be carried out: every leg
    /// reaches at every sub-step.
    fn slide_feasible(&self, dxs: [f64; 4], body_dx: f64) -> bool {
        let (_, n, roll) = slide_span(dxs, body_dx);
        self.slide_targets(dxs, body_dx, n, roll).is_ok()
    }

    /// [`Climber::plan_step`] as if the tracks had first slid by `dxs` (see
    /// [`Climber::slide`]).
    fn plan_slid(
        &mut self,
        leg: usize,
        dxs: [f64; 4],
        lo: f64,
        hi: f64,
        want: f64,
    ) -> Option<(f64, f64, Vector3<f64>)> {
        let saved = self.feet;
        for (f, d) in self.feet.iter_mut().zip(&dxs) {
            f.x += d;
        }
        self.contact_shift.set(dxs);
        let plan = self.plan_step(leg, lo, hi, want);
        self.contact_shift.set([0.0; 4]);
        self.feet = saved;
        plan
    }

    /// x of the first riser ahead of `x` on the line y, above `level` (m).
    fn riser_ahead(&self, x: f64, y: f64, level: f64) -> Option<f64> {
        let t = self.r.sim.terrain();
        (0..300)
            .map(|i| x + i as f64 * 0.005)
            .find(|&xi| t.height_at(xi, y) > level + 0.01)
    }

    /// Phases 2 and 3 on rolling belts ([`GaitParams::roll_phase2`]): with the front tracks
    /// up, the robot rolls until the leading rear track is `riser_gap_m` from the riser, the
    /// other rear track slides up beside it, then each rear leg (left, then right) steps up,
    /// the front tracks sliding first where that gives the lift its margin and reach.
    fn roll_and_step_up(&mut self) -> Result<()> {
        self.r.phase = 2;
        // How far rear leg `leg`'s track is from where it stops, `riser_gap_m` short of the
        // riser ahead (m).
        let to_stop = |c: &Self, leg: usize| -> Result<f64> {
            let f = c.feet[leg];
            let x = c
                .riser_ahead(f.x, f.y, c.level_of(leg))
                .ok_or_else(|| Error::gait("climb", format!("no riser ahead of rear leg {leg}")))?;
            Ok(x - c.p.riser_gap_m - c.track_r - c.track_len - f.x)
        };
        // Centre the body between the tracks (a lift's side shift may have left it aside),
        // from where every leg reaches.
        self.regain_reach()?;
        self.centre_body()?;
        // Only the rear legs still below roll up to the riser (a Phase 3 that stepped one
        // rear leg up and gave up on the other comes back here).
        let below: Vec<usize> = [2, 3].into_iter().filter(|&l| !self.on_top(l)).collect();
        // The shortest of those distances: how far the robot rolls.
        let nearest = |c: &Self| {
            below.iter().try_fold(f64::INFINITY, |m, &leg| {
                Ok::<_, Error>(m.min(to_stop(c, leg)?))
            })
        };
        let roll = nearest(self)?;
        if roll.is_finite() && roll > 0.0 {
            let short = self.roll_within_reach(roll);
            self.slide([short; 4], short)?;
            if short < roll {
                // The rear tracks close up under the body, the body staying behind the edge,
                // then the robot goes on to the riser with the body rising over the edge.
                // Centre the body between the tracks first (a roll drifts sideways): a rear
                // tip under its shoulder is only just outside the joint-1 axis's offset.
                self.centre_body()?;
                let mut dxs = [0.0; 4];
                for &leg in &below {
                    dxs[leg] = (self.body.x - REAR_UNDER_M - self.feet[leg].x).max(0.0);
                }
                self.slide(dxs, 0.0)?;
                let rest = nearest(self)?;
                if rest > 0.0 {
                    self.slide_as([rest; 4], rest, true)?;
                }
                // Each slide drifts the body sideways (3-4 cm at 3.5 h_t): centre it again.
                self.centre_body()?;
            }
            // A roll's tracks may slip unevenly and end out of reach of the planned body
            // (measured with `roll_speed_m_s` 0.2: the front tracks 1.7 cm apart, one 4 mm
            // out of reach).
            self.regain_reach()?;
        }
        let mut dxs = [0.0; 4];
        for &leg in &below {
            dxs[leg] = to_stop(self, leg)?.max(0.0);
        }
        self.slide(dxs, 0.0)?;
        self.r.phase = 3;
        let first = below.first().copied().unwrap_or(2);
        let riser = self
            .riser_ahead(self.feet[first].x, self.feet[first].y, self.level_of(first))
            .unwrap_or(self.feet[first].x);
        // The step-up stance: body forward over the riser, front tracks slid to a reach that
        // leaves the body room to shift (the rear tracks stay at the riser's foot).
        let (ahead, reach) = (self.p.step_up.body_ahead_m, self.p.step_up.front_reach_m);
        let db = riser + ahead - self.body.x;
        let front = (self.feet[0].x + self.feet[1].x) / 2.0;
        let df = self.body.x + db + reach - front;
        // Without a stance every leg reaches, the slide to (df, 0) is still made if it can be
        // (the tracks then re-anchor where they land). Over a high riser it cannot (measured:
        // 4 h_t): the body then stands less far past the riser.
        let (df, dr, db) = match self.steep_stance(df, db) {
            Some((df, dr)) => (df, dr, db),
            None if self.slide_feasible([df, df, 0.0, 0.0], db) => (df, 0.0, db),
            None => (1..=6)
                .map(|i| db - i as f64 * 0.03)
                .find_map(|d| {
                    let df = self.body.x + d + reach - front;
                    self.steep_stance(df, d).map(|(df, dr)| (df, dr, d))
                })
                .unwrap_or((df, 0.0, db)),
        };
        self.slide([df, df, dr, dr], db)?;
        self.centre_body()?;
        for leg in [2, 3] {
            if self.on_top(leg) {
                continue;
            }
            // A step can still be given up after the body shift (the tracks crept and the
            // swing no longer reaches): plan again from where the robot now stands.
            let mut stepped = false;
            for _ in 0..STEP_UP_ATTEMPTS {
                self.regain_reach()?;
                let f = self.feet[leg];
                let (lo, hi) = (f.x + 0.03, f.x + self.p.max_step_m);
                let mut found = self.plan_step(leg, lo, hi, lo).is_some();
                if !found {
                    // A steep stance's lower rear track may first close up on the riser, so
                    // that the body can stand further forward.
                    let closer = [0.04, 0.08, 0.12, 0.16].map(|d| {
                        let mut dxs = [0.0; 4];
                        dxs[leg] = d;
                        dxs
                    });
                    let fronts =
                        [0.05, 0.1, 0.15, 0.2, -0.05, -0.1, -0.15].map(|o| [o, o, 0.0, 0.0]);
                    // Staggered: the front track on the lifting leg's side back, the other
                    // forward, which widens the support triangle where the body stands
                    // (`examples/stance_scan.rs` finds the high-rise stances staggered).
                    let staggered = STAGGERS.map(|(ahead, back)| {
                        if leg == 3 {
                            [ahead, -back, 0.0, 0.0]
                        } else {
                            [-back, ahead, 0.0, 0.0]
                        }
                    });
                    let steep = self.steep_rear.get();
                    let closer = closer.into_iter().filter(|_| steep);
                    let closer: Vec<[f64; 4]> = closer.collect();
                    // ... and both: the rear track closed up and the fronts moved.
                    let both: Vec<[f64; 4]> = closer
                        .iter()
                        .flat_map(|c| {
                            fronts.iter().chain(&staggered).map(move |f| {
                                let mut d = *f;
                                d[leg] = c[leg];
                                d
                            })
                        })
                        .collect();
                    for dxs in closer
                        .into_iter()
                        .chain(fronts)
                        .chain(staggered)
                        .chain(both)
                    {
                        // Only a slide that can be carried out (its moves reach).
                        if self.plan_slid(leg, dxs, lo, hi, lo).is_some()
                            && self.slide_feasible(dxs, 0.0)
                        {
                            if self.verbose {
                                eprintln!("  slide tracks {dxs:+.2?} m for leg {leg}");
                            }
                            self.slide(dxs, 0.0)?;
                            found = true;
                            break;
                        }
                    }
                }
                if !found {
                    break;
                }
                if self.step_to(leg, lo, hi, lo)? {
                    stepped = true;
                    break;
                }
            }
            if !stepped {
                let why = self.why.borrow()[leg].clone();
                return Err(Error::gait(
                    "climb",
                    format!("phase 3: rear leg {leg} cannot step up: {why}"),
                ));
            }
        }
        Ok(())
    }

    /// The step-up stance's slides of the front and rear tracks (m), for the front tracks
    /// at `df` and the body moving `db`: `(df, 0)` when every leg reaches that stance; else,
    /// with the rear tracks standing up ([`Climber::steep_rear`]), the stance with the
    /// shortest front reach, then the least rear slide, from which all four legs reach;
    /// `None` if there is none.
    fn steep_stance(&mut self, df: f64, db: f64) -> Option<(f64, f64)> {
        let stance = |c: &Self, df: f64, dr: f64| {
            let mut feet = c.feet;
            for (leg, f) in feet.iter_mut().enumerate() {
                f.x += if is_front(leg) { df } else { dr };
            }
            c.reaching_z(&feet, c.body.x + db, c.body.y).is_some()
        };
        // ... and whose slide can be carried out.
        let slides = |c: &Self, df: f64, dr: f64| c.slide_feasible([df, df, dr, dr], db);
        // Level rear tracks at the edge of their reach creep out of it: that stance must also
        // hold with them STEEP_CREEP_M further back.
        if stance(self, df, 0.0) && stance(self, df, -STEEP_CREEP_M) {
            return Some((df, 0.0));
        }
        self.steep_rear.set(true);
        let found = (0..=8)
            .map(|i| df + i as f64 * 0.04)
            .filter(|&d| d <= df.max(0.0))
            .flat_map(|d| (0..=12).map(move |k| (d, k as f64 * 0.02)))
            .find(|&(d, dr)| stance(self, d, dr) && slides(self, d, dr))
            // The tracks creep and the leveller lifts the body: from a stance at the edge of
            // the rear legs' reach the next move may not reach. Close up further if it can.
            .map(|(d, dr)| {
                [dr + 0.04, dr + 0.02]
                    .into_iter()
                    .find(|&r| stance(self, d, r) && slides(self, d, r))
                    .map_or((d, dr), |r| (d, r))
            });
        if self.verbose {
            eprintln!("  steep rear stance: (front, rear) slides {found:?}");
        }
        found
    }

    /// Move the body back, or else forward, until every leg reaches its planted track again,
    /// if one no longer does: a rear track standing steeply creeps back under a lift that is
    /// called off, and the body planned for that lift is then too far ahead of it; a front
    /// track put down at the edge of its reach ends a few millimetres beyond it once the
    /// tracks are re-anchored where they landed (staircases).
    fn regain_reach(&mut self) -> Result<()> {
        if self.all_reach(&self.feet, &self.body) {
            return Ok(());
        }
        let y = self.body.y;
        let back = (1..=10).map(|i| -(i as f64) * 0.02);
        let forward = (1..=5).map(|i| i as f64 * 0.02);
        // Along the body's line first; then, if no shift along it reaches, with the body up
        // to 3 cm to either side (a track that slipped sideways, measured on staircases).
        let found = [0.0, 0.01, -0.01, 0.02, -0.02, 0.03, -0.03]
            .into_iter()
            .find_map(|dy| {
                back.clone().chain(forward.clone()).find_map(|dx| {
                    let x = self.body.x + dx;
                    let b = Vector3::new(x, y + dy, self.reaching_z(&self.feet, x, y + dy)?);
                    let q = self.checked_targets(&self.feet, &b).ok()?;
                    Some((b, q))
                })
            });
        if let Some((b, q)) = found {
            if self.verbose {
                eprintln!("  body to {:.3} to reach the tracks", b.x);
            }
            self.go_through(&q, self.feet, b, true)?;
        }
        Ok(())
    }

    /// Take the climb's centre line from where the four tracks are now: a roll drifts
    /// sideways (by 5-7 cm over a 0.4 m roll with 10 % less friction), and tracks landing at
    /// offsets from the old line would leave the body off the middle of its support.
    fn recentre(&mut self) {
        self.centre_y = self.feet.iter().map(|f| f.y).sum::<f64>() / 4.0;
    }

    /// [`Climber::recentre`], and move the body onto the new centre line.
    fn centre_body(&mut self) -> Result<()> {
        self.recentre();
        self.move_body(self.body.x, self.centre_y)?;
        Ok(())
    }

    /// Nominal lateral position of a leg's tip (world y, m): the climb's centre line plus or
    /// minus `foot_y_m` (left legs are fl and rl).
    fn foot_y(&self, leg: usize) -> f64 {
        let side = if leg == 0 || leg == 2 { 1.0 } else { -1.0 };
        let y = if is_front(leg) {
            self.p.front_foot_y_m.unwrap_or(self.p.foot_y_m)
        } else if self.stepping_up() {
            self.p.step_up.foot_y_m
        } else {
            self.p.foot_y_m
        };
        self.centre_y + side * y
    }

    /// The surface level a planted track's plan rests on (m): its tip's planned height less
    /// the capsule radius, plus the press into the surface.
    fn level_of(&self, leg: usize) -> f64 {
        self.feet[leg].z - self.track_r + self.p.press_m
    }

    fn on_top(&self, leg: usize) -> bool {
        (self.level_of(leg) - self.top_z).abs() < 1e-6
    }

    /// Phase 3 of the rolling gait: the rear legs step up with the `step_up` parameters.
    fn stepping_up(&self) -> bool {
        self.r.phase == 3 && self.p.roll_phase2
    }

    /// [`GaitParams::max_side_shift_m`], or its `step_up` value while stepping up.
    fn max_side_shift(&self) -> f64 {
        if self.stepping_up() {
            self.p.step_up.max_side_shift_m
        } else {
            self.p.max_side_shift_m
        }
    }

    /// [`GaitParams::min_supported_track_m`], or its `step_up` value while stepping up.
    fn min_supported_track(&self) -> f64 {
        if self.stepping_up() {
            self.p.step_up.min_supported_track_m
        } else {
            self.p.min_supported_track_m
        }
    }

    /// [`GaitParams::body_height_m`], or its `step_up` value (if set) while stepping up.
    fn body_height(&self) -> f64 {
        match self.p.step_up.body_height_m {
            Some(h) if self.stepping_up() => h,
            _ => self.p.body_height_m,
        }
    }

    fn centre_x(&self) -> f64 {
        self.feet.iter().map(|f| f.x).sum::<f64>() / 4.0
    }

    /// Climb until all four tracks rest on the top level, or `max_cycles` cycles. Each cycle
    /// is the paper's: the front loop (front right, then front left), each leg after a body
    /// shift; then the rear loop (rear left, then rear right). A front leg below the top
    /// steps to the nearest place on a higher level where its whole track rests (Phase 1);
    /// on top it steps only as far as makes room for the rear leg behind it (Phase 2). A
    /// rear leg steps as far as it can, up when it can reach a higher level (Phase 3), or
    /// else to the foot of the riser, standing on its rear end.
    pub fn climb(&mut self, max_cycles: usize) -> Result<usize> {
        let y0 = self.body.y;
        let gap = self.p.min_foot_gap_m;
        let mut rear_moved = true;
        for cycle in 0..max_cycles {
            if self.at_goal() {
                let cx = self.centre_x();
                self.move_body(cx, y0)?;
                return Ok(cycle);
            }
            if (0..4).all(|l| self.on_top(l)) {
                // One step of a staircase climbed: the next begins with Phase 1.
                self.next_step()?;
                self.lift_failed = [false; 4];
                rear_moved = true;
            }
            let front_up = self.on_top(0) && self.on_top(1);
            if front_up && self.p.roll_phase2 {
                self.roll_and_step_up()?;
                continue;
            }
            self.r.phase = if !front_up { 1 } else { 2 };
            if self.p.rear_first
                && self.p.rear_slide
                && rear_moved
                && !self.on_top(0)
                && !self.on_top(1)
            {
                // The rear tracks close up to `min_foot_gap_m` behind the front tips in one
                // slide on the four planted tracks (the stepping walk-up took 4 lifts).
                let d2 = (self.feet[0].x - gap - self.feet[2].x).max(0.0);
                let d3 = (self.feet[1].x - gap - self.feet[3].x).max(0.0);
                if d2.max(d3) > 0.01 {
                    self.slide([0.0, 0.0, d2, d3], (d2 + d3) / 4.0)?;
                }
                rear_moved = false;
            }
            let mut moved = false;
            // With `rear_first`, in Phase 1 the rear legs close up first and the front legs
            // step up once the rear legs can come no closer (a compact stance gives the
            // rear lifts of Phase 2 their margin, but leaves the front legs too tucked to lift
            // over a riser: their θ2 reaches its limit).
            let front_loop =
                !self.p.rear_first || front_up || self.on_top(0) || self.on_top(1) || !rear_moved;
            for leg in [1, 0] {
                if !front_loop {
                    break;
                }
                let f = self.feet[leg];
                let mate = self.feet[leg + 2];
                let rear_min = self.feet[2].x.min(self.feet[3].x);
                let lo = f.x + 0.03;
                let hi = (f.x + self.p.max_step_m).min(rear_min + self.p.max_span_m);
                let want = if self.on_top(leg) {
                    let w = mate.x + gap + self.p.stride_m;
                    if w < lo {
                        continue;
                    }
                    w
                } else {
                    lo
                };
                moved |= self.step_to(leg, lo, hi, want)?;
            }
            let mut rear_now = false;
            if self.p.roll_phase2 && self.on_top(0) && self.on_top(1) {
                continue;
            }
            for leg in [2, 3] {
                let f = self.feet[leg];
                let mate = self.feet[leg - 2];
                let lo = f.x + 0.03;
                // Along a level, short steps, so that the rear legs leapfrog (a long step
                // of one leaves the other far behind, where its lift has no margin).
                let other = self.feet[5 - leg].x;
                let level_hi = (other + self.p.level_step_m).max(f.x + self.p.stride_m);
                let can_climb = (0..=((self.p.max_step_m / 0.01) as i64)).any(|i| {
                    let x = f.x + i as f64 * 0.01;
                    self.surface(leg, x, f.y)
                        .is_some_and(|h| h > self.level_of(leg) + 0.01)
                });
                let step = if can_climb {
                    self.p.max_step_m
                } else {
                    level_hi - f.x
                };
                let hi = (f.x + step).min(mate.x - gap);
                if hi < lo {
                    continue;
                }
                if self.on_top(0) && self.on_top(1) && !self.on_top(leg) {
                    self.r.phase = 3;
                }
                let stepped = self.step_to(leg, lo, hi, hi)?;
                rear_now |= stepped;
                moved |= stepped;
            }
            rear_moved = rear_now;
            if !moved && !front_loop {
                continue;
            }
            if !moved {
                let why: Vec<String> = self
                    .why
                    .borrow()
                    .iter()
                    .filter(|w| !w.is_empty())
                    .cloned()
                    .collect();
                return Err(Error::gait(
                    "climb",
                    format!(
                        "stalled in cycle {cycle}: no leg found a reachable foothold \
                         (feet at x = {:.3}, {:.3}, {:.3}, {:.3}): {}",
                        self.feet[0].x,
                        self.feet[1].x,
                        self.feet[2].x,
                        self.feet[3].x,
                        why.join("; ")
                    ),
                ));
            }
            *self.why.borrow_mut() = Default::default();
        }
        Err(Error::gait(
            "climb",
            format!("not on top after {max_cycles} cycles"),
        ))
    }

    /// Let `hook` carry out every control step and see every movement loop start.
    pub fn set_hook(&mut self, hook: Box<dyn StepHook + 'a>) {
        self.r.hook = Some(hook);
    }

    /// The gait parameters in force.
    pub fn params(&self) -> &GaitParams {
        &self.p
    }

    /// The moves' bookkeeping.
    pub fn runner(&self) -> &MoveRunner<'a> {
        &self.r
    }

    /// Take the trace out.
    pub fn take_trace(&mut self) -> Vec<TracePoint> {
        self.r.trace.take().unwrap_or_default()
    }
}

/// Control steps [`run_climb`] holds the start posture before the gait begins; their energy is
/// in the report's totals but not in its trace.
pub const SETTLE_STEPS: usize = 25;
/// How far before the first riser the body centre starts (m): the walking stance's front
/// reach (0.47 m) plus a 5 cm gap.
pub const START_BEFORE_RISER_M: f64 = 0.47 + 0.05;

/// The simulation and gait a scripted climb runs with, from a config directory
/// (`robot/cricket.yaml`, `gait/climb.yaml`, `sim.yaml`): the robot in the gait's
/// `climb_posture_fl`, [`START_BEFORE_RISER_M`] before the first riser of `stairs`.
pub fn stairs_climb_setup(
    config_dir: &Path,
    stairs: StairsSpec,
) -> Result<(Simulation, GaitParams)> {
    stairs_climb_setup_with(config_dir, stairs, |_, _| {})
}

/// [`stairs_climb_setup`], with `tweak` changing the robot and sim configs before the
/// simulation is built (the environments' domain randomisation).
pub fn stairs_climb_setup_with(
    config_dir: &Path,
    stairs: StairsSpec,
    tweak: impl FnOnce(&mut RobotConfig, &mut SimConfig),
) -> Result<(Simulation, GaitParams)> {
    ClimbConfigs::load(config_dir)?.stairs_setup(stairs, tweak)
}

/// The configs a scripted climb runs with, read and validated once from a config directory:
/// `robot/cricket.yaml`, the URDF it names, `gait/climb.yaml` and `sim.yaml`. Building a
/// simulation from them does no file I/O, so an environment reads its files when it is made
/// and never again.
#[derive(Clone, Debug)]
pub struct ClimbConfigs {
    /// The robot (`robot/cricket.yaml`).
    pub robot: RobotConfig,
    /// Its URDF, parsed.
    pub urdf: Arc<UrdfModel>,
    /// The gait (`gait/climb.yaml`).
    pub gait: GaitParams,
    /// The simulation (`sim.yaml`).
    pub sim: SimConfig,
}

impl ClimbConfigs {
    /// Read and validate the files under `config_dir`.
    pub fn load(config_dir: &Path) -> Result<Self> {
        let robot = RobotConfig::from_file(config_dir.join("robot").join("cricket.yaml"))?;
        let urdf = UrdfModel::load(&robot)?;
        let gait = GaitParams::from_file(config_dir.join("gait").join("climb.yaml"))?;
        let sim = SimConfig::from_file(config_dir.join("sim.yaml"))?;
        Ok(ClimbConfigs {
            robot,
            urdf,
            gait,
            sim,
        })
    }

    /// The simulation and gait of a scripted climb of `stairs` (see [`stairs_climb_setup`]),
    /// with `tweak` changing the robot and sim configs before the simulation is built.
    pub fn stairs_setup(
        &self,
        stairs: StairsSpec,
        tweak: impl FnOnce(&mut RobotConfig, &mut SimConfig),
    ) -> Result<(Simulation, GaitParams)> {
        let mut robot = self.robot.clone();
        let gait = self.gait.clone();
        robot.initial_posture_fl = gait.climb_posture_fl;
        let mut cfg = self.sim.clone();
        cfg.start_xy_m = [stairs.run_in_m - START_BEFORE_RISER_M, 0.0];
        cfg.terrain = TerrainKind::Stairs(stairs);
        tweak(&mut robot, &mut cfg);
        Ok((Simulation::with_urdf(robot, cfg, self.urdf.clone())?, gait))
    }
}

/// Scale the robot as the environments' domain randomisation does: masses by `mass`, terrain
/// and belt friction by `friction`, every motor's K_t and K_emf together by `motor` (for
/// [`stairs_climb_setup_with`]).
pub fn scale_robot(
    robot: &mut RobotConfig,
    sim: &mut SimConfig,
    mass: f64,
    friction: f64,
    motor: f64,
) {
    for m in robot.motor_models.values_mut() {
        m.k_t *= motor;
        m.k_emf *= motor;
    }
    sim.mass_scale *= mass;
    sim.friction_scale *= friction;
}

/// Settle `sim` (already reset, robot in the walking posture) and climb; errors of the gait
/// (refused lifts, unreachable footholds, stalls, blow-ups) end the climb as a failure with
/// their message.
pub fn run_climb(
    sim: &mut Simulation,
    params: &GaitParams,
    max_cycles: usize,
) -> Result<ClimbReport> {
    let start_level = {
        let s = sim.state();
        sim.terrain().height_at(s.body_pos[0], s.body_pos[1])
    };
    let q0 = sim.state().q_target;
    for _ in 0..SETTLE_STEPS {
        sim.step(&q0, &[0.0; 4])?;
    }
    let t0 = sim.state().time_s;
    let goal_z = sim.terrain().top_z_m;
    let edge_x = sim.terrain().goal_x_m;
    let rise_m = goal_z - start_level;
    let mut plan = None;
    let (cycles, failure, success, min_margin_m, body_contact_steps, trace) =
        if params.planner.enabled {
            let mut c = SearchClimber::new(sim, params.clone(), goal_z, edge_x)?;
            let t_plan = std::time::Instant::now();
            let outcome = c.climb();
            if outcome.is_err() && c.stats.plans == 0 {
                // No plan was found: the call was all search, and its time is planning time.
                c.stats.planning_s = t_plan.elapsed().as_secs_f64();
            }
            let failure = outcome.err().map(|e| e.to_string()).or_else(|| {
                c.off_goal()
                    .map(|why| format!("the plan ended off the goal level: {why}"))
            });
            let success = failure.is_none();
            let out = (
                c.stats.motions,
                failure,
                success,
                c.runner().min_margin_m,
                c.runner().body_contact_steps,
                c.take_trace(),
            );
            plan = Some(c.stats.clone());
            out
        } else {
            let mut c = Climber::new(sim, params.clone())?;
            let outcome = c.climb(max_cycles);
            let (cycles, failure) = match outcome {
                Ok(n) => (n, None),
                Err(e) => (0, Some(e.to_string())),
            };
            let success = failure.is_none() && c.at_goal();
            (
                cycles,
                failure,
                success,
                c.runner().min_margin_m,
                c.runner().body_contact_steps,
                c.take_trace(),
            )
        };
    let mut phase_time_s = [0.0; 3];
    let dt = sim.sim_config().control_period_s();
    for p in &trace {
        if (1..=3).contains(&p.phase) {
            phase_time_s[p.phase as usize - 1] += dt;
        }
    }
    let s = sim.state();
    Ok(ClimbReport {
        success,
        failure,
        time_s: s.time_s - t0,
        energy: s.energy.clone(),
        min_margin_m,
        body_contact_steps,
        rise_m,
        cycles,
        phase_time_s,
        trace,
        plan,
    })
}

/// The walking-energy table of the mode switch (Fig. 7's "knowledge"): the scripted climb's
/// energy per metre (eq. 8) on one step of each rise in `rises_ht`, from the configs in
/// `config_dir`. A climb that fails still gives the energy per metre of the walking it did
/// before it stopped; the table's `source` names every rise whose climb failed.
pub fn build_walking_table(
    config_dir: &Path,
    rises_ht: &[f64],
    max_cycles: usize,
) -> Result<crate::locomotion::mode_switch::WalkingEnergyTable> {
    let mut points = Vec::with_capacity(rises_ht.len());
    let mut failed = Vec::new();
    let mut h_t = 0.0;
    for &rise_ht in rises_ht {
        let stairs = StairsSpec {
            rise_ht,
            ..StairsSpec::default()
        };
        let (mut sim, gait) = stairs_climb_setup(config_dir, stairs)?;
        h_t = sim.robot_config().h_t_m;
        let rep = run_climb(&mut sim, &gait, max_cycles)?;
        let e = &rep.energy;
        if e.distance_m.is_nan() || e.distance_m <= 0.0 {
            return Err(Error::invalid(
                "rises_ht",
                format!("the climb of {rise_ht} h_t did not move the body: no energy per metre"),
            ));
        }
        if !rep.success {
            failed.push(format!("{rise_ht}"));
        }
        points.push((rise_ht, e.total_j / e.distance_m));
    }
    let mut table =
        crate::locomotion::mode_switch::WalkingEnergyTable::from_rises_ht(h_t, &points)?;
    table.source = Some(format!(
        "cargo run --release --example walking_table (scripted climb, configs/gait/climb.yaml, \
         {max_cycles} cycles at most); climbs that failed before the top, so E_W is the energy \
         per metre of the walking they did: {}",
        if failed.is_empty() {
            "none".to_string()
        } else {
            failed.join(", ")
        }
    ));
    Ok(table)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A blend across IK branches is refused, a small move is not.
    #[test]
    fn a_body_move_that_swings_a_planted_track_is_refused() {
        let dir = Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../configs"));
        let (mut sim, g) = stairs_climb_setup(dir, StairsSpec::default()).unwrap();
        let c = Climber::new(&mut sim, g).unwrap();
        let mut goal = c.r.targets;
        goal[1] += 0.1;
        assert!(c.check_planted_paths(&goal).is_ok());
        goal[1] += 2.4;
        let e = c.check_planted_paths(&goal).unwrap_err().to_string();
        assert!(
            e.contains("planted leg fl") && e.contains("off its path"),
            "{e}"
        );
    }
}
