//! The one simulation API: [`Simulation::reset`] and [`Simulation::step`].
//!
//! A step takes 16 joint position targets and 4 belt speeds and advances one control period
//! (`substeps` physics steps of `dt_s`). In every physics step each joint's DC motor runs a PD
//! position controller whose torque is clamped by the motor's torque-speed line and torque
//! limit; that torque is applied to the two links of the joint (equal and opposite) and
//! recorded for the energy meter, because rapier does not report motor torques of multibody
//! joints. The belts are advanced by [`crate::physics::tracks::BeltDrive`] and carried into rapier by
//! [`crate::physics::tracks::TrackHooks`]. After each physics step the state is checked for a blow-up.

use std::path::PathBuf;
use std::sync::Arc;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d::dynamics::FrictionModel;
use rapier3d::math::{Pose, Real, Rotation, Vector};
use rapier3d::prelude::*;
use rapier3d_urdf::{urdf_rs, UrdfLoaderOptions, UrdfMultibodyOptions, UrdfRobot};

use crate::error::{Error, Result};
use crate::physics::config::{JointModel, SimConfig};
use crate::physics::terrain::{Terrain, TerrainKind};
use crate::physics::tracks::{
    accumulate_track_pair, BeltDrive, BeltState, TrackContactForces, TrackHooks,
};
use crate::robot::config::{MotorModel, RobotConfig};
use crate::robot::energy::{EnergyMeter, MotorElectrical};
use crate::robot::stability::stability_margin;
use crate::yaml::read_file;

/// Number of leg joints.
pub const N_JOINTS: usize = 16;
/// Number of tracks.
pub const N_TRACKS: usize = 4;

const ROBOT_GROUP: Group = Group::GROUP_1;
const TERRAIN_GROUP: Group = Group::GROUP_2;

/// Why an episode ended on its own.
#[derive(Clone, Debug, PartialEq)]
pub enum Termination {
    /// A position or velocity became NaN or infinite.
    NonFinite {
        /// Which link.
        link: String,
    },
    /// A link moved or spun faster than the configured bound.
    RunawayVelocity {
        /// Which link.
        link: String,
        /// Its speed (m/s or rad/s).
        speed: f64,
    },
    /// Two bodies interpenetrated deeper than the configured bound.
    DeepPenetration {
        /// The depth (m).
        depth_m: f64,
    },
    /// An impulse joint came apart further than the configured bound.
    JointSeparation {
        /// Which joint.
        joint: String,
        /// The separation (m).
        separation_m: f64,
    },
}

impl Termination {
    /// A short machine-readable name of the reason.
    pub fn kind(&self) -> &'static str {
        match self {
            Termination::NonFinite { .. } => "non_finite",
            Termination::RunawayVelocity { .. } => "runaway_velocity",
            Termination::DeepPenetration { .. } => "deep_penetration",
            Termination::JointSeparation { .. } => "joint_separation",
        }
    }
}

impl std::fmt::Display for Termination {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Termination::NonFinite { link } => {
                write!(f, "physics blow-up: {link} became non-finite")
            }
            Termination::RunawayVelocity { link, speed } => {
                write!(f, "physics blow-up: {link} runaway speed {speed:.3}")
            }
            Termination::DeepPenetration { depth_m } => {
                write!(f, "physics blow-up: interpenetration {depth_m:.4} m")
            }
            Termination::JointSeparation {
                joint,
                separation_m,
            } => {
                write!(
                    f,
                    "physics blow-up: joint {joint} separated {separation_m:.4} m"
                )
            }
        }
    }
}

/// Energy counters (eqs. 3-8), cumulative since reset.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct EnergyState {
    /// Total energy E (J): mechanical plus heat, joints plus tracks.
    pub total_j: f64,
    /// Σ∫ max(τθ̇, 0) dt (J).
    pub mech_j: f64,
    /// Σ∫ (τ/K_t)² R_a dt (J).
    pub heat_j: f64,
    /// Mechanical energy per joint (J).
    pub joint_mech_j: [f64; N_JOINTS],
    /// Heat per joint (J).
    pub joint_heat_j: [f64; N_JOINTS],
    /// Mechanical energy per track motor (J).
    pub track_mech_j: [f64; N_TRACKS],
    /// Heat per track motor (J).
    pub track_heat_j: [f64; N_TRACKS],
    /// Energy per leg: its four joints and its track (J).
    pub leg_j: [f64; 4],
    /// Path length s = ∫|v_xy| dt of the body (m).
    pub distance_m: f64,
    /// Net horizontal displacement since reset (m).
    pub displacement_m: f64,
    /// Eq. 8: total energy / s (J/m); NaN while s is zero.
    pub energy_per_m: f64,
    /// Total energy / net displacement (J/m); NaN while it is zero.
    pub energy_per_displacement_m: f64,
    /// Energy of the last control step (J) and its two shares.
    pub step_j: f64,
    /// Mechanical share of the last control step (J).
    pub step_mech_j: f64,
    /// Heat share of the last control step (J).
    pub step_heat_j: f64,
}

