//! Track belts.
//!
//! Each track is the capsule collider of a leg's last link. Its belt runs round the capsule in
//! the plane normal to the pulley axis (the link's z axis, parallel to the leg's pitch joints).
//! rapier's contact-modification hook sets each contact's `tangent_velocity` to the belt's
//! surface velocity there, so friction carries the robot like a conveyor belt: on flat ground
//! the bottom run moves backward and the robot forward; on a riser the front curve moves down
//! and the track climbs.
//!
//! The belt is driven by a DC motor through a pulley of radius r. Its speed v is a state with
//! a reflected mass m_b: m_b·dv/dt = τ/r − F_load − F_rr, where F_load is what the contacts
//! take from the belt (minus the friction force on the belt along its motion, summed over the
//! contacts, read back from the solver's impulses) and F_rr the belt's internal rolling
//! resistance. The motor torque τ is a speed controller with load feed-forward, clamped by the
//! motor's torque-speed line, so a blocked belt stalls and a saturated one slips, and both cost
//! energy in the meter (τ and ω = v/r).

use rapier3d::geometry::ContactPair;
use rapier3d::math::{Pose, Real, Vector};
use rapier3d::pipeline::{ContactModificationContext, PhysicsHooks};
use rapier3d::prelude::{ColliderHandle, ColliderSet};
use rapier3d::utils::OrthonormalBasis;

use crate::robot::config::{MotorModel, TrackConfig};

/// Per-track data the contact hook needs (copied in before each physics step).
#[derive(Clone, Copy, Debug)]
pub struct BeltState {
    /// The track's collider.
    pub collider: ColliderHandle,
    /// Pulley axis in the collider's frame (unit).
    pub axis_local: Vector,
    /// Current belt speed (m/s, positive drives the robot forward).
    pub speed: Real,
}

/// The contact-modification hook: sets the belt's surface velocity on every track contact.
pub struct TrackHooks {
    /// The four belts.
    pub belts: [BeltState; 4],
    /// The body's left axis in world coordinates: fixes the belt's sense on every leg.
    pub body_left: Vector,
}

impl TrackHooks {
    /// Which belt, if any, owns a collider.
    fn belt_of(&self, c: ColliderHandle) -> Option<usize> {
        self.belts.iter().position(|b| b.collider == c)
    }
}

/// Direction in which the belt surface moves at a contact whose outward normal (from the track
/// into the other body) is `n_out`, for positive belt speed; zero on the belt's flanks.
pub fn belt_direction(
    track_pose: &Pose,
    axis_local: Vector,
    body_left: Vector,
    n_out: Vector,
) -> Vector {
    let mut axis = track_pose.rotation * axis_local;
    // Mirrored legs have opposite pulley axes: orient every axis to the body's left so a
    // positive speed drives every track forward.
    if axis.dot(body_left) < 0.0 {
        axis = -axis;
    }
    let t = axis.cross(n_out);
    let len = t.length();
    if len < 1e-3 {
        Vector::ZERO
    } else {
        t / len
    }
}

impl PhysicsHooks for TrackHooks {
    fn modify_solver_contacts(&self, context: &mut ContactModificationContext) {
        let (track, first) = match (
            self.belt_of(context.collider1),
            self.belt_of(context.collider2),
        ) {
            (Some(i), _) => (i, true),
            (None, Some(i)) => (i, false),
            (None, None) => return,
        };
        let belt = self.belts[track];
        let Some(pose) = context.colliders.get(belt.collider).map(|c| *c.position()) else {
            return;
        };
        let Some(rigid) = context.rigid_mut() else {
            return;
        };
        // The manifold normal points from collider 1 to collider 2.
        let n_out = if first { *rigid.normal } else { -*rigid.normal };
        let u = belt_direction(&pose, belt.axis_local, self.body_left, n_out) * belt.speed;
        // rapier drives (v1 − v2)·t towards −tangent_velocity·t: the track's rigid velocity at
        // the contact must be minus the belt's surface velocity for the belt not to slide.
        let tv = if first { u } else { -u };
        for c in rigid.solver_contacts.iter_mut() {
            c.tangent_velocity = tv;
        }
    }
}

/// What the contacts of one track did during the last physics step.
#[derive(Clone, Copy, Debug, Default)]
pub struct TrackContactForces {
    /// Force the belt must supply along its motion (N): minus the friction on the belt along
    /// the belt direction, summed over contacts.
    pub load_n: f64,
    /// Total normal force on the track (N).
    pub normal_n: f64,
    /// Number of contact points that carried load.
    pub points: usize,
    /// Total friction force on the track (world, N).
    pub friction_n: [f64; 3],
    /// Total normal force on the track (world vector, N).
    pub normal_vec_n: [f64; 3],
    /// Σ p |f_n| over the contact points (world, N·m): divided by `normal_n`, the centre of
    /// pressure.
    pub pressure_moment: [f64; 3],
}

