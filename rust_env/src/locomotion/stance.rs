//! Cartesian stance control: the building block of the scripted gait (Section III).
//!
//! The gait is planned as body moves and leg moves in Cartesian space; this module turns them
//! into joint targets. A [`Stance`] holds each leg's track-tip position and track pitch in the
//! body frame; moving the body by a displacement while the tracks stay planted is the same as
//! moving every planted tip by minus that displacement in the body frame. Inverse kinematics
//! ([`crate::robot::kinematics::LegKinematics::ik`]) gives the joint angles, and quintic trajectories
//! under a joint acceleration limit ([`crate::locomotion::trajectory`]) carry the robot from one stance to
//! the next, as the paper did (joint accelerations held constant).

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::locomotion::params::GaitParams;
use crate::locomotion::posture::leg_q;
use crate::locomotion::trajectory::{JointLimits, JointPath, JointPoint, JointTrajectory};
use crate::physics::sim::{Simulation, State, Termination, N_JOINTS, N_TRACKS};
use crate::robot::kinematics::LegKinematics;
use crate::robot::stability::margin_without;

/// Track-tip positions (body frame, m) and track pitches θ2+θ3+θ4 (rad) of the four legs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stance {
    /// Tip of each leg's track in the body frame (m).
    pub tips: [Vector3<f64>; 4],
    /// Pitch of each track in its leg plane (rad).
    pub pitch: [f64; 4],
}

/// The four legs' kinematics.
#[derive(Clone, Debug)]
pub struct Legs {
    /// One per leg, in the order fl, fr, rl, rr.
    pub legs: [LegKinematics; 4],
}

impl Default for Legs {
    fn default() -> Self {
        Legs {
            legs: std::array::from_fn(LegKinematics::cricket),
        }
    }
}

impl Legs {
    /// The stance of joint angles `q` (forward kinematics, eq. 1).
    pub fn stance(&self, q: &[f64; N_JOINTS]) -> Stance {
        let mut s = Stance {
            tips: [Vector3::zeros(); 4],
            pitch: [0.0; 4],
        };
        for (i, leg) in self.legs.iter().enumerate() {
            let ql = leg_q(q, i);
            s.tips[i] = leg.tip_body(&ql);
            s.pitch[i] = ql[1] + ql[2] + ql[3];
        }
        s
    }

    /// Joint angles for a stance (inverse kinematics, each leg seeded by `seed`).
    pub fn joint_targets(
        &self,
        stance: &Stance,
        seed: &[f64; N_JOINTS],
    ) -> Result<[f64; N_JOINTS]> {
        let mut q = [0.0; N_JOINTS];
        for (i, leg) in self.legs.iter().enumerate() {
            let ql = leg.ik(&stance.tips[i], stance.pitch[i], &leg_q(seed, i))?;
            q[i * 4..i * 4 + 4].copy_from_slice(&ql);
        }
        Ok(q)
    }
}

impl Stance {
    /// The stance after moving the body by `delta` (body frame, m) with every track planted.
    pub fn body_moved(&self, delta: Vector3<f64>) -> Stance {
        let mut s = *self;
        for t in &mut s.tips {
            *t -= delta;
        }
        s
    }

    /// The stance with one leg's tip moved by `delta` (body frame, m).
    pub fn leg_moved(&self, leg: usize, delta: Vector3<f64>) -> Stance {
        let mut s = *self;
        s.tips[leg] += delta;
        s
    }
}

/// Belt speeds (m/s) at time `t` into a move, given the state: see [`MoveRunner::drive`].
pub type SpeedsAt<'f> = dyn Fn(f64, &State) -> [f64; 4] + 'f;

/// Carries out stance-to-stance moves on a simulation.
/// Where a scripted move is in the gait, for whoever carries out its control steps.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct GaitClock {
    /// Gait phase label (0 = none; the climb uses 1-3).
    pub phase: u8,
    /// The leg whose movement loop is running (0..4: fl, fr, rl, rr), if any.
    pub leg: Option<usize>,
    /// Movement loops started since the gait began.
    pub loops: usize,
    /// Fraction (0..1] of the current move done after this control step.
    pub move_fraction: f64,
}

/// Who carries out the control steps of scripted moves: by default the runner calls
/// `sim.step(q, speeds)`; an environment puts a hook here that adds a learned residual to
/// the gait's targets, or hands control to an agent between movement loops.
pub trait StepHook {
    /// Advance `sim` one control step toward the gait's joint targets `q` and belt speeds
    /// `speeds`. An error stops the move, and with it the gait.
    fn step(
        &mut self,
        sim: &mut Simulation,
        q: &[f64; N_JOINTS],
        speeds: &[f64; N_TRACKS],
        clock: &GaitClock,
    ) -> Result<()>;

    /// Called before each movement loop (one leg's step) with the gait parameters, which the
    /// hook may change for that loop. An error stops the gait.
    fn loop_start(
        &mut self,
        _sim: &Simulation,
        _leg: usize,
        _params: &mut GaitParams,
    ) -> Result<()> {
        Ok(())
    }
}

