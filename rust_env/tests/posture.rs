//! The posture without internal forces and the belts' load sharing
//! (`locomotion/posture.rs`), in the simulation.
mod common;
use common::*;
use cricket_env::locomotion::climb::scale_robot;
use cricket_env::locomotion::posture::share_belt_loads;
use cricket_env::locomotion::rolling::{run_roll, RollController, RollParams};
use cricket_env::{RobotConfig, SimConfig, Simulation, State};

fn params() -> RollParams {
    RollParams::from_file(format!("{CONFIG_DIR}/gait/roll.yaml")).expect("roll.yaml")
}

fn robot() -> RobotConfig {
    RobotConfig::from_file(format!("{CONFIG_DIR}/robot/cricket.yaml")).expect("robot")
}

fn sim_config() -> SimConfig {
    SimConfig::from_file(format!("{CONFIG_DIR}/sim.yaml")).expect("sim.yaml")
}

/// Stand (the rolling controller at 0 m/s) for `secs`; per track, the mean fore-aft and
/// lateral friction over normal force in the last second.
fn stand(robot: RobotConfig, cfg: SimConfig, p: RollParams, secs: f64) -> [(f64, f64); 4] {
    let mut sim = Simulation::new(robot, cfg).expect("sim");
    let mut c = RollController::new(&sim, p, 0.0).expect("controller");
    let dt = sim.sim_config().control_period_s();
    let n = (secs / dt).round() as usize;
    let last = (1.0 / dt).round() as usize;
    let mut acc = [[0.0; 3]; 4];
    for k in 0..n {
        let s = c.step(&mut sim).expect("step");
        if k + last >= n {
            for (i, a) in acc.iter_mut().enumerate() {
                a[0] += s.track_friction_n[i][0].abs();
                a[1] += s.track_friction_n[i][1].abs();
                a[2] += s.track_normal_n[i];
            }
        }
    }
    acc.map(|a| (a[0] / a[2], a[1] / a[2]))
}

#[test]
fn standing_the_joints_carry_the_weight_without_fore_aft_internal_forces() {
    // The posture the legs used to splay in (tracks far ahead of and behind the shoulders):
    // held as it is, every track pushes fore-aft with 0.4 of its normal force; the loop
    // takes that to a few per cent.
    let mut splayed = robot();
    splayed.initial_posture_fl = [0.0, 1.3, -0.5, -0.8];
    let mut off = params();
    off.posture.enabled = false;
    let held = stand(splayed.clone(), sim_config(), off, 3.0);
    assert!(held.iter().all(|r| r.0 > 0.3), "held as is: {held:?}");
    let looped = stand(splayed, sim_config(), params(), 3.0);
    assert!(
        looped.iter().all(|r| r.0 < 0.05),
        "with the loop: {looped:?}"
    );
    // The configured rolling posture, with the loop.
    let nominal = stand(robot(), sim_config(), params(), 3.0);
    assert!(
        nominal.iter().all(|r| r.0 < 0.05),
        "rolling posture: {nominal:?}"
    );
}

#[test]
fn standing_under_domain_randomisation_the_loop_still_removes_the_fore_aft_forces() {
    // The extremes of the environments' randomisation ranges (configs/env/common.yaml):
    // heavier and lighter links, weaker and stronger motors, less and more friction.
    for (mass, friction, motor) in [(1.1, 0.8, 0.9), (0.9, 1.2, 1.1)] {
        let mut splayed = robot();
        splayed.initial_posture_fl = [0.0, 1.3, -0.5, -0.8];
        let mut cfg = sim_config();
        scale_robot(&mut splayed, &mut cfg, mass, friction, motor);
        let r = stand(splayed, cfg, params(), 3.0);
        assert!(
            r.iter().all(|r| r.0 < 0.05),
            "mass x{mass}, friction x{friction}, motors x{motor}: {r:?}"
        );
    }
}

