//! Rolling on the track belts: speed, holding still, turning.
mod common;
use common::*;
use cricket_env::{JointModel, Simulation, TerrainKind};

fn rolling_speed(model: JointModel, v: f64) -> f64 {
    let mut sim = sim_with(model, TerrainKind::Flat);
    let q0 = sim.state().q_target;
    run(&mut sim, &q0, [v; 4], 50); // accelerate and settle: 1 s
    let x0 = sim.state().body_pos[0];
    let t0 = sim.state().time_s;
    run(&mut sim, &q0, [v; 4], 100); // measure over 2 s
    let s = sim.state();
    (s.body_pos[0] - x0) / (s.time_s - t0)
}

#[test]
fn flat_ground_speed_follows_belt_speed() {
    for model in [JointModel::Impulse, JointModel::Multibody] {
        for v in [0.1, 0.3] {
            let u = rolling_speed(model, v);
            assert!(
                (0.85 * v..=1.05 * v).contains(&u),
                "{model:?}: belt {v} m/s gave body {u} m/s"
            );
        }
    }
    // Backwards too.
    let u = rolling_speed(JointModel::Impulse, -0.2);
    assert!((-0.21..=-0.17).contains(&u), "reverse gave {u}");
}

#[test]
fn stopped_belts_do_not_creep() {
    let mut sim = default_sim();
    let q0 = sim.state().q_target;
    run(&mut sim, &q0, [0.0; 4], 25); // settle on the ground
    let p0 = sim.state().body_pos;
    run(&mut sim, &q0, [0.0; 4], 150); // 3 s
    let p1 = sim.state().body_pos;
    let drift = ((p1[0] - p0[0]).powi(2) + (p1[1] - p0[1]).powi(2)).sqrt();
    assert!(
        drift < 2e-3,
        "robot crept {drift} m in 3 s with stopped belts"
    );
}

#[test]
fn differential_belt_speeds_turn_the_robot() {
    let yaw = |q: [f64; 4]| {
        let (w, x, y, z) = (q[0], q[1], q[2], q[3]);
        (2.0 * (w * z + x * y)).atan2(1.0 - 2.0 * (y * y + z * z))
    };
    // Left tracks (fl, rl) slower than right tracks (fr, rr): the robot turns left (+yaw).
    let mut sim = default_sim();
    let q0 = sim.state().q_target;
    run(&mut sim, &q0, [0.05, 0.25, 0.05, 0.25], 150);
    let left_turn = yaw(sim.state().body_quat);
    assert!(left_turn > 0.2, "expected a left turn, yaw {left_turn} rad");
    // Mirror: turns right.
    let mut sim = default_sim();
    run(&mut sim, &q0, [0.25, 0.05, 0.25, 0.05], 150);
    let right_turn = yaw(sim.state().body_quat);
    assert!(
        right_turn < -0.2,
        "expected a right turn, yaw {right_turn} rad"
    );
    // Spinning on the spot: opposite speeds, almost no translation.
    let mut sim = default_sim();
    run(&mut sim, &q0, [-0.15, 0.15, -0.15, 0.15], 100);
    let s = sim.state();
    assert!(yaw(s.body_quat).abs() > 0.2);
    assert!(
        s.body_pos[0].hypot(s.body_pos[1]) < 0.1,
        "spin drifted {:?}",
        s.body_pos
    );
}

#[test]
fn track_motor_power_follows_contact_forces() {
    // Rolling at constant speed, the rear tracks push and the meter charges track energy
    // consistent with load × belt speed; a stopped belt charges heat only.
    let mut sim = default_sim();
    let q0 = sim.state().q_target;
    run(&mut sim, &q0, [0.2; 4], 50);
    let s = sim.state().clone();
    for i in 0..4 {
        // τ = r·(load + resistance) within the speed loop's small correction.
        let r = 0.05;
        let resist = 0.03 * s.track_normal_n[i] + 2.0 * s.track_speed[i];
        let expected = r * (s.track_load_n[i] + resist);
        assert!(
            (s.track_tau[i] - expected).abs() < 0.3,
            "track {i}: τ {} vs r·(load+resist) {}",
            s.track_tau[i],
            expected
        );
        assert!((s.track_omega[i] - s.track_speed[i] / r).abs() < 1e-9);
    }
    assert!(s.energy.track_mech_j.iter().sum::<f64>() > 0.0);
    let mut sim = default_sim();
    run(&mut sim, &q0, [0.0; 4], 50);
    let e = &sim.state().energy;
    assert!(
        e.track_mech_j.iter().sum::<f64>() < 1e-3,
        "{:?}",
        e.track_mech_j
    );
}