/// Everything a step reports.
#[derive(Clone, Debug, Default)]
pub struct State {
    /// Simulated time since reset (s).
    pub time_s: f64,
    /// Control steps since reset.
    pub steps: u64,
    /// Joint angles (rad), leg-major (fl_joint1..4, fr, rl, rr).
    pub q: [f64; N_JOINTS],
    /// Joint speeds (rad/s).
    pub qd: [f64; N_JOINTS],
    /// Applied joint torques during the last physics step (N·m): the τ of the energy meter.
    pub tau: [f64; N_JOINTS],
    /// The joint targets in force (rad).
    pub q_target: [f64; N_JOINTS],
    /// Torque each joint's motor must hold against the weight of its leg's links beyond it,
    /// at the current pose (N·m; the leg's gravity torque, no contact forces).
    pub gravity_torque_nm: [f64; N_JOINTS],
    /// Belt speeds (m/s).
    pub track_speed: [f64; N_TRACKS],
    /// Commanded belt speeds (m/s).
    pub track_command: [f64; N_TRACKS],
    /// Track motor torques (N·m), mean over the last control period.
    pub track_tau: [f64; N_TRACKS],
    /// Pulley speeds (rad/s).
    pub track_omega: [f64; N_TRACKS],
    /// Load force on each belt (N), mean over the last control period.
    pub track_load_n: [f64; N_TRACKS],
    /// Normal force on each track (N), mean over the last control period.
    pub track_normal_n: [f64; N_TRACKS],
    /// Friction force of the terrain on each track (world, N), mean over the last control period.
    pub track_friction_n: [[f64; 3]; N_TRACKS],
    /// Whole contact force of the terrain on each track, normal plus friction (world, N),
    /// mean over the last control period.
    pub track_force_n: [[f64; 3]; N_TRACKS],
    /// Each track's centre of pressure over the last control period: its contact points
    /// weighted by their normal force (world, m); zeros for a track that carried nothing
    /// (`track_normal_n` 0).
    pub track_cop_m: [[f64; 3]; N_TRACKS],
    /// Whether each track touches the terrain.
    pub track_contact: [bool; N_TRACKS],
    /// Track-terrain contact points (world, m).
    pub contact_points: Vec<[f64; 3]>,
    /// The leg (0..4: fl, fr, rl, rr) of each entry of `contact_points`.
    pub contact_legs: Vec<usize>,
    /// Body position (world, m).
    pub body_pos: [f64; 3],
    /// Body orientation quaternion (w, x, y, z).
    pub body_quat: [f64; 4],
    /// Body linear velocity (world, m/s).
    pub body_linvel: [f64; 3],
    /// Body angular velocity (world, rad/s).
    pub body_angvel: [f64; 3],
    /// Unit gravity direction in the body frame.
    pub gravity_body: [f64; 3],
    /// Whole-robot centre of mass (world, m).
    pub com: [f64; 3],
    /// Static stability margin (m): signed distance of the COM's ground projection to the
    /// support polygon's boundary; −inf without contacts.
    pub stability_margin_m: f64,
    /// Whether the body box touches the terrain.
    pub body_contact: bool,
    /// Whether a leg link other than a track touches the terrain.
    pub link_contact: bool,
    /// Deepest penetration seen in the last control step (m).
    pub max_penetration_m: f64,
    /// Largest joint separation in the last control step (m); 0 with multibody joints.
    pub max_joint_separation_m: f64,
    /// Terrain heights (absolute z, m) on the scan grid ahead of the body.
    pub height_scan: Vec<f64>,
    /// Body height above the terrain directly below it (m).
    pub height_above_terrain_m: f64,
    /// The energy counters.
    pub energy: EnergyState,
    /// Set when the episode ended by a physics blow-up.
    pub termination: Option<Termination>,
    /// What the energy meter integrated in the last control step, one row of
    /// [`ACTUATOR_LOG_WIDTH`] values per physics step: τ of the 16 joints, their θ̇, τ of the
    /// 4 track motors, their pulley speeds ω. Empty unless [`Simulation::set_actuator_log`]
    /// turned it on (for checking eq. 8 from outside).
    pub actuator_log: Vec<f64>,
}

/// Values per physics step in [`State::actuator_log`]: 16 τ, 16 θ̇, 4 track τ, 4 track ω.
pub const ACTUATOR_LOG_WIDTH: usize = 2 * N_JOINTS + 2 * N_TRACKS;

#[derive(Clone, Debug)]
struct JointInfo {
    name: String,
    parent: RigidBodyHandle,
    child: RigidBodyHandle,
    frame1: Pose,
    frame2: Pose,
    motor: MotorModel,
    kp: f64,
    kd: f64,
    ki: f64,
    integral_limit_nm: f64,
}

/// A robot's URDF, parsed, with the folder its relative paths resolve against: read once and
/// shared by every simulation built from it.
#[derive(Clone, Debug)]
pub struct UrdfModel {
    robot: urdf_rs::Robot,
    dir: PathBuf,
    /// The file it was read from, for error messages.
    source: String,
}

impl UrdfModel {
    /// Read and parse the URDF that `robot_cfg` names.
    pub fn load(robot_cfg: &RobotConfig) -> Result<Arc<UrdfModel>> {
        let urdf_path = robot_cfg.urdf_path();
        let text = read_file(&urdf_path)?;
        let robot = urdf_rs::read_from_string(&text).map_err(|e| Error::Urdf {
            path: urdf_path.display().to_string(),
            message: e.to_string(),
        })?;
        let dir = urdf_path.parent().map(PathBuf::from).unwrap_or_default();
        Ok(Arc::new(UrdfModel {
            robot,
            dir,
            source: urdf_path.display().to_string(),
        }))
    }

    /// Each link's name, mass (kg) and centre of mass in its own frame (m), as the file
    /// gives them (before any `mass_scale`): the climbing planner's mass model.
    pub fn link_inertials(&self) -> Vec<(String, f64, [f64; 3])> {
        self.robot
            .links
            .iter()
            .map(|l| {
                let o = l.inertial.origin.xyz;
                (l.name.clone(), l.inertial.mass.value, [o[0], o[1], o[2]])
            })
            .collect()
    }
}

/// The simulated robot on its terrain.
pub struct Simulation {
    robot_cfg: RobotConfig,
    sim_cfg: SimConfig,
    urdf: Arc<UrdfModel>,
    world: PhysicsWorld,
    hooks: TrackHooks,
    terrain: Terrain,
    links: Vec<(String, RigidBodyHandle)>,
    body: RigidBodyHandle,
    multibody: Option<MultibodyJointHandle>,
    body_colliders: Vec<ColliderHandle>,
    track_colliders: [ColliderHandle; N_TRACKS],
    joints: Vec<JointInfo>,
    belts: Vec<BeltDrive>,
    track_forces: [TrackContactForces; N_TRACKS],
    meter: EnergyMeter,
    state: State,
    finished: bool,
    /// Integral terms of the joint controllers (N·m).
    joint_integral: [f64; N_JOINTS],
    /// Fill [`State::actuator_log`].
    log_actuators: bool,
}

fn v3(v: Vector) -> [f64; 3] {
    [v.x as f64, v.y as f64, v.z as f64]
}

fn check_finite(name: &str, values: &[f64], expected: usize) -> Result<()> {
    if values.len() != expected {
        return Err(Error::invalid(
            name,
            format!("expected {expected} values, got {}", values.len()),
        ));
    }
    if let Some(i) = values.iter().position(|v| !v.is_finite()) {
        return Err(Error::invalid(
            name,
            format!("element {i} is {} (must be finite)", values[i]),
        ));
    }
    Ok(())
}

impl Simulation {
    /// Build a simulation from a robot and a simulation config, reset with seed 0. Reads the
    /// robot's URDF file; [`Simulation::with_urdf`] builds from one already read.
    pub fn new(robot_cfg: RobotConfig, sim_cfg: SimConfig) -> Result<Self> {
        let urdf = UrdfModel::load(&robot_cfg)?;
        Simulation::with_urdf(robot_cfg, sim_cfg, urdf)
    }

