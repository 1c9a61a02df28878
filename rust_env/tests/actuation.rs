//! Joint motors: PD torque clamped by the DC motor's torque-speed line, and the torque it
//! takes to hold a leg out horizontally in the air.
mod common;
use common::*;
use cricket_env::{JointModel, MotorModel, Simulation, TerrainKind};

fn x8() -> MotorModel {
    robot_config().motor_models["x8_16"].clone()
}

#[test]
fn torque_speed_line_clamps_torque() {
    let m = x8();
    // At rest the stall torque K_t·U/R_a exceeds the limit: the limit applies.
    assert_eq!(
        m.torque_bounds(0.0),
        (-m.torque_limit_nm, m.torque_limit_nm)
    );
    // Near no-load speed U/K_emf the motor can hardly push forward.
    let w0 = m.supply_v / m.k_emf;
    let (lo, hi) = m.torque_bounds(0.95 * w0);
    assert!(
        hi > 0.0 && hi < 0.05 * m.k_t * m.supply_v / m.r_a + 1e-9,
        "hi {hi}"
    );
    assert_eq!(lo, -m.torque_limit_nm);
    // Beyond no-load speed only braking torque is possible (back-emf exceeds the supply).
    let (lo, hi) = m.torque_bounds(1.5 * w0);
    assert!(hi < 0.0 && lo < hi);
    assert!((m.clamp_torque(10.0, 1.5 * w0) - hi).abs() < 1e-12);
}

/// Hold the front-left leg straight out (all angles 0: horizontal, pointing forward) with the
/// body pinned in the air and compare the shoulder pitch torque with the gravity torque of
/// the links outboard of it.
fn horizontal_leg_torque(model: JointModel) -> (f64, f64) {
    let mut robot = robot_config();
    robot.initial_posture_fl = [0.0, 0.0, 0.0, 0.0];
    let mut cfg = sim_config();
    cfg.joint_model = model;
    cfg.terrain = TerrainKind::Flat;
    let mut sim = Simulation::new(robot, cfg).unwrap();
    sim.pin_body(1.0);
    let q0 = sim.state().q_target;
    run(&mut sim, &q0, [0.0; 4], 300); // 6 s: the PID integral term settles
    let s = sim.state().clone();
    // Gravity torque about joint 2's axis of links 2-4 (link 1's COM lies on the axis).
    let poses = sim.link_poses();
    let robot = sim.robot_config().clone();
    let _ = robot;
    let g = sim.sim_config().gravity_m_s2;
    let names = ["fl_link2", "fl_link3", "fl_link4"];
    let masses = [0.9, 0.8, 1.2];
    let com_local = [
        [0.133 / 2.0, 0.0, 0.102],
        [0.185 / 2.0, 0.0, 0.0185],
        [0.2196 / 2.0, 0.0, 0.0285],
    ];
    let joint_pose = poses.iter().find(|(n, _)| n == "fl_link2").unwrap().1;
    let axis = joint_pose.rotation * rapier3d::math::Vector::Z;
    let origin = joint_pose.translation;
    let mut torque = 0.0;
    for ((name, m), c) in names.iter().zip(masses).zip(com_local) {
        let p = poses.iter().find(|(n, _)| n == name).unwrap().1;
        let com = p.transform_point(rapier3d::math::Vector::new(
            c[0] as f32,
            c[1] as f32,
            c[2] as f32,
        ));
        let r = com - origin;
        let f = rapier3d::math::Vector::new(0.0, 0.0, -(m * g) as f32);
        torque += r.cross(f).dot(axis) as f64;
    }
    // The motor must supply minus the gravity torque.
    (s.tau[1], -torque)
}

#[test]
fn horizontal_leg_needs_the_gravity_torque_of_its_outboard_links() {
    for model in [JointModel::Impulse, JointModel::Multibody] {
        let (tau, expected) = horizontal_leg_torque(model);
        assert!(
            expected.abs() > 5.0,
            "gravity torque {expected} N·m is implausibly small"
        );
        let rel = (tau - expected).abs() / expected.abs();
        assert!(
            rel < 0.03,
            "{model:?}: shoulder torque {tau:.4} N·m vs gravity torque {expected:.4} N·m ({:.2} %)",
            rel * 100.0
        );
    }
}

/// The optional integral term removes the PD loop's static droop under gravity.
#[test]
fn integral_term_removes_the_static_droop() {
    let droop = |ki: f64| {
        let mut robot = robot_config();
        robot.initial_posture_fl = [0.0, 0.0, 0.0, 0.0];
        for j in robot.joints.values_mut() {
            j.ki = ki;
            j.integral_limit_nm = 30.0;
        }
        let mut cfg = sim_config();
        cfg.terrain = TerrainKind::Flat;
        let mut sim = Simulation::new(robot, cfg).unwrap();
        sim.pin_body(1.0);
        let q0 = sim.state().q_target;
        run(&mut sim, &q0, [0.0; 4], 300);
        let s = sim.state();
        (s.q[1] - s.q_target[1]).abs()
    };
    let (pd, pid) = (droop(0.0), droop(600.0));
    assert!(pd > 0.02, "PD droop {pd} rad is implausibly small");
    assert!(pid < 0.1 * pd, "PID droop {pid} rad vs PD {pd} rad");
}