/// Roll 1 m on flat ground after 0.5 m of run-up; mean belt loads and normal forces.
fn roll_loads(p: RollParams) -> ([f64; 4], [f64; 4], f64) {
    let mut sim = default_sim();
    let mut c = RollController::new(&sim, p, 0.2).expect("controller");
    let (mut load, mut normal, mut n) = ([0.0; 4], [0.0; 4], 0.0);
    let mut e0 = None;
    loop {
        let s = c.step(&mut sim).expect("step");
        let x = s.body_pos[0];
        if x > 0.5 {
            e0.get_or_insert((s.energy.total_j, x));
            for i in 0..4 {
                load[i] += s.track_load_n[i];
                normal[i] += s.track_normal_n[i];
            }
            n += 1.0;
        }
        if x > 1.5 {
            let (e_start, x_start) = e0.expect("rolled past 0.5 m");
            let per_m = (s.energy.total_j - e_start) / (x - x_start);
            return (load.map(|v| v / n), normal.map(|v| v / n), per_m);
        }
        assert!(s.time_s < 30.0, "rolled too slowly");
    }
}

#[test]
fn rolling_no_belt_brakes_against_the_others() {
    let (load, normal, per_m) = roll_loads(params());
    // Rolling forward on flat ground: no track's belt load is against the motion beyond
    // 1 N, and the loads follow the normal loads (within 2 N of their share).
    assert!(load.iter().all(|&l| l > -1.0), "belt loads {load:?} N");
    let total: f64 = load.iter().sum();
    let n_sum: f64 = normal.iter().sum();
    for i in 0..4 {
        let share = total * normal[i] / n_sum;
        assert!(
            (load[i] - share).abs() < 2.0,
            "track {i}: {load:?} against {normal:?}"
        );
    }
    assert!(per_m < 20.0, "rolling costs {per_m} J/m");
    // Without the loop, in the posture that splayed, the rear belts push and the front ones
    // brake, tens of newtons each.
    let mut off = params();
    off.posture.enabled = false;
    let mut sim = {
        let mut r = robot();
        r.initial_posture_fl = [0.0, 1.3, -0.5, -0.8];
        Simulation::new(r, sim_config()).expect("sim")
    };
    let mut c = RollController::new(&sim, off, 0.2).expect("controller");
    let mut front = 0.0;
    for _ in 0..150 {
        let s = c.step(&mut sim).expect("step");
        front += s.track_load_n[0] + s.track_load_n[1];
    }
    assert!(
        front / 150.0 < -20.0,
        "front belts brake: {} N",
        front / 150.0
    );
}

#[test]
fn the_loop_keeps_flipper_mounting_working() {
    let mut sim = sim_with(
        cricket_env::JointModel::Impulse,
        cricket_env::TerrainKind::Stairs(cricket_env::physics::terrain::StairsSpec {
            rise_ht: 1.0,
            ..Default::default()
        }),
    );
    let r = run_roll(&mut sim, &params(), 0.2, 1.9, 30.0).expect("roll");
    assert!(r.success && r.mounted, "{:?}", r.failure);
    assert_eq!(r.body_contact_steps, 0);
}

fn state_with(loads: [f64; 4], normals: [f64; 4]) -> State {
    State {
        track_load_n: loads,
        track_normal_n: normals,
        ..State::default()
    }
}

#[test]
fn belt_shares_follow_the_normal_loads_and_keep_differential_commands() {
    // One group: the heavily loaded track is asked to push more, the trims sum to zero.
    let s = state_with([4.0, 4.0, 0.0, 0.0], [20.0, 20.0, 60.0, 60.0]);
    let v = share_belt_loads(&[0.2; 4], &s, 0.002, 0.05);
    assert!(v[2] > 0.2 && v[0] < 0.2, "{v:?}");
    assert!((v.iter().sum::<f64>() - 0.8).abs() < 1e-12);
    // Turning: left and right commanded apart are two groups; each keeps its speed.
    let cmd = [0.25, 0.15, 0.25, 0.15];
    let v = share_belt_loads(&cmd, &s, 0.002, 0.05);
    assert!((v[0] + v[2] - 0.5).abs() < 1e-12 && (v[1] + v[3] - 0.3).abs() < 1e-12);
    assert!(v[0] > v[1] && v[2] > v[3], "the turn is kept: {v:?}");
    // Trims are clamped, and a group without load is left as commanded.
    let v = share_belt_loads(&[0.2; 4], &s, 10.0, 0.05);
    assert!(v.iter().all(|x| (x - 0.2).abs() <= 0.1 + 1e-12), "{v:?}");
    let v = share_belt_loads(&[0.2; 4], &state_with([1.0; 4], [0.0; 4]), 0.002, 0.05);
    assert_eq!(v, [0.2; 4]);
}

