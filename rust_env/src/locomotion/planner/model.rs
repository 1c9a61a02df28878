//! The planner's model of the robot and the terrain: where a track can rest
//! ([`Placement`]), the joint angles of a stance by inverse kinematics, the centre of mass,
//! terrain and self clearance, the static stability margin and the least-heat contact forces.
//! Pure functions of the configs and the terrain's boxes: no physics step.

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3, Vector4};

use crate::error::{Error, Result};
use crate::locomotion::posture::leg_q;
use crate::physics::config::SimConfig;
use crate::physics::sim::{UrdfModel, N_JOINTS};
use crate::physics::terrain::{Terrain, TerrainBox};
use crate::robot::config::{MotorModel, RobotConfig};
use crate::robot::kinematics::{LegKinematics, LEG_NAMES};
use crate::robot::stability::SupportPolygon;
use crate::robot::statics::{
    contact_map, heat_weight, least_heat, Contact, ForceProblem, LegTorqueModel, Pyramid,
};

/// Half the body box (m): `configs/robot/cricket.urdf`'s body link.
pub const BODY_HALF: [f64; 3] = [0.185, 0.1425, 0.075];
/// Radius of the upper links' capsules (m): `configs/robot/cricket.urdf`.
pub const LINK_RADIUS_M: f64 = 0.025;
/// Smallest knee bend the planner accepts (rad): away from the stretched-leg singularity,
/// where the joints cannot hold the body.
pub const MIN_KNEE_RAD: f64 = 0.12;
/// Largest |θ1| (the yaw of a leg's plane, rad) the planner uses: the tracks stay on lines
/// along the climb.
pub const MAX_YAW_RAD: f64 = 0.6;
/// How far a wrist may pass inboard of its shoulder along x (m): beyond, the leg has flipped
/// onto the branch that sweeps through the ground. A front leg folded to lift its track onto
/// a 2 h_t step puts its wrist 0.15-0.18 m behind its shoulder.
pub const WRIST_INBOARD_M: f64 = 0.25;
/// Two heights within this are one level (m).
pub const LEVEL_TOL_M: f64 = 0.005;

/// A body pose: position of the body centre (world, m) and pitch (rad, nose up positive);
/// the body is kept level sideways and square to the climb (+x).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BodyPose {
    /// World x (m).
    pub x: f64,
    /// World y (m).
    pub y: f64,
    /// World z (m).
    pub z: f64,
    /// Pitch, nose up (rad).
    pub pitch: f64,
}

impl BodyPose {
    /// The body's isometry (world from body).
    pub fn iso(&self) -> Isometry3<f64> {
        Isometry3::from_parts(
            Translation3::new(self.x, self.y, self.z),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), -self.pitch),
        )
    }
}

/// Where one track rests: the world positions of its two axis ends (the wrist end, on joint
/// 4, and the tip, D-H frame 4), the level it rests on, and its contact points with that
/// level (the two ends of the supported stretch of a level track; the lower end of a tilted
/// one, which rests on its rounded end).
#[derive(Clone, Debug, PartialEq)]
pub struct Placement {
    /// The tip, world (m).
    pub tip: Vector3<f64>,
    /// The wrist end, world (m).
    pub wrist: Vector3<f64>,
    /// Height of the level it rests on (m).
    pub level: f64,
    /// Contact points on the level, world (m).
    pub contacts: Vec<Vector3<f64>>,
    /// Tip-down tilt in the world (rad; 0 = level, positive = tip lower than wrist).
    pub tilt: f64,
}

/// How far the parts of the robot keep from the terrain (m), for
/// [`PlanModel::collision`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Clearances {
    /// How far a planted track is aimed into its surface.
    pub press: f64,
    /// The body's underside.
    pub body: f64,
    /// The upper links.
    pub link: f64,
    /// A track in the air.
    pub air: f64,
}

/// What collides ([`PlanModel::collision`]); its `Display` names the part.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Collision {
    /// The body with the terrain.
    Body,
    /// Link 2 or 3 of a leg with the terrain.
    Link {
        /// 2 or 3.
        link: usize,
        /// The leg.
        leg: usize,
    },
    /// A leg's track with the terrain.
    Track(usize),
    /// A front and a rear track with each other.
    Tracks(usize, usize),
}

impl std::fmt::Display for Collision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match *self {
            Collision::Body => write!(f, "body"),
            Collision::Link { link, leg } => write!(f, "link {link} {}", LEG_NAMES[leg]),
            Collision::Track(leg) => write!(f, "track {}", LEG_NAMES[leg]),
            Collision::Tracks(a, b) => write!(f, "tracks {}-{}", LEG_NAMES[a], LEG_NAMES[b]),
        }
    }
}

