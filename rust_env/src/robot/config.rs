//! What the URDF cannot say about the robot (`configs/robot/cricket.yaml`): DC-motor
//! constants per joint, PD gains, track drives, h_t and the initial posture.
//!
//! Files are YAML read into typed structures that reject unknown keys; every error names the
//! dotted path of the field (through `serde_path_to_error`) and what was expected. Numbers the
//! paper does not give are assumptions, marked as such in the YAML files themselves.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::yaml::{in_closed_range, non_negative, parse_yaml, positive, read_file};

/// Allowed `[low, high]` of a track's `pulley_radius_m` (m).
pub const PULLEY_RADIUS_RANGE_M: (f64, f64) = (1e-3, 1.0);

/// Largest `rolling_resistance` (a fraction of the normal load).
pub const MAX_ROLLING_RESISTANCE: f64 = 1.0;

/// Largest `viscous_n_s_per_m` and `speed_kp_n_s_per_m` (N·s/m at the belt).
pub const MAX_BELT_GAIN_N_S_PER_M: f64 = 1e5;

/// Allowed `[low, high]` of a track's `belt_mass_kg` (kg).
pub const BELT_MASS_RANGE_KG: (f64, f64) = (1e-2, 1e4);

/// Largest `|initial_posture_fl|` entry (rad): one turn.
pub const MAX_POSTURE_RAD: f64 = std::f64::consts::TAU;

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
            for (field, v, (lo, hi), why) in [
                (
                    "pulley_radius_m",
                    t.pulley_radius_m,
                    PULLEY_RADIUS_RANGE_M,
                    "metres; the belt's ω = v / r",
                ),
                (
                    "rolling_resistance",
                    t.rolling_resistance,
                    (0.0, MAX_ROLLING_RESISTANCE),
                    "a fraction of the normal load; real tracks are 0.02-0.05",
                ),
                (
                    "viscous_n_s_per_m",
                    t.viscous_n_s_per_m,
                    (0.0, MAX_BELT_GAIN_N_S_PER_M),
                    "N·s/m at the belt",
                ),
                (
                    "speed_kp_n_s_per_m",
                    t.speed_kp_n_s_per_m,
                    (0.0, MAX_BELT_GAIN_N_S_PER_M),
                    "N per m/s at the belt",
                ),
                (
                    "belt_mass_kg",
                    t.belt_mass_kg,
                    BELT_MASS_RANGE_KG,
                    "kg reflected to the belt; lighter belts make the belt speed diverge",
                ),
            ] {
                in_closed_range(src, &format!("{p}.{field}"), v, lo, hi, why)?;
            }
            positive(
                src,
                &format!("{p}.speed_kp_n_s_per_m"),
                t.speed_kp_n_s_per_m,
            )?;
            let n2: f64 = t.pulley_axis.iter().map(|c| c * c).sum();
            if !(n2.is_finite() && n2 > 1e-12) {
                return Err(Error::config(
                    src,
                    format!("{p}.pulley_axis"),
                    "must be a non-zero finite 3-vector",
                ));
            }
            let Some(signs) = self.posture_sign.get(leg) else {
                return Err(Error::config(src, format!("posture_sign.{leg}"), "missing"));
            };
            if signs.iter().any(|s| *s != 1.0 && *s != -1.0) {
                return Err(Error::config(
                    src,
                    format!("posture_sign.{leg}"),
                    format!(
                        "every sign must be 1 or -1 (it mirrors the front-left posture), got \
                         {signs:?}"
                    ),
                ));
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
        if self
            .initial_posture_fl
            .iter()
            .any(|q| !(q.is_finite() && q.abs() <= MAX_POSTURE_RAD))
        {
            return Err(Error::config(
                src,
                "initial_posture_fl",
                format!(
                    "must be 4 finite angles in [-2π, 2π] rad (one turn either way), got {:?}",
                    self.initial_posture_fl
                ),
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
