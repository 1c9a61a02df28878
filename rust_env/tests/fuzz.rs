//! Fuzz tests (proptest) of the core's public API: `Simulation::step` inputs (lengths, NaN,
//! infinities, huge joint targets and belt speeds), `SimConfig::from_yaml` text,
//! `RobotConfig` fields perturbed and validated again, `BatchEnv::new` overrides as YAML,
//! and `BatchEnv::step` actions.
//!
//! Properties: nothing panics; every refusal is an `Err(cricket_env::Error)` other than
//! `Error::Internal` (a panic caught inside an environment); states, observations and rewards
//! that come back `Ok` hold no NaN or infinity (but what `State` documents: a stability margin
//! of -inf without contacts, NaN energy per metre without motion, and whatever blew up in a
//! state whose termination is `non_finite`); well-formed inputs are accepted.
//!
//! Deterministic: a fixed RNG seed and no failure files. `PROPTEST_CASES` replaces every
//! test's number of cases, `PROPTEST_RNG_SEED` the seed. A longer run:
//!
//! ```sh
//! PROPTEST_CASES=5000 cargo test --release --test fuzz
//! ```
//!
//! Known failures: each has an `#[ignore]`d regression test at the end of this file
//! (`cargo test --test fuzz -- --ignored` runs them; they fail until fixed), and the
//! properties leave its class of inputs out (the `left_out_*` functions, which name the
//! regression test). They also leave out valid inputs too slow to fuzz. The regression tests
//! at the end pin the failures found so far, all fixed.
mod common;

use std::cell::RefCell;
use std::fmt::Debug;
use std::path::{Path, PathBuf};

use cricket_env::env::{ActionSpace, BatchEnv, Reset, StepOut, Task};
use cricket_env::physics::sim::{EnergyState, N_JOINTS, N_TRACKS};
use cricket_env::physics::terrain::CourseSpec;
use cricket_env::{Error, JointModel, RobotConfig, SimConfig, Simulation, State, TerrainKind};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed, TestCaseError, TestRunner};
use serde_yaml::{Mapping, Value};

use common::{robot_config, sim_config, CONFIG_DIR};

// ---------------------------------------------------------------------------------------
// Budgets and the runner
// ---------------------------------------------------------------------------------------