/// The robot as the planner sees it.
#[derive(Clone, Debug)]
pub struct PlanModel {
    /// The legs' kinematics (fl, fr, rl, rr).
    pub legs: [LegKinematics; 4],
    /// Body mass (kg) and its centre (body frame).
    pub body_mass: f64,
    body_com: Vector3<f64>,
    /// Per leg, per link (1..4): mass (kg) and centre in the link frame.
    link_mass: [[f64; 4]; 4],
    link_com: [[Vector3<f64>; 4]; 4],
    /// Total mass (kg).
    pub mass: f64,
    /// Per leg, the heat weight R_a/K_t² of each joint.
    heat_w: [Vector4<f64>; 4],
    /// Per joint (leg-major), its motor.
    motors: Vec<MotorModel>,
    /// Track radius (h_t / 2) and length (a4), m.
    pub track_r: f64,
    /// Track length (m).
    pub track_len: f64,
    /// Track friction (the terrain's is used per box; this is the track's own).
    pub friction: f64,
    /// Gravity (m/s², positive).
    pub g: f64,
    /// IK seeds: the climbing posture mirrored onto each leg.
    pub seeds: [[f64; 4]; 4],
}

/// Distance from `p` to an axis-aligned box (0 inside).
fn box_distance(b: &TerrainBox, p: &Vector3<f64>) -> f64 {
    let d = |lo: f64, hi: f64, v: f64| (lo - v).max(0.0).max(v - hi);
    let dx = d(b.min[0], b.max[0], p.x);
    let dy = d(b.min[1], b.max[1], p.y);
    let dz = d(b.min[2], b.max[2], p.z);
    (dx * dx + dy * dy + dz * dz).sqrt()
}

/// Distance from `p` to the terrain (the floor z = 0 and the boxes; negative below the
/// floor, 0 inside a box).
pub fn terrain_distance(terrain: &Terrain, p: &Vector3<f64>) -> f64 {
    terrain
        .boxes
        .iter()
        .fold(p.z, |m, b| m.min(box_distance(b, p)))
}

/// Whether a capsule from `a` to `b` of radius `radius` clears the terrain, sampled every
/// `step` m along its axis.
pub fn segment_clear(
    terrain: &Terrain,
    a: &Vector3<f64>,
    b: &Vector3<f64>,
    radius: f64,
    step: f64,
) -> bool {
    let n = ((b - a).norm() / step).ceil().max(1.0) as usize;
    (0..=n).all(|i| {
        let p = a + (b - a) * (i as f64 / n as f64);
        terrain_distance(terrain, &p) >= radius
    })
}

/// Closest distance between segments `p0-p1` and `q0-q1` (sampled: the planner's legs are a
/// few decimetres long; 12 samples each way are within 2 cm).
fn segment_gap(p0: &Vector3<f64>, p1: &Vector3<f64>, q0: &Vector3<f64>, q1: &Vector3<f64>) -> f64 {
    let mut best = f64::INFINITY;
    for i in 0..=12 {
        let p = p0 + (p1 - p0) * (i as f64 / 12.0);
        // Closest point of segment q to p, exactly.
        let d = q1 - q0;
        let t = if d.norm_squared() > 0.0 {
            ((p - q0).dot(&d) / d.norm_squared()).clamp(0.0, 1.0)
        } else {
            0.0
        };
        best = best.min((p - (q0 + d * t)).norm());
    }
    best
}

