//! Rolling on the tracks, with the legs as flippers to mount a step.
//!
//! The belts drive at the commanded speed with the legs in the rolling posture (the robot's
//! initial posture, `configs/robot/cricket.yaml`): every track level, the front tracks reaching
//! forward of their legs and the rear tracks backward. Each pair of legs (front, rear) watches
//! the terrain height map ahead of its leading track ends (the front ends of its tracks). When
//! an edge rising more than `min_rise_m` comes within `trigger_distance_m`, the pair turns its
//! tracks into flippers: each track pivots about its trailing end, which stays on the ground,
//! until its leading end's underside is `edge_clearance_m` above the sensed top of the step
//! (an elevation of asin((rise + clearance) / track length), at most `max_flipper_pitch_rad`).
//! The belt's underside then meets the step edge at an angle and carries the track up onto the
//! tread, as a tank's flipper does. When the terrain under the pair's trailing ends is at the
//! sensed top level, the pair is on the tread and goes back to the rolling posture. The front
//! pair mounts first; the rear pair does the same when it reaches the edge. Nothing depends on
//! a per-height table: the flipper elevation comes from the sensed rise and the measured body
//! pitch, the joint angles from the inverse kinematics ([`crate::robot::kinematics::LegKinematics::ik`]).
//!
//! A rise the flippers cannot mount (above [`RollController::max_mountable_rise_m`],
//! `track length · sin(max_flipper_pitch_rad) − edge_clearance_m` = 0.128 m with the defaults,
//! so 2-4 h_t) is rolled into in the rolling posture. The belts push the tracks' front curves
//! against the riser; in this simulation they may drag the front pair up a riser of 2-4 h_t
//! (the belt moves down the riser face and friction lifts the track) but never the rear pair,
//! so the robot ends with its body at a standstill (at 4 h_t hung on the edge) while the belts
//! slip and the joints hold the load, and the energy meter keeps counting. The controller reports a stall when over
//! `stall_window_s` the body neither advanced nor rose by `stall_min_progress_m`.
//!
//! Mounting works when driving forward (positive speed); in reverse the legs stay in the
//! rolling posture. Parameters live in `configs/gait/roll.yaml`.

use std::path::Path;

use nalgebra::{Point3, Vector3};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::locomotion::posture::{share_belt_loads, PostureController, PostureParams};
use crate::locomotion::trajectory::{JointLimits, JointPoint, JointTrajectory};
use crate::physics::sim::{EnergyState, Simulation, State, N_JOINTS};
use crate::robot::kinematics::LegKinematics;
use crate::yaml::{in_range, parse_yaml, read_file};

/// Rolling controller parameters (`configs/gait/roll.yaml`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RollParams {
    /// How far ahead of each pair's leading track ends the height map is searched (m).
    pub lookahead_m: f64,
    /// Sampling step of that search (m).
    pub scan_step_m: f64,
    /// Rises below this are rolled over in the rolling posture (m).
    pub min_rise_m: f64,
    /// A pair becomes flippers when an edge is this close to its leading track ends (m).
    pub trigger_distance_m: f64,
    /// A flipper's leading end is raised so its underside is this far above the step top (m).
    pub edge_clearance_m: f64,
    /// Largest flipper elevation above the ground (rad).
    pub max_flipper_pitch_rad: f64,
    /// A pair has mounted when the terrain under its trailing ends is within this of the
    /// sensed top level (m).
    pub mounted_tolerance_m: f64,
    /// Joint acceleration limit of the reconfiguring moves (rad/s²).
    pub max_joint_acc_rad_s2: f64,
    /// Stall detection window (s).
    pub stall_window_s: f64,
    /// Stalled: the body advanced less than this over the window (m).
    pub stall_min_progress_m: f64,
    /// Posture of the front-left leg (mirrored onto the others) with the tracks spread fore
    /// and aft, taken when an obstacle the flippers cannot mount comes within
    /// `brace_distance_m` (rad).
    pub brace_posture_fl: [f64; 4],
    /// How far ahead of the front tracks such an obstacle makes the robot brace (m).
    pub brace_distance_m: f64,
    /// The posture without internal forces and the belts' load sharing
    /// ([`crate::locomotion::posture`]).
    pub posture: PostureParams,
}