    /// Build a simulation from a robot, a simulation config and the robot's URDF as read by
    /// [`UrdfModel::load`] (no file I/O), reset with seed 0.
    pub fn with_urdf(
        robot_cfg: RobotConfig,
        sim_cfg: SimConfig,
        urdf: Arc<UrdfModel>,
    ) -> Result<Self> {
        validate_urdf(&urdf.robot, &robot_cfg, &urdf.source)?;
        sim_cfg.validate("sim config")?;
        check_belt_steps(&robot_cfg, &sim_cfg)?;
        let joint_motors = robot_cfg
            .joint_names()
            .iter()
            .map(|n| {
                let m = robot_cfg.motor(&robot_cfg.joints[n].motor);
                MotorElectrical {
                    k_t: m.k_t,
                    r_a: m.r_a,
                }
            })
            .collect();
        let track_motors = robot_cfg
            .legs
            .iter()
            .map(|l| {
                let m = robot_cfg.motor(&robot_cfg.tracks[l].motor);
                MotorElectrical {
                    k_t: m.k_t,
                    r_a: m.r_a,
                }
            })
            .collect();
        let meter = EnergyMeter::new(joint_motors, track_motors, [0.0, 0.0])?;
        let dummy = ColliderHandle::invalid();
        let mut sim = Simulation {
            robot_cfg,
            sim_cfg,
            urdf,
            world: PhysicsWorld::new(),
            hooks: TrackHooks {
                belts: [BeltState {
                    collider: dummy,
                    axis_local: Vector::Z,
                    speed: 0.0,
                }; 4],
                body_left: Vector::Y,
            },
            terrain: Terrain::flat(0.8),
            links: Vec::new(),
            body: RigidBodyHandle::invalid(),
            multibody: None,
            body_colliders: Vec::new(),
            track_colliders: [dummy; 4],
            joints: Vec::new(),
            belts: Vec::new(),
            track_forces: Default::default(),
            meter,
            state: State::default(),
            finished: false,
            joint_integral: [0.0; N_JOINTS],
            log_actuators: false,
        };
        sim.reset(0, None)?;
        Ok(sim)
    }

    /// Load the default robot (`configs/robot/cricket.yaml`) and sim config (`configs/sim.yaml`)
    /// from a `configs/` directory.
    pub fn from_config_dir(dir: impl Into<PathBuf>) -> Result<Self> {
        let dir = dir.into();
        let robot = RobotConfig::from_file(dir.join("robot/cricket.yaml"))?;
        let sim = SimConfig::from_file(dir.join("sim.yaml"))?;
        Simulation::new(robot, sim)
    }

    /// The robot config.
    pub fn robot_config(&self) -> &RobotConfig {
        &self.robot_cfg
    }

    /// The simulation config in force.
    pub fn sim_config(&self) -> &SimConfig {
        &self.sim_cfg
    }

    /// The robot's URDF, parsed.
    pub fn urdf(&self) -> &UrdfModel {
        &self.urdf
    }

    /// The terrain of the current episode.
    pub fn terrain(&self) -> &Terrain {
        &self.terrain
    }

    /// The state after the last reset or step.
    pub fn state(&self) -> &State {
        &self.state
    }

    /// Names of the 16 joints in API order.
    pub fn joint_names(&self) -> Vec<String> {
        self.joints.iter().map(|j| j.name.clone()).collect()
    }

    /// Record what the energy meter integrates, per physics step, in [`State::actuator_log`].
    pub fn set_actuator_log(&mut self, on: bool) {
        self.log_actuators = on;
    }

    /// The electrical constants (K_t, R_a) the energy meter uses for the 16 joints then the 4
    /// track motors, in that order (as in [`State::actuator_log`]).
    pub fn motor_constants(&self) -> Vec<(f64, f64)> {
        self.meter.motor_constants()
    }

    /// Pin the body in place (for tests that hold the robot in the air): the body becomes a
    /// fixed rigid body at its current pose, raised by `lift_m`.
    pub fn pin_body(&mut self, lift_m: f64) {
        let delta = Pose::from_translation(Vector::new(0.0, 0.0, lift_m as Real));
        let handles: Vec<RigidBodyHandle> = self.links.iter().map(|(_, h)| *h).collect();
        for h in handles {
            let rb = &mut self.world.bodies[h];
            let p = delta * *rb.position();
            rb.set_position(p, true);
        }
        self.world.bodies[self.body].set_body_type(RigidBodyType::Fixed, true);
        if let Some((mb, _)) = self
            .multibody
            .and_then(|h| self.world.multibody_joints.get_mut(h))
        {
            mb.forward_kinematics(&self.world.bodies, true);
        }
        self.world.detect_collisions(&self.hooks, &());
    }

    /// Current separation of each joint's two anchors (m): zero for multibody joints, the
    /// constraint error for impulse joints.
    pub fn joint_separations(&self) -> [f64; N_JOINTS] {
        std::array::from_fn(|k| self.joint_state(k).2)
    }

    /// Linear momentum of the whole robot (kg·m/s, world): Σ mᵢ vᵢ over its links.
    pub fn linear_momentum(&self) -> [f64; 3] {
        let mut p = [0.0; 3];
        for (_, h) in &self.links {
            let rb = &self.world.bodies[*h];
            let v = v3(rb.linvel());
            for a in 0..3 {
                p[a] += rb.mass() as f64 * v[a];
            }
        }
        p
    }

    /// World poses of every URDF link, in URDF order (name, pose).
    pub fn link_poses(&self) -> Vec<(String, Pose)> {
        self.links
            .iter()
            .map(|(n, h)| (n.clone(), *self.world.bodies[*h].position()))
            .collect()
    }

    /// Start a new episode. `seed` draws the course terrain (when the terrain is a course
    /// without a fixed seed) and the initial joint noise; `config` replaces the sim config.
    pub fn reset(&mut self, seed: u64, config: Option<SimConfig>) -> Result<&State> {
        if let Some(c) = config {
            c.validate("reset(config)")?;
            check_belt_steps(&self.robot_cfg, &c)?;
            self.sim_cfg = c;
        }
        let terrain_kind = match &self.sim_cfg.terrain {
            TerrainKind::Course { spec, seed: s } => TerrainKind::Course {
                spec: spec.clone(),
                seed: s.wrapping_add(seed),
            },
            other => other.clone(),
        };
        self.terrain = Terrain::build(&terrain_kind)?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut q0 = self.robot_cfg.initial_posture();
        let noise = self.sim_cfg.init_joint_noise_rad;
        if noise > 0.0 {
            for q in q0.iter_mut() {
                *q += rng.random_range(-noise..=noise);
            }
        }
        self.build_world(&q0)?;
        let p = self.world.bodies[self.body].translation();
        self.meter.reset([p.x as f64, p.y as f64]);
        self.track_forces = Default::default();
        self.joint_integral = [0.0; N_JOINTS];
        self.finished = false;
        self.state = State {
            q_target: q0,
            stability_margin_m: f64::NEG_INFINITY,
            ..State::default()
        };
        // A zero-length read of the initial configuration (no time passes, no forces yet).
        self.read_state(0.0, 0.0, 0.0, 0.0, 0.0);
        Ok(&self.state)
    }

