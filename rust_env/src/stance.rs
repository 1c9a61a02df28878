//! Cartesian stance control: the building block of the scripted gait (Section III).
//!
//! The gait is planned as body moves and leg moves in Cartesian space; this module turns them
//! into joint targets. A [`Stance`] holds each leg's track-tip position and track pitch in the
//! body frame; moving the body by a displacement while the tracks stay planted is the same as
//! moving every planted tip by minus that displacement in the body frame. Inverse kinematics
//! ([`crate::kinematics::LegKinematics::ik`]) gives the joint angles, and quintic trajectories
//! under a joint acceleration limit ([`crate::trajectory`]) carry the robot from one stance to
//! the next, as the paper did (joint accelerations held constant).

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::kinematics::LegKinematics;
use crate::sim::{Simulation, State, Termination, N_JOINTS};
use crate::stability::margin_without;
use crate::trajectory::{JointLimits, JointPoint, JointTrajectory};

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

fn leg_q(q: &[f64; N_JOINTS], leg: usize) -> [f64; 4] {
    [q[leg * 4], q[leg * 4 + 1], q[leg * 4 + 2], q[leg * 4 + 3]]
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

/// Carries out stance-to-stance moves on a simulation.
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
        }
    }

    /// The stance of the targets in force.
    pub fn stance(&self) -> Stance {
        self.legs.stance(&self.targets)
    }

    /// Move to `stance` along quintic joint trajectories under the acceleration limit, then
    /// hold for `settle_s`. Returns the state at the end; a physics blow-up is an error.
    pub fn move_to(&mut self, stance: &Stance, settle_s: f64) -> Result<State> {
        let goal = self.legs.joint_targets(stance, &self.targets)?;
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
        let dt = self.sim.sim_config().control_period_s();
        let n = ((traj.duration_s() + settle_s) / dt).ceil() as usize;
        let mut q = self.targets;
        for k in 1..=n {
            traj.positions_at(k as f64 * dt, &mut q);
            let s = self.sim.step(&q, &self.track_speeds)?;
            if let Some(t) = &s.termination {
                return Err(blow_up(t));
            }
            self.min_margin_m = self.min_margin_m.min(s.stability_margin_m);
        }
        self.targets = goal;
        Ok(self.sim.state().clone())
    }
}

fn blow_up(t: &Termination) -> Error {
    Error::invalid("move", t.to_string())
}

/// Stability margin (m) over the contacts of every leg but `lifted`, from a state.
pub fn margin_without_leg(state: &State, lifted: usize) -> f64 {
    let mut by_leg: [Vec<[f64; 2]>; 4] = Default::default();
    for (p, &leg) in state.contact_points.iter().zip(&state.contact_legs) {
        by_leg[leg].push([p[0], p[1]]);
    }
    margin_without(&by_leg, lifted, [state.com[0], state.com[1]])
}