impl RollParams {
    /// Load and validate a rolling YAML file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::from_yaml(&read_file(path)?, &path.display().to_string())
    }

    /// Parse and validate rolling YAML text.
    pub fn from_yaml(text: &str, source_name: &str) -> Result<Self> {
        let p: RollParams = parse_yaml(text, source_name)?;
        p.validate(source_name)?;
        Ok(p)
    }

    /// Check every field's range; errors name the field.
    pub fn validate(&self, source_name: &str) -> Result<()> {
        let p = self;
        // (field, value, exclusive lower bound, inclusive upper bound)
        for (field, v, lo, hi) in [
            ("lookahead_m", p.lookahead_m, 0.0, 3.0),
            ("scan_step_m", p.scan_step_m, 0.0, 0.1),
            ("min_rise_m", p.min_rise_m, 0.0, 0.2),
            ("trigger_distance_m", p.trigger_distance_m, 0.0, 1.0),
            ("edge_clearance_m", p.edge_clearance_m, -1e-12, 0.2),
            ("max_flipper_pitch_rad", p.max_flipper_pitch_rad, 0.0, 1.5),
            ("mounted_tolerance_m", p.mounted_tolerance_m, 0.0, 0.1),
            ("max_joint_acc_rad_s2", p.max_joint_acc_rad_s2, 0.0, 100.0),
            ("stall_window_s", p.stall_window_s, 0.0, 30.0),
            ("stall_min_progress_m", p.stall_min_progress_m, 0.0, 1.0),
            ("brace_distance_m", p.brace_distance_m, 0.0, 3.0),
        ] {
            in_range(source_name, field, v, lo, hi)?;
        }
        p.posture.validate(source_name)?;
        for (j, q) in p.brace_posture_fl.iter().enumerate() {
            in_range(
                source_name,
                &format!("brace_posture_fl[{j}]"),
                *q,
                -std::f64::consts::TAU,
                std::f64::consts::TAU,
            )?;
        }
        if p.brace_distance_m > p.lookahead_m {
            return Err(Error::config(
                source_name,
                "brace_distance_m",
                format!(
                    "must not exceed lookahead_m ({}), got {}",
                    p.lookahead_m, p.brace_distance_m
                ),
            ));
        }
        if p.trigger_distance_m >= p.lookahead_m {
            return Err(Error::config(
                source_name,
                "trigger_distance_m",
                format!(
                    "must be below lookahead_m ({}), got {}",
                    p.lookahead_m, p.trigger_distance_m
                ),
            ));
        }
        if p.scan_step_m > p.trigger_distance_m {
            return Err(Error::config(
                source_name,
                "scan_step_m",
                format!(
                    "must not exceed trigger_distance_m ({}), got {}",
                    p.trigger_distance_m, p.scan_step_m
                ),
            ));
        }
        Ok(())
    }
}

/// What a pair of legs (front: fl, fr; rear: rl, rr) is doing.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum PairMode {
    /// Rolling posture.
    Rolling,
    /// Tracks raised as flippers to mount a step.
    Flipper {
        /// Sensed rise of the step above the ground under the pair (m).
        rise_m: f64,
        /// Sensed absolute height of the step's top (m).
        top_z_m: f64,
        /// Commanded flipper elevation above the ground (rad).
        pitch_rad: f64,
    },
}

/// One control step of a roll, for plots.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RollTracePoint {
    /// Simulated time (s).
    pub time_s: f64,
    /// Energy of the step (J), mechanical plus heat, joints plus tracks.
    pub step_j: f64,
    /// Body x (m).
    pub x_m: f64,
    /// Body z (m).
    pub z_m: f64,
    /// Whether the front / rear pair is in flipper mode.
    pub flippers: [bool; 2],
}