/// A hook that stops a gait when its `stop`-th movement loop is about to begin (an
/// `Error::Interrupted` naming the loop), leaving the simulation in the state the gait had
/// reached: for planning from a stance the rule-based gait walks into.
#[derive(Clone, Copy, Debug)]
pub struct StopAtLoop {
    /// The movement loop (1 = the first) before which the gait stops.
    pub stop: usize,
    started: usize,
}

impl StopAtLoop {
    /// Stop before movement loop `stop` (1 = the first).
    pub fn new(stop: usize) -> Self {
        StopAtLoop { stop, started: 0 }
    }
}

impl StepHook for StopAtLoop {
    fn step(
        &mut self,
        sim: &mut Simulation,
        q: &[f64; N_JOINTS],
        speeds: &[f64; N_TRACKS],
        _clock: &GaitClock,
    ) -> Result<()> {
        sim.step(q, speeds).map(|_| ())
    }

    fn loop_start(
        &mut self,
        _sim: &Simulation,
        _leg: usize,
        _params: &mut GaitParams,
    ) -> Result<()> {
        self.started += 1;
        if self.started >= self.stop {
            return Err(Error::Interrupted(format!("movement loop {}", self.stop)));
        }
        Ok(())
    }
}

pub struct MoveRunner<'a> {
    /// The simulation.
    pub sim: &'a mut Simulation,
    /// The legs' kinematics.
    pub legs: Legs,
    /// Joint acceleration limit of every move (rad/s²).
    pub max_joint_acc: f64,
    /// Belt speeds during the moves (m/s).
    pub track_speeds: [f64; 4],
    /// The joint targets in force.
    pub targets: [f64; N_JOINTS],
    /// Smallest stability margin seen over the moves (m).
    pub min_margin_m: f64,
    /// Control steps on which the body box touched the terrain.
    pub body_contact_steps: usize,
    /// Gait phase label written into the trace (0 = none; the climb uses 1-3).
    pub phase: u8,
    /// Per-control-step record, when enabled with [`MoveRunner::with_trace`].
    pub trace: Option<Vec<TracePoint>>,
    /// Gain of the belt position hold (1/s): each belt is commanded its speed in
    /// `track_speeds` minus this times how far it has crept since the runner started, so a
    /// planted track does not creep under the horizontal loads of walking. 0 turns it off.
    pub belt_hold_gain: f64,
    /// Who steps the simulation (see [`StepHook`]); `None` calls `sim.step` directly.
    pub hook: Option<Box<dyn StepHook + 'a>>,
    /// The gait's position, passed to the hook.
    pub clock: GaitClock,
    belt_travel_m: [f64; 4],
}

/// One control step of a scripted run, for the paper's Figs. 5-6.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TracePoint {
    /// Simulated time (s).
    pub time_s: f64,
    /// Energy of the step (J), mechanical plus heat, joints plus tracks.
    pub step_j: f64,
    /// Its mechanical share (J).
    pub step_mech_j: f64,
    /// Body x (m).
    pub x_m: f64,
    /// Body z (m).
    pub z_m: f64,
    /// Stability margin (m).
    pub margin_m: f64,
    /// Gait phase label.
    pub phase: u8,
}

impl<'a> MoveRunner<'a> {
    /// Start from the simulation's current targets.
    pub fn new(sim: &'a mut Simulation, max_joint_acc: f64) -> Self {
        let targets = sim.state().q_target;
        MoveRunner {
            sim,
            legs: Legs::default(),
            max_joint_acc,
            track_speeds: [0.0; 4],
            targets,
            min_margin_m: f64::INFINITY,
            body_contact_steps: 0,
            phase: 0,
            trace: None,
            belt_hold_gain: 0.0,
            hook: None,
            clock: GaitClock::default(),
            belt_travel_m: [0.0; 4],
        }
    }

    /// Record every control step into [`MoveRunner::trace`].
    pub fn with_trace(mut self) -> Self {
        self.trace = Some(Vec::new());
        self
    }

    /// The stance of the targets in force.
    pub fn stance(&self) -> Stance {
        self.legs.stance(&self.targets)
    }

    /// Move to `stance` along quintic joint trajectories under the acceleration limit, then
    /// hold for `settle_s`. Returns the state at the end; a physics blow-up is an error.
    pub fn move_to(&mut self, stance: &Stance, settle_s: f64) -> Result<State> {
        let goal = self.legs.joint_targets(stance, &self.targets)?;
        self.move_joints(&goal, settle_s)
    }

    /// Move the joint targets to `goal` along quintic trajectories under the acceleration
    /// limit, then hold for `settle_s`. A physics blow-up is an error.
    pub fn move_joints(&mut self, goal: &[f64; N_JOINTS], settle_s: f64) -> Result<State> {
        let start: Vec<JointPoint> = self
            .targets
            .iter()
            .map(|&q| JointPoint::at_rest(q))
            .collect();
        let end: Vec<JointPoint> = goal.iter().map(|&q| JointPoint::at_rest(q)).collect();
        let limits = JointLimits {
            max_acc: Some(self.max_joint_acc),
            max_vel: None,
        };
        let traj = JointTrajectory::with_limits(&start, &end, limits, 0.05)?;
        self.follow(
            traj.duration_s() + settle_s,
            |t, q| traj.positions_at(t, q),
            None,
            goal,
        )
    }

