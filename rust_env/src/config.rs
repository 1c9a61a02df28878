//! Configuration: what the URDF cannot say about the robot (`configs/robot/cricket.yaml`)
//! and how the simulation runs (`configs/sim.yaml`).
//!
//! Files are YAML read into typed structures that reject unknown keys; every error names the
//! dotted path of the field (through `serde_path_to_error`) and what was expected. Numbers the
//! paper does not give are assumptions, marked as such in the YAML files themselves.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::de::DeserializeOwned;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::terrain::TerrainKind;

/// A DC motor model, with gearing folded in (joint-side constants, SI units).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotorModel {
    /// Torque constant K_t (N·m/A), eq. 5.
    pub k_t: f64,
    /// Back-emf constant K_emf (V·s/rad), eq. 4.
    pub k_emf: f64,
    /// Armature resistance R_a (ohm), eq. 3.
    pub r_a: f64,
    /// Supply voltage U (V): bounds the armature voltage, so the torque-speed line.
    pub supply_v: f64,
    /// Continuous torque limit (N·m) applied after the torque-speed line.
    pub torque_limit_nm: f64,
    /// Rotor inertia reflected through the gearbox (kg·m², joint side): MuJoCo's `armature`.
    #[serde(default)]
    pub armature_kg_m2: f64,
}

impl MotorModel {
    /// The torque range the motor can deliver at joint speed `omega` (rad/s): the DC
    /// torque-speed line τ = K_t·(±U − K_emf·ω)/R_a (eqs. 4-5), cut at ±`torque_limit_nm`.
    pub fn torque_bounds(&self, omega: f64) -> (f64, f64) {
        let emf = self.k_emf * omega;
        let hi = self.k_t * (self.supply_v - emf) / self.r_a;
        let lo = self.k_t * (-self.supply_v - emf) / self.r_a;
        (
            lo.max(-self.torque_limit_nm).min(self.torque_limit_nm),
            hi.min(self.torque_limit_nm).max(-self.torque_limit_nm),
        )
    }

    /// Clamp a commanded torque to what the motor can deliver at `omega`.
    pub fn clamp_torque(&self, tau: f64, omega: f64) -> f64 {
        let (lo, hi) = self.torque_bounds(omega);
        tau.clamp(lo, hi)
    }

    fn validate(&self, src: &str, path: &str) -> Result<()> {
        positive(src, &format!("{path}.k_t"), self.k_t)?;
        positive(src, &format!("{path}.k_emf"), self.k_emf)?;
        positive(src, &format!("{path}.r_a"), self.r_a)?;
        positive(src, &format!("{path}.supply_v"), self.supply_v)?;
        positive(
            src,
            &format!("{path}.torque_limit_nm"),
            self.torque_limit_nm,
        )?;
        non_negative(src, &format!("{path}.armature_kg_m2"), self.armature_kg_m2)
    }
}

/// One leg joint: its motor model and PD gains.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointConfig {
    /// Name of an entry of `motor_models`.
    pub motor: String,
    /// Proportional gain (N·m/rad).
    pub kp: f64,
    /// Derivative gain (N·m·s/rad).
    pub kd: f64,
    /// Integral gain (N·m/(rad·s)); 0 (the default) for a plain PD loop. Servo actuators hold
    /// position under a static load; the integral term does that here.
    #[serde(default)]
    pub ki: f64,
    /// Bound on the integral term's torque (N·m, anti-windup).
    #[serde(default)]
    pub integral_limit_nm: f64,
}

