//! Run the scripted climbing gait on single steps: `cargo run --release --example climb -- 1 2 3 4`
//! (rises in h_t). Set CRICKET_CLIMB_VERBOSE=1 to print every move.
use cricket_env::climb::run_climb;
use cricket_env::gait::GaitParams;
use cricket_env::terrain::StairsSpec;
use cricket_env::{RobotConfig, SimConfig, Simulation, TerrainKind};
fn main() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs");
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    let mut robot = RobotConfig::from_file(format!("{dir}/robot/cricket.yaml")).unwrap();
    let g = GaitParams::from_file(format!("{dir}/gait/climb.yaml")).unwrap();
    robot.initial_posture_fl = g.climb_posture_fl;
    for &rise in &args {
        let mut simc = SimConfig::from_file(format!("{dir}/sim.yaml")).unwrap();
        simc.terrain = TerrainKind::Stairs(StairsSpec {
            rise_ht: rise,
            ..Default::default()
        });
        simc.start_xy_m = [1.0 - 0.47 - 0.05, 0.0];
        let mut sim = Simulation::new(robot.clone(), simc).unwrap();
        let t = std::time::Instant::now();
        let rep = run_climb(&mut sim, &g, 20).unwrap();
        let s = sim.state();
        println!("rise {rise}: success {} fail {:?} t {:.1}s E {:.1} J E/m {:.1} margin {:.3} bodyc {} cycles {} phases {:?} body {:?} wall {:.2}s",
          rep.success, rep.failure, rep.time_s, rep.energy.total_j, rep.energy.energy_per_m, rep.min_margin_m, rep.body_contact_steps, rep.cycles, rep.phase_time_s, s.body_pos, t.elapsed().as_secs_f64());
    }
}