    fn build_world(&mut self, q0: &[f64; N_JOINTS]) -> Result<()> {
        let cfg = &self.sim_cfg;
        let mut world = PhysicsWorld::new();
        world.gravity = Vector::new(0.0, 0.0, -(cfg.gravity_m_s2 as Real));
        world.integration_parameters.dt = cfg.dt_s as Real;
        world.integration_parameters.num_solver_iterations = cfg.solver_iterations;
        world.integration_parameters.num_internal_pgs_iterations = cfg.pgs_iterations;
        world
            .integration_parameters
            .num_internal_stabilization_iterations = cfg.stabilization_iterations;
        world.integration_parameters.friction_model = FrictionModel::Coulomb;
        if !cfg.ccd {
            // rapier's 0 substeps switches continuous collision detection off world-wide.
            world.integration_parameters.max_ccd_substeps = 0;
        }
        let fs = cfg.friction_scale;

        // Terrain: the floor and the boxes, fixed, in the terrain group.
        let terrain_groups =
            InteractionGroups::new(TERRAIN_GROUP, ROBOT_GROUP, InteractionTestMode::And);
        let floor = ColliderBuilder::cuboid(100.0, 100.0, 0.5)
            .translation(Vector::new(0.0, 0.0, -0.5))
            .friction((self.terrain.floor_friction * fs) as Real)
            .friction_combine_rule(CoefficientCombineRule::Min)
            .collision_groups(terrain_groups)
            .build();
        world.colliders.insert(floor);
        for b in &self.terrain.boxes {
            let he = Vector::new(
                ((b.max[0] - b.min[0]) / 2.0) as Real,
                ((b.max[1] - b.min[1]) / 2.0) as Real,
                ((b.max[2] - b.min[2]) / 2.0) as Real,
            );
            let c = Vector::new(
                ((b.max[0] + b.min[0]) / 2.0) as Real,
                ((b.max[1] + b.min[1]) / 2.0) as Real,
                ((b.max[2] + b.min[2]) / 2.0) as Real,
            );
            world.colliders.insert(
                ColliderBuilder::cuboid(he.x, he.y, he.z)
                    .translation(c)
                    .friction((b.friction * fs) as Real)
                    .friction_combine_rule(CoefficientCombineRule::Min)
                    .collision_groups(terrain_groups)
                    .build(),
            );
        }

        // The robot from its URDF, with its masses scaled for domain randomisation.
        let mut urdf = self.urdf.robot.clone();
        for l in &mut urdf.links {
            l.inertial.mass.value *= cfg.mass_scale;
            let i = &mut l.inertial.inertia;
            i.ixx *= cfg.mass_scale;
            i.iyy *= cfg.mass_scale;
            i.izz *= cfg.mass_scale;
            i.ixy *= cfg.mass_scale;
            i.ixz *= cfg.mass_scale;
            i.iyz *= cfg.mass_scale;
        }
        if cfg.joint_model == JointModel::Impulse {
            // Impulse joints have no armature: add each motor's reflected inertia to its child
            // link's inertia about the joint axis instead (exact for the joint's own motion
            // with a still parent; our URDF's inertial frames are unrotated).
            for j in &mut urdf.joints {
                let Some(jc) = self.robot_cfg.joints.get(&j.name) else {
                    continue;
                };
                let a = self.robot_cfg.motor(&jc.motor).armature_kg_m2;
                let ax = j.axis.xyz;
                let child = j.child.link.clone();
                if let Some(l) = urdf.links.iter_mut().find(|l| l.name == child) {
                    let i = &mut l.inertial.inertia;
                    i.ixx += a * ax[0] * ax[0];
                    i.iyy += a * ax[1] * ax[1];
                    i.izz += a * ax[2] * ax[2];
                    i.ixy += a * ax[0] * ax[1];
                    i.ixz += a * ax[0] * ax[2];
                    i.iyz += a * ax[1] * ax[2];
                }
            }
        }
        let robot_groups =
            InteractionGroups::new(ROBOT_GROUP, TERRAIN_GROUP, InteractionTestMode::And);
        let options = UrdfLoaderOptions {
            squeeze_empty_fixed_links: false,
            collider_blueprint: ColliderBuilder::default()
                .density(0.0)
                .friction((self.robot_cfg.link_friction * fs) as Real)
                .friction_combine_rule(CoefficientCombineRule::Min)
                .collision_groups(robot_groups),
            rigid_body_blueprint: RigidBodyBuilder::dynamic().can_sleep(false),
            ..UrdfLoaderOptions::default()
        };
        let mut robot = UrdfRobot::from_robot(&urdf, options, &self.urdf.dir);

        // Pose every link for the initial posture by chaining the joints from the root.
        let link_index = |name: &str| urdf.links.iter().position(|l| l.name == name);
        let body_idx = link_index(&self.robot_cfg.body_link).ok_or_else(|| Error::Urdf {
            path: self.robot_cfg.urdf.clone(),
            message: format!("no link named `{}`", self.robot_cfg.body_link),
        })?;
        let joint_names = self.robot_cfg.joint_names();
        let mut joint_of_name = Vec::with_capacity(N_JOINTS);
        for name in &joint_names {
            let ji = robot
                .joints
                .iter()
                .position(|j| urdf.joints[j.urdf_joint_index].name == *name)
                .ok_or_else(|| Error::Urdf {
                    path: self.robot_cfg.urdf.clone(),
                    message: format!("no joint named `{name}`"),
                })?;
            joint_of_name.push(ji);
        }
        let mut poses: Vec<Option<Pose>> = vec![None; robot.links.len()];
        poses[body_idx] = Some(Pose::IDENTITY);
        // Joints are listed from roots to leaves by the loader's ordering of the chain; loop
        // until every child is placed (a tree, so at most depth passes).
        for _ in 0..robot.joints.len() {
            for j in &robot.joints {
                if poses[j.link2].is_some() {
                    continue;
                }
                let Some(parent) = poses[j.link1] else {
                    continue;
                };
                let name = &urdf.joints[j.urdf_joint_index].name;
                let q = joint_names
                    .iter()
                    .position(|n| n == name)
                    .map(|k| q0[k])
                    .unwrap_or(0.0);
                let rot = Pose::from_rotation(Rotation::from_axis_angle(Vector::X, q as Real));
                poses[j.link2] =
                    Some(parent * j.joint.local_frame1 * rot * j.joint.local_frame2.inverse());
            }
        }
        // Rest the lowest track point just above the terrain at the start position.
        let mut lowest = Real::INFINITY;
        for (li, link) in robot.links.iter().enumerate() {
            let pose = poses[li].unwrap_or(Pose::IDENTITY);
            for c in &link.colliders {
                let cp = pose * *c.collider.position();
                let aabb = c.collider.shape().compute_aabb(&cp);
                lowest = lowest.min(aabb.mins.z);
            }
        }
        let sx = cfg.start_xy_m[0];
        let sy = cfg.start_xy_m[1];
        let ground = self.terrain.height_at(sx, sy);
        let lift = ground as Real - lowest + 0.002;
        let shift = Pose::from_translation(Vector::new(sx as Real, sy as Real, lift));
        for (li, link) in robot.links.iter_mut().enumerate() {
            let pose = shift * poses[li].unwrap_or(Pose::IDENTITY);
            link.body.set_position(pose, false);
        }

        // Which colliders are tracks: the first collider of each track link.
        let link_names: Vec<String> = urdf.links.iter().map(|l| l.name.clone()).collect();
        let track_links: Vec<usize> = self
            .robot_cfg
            .legs
            .iter()
            .map(|l| link_index(&self.robot_cfg.tracks[l].link).unwrap_or(usize::MAX))
            .collect();
        let joint_defs: Vec<(usize, usize, Pose, Pose)> = joint_of_name
            .iter()
            .map(|&ji| {
                let j = &robot.joints[ji];
                (j.link1, j.link2, j.joint.local_frame1, j.joint.local_frame2)
            })
            .collect();
        // Collider poses relative to their links, to express the pulley axes in collider frames.
        let track_collider_rot: Vec<Rotation> = track_links
            .iter()
            .map(|&li| {
                robot.links[li]
                    .colliders
                    .first()
                    .map(|c| c.collider.position().rotation)
                    .unwrap_or(Rotation::IDENTITY)
            })
            .collect();

        // Reflected rotor inertia (armature) of each joint motor.
        let armature: Vec<f64> = joint_names
            .iter()
            .map(|n| {
                self.robot_cfg
                    .motor(&self.robot_cfg.joints[n].motor)
                    .armature_kg_m2
            })
            .collect();
        let handles = match cfg.joint_model {
            JointModel::Impulse => {
                let h = robot.insert_using_impulse_joints(
                    &mut world.bodies,
                    &mut world.colliders,
                    &mut world.impulse_joints,
                );
                (h.links, None)
            }
            JointModel::Multibody => {
                let h = robot.insert_using_multibody_joints(
                    &mut world.bodies,
                    &mut world.colliders,
                    &mut world.multibody_joints,
                    UrdfMultibodyOptions::DISABLE_SELF_CONTACTS,
                );
                let any = h.joints.iter().find_map(|j| j.joint);
                (h.links, any)
            }
        };
        let (link_handles, mb_handle) = handles;
        self.multibody = mb_handle;
        if let Some(mbh) = mb_handle {
            // The multibody holds joint coordinates: set them to the posture and re-run its
            // forward kinematics so links and coordinates agree.
            if let Some((mb, _)) = world.multibody_joints.get_mut(mbh) {
                let mut disp: Vec<Real> = vec![0.0; mb.ndofs()];
                for link in mb.links() {
                    if link.is_root() {
                        continue;
                    }
                    let rb = link.rigid_body_handle();
                    if let Some(k) = joint_defs
                        .iter()
                        .position(|(_, c, _, _)| link_handles[*c].body == rb)
                    {
                        disp[link.assembly_id()] = q0[k] as Real;
                    }
                }
                mb.apply_displacements(&disp);
                let arm: Vec<(usize, f64)> = mb
                    .links()
                    .filter(|l| !l.is_root())
                    .filter_map(|l| {
                        let rb = l.rigid_body_handle();
                        joint_defs
                            .iter()
                            .position(|(_, c, _, _)| link_handles[*c].body == rb)
                            .map(|k| (l.assembly_id(), armature[k]))
                    })
                    .collect();
                for (dof, a) in arm {
                    mb.armature_mut()[dof] = a as Real;
                }
                mb.forward_kinematics(&world.bodies, true);
                mb.update_rigid_bodies(&mut world.bodies, false);
            }
        }

        self.links = link_names
            .iter()
            .zip(&link_handles)
            .map(|(n, h)| (n.clone(), h.body))
            .collect();
        self.body = link_handles[body_idx].body;
        self.body_colliders = link_handles[body_idx]
            .colliders
            .iter()
            .map(|c| c.handle)
            .collect();
        for (leg, &li) in track_links.iter().enumerate() {
            let Some(c) = link_handles[li].colliders.first() else {
                return Err(Error::Urdf {
                    path: self.robot_cfg.urdf.clone(),
                    message: format!("track link `{}` has no collision shape", link_names[li]),
                });
            };
            let track_cfg = &self.robot_cfg.tracks[&self.robot_cfg.legs[leg]];
            let a = track_cfg.pulley_axis;
            let axis_link = Vector::new(a[0] as Real, a[1] as Real, a[2] as Real);
            let axis_local = track_collider_rot[leg].inverse() * axis_link;
            if let Some(col) = world.colliders.get_mut(c.handle) {
                col.set_active_hooks(ActiveHooks::MODIFY_SOLVER_CONTACTS);
                col.set_friction((self.robot_cfg.track_friction * fs) as Real);
            }
            self.track_colliders[leg] = c.handle;
            self.hooks.belts[leg] = BeltState {
                collider: c.handle,
                axis_local,
                speed: 0.0,
            };
        }
        self.joints = joint_names
            .iter()
            .zip(&joint_defs)
            .map(|(name, (p, c, f1, f2))| {
                let jc = &self.robot_cfg.joints[name];
                JointInfo {
                    name: name.clone(),
                    parent: link_handles[*p].body,
                    child: link_handles[*c].body,
                    frame1: *f1,
                    frame2: *f2,
                    motor: self.robot_cfg.motor(&jc.motor).clone(),
                    kp: jc.kp,
                    kd: jc.kd,
                    ki: jc.ki,
                    integral_limit_nm: jc.integral_limit_nm,
                }
            })
            .collect();
        self.belts = self
            .robot_cfg
            .legs
            .iter()
            .map(|l| {
                let t = self.robot_cfg.tracks[l].clone();
                let m = self.robot_cfg.motor(&t.motor).clone();
                BeltDrive::new(t, m)
            })
            .collect();
        self.world = world;
        // Make collider poses follow the bodies before the first contact query.
        self.world.detect_collisions(&self.hooks, &());
        Ok(())
    }

