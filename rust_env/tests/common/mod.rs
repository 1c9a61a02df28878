//! Shared helpers of the integration tests: the default robot and sim configs.
#![allow(dead_code)]

use cricket_env::{JointModel, RobotConfig, SimConfig, Simulation, TerrainKind};

/// The repository's `configs/` directory.
pub const CONFIG_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs");

pub fn robot_config() -> RobotConfig {
    RobotConfig::from_file(format!("{CONFIG_DIR}/robot/cricket.yaml")).expect("robot config")
}

pub fn sim_config() -> SimConfig {
    SimConfig::from_file(format!("{CONFIG_DIR}/sim.yaml")).expect("sim config")
}

pub fn sim_with(model: JointModel, terrain: TerrainKind) -> Simulation {
    let mut c = sim_config();
    c.joint_model = model;
    c.terrain = terrain;
    Simulation::new(robot_config(), c).expect("simulation")
}

pub fn default_sim() -> Simulation {
    Simulation::new(robot_config(), sim_config()).expect("simulation")
}

/// Step `n` control periods with fixed targets and belt speeds; panics on a blow-up.
pub fn run(sim: &mut Simulation, targets: &[f64; 16], speeds: [f64; 4], n: usize) {
    for _ in 0..n {
        let s = sim.step(targets, &speeds).expect("step");
        assert!(s.termination.is_none(), "blow-up: {:?}", s.termination);
    }
}