/// Impulses of one contact point on collider 1 of its manifold, in world coordinates:
/// (normal impulse vector, friction impulse vector).
///
/// rapier solves friction along a tangent basis built from −normal by `orthonormal_vector`
/// (`compute_tangent_contact_directions`); impulses are those applied to collider 1's body.
pub fn point_impulses_on_first(
    normal: Vector,
    impulse: Real,
    tangent_impulse: [Real; 2],
) -> (Vector, Vector) {
    let force_dir1 = -normal;
    let t1 = force_dir1.orthonormal_vector();
    let t2 = force_dir1.cross(t1);
    (
        force_dir1 * impulse,
        t1 * tangent_impulse[0] + t2 * tangent_impulse[1],
    )
}

/// Sum the load and normal force a track's contact pair applied during a step of `dt`.
pub fn accumulate_track_pair(
    pair: &ContactPair,
    track: ColliderHandle,
    colliders: &ColliderSet,
    axis_local: Vector,
    body_left: Vector,
    dt: f64,
    out: &mut TrackContactForces,
) {
    let Some(rigid) = pair.rigid() else { return };
    let first = pair.collider1 == track;
    let Some(track_col) = colliders.get(track) else {
        return;
    };
    let track_pose = *track_col.position();
    let Some(first_pose) = colliders.get(pair.collider1).map(|c| *c.position()) else {
        return;
    };
    for m in rigid.solver_manifolds() {
        let normal = m.data.normal;
        let n_out = if first { normal } else { -normal };
        let dir = belt_direction(&track_pose, axis_local, body_left, n_out);
        for p in &m.points {
            if p.data.impulse <= 0.0 {
                continue;
            }
            let ti = [p.data.tangent_impulse[0], p.data.tangent_impulse[1]];
            let (jn, jt) = point_impulses_on_first(normal, p.data.impulse, ti);
            let (jn, jt) = if first { (jn, jt) } else { (-jn, -jt) };
            out.load_n -= (jt.dot(dir) as f64) / dt;
            let fn_ = (jn.length() as f64) / dt;
            out.normal_n += fn_;
            out.points += 1;
            for (a, c) in out.friction_n.iter_mut().zip([jt.x, jt.y, jt.z]) {
                *a += c as f64 / dt;
            }
            for (a, c) in out.normal_vec_n.iter_mut().zip([jn.x, jn.y, jn.z]) {
                *a += c as f64 / dt;
            }
            let w = first_pose.transform_point(p.local_p1);
            for (a, c) in out.pressure_moment.iter_mut().zip([w.x, w.y, w.z]) {
                *a += c as f64 * fn_;
            }
        }
    }
}

/// The belt drive of one track: speed state, controller and motor.
#[derive(Clone, Debug)]
pub struct BeltDrive {
    /// The track's configuration.
    pub cfg: TrackConfig,
    /// Its motor.
    pub motor: MotorModel,
    /// Belt speed (m/s).
    pub speed: f64,
    /// Commanded belt speed (m/s).
    pub command: f64,
    /// Motor torque applied during the last step (N·m).
    pub torque: f64,
}

impl BeltDrive {
    /// A drive at rest.
    pub fn new(cfg: TrackConfig, motor: MotorModel) -> Self {
        BeltDrive {
            cfg,
            motor,
            speed: 0.0,
            command: 0.0,
            torque: 0.0,
        }
    }

    /// Pulley angular speed ω = v/r (rad/s).
    pub fn omega(&self) -> f64 {
        self.speed / self.cfg.pulley_radius_m
    }

    /// Internal resistance of the belt (N, opposing motion): rolling resistance under the
    /// normal load plus viscous drag. The rolling part is smoothed near zero speed so a
    /// stopped belt holds without chattering.
    pub fn resistance(&self, normal_n: f64) -> f64 {
        self.cfg.rolling_resistance * normal_n * (self.speed / 0.01).tanh()
            + self.cfg.viscous_n_s_per_m * self.speed
    }

    /// Advance the belt by `dt` against the load of the last step; sets and returns the motor
    /// torque (the τ used for energy).
    pub fn advance(&mut self, dt: f64, load: &TrackContactForces) -> f64 {
        let r = self.cfg.pulley_radius_m;
        let resist = self.resistance(load.normal_n);
        let force_cmd =
            self.cfg.speed_kp_n_s_per_m * (self.command - self.speed) + load.load_n + resist;
        let omega = self.omega();
        let tau = self.motor.clamp_torque(force_cmd * r, omega);
        self.torque = tau;
        self.speed += dt / self.cfg.belt_mass_kg * (tau / r - load.load_n - resist);
        tau
    }
}