    /// Joint angle, speed and separation of joint `k` from its two links' poses (works for
    /// both joint models: the angle is the relative rotation about the joint's x axis).
    fn joint_state(&self, k: usize) -> (f64, f64, f64, Vector) {
        let j = &self.joints[k];
        let p = &self.world.bodies[j.parent];
        let c = &self.world.bodies[j.child];
        let w1 = *p.position() * j.frame1;
        let w2 = *c.position() * j.frame2;
        let rel = w1.rotation.inverse() * w2.rotation;
        let q = 2.0 * (rel.x as f64).atan2(rel.w as f64);
        let q = if q > std::f64::consts::PI {
            q - 2.0 * std::f64::consts::PI
        } else if q <= -std::f64::consts::PI {
            q + 2.0 * std::f64::consts::PI
        } else {
            q
        };
        let axis = w1.rotation * Vector::X;
        let qd = (c.angvel() - p.angvel()).dot(axis) as f64;
        let sep = (w1.translation - w2.translation).length() as f64;
        (q, qd, sep, axis)
    }

    /// Torque each joint's motor must hold against the weight of the links beyond it (N·m):
    /// `τ_k = −a_k · Σ_b (c_b − o_k) × m_b g` over the links `b` of joint `k`'s leg from its
    /// child on, with `a_k`, `o_k` the joint's axis and anchor (joints are leg-major, four
    /// per leg, each the parent of the next).
    pub fn gravity_torques(&self) -> [f64; N_JOINTS] {
        let g = Vector::new(0.0, 0.0, -(self.sim_cfg.gravity_m_s2 as Real));
        std::array::from_fn(|k| {
            let j = &self.joints[k];
            let p = &self.world.bodies[j.parent];
            let w1 = *p.position() * j.frame1;
            let axis = w1.rotation * Vector::X;
            let o = w1.translation;
            let leg_end = (k / 4 + 1) * 4;
            let m: Vector = (k..leg_end)
                .map(|b| {
                    let rb = &self.world.bodies[self.joints[b].child];
                    (rb.center_of_mass() - o).cross(g * rb.mass())
                })
                .sum();
            -(m.dot(axis) as f64)
        })
    }