/// What a roll measured.
#[derive(Clone, Debug)]
pub struct RollReport {
    /// The robot rolled `distance_m` forward (along its starting heading).
    pub success: bool,
    /// All four tracks rest on terrain higher than where the roll started.
    pub mounted: bool,
    /// The roll ended in a stall (no progress over the stall window).
    pub stalled: bool,
    /// Why the roll ended short, if it did.
    pub failure: Option<String>,
    /// Simulated time of the roll (s).
    pub time_s: f64,
    /// Energy counters at the end (cumulative since the episode's reset).
    pub energy: EnergyState,
    /// Energy used during this roll (J).
    pub energy_j: f64,
    /// Progress along the starting heading (m).
    pub distance_m: f64,
    /// Path length of the body during this roll (m).
    pub path_m: f64,
    /// Energy per metre of path during this roll (J/m); infinite without motion.
    pub energy_per_m: f64,
    /// Largest rise sensed within the trigger distance of a pair (m); 0 if none.
    pub max_rise_m: f64,
    /// A rise beyond the flippers' reach came within the trigger distance; the robot rolled
    /// into it in the rolling posture.
    pub met_unmountable: bool,
    /// Control steps on which the body touched the terrain.
    pub body_contact_steps: usize,
    /// Every control step.
    pub trace: Vec<RollTracePoint>,
}

/// The energy cost of rolling for a while, for the mode-switch rule.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RollSample {
    /// Simulated time rolled (s).
    pub time_s: f64,
    /// Energy used (J).
    pub energy_j: f64,
    /// Path length of the body (m).
    pub path_m: f64,
    /// Progress along the starting heading (m).
    pub distance_m: f64,
    /// Energy per metre of path (J/m); infinite without motion.
    pub energy_per_m: f64,
    /// The roll stalled.
    pub stalled: bool,
}

/// The legs of each pair.
const PAIRS: [[usize; 2]; 2] = [[0, 1], [2, 3]];

use crate::locomotion::posture::{body_iso, leg_q};

/// The two ends of a leg's track axis in the body frame: (joint-4 end, tip).
fn track_ends(k: &LegKinematics, q: &[f64; 4]) -> (Vector3<f64>, Vector3<f64>) {
    let f = k.frames(q);
    let wrist = f[3]
        .transform_point(&Point3::new(0.0, 0.0, k.dh[3].b))
        .coords;
    (wrist, f[4].translation.vector)
}

/// The track's ends in the body frame as (trailing, leading) along body x.
fn trail_lead(k: &LegKinematics, q: &[f64; 4]) -> (Vector3<f64>, Vector3<f64>) {
    let (a, b) = track_ends(k, q);
    if b.x >= a.x {
        (a, b)
    } else {
        (b, a)
    }
}

/// Elevation (rad) of the trailing-to-leading direction of a track in the body's x-z plane.
fn elevation(k: &LegKinematics, q: &[f64; 4]) -> f64 {
    let (t, l) = trail_lead(k, q);
    let d = l - t;
    d.z.atan2(d.x)
}

/// Joint targets interpolated along a quintic from the state at some instant.
struct PairMove {
    traj: JointTrajectory,
    t0: f64,
}

/// The rolling controller: one [`RollController::step`] per control step.
pub struct RollController {
    params: RollParams,
    speed: f64,
    legs: [LegKinematics; 4],
    track_r: f64,
    q_roll: [f64; N_JOINTS],
    moves: [Option<PairMove>; 2],
    modes: [PairMode; 2],
    targets: [f64; N_JOINTS],
    start_xy: [f64; 2],
    heading: [f64; 2],
    /// (time, progress, body z) history over the stall window.
    history: std::collections::VecDeque<(f64, f64, f64)>,
    stalled: bool,
    max_rise_m: f64,
    unmountable: bool,
    q_brace: [f64; N_JOINTS],
    braced: bool,
    posture: PostureController,
}