    /// Move the joint targets through `goals` in order, stopping only at the last (a
    /// [`JointPath`] under the acceleration limit), then hold for `settle_s`.
    pub fn move_through(&mut self, goals: &[[f64; N_JOINTS]], settle_s: f64) -> Result<State> {
        let Some(last) = goals.last() else {
            return Ok(self.sim.state().clone());
        };
        let points: Vec<Vec<f64>> = std::iter::once(self.targets.to_vec())
            .chain(goals.iter().map(|g| g.to_vec()))
            .collect();
        let path = JointPath::through(&points, self.max_joint_acc, 0.05)?;
        self.follow(
            path.duration_s() + settle_s,
            |t, q| path.positions_at(t, q),
            None,
            last,
        )
    }

    /// Hold the current joint targets for `duration_s`.
    pub fn hold(&mut self, duration_s: f64) -> Result<State> {
        let q0 = self.targets;
        self.run_for(duration_s, |_, q| q.copy_from_slice(&q0), None)?;
        Ok(self.sim.state().clone())
    }

    /// Step for `duration_s` with joint targets `targets_at(t, out)` and belt speeds
    /// `speeds_at(t, state)` (m/s) at time `t` since the start, then take `goal` as the
    /// targets in force: a move whose belts drive, as when a planted track slides along the
    /// ground.
    pub fn drive(
        &mut self,
        duration_s: f64,
        targets_at: impl Fn(f64, &mut [f64]),
        speeds_at: &SpeedsAt<'_>,
        goal: &[f64; N_JOINTS],
    ) -> Result<State> {
        self.follow(duration_s, targets_at, Some(speeds_at), goal)
    }

    /// [`MoveRunner::run_for`], then take `goal` as the targets in force; the state at the end.
    fn follow(
        &mut self,
        duration_s: f64,
        targets_at: impl Fn(f64, &mut [f64]),
        speeds_at: Option<&SpeedsAt<'_>>,
        goal: &[f64; N_JOINTS],
    ) -> Result<State> {
        self.run_for(duration_s, targets_at, speeds_at)?;
        self.targets = *goal;
        Ok(self.sim.state().clone())
    }

    /// Step for `duration_s`, asking `targets_at(t, out)` for the joint targets at time `t`
    /// since the start, and the belt speeds `speeds_at(t)` (default: `track_speeds`);
    /// records margins, body contacts and the trace.
    fn run_for(
        &mut self,
        duration_s: f64,
        targets_at: impl Fn(f64, &mut [f64]),
        speeds_at: Option<&SpeedsAt<'_>>,
    ) -> Result<()> {
        let dt = self.sim.sim_config().control_period_s();
        let n = (duration_s / dt).ceil() as usize;
        let mut q = self.targets;
        for k in 1..=n {
            targets_at(k as f64 * dt, &mut q);
            let cmd = speeds_at.map_or(self.track_speeds, |f| f(k as f64 * dt, self.sim.state()));
            let speeds: [f64; 4] =
                std::array::from_fn(|i| cmd[i] - self.belt_hold_gain * self.belt_travel_m[i]);
            let s = match self.hook.as_mut() {
                Some(h) => {
                    self.clock.phase = self.phase;
                    self.clock.move_fraction = k as f64 / n as f64;
                    h.step(self.sim, &q, &speeds, &self.clock)?;
                    self.sim.state()
                }
                None => self.sim.step(&q, &speeds)?,
            };
            for (travel, (v, cmd)) in self
                .belt_travel_m
                .iter_mut()
                .zip(s.track_speed.iter().zip(&cmd))
            {
                *travel += (v - cmd) * dt;
            }
            if let Some(t) = &s.termination {
                return Err(blow_up(t));
            }
            self.min_margin_m = self.min_margin_m.min(s.stability_margin_m);
            self.body_contact_steps += usize::from(s.body_contact);
            if let Some(trace) = &mut self.trace {
                trace.push(TracePoint {
                    time_s: s.time_s,
                    step_j: s.energy.step_j,
                    step_mech_j: s.energy.step_mech_j,
                    x_m: s.body_pos[0],
                    z_m: s.body_pos[2],
                    margin_m: s.stability_margin_m,
                    phase: self.phase,
                });
            }
        }
        Ok(())
    }
}

fn blow_up(t: &Termination) -> Error {
    Error::gait("move", t.to_string())
}

/// Stability margin (m) over the contacts of every leg but `lifted`, from a state.
pub fn margin_without_leg(state: &State, lifted: usize) -> f64 {
    let mut by_leg: [Vec<[f64; 2]>; 4] = Default::default();
    for (p, &leg) in state.contact_points.iter().zip(&state.contact_legs) {
        by_leg[leg].push([p[0], p[1]]);
    }
    margin_without(&by_leg, lifted, [state.com[0], state.com[1]])
}