    /// Advance one control period with 16 joint targets (rad) and 4 belt speeds (m/s).
    pub fn step(&mut self, joint_targets: &[f64], track_speeds: &[f64]) -> Result<&State> {
        check_finite("joint_targets", joint_targets, N_JOINTS)?;
        check_finite("track_speeds", track_speeds, N_TRACKS)?;
        if self.finished {
            return Err(Error::invalid(
                "step",
                format!(
                    "the episode has ended ({}); call reset() first",
                    self.state
                        .termination
                        .as_ref()
                        .map(|t| t.to_string())
                        .unwrap_or_default()
                ),
            ));
        }
        self.state.q_target.copy_from_slice(joint_targets);
        for (b, &v) in self.belts.iter_mut().zip(track_speeds) {
            b.command = v;
        }
        let dt = self.sim_cfg.dt_s;
        let (mut e_step, mut e_mech, mut e_heat) = (0.0, 0.0, 0.0);
        let mut max_pen: f64 = 0.0;
        let mut max_sep: f64 = 0.0;
        let mut tau = [0.0; N_JOINTS];
        let mut qd_all = [0.0; N_JOINTS];
        let mut track_tau = [0.0; N_TRACKS];
        let mut track_omega = [0.0; N_TRACKS];
        // Track quantities are reported as means over the control period's physics steps.
        let mut track_tau_sum = [0.0; N_TRACKS];
        let mut forces_sum = [TrackContactForces::default(); N_TRACKS];
        let mut done_substeps = 0usize;
        let mut log = std::mem::take(&mut self.state.actuator_log);
        log.clear();
        for _ in 0..self.sim_cfg.substeps {
            for (_, h) in &self.links {
                let rb = &mut self.world.bodies[*h];
                rb.reset_forces(false);
                rb.reset_torques(false);
            }
            for k in 0..N_JOINTS {
                let (q, qd, sep, axis) = self.joint_state(k);
                max_sep = max_sep.max(sep);
                let j = &self.joints[k];
                // The measured angle is wrapped to (−π, π]; a target beyond a half turn (θ2
                // may go past ±π) is the same pose, so the error is wrapped too.
                let err = crate::robot::kinematics::wrap_angle(self.state.q_target[k] - q);
                let lim = j.integral_limit_nm;
                self.joint_integral[k] =
                    (self.joint_integral[k] + j.ki * err * dt).clamp(-lim, lim);
                let cmd = j.kp * err - j.kd * qd + self.joint_integral[k];
                let t = j.motor.clamp_torque(cmd, qd);
                tau[k] = t;
                qd_all[k] = qd;
                let torque = axis * t as Real;
                let (pa, ch) = (j.parent, j.child);
                self.world.bodies[ch].add_torque(torque, false);
                self.world.bodies[pa].add_torque(-torque, false);
            }
            for i in 0..N_TRACKS {
                // The motor sees the belt speed at the start of the step (like the joints).
                track_omega[i] = self.belts[i].omega();
                track_tau[i] = self.belts[i].advance(dt, &self.track_forces[i]);
                self.hooks.belts[i].speed = self.belts[i].speed as Real;
            }
            let rot = self.world.bodies[self.body].rotation();
            self.hooks.body_left = rot * Vector::Y;
            self.world.step_with_events(&self.hooks, &());
            let body = &self.world.bodies[self.body];
            let v = body.linvel();
            let p = body.translation();
            let sample = self.meter.record(
                dt,
                &tau,
                &qd_all,
                &track_tau,
                &track_omega,
                [v.x as f64, v.y as f64],
                [p.x as f64, p.y as f64],
            );
            if self.log_actuators {
                log.extend_from_slice(&tau);
                log.extend_from_slice(&qd_all);
                log.extend_from_slice(&track_tau);
                log.extend_from_slice(&track_omega);
            }
            e_mech += sample.mech_j;
            e_heat += sample.heat_j;
            e_step += sample.mech_j + sample.heat_j;
            let pen = self.read_contacts(dt);
            max_pen = max_pen.max(pen);
            done_substeps += 1;
            for i in 0..N_TRACKS {
                track_tau_sum[i] += track_tau[i];
                let (f, acc) = (&self.track_forces[i], &mut forces_sum[i]);
                acc.load_n += f.load_n;
                acc.normal_n += f.normal_n;
                acc.points += f.points;
                for a in 0..3 {
                    acc.friction_n[a] += f.friction_n[a];
                    acc.normal_vec_n[a] += f.normal_vec_n[a];
                    acc.pressure_moment[a] += f.pressure_moment[a];
                }
            }
            if let Some(t) = self.detect_blowup(max_pen, max_sep) {
                self.state.termination = Some(t);
                self.finished = true;
                break;
            }
        }
        self.state.tau = tau;
        let n = done_substeps.max(1) as f64;
        for i in 0..N_TRACKS {
            self.state.track_tau[i] = track_tau_sum[i] / n;
            let f = &forces_sum[i];
            self.state.track_load_n[i] = f.load_n / n;
            self.state.track_normal_n[i] = f.normal_n / n;
            self.state.track_friction_n[i] = f.friction_n.map(|v| v / n);
            self.state.track_force_n[i] =
                std::array::from_fn(|a| (f.friction_n[a] + f.normal_vec_n[a]) / n);
            self.state.track_cop_m[i] = if f.normal_n > 0.0 {
                f.pressure_moment.map(|v| v / f.normal_n)
            } else {
                [0.0; 3]
            };
        }
        self.state.steps += 1;
        self.read_state(e_step, e_mech, e_heat, max_pen, max_sep);
        self.state.actuator_log = log;
        Ok(&self.state)
    }