impl RollController {
    /// A controller for the simulation's current state, driving at `speed_m_s`. The legs move
    /// from their current targets to the rolling posture first.
    pub fn new(sim: &Simulation, params: RollParams, speed_m_s: f64) -> Result<Self> {
        params.validate("RollParams")?;
        if !speed_m_s.is_finite() {
            return Err(Error::invalid(
                "speed_m_s",
                format!("must be finite, got {speed_m_s}"),
            ));
        }
        let s = sim.state();
        let rot = body_iso(s).rotation;
        let fwd = rot * Vector3::x();
        let n = fwd.x.hypot(fwd.y);
        let heading = if n > 1e-9 {
            [fwd.x / n, fwd.y / n]
        } else {
            [1.0, 0.0]
        };
        let q_roll = sim.robot_config().initial_posture();
        let posture = PostureController::new(sim.robot_config(), params.posture.clone())?;
        let q_brace = {
            let mut r = sim.robot_config().clone();
            r.initial_posture_fl = params.brace_posture_fl;
            r.initial_posture()
        };
        let mut c = RollController {
            params,
            speed: speed_m_s,
            legs: std::array::from_fn(LegKinematics::cricket),
            track_r: sim.robot_config().h_t_m / 2.0,
            q_roll,
            moves: [None, None],
            modes: [PairMode::Rolling; 2],
            targets: s.q_target,
            start_xy: [s.body_pos[0], s.body_pos[1]],
            heading,
            history: Default::default(),
            stalled: false,
            max_rise_m: 0.0,
            unmountable: false,
            q_brace,
            braced: false,
            posture,
        };
        let t = s.time_s;
        for pair in 0..2 {
            let g = c.rolling_goal(pair);
            c.set_goal(pair, g, t)?;
        }
        Ok(c)
    }

    /// The commanded belt speed (m/s).
    pub fn speed(&self) -> f64 {
        self.speed
    }

    /// Change the commanded belt speed (m/s).
    pub fn set_speed(&mut self, speed_m_s: f64) {
        self.speed = speed_m_s;
    }

    /// What each pair (front, rear) is doing.
    pub fn modes(&self) -> [PairMode; 2] {
        self.modes
    }

    /// Whether the body neither advanced nor rose by `stall_min_progress_m` over the last
    /// stall window while the belts were driven.
    pub fn stalled(&self) -> bool {
        self.stalled
    }

    /// Largest rise sensed within the trigger distance of a pair so far (m).
    pub fn max_rise_m(&self) -> f64 {
        self.max_rise_m
    }

    /// Whether a rise beyond [`RollController::max_mountable_rise_m`] came within the trigger
    /// distance (the robot rolls into it rather than reconfiguring).
    pub fn met_unmountable(&self) -> bool {
        self.unmountable
    }

    /// The highest rise the flippers mount (m): a track pivoted about its trailing end to
    /// `max_flipper_pitch_rad` lifts its leading end by `length · sin(pitch)`, less the
    /// clearance kept above the step top.
    pub fn max_mountable_rise_m(&self) -> f64 {
        self.legs[0].dh[3].a * self.params.max_flipper_pitch_rad.sin()
            - self.params.edge_clearance_m
    }

    /// Progress of the body along the starting heading (m).
    pub fn progress_m(&self, s: &State) -> f64 {
        (s.body_pos[0] - self.start_xy[0]) * self.heading[0]
            + (s.body_pos[1] - self.start_xy[1]) * self.heading[1]
    }

    fn rolling_goal(&self, pair: usize) -> [f64; 8] {
        let q = if self.braced {
            &self.q_brace
        } else {
            &self.q_roll
        };
        let mut g = [0.0; 8];
        for (i, &leg) in PAIRS[pair].iter().enumerate() {
            g[i * 4..i * 4 + 4].copy_from_slice(&q[leg * 4..leg * 4 + 4]);
        }
        g
    }

    /// Whether the tracks were spread into the brace posture for an obstacle ahead that the
    /// flippers cannot mount.
    pub fn braced(&self) -> bool {
        self.braced
    }