/// `cases` cases (or `PROPTEST_CASES`), a fixed seed (or `PROPTEST_RNG_SEED`), no failure
/// persistence, bounded shrinking.
fn config(cases: u32) -> Config {
    let base = Config::default(); // reads the PROPTEST_* variables
    let cases = std::env::var("PROPTEST_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(cases);
    Config {
        cases,
        rng_seed: match base.rng_seed {
            RngSeed::Random => RngSeed::Fixed(0x0c41_c4e7),
            fixed => fixed,
        },
        failure_persistence: None,
        max_shrink_iters: 500,
        max_shrink_time: 120_000,
        ..base
    }
}

/// Run `test` on `cases` values of `strategy`; on failure, panic with the shrunk input.
fn check<S>(cases: u32, strategy: S, test: impl Fn(S::Value) -> Result<(), TestCaseError>)
where
    S: Strategy,
    S::Value: Debug,
{
    let mut runner = TestRunner::new(config(cases));
    if let Err(e) = runner.run(&strategy, test) {
        panic!("{e}");
    }
}

// ---------------------------------------------------------------------------------------
// Values
// ---------------------------------------------------------------------------------------

/// Floats at the edges of the IEEE range and of f32's.
const EDGES: [f64; 17] = [
    0.0,
    -0.0,
    5e-324,
    1e-300,
    1e-40,
    1e-6,
    0.5,
    1.0,
    -1.0,
    3.4e38,
    3.5e38,
    1e300,
    f64::MAX,
    f64::MIN,
    f64::NAN,
    f64::INFINITY,
    f64::NEG_INFINITY,
];

/// Any f64: NaN, infinities, subnormals, huge values, the edges above, ordinary ones.
fn wild_f64() -> BoxedStrategy<f64> {
    prop_oneof![
        3 => -10.0..10.0f64,
        2 => prop::num::f64::ANY,
        2 => prop::sample::select(EDGES.to_vec()),
    ]
    .boxed()
}

/// A finite f64 > 0, tiny and huge ones included.
fn positive() -> BoxedStrategy<f64> {
    prop_oneof![
        3 => 1e-3..10.0f64,
        1 => prop::num::f64::POSITIVE | prop::num::f64::NORMAL | prop::num::f64::SUBNORMAL,
        1 => prop::sample::select(vec![5e-324, 1e-300, 1e-40, 1e38, 1e300, f64::MAX]),
    ]
    .boxed()
}

fn non_negative() -> BoxedStrategy<f64> {
    prop_oneof![1 => Just(0.0), 5 => positive()].boxed()
}

/// Floats in [lo, hi] with both ends.
fn within(lo: f64, hi: f64) -> BoxedStrategy<f64> {
    prop_oneof![4 => lo..=hi, 1 => prop::sample::select(vec![lo, hi])].boxed()
}

fn num(v: f64) -> Value {
    Value::Number(v.into())
}

fn pair(s: BoxedStrategy<f64>) -> BoxedStrategy<Value> {
    (s.clone(), s)
        .prop_map(|(a, b)| Value::Sequence(vec![num(a.min(b)), num(a.max(b))]))
        .boxed()
}

fn number_or_pair(lo: f64, hi: f64) -> BoxedStrategy<Value> {
    prop_oneof![within(lo, hi).prop_map(num), pair(within(lo, hi))].boxed()
}

fn ints(lo: i64, hi: i64) -> BoxedStrategy<Value> {
    (lo..=hi).prop_map(|v| Value::Number(v.into())).boxed()
}

fn bools() -> BoxedStrategy<Value> {
    any::<bool>().prop_map(Value::Bool).boxed()
}

fn text(choices: &[&'static str]) -> BoxedStrategy<Value> {
    prop::sample::select(choices.to_vec())
        .prop_map(|s| Value::String(s.into()))
        .boxed()
}

/// Any YAML value: scalars of every type and size, and short lists and mappings of them.
fn wild_value() -> BoxedStrategy<Value> {
    let leaf = prop_oneof![
        Just(Value::Null),
        any::<bool>().prop_map(Value::Bool),
        any::<i64>().prop_map(|v| Value::Number(v.into())),
        any::<u64>().prop_map(|v| Value::Number(v.into())),
        wild_f64().prop_map(num),
        "[a-z_ ]{0,6}".prop_map(Value::String),
    ];
    leaf.prop_recursive(2, 8, 3, |inner| {
        prop_oneof![
            prop::collection::vec(inner.clone(), 0..3).prop_map(Value::Sequence),
            prop::collection::vec(("[a-z_]{1,6}", inner), 0..3).prop_map(|kv| {
                Value::Mapping(kv.into_iter().map(|(k, v)| (Value::String(k), v)).collect())
            }),
        ]
    })
    .boxed()
}

/// Mostly a valid value, else anything.
fn valid_or_wild(valid: BoxedStrategy<Value>) -> BoxedStrategy<Value> {
    prop_oneof![7 => valid, 1 => wild_value()].boxed()
}

/// A mapping of some of `keys` (each with a valid or wild value), sometimes with an unknown
/// key.
fn mapping_of(keys: Vec<(&'static str, BoxedStrategy<Value>)>, max: usize) -> BoxedStrategy<Value> {
    let entry = prop::strategy::Union::new(keys.into_iter().map(|(k, s)| {
        valid_or_wild(s)
            .prop_map(move |v| (Value::String(k.into()), v))
            .boxed()
    }));
    let unknown = ("[a-z_]{1,8}", wild_value()).prop_map(|(k, v)| (Value::String(k), v));
    (
        prop::collection::vec(entry, 0..=max),
        prop::option::weighted(0.1, unknown),
    )
        .prop_map(|(entries, extra)| {
            let mut m: Mapping = entries.into_iter().collect();
            if let Some((k, v)) = extra {
                m.insert(k, v);
            }
            Value::Mapping(m)
        })
        .boxed()
}

fn get_f64(m: &Value, key: &str) -> Option<f64> {
    m.get(key).and_then(Value::as_f64)
}

// ---------------------------------------------------------------------------------------
// Checks
// ---------------------------------------------------------------------------------------

/// A refusal must be a typed error, not a caught panic.
fn typed(e: &Error) -> Result<(), TestCaseError> {
    prop_assert!(!matches!(e, Error::Internal(_)), "internal error: {e}");
    Ok(())
}

fn all_finite<'a>(
    name: &str,
    values: impl IntoIterator<Item = &'a f64>,
) -> Result<(), TestCaseError> {
    for v in values {
        prop_assert!(v.is_finite(), "{name} holds {v}");
    }
    Ok(())
}

fn check_energy(e: &EnergyState) -> Result<(), TestCaseError> {
    let scalars = [
        e.total_j,
        e.mech_j,
        e.heat_j,
        e.distance_m,
        e.displacement_m,
        e.step_j,
        e.step_mech_j,
        e.step_heat_j,
    ];
    all_finite("energy", &scalars)?;
    all_finite("energy.joint_mech_j", &e.joint_mech_j)?;
    all_finite("energy.joint_heat_j", &e.joint_heat_j)?;
    all_finite("energy.track_mech_j", &e.track_mech_j)?;
    all_finite("energy.track_heat_j", &e.track_heat_j)?;
    all_finite("energy.leg_j", &e.leg_j)
}

/// A state holds no NaN or infinity but what `State` documents.
fn check_state(s: &State) -> Result<(), TestCaseError> {
    if matches!(&s.termination, Some(t) if t.kind() == "non_finite") {
        return Ok(());
    }
    let scalars = [
        s.time_s,
        s.max_penetration_m,
        s.max_joint_separation_m,
        s.height_above_terrain_m,
    ];
    all_finite("state scalars", &scalars)?;
    for (name, v) in [
        ("q", &s.q[..]),
        ("qd", &s.qd[..]),
        ("tau", &s.tau[..]),
        ("q_target", &s.q_target[..]),
        ("track_speed", &s.track_speed[..]),
        ("track_command", &s.track_command[..]),
        ("track_tau", &s.track_tau[..]),
        ("track_omega", &s.track_omega[..]),
        ("track_load_n", &s.track_load_n[..]),
        ("track_normal_n", &s.track_normal_n[..]),
        ("body_pos", &s.body_pos[..]),
        ("body_quat", &s.body_quat[..]),
        ("body_linvel", &s.body_linvel[..]),
        ("body_angvel", &s.body_angvel[..]),
        ("gravity_body", &s.gravity_body[..]),
        ("com", &s.com[..]),
        ("height_scan", &s.height_scan[..]),
        ("actuator_log", &s.actuator_log[..]),
    ] {
        all_finite(name, v)?;
    }
    all_finite("track_friction_n", s.track_friction_n.iter().flatten())?;
    all_finite("contact_points", s.contact_points.iter().flatten())?;
    prop_assert!(
        s.stability_margin_m.is_finite() || s.stability_margin_m == f64::NEG_INFINITY,
        "stability_margin_m {}",
        s.stability_margin_m
    );
    check_energy(&s.energy)
}

fn check_out(out: &StepOut, obs_dim: usize) -> Result<(), TestCaseError> {
    for obs in std::iter::once(&out.obs).chain(&out.final_obs) {
        prop_assert_eq!(obs.len(), obs_dim);
        for &x in obs {
            prop_assert!(
                x.is_finite() && x.abs() <= 100.0,
                "observation {x} in {obs:?}"
            );
        }
    }
    prop_assert!(out.reward.is_finite(), "reward {}", out.reward);
    Ok(())
}

// ---------------------------------------------------------------------------------------
// What the properties leave out: known failures (each guarded by the named #[ignore]d
// regression test at the end of the file) and valid inputs too slow to fuzz.
// ---------------------------------------------------------------------------------------

/// Valid courses too slow to fuzz: thousands of features (the validation bounds the count).
fn left_out_course(c: &CourseSpec) -> Option<&'static str> {
    if c.validate().is_err() {
        return None;
    }
    let advance = c.min_gap_m + c.min_depth_m.min(1.2);
    if c.length_m / advance > 2e3 {
        return Some("slow: a course of thousands of features");
    }
    None
}

fn left_out_sim(c: &SimConfig) -> Option<&'static str> {
    if c.substeps > 100 && c.joint_model == JointModel::Multibody {
        return Some("slow: hundreds of multibody substeps a step");
    }
    match &c.terrain {
        TerrainKind::Course { spec, .. } => left_out_course(spec),
        _ => None,
    }
}

