//! `cricket_gym._core.BatchEnv`: N environments of one task stepped in Rust, with the GIL
//! released, writing into NumPy arrays the caller allocated once. The Gymnasium classes
//! and the vector environments of `cricket_gym` are thin layers over it.

use std::path::PathBuf;
use std::sync::Mutex;

use numpy::{PyArray1, PyArrayMethods, PyReadonlyArray2, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};

use super::convert::rows3;
use super::errors::{to_py_err, ErrorKind};
use super::guarded;
use crate::env::{obs_names, ActionSpace, BatchEnv, Info, RenderData, Reset, StepOut, Task};
use crate::physics::sim::ACTUATOR_LOG_WIDTH;

/// N environments of one task (`stairs`, `gait_tune` or `mode_switch`).
///
/// `BatchEnv(task, config_dir, config_docs, n_envs, max_episode_steps=None,
/// auto_reset=False)`: `config_docs` are YAML (or JSON) mappings merged in order over
/// `configs/env/` (nested mappings merged key by key). With `auto_reset`, an episode that ends is reset inside
/// the same `step_into` call and its last observation is in the info under `final_obs`.
#[pyclass(module = "cricket_gym._core", name = "BatchEnv")]
pub struct PyBatchEnv {
    inner: Mutex<Option<BatchEnv>>,
    n: usize,
    obs_dim: usize,
    action: ActionSpace,
    step_s: f64,
    task: Task,
    config_yaml: String,
}

/// The reward, terminated and truncated output arrays of `step_into`.
type StepArrays<'a, 'py> = (
    &'a Bound<'py, numpy::PyArrayDyn<f64>>,
    &'a Bound<'py, numpy::PyArrayDyn<bool>>,
    &'a Bound<'py, numpy::PyArrayDyn<bool>>,
);

fn closed(py: Python<'_>) -> PyErr {
    ErrorKind::InvalidInput.err(py, "invalid input `env`: the environment is closed")
}

fn info_dict<'py>(py: Python<'py>, info: &Info) -> PyResult<Bound<'py, PyDict>> {
    let d = PyDict::new(py);
    for (k, v) in &info.values {
        d.set_item(*k, *v)?;
    }
    for (k, v) in &info.flags {
        d.set_item(*k, *v)?;
    }
    for (k, v) in &info.text {
        d.set_item(*k, v.as_deref())?;
    }
    if let Some(log) = &info.actuator_log {
        let rows = log.len() / ACTUATOR_LOG_WIDTH;
        let a = PyArray1::from_slice(py, log).reshape([rows, ACTUATOR_LOG_WIDTH])?;
        d.set_item("actuator_log", a)?;
    }
    Ok(d)
}

impl PyBatchEnv {
    fn with<T: Send>(
        &self,
        py: Python<'_>,
        f: impl FnOnce(&mut BatchEnv) -> crate::Result<T> + Send,
    ) -> PyResult<T> {
        let inner = &self.inner;
        let r = guarded(py, move || {
            let mut g = inner.lock().unwrap_or_else(|p| p.into_inner());
            match g.as_mut() {
                Some(env) => f(env).map(Some),
                None => Ok(None),
            }
        })?;
        r.ok_or_else(|| closed(py))
    }