    /// Spread the tracks into the brace posture now (as for an obstacle the flippers cannot
    /// mount), with the posture loop and belt sharing off: for rolling back from such an
    /// obstacle, where the walking gait starts.
    pub fn brace(&mut self, sim: &Simulation) -> Result<()> {
        self.braced = true;
        let t = sim.state().time_s;
        for pair in 0..2 {
            if self.modes[pair] == PairMode::Rolling {
                let g = self.rolling_goal(pair);
                self.set_goal(pair, g, t)?;
            }
        }
        Ok(())
    }

    /// Start a quintic move of a pair's joints from where their targets are now (with their
    /// current speed) to `goal`, at rest, under the acceleration limit.
    fn set_goal(&mut self, pair: usize, goal: [f64; 8], t: f64) -> Result<()> {
        let start: Vec<JointPoint> = (0..8)
            .map(|j| match &self.moves[pair] {
                Some(m) => {
                    let mut p = m.traj.joints[j].eval(t - m.t0);
                    p.acc = 0.0;
                    p
                }
                None => JointPoint::at_rest(self.targets[pair * 8 + j]),
            })
            .collect();
        let end: Vec<JointPoint> = goal.iter().map(|&q| JointPoint::at_rest(q)).collect();
        let limits = JointLimits {
            max_acc: Some(self.params.max_joint_acc_rad_s2),
            max_vel: None,
        };
        let traj = JointTrajectory::with_limits(&start, &end, limits, 0.05)?;
        self.moves[pair] = Some(PairMove { traj, t0: t });
        Ok(())
    }

    /// Joint angles of one leg with its track pivoted about its trailing end (which keeps its
    /// rolling-posture place in the body frame) to the body-frame elevation `elev` (rad).
    fn flipper_leg(&self, leg: usize, elev: f64) -> Result<[f64; 4]> {
        let k = &self.legs[leg];
        let q0 = leg_q(&self.q_roll, leg);
        let (trail, _) = trail_lead(k, &q0);
        let (wrist, tip) = track_ends(k, &q0);
        let tip_trails = tip.x < wrist.x;
        let len = k.dh[3].a;
        // The pitch θ2+θ3+θ4 moves the track's elevation one-for-one, with a sign that depends
        // on the leg's mirroring: measure it.
        let p0 = q0[1] + q0[2] + q0[3];
        let e0 = elevation(k, &q0);
        let mut q1 = q0;
        q1[3] += 0.1;
        let sign = (elevation(k, &q1) - e0).signum();
        let pitch = p0 + sign * (elev - e0);
        let target = if tip_trails {
            tip
        } else {
            // The wrist (trailing end) stays; the tip goes round it.
            Vector3::new(
                trail.x + len * elev.cos(),
                tip.y,
                trail.z + len * elev.sin(),
            )
        };
        k.ik(&target, pitch, &q0)
    }

    /// Goal of a pair turned into flippers at world elevation `pitch` on a body pitched
    /// nose-up by `body_pitch`. Backs off the elevation until the inverse kinematics succeeds.
    fn flipper_goal(&self, pair: usize, pitch: f64, body_pitch: f64) -> Result<[f64; 8]> {
        let mut g = [0.0; 8];
        for (i, &leg) in PAIRS[pair].iter().enumerate() {
            let mut elev = pitch - body_pitch;
            let mut q = self.flipper_leg(leg, elev);
            for _ in 0..20 {
                if q.is_ok() {
                    break;
                }
                elev -= 0.05 * elev.signum();
                q = self.flipper_leg(leg, elev);
            }
            g[i * 4..i * 4 + 4].copy_from_slice(&q?);
        }
        Ok(g)
    }

    /// World positions of the (trailing, leading) ends of each leg's track, from the measured
    /// joint angles.
    fn world_ends(&self, s: &State) -> [(Vector3<f64>, Vector3<f64>); 4] {
        let iso = body_iso(s);
        std::array::from_fn(|leg| {
            let (t, l) = trail_lead(&self.legs[leg], &leg_q(&s.q, leg));
            (
                iso.transform_point(&Point3::from(t)).coords,
                iso.transform_point(&Point3::from(l)).coords,
            )
        })
    }

