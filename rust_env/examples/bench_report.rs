//! Speed, memory and joint-error report of the simulation core, printed as Markdown.
//!
//! Run with `cargo run --release --example bench_report`. Everything runs on one thread.
//! For each scenario (flat rolling, stairs with moving joint targets) and each joint model
//! (impulse, multibody) it simulates 1 s of warm-up and then 20 s of simulated time, timed
//! with `std::time::Instant` (`--repeats N` times, default 3; the median is reported). It then measures the resident memory of one simulation and the
//! joint-separation error of a robot standing still on flat ground. The results are written
//! up in `docs/performance.md`.

use std::collections::BTreeMap;
use std::f64::consts::PI;
use std::time::Instant;

use cricket_env::physics::terrain::StairsSpec;
use cricket_env::{JointModel, SimConfig, Simulation, TerrainKind, N_JOINTS, N_TRACKS};

const CONFIG_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs");
const WARMUP_S: f64 = 1.0;
const RUN_S: f64 = 20.0;
const LOAD_S: f64 = 5.0;
const N_MEMORY_SIMS: usize = 16;

#[derive(Clone, Copy, PartialEq)]
enum Scenario {
    /// Flat ground, fixed targets (the initial posture), belts at 0.2 m/s.
    FlatRolling,
    /// One step of 2·h_t, joint targets swinging ±0.15 rad at 0.5 Hz, belts at 0.1 m/s.
    StairsMoving,
}

impl Scenario {
    fn name(self) -> &'static str {
        match self {
            Scenario::FlatRolling => "flat rolling 0.2 m/s",
            Scenario::StairsMoving => "stairs (2 h_t), moving targets",
        }
    }

    fn belt_speed(self) -> f64 {
        match self {
            Scenario::FlatRolling => 0.2,
            Scenario::StairsMoving => 0.1,
        }
    }

    fn terrain(self) -> TerrainKind {
        match self {
            Scenario::FlatRolling => TerrainKind::Flat,
            Scenario::StairsMoving => TerrainKind::Stairs(StairsSpec {
                rise_ht: 2.0,
                ..StairsSpec::default()
            }),
        }
    }

    /// The joint targets at episode time `t` (s), from the initial posture `q0`.
    fn targets(self, q0: &[f64; N_JOINTS], t: f64) -> [f64; N_JOINTS] {
        let mut q = *q0;
        if self == Scenario::StairsMoving {
            for (k, qk) in q.iter_mut().enumerate() {
                let phase = 2.0 * PI * k as f64 / N_JOINTS as f64;
                *qk += 0.15 * (2.0 * PI * 0.5 * t + phase).sin();
            }
        }
        q
    }
}

fn model_name(m: JointModel) -> &'static str {
    match m {
        JointModel::Impulse => "impulse",
        JointModel::Multibody => "multibody",
    }
}

/// A simulation reset to `scenario` with `model`; returns it and its config.
fn make_sim(base: &Simulation, scenario: Scenario, model: JointModel) -> (Simulation, SimConfig) {
    let mut sim = Simulation::from_config_dir(CONFIG_DIR).expect("load configs");
    let mut cfg = base.sim_config().clone();
    cfg.joint_model = model;
    cfg.terrain = scenario.terrain();
    cfg.start_xy_m = [0.0, 0.0];
    sim.reset(0, Some(cfg.clone())).expect("reset");
    (sim, cfg)
}

#[derive(Default)]
struct RunStats {
    control_steps: u64,
    sim_s: f64,
    wall_s: f64,
    max_sep_m: f64,
    sum_sep_m: f64,
    terminations: u64,
    kinds: BTreeMap<&'static str, u64>,
}