    fn check_out<'py, T: numpy::Element>(
        &self,
        py: Python<'py>,
        name: &str,
        a: &Bound<'py, numpy::PyArrayDyn<T>>,
        shape: &[usize],
    ) -> PyResult<()> {
        if a.shape() != shape || !a.is_c_contiguous() {
            return Err(ErrorKind::InvalidInput.err(
                py,
                format!(
                    "invalid input `{name}`: expected a C-contiguous array of shape {shape:?}, \
                     got {:?}",
                    a.shape()
                ),
            ));
        }
        Ok(())
    }

    /// Copy the results into the output arrays and build the infos.
    fn write<'py>(
        &self,
        py: Python<'py>,
        outs: &[(usize, StepOut)],
        obs_out: &Bound<'py, numpy::PyArrayDyn<f32>>,
        rew: Option<StepArrays<'_, 'py>>,
    ) -> PyResult<Bound<'py, PyList>> {
        let infos = PyList::empty(py);
        let mut obs = obs_out.readwrite();
        let obs = obs.as_slice_mut().map_err(|e| {
            ErrorKind::InvalidInput.err(py, format!("invalid input `obs_out`: {e}"))
        })?;
        let d = self.obs_dim;
        for (i, o) in outs {
            if o.obs.len() != d {
                return Err(ErrorKind::Base.err(py, "internal error: observation size"));
            }
            obs[i * d..(i + 1) * d].copy_from_slice(&o.obs);
        }
        if let Some((r, t, u)) = rew {
            let (mut r, mut t, mut u) = (r.readwrite(), t.readwrite(), u.readwrite());
            let (r, t, u) = (
                r.as_slice_mut()
                    .map_err(|e| ErrorKind::InvalidInput.err(py, e.to_string()))?,
                t.as_slice_mut()
                    .map_err(|e| ErrorKind::InvalidInput.err(py, e.to_string()))?,
                u.as_slice_mut()
                    .map_err(|e| ErrorKind::InvalidInput.err(py, e.to_string()))?,
            );
            for (i, o) in outs {
                r[*i] = o.reward;
                t[*i] = o.terminated;
                u[*i] = o.truncated;
            }
        }
        for (_, o) in outs {
            let info = info_dict(py, &o.info)?;
            if let Some(f) = &o.final_obs {
                info.set_item("final_obs", PyArray1::from_slice(py, f))?;
            }
            infos.append(info)?;
        }
        Ok(infos)
    }
}