    /// The first rise of more than `min_rise_m` ahead of a point on the ground at height
    /// `ground`: (distance from the point, rise, top height).
    fn edge_ahead(
        &self,
        sim: &Simulation,
        from: &Vector3<f64>,
        ground: f64,
    ) -> Option<(f64, f64, f64)> {
        let p = &self.params;
        let terrain = sim.terrain();
        let [hx, hy] = self.heading;
        let n = (p.lookahead_m / p.scan_step_m).ceil() as usize;
        for i in 0..=n {
            let d = i as f64 * p.scan_step_m;
            let h = terrain.height_at(from.x + d * hx, from.y + d * hy);
            if h > ground + p.min_rise_m {
                // The top: the highest level within one track radius beyond the edge.
                let m = (self.track_r / p.scan_step_m).ceil() as usize;
                let top = (0..=m)
                    .map(|j| {
                        let e = d + j as f64 * p.scan_step_m;
                        terrain.height_at(from.x + e * hx, from.y + e * hy)
                    })
                    .fold(h, f64::max);
                return Some((d, top - ground, top));
            }
        }
        None
    }

    fn update_modes(&mut self, sim: &Simulation) -> Result<()> {
        let s = sim.state();
        let t = s.time_s;
        let ends = self.world_ends(s);
        let terrain = sim.terrain();
        let iso = body_iso(s);
        let fwd = iso.rotation * Vector3::x();
        let body_pitch = fwd.z.clamp(-1.0, 1.0).asin();
        let tol = self.params.mounted_tolerance_m;
        for (pair, pair_legs) in PAIRS.iter().enumerate() {
            match self.modes[pair] {
                PairMode::Rolling => {
                    if self.speed <= 0.0 {
                        continue;
                    }
                    // The nearest edge ahead of either leg's leading end.
                    let mut found: Option<(f64, f64, f64)> = None;
                    for &leg in pair_legs {
                        let (trail, lead) = ends[leg];
                        let ground = terrain
                            .height_at(trail.x, trail.y)
                            .max(terrain.height_at(lead.x, lead.y));
                        // Search from the track's front surface.
                        let front = lead
                            + Vector3::new(self.heading[0], self.heading[1], 0.0) * self.track_r;
                        if let Some(e) = self.edge_ahead(sim, &front, ground) {
                            if found.is_none_or(|f| e.0 < f.0) {
                                found = Some(e);
                            }
                        }
                    }
                    let Some((dist, rise, top)) = found else {
                        continue;
                    };
                    if pair == 0
                        && !self.braced
                        && rise > self.max_mountable_rise_m()
                        && dist <= self.params.brace_distance_m
                    {
                        // An obstacle the flippers cannot mount: spread the tracks fore and
                        // aft before meeting it, so that rolling into it (and stalling) does
                        // not tip the robot over backwards.
                        self.brace(sim)?;
                    }
                    if dist > self.params.trigger_distance_m {
                        continue;
                    }
                    self.max_rise_m = self.max_rise_m.max(rise);
                    if rise > self.max_mountable_rise_m() {
                        // Beyond the flippers' reach: keep rolling into it (and stall).
                        self.unmountable = true;
                        continue;
                    }
                    let len = self.legs[0].dh[3].a;
                    let pitch = ((rise + self.params.edge_clearance_m) / len)
                        .min(1.0)
                        .asin();
                    let goal = self.flipper_goal(pair, pitch, body_pitch)?;
                    self.set_goal(pair, goal, t)?;
                    self.modes[pair] = PairMode::Flipper {
                        rise_m: rise,
                        top_z_m: top,
                        pitch_rad: pitch,
                    };
                }
                PairMode::Flipper { top_z_m, .. } => {
                    let on_top = pair_legs.iter().all(|&leg| {
                        let (trail, _) = ends[leg];
                        terrain.height_at(trail.x, trail.y) >= top_z_m - tol
                    });
                    if on_top || self.speed <= 0.0 {
                        let g = self.rolling_goal(pair);
                        self.set_goal(pair, g, t)?;
                        self.modes[pair] = PairMode::Rolling;
                    }
                }
            }
        }
        Ok(())
    }