#[test]
fn track_contact_forces_balance_the_robot() {
    // The belt loads and normal forces are read back from rapier's contact impulses (its
    // tangent basis rebuilt from the normal). Newton's laws check that reconstruction.
    let mut sim = default_sim();
    let q0 = sim.state().q_target;
    run(&mut sim, &q0, [0.0; 4], 50);
    let mass = 22.6;
    let s = sim.state();
    let weight: f64 = s.track_normal_n.iter().sum();
    assert!(
        (weight - mass * 9.81).abs() < 0.02 * mass * 9.81,
        "Σ normal {weight} N"
    );
    let net: f64 = s.track_load_n.iter().sum();
    assert!(
        net.abs() < 1.0,
        "at rest the belt loads cancel, got {net} N"
    );
    // Ramp the belts at 0.5 m/s²: the net traction (mean over each control period) is the
    // rate of change of the robot's momentum.
    let dt = sim.sim_config().control_period_s();
    let mut traction = 0.0;
    let mut friction_x = 0.0;
    let mut p0 = 0.0;
    let mut t0 = 0.0;
    for k in 1..=40 {
        let v = 0.5 * dt * k as f64;
        let s = sim.step(&q0, &[v; 4]).unwrap().clone();
        if k == 10 {
            p0 = sim.linear_momentum()[0];
            t0 = s.time_s;
        } else if k > 10 {
            traction += s.track_load_n.iter().sum::<f64>() * dt;
            friction_x += s.track_friction_n.iter().map(|f| f[0]).sum::<f64>() * dt;
        }
    }
    let span = sim.state().time_s - t0;
    let dpdt = (sim.linear_momentum()[0] - p0) / span;
    let (traction, friction_x) = (traction / span, friction_x / span);
    assert!(
        (dpdt - mass * 0.5).abs() < 0.1 * mass * 0.5,
        "dp/dt {dpdt} N"
    );
    assert!(
        (friction_x - dpdt).abs() < 0.02 * dpdt,
        "friction {friction_x} N vs dp/dt {dpdt} N"
    );
    // The belt loads are taken along each belt (level with the track, which pitches with the
    // body by a degree or two), the momentum along x.
    assert!(
        (traction - dpdt).abs() < 0.03 * dpdt,
        "belt loads {traction} N vs dp/dt {dpdt} N"
    );
}

#[test]
fn rolling_into_a_high_step_stalls_and_the_meter_charges_for_it() {
    use cricket_env::physics::terrain::StairsSpec;
    // A 3 h_t riser at x = 1.0 m. The front tracks' belts climb the riser face (the conveyor
    // runs down the front curve), but the rear legs' knees then meet the riser and the robot
    // stalls there, belts still driving.
    // The tracks spread fore and aft (the rolling controller's brace posture, configs/gait/
    // roll.yaml): in the rolling posture, with the legs under the body, the robot tips over
    // backwards once its front tracks are up the riser.
    let roll = cricket_env::locomotion::rolling::RollParams::from_file(format!(
        "{CONFIG_DIR}/gait/roll.yaml"
    ))
    .unwrap();
    let mut robot = robot_config();
    robot.initial_posture_fl = roll.brace_posture_fl;
    let mut cfg = sim_config();
    cfg.terrain = TerrainKind::Stairs(StairsSpec {
        run_in_m: 1.0,
        rise_ht: 3.0,
        ..StairsSpec::default()
    });
    let mut sim = Simulation::new(robot, cfg).unwrap();
    let q0 = sim.state().q_target;
    run(&mut sim, &q0, [0.2; 4], 400); // 8 s: front up the riser, rear against it
    let s0 = sim.state().clone();
    run(&mut sim, &q0, [0.2; 4], 100); // 2 s pushing against it
    let s1 = sim.state().clone();
    let moved = s1.body_pos[0] - s0.body_pos[0];
    assert!(
        moved.abs() < 0.02,
        "the robot moved {moved} m against a 0.3 m riser"
    );
    assert!(
        s1.body_pos[0] < 1.3,
        "the robot got past the riser: x = {}",
        s1.body_pos[0]
    );
    assert!(
        s1.track_speed.iter().all(|&v| v > 0.15),
        "belts {:?}",
        s1.track_speed
    );
    let track_j = |s: &cricket_env::State| -> f64 {
        s.energy
            .track_mech_j
            .iter()
            .chain(&s.energy.track_heat_j)
            .sum()
    };
    let spent = track_j(&s1) - track_j(&s0);
    assert!(
        spent > 5.0,
        "stalled or slipping belts cost only {spent} J in 2 s"
    );
    // Energy per metre explodes: the same energy over almost no distance.
    let per_m = spent / (s1.energy.distance_m - s0.energy.distance_m).max(1e-6);
    assert!(
        per_m > 10.0 * s0.energy.energy_per_m,
        "{per_m} J/m against {} J/m",
        s0.energy.energy_per_m
    );
}