#[test]
fn turning_with_shared_belts_turns() {
    // Differential belt speeds through the sharing: the robot yaws toward the slower side.
    let mut sim = default_sim();
    let p = params();
    let q = sim.state().q_target;
    let mut yaw_rate = 0.0;
    for k in 0..150 {
        let cmd = [0.15, 0.25, 0.15, 0.25];
        let v = share_belt_loads(
            &cmd,
            sim.state(),
            p.posture.belt_share_gain_m_s_per_n,
            p.posture.max_belt_trim_m_s,
        );
        let s = sim.step(&q, &v).expect("step");
        if k >= 100 {
            yaw_rate += s.body_angvel[2] / 50.0;
        }
    }
    // Right belts faster: the robot turns left (positive yaw).
    assert!(yaw_rate > 0.05, "yaw rate {yaw_rate} rad/s");
}

#[test]
fn gravity_torques_are_what_the_joints_hold_in_the_air() {
    // Body pinned 0.3 m up, legs hanging still in the rolling posture: each joint's PD
    // torque is its leg's gravity torque.
    let mut sim = default_sim();
    sim.pin_body(0.3);
    let q = sim.state().q_target;
    for _ in 0..150 {
        sim.step(&q, &[0.0; 4]).expect("step");
    }
    let s = sim.state();
    let biggest = s
        .gravity_torque_nm
        .iter()
        .fold(0.0_f64, |m, t| m.max(t.abs()));
    assert!(
        biggest > 0.5,
        "the legs weigh something: {:?}",
        s.gravity_torque_nm
    );
    for k in 0..16 {
        let (tau, g) = (s.tau[k], s.gravity_torque_nm[k]);
        assert!(
            (tau - g).abs() < 0.05 * biggest,
            "joint {k}: PD {tau} N·m, gravity {g} N·m"
        );
    }
}

#[test]
fn posture_params_are_validated() {
    let text = std::fs::read_to_string(format!("{CONFIG_DIR}/gait/roll.yaml")).unwrap();
    let bad = text.replace("force_gain: 0.3", "force_gain: 1.5");
    let e = RollParams::from_yaml(&bad, "roll.yaml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("posture.force_gain"), "{e}");
    let bad = text.replace("  enabled: true", "  enabled: true\n  stiffness: 3");
    let e = RollParams::from_yaml(&bad, "roll.yaml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("stiffness"), "{e}");
}

#[test]
fn rolling_into_what_the_flippers_cannot_mount_braces_and_stalls_upright() {
    // In the rolling posture (legs under the body) a robot whose front tracks are dragged up
    // a 3 h_t riser tips over backwards; the controller spreads the tracks first.
    for rise_ht in [3.0, 4.0] {
        let mut sim = sim_with(
            cricket_env::JointModel::Impulse,
            cricket_env::TerrainKind::Stairs(cricket_env::physics::terrain::StairsSpec {
                rise_ht,
                ..Default::default()
            }),
        );
        let mut c = RollController::new(&sim, params(), 0.2).expect("controller");
        let mut contact = 0;
        for _ in 0..500 {
            let s = c.step(&mut sim).expect("step");
            contact += usize::from(s.body_contact);
            if c.stalled() {
                break;
            }
        }
        assert!(
            c.braced() && c.stalled(),
            "{rise_ht} h_t: braced {}",
            c.braced()
        );
        assert_eq!(contact, 0, "{rise_ht} h_t: body contact");
        let g = sim.state().gravity_body;
        assert!(
            g[2] < -0.8,
            "{rise_ht} h_t: tilted, gravity in the body frame {g:?}"
        );
    }
}