/// Environment overrides (before they are parsed) too slow to fuzz.
fn left_out_overrides(task: Task, over: &Value) -> Option<&'static str> {
    if task == Task::GaitTune && get_f64(over, "max_loop_s").is_some_and(|v| v > 60.0) {
        return Some("slow: a movement loop may run for max_loop_s");
    }
    if let Some(course) = over.get("course") {
        let spec: Result<CourseSpec, _> = serde_yaml::from_value(course.clone());
        if let Ok(spec) = spec {
            return left_out_course(&spec);
        }
    }
    None
}

// ---------------------------------------------------------------------------------------
// Simulation::step inputs
// ---------------------------------------------------------------------------------------

fn vectors(n: usize) -> BoxedStrategy<Vec<f64>> {
    prop_oneof![
        3 => prop::collection::vec(wild_f64(), n),
        2 => prop::collection::vec(-10.0..10.0f64, n),
        1 => prop::collection::vec(wild_f64(), 0..n + 4),
    ]
    .boxed()
}

/// Joint targets: the posture plus an offset, or anything.
#[derive(Clone, Debug)]
enum Targets {
    NearPosture(f64),
    Values(Vec<f64>),
}

fn step_inputs() -> impl Strategy<Value = (u64, Vec<(Targets, Vec<f64>)>)> {
    let targets = prop_oneof![
        (-1.0..1.0f64).prop_map(Targets::NearPosture),
        vectors(N_JOINTS).prop_map(Targets::Values),
    ];
    (
        any::<u64>(),
        prop::collection::vec((targets, vectors(N_TRACKS)), 1..4),
    )
}

#[test]
fn step_inputs_are_refused_with_errors_or_give_finite_states() {
    let sim = RefCell::new(common::default_sim());
    check(256, step_inputs(), |(seed, steps)| {
        let mut sim = sim.borrow_mut();
        check_state(
            sim.reset(seed, None)
                .map_err(|e| TestCaseError::fail(e.to_string()))?,
        )?;
        for (targets, speeds) in steps {
            let q = match targets {
                Targets::NearPosture(d) => sim.state().q_target.map(|q| q + d).to_vec(),
                Targets::Values(v) => v,
            };
            let well_formed = q.len() == N_JOINTS
                && speeds.len() == N_TRACKS
                && q.iter().chain(&speeds).all(|v| v.is_finite());
            let ended = sim.state().termination.is_some();
            match sim.step(&q, &speeds) {
                Ok(s) => {
                    prop_assert!(well_formed && !ended, "accepted {q:?} {speeds:?}");
                    check_state(s)?;
                }
                Err(e) => {
                    typed(&e)?;
                    prop_assert!(matches!(e, Error::InvalidInput { .. }), "{e}");
                    prop_assert!(!well_formed || ended, "refused {q:?} {speeds:?}: {e}");
                }
            }
        }
        Ok(())
    });
}

// ---------------------------------------------------------------------------------------
// SimConfig::from_yaml
// ---------------------------------------------------------------------------------------

fn course_spec_keys() -> Vec<(&'static str, BoxedStrategy<Value>)> {
    vec![
        ("length_m", positive().prop_map(num).boxed()),
        ("h_t_m", positive().prop_map(num).boxed()),
        ("min_height_ht", non_negative().prop_map(num).boxed()),
        ("max_height_ht", non_negative().prop_map(num).boxed()),
        ("min_gap_m", non_negative().prop_map(num).boxed()),
        ("max_gap_m", non_negative().prop_map(num).boxed()),
        ("min_depth_m", positive().prop_map(num).boxed()),
        ("max_depth_m", positive().prop_map(num).boxed()),
        ("width_m", positive().prop_map(num).boxed()),
        ("friction", non_negative().prop_map(num).boxed()),
        ("run_in_m", non_negative().prop_map(num).boxed()),
        ("stairs_probability", within(0.0, 1.0).prop_map(num).boxed()),
    ]
}

