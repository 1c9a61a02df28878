//! Control steps per second of the environments' core (no Python): `cargo run --release
//! --example bench_env_core -- [steps] [n_envs] [residual|absolute] [amplitude]`: random actions
//! uniform in ±amplitude (default 0: zero actions; the Python benchmark uses 0.3).
use cricket_env::env::{BatchEnv, Reset, Task};
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let steps: usize = args.get(1).map_or(2000, |s| s.parse().unwrap());
    let n: usize = args.get(2).map_or(1, |s| s.parse().unwrap());
    let mode = args.get(3).map_or("residual", |s| s.as_str());
    let dir = std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../configs"));
    let over: serde_yaml::Value =
        serde_yaml::from_str(&format!("{{residual: {}}}", mode == "residual")).unwrap();
    let mut env = BatchEnv::new(Task::Stairs, &dir, &over, n, Some(3000), true).unwrap();
    let seed0: u64 = args.get(5).map_or(0, |s| s.parse().unwrap());
    let t = std::time::Instant::now();
    env.reset(
        &(0..n as u64)
            .map(|i| Reset::Seed(seed0 + i))
            .collect::<Vec<_>>(),
    )
    .unwrap();
    let reset_ms = t.elapsed().as_secs_f64() * 1e3;
    // Optional amplitude of random actions (uniform in ±amp; the Python benchmark uses 0.3).
    let amp: f64 = args.get(4).map_or(0.0, |s| s.parse().unwrap());
    use rand::{Rng, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    let acts: Vec<Vec<f64>> = (0..steps)
        .map(|_| {
            (0..20 * n)
                .map(|_| amp * rng.random_range(-1.0..=1.0))
                .collect()
        })
        .collect();
    let t = std::time::Instant::now();
    for a in &acts {
        env.step(a).unwrap();
    }
    let wall = t.elapsed().as_secs_f64();
    println!(
        "{mode}, {n} envs: {:.0} env steps/s ({:.1}x real time per env); first reset {reset_ms:.1} ms",
        (steps * n) as f64 / wall,
        steps as f64 * 0.02 / wall
    );
}
