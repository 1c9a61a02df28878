//! How the simulation runs (`configs/sim.yaml`): physics step, substeps, joint model,
//! solver settings, terrain, blow-up bounds and the domain-randomisation scales.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::physics::terrain::TerrainKind;
use crate::yaml::{in_closed_range, non_negative, parse_yaml, positive, read_file};

/// Largest `pgs_iterations` and `stabilization_iterations` (per physics step).
pub const MAX_INNER_ITERATIONS: usize = 100;

/// Largest `gravity_m_s2` (m/s²): about 10 g.
pub const MAX_GRAVITY_M_S2: f64 = 100.0;

/// Allowed `[low, high]` of `mass_scale` and `friction_scale`.
pub const SCALE_RANGE: (f64, f64) = (0.1, 10.0);

/// Largest `|start_xy_m|` component (m).
pub const MAX_START_XY_M: f64 = 1e4;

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
        for (field, n) in [
            ("pgs_iterations", self.pgs_iterations),
            ("stabilization_iterations", self.stabilization_iterations),
        ] {
            if n > MAX_INNER_ITERATIONS {
                return Err(Error::config(
                    src,
                    field,
                    format!(
                        "must be in 0..={MAX_INNER_ITERATIONS}, got {n}: each iteration runs \
                         every physics step, so a larger count only slows the step to a halt"
                    ),
                ));
            }
        }
        in_closed_range(
            src,
            "gravity_m_s2",
            self.gravity_m_s2,
            0.0,
            MAX_GRAVITY_M_S2,
            "about 10 g; beyond it the contact and belt loads overflow",
        )?;
        positive(src, "max_linear_speed_m_s", self.max_linear_speed_m_s)?;
        positive(src, "max_angular_speed_rad_s", self.max_angular_speed_rad_s)?;
        positive(src, "max_penetration_m", self.max_penetration_m)?;
        positive(src, "max_joint_separation_m", self.max_joint_separation_m)?;
        for (field, v) in [
            ("mass_scale", self.mass_scale),
            ("friction_scale", self.friction_scale),
        ] {
            in_closed_range(
                src,
                field,
                v,
                SCALE_RANGE.0,
                SCALE_RANGE.1,
                "a relative scale on the nominal robot; far outside it the masses or \
                 frictions leave f32's useful range",
            )?;
        }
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
        if self
            .start_xy_m
            .iter()
            .any(|v| !(v.is_finite() && v.abs() <= MAX_START_XY_M))
        {
            return Err(Error::config(
                src,
                "start_xy_m",
                format!(
                    "must be finite with |x|, |y| <= {MAX_START_XY_M} m, got {:?}: the physics \
                     runs in f32, whose resolution there is already about 1 mm",
                    self.start_xy_m
                ),
            ));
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