/// One track drive: the belt on a leg's last link.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrackConfig {
    /// The URDF link carrying the track.
    pub link: String,
    /// Name of an entry of `motor_models` (the belt motor, constants at the pulley).
    pub motor: String,
    /// Drive pulley radius (m): belt speed v = ω·r.
    pub pulley_radius_m: f64,
    /// Pulley axis in the link frame (unit vector, normalised on load); the belt loops round it.
    pub pulley_axis: [f64; 3],
    /// Internal rolling resistance of belt and idlers, as a fraction of the track's normal load.
    pub rolling_resistance: f64,
    /// Viscous drag of the belt drive (N·s/m at the belt).
    pub viscous_n_s_per_m: f64,
    /// Proportional gain of the belt-speed controller (N per m/s at the belt).
    pub speed_kp_n_s_per_m: f64,
    /// Mass of motor, gearing and belt reflected to the belt (kg): the belt speed's inertia.
    pub belt_mass_kg: f64,
}

/// Everything about the robot that URDF cannot hold (`configs/robot/cricket.yaml`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RobotConfig {
    /// The URDF file, relative to this YAML file.
    pub urdf: String,
    /// Track height h_t (m): the unit of stair rises.
    pub h_t_m: f64,
    /// The body link's name in the URDF.
    pub body_link: String,
    /// Leg names, in the order used everywhere (joint index = leg·4 + j).
    pub legs: Vec<String>,
    /// Named motor models.
    pub motor_models: BTreeMap<String, MotorModel>,
    /// The 16 leg joints by URDF joint name.
    pub joints: BTreeMap<String, JointConfig>,
    /// The four tracks by leg name.
    pub tracks: BTreeMap<String, TrackConfig>,
    /// Starting posture of the front-left leg (rad); the other legs take its mirror image.
    pub initial_posture_fl: [f64; 4],
    /// Sign applied to θ1..θ4 of each leg to mirror the front-left posture (by leg).
    pub posture_sign: BTreeMap<String, [f64; 4]>,
    /// Friction coefficient of the track belts.
    pub track_friction: f64,
    /// Friction coefficient of the other links and the body.
    pub link_friction: f64,
    /// Where the URDF path was resolved from (not read from the file).
    #[serde(skip)]
    pub base_dir: PathBuf,
    /// Which file this came from (for messages).
    #[serde(skip)]
    pub source_name: String,
}

/// Joint model used for the legs inside rapier.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum JointModel {
    /// Reduced-coordinate articulation: joints never separate.
    Multibody,
    /// Impulse-based constraints between free bodies: faster, small separation under load.
    Impulse,
}

/// How the simulation runs (`configs/sim.yaml`); all fields have defaults.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimConfig {
    /// Physics time step (s).
    pub dt_s: f64,
    /// Physics steps per control period (`step()` call).
    pub substeps: usize,
    /// Multibody or impulse joints.
    pub joint_model: JointModel,
    /// rapier's solver iterations (substeps) per physics step.
    pub solver_iterations: usize,
    /// rapier's internal PGS iterations per solver iteration: cheaper than substeps, and what
    /// keeps impulse joints closed (measured: 11 mm → 3.8 mm peak separation from 1 to 2).
    pub pgs_iterations: usize,
    /// rapier's internal stabilization (unbiased relax) iterations per substep. 0 measured
    /// 8 % fewer instructions and less joint play than rapier's default of 1 (callgrind).
    pub stabilization_iterations: usize,
    /// Continuous collision detection. Off by default: at the robot's speeds (a fall from a
    /// step moves about 1 cm per 5 ms step against 5 cm track radii) nothing can tunnel, and
    /// it costs about 3 % of the step (callgrind).
    pub ccd: bool,
    /// Gravity (m/s², along −Z).
    pub gravity_m_s2: f64,
    /// The terrain.
    pub terrain: TerrainKind,
    /// Where the body centre starts (x, y), metres; z is set so the tracks rest on the ground.
    pub start_xy_m: [f64; 2],
    /// Forward offsets of the height scan (m, in the body's heading frame).
    pub scan_forward_m: Vec<f64>,
    /// Lateral offsets of the height scan (m).
    pub scan_lateral_m: Vec<f64>,
    /// A body speed above this (m/s) is a physics blow-up.
    pub max_linear_speed_m_s: f64,
    /// A link angular speed above this (rad/s) is a physics blow-up.
    pub max_angular_speed_rad_s: f64,
    /// A contact penetration deeper than this (m) is a physics blow-up.
    pub max_penetration_m: f64,
    /// A joint separation larger than this (m) is a physics blow-up.
    pub max_joint_separation_m: f64,
    /// Relative scale on every link mass (domain randomisation hook; 1 = nominal).
    pub mass_scale: f64,
    /// Relative scale on every friction coefficient (1 = nominal).
    pub friction_scale: f64,
    /// Uniform noise (± rad) added to the initial posture, drawn from the reset seed.
    pub init_joint_noise_rad: f64,
}

