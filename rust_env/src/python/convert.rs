//! Conversions between the core's types and Python objects: state dicts out, float64
//! vectors and config mappings in.

use numpy::{PyArray1, PyArrayMethods, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyString};

use crate::physics::sim::EnergyState;
use crate::{Error, State};

use super::errors::{to_py_err, ErrorKind};

/// An (n, 3) float64 array from n rows of 3.
pub(super) fn rows3<'py>(
    py: Python<'py>,
    rows: &[[f64; 3]],
) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let flat: Vec<f64> = rows.iter().flatten().copied().collect();
    PyArray1::from_vec(py, flat).reshape([rows.len(), 3])
}

fn arr<'py>(py: Python<'py>, v: &[f64]) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_slice(py, v)
}

/// The energy counters as a dict of floats and float64 arrays.
pub fn energy_dict<'py>(py: Python<'py>, e: &EnergyState) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("total_j", e.total_j)?;
    d.set_item("mech_j", e.mech_j)?;
    d.set_item("heat_j", e.heat_j)?;
    d.set_item("joint_mech_j", arr(py, &e.joint_mech_j))?;
    d.set_item("joint_heat_j", arr(py, &e.joint_heat_j))?;
    d.set_item("track_mech_j", arr(py, &e.track_mech_j))?;
    d.set_item("track_heat_j", arr(py, &e.track_heat_j))?;
    d.set_item("leg_j", arr(py, &e.leg_j))?;
    d.set_item("distance_m", e.distance_m)?;
    d.set_item("displacement_m", e.displacement_m)?;
    d.set_item("energy_per_m", e.energy_per_m)?;
    d.set_item("energy_per_displacement_m", e.energy_per_displacement_m)?;
    d.set_item("step_j", e.step_j)?;
    d.set_item("step_mech_j", e.step_mech_j)?;
    d.set_item("step_heat_j", e.step_heat_j)?;
    Ok(d)
}

/// A step's state as a dict: NumPy arrays for every array field, `termination` None or
/// `{"kind": str, "message": str}`.
pub fn state_dict<'py>(py: Python<'py>, s: &State) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    d.set_item("time_s", s.time_s)?;
    d.set_item("steps", s.steps)?;
    d.set_item("q", arr(py, &s.q))?;
    d.set_item("qd", arr(py, &s.qd))?;
    d.set_item("tau", arr(py, &s.tau))?;
    d.set_item("q_target", arr(py, &s.q_target))?;
    d.set_item("gravity_torque_nm", arr(py, &s.gravity_torque_nm))?;
    d.set_item("track_speed", arr(py, &s.track_speed))?;
    d.set_item("track_command", arr(py, &s.track_command))?;
    d.set_item("track_tau", arr(py, &s.track_tau))?;
    d.set_item("track_omega", arr(py, &s.track_omega))?;
    d.set_item("track_load_n", arr(py, &s.track_load_n))?;
    d.set_item("track_normal_n", arr(py, &s.track_normal_n))?;
    d.set_item("track_friction_n", rows3(py, &s.track_friction_n)?)?;
    d.set_item("track_force_n", rows3(py, &s.track_force_n)?)?;
    d.set_item("track_cop_m", rows3(py, &s.track_cop_m)?)?;
    d.set_item("track_contact", PyArray1::from_slice(py, &s.track_contact))?;
    d.set_item("contact_points", rows3(py, &s.contact_points)?)?;
    let legs: Vec<i64> = s.contact_legs.iter().map(|&l| l as i64).collect();
    d.set_item("contact_legs", PyArray1::from_vec(py, legs))?;
    d.set_item("body_pos", arr(py, &s.body_pos))?;
    d.set_item("body_quat", arr(py, &s.body_quat))?;
    d.set_item("body_linvel", arr(py, &s.body_linvel))?;
    d.set_item("body_angvel", arr(py, &s.body_angvel))?;
    d.set_item("gravity_body", arr(py, &s.gravity_body))?;
    d.set_item("com", arr(py, &s.com))?;
    d.set_item("stability_margin_m", s.stability_margin_m)?;
    d.set_item("body_contact", s.body_contact)?;
    d.set_item("link_contact", s.link_contact)?;
    d.set_item("max_penetration_m", s.max_penetration_m)?;
    d.set_item("max_joint_separation_m", s.max_joint_separation_m)?;
    d.set_item("height_scan", arr(py, &s.height_scan))?;
    d.set_item("height_above_terrain_m", s.height_above_terrain_m)?;
    d.set_item("energy", energy_dict(py, &s.energy)?)?;
    match &s.termination {
        None => d.set_item("termination", py.None())?,
        Some(t) => {
            let td = PyDict::new(py);
            td.set_item("kind", t.kind())?;
            td.set_item("message", t.to_string())?;
            d.set_item("termination", td)?;
        }
    }
    Ok(d)
}

