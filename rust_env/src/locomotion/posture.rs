//! A posture without internal forces: joint targets offset so that the legs carry the
//! robot's weight without pushing against each other through the ground, and belts that
//! share the traction in proportion to their normal loads.
//!
//! A PD joint at rest applies `τ = kp (q* − q)`. Held at the posture `q` itself (`q* = q`),
//! the compliant legs splay under the weight and static friction holds the splay: the
//! tracks push on the ground with forces that hold nothing up. [`PostureController`]
//! commands `q* = q + o` instead, where the offset `o` makes each joint carry the torque of
//! a chosen force distribution:
//!
//! 1. **Wanted forces.** Among the contact forces that balance the weight, the ones of least
//!    armature heat whose tangential part stays within `planning_friction` of the normal
//!    ([`crate::robot::statics::least_heat`], a QP on `clarabel`); on ground where that is
//!    impossible (a slope, a track against an edge) the least tangential forces within the
//!    contacts' friction ([`Objective::LeastTangential`]). Each track rests on its two
//!    extreme measured contact points along the track. The distribution is solved again only
//!    when the contacts or the body's attitude change ([`PostureParams::replan_distance_m`]).
//! 2. **Correction from the measured forces.** Each control step, each loaded leg's joint
//!    torque error `Δτ = τ_wanted − τ_measured` is computed in the leg's own statics
//!    (`τ = −Jᵀ f`, with `J` the world Jacobian of the contact point: the wanted forces at
//!    their points, the measured force at the track's centre of pressure), and a fraction
//!    `force_gain` of it is added to the offset, `o += gain Δτ / kp`. An open-loop offset
//!    would bring the fight back as soon as the masses, gains or friction differ from the
//!    model; measured, the loop converges whatever they are, and needs no model of the
//!    links' own weight (it is in both τ's alike). A leg without load lets its offset decay.
//!
//! The force along each moving belt is not the joints' to set: [`share_belt_loads`] trims
//! the belt speeds so that every belt of a group driven at one speed carries the group's
//! traction in proportion to its normal load, and the joint loop leaves that component to
//! the belts (`along` in [`PostureController::targets`]).

use std::path::Path;

use nalgebra::{Isometry3, Matrix4x3, Quaternion, Translation3, UnitQuaternion, Vector3, Vector4};
use serde::{Deserialize, Serialize};

use crate::error::Result;
use crate::physics::sim::{State, N_JOINTS, N_TRACKS};
use crate::robot::config::RobotConfig;
use crate::robot::kinematics::LegKinematics;
use crate::robot::statics::{
    contact_map, heat_weight, least_heat, optimal_forces, Contact, ForceProblem, LegTorqueModel,
    Objective,
};
use crate::yaml::{in_range, parse_yaml, read_file};

/// Parameters of the posture and belt-sharing loops (the `posture:` section of a gait's
/// YAML file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PostureParams {
    /// Whether the joint targets are offset at all (off: `q* = q`, the legs fight).
    pub enabled: bool,
    /// Fraction of the joint-torque error added to the offsets per control step, (0, 1].
    pub force_gain: f64,
    /// Largest offset of one joint target (rad).
    pub max_offset_rad: f64,
    /// Tangential over normal force the wanted distribution may use on each contact.
    pub planning_friction: f64,
    /// Friction assumed for the fallback distribution (least tangential force) when the
    /// wanted one is infeasible.
    pub fallback_friction: f64,
    /// A track with less normal force than this carries nothing (N): its offsets decay.
    pub min_normal_n: f64,
    /// The distribution is solved again when a contact point moves by more than this in the
    /// body frame, or the body's attitude by this many radians per metre (m).
    pub replan_distance_m: f64,
    /// Belt speed trim per newton of load error (m/s per N).
    pub belt_share_gain_m_s_per_n: f64,
    /// Largest belt speed trim (m/s).
    pub max_belt_trim_m_s: f64,
}

impl Default for PostureParams {
    fn default() -> Self {
        PostureParams {
            enabled: true,
            force_gain: 0.3,
            max_offset_rad: 0.2,
            planning_friction: 0.02,
            fallback_friction: 0.5,
            min_normal_n: 2.0,
            replan_distance_m: 0.01,
            belt_share_gain_m_s_per_n: 0.002,
            max_belt_trim_m_s: 0.05,
        }
    }
}

