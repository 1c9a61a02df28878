use cricket_env::{SimConfig, Simulation};
fn main() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs");
    let mut sim = Simulation::from_config_dir(dir).unwrap();
    let args: Vec<String> = std::env::args().collect();
    if args.len() > 1 && args[1] == "impulse" {
        let mut c = sim.sim_config().clone();
        c.joint_model = cricket_env::JointModel::Impulse;
        sim.reset(0, Some(c)).unwrap();
    }
    let _ = SimConfig::default();
    if let Ok(dt) = std::env::var("SIM_DT") {
        let mut c = sim.sim_config().clone();
        c.dt_s = dt.parse().unwrap();
        c.substeps = (0.02 / c.dt_s).round() as usize;
        if let Ok(it) = std::env::var("SIM_ITERS") { c.solver_iterations = it.parse().unwrap(); }
        sim.reset(0, Some(c)).unwrap();
    }
    let q0 = sim.state().q_target;
    let s = sim.state();
    println!("t0 body {:?} q {:?}", s.body_pos, &s.q[..4]);
    let v = 0.2;
    for i in 0..250 {
        let speeds = if i < 50 { [0.0; 4] } else { [v; 4] };
        let s = sim.step(&q0, &speeds).unwrap();
        if i % 25 == 0 || s.termination.is_some() {
            println!("t {:.2} pos {:.3?} vel {:.3?} belt {:.3?} load {:.1?} N {:.1?} contacts {} margin {:.3} E {:.2} sep {:.4} pen {:.4} body {} link {} term {:?}",
                s.time_s, s.body_pos, s.body_linvel, s.track_speed, s.track_load_n, s.track_normal_n, s.contact_points.len(), s.stability_margin_m, s.energy.total_j, s.max_joint_separation_m, s.max_penetration_m, s.body_contact, s.link_contact, s.termination);
            println!("   q err {:.4?}", (0..16).map(|k| s.q[k]-q0[k]).collect::<Vec<_>>());
            if s.termination.is_some() { break; }
        }
    }
}