#[pymethods]
impl PyBatchEnv {
    #[new]
    #[pyo3(signature = (task, config_dir, config_docs, n_envs, max_episode_steps=None, auto_reset=false, config_names=None))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        py: Python<'_>,
        task: &str,
        config_dir: PathBuf,
        config_docs: Vec<String>,
        n_envs: usize,
        max_episode_steps: Option<u64>,
        auto_reset: bool,
        config_names: Option<Vec<String>>,
    ) -> PyResult<Self> {
        let doc_name = |k: usize| {
            config_names
                .as_ref()
                .and_then(|n| n.get(k).cloned())
                .unwrap_or_else(|| format!("config document {k}"))
        };
        let task = Task::from_name(task).map_err(|e| to_py_err(py, e))?;
        let mut over = serde_yaml::Value::Null;
        for (k, doc) in config_docs.iter().enumerate() {
            let v: serde_yaml::Value = serde_yaml::from_str(doc).map_err(|e| {
                to_py_err(
                    py,
                    crate::Error::config(doc_name(k), "(document)", e.to_string()),
                )
            })?;
            match (&v, &over) {
                (serde_yaml::Value::Null, _) => {}
                (serde_yaml::Value::Mapping(_), serde_yaml::Value::Null) => over = v,
                (serde_yaml::Value::Mapping(_), _) => crate::env::config::merge_yaml(&mut over, &v),
                _ => {
                    return Err(to_py_err(
                        py,
                        crate::Error::config(
                            doc_name(k),
                            "(document)",
                            "expected a mapping of config keys",
                        ),
                    ))
                }
            }
        }
        let env = guarded(py, move || {
            BatchEnv::new(
                task,
                &config_dir,
                &over,
                n_envs,
                max_episode_steps,
                auto_reset,
            )
        })?;
        let config_yaml = serde_yaml::to_string(env.config())
            .map_err(|e| ErrorKind::Base.err(py, format!("internal error: {e}")))?;
        Ok(PyBatchEnv {
            n: env.len(),
            obs_dim: env.obs_dim(),
            action: env.action_space(),
            step_s: env.step_s(),
            task,
            config_yaml,
            inner: Mutex::new(Some(env)),
        })
    }

    /// Number of environments.
    #[getter]
    fn n_envs(&self) -> usize {
        self.n
    }

    /// Length of an observation.
    #[getter]
    fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// `("box", n)` for Box(-1, 1, (n,)) or `("discrete", n)` for Discrete(n).
    #[getter]
    fn action_space(&self) -> (&'static str, usize) {
        match self.action {
            ActionSpace::Box(n) => ("box", n),
            ActionSpace::Discrete(n) => ("discrete", n),
        }
    }

    /// Simulated seconds per step (NaN where steps vary: gait tuning).
    #[getter]
    fn step_s(&self) -> f64 {
        self.step_s
    }

    /// Every observation entry lies in [-obs_bound, obs_bound].
    #[getter]
    fn obs_bound(&self) -> f32 {
        crate::env::OBS_BOUND
    }

    /// Every observation entry's name.
    #[getter]
    fn obs_names(&self) -> Vec<String> {
        let fixed = obs_names(self.task, 0).len();
        obs_names(self.task, self.obs_dim - fixed)
    }

    /// The resolved environment config (YAML).
    #[getter]
    fn config_yaml(&self) -> &str {
        &self.config_yaml
    }

    /// Reset environments, writing their first observations into the rows of `obs_out`
    /// (float32, n × obs_dim). Entry i of `seeds`: an int >= 0 starts from that seed (and
    /// restarts the stream of seeds of the automatic resets), -1 takes the stream's next
    /// seed, None leaves the environment running. Returns one info dict per environment
    /// (None for those not reset).
    fn reset_into<'py>(
        &self,
        py: Python<'py>,
        seeds: Vec<Option<i64>>,
        obs_out: Bound<'py, numpy::PyArrayDyn<f32>>,
    ) -> PyResult<Bound<'py, PyList>> {
        self.check_out(py, "obs_out", &obs_out, &[self.n, self.obs_dim])?;
        let seeds = seeds
            .iter()
            .map(|s| match *s {
                None => Ok(Reset::Keep),
                Some(-1) => Ok(Reset::Next),
                Some(v) if v >= 0 => Ok(Reset::Seed(v as u64)),
                Some(v) => Err(ErrorKind::InvalidInput.err(
                    py,
                    format!("invalid input `seed`: must be >= 0 (or -1: next seed), got {v}"),
                )),
            })
            .collect::<PyResult<Vec<_>>>()?;
        let outs = self.with(py, move |e| e.reset(&seeds))?;
        let infos = self.write(py, &outs, &obs_out, None)?;
        let all = PyList::empty(py);
        let mut it = outs.iter().map(|(i, _)| *i).zip(infos.iter());
        let mut next = it.next();
        for i in 0..self.n {
            match &next {
                Some((j, info)) if *j == i => {
                    all.append(info)?;
                    next = it.next();
                }
                _ => all.append(py.None())?,
            }
        }
        Ok(all)
    }

    /// Step every environment with its row of `actions` (float64, n × action dim; Box
    /// actions are clipped to [-1, 1], Discrete ones must be integers in range) and write
    /// observations, rewards, terminated and truncated flags into the given arrays. Returns
    /// the n info dicts.
    fn step_into<'py>(
        &self,
        py: Python<'py>,
        actions: PyReadonlyArray2<'py, f64>,
        obs_out: Bound<'py, numpy::PyArrayDyn<f32>>,
        rew_out: Bound<'py, numpy::PyArrayDyn<f64>>,
        term_out: Bound<'py, numpy::PyArrayDyn<bool>>,
        trunc_out: Bound<'py, numpy::PyArrayDyn<bool>>,
    ) -> PyResult<Bound<'py, PyList>> {
        let dim = self.action.dim();
        if actions.shape() != [self.n, dim] {
            return Err(ErrorKind::InvalidInput.err(
                py,
                format!(
                    "invalid input `action`: expected shape ({}, {dim}), got {:?}",
                    self.n,
                    actions.shape()
                ),
            ));
        }
        self.check_out(py, "obs_out", &obs_out, &[self.n, self.obs_dim])?;
        self.check_out(py, "rew_out", &rew_out, &[self.n])?;
        self.check_out(py, "term_out", &term_out, &[self.n])?;
        self.check_out(py, "trunc_out", &trunc_out, &[self.n])?;
        let a: Vec<f64> = actions.as_array().iter().copied().collect();
        let outs = self.with(py, move |e| e.step(&a))?;
        let outs: Vec<(usize, StepOut)> = outs.into_iter().enumerate().collect();
        self.write(py, &outs, &obs_out, Some((&rew_out, &term_out, &trunc_out)))
    }

    /// What to draw for environment `index`: link_poses [(name, pos, quat)], terrain_boxes
    /// [{min, max, friction}], com, contact_points (k × 3), track_contact, track_force_n (4 × 3,
    /// world N, normal plus friction, mean over the last control period), track_cop_m (4 × 3,
    /// centre of pressure, zeros for an unloaded track), stability_margin_m, time_s.
    #[pyo3(signature = (index=0))]
    fn render_data<'py>(&self, py: Python<'py>, index: usize) -> PyResult<Bound<'py, PyDict>> {
        let d: RenderData = self.with(py, move |e| e.render_data(index))?;
        let out = PyDict::new(py);
        let poses = PyList::empty(py);
        for (name, p, q) in &d.link_poses {
            poses.append((
                name,
                PyArray1::from_slice(py, p),
                PyArray1::from_slice(py, q),
            ))?;
        }
        out.set_item("link_poses", poses)?;
        let boxes = PyList::empty(py);
        for b in &d.terrain_boxes {
            let bd = PyDict::new(py);
            bd.set_item("min", PyArray1::from_slice(py, &b.min))?;
            bd.set_item("max", PyArray1::from_slice(py, &b.max))?;
            bd.set_item("friction", b.friction)?;
            boxes.append(bd)?;
        }
        out.set_item("terrain_boxes", boxes)?;
        out.set_item("com", PyArray1::from_slice(py, &d.com))?;
        let flat: Vec<f64> = d.contact_points.iter().flatten().copied().collect();
        let pts = PyArray1::from_slice(py, &flat).reshape([d.contact_points.len(), 3])?;
        out.set_item("contact_points", pts)?;
        out.set_item("track_contact", PyArray1::from_slice(py, &d.track_contact))?;
        out.set_item("track_force_n", rows3(py, &d.track_force_n)?)?;
        out.set_item("track_cop_m", rows3(py, &d.track_cop_m)?)?;
        out.set_item("stability_margin_m", d.stability_margin_m)?;
        out.set_item("time_s", d.time_s)?;
        Ok(out)
    }

    /// Test hook: make environment `index` panic inside its episode; raises the panic as
    /// `CricketGymError`, and the environment needs `reset()` afterwards.
    #[pyo3(signature = (index=0))]
    fn _panic_for_test(&self, py: Python<'_>, index: usize) -> PyResult<()> {
        self.with(py, move |e| e.panic_for_test(index))
    }

    /// Stop the environments and their helper threads; later calls raise. Calling it again
    /// does nothing.
    fn close(&self, py: Python<'_>) -> PyResult<()> {
        let inner = &self.inner;
        guarded(py, move || {
            let env = inner.lock().unwrap_or_else(|p| p.into_inner()).take();
            drop(env);
            Ok(())
        })
    }

    /// Whether `close()` was called.
    #[getter]
    fn closed(&self) -> bool {
        self.inner
            .lock()
            .unwrap_or_else(|p| p.into_inner())
            .is_none()
    }
}

/// Add the class to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<PyBatchEnv>()
}