impl PlanModel {
    /// The model of a robot (its config, its simulation's mass scale, its URDF).
    pub fn new(
        robot: &RobotConfig,
        sim: &SimConfig,
        urdf: &UrdfModel,
        climb_posture_fl: &[f64; 4],
    ) -> Result<Self> {
        let inertials = urdf.link_inertials();
        let find = |name: &str| -> Result<(f64, Vector3<f64>)> {
            inertials
                .iter()
                .find(|(n, _, _)| n == name)
                .map(|(_, m, c)| (m * sim.mass_scale, Vector3::from(*c)))
                .ok_or_else(|| {
                    Error::invalid("urdf", format!("the planner needs a link named {name}"))
                })
        };
        let (body_mass, body_com) = find(&robot.body_link)?;
        let mut link_mass = [[0.0; 4]; 4];
        let mut link_com = [[Vector3::zeros(); 4]; 4];
        for (leg, name) in LEG_NAMES.iter().enumerate() {
            for j in 0..4 {
                let (m, c) = find(&format!("{name}_link{}", j + 1))?;
                link_mass[leg][j] = m;
                link_com[leg][j] = c;
            }
        }
        let mass = body_mass + link_mass.iter().flatten().sum::<f64>();
        let names = robot.joint_names();
        let motors: Vec<MotorModel> = names
            .iter()
            .map(|n| robot.motor(&robot.joints[n].motor).clone())
            .collect();
        let heat_w =
            std::array::from_fn(|leg| Vector4::from_fn(|j, _| heat_weight(&motors[leg * 4 + j])));
        let legs: [LegKinematics; 4] = std::array::from_fn(LegKinematics::cricket);
        let seeds = std::array::from_fn(|leg| legs[leg].mirrored(climb_posture_fl));
        Ok(PlanModel {
            track_len: legs[0].dh[3].a,
            legs,
            body_mass,
            body_com,
            link_mass,
            link_com,
            mass,
            heat_w,
            motors,
            track_r: robot.h_t_m / 2.0,
            friction: robot.track_friction * sim.friction_scale,
            g: sim.gravity_m_s2,
            seeds,
        })
    }

    /// Whether `leg`, at joint angles `q` (every leg's), stands on the other knee branch than
    /// its IK seed's (the branch [`PlanModel::leg_ik`] solves on when `flipped`).
    pub fn knee_flipped(&self, leg: usize, q: &[f64; N_JOINTS]) -> bool {
        q[leg * 4 + 2] * self.seeds[leg][2] < 0.0
    }

    /// Mass of one leg's links (kg).
    pub fn leg_mass(&self, leg: usize) -> f64 {
        self.link_mass[leg].iter().sum()
    }

    /// Whether `leg` is a front leg (its track points forward, +x).
    pub fn is_front(leg: usize) -> bool {
        leg < 2
    }

    /// The placement of `leg`'s track with its tip at world `x`, lateral `y`, tilted `tilt`
    /// tip down, resting on the terrain; `None` when it cannot rest there (no level under the
    /// contact, the track would cut into the terrain, or a level track has less than
    /// `min_support` of its length on its level).
    #[allow(clippy::too_many_arguments)]
    pub fn place(
        &self,
        terrain: &Terrain,
        leg: usize,
        x: f64,
        y: f64,
        tilt: f64,
        press: f64,
        min_support: f64,
    ) -> Option<Placement> {
        let out = if Self::is_front(leg) { 1.0 } else { -1.0 };
        let (s, c) = tilt.sin_cos();
        // From the wrist to the tip: `out` along x, down by the tilt.
        let dir = Vector3::new(out * c, 0.0, -s);
        let r = self.track_r;
        let len = self.track_len;
        if tilt.abs() < 1e-9 {
            // Level: rests on the highest level under it, on a stretch of that level that
            // reaches one of its ends; the rest overhangs lower ground (a front track's wrist
            // or a rear track's tip past the edge it stepped over).
            let n = (len / 0.01).ceil() as usize;
            let xs: Vec<f64> = (0..=n)
                .map(|i| x - out * len * (i as f64 / n as f64))
                .collect();
            let heights: Vec<f64> = xs.iter().map(|&xi| terrain.height_at(xi, y)).collect();
            let level = heights.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
            let on: Vec<bool> = heights
                .iter()
                .map(|h| (h - level).abs() < LEVEL_TOL_M)
                .collect();
            // The supported run from the tip end, or else from the wrist end.
            let from_tip = on.iter().take_while(|&&b| b).count();
            let from_wrist = on.iter().rev().take_while(|&&b| b).count();
            let (first, last) = if from_tip > 0 {
                (0, from_tip - 1)
            } else if from_wrist > 0 {
                (n + 1 - from_wrist, n)
            } else {
                return None;
            };
            // The run must be all the track's support (no second patch of the level).
            if on.iter().filter(|&&b| b).count() != last + 1 - first {
                return None;
            }
            let supported = len * (last - first) as f64 / n as f64;
            if supported + 1e-9 < min_support.min(len) {
                return None;
            }
            let z = level + r - press;
            let tip = Vector3::new(x, y, z);
            let wrist = tip - dir * len;
            let (x, end) = (xs[first], xs[last]);
            let contacts = vec![Vector3::new(x, y, level), Vector3::new(end, y, level)];
            Some(Placement {
                tip,
                wrist,
                level,
                contacts,
                tilt: 0.0,
            })
        } else {
            // Tilted: rests on its lower end's rounded end.
            let level_at = |p: f64| terrain.height_at(p, y);
            let lower_is_tip = tilt > 0.0;
            let (tip, wrist, lower) = if lower_is_tip {
                let level = level_at(x);
                let tip = Vector3::new(x, y, level + r - press);
                (tip, tip - dir * len, tip)
            } else {
                // The wrist is the lower end: find its level from where it would be.
                let wx = x - dir.x * len;
                let level = level_at(wx);
                let wrist = Vector3::new(wx, y, level + r - press);
                (wrist + dir * len, wrist, wrist)
            };
            let level = level_at(lower.x);
            // The rest of the track clears the terrain (its radius, less the press and 3 mm).
            let upper = if lower_is_tip { wrist } else { tip };
            let from = lower + (upper - lower) * 0.15;
            if !segment_clear(terrain, &from, &upper, r - press - 0.003, 0.01) {
                return None;
            }
            Some(Placement {
                tip,
                wrist,
                level,
                contacts: vec![Vector3::new(lower.x, y, level)],
                tilt,
            })
        }
    }