impl PostureParams {
    /// Load and validate a YAML file holding exactly these fields.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let p: PostureParams = parse_yaml(&read_file(path)?, &path.display().to_string())?;
        p.validate(&path.display().to_string())?;
        Ok(p)
    }

    /// Check every field's range; errors name the field.
    pub fn validate(&self, source_name: &str) -> Result<()> {
        let p = self;
        // (field, value, exclusive lower bound, inclusive upper bound)
        for (field, v, lo, hi) in [
            ("posture.force_gain", p.force_gain, 0.0, 1.0),
            ("posture.max_offset_rad", p.max_offset_rad, -1e-12, 1.0),
            ("posture.planning_friction", p.planning_friction, 0.0, 2.0),
            ("posture.fallback_friction", p.fallback_friction, 0.0, 2.0),
            ("posture.min_normal_n", p.min_normal_n, 0.0, 1e3),
            ("posture.replan_distance_m", p.replan_distance_m, 0.0, 1.0),
            (
                "posture.belt_share_gain_m_s_per_n",
                p.belt_share_gain_m_s_per_n,
                -1e-12,
                0.1,
            ),
            (
                "posture.max_belt_trim_m_s",
                p.max_belt_trim_m_s,
                -1e-12,
                1.0,
            ),
        ] {
            in_range(source_name, field, v, lo, hi)?;
        }
        Ok(())
    }
}

/// The body's pose in a state.
pub fn body_iso(s: &State) -> Isometry3<f64> {
    let [w, x, y, z] = s.body_quat;
    let rot = UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z));
    let [px, py, pz] = s.body_pos;
    Isometry3::from_parts(Translation3::new(px, py, pz), rot)
}

/// The four joint angles of leg `leg` (leg-major order).
pub(crate) fn leg_q(q: &[f64; N_JOINTS], leg: usize) -> [f64; 4] {
    std::array::from_fn(|j| q[leg * 4 + j])
}

/// The wanted distribution, kept while the stance does not change.
#[derive(Clone, Debug)]
struct Wanted {
    /// Per contact: leg, point in the body frame, wanted force (world).
    contacts: Vec<(usize, Vector3<f64>, Vector3<f64>)>,
    /// Which legs carried load when it was solved.
    loaded: [bool; N_TRACKS],
    /// The body's rotation then.
    rotation: UnitQuaternion<f64>,
}

/// What the last [`PostureController::targets`] did, for reports and tests.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PostureStatus {
    /// Distributions solved so far.
    pub solves: usize,
    /// The objective of the distribution in force (`None`: no distribution, every contact
    /// unloaded or no balance found).
    pub objective: Option<Objective>,
    /// The last failure of the distribution, if the last solve failed.
    pub failure: Option<String>,
    /// Largest joint-torque error of a loaded leg in the last step (N·m).
    pub max_torque_error_nm: f64,
}

/// Offsets joint targets so that the contact forces follow the least-heat distribution
/// without internal tangential forces (see the module documentation).
#[derive(Clone, Debug)]
pub struct PostureController {
    params: PostureParams,
    legs: [LegKinematics; 4],
    kp: [f64; N_JOINTS],
    heat_w: [Vector4<f64>; 4],
    offset: [f64; N_JOINTS],
    wanted: Option<Wanted>,
    status: PostureStatus,
}

impl PostureController {
    /// A controller for a robot (its joint gains and motors; a domain-randomised robot's own
    /// config, so that the offsets match its gains).
    pub fn new(robot: &RobotConfig, params: PostureParams) -> Result<Self> {
        params.validate("PostureParams")?;
        let names = robot.joint_names();
        let kp = std::array::from_fn(|k| robot.joints[&names[k]].kp);
        let heat_w = std::array::from_fn(|leg| {
            Vector4::from_fn(|j, _| {
                let joint = &robot.joints[&names[leg * 4 + j]];
                heat_weight(robot.motor(&joint.motor))
            })
        });
        Ok(PostureController {
            params,
            legs: std::array::from_fn(LegKinematics::cricket),
            kp,
            heat_w,
            offset: [0.0; N_JOINTS],
            wanted: None,
            status: PostureStatus::default(),
        })
    }

    /// The parameters.
    pub fn params(&self) -> &PostureParams {
        &self.params
    }

    /// The joint-target offsets in force (rad).
    pub fn offsets(&self) -> &[f64; N_JOINTS] {
        &self.offset
    }

    /// What the last step did.
    pub fn status(&self) -> &PostureStatus {
        &self.status
    }