    /// Read the track loads and contact points of the last physics step; returns the
    /// deepest penetration (m).
    fn read_contacts(&mut self, dt: f64) -> f64 {
        let mut deepest: f64 = 0.0;
        let left = self.hooks.body_left;
        for i in 0..N_TRACKS {
            let mut f = TrackContactForces::default();
            let track = self.track_colliders[i];
            for pair in self.world.narrow_phase.contact_pairs_with(track) {
                accumulate_track_pair(
                    pair,
                    track,
                    &self.world.colliders,
                    self.hooks.belts[i].axis_local,
                    left,
                    dt,
                    &mut f,
                );
            }
            self.track_forces[i] = f;
        }
        for pair in self.world.narrow_phase.contact_pairs() {
            if let Some(r) = pair.rigid() {
                for m in &r.manifolds {
                    for p in &m.points {
                        deepest = deepest.max(-(p.dist as f64));
                    }
                }
            }
        }
        deepest
    }

    fn detect_blowup(&self, pen: f64, sep: f64) -> Option<Termination> {
        let cfg = &self.sim_cfg;
        for (name, h) in &self.links {
            let rb = &self.world.bodies[*h];
            let (p, v, w) = (rb.translation(), rb.linvel(), rb.angvel());
            if !(p.is_finite() && v.is_finite() && w.is_finite() && rb.rotation().is_finite()) {
                return Some(Termination::NonFinite { link: name.clone() });
            }
            let speed = v.length() as f64;
            if speed > cfg.max_linear_speed_m_s {
                return Some(Termination::RunawayVelocity {
                    link: name.clone(),
                    speed,
                });
            }
            let spin = w.length() as f64;
            if spin > cfg.max_angular_speed_rad_s {
                return Some(Termination::RunawayVelocity {
                    link: name.clone(),
                    speed: spin,
                });
            }
        }
        for (i, (belt, f)) in self.belts.iter().zip(&self.track_forces).enumerate() {
            // The belt speeds are integrated outside rapier: a belt (or the contact loads it
            // reads back) can diverge while every rigid body is still finite.
            let finite = belt.speed.is_finite()
                && belt.torque.is_finite()
                && f.load_n.is_finite()
                && f.normal_n.is_finite()
                && f.friction_n.iter().all(|v| v.is_finite());
            let name = || format!("{} track belt", self.robot_cfg.legs[i]);
            if !finite {
                return Some(Termination::NonFinite { link: name() });
            }
            if belt.speed.abs() > cfg.max_linear_speed_m_s {
                return Some(Termination::RunawayVelocity {
                    link: name(),
                    speed: belt.speed.abs(),
                });
            }
        }
        if pen > cfg.max_penetration_m {
            return Some(Termination::DeepPenetration { depth_m: pen });
        }
        if sep > cfg.max_joint_separation_m {
            let (k, s) = (0..N_JOINTS)
                .map(|k| (k, self.joint_state(k).2))
                .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
            return Some(Termination::JointSeparation {
                joint: self.joints[k].name.clone(),
                separation_m: s,
            });
        }
        None
    }

    fn read_state(&mut self, e_step: f64, e_mech: f64, e_heat: f64, max_pen: f64, max_sep: f64) {
        let mut s = std::mem::take(&mut self.state);
        s.time_s = self.meter.elapsed_s();
        for k in 0..N_JOINTS {
            let (q, qd, _, _) = self.joint_state(k);
            s.q[k] = q;
            s.qd[k] = qd;
        }
        s.gravity_torque_nm = self.gravity_torques();
        for i in 0..N_TRACKS {
            s.track_speed[i] = self.belts[i].speed;
            s.track_command[i] = self.belts[i].command;
            s.track_omega[i] = self.belts[i].omega();
        }
        let body = &self.world.bodies[self.body];
        let pos = body.translation();
        let rot = body.rotation();
        s.body_pos = v3(pos);
        s.body_quat = [rot.w as f64, rot.x as f64, rot.y as f64, rot.z as f64];
        s.body_linvel = v3(body.linvel());
        s.body_angvel = v3(body.angvel());
        s.gravity_body = v3(rot.inverse() * Vector::new(0.0, 0.0, -1.0));

        // Centre of mass of all links.
        let mut m_sum = 0.0;
        let mut com = [0.0; 3];
        for (_, h) in &self.links {
            let rb = &self.world.bodies[*h];
            let m = rb.mass() as f64;
            let c = v3(rb.center_of_mass());
            m_sum += m;
            for a in 0..3 {
                com[a] += m * c[a];
            }
        }
        for c in &mut com {
            *c /= m_sum;
        }
        s.com = com;

        // Track-terrain contacts (support polygon) and body/link-terrain contact flags.
        s.contact_points.clear();
        s.contact_legs.clear();
        s.track_contact = [false; N_TRACKS];
        s.body_contact = false;
        s.link_contact = false;
        let tracks = self.track_colliders;
        for pair in self.world.narrow_phase.contact_pairs() {
            let Some(r) = pair.rigid() else { continue };
            let touching = r
                .manifolds
                .iter()
                .any(|m| m.points.iter().any(|p| p.dist <= 0.002));
            if !touching {
                continue;
            }
            let (c1, c2) = (pair.collider1, pair.collider2);
            // Terrain colliders are attached to no body; every robot collider is.
            let is_robot = |c: ColliderHandle| {
                self.world
                    .colliders
                    .get(c)
                    .is_some_and(|c| c.parent().is_some())
            };
            let (robot_c, first) = if is_robot(c1) && !is_robot(c2) {
                (c1, true)
            } else if is_robot(c2) && !is_robot(c1) {
                (c2, false)
            } else {
                continue;
            };
            if let Some(leg) = tracks.iter().position(|&t| t == robot_c) {
                s.track_contact[leg] = true;
                let col = &self.world.colliders[robot_c];
                let other = &self.world.colliders[if first { c2 } else { c1 }];
                let c1_pose = if first {
                    *col.position()
                } else {
                    *other.position()
                };
                for m in &r.manifolds {
                    for p in &m.points {
                        if p.dist <= 0.002 {
                            s.contact_points
                                .push(v3(c1_pose.transform_point(p.local_p1)));
                            s.contact_legs.push(leg);
                        }
                    }
                }
            } else if self.body_colliders.contains(&robot_c) {
                s.body_contact = true;
            } else {
                s.link_contact = true;
            }
        }
        let pts: Vec<[f64; 2]> = s.contact_points.iter().map(|p| [p[0], p[1]]).collect();
        s.stability_margin_m = stability_margin([com[0], com[1]], &pts);

        // Height scan along the body's heading.
        let fwd = rot * Vector::X;
        let yaw = (fwd.y as f64).atan2(fwd.x as f64);
        let n = self.sim_cfg.scan_forward_m.len() * self.sim_cfg.scan_lateral_m.len();
        s.height_scan.resize(n, 0.0);
        self.terrain.scan(
            s.body_pos[0],
            s.body_pos[1],
            yaw,
            &self.sim_cfg.scan_forward_m,
            &self.sim_cfg.scan_lateral_m,
            &mut s.height_scan,
        );
        s.height_above_terrain_m =
            s.body_pos[2] - self.terrain.height_at(s.body_pos[0], s.body_pos[1]);
        s.max_penetration_m = max_pen;
        s.max_joint_separation_m = max_sep;

        // Energy counters.
        let m = &self.meter;
        let e = &mut s.energy;
        for (k, a) in m.joints().iter().enumerate() {
            e.joint_mech_j[k] = a.mech_j;
            e.joint_heat_j[k] = a.heat_j;
        }
        for (i, a) in m.tracks().iter().enumerate() {
            e.track_mech_j[i] = a.mech_j;
            e.track_heat_j[i] = a.heat_j;
        }
        e.leg_j = m.legs_j();
        e.total_j = m.total_j();
        e.mech_j = m.mech_j();
        e.heat_j = m.heat_j();
        e.distance_m = m.distance_m();
        e.displacement_m = m.displacement_m();
        e.energy_per_m = m.energy_per_distance().unwrap_or(f64::NAN);
        e.energy_per_displacement_m = m.energy_per_displacement().unwrap_or(f64::NAN);
        e.step_j = e_step;
        e.step_mech_j = e_mech;
        e.step_heat_j = e_heat;
        self.state = s;
    }
}