    /// Joint angles putting `leg`'s track where `tip` and `wrist` say (world), for a body at
    /// `pose`, on the seed's knee branch or (`flipped`) the other one: `None` if out of
    /// reach, outside the joint limits, nearly straight at the knee, or yawed beyond
    /// [`MAX_YAW_RAD`].
    pub fn leg_ik(
        &self,
        leg: usize,
        pose: &BodyPose,
        tip: &Vector3<f64>,
        wrist: &Vector3<f64>,
        flipped: bool,
    ) -> Option<[f64; 4]> {
        let iso = pose.iso();
        let k = &self.legs[leg];
        let tip_b = iso.inverse_transform_point(&Point3::from(*tip)).coords;
        let dir_b = iso.inverse_transform_vector(&(tip - wrist));
        let d0 = k.base.rotation.inverse() * dir_b;
        let sign = if d0.x >= 0.0 { 1.0 } else { -1.0 };
        let phi = d0.z.atan2(sign * (d0.x * d0.x + d0.y * d0.y).sqrt());
        let s = &self.seeds[leg];
        let (seed, knee) = if flipped {
            ([s[0], s[1], -s[2], s[3]], -s[2].signum())
        } else {
            (*s, s[2].signum())
        };
        let q = k.solve_branch(&tip_b, phi, &seed, Some(knee)).ok()?;
        if q[2].abs() < MIN_KNEE_RAD || q[0].abs() > MAX_YAW_RAD {
            return None;
        }
        let wrist_b = k.frames(&q)[3].translation.vector;
        let shoulder_x = k.base.translation.vector.x;
        let inboard = if Self::is_front(leg) {
            shoulder_x - wrist_b.x
        } else {
            wrist_b.x - shoulder_x
        };
        if inboard > WRIST_INBOARD_M {
            return None;
        }
        Some(q)
    }

    /// World points of each link capsule's axis ends for one leg (links 2, 3 and the track),
    /// with their radii.
    pub fn leg_segments(
        &self,
        leg: usize,
        iso: &Isometry3<f64>,
        q: &[f64; 4],
    ) -> [(Vector3<f64>, Vector3<f64>, f64); 3] {
        let k = &self.legs[leg];
        let (f, lf) = k.frames_and_links(q);
        let seg = |i: usize, r: f64| {
            let a = iso * (lf[i] * Point3::new(0.0, 0.0, k.dh[i].b));
            let b = iso * Point3::from(f[i + 1].translation.vector);
            (a.coords, b.coords, r)
        };
        [
            seg(1, LINK_RADIUS_M),
            seg(2, LINK_RADIUS_M),
            seg(3, self.track_r),
        ]
    }

    /// The whole robot's centre of mass (world) for a body at `pose` and joint angles `q`.
    pub fn com(&self, pose: &BodyPose, q: &[f64; N_JOINTS]) -> Vector3<f64> {
        let iso = pose.iso();
        let mut m = self.body_mass * (iso * Point3::from(self.body_com)).coords;
        for leg in 0..4 {
            let lf = self.legs[leg].link_frames(&leg_q(q, leg));
            for (j, frame) in lf.iter().enumerate() {
                let c = iso * (frame * Point3::from(self.link_com[leg][j]));
                m += self.link_mass[leg][j] * c.coords;
            }
        }
        m / self.mass
    }

