//! The scripted runs, one call each: the climbing gait on stairs ([`crate::locomotion::climb::run_climb`])
//! and the rolling controller on flat ground or into one step ([`crate::locomotion::rolling::run_roll`]).
//! The climb builds its simulation with [`crate::locomotion::climb::stairs_climb_setup`], the roll as
//! `rust_env/examples/roll.rs` does; both run with the GIL released
//! and return a dict of floats, strings and NumPy arrays.

use std::path::{Path, PathBuf};

use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::env::{EnvConfig, RobotScales, Task};
use crate::locomotion::climb::{
    run_climb as core_run_climb, scale_robot, stairs_climb_setup, stairs_climb_setup_with,
    ClimbReport, SETTLE_STEPS,
};
use crate::locomotion::mode_switch::ModeSwitchParams;
use crate::locomotion::rolling::{run_roll as core_run_roll, RollParams, RollReport};
use crate::physics::terrain::StairsSpec;
use crate::{Error, RobotConfig, SimConfig, Simulation, TerrainKind};

use super::convert::energy_dict;
use super::errors::to_py_err;
use super::guarded;

/// Largest `max_cycles` accepted (a typo guard: a climb takes a few cycles per step).
const MAX_CYCLES: i64 = 10_000;

fn check_finite(name: &str, v: f64) -> crate::Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Error::invalid(name, format!("must be finite, got {v}")))
    }
}

fn check_seed(seed: i64) -> crate::Result<()> {
    if seed < 0 {
        return Err(Error::invalid("seed", format!("must be >= 0, got {seed}")));
    }
    Ok(())
}

fn check_positive(name: &str, v: f64) -> crate::Result<()> {
    check_finite(name, v)?;
    if v > 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(name, format!("must be > 0, got {v}")))
    }
}

/// The climbers `run_climb`'s `planner` names.
const PLANNERS: [&str; 2] = ["rules", "search"];

/// `run_climb`'s `planner`: None keeps `gait/climb.yaml`'s `planner.enabled`; else whether
/// the search-based planner climbs ("search") or the rule-based climber ("rules").
fn parse_planner(planner: Option<&str>) -> crate::Result<Option<bool>> {
    match planner {
        None => Ok(None),
        Some("rules") => Ok(Some(false)),
        Some("search") => Ok(Some(true)),
        Some(other) => Err(Error::invalid(
            "planner",
            format!(
                "must be {:?} (the rule-based climber), {:?} (the search-based planner) or None \
                 (gait/climb.yaml's planner.enabled), got {other:?}",
                PLANNERS[0], PLANNERS[1]
            ),
        )),
    }
}

fn check_config_dir(call: &str, dir: &Path) -> crate::Result<()> {
    if dir.is_dir() {
        Ok(())
    } else {
        Err(Error::config(
            call,
            "config_dir",
            format!("{} is not a directory", dir.display()),
        ))
    }
}

/// The arguments of `run_climb`, checked.
struct ClimbArgs {
    config_dir: PathBuf,
    rise_ht: f64,
    tread_m: f64,
    n_steps: usize,
    seed: u64,
    max_cycles: usize,
    /// Descend the steps (the robot starts on the top level).
    descending: bool,
    /// Draw the robot's scales from `seed` as `CricketStairs-v0` with domain randomisation.
    randomize: bool,
    /// Climb with the search-based planner (true) or the rule-based climber (false); None:
    /// as `gait/climb.yaml`'s `planner.enabled` says.
    search: Option<bool>,
}

/// What a climb ran: its report, the control period (s) and the robot's scales.
struct ClimbRun {
    report: ClimbReport,
    dt: f64,
    scales: RobotScales,
}