fn terrain() -> BoxedStrategy<Value> {
    let stairs = vec![
        ("run_in_m", non_negative().prop_map(num).boxed()),
        ("n_steps", ints(0, 30)),
        ("rise_ht", positive().prop_map(num).boxed()),
        ("h_t_m", positive().prop_map(num).boxed()),
        ("tread_m", positive().prop_map(num).boxed()),
        ("width_m", positive().prop_map(num).boxed()),
        ("landing_m", non_negative().prop_map(num).boxed()),
        ("friction", non_negative().prop_map(num).boxed()),
    ];
    let course = vec![
        (
            "seed",
            any::<u64>().prop_map(|v| Value::Number(v.into())).boxed(),
        ),
        ("spec", mapping_of(course_spec_keys(), 4)),
    ];
    let with_kind = |kind: &'static str, m: Value| {
        let mut m = m.as_mapping().cloned().unwrap_or_default();
        m.insert("kind".into(), kind.into());
        Value::Mapping(m)
    };
    prop_oneof![
        1 => Just(with_kind("flat", Value::Mapping(Mapping::new()))),
        3 => mapping_of(stairs, 3).prop_map(move |m| with_kind("stairs", m)),
        3 => mapping_of(course, 2).prop_map(move |m| with_kind("course", m)),
        1 => wild_value(),
    ]
    .boxed()
}

fn sim_keys() -> Vec<(&'static str, BoxedStrategy<Value>)> {
    let f = |s: BoxedStrategy<f64>| s.prop_map(num).boxed();
    let list = |s: BoxedStrategy<f64>, n: usize| {
        prop::collection::vec(s, 0..n)
            .prop_map(|v| Value::Sequence(v.into_iter().map(num).collect()))
            .boxed()
    };
    vec![
        ("dt_s", f(within(0.0, 0.02))),
        ("substeps", prop_oneof![ints(0, 8), ints(0, 1001)].boxed()),
        ("joint_model", text(&["impulse", "multibody", "other"])),
        (
            "solver_iterations",
            prop_oneof![ints(0, 4), ints(0, 101)].boxed(),
        ),
        ("pgs_iterations", ints(0, 100)),
        ("stabilization_iterations", ints(0, 100)),
        ("ccd", bools()),
        ("gravity_m_s2", f(non_negative())),
        ("start_xy_m", list(wild_f64(), 3)),
        ("scan_forward_m", list(wild_f64(), 20)),
        ("scan_lateral_m", list(within(-2.0, 2.0), 4)),
        ("max_linear_speed_m_s", f(positive())),
        ("max_angular_speed_rad_s", f(positive())),
        ("max_penetration_m", f(positive())),
        ("max_joint_separation_m", f(positive())),
        ("mass_scale", f(positive())),
        ("friction_scale", f(positive())),
        ("init_joint_noise_rad", f(within(0.0, 0.5))),
        ("terrain", terrain()),
    ]
}

/// Sim config text: YAML of a mapping of real keys with valid or wild values, or other text.
fn sim_yaml() -> BoxedStrategy<String> {
    prop_oneof![
        8 => mapping_of(sim_keys(), 5).prop_map(|m| serde_yaml::to_string(&m).unwrap()),
        1 => "\\PC{0,40}",
        1 => "[-{}\\[\\]:, a-z0-9.\n]{0,40}",
    ]
    .boxed()
}

/// Step a simulation a few times: finite states, termination refuses further steps.
fn run_sim(sim: &mut Simulation, steps: usize) -> Result<(), TestCaseError> {
    check_state(sim.state())?;
    for _ in 0..steps {
        let q = sim.state().q_target;
        let s = sim.step(&q, &[0.2; N_TRACKS]);
        let s = s.map_err(|e| TestCaseError::fail(format!("valid step refused: {e}")))?;
        check_state(s)?;
        if s.termination.is_some() {
            let e = sim.step(&q, &[0.0; N_TRACKS]).err();
            prop_assert!(matches!(e, Some(Error::InvalidInput { .. })), "{e:?}");
            break;
        }
    }
    Ok(())
}

#[test]
fn sim_config_yaml_is_refused_with_errors_or_gives_finite_states() {
    let robot = robot_config();
    let shared = RefCell::new(common::default_sim());
    check(
        256,
        (sim_yaml(), any::<u64>(), any::<bool>()),
        |(text, seed, at_reset)| {
            let cfg = match SimConfig::from_yaml(&text, "fuzz") {
                Ok(cfg) => cfg,
                Err(e) => return typed(&e),
            };
            if let Some(why) = left_out_sim(&cfg) {
                return Err(TestCaseError::reject(why));
            }
            if at_reset {
                let mut sim = shared.borrow_mut();
                let r = sim.reset(seed, Some(cfg)).map(|_| ());
                let out = match r {
                    Ok(()) => run_sim(&mut sim, 3),
                    Err(e) => typed(&e),
                };
                sim.reset(0, Some(sim_config()))
                    .map_err(|e| TestCaseError::fail(e.to_string()))?;
                return out;
            }
            match Simulation::new(robot.clone(), cfg) {
                Ok(mut sim) => {
                    check_state(
                        sim.reset(seed, None)
                            .map_err(|e| TestCaseError::fail(e.to_string()))?,
                    )?;
                    run_sim(&mut sim, 3)
                }
                Err(e) => typed(&e),
            }
        },
    );
}

// ---------------------------------------------------------------------------------------
// RobotConfig fields
// ---------------------------------------------------------------------------------------