    /// The torques `leg`'s joints hold against the weight of its own links (N·m).
    fn leg_gravity_torque(&self, iso: &Isometry3<f64>, leg: usize, q: &[f64; 4]) -> Vector4<f64> {
        let k = &self.legs[leg];
        let (frames, lf) = k.frames_and_links(q);
        let g = Vector3::new(0.0, 0.0, -self.g);
        Vector4::from_fn(|j, _| {
            let axis = iso.rotation * (frames[j].rotation * Vector3::z());
            let o = iso * Point3::from(frames[j].translation.vector);
            let m: Vector3<f64> = (j..4)
                .map(|b| {
                    let c = iso * (lf[b] * Point3::from(self.link_com[leg][b]));
                    (c - o).cross(&(g * self.link_mass[leg][b]))
                })
                .sum();
            -m.dot(&axis)
        })
    }

    /// Heat rate (W) of holding `leg` in the air at `q` against its own weight.
    pub fn air_heat_w(&self, pose: &BodyPose, leg: usize, q: &[f64; 4]) -> f64 {
        let tau = self.leg_gravity_torque(&pose.iso(), leg, q);
        (0..4).map(|j| self.heat_w[leg][j] * tau[j] * tau[j]).sum()
    }

    /// The least-heat contact forces of a stance: `placed[leg]` the legs' placements (`None`
    /// in the air), `q` the joint angles; returns the total heat rate (W, every leg's
    /// joints), and each joint's torque. `None` when no contact forces balance the robot
    /// (with `min_normal_n` on every contact) or a joint would exceed its torque limit.
    pub fn holding(
        &self,
        pose: &BodyPose,
        q: &[f64; N_JOINTS],
        placed: &[Option<&Placement>; 4],
        friction: f64,
        min_normal_n: f64,
    ) -> Option<(f64, [f64; N_JOINTS])> {
        let iso = pose.iso();
        let rot = iso.rotation.to_rotation_matrix();
        let mut contacts = Vec::new();
        let mut legs: [Option<LegTorqueModel>; 4] = Default::default();
        let mut air_heat = 0.0;
        let mut air_tau = [0.0; N_JOINTS];
        for leg in 0..4 {
            let ql = leg_q(q, leg);
            let grav = self.leg_gravity_torque(&iso, leg, &ql);
            match placed[leg] {
                Some(p) => {
                    let mut maps = Vec::new();
                    for c in &p.contacts {
                        let pb = iso.inverse_transform_point(&Point3::from(*c)).coords;
                        let jb = self.legs[leg].point_jacobian(&ql, &pb);
                        maps.push(contact_map(&(rot.matrix() * jb)));
                        contacts.push(Contact::new(*c, Vector3::z(), friction, leg));
                    }
                    legs[leg] = Some(LegTorqueModel {
                        contact_maps: maps,
                        gravity_torque: grav,
                        heat_weight: self.heat_w[leg],
                    });
                }
                None => {
                    air_heat += (0..4)
                        .map(|j| self.heat_w[leg][j] * grav[j] * grav[j])
                        .sum::<f64>();
                    for j in 0..4 {
                        air_tau[leg * 4 + j] = grav[j];
                    }
                }
            }
        }
        let com = self.com(pose, q);
        let mut problem = ForceProblem::new(contacts, self.mass, com);
        problem.gravity = Vector3::new(0.0, 0.0, -self.g);
        problem.min_normal_n = min_normal_n;
        problem.pyramid = Pyramid::Four;
        problem.legs = legs;
        let sol = least_heat(&problem).ok()?;
        let mut tau = air_tau;
        for leg in 0..4 {
            if let Some(t) = sol.joint_torques[leg] {
                for j in 0..4 {
                    tau[leg * 4 + j] = t[j];
                }
            }
        }
        if tau
            .iter()
            .zip(&self.motors)
            .any(|(t, m)| t.abs() > m.torque_limit_nm)
        {
            return None;
        }
        Some((sol.heat_w.unwrap_or(0.0) + air_heat, tau))
    }

    /// The paper's static stability margin (m): the COM's ground projection against the
    /// support polygon of the planted tracks' contacts (negative outside).
    pub fn margin(com: &Vector3<f64>, placed: &[Option<&Placement>; 4]) -> f64 {
        let pts: Vec<[f64; 2]> = placed
            .iter()
            .flatten()
            .flat_map(|p| p.contacts.iter().map(|c| [c.x, c.y]))
            .collect();
        if pts.len() < 3 {
            return f64::NEG_INFINITY;
        }
        SupportPolygon::from_contacts(&pts).margin([com.x, com.y])
    }