    /// One control step: update the pairs' modes from the sensed terrain, then step the
    /// simulation with the interpolated joint targets and the commanded belt speed. A physics
    /// blow-up is an error.
    pub fn step<'s>(&mut self, sim: &'s mut Simulation) -> Result<&'s State> {
        let (targets, speeds) = self.targets(sim)?;
        let s = sim.step(&targets, &speeds)?;
        if let Some(term) = &s.termination {
            return Err(Error::gait("roll", term.to_string()));
        }
        self.observe(s);
        Ok(s)
    }

    /// The first half of [`RollController::step`], for callers that step the simulation
    /// themselves: update the pairs' modes and return the joint targets and belt speeds of
    /// the next control step. Call [`RollController::observe`] with the state after it.
    pub fn targets(&mut self, sim: &Simulation) -> Result<([f64; N_JOINTS], [f64; 4])> {
        self.update_modes(sim)?;
        let dt = sim.sim_config().control_period_s();
        let t = sim.state().time_s + dt;
        for pair in 0..2 {
            if let Some(m) = &self.moves[pair] {
                let mut q = [0.0; 8];
                m.traj.positions_at(t - m.t0, &mut q);
                self.targets[pair * 8..pair * 8 + 8].copy_from_slice(&q);
            }
        }
        let s = sim.state();
        let iso = body_iso(s);
        let driven = self.speed.abs() > 1e-6;
        // The joints set each track's normal load and centre of pressure; driven belts own
        // the force along their motion, which they share (`share_belt_loads`); standing,
        // the joints hold the fore-aft forces too. A pair in flipper mode or still moving is
        // left alone, and so is every leg once braced against an obstacle.
        let ignore: [[Option<Vector3<f64>>; 2]; 4] = std::array::from_fn(|leg| {
            let f = self.legs[leg].frames(&leg_q(&s.q, leg));
            let belt = iso.rotation * (f[4].rotation * Vector3::x());
            let lateral = iso.rotation * (f[4].rotation * Vector3::z());
            [driven.then_some(belt), Some(lateral)]
        });
        let active: [bool; 4] = std::array::from_fn(|leg| {
            let pair = leg / 2;
            !self.braced
                && self.modes[pair] == PairMode::Rolling
                && self.moves[pair]
                    .as_ref()
                    .is_none_or(|m| t - m.t0 >= m.traj.duration_s())
        });
        let q = self.posture.targets(&self.targets, s, &active, &ignore);
        let p = &self.params.posture;
        let speeds = if p.enabled && driven && !self.braced {
            share_belt_loads(
                &[self.speed; 4],
                s,
                p.belt_share_gain_m_s_per_n,
                p.max_belt_trim_m_s,
            )
        } else {
            [self.speed; 4]
        };
        Ok((q, speeds))
    }

    /// The posture loop (its offsets and status).
    pub fn posture(&self) -> &PostureController {
        &self.posture
    }

    /// The second half of [`RollController::step`]: stall detection over a sliding window
    /// (neither forward progress nor a climb), from the state after the step.
    pub fn observe(&mut self, s: &State) {
        let dt = s.time_s - self.history.back().map_or(s.time_s, |h| h.0);
        let progress = self.progress_m(s);
        let z = s.body_pos[2];
        self.history.push_back((s.time_s, progress, z));
        while self
            .history
            .front()
            .is_some_and(|&(t0, _, _)| s.time_s - t0 > self.params.stall_window_s + 1e-9)
        {
            self.history.pop_front();
        }
        let (t0, p0, z0) = self
            .history
            .front()
            .copied()
            .unwrap_or((s.time_s, progress, z));
        let min = self.params.stall_min_progress_m;
        self.stalled = self.speed != 0.0
            && s.time_s - t0 >= self.params.stall_window_s - 0.5 * dt
            && (progress - p0) * self.speed.signum() < min
            && z - z0 < min;
    }

    /// Whether all four tracks rest on terrain higher than where the roll started (by more than
    /// `min_rise_m`), touching it.
    pub fn mounted(&self, sim: &Simulation) -> bool {
        let s = sim.state();
        let terrain = sim.terrain();
        let base = terrain.height_at(self.start_xy[0], self.start_xy[1]);
        let ends = self.world_ends(s);
        (0..4).all(|leg| {
            let (t, l) = ends[leg];
            let ht = terrain.height_at(t.x, t.y);
            let hl = terrain.height_at(l.x, l.y);
            s.track_contact[leg]
                && ht > base + self.params.min_rise_m
                && (ht - hl).abs() < 1e-9
                && s.contact_points
                    .iter()
                    .zip(&s.contact_legs)
                    .filter(|(_, &cl)| cl == leg)
                    .all(|(p, _)| (p[2] - ht).abs() < 0.02)
        })
    }
}