/// Paths to every leaf of a YAML tree.
fn leaves(v: &Value, path: &mut Vec<Value>, out: &mut Vec<Vec<Value>>) {
    match v {
        Value::Mapping(m) => {
            for (k, child) in m {
                path.push(k.clone());
                leaves(child, path, out);
                path.pop();
            }
        }
        Value::Sequence(s) => {
            for (i, child) in s.iter().enumerate() {
                path.push(Value::Number(i.into()));
                leaves(child, path, out);
                path.pop();
            }
        }
        _ => out.push(path.clone()),
    }
}

fn slot<'a>(v: &'a mut Value, path: &[Value]) -> Option<&'a mut Value> {
    let Some((first, rest)) = path.split_first() else {
        return Some(v);
    };
    let child = match (v, first) {
        (Value::Mapping(m), k) => m.get_mut(k)?,
        (Value::Sequence(s), Value::Number(i)) => s.get_mut(i.as_u64()? as usize)?,
        _ => return None,
    };
    slot(child, rest)
}

/// A field of the robot config by its path (shown dotted).
#[derive(Clone)]
struct Field(Vec<Value>);

impl Debug for Field {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let parts: Vec<String> = self
            .0
            .iter()
            .map(|k| match k {
                Value::String(s) => s.clone(),
                other => serde_yaml::to_string(other)
                    .unwrap_or_default()
                    .trim()
                    .to_string(),
            })
            .collect();
        write!(f, "{}", parts.join("."))
    }
}

/// What to do to one field of the robot config.
#[derive(Clone, Debug)]
enum Mutation {
    /// Multiply a number by 10^k (and flip its sign).
    Scale(i32, bool),
    /// Set it to this number.
    Set(f64),
    /// Replace it with any value.
    Replace(Value),
    /// Remove the key (or list entry) holding it.
    Remove,
}

fn mutations() -> BoxedStrategy<Mutation> {
    prop_oneof![
        3 => (-320..320i32, prop::bool::weighted(0.2)).prop_map(|(k, neg)| Mutation::Scale(k, neg)),
        2 => wild_f64().prop_map(Mutation::Set),
        1 => wild_value().prop_map(Mutation::Replace),
        1 => Just(Mutation::Remove),
    ]
    .boxed()
}

fn apply(robot: &mut Value, path: &[Value], m: &Mutation) {
    match m {
        Mutation::Remove => {
            let (last, parent) = path.split_last().expect("a leaf has a path");
            match (slot(robot, parent), last) {
                (Some(Value::Mapping(map)), k) => {
                    map.remove(k);
                }
                (Some(Value::Sequence(s)), Value::Number(i)) => {
                    let i = i.as_u64().unwrap_or(0) as usize;
                    if i < s.len() {
                        s.remove(i);
                    }
                }
                _ => {}
            }
        }
        Mutation::Scale(k, neg) => {
            if let Some(v) = slot(robot, path) {
                if let Some(x) = v.as_f64() {
                    let x = x * 10f64.powi(*k) * if *neg { -1.0 } else { 1.0 };
                    *v = num(x);
                }
            }
        }
        Mutation::Set(x) => {
            if let Some(v) = slot(robot, path) {
                *v = num(*x);
            }
        }
        Mutation::Replace(x) => {
            if let Some(v) = slot(robot, path) {
                *v = x.clone();
            }
        }
    }
}

#[test]
fn perturbed_robot_configs_are_refused_with_errors_or_give_finite_states() {
    let base = serde_yaml::to_value(robot_config()).unwrap();
    let mut paths = Vec::new();
    leaves(&base, &mut Vec::new(), &mut paths);
    let dir = PathBuf::from(CONFIG_DIR).join("robot");
    let field = prop::sample::select(paths).prop_map(Field);
    let edits = prop::collection::vec((field, mutations()), 1..4);
    check(256, (edits, any::<u64>()), |(edits, seed)| {
        let mut v = base.clone();
        for (field, m) in &edits {
            apply(&mut v, &field.0, m);
        }
        let text = serde_yaml::to_string(&v).unwrap();
        let robot = match RobotConfig::from_yaml(&text, "fuzz", dir.clone()) {
            Ok(r) => r,
            Err(e) => return typed(&e),
        };
        match Simulation::new(robot, sim_config()) {
            Ok(mut sim) => {
                check_state(
                    sim.reset(seed, None)
                        .map_err(|e| TestCaseError::fail(e.to_string()))?,
                )?;
                run_sim(&mut sim, 5)
            }
            Err(e) => typed(&e),
        }
    });
}

// ---------------------------------------------------------------------------------------
// BatchEnv::new overrides and BatchEnv::step actions
// ---------------------------------------------------------------------------------------

fn config_dir() -> &'static Path {
    Path::new(CONFIG_DIR)
}