impl Default for SimConfig {
    fn default() -> Self {
        SimConfig {
            dt_s: 0.005,
            substeps: 4,
            joint_model: JointModel::Impulse,
            solver_iterations: 1,
            pgs_iterations: 6,
            stabilization_iterations: 0,
            ccd: false,
            gravity_m_s2: 9.81,
            terrain: TerrainKind::Flat,
            start_xy_m: [0.0, 0.0],
            scan_forward_m: (0..12).map(|i| 0.1 * i as f64).collect(),
            scan_lateral_m: vec![0.0],
            max_linear_speed_m_s: 20.0,
            max_angular_speed_rad_s: 100.0,
            max_penetration_m: 0.05,
            max_joint_separation_m: 0.05,
            mass_scale: 1.0,
            friction_scale: 1.0,
            init_joint_noise_rad: 0.0,
        }
    }
}

/// `v` must be finite and > 0; else a config error naming `field`.
pub(crate) fn positive(src: &str, field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Error::config(
            src,
            field,
            format!("must be a finite number > 0, got {v}"),
        ))
    }
}

/// `v` must be finite and >= 0; else a config error naming `field`.
pub(crate) fn non_negative(src: &str, field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(Error::config(
            src,
            field,
            format!("must be a finite number >= 0, got {v}"),
        ))
    }
}

/// Parse YAML (JSON is YAML too) into `T`, naming the failing field's dotted path.
pub fn parse_yaml<T: DeserializeOwned>(text: &str, source_name: &str) -> Result<T> {
    let de = serde_yaml::Deserializer::from_str(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        Error::config(source_name, path, e.into_inner().to_string())
    })
}

/// `v` must be finite and in `(lo, hi]`; else a config error naming `field`.
pub(crate) fn in_range(src: &str, field: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
    if v.is_finite() && v > lo && v <= hi {
        Ok(())
    } else {
        Err(Error::config(
            src,
            field,
            format!("must be in ({lo}, {hi}], got {v}"),
        ))
    }
}

/// A text file's contents; an I/O error names the path.
pub(crate) fn read_file(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| Error::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}