impl ClimbArgs {
    #[allow(clippy::too_many_arguments)]
    fn new(
        config_dir: PathBuf,
        rise_ht: f64,
        tread_m: f64,
        n_steps: i64,
        seed: i64,
        max_cycles: i64,
        descending: bool,
        randomize: bool,
        planner: Option<&str>,
    ) -> crate::Result<Self> {
        check_positive("rise_ht", rise_ht)?;
        check_positive("tread_m", tread_m)?;
        if n_steps < 1 {
            return Err(Error::invalid(
                "n_steps",
                format!("must be >= 1, got {n_steps}"),
            ));
        }
        if !(0..=MAX_CYCLES).contains(&max_cycles) {
            return Err(Error::invalid(
                "max_cycles",
                format!("must be in [0, {MAX_CYCLES}], got {max_cycles}"),
            ));
        }
        check_seed(seed)?;
        let search = parse_planner(planner)?;
        check_config_dir("run_climb()", &config_dir)?;
        Ok(ClimbArgs {
            config_dir,
            rise_ht,
            tread_m,
            n_steps: n_steps as usize,
            seed: seed as u64,
            max_cycles: max_cycles as usize,
            descending,
            randomize,
            search,
        })
    }

    /// The robot's scales: with `randomize`, what `CricketStairs-v0` (`configs/env/`) with
    /// domain randomisation draws at a reset with `seed` ([`EnvConfig::draw`]); else nominal.
    fn scales(&self) -> crate::Result<RobotScales> {
        if !self.randomize {
            return Ok(RobotScales::NOMINAL);
        }
        let mut cfg = EnvConfig::load(&self.config_dir, Task::Stairs, &serde_yaml::Value::Null)?;
        cfg.domain_randomization = true;
        Ok(cfg.draw(self.seed).scales)
    }

    /// Set up with [`stairs_climb_setup`] (with the robot scaled by [`ClimbArgs::scales`]),
    /// choose the climber (`search`) and climb.
    fn run(&self) -> crate::Result<ClimbRun> {
        let spec = StairsSpec {
            rise_ht: self.rise_ht,
            tread_m: self.tread_m,
            n_steps: self.n_steps,
            descending: self.descending,
            ..Default::default()
        };
        let scales = self.scales()?;
        let (mut sim, mut gait) = if self.randomize {
            stairs_climb_setup_with(&self.config_dir, spec, |robot, sim| {
                scale_robot(robot, sim, scales.mass, scales.friction, scales.motor)
            })?
        } else {
            stairs_climb_setup(&self.config_dir, spec)?
        };
        if let Some(search) = self.search {
            gait.planner.enabled = search;
        }
        if self.seed != 0 {
            sim.reset(self.seed, None)?;
        }
        let dt = sim.sim_config().control_period_s();
        let mut report = core_run_climb(&mut sim, &gait, self.max_cycles)?;
        if self.descending && !report.success {
            let steps = if self.n_steps == 1 { "step" } else { "steps" };
            let climber = if gait.planner.enabled {
                "the search planner did not descend them"
            } else {
                "the rule-based climber has no descending gait"
            };
            let why = report
                .failure
                .take()
                .unwrap_or_else(|| "it ended off the floor".into());
            report.failure = Some(format!(
                "descent of {} {steps} failed: {climber}; it stopped with: {why}",
                self.n_steps
            ));
        }
        Ok(ClimbRun { report, dt, scales })
    }
}

/// The arguments of `run_roll`, checked.
struct RollArgs {
    config_dir: PathBuf,
    rise_ht: f64,
    speed_m_s: f64,
    distance_m: f64,
    max_time_s: f64,
    seed: u64,
}

impl RollArgs {
    fn new(
        config_dir: PathBuf,
        rise_ht: f64,
        speed_m_s: f64,
        distance_m: f64,
        max_time_s: f64,
        seed: i64,
    ) -> crate::Result<Self> {
        check_finite("rise_ht", rise_ht)?;
        if rise_ht < 0.0 {
            return Err(Error::invalid(
                "rise_ht",
                format!("must be >= 0 (0: flat ground), got {rise_ht}"),
            ));
        }
        check_finite("speed_m_s", speed_m_s)?;
        if speed_m_s == 0.0 {
            return Err(Error::invalid("speed_m_s", "must not be 0"));
        }
        if distance_m.is_nan() || distance_m <= 0.0 {
            return Err(Error::invalid(
                "distance_m",
                format!("must be > 0, got {distance_m}"),
            ));
        }
        check_positive("max_time_s", max_time_s)?;
        check_seed(seed)?;
        check_config_dir("run_roll()", &config_dir)?;
        Ok(RollArgs {
            config_dir,
            rise_ht,
            speed_m_s,
            distance_m,
            max_time_s,
            seed: seed as u64,
        })
    }

