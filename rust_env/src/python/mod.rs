//! Python bindings: the extension module `cricket_gym._core` (feature `python`).
//!
//! One class, [`PySimulation`] (Python `Simulation`), the scripted runs of [`scripted`]
//! (`run_climb`, `run_roll`), and the exception tree of [`errors`]. Every core call runs
//! with the GIL released and inside `catch_unwind`, so a Rust panic surfaces as
//! `CricketGymError("internal error: ...")` instead of aborting.

mod convert;
mod envs;
mod errors;
mod scripted;

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::PathBuf;

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use crate::{RobotConfig, SimConfig, N_JOINTS, N_TRACKS};

use convert::{f64_vector, overrides, state_dict, yaml_mapping};
use errors::{panic_err, to_py_err, ErrorKind};

/// Run a core call with the GIL released, turning core errors and panics into exceptions.
fn guarded<T, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce() -> crate::Result<T> + Send,
{
    match py.detach(|| catch_unwind(AssertUnwindSafe(f))) {
        Ok(Ok(v)) => Ok(v),
        Ok(Err(e)) => Err(to_py_err(py, e)),
        Err(payload) => Err(panic_err(py, payload.as_ref())),
    }
}

/// Overlay `over` on `base` key by key and parse the result as a [`SimConfig`].
fn merged_sim_config(
    base: &serde_yaml::Mapping,
    over: &serde_yaml::Mapping,
    source_name: &str,
) -> crate::Result<SimConfig> {
    let mut m = base.clone();
    for (k, v) in over {
        m.insert(k.clone(), v.clone());
    }
    let text = serde_yaml::to_string(&m)
        .map_err(|e| crate::Error::config(source_name, "(document)", e.to_string()))?;
    SimConfig::from_yaml(&text, source_name).map_err(|e| match e {
        // serde_yaml's "at line L column C" points into the merged text, not a user file.
        crate::Error::Config {
            source_name,
            field,
            message,
        } => crate::Error::Config {
            source_name,
            field,
            message: strip_location(&message).to_string(),
        },
        other => other,
    })
}

/// `message` without a trailing " at line L column C".
fn strip_location(message: &str) -> &str {
    let Some(i) = message.rfind(" at line ") else {
        return message;
    };
    let rest = &message[i + " at line ".len()..];
    let mut parts = rest.split(" column ");
    match (parts.next(), parts.next(), parts.next()) {
        (Some(l), Some(c), None)
            if !l.is_empty()
                && !c.is_empty()
                && l.bytes().all(|b| b.is_ascii_digit())
                && c.bytes().all(|b| b.is_ascii_digit()) =>
        {
            &message[..i]
        }
        _ => message,
    }
}

/// The simulated Cricket robot on its terrain.
///
/// `Simulation(config_dir=None, robot_yaml=None, sim_config=None)` loads the robot from
/// `robot_yaml` (default `config_dir/robot/cricket.yaml`) and the simulation config from
/// `config_dir/sim.yaml` (built-in defaults without `config_dir`), with `sim_config`
/// (a mapping or YAML/JSON text) replacing its values key by key. One of `config_dir` and
/// `robot_yaml` is required. Unknown keys and bad values raise `ConfigError` naming the
/// field. The simulation starts reset with seed 0.
#[pyclass(module = "cricket_gym._core", name = "Simulation", subclass)]
pub struct PySimulation {
    inner: crate::Simulation,
    /// The construction-time sim config (sim.yaml with the constructor's overrides).
    base_sim: serde_yaml::Mapping,
    /// Set after a caught panic in `step`: the world may be inconsistent until `reset`.
    poisoned: bool,
}