impl RobotConfig {
    /// Load and validate a robot YAML file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = read_file(path)?;
        let base = path.parent().unwrap_or(Path::new(".")).to_path_buf();
        Self::from_yaml(&text, &path.display().to_string(), base)
    }

    /// Parse and validate robot YAML text; `base_dir` resolves the URDF path.
    pub fn from_yaml(text: &str, source_name: &str, base_dir: PathBuf) -> Result<Self> {
        let mut cfg: RobotConfig = parse_yaml(text, source_name)?;
        cfg.base_dir = base_dir;
        cfg.source_name = source_name.to_string();
        cfg.validate()?;
        for t in cfg.tracks.values_mut() {
            let n =
                (t.pulley_axis[0].powi(2) + t.pulley_axis[1].powi(2) + t.pulley_axis[2].powi(2))
                    .sqrt();
            for c in &mut t.pulley_axis {
                *c /= n;
            }
        }
        Ok(cfg)
    }

    /// The URDF file's path.
    pub fn urdf_path(&self) -> PathBuf {
        self.base_dir.join(&self.urdf)
    }

    /// Check every value: positive masses live in the URDF (checked on load there),
    /// here motors, gains and cross-references.
    pub fn validate(&self) -> Result<()> {
        let src = self.source_name.as_str();
        positive(src, "h_t_m", self.h_t_m)?;
        non_negative(src, "track_friction", self.track_friction)?;
        non_negative(src, "link_friction", self.link_friction)?;
        if self.legs.len() != 4 {
            return Err(Error::config(
                src,
                "legs",
                format!("expected 4 leg names, got {}", self.legs.len()),
            ));
        }
        for leg in &self.legs {
            for j in 1..=4 {
                let name = format!("{leg}_joint{j}");
                if !self.joints.contains_key(&name) {
                    return Err(Error::config(
                        src,
                        format!("joints.{name}"),
                        "missing: every leg needs joint1..joint4",
                    ));
                }
            }
        }
        for (name, m) in &self.motor_models {
            m.validate(src, &format!("motor_models.{name}"))?;
        }
        for (name, j) in &self.joints {
            let p = format!("joints.{name}");
            if !self.motor_models.contains_key(&j.motor) {
                return Err(Error::config(
                    src,
                    format!("{p}.motor"),
                    format!(
                        "unknown motor model `{}`; defined: {:?}",
                        j.motor,
                        self.motor_models.keys().collect::<Vec<_>>()
                    ),
                ));
            }
            positive(src, &format!("{p}.kp"), j.kp)?;
            non_negative(src, &format!("{p}.kd"), j.kd)?;
            non_negative(src, &format!("{p}.ki"), j.ki)?;
            non_negative(src, &format!("{p}.integral_limit_nm"), j.integral_limit_nm)?;
        }
        for leg in &self.legs {
            let Some(t) = self.tracks.get(leg) else {
                return Err(Error::config(
                    src,
                    format!("tracks.{leg}"),
                    "missing: every leg needs a track",
                ));
            };
            let p = format!("tracks.{leg}");
            if !self.motor_models.contains_key(&t.motor) {
                return Err(Error::config(
                    src,
                    format!("{p}.motor"),
                    format!("unknown motor model `{}`", t.motor),
                ));
            }
            positive(src, &format!("{p}.pulley_radius_m"), t.pulley_radius_m)?;
            non_negative(
                src,
                &format!("{p}.rolling_resistance"),
                t.rolling_resistance,
            )?;
            non_negative(src, &format!("{p}.viscous_n_s_per_m"), t.viscous_n_s_per_m)?;
            positive(
                src,
                &format!("{p}.speed_kp_n_s_per_m"),
                t.speed_kp_n_s_per_m,
            )?;
            positive(src, &format!("{p}.belt_mass_kg"), t.belt_mass_kg)?;
            let n2: f64 = t.pulley_axis.iter().map(|c| c * c).sum();
            if !(n2.is_finite() && n2 > 1e-12) {
                return Err(Error::config(
                    src,
                    format!("{p}.pulley_axis"),
                    "must be a non-zero finite 3-vector",
                ));
            }
            if !self.posture_sign.contains_key(leg) {
                return Err(Error::config(src, format!("posture_sign.{leg}"), "missing"));
            }
        }
        if self.joints.len() != 16 {
            return Err(Error::config(
                src,
                "joints",
                format!("expected 16 joints (4 per leg), got {}", self.joints.len()),
            ));
        }
        if self.tracks.len() != 4 {
            return Err(Error::config(
                src,
                "tracks",
                format!("expected one track per leg (4), got {}", self.tracks.len()),
            ));
        }
        if self.initial_posture_fl.iter().any(|q| !q.is_finite()) {
            return Err(Error::config(
                src,
                "initial_posture_fl",
                "must be 4 finite angles (rad)",
            ));
        }
        Ok(())
    }

    /// The 16 joint names in API order (leg-major: fl_joint1..4, fr_joint1..4, ...).
    pub fn joint_names(&self) -> Vec<String> {
        self.legs
            .iter()
            .flat_map(|l| (1..=4).map(move |j| format!("{l}_joint{j}")))
            .collect()
    }

    /// The motor model of a joint or track (validated to exist).
    pub fn motor(&self, name: &str) -> &MotorModel {
        &self.motor_models[name]
    }

    /// The initial posture of all 16 joints: the front-left posture mirrored onto each leg.
    pub fn initial_posture(&self) -> [f64; 16] {
        let mut q = [0.0; 16];
        for (i, leg) in self.legs.iter().enumerate() {
            let s = self.posture_sign[leg];
            for j in 0..4 {
                q[i * 4 + j] = s[j] * self.initial_posture_fl[j];
            }
        }
        q
    }
}