    /// Set up as `rust_env/examples/roll.rs` does and roll.
    fn run(&self) -> crate::Result<(RollReport, f64)> {
        let dir = &self.config_dir;
        let robot = RobotConfig::from_file(dir.join("robot").join("cricket.yaml"))?;
        let params = RollParams::from_file(dir.join("gait").join("roll.yaml"))?;
        let mut cfg = SimConfig::from_file(dir.join("sim.yaml"))?;
        if self.rise_ht > 0.0 {
            cfg.terrain = TerrainKind::Stairs(StairsSpec {
                rise_ht: self.rise_ht,
                ..StairsSpec::default()
            });
        } else {
            cfg.terrain = TerrainKind::Flat;
        }
        let mut sim = Simulation::new(robot, cfg)?;
        if self.seed != 0 {
            sim.reset(self.seed, None)?;
        }
        let dt = sim.sim_config().control_period_s();
        let report = core_run_roll(
            &mut sim,
            &params,
            self.speed_m_s,
            self.distance_m,
            self.max_time_s,
        )?;
        Ok((report, dt))
    }
}

fn floats<'py, T>(py: Python<'py>, v: &[T], f: impl Fn(&T) -> f64) -> Bound<'py, PyArray1<f64>> {
    PyArray1::from_vec(py, v.iter().map(f).collect())
}

fn bools<'py, T>(py: Python<'py>, v: &[T], f: impl Fn(&T) -> bool) -> Bound<'py, PyArray1<bool>> {
    PyArray1::from_vec(py, v.iter().map(f).collect())
}

