//! Criterion benchmarks of one control period (`Simulation::step`).
//!
//! Run with `cargo bench -p cricket_env --bench sim`. Two groups, each for the impulse and
//! the multibody joint model:
//! - `flat_rolling`: flat ground, joint targets fixed at the initial posture, belts at 0.2 m/s;
//! - `stairs_moving_targets`: one step of 2·h_t (default `StairsSpec` otherwise), start at
//!   x = 0, every joint target = initial posture + 0.15·sin(2π·0.5·t + φ_k), belts at 0.1 m/s.
//!
//! One iteration is one `step` call (`dt_s × substeps` of simulated time). A termination, or
//! 20 s of episode time, resets the episode inside the timed loop (terminations are counted
//! and printed; a reset costs about as much as a few steps). For the real-time factor
//! and the joint-separation figures see `examples/bench_report.rs` and `docs/performance.md`.

use std::f64::consts::PI;
use std::hint::black_box;
use std::time::Duration;

use cricket_env::physics::terrain::StairsSpec;
use cricket_env::{JointModel, Simulation, TerrainKind, N_JOINTS, N_TRACKS};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

const CONFIG_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs");
/// Episodes are cut at this much simulated time (as in `bench_report`), so the robot stays
/// near the staircase however many iterations criterion asks for.
const EPISODE_S: f64 = 20.0;

fn model_name(m: JointModel) -> &'static str {
    match m {
        JointModel::Impulse => "impulse",
        JointModel::Multibody => "multibody",
    }
}

/// A simulation on `terrain` with `model`, everything else from `configs/sim.yaml`.
fn make_sim(terrain: TerrainKind, model: JointModel) -> Simulation {
    let mut sim = Simulation::from_config_dir(CONFIG_DIR).expect("load configs");
    let mut cfg = sim.sim_config().clone();
    cfg.joint_model = model;
    cfg.terrain = terrain;
    cfg.start_xy_m = [0.0, 0.0];
    sim.reset(0, Some(cfg)).expect("reset");
    sim
}

/// Benchmark one control step per iteration; `targets(q0, t)` gives the joint targets.
fn bench_scenario(
    c: &mut Criterion,
    group_name: &str,
    terrain: TerrainKind,
    belt_speed: f64,
    targets: fn(&[f64; N_JOINTS], f64) -> [f64; N_JOINTS],
) {
    let mut group = c.benchmark_group(group_name);
    group
        .sample_size(20)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3))
        .throughput(Throughput::Elements(1));
    for model in [JointModel::Impulse, JointModel::Multibody] {
        let mut sim = make_sim(terrain.clone(), model);
        let q0 = sim.state().q_target;
        let belts = [belt_speed; N_TRACKS];
        let mut terminations = 0u64;
        let mut steps = 0u64;
        group.bench_function(model_name(model), |b| {
            b.iter(|| {
                let q = targets(&q0, sim.state().time_s);
                let done = {
                    let s = sim.step(black_box(&q), black_box(&belts)).expect("step");
                    s.termination.is_some()
                };
                steps += 1;
                if done {
                    terminations += 1;
                }
                if done || sim.state().time_s >= EPISODE_S {
                    sim.reset(0, None).expect("reset");
                }
            })
        });
        let sim_s = steps as f64 * sim.sim_config().control_period_s();
        println!(
            "{group_name}/{}: {steps} control steps ({sim_s:.1} s simulated), {terminations} \
             terminations",
            model_name(model)
        );
    }
    group.finish();
}

fn fixed_targets(q0: &[f64; N_JOINTS], _t: f64) -> [f64; N_JOINTS] {
    *q0
}

fn moving_targets(q0: &[f64; N_JOINTS], t: f64) -> [f64; N_JOINTS] {
    let mut q = *q0;
    for (k, qk) in q.iter_mut().enumerate() {
        let phase = 2.0 * PI * k as f64 / N_JOINTS as f64;
        *qk += 0.15 * (2.0 * PI * 0.5 * t + phase).sin();
    }
    q
}

fn flat_rolling(c: &mut Criterion) {
    bench_scenario(c, "flat_rolling", TerrainKind::Flat, 0.2, fixed_targets);
}

fn stairs_moving_targets(c: &mut Criterion) {
    let stairs = TerrainKind::Stairs(StairsSpec {
        rise_ht: 2.0,
        ..StairsSpec::default()
    });
    bench_scenario(c, "stairs_moving_targets", stairs, 0.1, moving_targets);
}

criterion_group!(benches, flat_rolling, stairs_moving_targets);
criterion_main!(benches);