/// Check that each belt's speed, integrated explicitly every physics step, cannot diverge:
/// its speed loop and its viscous drag each act as a gain `g·dt/m` on the speed error, and
/// explicit Euler stays bounded only while that is at most 2.
fn check_belt_steps(robot: &RobotConfig, sim: &SimConfig) -> Result<()> {
    for leg in &robot.legs {
        let t = &robot.tracks[leg];
        let gain = t.speed_kp_n_s_per_m.max(t.viscous_n_s_per_m);
        let ratio = gain * sim.dt_s / t.belt_mass_kg;
        if ratio.is_nan() || ratio > 2.0 {
            return Err(Error::config(
                &robot.source_name,
                format!("tracks.{leg}.belt_mass_kg"),
                format!(
                    "{} kg is too light for the physics step dt_s {} s: max(speed_kp_n_s_per_m, \
                     viscous_n_s_per_m) x dt_s / belt_mass_kg is {ratio:.3}, and above 2 the \
                     belt speed diverges; allowed: belt_mass_kg >= {:.4} kg",
                    t.belt_mass_kg,
                    sim.dt_s,
                    gain * sim.dt_s / 2.0
                ),
            ));
        }
    }
    Ok(())
}

/// Check that the URDF has what the robot config names, with positive masses.
fn validate_urdf(urdf: &urdf_rs::Robot, cfg: &RobotConfig, path: &str) -> Result<()> {
    let err = |m: String| Error::Urdf {
        path: path.to_string(),
        message: m,
    };
    for l in &urdf.links {
        let m = l.inertial.mass.value;
        if !(m.is_finite() && m > 0.0) {
            return Err(err(format!(
                "link `{}`: field `inertial.mass` must be > 0, got {m}",
                l.name
            )));
        }
    }
    if !urdf.links.iter().any(|l| l.name == cfg.body_link) {
        return Err(err(format!("missing body link `{}`", cfg.body_link)));
    }
    for name in cfg.joint_names() {
        let Some(j) = urdf.joints.iter().find(|j| j.name == name) else {
            return Err(err(format!(
                "missing joint `{name}` (named in {})",
                cfg.source_name
            )));
        };
        if !matches!(
            j.joint_type,
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous
        ) {
            return Err(err(format!("joint `{name}` must be revolute")));
        }
    }
    for (leg, t) in &cfg.tracks {
        let Some(l) = urdf.links.iter().find(|l| l.name == t.link) else {
            return Err(err(format!("missing track link `{}` of leg {leg}", t.link)));
        };
        if l.collision.is_empty() {
            return Err(err(format!(
                "track link `{}` has no collision shape",
                t.link
            )));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn sim() -> Simulation {
        Simulation::from_config_dir(concat!(env!("CARGO_MANIFEST_DIR"), "/../configs")).unwrap()
    }

    #[test]
    fn a_diverging_belt_ends_the_episode() {
        let mut s = sim();
        let q = s.state().q_target;
        s.belts[1].speed = f64::NAN;
        let out = s.step(&q, &[0.0; N_TRACKS]).unwrap();
        let t = out
            .termination
            .clone()
            .expect("a NaN belt speed ends the episode");
        assert_eq!(t.kind(), "non_finite");
        assert!(t.to_string().contains("fr track belt"), "{t}");

        s.reset(0, None).unwrap();
        s.belts[2].speed = 1e3;
        s.belts[2].command = 1e3;
        let out = s.step(&q, &[0.0; N_TRACKS]).unwrap();
        let t = out
            .termination
            .clone()
            .expect("a runaway belt ends the episode");
        assert_eq!(t.kind(), "runaway_velocity");
    }

    #[test]
    fn a_belt_too_light_for_the_physics_step_is_a_config_error() {
        let mut s = sim();
        let mut robot = s.robot_config().clone();
        robot.tracks.get_mut("fl").unwrap().belt_mass_kg = 0.5;
        let e = Simulation::new(robot, SimConfig::default())
            .err()
            .expect("refused");
        assert!(e.to_string().contains("tracks.fl.belt_mass_kg"), "{e}");
        // The default belt at the largest physics step still passes.
        let cfg = SimConfig {
            dt_s: 0.02,
            ..SimConfig::default()
        };
        s.reset(0, Some(cfg)).unwrap();
    }
}