    /// Joint targets for the desired posture `q_d` given the state after the last control
    /// step: `q_d` plus the offsets, updated from the measured contact forces. Only the legs
    /// marked `active` are corrected (the others' offsets decay: a leg in motion or resting
    /// against an edge). `ignore[leg]` holds unit directions (world) whose force components
    /// the loop leaves alone: the track's lateral axis (a force along the pitch axes loads no
    /// pitch joint, and the track's yaw moment takes what the yaw joint does, so the joints
    /// cannot set it) and, on a driven belt, the belt's direction ([`share_belt_loads`]).
    pub fn targets(
        &mut self,
        q_d: &[f64; N_JOINTS],
        s: &State,
        active: &[bool; N_TRACKS],
        ignore: &[[Option<Vector3<f64>>; 2]; N_TRACKS],
    ) -> [f64; N_JOINTS] {
        if !self.params.enabled {
            return *q_d;
        }
        let iso = body_iso(s);
        let loaded: [bool; N_TRACKS] =
            std::array::from_fn(|leg| s.track_normal_n[leg] > self.params.min_normal_n);
        let points = self.reduced_contacts(s, &iso, &loaded);
        if self.needs_solve(&points, &loaded, &iso) {
            self.solve(s, &iso, &points, &loaded);
        }
        let gain = self.params.force_gain;
        let lim = self.params.max_offset_rad;
        let mut max_err: f64 = 0.0;
        for leg in 0..N_TRACKS {
            let dofs = leg * 4..leg * 4 + 4;
            let wanted = self.wanted.as_ref().filter(|w| w.loaded[leg]);
            let (true, true, Some(w)) = (active[leg], loaded[leg], wanted) else {
                for k in dofs {
                    self.offset[k] *= 1.0 - gain;
                }
                continue;
            };
            let strip = |mut f: Vector3<f64>| {
                for d in ignore[leg].iter().flatten() {
                    f -= d * f.dot(d);
                }
                f
            };
            let mut tau_want = Vector4::zeros();
            for (l, p_body, f) in &w.contacts {
                if *l == leg {
                    tau_want += self.torque_map(&iso, &s.q, leg, p_body) * strip(*f);
                }
            }
            let cop = iso
                .inverse_transform_point(&Vector3::from(s.track_cop_m[leg]).into())
                .coords;
            let f_meas = strip(Vector3::from(s.track_force_n[leg]));
            let tau_meas = self.torque_map(&iso, &s.q, leg, &cop) * f_meas;
            let err = tau_want - tau_meas;
            max_err = max_err.max(err.amax());
            for (j, k) in dofs.enumerate() {
                self.offset[k] = (self.offset[k] + gain * err[j] / self.kp[k]).clamp(-lim, lim);
            }
        }
        self.status.max_torque_error_nm = max_err;
        std::array::from_fn(|k| q_d[k] + self.offset[k])
    }

    /// The map from a force (world) at `p_body` (a point on leg `leg`'s track, body frame) to
    /// the leg's joint torques, `−Jᵀ` with `J` the point's Jacobian rotated into the world.
    fn torque_map(
        &self,
        iso: &Isometry3<f64>,
        q: &[f64; N_JOINTS],
        leg: usize,
        p_body: &Vector3<f64>,
    ) -> Matrix4x3<f64> {
        let j_body = self.legs[leg].point_jacobian(&leg_q(q, leg), p_body);
        contact_map(&(iso.rotation.to_rotation_matrix().matrix() * j_body))
    }

    /// Each loaded track's two extreme contact points along the track (world), or one when
    /// they coincide.
    fn reduced_contacts(
        &self,
        s: &State,
        iso: &Isometry3<f64>,
        loaded: &[bool; N_TRACKS],
    ) -> Vec<(usize, Vector3<f64>)> {
        let mut out = Vec::with_capacity(8);
        for leg in (0..N_TRACKS).filter(|&l| loaded[l]) {
            let k = &self.legs[leg];
            let f = k.frames(&leg_q(&s.q, leg));
            let dir = iso.rotation * (f[4].rotation * Vector3::x());
            let mut lo: Option<(f64, Vector3<f64>)> = None;
            let mut hi: Option<(f64, Vector3<f64>)> = None;
            for (p, _) in s
                .contact_points
                .iter()
                .zip(&s.contact_legs)
                .filter(|(_, &l)| l == leg)
            {
                let p = Vector3::from(*p);
                let t = p.dot(&dir);
                if lo.is_none_or(|(a, _)| t < a) {
                    lo = Some((t, p));
                }
                if hi.is_none_or(|(a, _)| t > a) {
                    hi = Some((t, p));
                }
            }
            match (lo, hi) {
                (Some((a, pa)), Some((b, pb))) if b - a > 0.01 => {
                    out.push((leg, pa));
                    out.push((leg, pb));
                }
                (Some((_, pa)), Some((_, pb))) => out.push((leg, (pa + pb) / 2.0)),
                _ => out.push((leg, Vector3::from(s.track_cop_m[leg]))),
            }
        }
        out
    }

    fn needs_solve(
        &self,
        points: &[(usize, Vector3<f64>)],
        loaded: &[bool; N_TRACKS],
        iso: &Isometry3<f64>,
    ) -> bool {
        let Some(w) = &self.wanted else {
            return true;
        };
        if w.loaded != *loaded || w.contacts.len() != points.len() {
            return true;
        }
        let tol = self.params.replan_distance_m;
        if w.rotation.angle_to(&iso.rotation) > tol {
            return true;
        }
        w.contacts.iter().zip(points).any(|((l, pb, _), (leg, p))| {
            l != leg || (iso.inverse_transform_point(&(*p).into()).coords - pb).norm() > tol
        })
    }