/// Step `sim` for `duration_s` of simulated time; resets (and counts) on terminations.
/// The episode clock restarts at each reset, so the moving targets restart with it.
fn run(sim: &mut Simulation, cfg: &SimConfig, scenario: Scenario, duration_s: f64) -> RunStats {
    let period = cfg.control_period_s();
    let n = (duration_s / period).round() as u64;
    let q0 = sim.state().q_target;
    let belts = [scenario.belt_speed(); N_TRACKS];
    let mut stats = RunStats::default();
    let mut seed = 1;
    let start = Instant::now();
    for _ in 0..n {
        let targets = scenario.targets(&q0, sim.state().time_s);
        let s = sim.step(&targets, &belts).expect("step");
        stats.max_sep_m = stats.max_sep_m.max(s.max_joint_separation_m);
        stats.sum_sep_m += s.max_joint_separation_m;
        stats.control_steps += 1;
        if let Some(t) = &s.termination {
            stats.terminations += 1;
            *stats.kinds.entry(t.kind()).or_default() += 1;
            sim.reset(seed, None).expect("reset");
            seed += 1;
        }
    }
    stats.wall_s = start.elapsed().as_secs_f64();
    stats.sim_s = n as f64 * period;
    stats
}

/// " (kind: n, ...)" for the terminations of `a` and `b` together, or "" if none.
fn kinds_text(a: &RunStats, b: &RunStats) -> String {
    let mut all = a.kinds.clone();
    for (k, n) in &b.kinds {
        *all.entry(k).or_default() += n;
    }
    if all.is_empty() {
        return String::new();
    }
    let parts: Vec<String> = all.iter().map(|(k, n)| format!("{k}: {n}")).collect();
    format!(" ({})", parts.join(", "))
}