/// Run the scripted climbing gait (Section III, Fig. 4) on a staircase and report it.
///
/// The robot stands in the climbing posture (`gait/climb.yaml`'s `climb_posture_fl`), its
/// body centre 0.52 m before the first riser of `n_steps` steps of rise `rise_ht` h_t and
/// depth `tread_m`, holds it for 25 control steps (the settle), then climbs for at most
/// `max_cycles` gait cycles (0: settle only). A climb that stops short is not an exception:
/// `success` is False and `failure` says why. Bad arguments raise `InvalidInputError` (or `ConfigError` for
/// `config_dir`) naming the argument.
///
/// `descending`: the same steps going down, the robot on the top level and the goal the floor
/// past the last edge (`direction` "down"). `randomize`: the robot's mass, friction and motor
/// scales are what `CricketStairs-v0` with domain randomisation draws at a reset with `seed`
/// (`configs/env/`'s `randomize` ranges; `mass_scale`, `friction_scale`, `motor_scale`).
/// `planner` chooses the climber: "rules" the rule-based one, "search" the search-based
/// planner, None (the default) what `gait/climb.yaml`'s `planner.enabled` says; any other
/// value raises `InvalidInputError`. The result's `planner` names the climber that ran. With
/// the search planner, `predicted_energy_j`, `planning_s`, `plans` and `expansions` are its
/// figures; with the rule-based climber None.
///
/// Energies (`energy_j` = `energy_mech_j` + `energy_heat_j`), `distance_m` (the body's path
/// length) and `energy_per_m` (eq. 8) are the energy meter's totals since reset, the settle
/// included; `time_s` and the trace (`trace_*`, one entry per control step) cover the climb
/// after the settle, so `sum(trace_step_j)` is `energy_j` less the settle's energy.
#[pyfunction]
#[pyo3(signature = (
    config_dir, rise_ht, tread_m=0.6, n_steps=1, seed=0, max_cycles=40, descending=false,
    randomize=false, planner=None
))]
#[allow(clippy::too_many_arguments)]
pub fn run_climb<'py>(
    py: Python<'py>,
    config_dir: PathBuf,
    rise_ht: f64,
    tread_m: f64,
    n_steps: i64,
    seed: i64,
    max_cycles: i64,
    descending: bool,
    randomize: bool,
    planner: Option<String>,
) -> PyResult<Bound<'py, PyDict>> {
    let args = ClimbArgs::new(
        config_dir,
        rise_ht,
        tread_m,
        n_steps,
        seed,
        max_cycles,
        descending,
        randomize,
        planner.as_deref(),
    )
    .map_err(|e| to_py_err(py, e))?;
    let ClimbRun {
        report: r,
        dt,
        scales,
    } = guarded(py, || args.run())?;
    let d = PyDict::new(py);
    let e = &r.energy;
    d.set_item("rise_ht", args.rise_ht)?;
    d.set_item("rise_m", r.rise_m)?;
    d.set_item("tread_m", args.tread_m)?;
    d.set_item("n_steps", args.n_steps)?;
    d.set_item("direction", if args.descending { "down" } else { "up" })?;
    d.set_item("seed", args.seed)?;
    d.set_item("randomized", args.randomize)?;
    d.set_item("mass_scale", scales.mass)?;
    d.set_item("friction_scale", scales.friction)?;
    d.set_item("motor_scale", scales.motor)?;
    d.set_item("planner", if r.plan.is_some() { "search" } else { "rules" })?;
    let plan = r.plan.as_ref();
    // A search that found no plan predicted nothing (its time is still planning time).
    let predicted = plan.filter(|p| p.plans > 0).map(|p| p.predicted_j);
    d.set_item("predicted_energy_j", predicted)?;
    d.set_item("planning_s", plan.map(|p| p.planning_s))?;
    d.set_item("plans", plan.map(|p| p.plans))?;
    d.set_item("expansions", plan.map(|p| p.expansions))?;
    d.set_item("success", r.success)?;
    d.set_item("failure", r.failure.as_deref())?;
    d.set_item("time_s", r.time_s)?;
    d.set_item("settle_time_s", SETTLE_STEPS as f64 * dt)?;
    d.set_item("control_period_s", dt)?;
    d.set_item("energy_j", e.total_j)?;
    d.set_item("energy_mech_j", e.mech_j)?;
    d.set_item("energy_heat_j", e.heat_j)?;
    d.set_item("distance_m", e.distance_m)?;
    d.set_item("displacement_m", e.displacement_m)?;
    d.set_item("energy_per_m", e.energy_per_m)?;
    d.set_item("min_stability_margin_m", r.min_margin_m)?;
    d.set_item("body_contact_steps", r.body_contact_steps)?;
    d.set_item("cycles", r.cycles)?;
    d.set_item("phase_time_s", r.phase_time_s.to_vec())?;
    d.set_item("energy", energy_dict(py, e)?)?;
    let t = &r.trace;
    d.set_item("trace_time_s", floats(py, t, |p| p.time_s))?;
    d.set_item("trace_step_j", floats(py, t, |p| p.step_j))?;
    d.set_item("trace_step_mech_j", floats(py, t, |p| p.step_mech_j))?;
    d.set_item("trace_x_m", floats(py, t, |p| p.x_m))?;
    d.set_item("trace_z_m", floats(py, t, |p| p.z_m))?;
    d.set_item("trace_margin_m", floats(py, t, |p| p.margin_m))?;
    d.set_item("trace_phase", floats(py, t, |p| f64::from(p.phase)))?;
    Ok(d)
}