/// Roll at `speed_m_s` until the body has advanced `distance_m` along its starting heading, the
/// roll stalls, or `max_time_s` of simulated time passes. Flippers mount steps on the way.
pub fn run_roll(
    sim: &mut Simulation,
    params: &RollParams,
    speed_m_s: f64,
    distance_m: f64,
    max_time_s: f64,
) -> Result<RollReport> {
    if distance_m.is_nan() {
        return Err(Error::invalid("distance_m", "must not be NaN"));
    }
    if !(max_time_s.is_finite() && max_time_s > 0.0) {
        return Err(Error::invalid(
            "max_time_s",
            format!("must be finite and > 0, got {max_time_s}"),
        ));
    }
    let mut c = RollController::new(sim, params.clone(), speed_m_s)?;
    let s0 = sim.state().clone();
    let mut trace = Vec::new();
    let mut body_contact_steps = 0;
    let mut failure = None;
    let mut success = false;
    loop {
        let s = c.step(sim)?;
        body_contact_steps += usize::from(s.body_contact);
        let flippers = c.modes().map(|m| matches!(m, PairMode::Flipper { .. }));
        trace.push(RollTracePoint {
            time_s: s.time_s,
            step_j: s.energy.step_j,
            x_m: s.body_pos[0],
            z_m: s.body_pos[2],
            flippers,
        });
        let elapsed = s.time_s - s0.time_s;
        if c.progress_m(s) >= distance_m {
            success = true;
            break;
        }
        if c.stalled() {
            failure = Some(format!(
                "stalled: less than {} m of progress in {} s",
                params.stall_min_progress_m, params.stall_window_s
            ));
            break;
        }
        if elapsed >= max_time_s - 1e-9 {
            failure = Some(format!("time out after {elapsed:.2} s"));
            break;
        }
    }
    let mounted = c.mounted(sim);
    let s = sim.state();
    let energy_j = s.energy.total_j - s0.energy.total_j;
    let path_m = s.energy.distance_m - s0.energy.distance_m;
    Ok(RollReport {
        success,
        mounted,
        stalled: c.stalled(),
        failure,
        time_s: s.time_s - s0.time_s,
        energy: s.energy.clone(),
        energy_j,
        distance_m: c.progress_m(s),
        path_m,
        energy_per_m: if path_m > 0.0 {
            energy_j / path_m
        } else {
            f64::INFINITY
        },
        max_rise_m: c.max_rise_m(),
        met_unmountable: c.met_unmountable(),
        body_contact_steps,
        trace,
    })
}

/// Roll at `speed_m_s` for `duration_s` of simulated time (or until a stall) and report the
/// energy per metre of path: the rolling side of the mode-switch rule.
pub fn roll_energy_per_m(
    sim: &mut Simulation,
    params: &RollParams,
    speed_m_s: f64,
    duration_s: f64,
) -> Result<RollSample> {
    let r = run_roll(sim, params, speed_m_s, f64::INFINITY, duration_s)?;
    Ok(RollSample {
        time_s: r.time_s,
        energy_j: r.energy_j,
        path_m: r.path_m,
        distance_m: r.distance_m,
        energy_per_m: r.energy_per_m,
        stalled: r.stalled,
    })
}
