//! `make demo` (until the Python layer has its own): roll the Cricket on flat ground into a
//! stair of one track height, mounting it with the legs as flippers (`rust_env/src/rolling.rs`),
//! and print the energy per joint and per metre (eqs. 3-8).
use cricket_env::locomotion::rolling::{RollController, RollParams};
use cricket_env::physics::terrain::StairsSpec;
use cricket_env::{SimConfig, Simulation, TerrainKind};

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs");
    let mut sim = Simulation::from_config_dir(dir)?;
    let h_t = sim.robot_config().h_t_m;
    let cfg = SimConfig {
        terrain: TerrainKind::Stairs(StairsSpec {
            run_in_m: 2.0,
            rise_ht: 1.0,
            h_t_m: h_t,
            ..StairsSpec::default()
        }),
        ..sim.sim_config().clone()
    };
    sim.reset(0, Some(cfg))?;
    let z0 = sim.state().body_pos[2];
    let speed = 0.2;
    let params = RollParams::from_file(format!("{dir}/gait/roll.yaml"))?;
    let mut rolling = RollController::new(&sim, params, speed)?;
    println!("Cricket demo: rolling at {speed} m/s towards a {h_t:.2} m step at x = 2.0 m");
    println!(
        "{:>6} {:>8} {:>8} {:>9} {:>10} {:>9}",
        "t [s]", "x [m]", "z [m]", "E [J]", "E/s [J/m]", "margin"
    );
    let steps = (18.0 / sim.sim_config().control_period_s()) as usize;
    for k in 0..steps {
        let s = rolling.step(&mut sim)?;
        if let Some(t) = &s.termination {
            println!("episode ended: {t}");
            break;
        }
        if k % 50 == 0 {
            println!(
                "{:>6.2} {:>8.3} {:>8.3} {:>9.2} {:>10.2} {:>9.3}",
                s.time_s,
                s.body_pos[0],
                s.body_pos[2],
                s.energy.total_j,
                s.energy.energy_per_m,
                s.stability_margin_m
            );
        }
    }
    let s = sim.state();
    let e = &s.energy;
    println!("\nEnergy per actuator (J): mechanical ∫max(τθ̇,0)dt, heat ∫(τ/K_t)²R_a dt");
    println!(
        "{:<12} {:>10} {:>10} {:>10}",
        "actuator", "mech", "heat", "total"
    );
    for (k, name) in sim.joint_names().iter().enumerate() {
        let (m, h) = (e.joint_mech_j[k], e.joint_heat_j[k]);
        println!("{name:<12} {m:>10.2} {h:>10.2} {:>10.2}", m + h);
    }
    for (i, leg) in sim.robot_config().legs.iter().enumerate() {
        let (m, h) = (e.track_mech_j[i], e.track_heat_j[i]);
        println!(
            "{:<12} {m:>10.2} {h:>10.2} {:>10.2}",
            format!("{leg}_track"),
            m + h
        );
    }
    println!(
        "{:<12} {:>10.2} {:>10.2} {:>10.2}",
        "total", e.mech_j, e.heat_j, e.total_j
    );
    println!(
        "\nper leg (J): {:?}",
        e.leg_j.map(|v| (v * 100.0).round() / 100.0)
    );
    println!(
        "distance s = {:.3} m, net displacement = {:.3} m",
        e.distance_m, e.displacement_m
    );
    println!(
        "energy per metre (eq. 8) = {:.2} J/m; per metre of displacement = {:.2} J/m",
        e.energy_per_m, e.energy_per_displacement_m
    );
    let rise = s.body_pos[2] - z0;
    println!(
        "body at x = {:.3} m, rose {:.3} m over the {:.3} m step: {}",
        s.body_pos[0],
        rise,
        h_t,
        if rise > 0.9 * h_t {
            "all four tracks rolled up the step"
        } else {
            "not all tracks are up the step"
        }
    );
    Ok(())
}