    fn solve(
        &mut self,
        s: &State,
        iso: &Isometry3<f64>,
        points: &[(usize, Vector3<f64>)],
        loaded: &[bool; N_TRACKS],
    ) {
        self.status.solves += 1;
        let weight: f64 = (0..N_TRACKS)
            .filter(|&l| loaded[l])
            .map(|l| Vector3::from(s.track_force_n[l]).norm())
            .sum();
        let up = -(iso.rotation * Vector3::from(s.gravity_body));
        let g = 9.81;
        if points.is_empty() || weight <= 0.0 {
            self.wanted = None;
            self.status.objective = None;
            return;
        }
        let problem = |friction: f64| -> ForceProblem {
            let contacts: Vec<Contact> = points
                .iter()
                .map(|(leg, p)| Contact::new(*p, up, friction, *leg))
                .collect();
            let mut fp = ForceProblem::new(contacts, weight / g, Vector3::from(s.com));
            fp.gravity = -up * g;
            let q = &s.q;
            fp.legs = std::array::from_fn(|leg| {
                let maps: Vec<_> = points
                    .iter()
                    .filter(|(l, _)| *l == leg)
                    .map(|(_, p)| {
                        let pb = iso.inverse_transform_point(&(*p).into()).coords;
                        self.torque_map(iso, q, leg, &pb)
                    })
                    .collect();
                (!maps.is_empty()).then(|| LegTorqueModel {
                    contact_maps: maps,
                    gravity_torque: Vector4::from_fn(|j, _| s.gravity_torque_nm[leg * 4 + j]),
                    heat_weight: self.heat_w[leg],
                })
            });
            fp
        };
        let answer = least_heat(&problem(self.params.planning_friction))
            .map(|s| (s, Objective::LeastHeat))
            .or_else(|_| {
                optimal_forces(
                    &problem(self.params.fallback_friction),
                    Objective::LeastTangential,
                )
                .map(|s| (s, Objective::LeastTangential))
            });
        match answer {
            Ok((sol, objective)) => {
                let contacts = points
                    .iter()
                    .zip(&sol.forces.per_contact)
                    .map(|((leg, p), f)| {
                        (*leg, iso.inverse_transform_point(&(*p).into()).coords, *f)
                    })
                    .collect();
                self.wanted = Some(Wanted {
                    contacts,
                    loaded: *loaded,
                    rotation: iso.rotation,
                });
                self.status.objective = Some(objective);
                self.status.failure = None;
            }
            Err(e) => {
                // Keep the offsets as they are: no balance is known to aim for.
                self.wanted = None;
                self.status.objective = None;
                self.status.failure = Some(e.to_string());
            }
        }
    }
}

/// Belt speed commands that share the traction: the tracks commanded one speed (a group,
/// within 1 mm/s) each get the group's speed plus a trim `gain (L_i* − L_i)`, where `L_i` is
/// its measured belt load and `L_i* = N_i / Σ N · Σ L` its share of the group's traction in
/// proportion to its normal load `N_i`. The trims of a group sum to zero (the group's speed
/// is unchanged) and are clamped to `max_trim`. A group of one track, or one without load,
/// is left as commanded. Differential commands (turning) form separate groups.
pub fn share_belt_loads(
    commands: &[f64; N_TRACKS],
    s: &State,
    gain: f64,
    max_trim: f64,
) -> [f64; N_TRACKS] {
    let mut out = *commands;
    let mut done = [false; N_TRACKS];
    for i in 0..N_TRACKS {
        if done[i] {
            continue;
        }
        let group: Vec<usize> = (i..N_TRACKS)
            .filter(|&j| !done[j] && (commands[j] - commands[i]).abs() < 1e-3)
            .collect();
        for &j in &group {
            done[j] = true;
        }
        let normal: f64 = group.iter().map(|&j| s.track_normal_n[j].max(0.0)).sum();
        if group.len() < 2 || normal <= 1e-6 {
            continue;
        }
        let load: f64 = group.iter().map(|&j| s.track_load_n[j]).sum();
        let trims: Vec<f64> = group
            .iter()
            .map(|&j| {
                let share = load * s.track_normal_n[j].max(0.0) / normal;
                (gain * (share - s.track_load_n[j])).clamp(-max_trim, max_trim)
            })
            .collect();
        let mean = trims.iter().sum::<f64>() / trims.len() as f64;
        for (&j, t) in group.iter().zip(trims) {
            out[j] = commands[j] + t - mean;
        }
    }
    out
}