/// Convert an array-like to a contiguous 1-D float64 vector (`numpy.ascontiguousarray(x,
/// dtype=float64)`); anything else is an `InvalidInputError` naming `name`. Length and
/// finiteness are checked by the core.
pub fn f64_vector(py: Python<'_>, x: &Bound<'_, PyAny>, name: &str) -> PyResult<Vec<f64>> {
    let fast = x.cast::<PyArray1<f64>>().ok().and_then(|a| {
        a.try_readonly()
            .ok()
            .and_then(|r| r.as_slice().ok().map(<[f64]>::to_vec))
    });
    if let Some(v) = fast {
        return Ok(v);
    }
    let np = py.import("numpy")?;
    let converted = np
        .getattr("ascontiguousarray")?
        .call1((x, np.getattr("float64")?))
        .map_err(|e| {
            ErrorKind::InvalidInput.err(
                py,
                format!("invalid input `{name}`: cannot convert to a float64 array: {e}"),
            )
        })?;
    let shape: Vec<usize> = converted.getattr("shape")?.extract()?;
    let a = converted.cast_into::<PyArray1<f64>>().map_err(|_| {
        to_py_err(
            py,
            Error::invalid(name, format!("expected a 1-D array, got shape {shape:?}")),
        )
    })?;
    let v = a.readonly().as_slice().map(<[f64]>::to_vec).map_err(|e| {
        to_py_err(
            py,
            Error::invalid(name, format!("cannot read the array: {e}")),
        )
    })?;
    debug_assert_eq!(a.len(), v.len());
    Ok(v)
}

/// A `sim_config` argument (mapping, YAML/JSON text or None) as a YAML mapping of overrides.
/// A mapping is turned into JSON text with `json.dumps` (JSON is YAML).
pub fn overrides(
    py: Python<'_>,
    sim_config: Option<&Bound<'_, PyAny>>,
) -> PyResult<serde_yaml::Mapping> {
    let Some(obj) = sim_config.filter(|o| !o.is_none()) else {
        return Ok(serde_yaml::Mapping::new());
    };
    let text: String = if let Ok(s) = obj.cast::<PyString>() {
        s.to_str()?.to_owned()
    } else if obj.is_instance(&py.import("collections.abc")?.getattr("Mapping")?)? {
        let as_dict = py.import("builtins")?.getattr("dict")?.call1((obj,))?;
        py.import("json")?
            .getattr("dumps")?
            .call1((as_dict,))
            .map_err(|e| {
                ErrorKind::Config.err(
                    py,
                    format!("config error in sim_config: not convertible to JSON: {e}"),
                )
            })?
            .extract()?
    } else {
        return Err(pyo3::exceptions::PyTypeError::new_err(format!(
            "sim_config must be a mapping, a YAML/JSON string or None, got {}",
            obj.get_type().name()?
        )));
    };
    yaml_mapping(&text, "sim_config").map_err(|e| to_py_err(py, e))
}

/// Parse YAML text that must be a mapping (or empty).
pub fn yaml_mapping(text: &str, source_name: &str) -> crate::Result<serde_yaml::Mapping> {
    let v: serde_yaml::Value = serde_yaml::from_str(text)
        .map_err(|e| Error::config(source_name, "(document)", e.to_string()))?;
    match v {
        serde_yaml::Value::Null => Ok(serde_yaml::Mapping::new()),
        serde_yaml::Value::Mapping(m) => Ok(m),
        other => Err(Error::config(
            source_name,
            "(document)",
            format!("expected a mapping of sim config keys, got {other:?}"),
        )),
    }
}