/// Roll on the tracks at `speed_m_s` (the legs as flippers to mount a step) and report it.
///
/// The robot starts in the rolling posture at the origin on flat ground (`rise_ht` 0) or
/// 1 m before a single step of rise `rise_ht` h_t, and rolls until the body has advanced
/// `distance_m`, the roll stalls, or `max_time_s` passes. A stall or time-out is not an
/// exception: `success` is False, `stalled` tells which, and `failure` says why.
///
/// `energy_j` (= `energy_mech_j` + `energy_heat_j`) is the roll's energy, `distance_m` the
/// body's path length, `energy_per_m` their ratio (eq. 8; infinite without motion),
/// `progress_m` the advance along the starting heading; the trace (`trace_*`) has one entry
/// per control step of the roll, so `sum(trace_step_j)` is `energy_j`.
#[pyfunction]
#[pyo3(signature = (config_dir, rise_ht, speed_m_s=0.2, distance_m=1.9, max_time_s=30.0, seed=0))]
pub fn run_roll<'py>(
    py: Python<'py>,
    config_dir: PathBuf,
    rise_ht: f64,
    speed_m_s: f64,
    distance_m: f64,
    max_time_s: f64,
    seed: i64,
) -> PyResult<Bound<'py, PyDict>> {
    let args = RollArgs::new(config_dir, rise_ht, speed_m_s, distance_m, max_time_s, seed)
        .map_err(|e| to_py_err(py, e))?;
    let (r, dt) = guarded(py, || args.run())?;
    let d = PyDict::new(py);
    let e = &r.energy;
    d.set_item("rise_ht", args.rise_ht)?;
    d.set_item("rise_m", r.max_rise_m)?;
    d.set_item("speed_m_s", args.speed_m_s)?;
    d.set_item("seed", args.seed)?;
    d.set_item("success", r.success)?;
    d.set_item("mounted", r.mounted)?;
    d.set_item("stalled", r.stalled)?;
    d.set_item("met_unmountable", r.met_unmountable)?;
    d.set_item("failure", r.failure.as_deref())?;
    d.set_item("time_s", r.time_s)?;
    d.set_item("control_period_s", dt)?;
    // The roll starts right after the reset: the meter's totals are the roll's.
    d.set_item("energy_j", r.energy_j)?;
    d.set_item("energy_mech_j", e.mech_j)?;
    d.set_item("energy_heat_j", e.heat_j)?;
    d.set_item("distance_m", r.path_m)?;
    d.set_item("progress_m", r.distance_m)?;
    d.set_item("energy_per_m", r.energy_per_m)?;
    d.set_item("body_contact_steps", r.body_contact_steps)?;
    d.set_item("energy", energy_dict(py, e)?)?;
    let t = &r.trace;
    d.set_item("trace_time_s", floats(py, t, |p| p.time_s))?;
    d.set_item("trace_step_j", floats(py, t, |p| p.step_j))?;
    d.set_item("trace_x_m", floats(py, t, |p| p.x_m))?;
    d.set_item("trace_z_m", floats(py, t, |p| p.z_m))?;
    d.set_item("trace_front_flipper", bools(py, t, |p| p.flippers[0]))?;
    d.set_item("trace_rear_flipper", bools(py, t, |p| p.flippers[1]))?;
    Ok(d)
}

/// The defaults of the Fig. 7 rule's state machine ([`ModeSwitchParams::default`]), by
/// field name: `cricket_gym.evaluate.fig7_rule` mirrors them, and a test keeps the two
/// equal.
#[pyfunction]
pub fn mode_switch_defaults(py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
    let p = ModeSwitchParams::default();
    let d = PyDict::new(py);
    for (name, value) in [
        ("threshold_factor", p.threshold_factor),
        ("window_s", p.window_s),
        ("energy_window_s", p.energy_window_s),
        ("walk_distance_m", p.walk_distance_m),
        ("min_rise_m", p.min_rise_m),
        ("cooldown_s", p.cooldown_s),
    ] {
        d.set_item(name, value)?;
    }
    Ok(d)
}

/// Add the scripted-run functions to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(run_climb, m)?)?;
    m.add_function(wrap_pyfunction!(run_roll, m)?)?;
    m.add_function(wrap_pyfunction!(mode_switch_defaults, m)?)?;
    Ok(())
}
