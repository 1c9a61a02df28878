//! The environments' core (rust_env/src/env): spaces, determinism, energy bookkeeping, the
//! batch against single environments, errors.

use std::path::PathBuf;

use cricket_env::env::{ActionSpace, BatchEnv, Reset, StepOut, Task};

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../configs")
}

fn batch(task: Task, n: usize, over: &str) -> BatchEnv {
    let over: serde_yaml::Value = serde_yaml::from_str(over).unwrap();
    BatchEnv::new(task, &dir(), &over, n, None, false).unwrap()
}

fn run(
    env: &mut BatchEnv,
    seeds: &[u64],
    steps: usize,
    action: impl Fn(usize, usize) -> f64,
) -> Vec<Vec<StepOut>> {
    let dim = env.action_space().dim();
    let first: Vec<StepOut> = env
        .reset(&seeds.iter().map(|&s| Reset::Seed(s)).collect::<Vec<_>>())
        .unwrap()
        .into_iter()
        .map(|(_, o)| o)
        .collect();
    let mut all = vec![first];
    for k in 0..steps {
        let a: Vec<f64> = (0..env.len() * dim).map(|i| action(k, i % dim)).collect();
        let out = env.step(&a).unwrap();
        let done = out.iter().any(|o| o.terminated || o.truncated);
        all.push(out);
        if done {
            break;
        }
    }
    all
}

#[test]
fn stairs_residual_steps_deterministically_and_counts_energy() {
    let mut env = batch(Task::Stairs, 2, "{}");
    assert_eq!(env.action_space(), ActionSpace::Box(20));
    let wiggle = |k: usize, i: usize| (0.3 * ((k * 7 + i) as f64).sin()).clamp(-1.0, 1.0);
    let a = run(&mut env, &[3, 3], 150, wiggle);
    for step in &a {
        assert_eq!(step[0].obs.len(), env.obs_dim());
        // Same seed, same actions: identical observations in both environments.
        assert_eq!(step[0].obs, step[1].obs);
        assert!(step[0].obs.iter().all(|x| x.is_finite()));
    }
    let sum: f64 = a[1..]
        .iter()
        .map(|s| s[0].info.value("step_energy_j").unwrap())
        .sum();
    let last = &a.last().unwrap()[0].info;
    let total = last.value("energy_j").unwrap();
    assert!(total > 1.0, "the gait spends energy: {total}");
    assert!(
        (sum - total).abs() <= 1e-9 * total.max(1.0),
        "{sum} vs {total}"
    );
    // A second batch from the same seeds repeats the first exactly.
    let mut env2 = batch(Task::Stairs, 1, "{}");
    let b = run(&mut env2, &[3], 150, wiggle);
    for (x, y) in a.iter().zip(&b) {
        assert_eq!(x[0].obs, y[0].obs);
        assert_eq!(x[0].reward, y[0].reward);
    }
}

#[test]
fn bad_actions_are_errors_naming_the_action() {
    let mut env = batch(Task::Stairs, 1, "{residual: false}");
    env.reset(&[Reset::Seed(0)]).unwrap();
    let e = env.step(&[0.0; 19]).unwrap_err().to_string();
    assert!(e.contains("action") && e.contains("20"), "{e}");
    let mut a = [0.0; 20];
    a[4] = f64::NAN;
    let e = env.step(&a).unwrap_err().to_string();
    assert!(e.contains("element 4"), "{e}");
    // The environment still works after a refused action.
    env.step(&[0.0; 20]).unwrap();
}

#[test]
fn truncation_and_auto_reset() {
    let over: serde_yaml::Value = serde_yaml::from_str("{residual: false}").unwrap();
    let mut env = BatchEnv::new(Task::Stairs, &dir(), &over, 1, Some(5), true).unwrap();
    env.reset(&[Reset::Seed(1)]).unwrap();
    for k in 1..=5 {
        let o = env.step(&[0.0; 20]).unwrap().remove(0);
        assert_eq!(o.truncated, k == 5);
        assert_eq!(o.final_obs.is_some(), k == 5);
    }
    // The new episode runs.
    let o = env.step(&[0.0; 20]).unwrap().remove(0);
    assert!(!o.truncated);
}

#[test]
fn gait_tune_runs_loops() {
    let mut env = batch(Task::GaitTune, 1, "{}");
    assert_eq!(env.action_space(), ActionSpace::Box(4));
    let a = run(&mut env, &[0], 6, |_, _| 0.0);
    assert!(a.len() >= 2);
    for s in &a[1..] {
        let i = &s[0].info;
        assert!(i.value("loop_energy_j").unwrap() >= 0.0);
        assert!(s[0].reward.is_finite());
    }
}

