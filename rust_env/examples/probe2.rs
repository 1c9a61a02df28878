use cricket_env::Simulation;
fn main() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs");
    let mut sim = Simulation::from_config_dir(dir).unwrap();
    let args: Vec<String> = std::env::args().collect();
    let mut c = sim.sim_config().clone();
    c.substeps = 1;
    if args.len() > 1 && args[1] == "impulse" {
        c.joint_model = cricket_env::JointModel::Impulse;
    }
    let j: usize = args.get(2).map(|s| s.parse().unwrap()).unwrap_or(3);
    sim.reset(0, Some(c)).unwrap();
    sim.pin_body(1.0);
    let mut q0 = sim.state().q_target;
    q0[j] += 0.2;
    for i in 0..40 {
        let s = sim.step(&q0, &[0.0; 4]).unwrap();
        if i % 2 == 0 || s.termination.is_some() {
            println!("t {:.3} q {:.4?} qd {:.3?} tau {:.2?} term {:?}", s.time_s, &s.q[..4], &s.qd[..4], &s.tau[..4], s.termination);
            if s.termination.is_some() { break; }
        }
    }
}