#[pymethods]
impl PySimulation {
    #[new]
    #[pyo3(signature = (config_dir=None, robot_yaml=None, sim_config=None))]
    fn new(
        py: Python<'_>,
        config_dir: Option<PathBuf>,
        robot_yaml: Option<PathBuf>,
        sim_config: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let robot_path = match (&robot_yaml, &config_dir) {
            (Some(p), _) => p.clone(),
            (None, Some(d)) => d.join("robot").join("cricket.yaml"),
            (None, None) => {
                return Err(ErrorKind::Config.err(
                    py,
                    "config error in Simulation(): field `config_dir`: \
                     pass config_dir or robot_yaml",
                ))
            }
        };
        let (base, mut source) = match &config_dir {
            Some(d) => {
                let path = d.join("sim.yaml");
                let text = std::fs::read_to_string(&path).map_err(|e| {
                    to_py_err(
                        py,
                        crate::Error::Io {
                            path: path.display().to_string(),
                            message: e.to_string(),
                        },
                    )
                })?;
                let name = path.display().to_string();
                (
                    yaml_mapping(&text, &name).map_err(|e| to_py_err(py, e))?,
                    name,
                )
            }
            None => (serde_yaml::Mapping::new(), "defaults".to_string()),
        };
        let over = overrides(py, sim_config)?;
        if !over.is_empty() {
            source.push_str(" + sim_config");
        }
        let sim_cfg = merged_sim_config(&base, &over, &source).map_err(|e| to_py_err(py, e))?;
        let base_sim = match serde_yaml::to_value(&sim_cfg) {
            Ok(serde_yaml::Value::Mapping(m)) => m,
            _ => return Err(ErrorKind::Base.err(py, "internal error: cannot serialise SimConfig")),
        };
        let inner = guarded(py, move || {
            let robot = RobotConfig::from_file(&robot_path)?;
            crate::Simulation::new(robot, sim_cfg)
        })?;
        Ok(PySimulation {
            inner,
            base_sim,
            poisoned: false,
        })
    }

    /// Start a new episode and return its first state (see `step` for the keys).
    ///
    /// `seed` draws the course terrain and the initial joint noise. `sim_config` (a mapping
    /// or YAML/JSON text) replaces the construction-time sim config key by key for this and
    /// later episodes; None keeps the config in force.
    #[pyo3(signature = (seed=None, sim_config=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        seed: Option<&Bound<'py, PyAny>>,
        sim_config: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyDict>> {
        // A seed outside u64 is a typed error naming it, not pyo3's OverflowError.
        let seed: u64 = match seed {
            None => 0,
            Some(s) => s.extract().map_err(|_| {
                to_py_err(
                    py,
                    crate::Error::invalid(
                        "seed",
                        format!("must be an integer in [0, 2**64), got {s}"),
                    ),
                )
            })?,
        };
        let cfg = match sim_config.filter(|o| !o.is_none()) {
            None => None,
            Some(_) => {
                let over = overrides(py, sim_config)?;
                Some(
                    merged_sim_config(&self.base_sim, &over, "reset(sim_config)")
                        .map_err(|e| to_py_err(py, e))?,
                )
            }
        };
        let inner = &mut self.inner;
        guarded(py, move || inner.reset(seed, cfg).map(|_| ()))?;
        self.poisoned = false;
        state_dict(py, self.inner.state())
    }

