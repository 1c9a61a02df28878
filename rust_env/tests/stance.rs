//! Cartesian stance moves in the simulation: the body moves over planted tracks, and a leg
//! lifts after the body has moved the COM away from it (the gait's movement-loop primitive).
mod common;
use common::*;
use cricket_env::locomotion::gait::Gait;
use cricket_env::locomotion::params::GaitParams;
use cricket_env::locomotion::stance::{margin_without_leg, MoveRunner};
use cricket_env::Simulation;
use nalgebra::Vector3;

/// A crouched walking posture (knees bent, tracks level): room for the legs to reach.
fn walking_sim() -> Simulation {
    let mut robot = robot_config();
    robot.initial_posture_fl = gait_params().walking_posture_fl;
    Simulation::new(robot, sim_config()).unwrap()
}

#[test]
fn body_moves_over_planted_tracks() {
    let mut sim = walking_sim();
    let q0 = sim.state().q_target;
    run(&mut sim, &q0, [0.0; 4], 25);
    let p0 = sim.state().body_pos;
    let mut r = MoveRunner::new(&mut sim, 2.0);
    let s = r.stance().body_moved(Vector3::new(0.05, 0.0, 0.03));
    let st = r.move_to(&s, 0.5).unwrap();
    let (dx, dz) = (st.body_pos[0] - p0[0], st.body_pos[2] - p0[2]);
    assert!(
        (dx - 0.05).abs() < 0.01,
        "body moved {dx} m forward, asked 0.05"
    );
    assert!((dz - 0.03).abs() < 0.01, "body rose {dz} m, asked 0.03");
    assert!(
        st.track_contact.iter().all(|&c| c),
        "a track left the ground"
    );
    assert!(r.min_margin_m > 0.1);
}

#[test]
fn a_leg_lifts_after_the_body_shifts_the_com_away_from_it() {
    // As the paper's gait: forward/backward body shifts only. Lifting a front leg, the body
    // first moves backward; lifting a rear leg, forward.
    for leg in 0..4 {
        let mut sim = walking_sim();
        let q0 = sim.state().q_target;
        run(&mut sim, &q0, [0.0; 4], 25);
        let before = margin_without_leg(sim.state(), leg);
        let mut r = MoveRunner::new(&mut sim, 2.0);
        let front = leg < 2;
        let shift = Vector3::new(if front { -0.08 } else { 0.08 }, 0.0, 0.0);
        let shifted = r.stance().body_moved(shift);
        let st = r.move_to(&shifted, 0.3).unwrap();
        let margin = margin_without_leg(&st, leg);
        assert!(
            margin > before + 0.02,
            "leg {leg}: the shift raised the 3-leg margin only {before} -> {margin}"
        );
        assert!(
            margin > 0.02,
            "leg {leg}: 3-leg margin {margin} before lifting"
        );
        // Lift the leg 10 cm (the joints' compliance under the shifted load tilts the body
        // by 2-3°, which eats part of it) and hold it.
        let lifted = shifted.leg_moved(leg, Vector3::new(0.0, 0.0, 0.10));
        let st = r.move_to(&lifted, 0.5).unwrap();
        assert!(
            !st.track_contact[leg],
            "leg {leg}: its track still touches the ground"
        );
        for other in (0..4).filter(|&o| o != leg) {
            assert!(
                st.track_contact[other],
                "leg {leg} lifted: leg {other} lost contact"
            );
        }
        assert!(
            st.stability_margin_m > 0.0,
            "leg {leg} lifted: margin {}",
            st.stability_margin_m
        );
        assert!(
            st.gravity_body[2] < -0.995,
            "leg {leg} lifted: body tilted {:?}",
            st.gravity_body
        );
        assert!(!st.body_contact && !st.link_contact);
        // Put it down and return the body: all four tracks on the ground again.
        let st = r.move_to(&shifted, 0.3).unwrap();
        assert!(
            st.track_contact.iter().all(|&c| c),
            "leg {leg} did not land"
        );
        assert!(
            r.min_margin_m > 0.0,
            "leg {leg}: margin went to {}",
            r.min_margin_m
        );
    }
}

fn gait_params() -> GaitParams {
    GaitParams::from_file(format!("{CONFIG_DIR}/gait/climb.yaml")).unwrap()
}

#[test]
fn movement_loops_walk_the_robot_forward_on_flat_ground() {
    // The paper's Phase 2 on flat ground: body backward, front legs forward one loop (right
    // then left); body forward, rear legs forward one loop (left then right); repeat.
    let params = gait_params();
    let mut sim = walking_sim();
    let q0 = sim.state().q_target;
    run(&mut sim, &q0, [0.0; 4], 25);
    let x0 = sim.state().body_pos[0];
    let mut r = MoveRunner::new(&mut sim, params.max_joint_acc_rad_s2);
    let gait = Gait {
        params: params.clone(),
    };
    let cycles = 2;
    for _ in 0..cycles {
        gait.walk_cycle(&mut r).unwrap();
        let st = r.sim.state();
        assert!(st.track_contact.iter().all(|&c| c), "a leg did not land");
        assert!(!st.body_contact && !st.link_contact);
    }
    let st = r.sim.state().clone();
    let advanced = st.body_pos[0] - x0;
    let expected = cycles as f64 * params.stride_m;
    assert!(
        (advanced - expected).abs() < 0.3 * expected,
        "walked {advanced} m, expected about {expected} m"
    );
    assert!(
        r.min_margin_m > 0.0,
        "the stability margin went to {}",
        r.min_margin_m
    );
    assert!(st.energy.total_j > 0.0 && st.energy.energy_per_m.is_finite());
}

#[test]
fn a_lift_without_enough_margin_is_refused() {
    let mut params = gait_params();
    params.body_shift_m = 0.001; // no real shift: the COM stays near the diagonal
    params.min_stability_margin_m = 0.2;
    let mut sim = walking_sim();
    let q0 = sim.state().q_target;
    run(&mut sim, &q0, [0.0; 4], 25);
    let mut r = MoveRunner::new(&mut sim, params.max_joint_acc_rad_s2);
    let e = Gait { params }.walk_cycle(&mut r).unwrap_err();
    assert!(e.to_string().contains("refusing to lift leg 1"), "{e}");
    // Nothing was lifted: all four tracks still down.
    assert!(r.sim.state().track_contact.iter().all(|&c| c));
}

#[test]
fn gait_config_errors_name_the_field() {
    let text = std::fs::read_to_string(format!("{CONFIG_DIR}/gait/climb.yaml")).unwrap();
    let e = GaitParams::from_yaml(&format!("{text}\nstride: 0.1\n"), "g").unwrap_err();
    assert!(e.to_string().contains("stride"), "{e}");
    let e =
        GaitParams::from_yaml(&text.replace("stride_m: 0.06", "stride_m: -0.06"), "g").unwrap_err();
    assert!(e.to_string().contains("stride_m"), "{e}");
}