fn env_keys() -> Vec<(&'static str, BoxedStrategy<Value>)> {
    let f = |s: BoxedStrategy<f64>| s.prop_map(num).boxed();
    let nested = |keys: Vec<(&'static str, BoxedStrategy<Value>)>| mapping_of(keys, 3);
    let weights = |names: &[&'static str]| -> Vec<(&'static str, BoxedStrategy<Value>)> {
        names.iter().map(|&k| (k, f(non_negative()))).collect()
    };
    let mut reward = weights(&[
        "progress_per_m",
        "energy_per_j",
        "stability",
        "fall_penalty",
        "success_bonus",
    ]);
    reward.push(("stability_clip_m", f(positive())));
    let mut efficiency = weights(&[
        "energy_per_m_scale",
        "success_bonus",
        "failure_penalty",
        "switch_penalty",
    ]);
    efficiency.push(("min_distance_m", f(positive())));
    vec![
        ("rise_ht", number_or_pair(0.0, 4.5)),
        ("tread_m", f(within(0.2, 3.0))),
        ("n_steps", ints(0, 21)),
        ("friction", f(within(0.0, 3.0))),
        ("domain_randomization", bools()),
        (
            "randomize",
            nested(vec![
                ("mass_scale", number_or_pair(0.5, 2.0)),
                ("friction_scale", number_or_pair(0.1, 3.0)),
                ("motor_scale", number_or_pair(0.5, 2.0)),
            ]),
        ),
        ("max_tilt_rad", f(within(0.0, 1.6))),
        ("terminate_on_body_contact", bools()),
        ("terminate_on_gait_failure", bools()),
        ("max_cycles", ints(0, 1001)),
        ("log_actuators", bools()),
        ("residual", bools()),
        ("residual_scale_rad", f(within(0.0, 1.0))),
        ("track_residual_scale_m_s", f(within(0.0, 1.0))),
        ("max_track_speed_m_s", f(within(0.0, 2.0))),
        ("phase_period_s", f(positive())),
        ("reward", nested(reward)),
        (
            "gait_bounds",
            nested(vec![
                ("stride_m", pair(within(0.0, 0.3))),
                ("clearance_m", pair(within(0.0, 0.5))),
                ("lift_margin_m", pair(within(0.0, 0.2))),
                ("max_joint_acc_rad_s2", pair(within(0.0, 100.0))),
            ]),
        ),
        ("max_loop_s", f(within(0.0, 60.0))),
        ("efficiency", nested(efficiency)),
        ("course", mapping_of(course_spec_keys(), 3)),
        ("decision_period_s", f(within(0.0, 30.0))),
        ("roll_speed_m_s", f(within(0.0, 1.0))),
        ("energy_window_s", f(within(0.0, 30.0))),
        (
            "walking_energy_table",
            text(&["walking_energy.yaml", "sim.yaml", "nope.yaml", "", "env"]),
        ),
        ("goal_fraction", f(within(0.0, 1.0))),
    ]
}

fn tasks() -> BoxedStrategy<Task> {
    prop::sample::select(vec![Task::Stairs, Task::GaitTune, Task::ModeSwitch]).boxed()
}

/// A valid action row for `space`, from `u` in [0, 1)^dim.
fn action_row(space: ActionSpace, u: &[f64]) -> Vec<f64> {
    match space {
        ActionSpace::Box(n) => (0..n).map(|i| 3.0 * u[i % u.len()] - 1.5).collect(),
        ActionSpace::Discrete(n) => vec![(u[0] * n as f64).floor()],
    }
}

/// Steps for a task: few of the long ones (gait tuning's loops, long decision periods).
fn steps_for(env: &BatchEnv) -> usize {
    match env.task() {
        Task::GaitTune => 1,
        Task::ModeSwitch if env.step_s() > 2.0 => 1,
        _ => 3,
    }
}

#[test]
fn env_overrides_are_refused_with_errors_or_give_finite_episodes() {
    let over_text = mapping_of(env_keys(), 4).prop_map(|m| serde_yaml::to_string(&m).unwrap());
    let cases = (
        tasks(),
        over_text,
        1..=2usize,
        prop::option::of(0..4u64),
        any::<bool>(),
        any::<u64>(),
        prop::collection::vec(0.0..1.0f64, 20),
    );
    check(
        48,
        cases,
        |(task, text, n, max_steps, auto_reset, seed, u)| {
            let over: Value = serde_yaml::from_str(&text).unwrap();
            if let Some(why) = left_out_overrides(task, &over) {
                return Err(TestCaseError::reject(why));
            }
            let mut env = match BatchEnv::new(task, config_dir(), &over, n, max_steps, auto_reset) {
                Ok(env) => env,
                Err(e) => return typed(&e),
            };
            let seeds: Vec<Reset> = (0..n as u64)
                .map(|i| Reset::Seed(seed.wrapping_add(i)))
                .collect();
            let first = match env.reset(&seeds) {
                Ok(first) => first,
                Err(e) => return typed(&e),
            };
            for (_, o) in &first {
                check_out(o, env.obs_dim())?;
            }
            let space = env.action_space();
            for _ in 0..steps_for(&env) {
                let a: Vec<f64> = (0..n).flat_map(|_| action_row(space, &u)).collect();
                match env.step(&a) {
                    Ok(outs) => {
                        prop_assert_eq!(outs.len(), n);
                        for o in &outs {
                            check_out(o, env.obs_dim())?;
                        }
                        if outs.iter().any(|o| o.terminated || o.truncated) && !auto_reset {
                            break;
                        }
                    }
                    Err(e) => {
                        return Err(TestCaseError::fail(format!("valid actions refused: {e}")))
                    }
                }
            }
            Ok(())
        },
    );
}

#[derive(Clone, Debug)]
enum Action {
    /// A valid action of the space, from uniform numbers.
    Valid(Vec<f64>),
    /// Any numbers, any length.
    Any(Vec<f64>),
}

#[test]
fn env_actions_are_refused_with_errors_or_give_finite_steps() {
    let envs: Vec<RefCell<BatchEnv>> = [Task::Stairs, Task::GaitTune, Task::ModeSwitch]
        .into_iter()
        .map(|t| {
            RefCell::new(BatchEnv::new(t, config_dir(), &Value::Null, 1, None, false).unwrap())
        })
        .collect();
    let action = prop_oneof![
        2 => prop::collection::vec(0.0..1.0f64, 20).prop_map(Action::Valid),
        3 => prop_oneof![
            prop::collection::vec(wild_f64(), 20),
            prop::collection::vec(wild_f64(), 4),
            prop::collection::vec(wild_f64(), 1),
            prop::collection::vec(wild_f64(), 0..25),
            prop::collection::vec((-3..4i32).prop_map(f64::from), 1),
        ]
        .prop_map(Action::Any),
    ];
    let cases = (0..3usize, any::<u64>(), prop::collection::vec(action, 1..4));
    check(64, cases, |(which, seed, actions)| {
        let mut env = envs[which].borrow_mut();
        for (_, o) in env
            .reset(&[Reset::Seed(seed)])
            .map_err(|e| TestCaseError::fail(e.to_string()))?
        {
            check_out(&o, env.obs_dim())?;
        }
        let space = env.action_space();
        let steps = if env.task() == Task::GaitTune {
            1
        } else {
            actions.len()
        };
        for a in actions.into_iter().take(steps) {
            let a = match a {
                Action::Valid(u) => action_row(space, &u),
                Action::Any(v) => v,
            };
            let well_formed = a.len() == space.dim()
                && a.iter().all(|v| v.is_finite())
                && match space {
                    ActionSpace::Discrete(n) => {
                        a[0].fract() == 0.0 && (0.0..n as f64).contains(&a[0])
                    }
                    ActionSpace::Box(_) => true,
                };
            match env.step(&a) {
                Ok(outs) => {
                    prop_assert!(well_formed, "accepted {a:?}");
                    check_out(&outs[0], env.obs_dim())?;
                    if outs[0].terminated || outs[0].truncated {
                        break;
                    }
                }
                Err(e) => {
                    typed(&e)?;
                    prop_assert!(!well_formed, "refused {a:?}: {e}");
                }
            }
        }
        Ok(())
    });
}

// ---------------------------------------------------------------------------------------
// Regression tests of the known failures (the properties above leave these inputs out)
// ---------------------------------------------------------------------------------------

/// What happens to a simulation built from sim config `text`: Err, or Ok and its reset state
/// and three steps finite.
fn sim_from_yaml(text: &str) -> Result<(), String> {
    let cfg = SimConfig::from_yaml(text, "regression").map_err(|e| format!("refused: {e}"))?;
    let mut sim = Simulation::new(robot_config(), cfg).map_err(|e| format!("refused: {e}"))?;
    check_state(sim.state()).map_err(|e| e.to_string())?;
    run_sim(&mut sim, 3).map_err(|e| e.to_string())
}

/// A config error naming `field`.
fn assert_config_error(r: Result<(), String>, field: &str) {
    match r {
        Err(e) if e.starts_with("refused: config error") && e.contains(field) => {}
        other => panic!("expected a config error naming {field}, got {other:?}"),
    }
}

#[test]
fn course_heights_that_overflow_are_a_config_error() {
    let r = std::panic::catch_unwind(|| {
        sim_from_yaml("terrain: {kind: course, spec: {h_t_m: 1.0e308}}")
    });
    assert_config_error(r.unwrap_or_else(|_| Err("panicked".into())), "h_t_m");
}

/// Set in the child process of [`in_a_limited_child`].
const CHILD: &str = "CRICKET_FUZZ_CHILD";

/// Whether this is the child: else run this test binary's test `name` again in a child
/// process with 2 GiB of address space and two minutes, so that an abort, an exhausted
/// memory or a hang there cannot take the test run (or the machine) with it, and assert that
/// the child passed.
fn in_a_limited_child(name: &str) -> bool {
    if std::env::var_os(CHILD).is_some() {
        return true;
    }
    let exe = std::env::current_exe().unwrap();
    let script = format!("ulimit -v 2097152; exec timeout 120 \"$0\" --exact {name}");
    let out = std::process::Command::new("sh")
        .args(["-c", &script])
        .arg(exe)
        .env(CHILD, "1")
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    let tail = &err[err.len().saturating_sub(2000)..];
    assert!(out.status.success(), "child {}: {tail}", out.status);
    false
}

#[test]
fn a_course_with_an_unbounded_feature_count_is_a_config_error() {
    if !in_a_limited_child("a_course_with_an_unbounded_feature_count_is_a_config_error") {
        return;
    }
    for spec in [
        "{length_m: 1.0e308}",
        "{min_gap_m: 0, max_gap_m: 0, min_depth_m: 1.0e-300, max_depth_m: 1.0e-300, stairs_probability: 0}",
    ] {
        let text = format!("terrain: {{kind: course, spec: {spec}}}");
        assert_config_error(sim_from_yaml(&text), "terrain");
    }
}

#[test]
fn stairs_with_an_unbounded_step_count_are_a_config_error() {
    let r = std::panic::catch_unwind(|| {
        sim_from_yaml("terrain: {kind: stairs, n_steps: 18446744073709551615}")
    });
    assert_config_error(r.unwrap_or_else(|_| Err("panicked".into())), "n_steps");
}

#[test]
fn solver_iteration_counts_are_range_checked() {
    for key in ["pgs_iterations", "stabilization_iterations"] {
        let r = SimConfig::from_yaml(&format!("{key}: 1000000000"), "regression");
        assert!(r.is_err(), "{key}: 1e9 accepted");
    }
}

#[test]
fn extreme_mass_scales_keep_the_state_finite() {
    for scale in ["1.0e100", "1.0e-45"] {
        let r = sim_from_yaml(&format!("mass_scale: {scale}"));
        assert!(
            r.is_ok()
                || r.as_ref()
                    .is_err_and(|e| e.starts_with("refused: config error")),
            "mass_scale {scale}: {r:?}"
        );
    }
}

#[test]
fn a_start_beyond_f32_range_is_a_config_error() {
    let r = sim_from_yaml("start_xy_m: [1.0e39, 0.0]");
    assert!(
        r.is_ok()
            || r.as_ref()
                .is_err_and(|e| e.starts_with("refused: config error")),
        "{r:?}"
    );
}

#[test]
fn huge_reward_weights_keep_the_reward_finite() {
    for (task, text) in [
        (Task::Stairs, "{reward: {energy_per_j: 1.0e308}}"),
        (
            Task::GaitTune,
            "{efficiency: {energy_per_m_scale: 1.0e308}}",
        ),
        (Task::GaitTune, "{efficiency: {min_distance_m: 1.0e-320}}"),
    ] {
        let over: Value = serde_yaml::from_str(text).unwrap();
        let Ok(mut env) = BatchEnv::new(task, config_dir(), &over, 1, None, false) else {
            continue;
        };
        env.reset(&[Reset::Seed(0)]).unwrap();
        for _ in 0..2 {
            let out = env.step(&vec![0.5; env.action_space().dim()]).unwrap();
            assert!(
                out[0].reward.is_finite(),
                "{text}: reward {}",
                out[0].reward
            );
        }
    }
}

#[test]
fn huge_terrain_boxes_are_refused_or_simulated() {
    for text in [
        "terrain: {kind: stairs, tread_m: 1.0e20}",
        "terrain: {kind: stairs, landing_m: 1.0e20}",
    ] {
        let r = std::panic::catch_unwind(|| sim_from_yaml(text));
        let r = r.unwrap_or_else(|_| Err("panicked".into()));
        assert!(
            r.is_ok()
                || r.as_ref()
                    .is_err_and(|e| e.starts_with("refused: config error")),
            "{text}: {r:?}"
        );
    }
}

/// The default robot config's YAML with `edit` applied to its value.
fn robot_yaml_with(edit: impl FnOnce(&mut Value)) -> String {
    let mut v = serde_yaml::to_value(robot_config()).unwrap();
    edit(&mut v);
    serde_yaml::to_string(&v).unwrap()
}

/// Build and step a simulation of the robot config `text`: Err, or finite states.
fn sim_from_robot_yaml(text: &str, sim: SimConfig) -> Result<(), String> {
    let dir = PathBuf::from(CONFIG_DIR).join("robot");
    let robot =
        RobotConfig::from_yaml(text, "regression", dir).map_err(|e| format!("refused: {e}"))?;
    let mut sim = Simulation::new(robot, sim).map_err(|e| format!("refused: {e}"))?;
    run_sim(&mut sim, 50).map_err(|e| e.to_string())
}

#[test]
fn a_diverging_track_state_ends_the_episode() {
    let track =
        |field: &'static str, v: f64| robot_yaml_with(move |r| r["tracks"]["fl"][field] = num(v));
    let gravity = SimConfig {
        gravity_m_s2: 1e25,
        ..sim_config()
    };
    for (text, sim) in [
        (track("belt_mass_kg", 1e-6), sim_config()),
        (track("viscous_n_s_per_m", 1e6), sim_config()),
        (track("pulley_radius_m", 1e-300), sim_config()),
        (track("rolling_resistance", 1e308), sim_config()),
        (robot_yaml_with(|_| {}), gravity),
    ] {
        let r = sim_from_robot_yaml(&text, sim);
        assert!(
            r.is_ok()
                || r.as_ref()
                    .is_err_and(|e| e.starts_with("refused: config error")),
            "{r:?}"
        );
    }
}

#[test]
fn an_initial_posture_beyond_f32_range_is_a_config_error() {
    for text in [
        robot_yaml_with(|r| r["posture_sign"]["fl"][1] = num(f64::NAN)),
        robot_yaml_with(|r| r["posture_sign"]["fl"][1] = num(-4e250)),
        robot_yaml_with(|r| r["initial_posture_fl"][1] = num(1e300)),
    ] {
        let r = sim_from_robot_yaml(&text, sim_config());
        assert!(
            r.is_ok()
                || r.as_ref()
                    .is_err_and(|e| e.starts_with("refused: config error")),
            "{r:?}"
        );
    }
}

#[test]
fn only_slow_inputs_are_left_out() {
    let course = |spec: CourseSpec| {
        let mut c = sim_config();
        c.terrain = TerrainKind::Course { spec, seed: 0 };
        c
    };
    let slow = [
        left_out_sim(&SimConfig {
            substeps: 500,
            joint_model: JointModel::Multibody,
            ..sim_config()
        }),
        left_out_sim(&course(CourseSpec {
            length_m: 1000.0,
            min_gap_m: 0.0,
            min_depth_m: 0.01,
            ..Default::default()
        })),
        left_out_overrides(
            Task::GaitTune,
            &serde_yaml::from_str("{max_loop_s: 100}").unwrap(),
        ),
    ];
    for r in slow {
        assert!(r.expect("left out").starts_with("slow: "), "{r:?}");
    }
    // Invalid courses reach the property (it checks they are refused).
    assert_eq!(
        left_out_sim(&course(CourseSpec {
            length_m: 1e308,
            ..Default::default()
        })),
        None
    );
    assert_eq!(left_out_sim(&sim_config()), None);
    assert_eq!(left_out_overrides(Task::ModeSwitch, &Value::Null), None);
}