    /// Advance one control period and return the state.
    ///
    /// `joint_targets`: 16 joint angle targets (rad), in `joint_names` order;
    /// `track_speeds`: 4 belt speeds (m/s), legs fl, fr, rl, rr. Any array-like convertible
    /// to a 1-D float64 array is accepted; a wrong length, NaN or infinity raises
    /// `InvalidInputError` naming the argument. Stepping after a termination raises
    /// `InvalidInputError` until `reset`.
    ///
    /// The dict holds: time_s, steps, q, qd, tau, q_target, gravity_torque_nm, track_speed, track_command,
    /// track_tau, track_omega, track_load_n, track_normal_n, track_friction_n (4×3),
    /// track_force_n (4×3, normal plus friction), track_cop_m (4×3, centre of pressure, zeros
    /// for an unloaded track), track_contact (bool array), contact_points (N x 3), body_pos, body_quat (w, x, y, z), body_linvel, body_angvel,
    /// gravity_body, com, stability_margin_m, body_contact, link_contact, max_penetration_m,
    /// max_joint_separation_m, height_scan, height_above_terrain_m, energy (dict) and
    /// termination (None or {"kind": str, "message": str}).
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        joint_targets: &Bound<'py, PyAny>,
        track_speeds: &Bound<'py, PyAny>,
    ) -> PyResult<Bound<'py, PyDict>> {
        let q = f64_vector(py, joint_targets, "joint_targets")?;
        let v = f64_vector(py, track_speeds, "track_speeds")?;
        if self.poisoned {
            return Err(ErrorKind::Base.err(
                py,
                "internal error: the simulation is undefined after an earlier internal \
                 error; call reset()",
            ));
        }
        let inner = &mut self.inner;
        let r = guarded(py, move || inner.step(&q, &v).map(|_| ()));
        if let Err(e) = &r {
            if e.is_instance(py, ErrorKind::Base.type_object(py)?)
                && !e.is_instance(py, ErrorKind::InvalidInput.type_object(py)?)
            {
                self.poisoned = true;
            }
        }
        r?;
        state_dict(py, self.inner.state())
    }

    /// The state after the last reset or step (the dict `step` returns).
    fn state<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        state_dict(py, self.inner.state())
    }

    /// Names of the 16 joints in API order (leg-major: fl_joint1..4, fr, rl, rr).
    #[getter]
    fn joint_names(&self) -> Vec<String> {
        self.inner.joint_names()
    }

    /// Physics time step (s).
    #[getter]
    fn dt_s(&self) -> f64 {
        self.inner.sim_config().dt_s
    }

    /// Simulated seconds per `step()` call (dt_s x substeps).
    #[getter]
    fn control_period_s(&self) -> f64 {
        self.inner.sim_config().control_period_s()
    }

    /// Number of leg joints (16).
    #[getter]
    fn n_joints(&self) -> usize {
        N_JOINTS
    }

    /// Number of tracks (4).
    #[getter]
    fn n_tracks(&self) -> usize {
        N_TRACKS
    }

    /// Track height h_t (m): the unit of stair rises.
    #[getter]
    fn h_t_m(&self) -> f64 {
        self.inner.robot_config().h_t_m
    }

    /// World poses of every URDF link: a list of (name, position (3,), quaternion (4,) as
    /// w, x, y, z).
    fn link_poses<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let items = self.inner.link_poses().into_iter().map(|(name, p)| {
            let t = p.translation;
            let r = p.rotation;
            let pos = [f64::from(t.x), f64::from(t.y), f64::from(t.z)];
            let quat = [
                f64::from(r.w),
                f64::from(r.x),
                f64::from(r.y),
                f64::from(r.z),
            ];
            (
                name,
                PyArray1::from_slice(py, &pos),
                PyArray1::from_slice(py, &quat),
            )
        });
        PyList::new(py, items)
    }

    /// The terrain's boxes (besides the floor): a list of dicts with "min" (3,), "max" (3,)
    /// corners (world, m) and "friction".
    fn terrain_boxes<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        let list = PyList::empty(py);
        for b in &self.inner.terrain().boxes {
            let d = PyDict::new(py);
            d.set_item("min", PyArray1::from_slice(py, &b.min))?;
            d.set_item("max", PyArray1::from_slice(py, &b.max))?;
            d.set_item("friction", b.friction)?;
            list.append(d)?;
        }
        Ok(list)
    }

    /// (K_t, R_a) of the 16 joint motors, then the 4 track motors, as the energy meter uses
    /// them (eqs. 5-6).
    fn motor_constants(&self) -> Vec<(f64, f64)> {
        self.inner.motor_constants()
    }

    /// The sim config in force, as YAML text (parseable by `sim_config=`).
    fn sim_config_yaml(&self, py: Python<'_>) -> PyResult<String> {
        serde_yaml::to_string(self.inner.sim_config())
            .map_err(|e| ErrorKind::Base.err(py, format!("internal error: {e}")))
    }

    fn __repr__(&self) -> String {
        let s = self.inner.state();
        format!(
            "Simulation(terrain={}, t={:.3} s, steps={})",
            self.inner.terrain().kind_name,
            s.time_s,
            s.steps
        )
    }
}

/// cricket-gym's simulation core: a leg-tracked quadruped (the Cricket) on stairs,
/// simulated with rapier3d, with the paper's motor energy model.
/// Test hook: panics inside the same guard every core call uses, so the test suite can check
/// that a Rust panic reaches Python as `CricketGymError`, never as an abort.
#[pyfunction]
fn _panic_for_test(py: Python<'_>) -> PyResult<()> {
    guarded(py, || -> crate::Result<()> {
        panic!("deliberate test panic")
    })
}

#[pymodule]
#[pyo3(name = "_core")]
fn _core(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add_class::<PySimulation>()?;
    m.add_function(wrap_pyfunction!(_panic_for_test, m)?)?;
    scripted::register(m)?;
    envs::register(m)?;
    for k in ErrorKind::ALL {
        m.add(k.name(), k.type_object(py)?)?;
    }
    m.add("N_JOINTS", N_JOINTS)?;
    m.add("N_TRACKS", N_TRACKS)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
