//! Roll at a speed on flat ground or into one step and print what the rolling controller did.
//!
//! `cargo run --release --example roll -- [rise_ht] [speed_m_s] [distance_m]`
//! (rise 0 means flat ground; defaults 1, 0.2 m/s, 1.9 m). Set `CRICKET_ROLL_TRACE=1` to print
//! the per-step trace (time, step energy, body x, body z) as CSV on stdout, and
//! `CRICKET_ROLL_PARAMS=path.yaml` to use other parameters than `configs/gait/roll.yaml`.

use cricket_env::locomotion::rolling::{run_roll, RollParams};
use cricket_env::physics::terrain::StairsSpec;
use cricket_env::{RobotConfig, SimConfig, Simulation, TerrainKind};

fn main() -> cricket_env::Result<()> {
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("numeric argument"))
        .collect();
    let rise = args.first().copied().unwrap_or(1.0);
    let speed = args.get(1).copied().unwrap_or(0.2);
    let distance = args.get(2).copied().unwrap_or(1.9);
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs");
    let robot = RobotConfig::from_file(format!("{dir}/robot/cricket.yaml"))?;
    let mut cfg = SimConfig::from_file(format!("{dir}/sim.yaml"))?;
    if rise > 0.0 {
        cfg.terrain = TerrainKind::Stairs(StairsSpec {
            rise_ht: rise,
            ..StairsSpec::default()
        });
    }
    let params_path =
        std::env::var("CRICKET_ROLL_PARAMS").unwrap_or_else(|_| format!("{dir}/gait/roll.yaml"));
    let params = RollParams::from_file(params_path)?;
    let mut sim = Simulation::new(robot, cfg)?;
    let r = run_roll(&mut sim, &params, speed, distance, 60.0)?;
    if std::env::var_os("CRICKET_ROLL_TRACE").is_some() {
        println!("time_s,step_j,x_m,z_m,front_flipper,rear_flipper");
        for p in &r.trace {
            println!(
                "{:.3},{:.5},{:.4},{:.4},{},{}",
                p.time_s,
                p.step_j,
                p.x_m,
                p.z_m,
                u8::from(p.flippers[0]),
                u8::from(p.flippers[1])
            );
        }
    }
    eprintln!(
        "rise {rise} h_t, speed {speed} m/s: success {} mounted {} stalled {} ({:?})",
        r.success, r.mounted, r.stalled, r.failure
    );
    eprintln!(
        "time {:.2} s, progress {:.3} m (mean {:.3} m/s), path {:.3} m, energy {:.1} J \
         ({:.1} J/m), sensed rise {:.3} m, body-contact steps {}",
        r.time_s,
        r.distance_m,
        r.distance_m / r.time_s,
        r.path_m,
        r.energy_j,
        r.energy_per_m,
        r.max_rise_m,
        r.body_contact_steps
    );
    let e = &r.energy;
    eprintln!(
        "energy: mech {:.1} J, heat {:.1} J; tracks {:.1} J, joints {:.1} J",
        e.mech_j,
        e.heat_j,
        e.track_mech_j.iter().sum::<f64>() + e.track_heat_j.iter().sum::<f64>(),
        e.joint_mech_j.iter().sum::<f64>() + e.joint_heat_j.iter().sum::<f64>()
    );
    Ok(())
}