    /// What of the robot at `pose` with joint angles `q` collides with the terrain or
    /// itself, if anything: the body's underside within `c.body` of the terrain, or any leg
    /// as [`PlanModel::leg_collision`] says.
    pub fn collision(
        &self,
        terrain: &Terrain,
        pose: &BodyPose,
        q: &[f64; N_JOINTS],
        planted: [bool; 4],
        c: &Clearances,
    ) -> Option<Collision> {
        let iso = pose.iso();
        // The body box: its underside and its front and rear faces, on a grid.
        for ix in 0..=6 {
            for iy in 0..=2 {
                for iz in 0..=2 {
                    let (fx, fy, fz) = (ix as f64 / 3.0 - 1.0, iy as f64 - 1.0, iz as f64 - 1.0);
                    if iz > 0 && ix > 0 && ix < 6 {
                        continue;
                    }
                    let pb = Point3::new(fx * BODY_HALF[0], fy * BODY_HALF[1], fz * BODY_HALF[2]);
                    if terrain_distance(terrain, &(iso * pb).coords) < c.body {
                        return Some(Collision::Body);
                    }
                }
            }
        }
        let segs: [_; 4] = std::array::from_fn(|leg| self.leg_segments(leg, &iso, &leg_q(q, leg)));
        (0..4).find_map(|leg| {
            Self::segments_collision(terrain, leg, &segs[leg], &segs[leg ^ 2], planted[leg], c)
        })
    }

    /// What of one leg collides, if anything: an upper link within `c.link` of the terrain,
    /// its track deeper than its press when `planted` (it rests on the terrain) or within
    /// `c.air` of the terrain when not, or its track within a centimetre of the track of the
    /// leg on the same side (front against rear).
    pub fn leg_collision(
        &self,
        terrain: &Terrain,
        iso: &Isometry3<f64>,
        q: &[f64; N_JOINTS],
        leg: usize,
        planted: bool,
        c: &Clearances,
    ) -> Option<Collision> {
        let segs = self.leg_segments(leg, iso, &leg_q(q, leg));
        let other = self.leg_segments(leg ^ 2, iso, &leg_q(q, leg ^ 2));
        Self::segments_collision(terrain, leg, &segs, &other, planted, c)
    }

    /// [`PlanModel::leg_collision`] on the leg's link segments (`segs`) and those of the
    /// leg on the same side (`other`), as [`PlanModel::leg_segments`] gives them.
    fn segments_collision(
        terrain: &Terrain,
        leg: usize,
        segs: &[(Vector3<f64>, Vector3<f64>, f64); 3],
        other: &[(Vector3<f64>, Vector3<f64>, f64); 3],
        planted: bool,
        c: &Clearances,
    ) -> Option<Collision> {
        for (i, (a, b, r)) in segs.iter().enumerate() {
            let need = if i < 2 {
                r + c.link
            } else if planted {
                r - c.press - 0.003
            } else {
                r + c.air
            };
            if !segment_clear(terrain, a, b, need, 0.02) {
                return Some(if i < 2 {
                    Collision::Link { link: i + 2, leg }
                } else {
                    Collision::Track(leg)
                });
            }
        }
        let other_leg = leg ^ 2;
        let (oa, ob, track_r) = other[2];
        if segment_gap(&segs[2].0, &segs[2].1, &oa, &ob) < 2.0 * track_r + 0.01 {
            let (f, r) = if Self::is_front(leg) {
                (leg, other_leg)
            } else {
                (other_leg, leg)
            };
            return Some(Collision::Tracks(f, r));
        }
        None
    }

    /// Time (s) of a joint-space move from `a` to `b` under the acceleration limit: the
    /// quintic's peak acceleration is 10/√3 · Δθ / T² (eq. 2), at least `min_s`.
    pub fn move_time(a: &[f64; N_JOINTS], b: &[f64; N_JOINTS], max_acc: f64, min_s: f64) -> f64 {
        let d = a
            .iter()
            .zip(b)
            .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
        (10.0 / 3f64.sqrt() * d / max_acc).sqrt().max(min_s)
    }

    /// A motor's torque limit at joint speed `omega` (eqs. 4-5), smallest magnitude of the
    /// two directions.
    pub fn torque_limit_at(&self, joint: usize, omega: f64) -> f64 {
        let (lo, hi) = self.motors[joint].torque_bounds(omega);
        lo.abs().min(hi.abs())
    }
}
