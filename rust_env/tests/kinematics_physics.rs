//! The loaded URDF model agrees with the D-H kinematics (eq. 1) of every leg.
mod common;
use common::*;
use cricket_env::robot::kinematics::LegKinematics;
use cricket_env::{JointModel, Simulation, TerrainKind};
use nalgebra::{Isometry3, Quaternion, Translation3, UnitQuaternion};

fn to_na(p: &rapier3d::math::Pose) -> Isometry3<f64> {
    let t = p.translation;
    let r = p.rotation;
    Isometry3::from_parts(
        Translation3::new(t.x as f64, t.y as f64, t.z as f64),
        UnitQuaternion::from_quaternion(Quaternion::new(
            r.w as f64, r.x as f64, r.y as f64, r.z as f64,
        )),
    )
}

/// Largest distance (m) between every leg link's physics pose and D-H FK at the measured angles.
fn max_link_error(sim: &Simulation) -> f64 {
    let poses = sim.link_poses();
    let body = to_na(&poses.iter().find(|(n, _)| n == "body").unwrap().1);
    let q = sim.state().q;
    let mut worst: f64 = 0.0;
    for leg in 0..4 {
        let kin = LegKinematics::cricket(leg);
        let ql = [q[leg * 4], q[leg * 4 + 1], q[leg * 4 + 2], q[leg * 4 + 3]];
        let frames = kin.link_frames(&ql);
        for (i, f) in frames.iter().enumerate() {
            let name = format!("{}_link{}", kin.name, i + 1);
            let phys = to_na(&poses.iter().find(|(n, _)| *n == name).unwrap().1);
            let fk = body * f;
            // Compare the link origin and a point 0.2 m along its x axis (catches rotations).
            for p in [
                nalgebra::Point3::origin(),
                nalgebra::Point3::new(0.2, 0.0, 0.0),
            ] {
                worst = worst.max((phys * p - fk * p).norm());
            }
        }
    }
    worst
}

const POSTURES: [[f64; 4]; 4] = [
    [0.0, 1.3, -0.5, -0.8],
    [0.3, 0.5, -0.4, 0.2],
    [-0.4, -0.7, 1.1, 0.9],
    [0.0, 0.0, 0.0, 0.0],
];

#[test]
fn urdf_link_poses_match_dh_forward_kinematics() {
    for q in POSTURES {
        let mut robot = robot_config();
        robot.initial_posture_fl = q;
        let mut cfg = sim_config();
        cfg.terrain = TerrainKind::Flat;
        for model in [JointModel::Impulse, JointModel::Multibody] {
            cfg.joint_model = model;
            let mut sim = Simulation::new(robot.clone(), cfg.clone()).unwrap();
            let e0 = max_link_error(&sim);
            assert!(
                e0 < 1e-3,
                "{model:?} {q:?}: link error {e0} m right after reset"
            );
            // And after simulating: pinned in the air, holding the posture for 1 s. Only the
            // multibody model keeps its joints exact; impulse joints open by a few mm under
            // load (measured in docs/performance.md), so they are checked at reset only.
            if model == JointModel::Impulse {
                continue;
            }
            sim.pin_body(1.0);
            let q0 = sim.state().q_target;
            run(&mut sim, &q0, [0.0; 4], 50);
            let e1 = max_link_error(&sim);
            assert!(e1 < 1e-3, "{model:?} {q:?}: link error {e1} m after 1 s");
        }
    }
}