#[test]
fn mode_switch_rolls_walks_and_counts_switches() {
    let mut env = batch(Task::ModeSwitch, 1, "{decision_period_s: 0.5}");
    assert_eq!(env.action_space(), ActionSpace::Discrete(2));
    // Roll for 4 s: the body advances at about the commanded speed.
    let a = run(&mut env, &[5], 8, |_, _| 0.0);
    let i = &a.last().unwrap()[0].info;
    assert!(
        i.value("progress_m").unwrap() > 0.3,
        "{:?}",
        i.value("progress_m")
    );
    assert_eq!(i.value("switches").unwrap(), 0.0);
    assert_eq!(i.value("mode").unwrap(), 0.0);
    // Then walk: one switch, the walking mode is reported, and a bad action is refused.
    let o = env.step(&[1.0]).unwrap().remove(0);
    assert_eq!(o.info.value("mode").unwrap(), 1.0);
    assert_eq!(o.info.value("switches").unwrap(), 1.0);
    let e = env.step(&[2.0]).unwrap_err().to_string();
    assert!(e.contains("[0, 2)"), "{e}");
}

#[test]
fn a_batch_shared_among_threads_matches_single_environments() {
    // Five environments on at most two threads: the calling thread and a helper take them
    // in turn, in whatever order they get to them; each must still step as if alone.
    let n = 5;
    let seeds: Vec<u64> = (20..20 + n as u64).collect();
    let wiggle = |k: usize, i: usize| (0.5 * ((k * 3 + i) as f64).cos()).clamp(-1.0, 1.0);
    let mut many = batch(Task::Stairs, n, "{}");
    let a = run(&mut many, &seeds, 60, wiggle);
    for (e, &seed) in seeds.iter().enumerate() {
        let mut one = batch(Task::Stairs, 1, "{}");
        let b = run(&mut one, &[seed], 60, wiggle);
        // The batch stops at the first episode end; a single environment ends no earlier.
        assert!(b.len() >= a.len(), "environment {e} ended early when alone");
        for (k, (x, y)) in a.iter().zip(&b).enumerate() {
            assert_eq!(x[e].obs, y[0].obs, "environment {e}, step {k}");
            assert_eq!(x[e].reward, y[0].reward, "environment {e}, step {k}");
        }
    }
    // Dropping a batch mid-episode closes every environment cleanly.
    drop(many);
}

/// Copy the folder `from` into `to`, recursively.
fn copy_dir(from: &std::path::Path, to: &std::path::Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let entry = entry.unwrap();
        let dest = to.join(entry.file_name());
        if entry.file_type().unwrap().is_dir() {
            copy_dir(&entry.path(), &dest);
        } else {
            std::fs::copy(entry.path(), dest).unwrap();
        }
    }
}

#[test]
fn config_files_are_read_once_when_the_environment_is_made() {
    // Every file an episode uses, overwritten with text that would fail to parse after the
    // environment was made: if a reset read any of them again, it would fail or differ.
    for task in [Task::Stairs, Task::ModeSwitch] {
        let tmp = std::env::temp_dir().join(format!(
            "cricket_env_read_once_{}_{task:?}",
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&tmp);
        copy_dir(&dir(), &tmp);
        let over: serde_yaml::Value = serde_yaml::from_str("{max_cycles: 2}").unwrap();
        let mut env = BatchEnv::new(task, &tmp, &over, 1, None, false).unwrap();
        // Residual actions for the stairs; roll, then walk, for the mode switch.
        let action = |k: usize, i: usize| match task {
            Task::ModeSwitch => (k / 3 % 2) as f64,
            _ => 0.1 * ((k + i) % 3) as f64 - 0.1,
        };
        let before = run(&mut env, &[7], 8, action);
        for file in [
            "robot/cricket.yaml",
            "robot/cricket.urdf",
            "gait/climb.yaml",
            "gait/roll.yaml",
            "sim.yaml",
            "walking_energy.yaml",
            "env/common.yaml",
            "env/stairs.yaml",
            "env/mode_switch.yaml",
        ] {
            std::fs::write(tmp.join(file), "not: [valid").unwrap();
        }
        let after = run(&mut env, &[7], 8, action);
        assert_eq!(before.len(), after.len(), "{task:?}");
        assert_eq!(
            before, after,
            "{task:?}: the episode changed after its files were edited"
        );
        // A new environment made from the broken files fails with a config error.
        let err = BatchEnv::new(task, &tmp, &over, 1, None, false).err();
        std::fs::remove_dir_all(&tmp).ok();
        assert!(
            matches!(err, Some(cricket_env::Error::Config { .. })),
            "{err:?}"
        );
    }
}