/// Resident set size of this process (bytes), from /proc/self/status.
fn vm_rss_bytes() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = text.lines().find(|l| l.starts_with("VmRSS:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

fn cpu_model() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".to_string())
}

fn mb(bytes: f64) -> f64 {
    bytes / (1024.0 * 1024.0)
}

/// Resident memory of one simulation: VmRSS around building one, then around building
/// `N_MEMORY_SIMS` more. Runs first, before anything else has touched the allocator.
fn memory_report() -> Vec<String> {
    let before = vm_rss_bytes();
    let one = Simulation::from_config_dir(CONFIG_DIR).expect("load configs");
    let after_one = vm_rss_bytes();
    let mut sims = Vec::with_capacity(N_MEMORY_SIMS);
    for _ in 0..N_MEMORY_SIMS {
        sims.push(Simulation::from_config_dir(CONFIG_DIR).expect("load configs"));
    }
    let after_all = vm_rss_bytes();
    drop(sims);
    drop(one);
    let (Some(b), Some(a1), Some(an)) = (before, after_one, after_all) else {
        return vec!["- /proc/self/status not readable: memory not measured".to_string()];
    };
    let many = an as f64 - a1 as f64;
    vec![
        format!(
            "- VmRSS before any simulation exists: {:.1} MB",
            mb(b as f64)
        ),
        format!(
            "- first simulation (VmRSS delta, includes one-off allocator growth): {:.2} MB",
            mb(a1 as f64 - b as f64)
        ),
        format!(
            "- {N_MEMORY_SIMS} more simulations: {:.2} MB, i.e. {:.3} MB each",
            mb(many),
            mb(many / N_MEMORY_SIMS as f64)
        ),
        format!(
            "- VmRSS with {} simulations: {:.1} MB",
            N_MEMORY_SIMS + 1,
            mb(an as f64)
        ),
    ]
}

fn main() {
    let memory = memory_report();
    // `--repeats N` (default 3): timed repeats per row.
    let args: Vec<String> = std::env::args().collect();
    let repeats: usize = args
        .iter()
        .position(|a| a == "--repeats")
        .and_then(|i| args.get(i + 1))
        .map(|v| v.parse().expect("--repeats takes a positive integer"))
        .unwrap_or(3)
        .max(1);
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    println!("# cricket_env benchmark report\n");
    println!("- CPU: {}", cpu_model());
    println!("- available parallelism: {threads} (this report uses one thread)");
    let base = Simulation::from_config_dir(CONFIG_DIR).expect("load configs");
    let d = base.sim_config();
    println!(
        "- default config: {} joints, dt {} s, {} substeps, {} solver iterations, {} PGS iterations",
        model_name(d.joint_model),
        d.dt_s,
        d.substeps,
        d.solver_iterations,
        d.pgs_iterations
    );
    println!(
        "- warm-up {WARMUP_S} s, then {RUN_S} s of simulated time, {repeats} repeats per row: \
         rates are the median repeat, the real-time factor range is (slowest-fastest)\n"
    );

    println!(
        "| scenario | joint model | dt_s | solver iters | physics steps/s | control steps/s \
         | real-time factor | max joint sep (mm) | mean joint sep (mm) | terminations |"
    );
    println!("|---|---|---|---|---|---|---|---|---|---|");
    for scenario in [Scenario::FlatRolling, Scenario::StairsMoving] {
        for model in [JointModel::Impulse, JointModel::Multibody] {
            // The trajectory is deterministic, so repeats differ only in wall time: report the
            // median repeat, and the range of real-time factors to show the machine's noise.
            let mut runs: Vec<(RunStats, RunStats, SimConfig)> = (0..repeats)
                .map(|_| {
                    let (mut sim, cfg) = make_sim(&base, scenario, model);
                    let warm = run(&mut sim, &cfg, scenario, WARMUP_S);
                    let s = run(&mut sim, &cfg, scenario, RUN_S);
                    (warm, s, cfg)
                })
                .collect();
            runs.sort_by(|a, b| a.1.wall_s.total_cmp(&b.1.wall_s));
            let rtf_best = runs[0].1.sim_s / runs[0].1.wall_s;
            let rtf_worst = runs[runs.len() - 1].1.sim_s / runs[runs.len() - 1].1.wall_s;
            let (warm, s, cfg) = &runs[runs.len() / 2];
            let control_rate = s.control_steps as f64 / s.wall_s;
            println!(
                "| {} | {} | {} | {} | {:.0} | {:.0} | {:.1}x ({:.1}-{:.1}) | {:.3} | {:.3} | {}{} |",
                scenario.name(),
                model_name(model),
                cfg.dt_s,
                cfg.solver_iterations,
                control_rate * cfg.substeps as f64,
                control_rate,
                s.sim_s / s.wall_s,
                rtf_worst,
                rtf_best,
                s.max_sep_m * 1e3,
                s.sum_sep_m / s.control_steps as f64 * 1e3,
                s.terminations + warm.terminations,
                kinds_text(warm, s),
            );
        }
    }
    println!("\n(terminations include the warm-up second; the separation columns do not.)\n");
    println!("## Memory\n");
    for line in &memory {
        println!("{line}");
    }

    println!("\n## Joint separation under load (standing still, belts stopped, {LOAD_S} s)\n");
    println!("| joint model | max joint sep (mm) | mean joint sep (mm) | terminations |");
    println!("|---|---|---|---|");
    for model in [JointModel::Impulse, JointModel::Multibody] {
        let (mut sim, cfg) = make_sim(&base, Scenario::FlatRolling, model);
        let q0 = sim.state().q_target;
        let period = cfg.control_period_s();
        let n = (LOAD_S / period).round() as u64;
        let (mut max_sep, mut sum_sep, mut terms) = (0.0f64, 0.0, 0);
        for _ in 0..n {
            let s = sim.step(&q0, &[0.0; N_TRACKS]).expect("step");
            max_sep = max_sep.max(s.max_joint_separation_m);
            sum_sep += s.max_joint_separation_m;
            if s.termination.is_some() {
                terms += 1;
                sim.reset(0, None).expect("reset");
            }
        }
        println!(
            "| {} | {:.3} | {:.3} | {} |",
            model_name(model),
            max_sep * 1e3,
            sum_sep / n as f64 * 1e3,
            terms
        );
    }
}