impl SimConfig {
    /// Load and validate a simulation YAML file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        Self::from_yaml(&read_file(path)?, &path.display().to_string())
    }

    /// Parse and validate simulation YAML (or JSON) text.
    pub fn from_yaml(text: &str, source_name: &str) -> Result<Self> {
        let cfg: SimConfig = if text.trim().is_empty() {
            SimConfig::default()
        } else {
            parse_yaml(text, source_name)?
        };
        cfg.validate(source_name)?;
        Ok(cfg)
    }

    /// Check ranges.
    pub fn validate(&self, src: &str) -> Result<()> {
        positive(src, "dt_s", self.dt_s)?;
        if self.dt_s > 0.02 {
            return Err(Error::config(
                src,
                "dt_s",
                format!(
                    "must be at most 0.02 s for a stable PD loop, got {}",
                    self.dt_s
                ),
            ));
        }
        if self.substeps == 0 || self.substeps > 1000 {
            return Err(Error::config(src, "substeps", "must be in 1..=1000"));
        }
        if self.solver_iterations == 0 || self.solver_iterations > 100 {
            return Err(Error::config(
                src,
                "solver_iterations",
                "must be in 1..=100",
            ));
        }
        non_negative(src, "gravity_m_s2", self.gravity_m_s2)?;
        positive(src, "max_linear_speed_m_s", self.max_linear_speed_m_s)?;
        positive(src, "max_angular_speed_rad_s", self.max_angular_speed_rad_s)?;
        positive(src, "max_penetration_m", self.max_penetration_m)?;
        positive(src, "max_joint_separation_m", self.max_joint_separation_m)?;
        positive(src, "mass_scale", self.mass_scale)?;
        positive(src, "friction_scale", self.friction_scale)?;
        non_negative(src, "init_joint_noise_rad", self.init_joint_noise_rad)?;
        if self.init_joint_noise_rad > 0.5 {
            return Err(Error::config(
                src,
                "init_joint_noise_rad",
                format!("must be in [0, 0.5] rad, got {}", self.init_joint_noise_rad),
            ));
        }
        let terrain_check = match &self.terrain {
            TerrainKind::Flat => Ok(()),
            TerrainKind::Stairs(spec) => spec.validate(),
            TerrainKind::Course { spec, .. } => spec.validate(),
        };
        if let Err(e) = terrain_check {
            return Err(match e {
                Error::InvalidInput { name, message } => {
                    Error::config(src, format!("terrain.{name}"), message)
                }
                other => other,
            });
        }
        if self.start_xy_m.iter().any(|v| !v.is_finite()) {
            return Err(Error::config(src, "start_xy_m", "must be finite"));
        }
        if self.scan_forward_m.is_empty() || self.scan_lateral_m.is_empty() {
            return Err(Error::config(
                src,
                "scan_forward_m",
                "the scan needs at least one forward and one lateral offset",
            ));
        }
        if self
            .scan_forward_m
            .iter()
            .chain(&self.scan_lateral_m)
            .any(|v| !v.is_finite())
        {
            return Err(Error::config(
                src,
                "scan_forward_m",
                "offsets must be finite",
            ));
        }
        Ok(())
    }

    /// Simulated seconds per `step()` call.
    pub fn control_period_s(&self) -> f64 {
        self.dt_s * self.substeps as f64
    }
}
