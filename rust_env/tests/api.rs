//! The simulation API: state contents, bad input, blow-up detection, config validation,
//! determinism, terrain and energy bookkeeping.
mod common;
use common::*;
use cricket_env::physics::terrain::StairsSpec;
use cricket_env::{Error, JointModel, RobotConfig, SimConfig, Simulation, TerrainKind};

#[test]
fn bad_input_is_a_typed_error() {
    let mut sim = default_sim();
    let q0 = sim.state().q_target;
    let e = sim.step(&q0[..15], &[0.0; 4]).unwrap_err();
    assert!(
        matches!(&e, Error::InvalidInput { name, .. } if name == "joint_targets"),
        "{e}"
    );
    assert!(e.to_string().contains("expected 16"), "{e}");
    let mut bad = q0;
    bad[3] = f64::NAN;
    let e = sim.step(&bad, &[0.0; 4]).unwrap_err();
    assert!(e.to_string().contains("element 3"), "{e}");
    let e = sim.step(&q0, &[0.0, f64::INFINITY, 0.0, 0.0]).unwrap_err();
    assert!(
        matches!(&e, Error::InvalidInput { name, .. } if name == "track_speeds"),
        "{e}"
    );
    let e = sim.step(&q0, &[0.0; 3]).unwrap_err();
    assert!(e.to_string().contains("expected 4"), "{e}");
    // Bad input leaves the simulation usable.
    assert!(sim.step(&q0, &[0.0; 4]).is_ok());
}

#[test]
fn physics_blow_up_ends_the_episode_with_its_reason() {
    // Absurd gains make the explicit PD loop diverge: the detector must catch it.
    let mut robot = robot_config();
    for j in robot.joints.values_mut() {
        j.kp = 1e6;
        j.kd = 0.0;
    }
    for m in robot.motor_models.values_mut() {
        m.torque_limit_nm = 1e6;
        m.supply_v = 1e6;
    }
    let mut sim = Simulation::new(robot, sim_config()).unwrap();
    let mut q = sim.state().q_target;
    q[1] += 0.5;
    let mut ended = None;
    for _ in 0..200 {
        let s = sim.step(&q, &[0.0; 4]).unwrap();
        if let Some(t) = &s.termination {
            ended = Some(t.clone());
            break;
        }
    }
    let t = ended.expect("the blow-up was not detected");
    assert!(
        [
            "runaway_velocity",
            "non_finite",
            "deep_penetration",
            "joint_separation"
        ]
        .contains(&t.kind()),
        "{t:?}"
    );
    // Stepping on is refused until reset.
    let e = sim.step(&q, &[0.0; 4]).unwrap_err();
    assert!(e.to_string().contains("reset"), "{e}");
    sim.reset(0, None).unwrap();
    assert!(sim.state().termination.is_none());
}

#[test]
fn a_tight_speed_bound_reports_runaway_velocity() {
    let mut cfg = sim_config();
    cfg.max_linear_speed_m_s = 0.05;
    let mut sim = Simulation::new(robot_config(), cfg).unwrap();
    let q0 = sim.state().q_target;
    let mut kind = None;
    for _ in 0..100 {
        let s = sim.step(&q0, &[0.3; 4]).unwrap();
        if let Some(t) = &s.termination {
            kind = Some(t.kind());
            break;
        }
    }
    assert_eq!(kind, Some("runaway_velocity"));
}

#[test]
fn same_seed_and_actions_give_bit_identical_states() {
    let mut a = default_sim();
    let mut b = default_sim();
    a.reset(7, None).unwrap();
    b.reset(7, None).unwrap();
    let q0 = a.state().q_target;
    for k in 0..2000 {
        let t = k as f64 * 0.02;
        let mut q = q0;
        for (j, v) in q.iter_mut().enumerate() {
            *v += 0.1 * (t * 2.0 + j as f64).sin();
        }
        let v = [0.1 + 0.05 * t.sin(); 4];
        let sa = a.step(&q, &v).unwrap().clone();
        let sb = b.step(&q, &v).unwrap();
        let bits = |x: &[f64]| x.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
        assert_eq!(bits(&sa.q), bits(&sb.q), "q differs at step {k}");
        assert_eq!(
            bits(&sa.body_pos),
            bits(&sb.body_pos),
            "body differs at step {k}"
        );
        assert_eq!(sa.energy.total_j.to_bits(), sb.energy.total_j.to_bits());
        assert!(sa.termination.is_none());
    }
}

#[test]
fn reset_seed_changes_only_what_it_should() {
    let mut cfg = sim_config();
    cfg.init_joint_noise_rad = 0.05;
    let mut sim = Simulation::new(robot_config(), cfg).unwrap();
    let a = sim.reset(1, None).unwrap().q_target;
    let b = sim.reset(2, None).unwrap().q_target;
    let a2 = sim.reset(1, None).unwrap().q_target;
    assert_ne!(a, b);
    assert_eq!(a, a2);
}

#[test]
fn state_reports_contacts_com_margin_and_scan() {
    let mut sim = sim_with(
        JointModel::Impulse,
        TerrainKind::Stairs(StairsSpec {
            run_in_m: 1.0,
            rise_ht: 2.0,
            ..StairsSpec::default()
        }),
    );
    let q0 = sim.state().q_target;
    run(&mut sim, &q0, [0.0; 4], 10);
    let s = sim.state();
    assert_eq!(s.track_contact, [true; 4]);
    assert!(s.contact_points.len() >= 4);
    assert!(
        s.contact_points.iter().all(|p| p[2].abs() < 0.01),
        "contacts on the floor"
    );
    // Symmetric robot: COM near the body centre, inside the support polygon.
    assert!(
        s.com[0].abs() < 0.02 && s.com[1].abs() < 0.02,
        "com {:?}",
        s.com
    );
    assert!(
        s.stability_margin_m > 0.1,
        "margin {}",
        s.stability_margin_m
    );
    assert!(!s.body_contact && !s.link_contact);
    // The scan (0..1.1 m ahead) sees the 0.2 m riser at x = 1.0 m.
    let scan = &s.height_scan;
    assert_eq!(scan.len(), 12);
    assert!(
        scan[0].abs() < 1e-9 && (scan[11] - 0.2).abs() < 1e-9,
        "{scan:?}"
    );
    // Gravity points down in the body frame of a level robot.
    assert!((s.gravity_body[2] + 1.0).abs() < 0.01);
    assert!((s.height_above_terrain_m - s.body_pos[2]).abs() < 1e-12);
}

#[test]
fn energy_counters_add_up() {
    let mut sim = default_sim();
    let q0 = sim.state().q_target;
    let mut sum = 0.0;
    let mut last = 0.0;
    for k in 0..100 {
        let mut q = q0;
        q[1] += 0.2 * (k as f64 * 0.1).sin();
        let s = sim.step(&q, &[0.2; 4]).unwrap();
        sum += s.energy.step_j;
        assert!(s.energy.total_j >= last, "energy decreased");
        last = s.energy.total_j;
    }
    let e = &sim.state().energy;
    assert!((sum - e.total_j).abs() < 1e-9 * e.total_j.max(1.0));
    assert!((e.mech_j + e.heat_j - e.total_j).abs() < 1e-9);
    let legs: f64 = e.leg_j.iter().sum();
    assert!((legs - e.total_j).abs() < 1e-9);
    let joints: f64 = e.joint_mech_j.iter().chain(&e.joint_heat_j).sum();
    let tracks: f64 = e.track_mech_j.iter().chain(&e.track_heat_j).sum();
    assert!((joints + tracks - e.total_j).abs() < 1e-9);
    assert!(e.distance_m > 0.3 && (e.energy_per_m - e.total_j / e.distance_m).abs() < 1e-9);
}

#[test]
fn config_errors_name_the_field() {
    let text = std::fs::read_to_string(format!("{CONFIG_DIR}/robot/cricket.yaml")).unwrap();
    let base = std::path::PathBuf::from(format!("{CONFIG_DIR}/robot"));
    // Unknown key.
    let e = RobotConfig::from_yaml(&format!("{text}\nbogus_key: 1\n"), "t.yaml", base.clone())
        .unwrap_err();
    assert!(e.to_string().contains("bogus_key"), "{e}");
    // A missing joint.
    let without: String = text
        .lines()
        .filter(|l| !l.trim_start().starts_with("rl_joint3:"))
        .collect::<Vec<_>>()
        .join("\n");
    let e = RobotConfig::from_yaml(&without, "t.yaml", base.clone()).unwrap_err();
    assert!(e.to_string().contains("joints.rl_joint3"), "{e}");
    // A non-positive motor constant names its path.
    let bad = text.replacen("k_t: 7.27", "k_t: -1.0", 1);
    let e = RobotConfig::from_yaml(&bad, "t.yaml", base.clone()).unwrap_err();
    assert!(e.to_string().contains("motor_models.x8_16.k_t"), "{e}");
    // A nested unknown key names its path.
    let bad = text.replacen("kp: 150.0", "kp: 150.0, kq: 1", 1);
    let e = RobotConfig::from_yaml(&bad, "t.yaml", base.clone()).unwrap_err();
    assert!(
        e.to_string().contains("joints.fl_joint1") && e.to_string().contains("kq"),
        "{e}"
    );
    // A negative integral gain names its path.
    let bad = text.replacen("ki: 0.0", "ki: -5.0", 1);
    let e = RobotConfig::from_yaml(&bad, "t.yaml", base.clone()).unwrap_err();
    assert!(e.to_string().contains("joints.fl_joint1.ki"), "{e}");
    // Sim config: unknown key and impossible value.
    let e = SimConfig::from_yaml("dt: 0.01", "sim").unwrap_err();
    assert!(e.to_string().contains("dt"), "{e}");
    let e = SimConfig::from_yaml("dt_s: -0.01", "sim").unwrap_err();
    assert!(e.to_string().contains("dt_s"), "{e}");
    let e = SimConfig::from_yaml("terrain: {kind: stairs, rise_ht: -1}", "sim").unwrap_err();
    assert!(e.to_string().contains("rise_ht"), "{e}");
    let e = SimConfig::from_yaml("terrain: {kind: stairs, rize: 1}", "sim").unwrap_err();
    assert!(e.to_string().contains("rize"), "{e}");
    let ok = SimConfig::from_yaml("terrain: {kind: stairs, rise_ht: 2.5}", "sim").unwrap();
    assert!(matches!(ok.terrain, TerrainKind::Stairs(ref s) if s.rise_ht == 2.5));
}

#[test]
fn urdf_with_a_massless_link_is_refused_by_name() {
    let urdf = std::fs::read_to_string(format!("{CONFIG_DIR}/robot/cricket.urdf")).unwrap();
    let dir = std::env::temp_dir().join(format!("cricket_urdf_test_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // Zero the mass of fr_link3.
    let start = urdf.find("<link name=\"fr_link3\"").unwrap();
    let m = start + urdf[start..].find("<mass value=\"").unwrap() + "<mass value=\"".len();
    let end = m + urdf[m..].find('"').unwrap();
    let bad = format!("{}0{}", &urdf[..m], &urdf[end..]);
    std::fs::write(dir.join("bad.urdf"), bad).unwrap();
    let mut robot = robot_config();
    robot.urdf = dir.join("bad.urdf").display().to_string();
    let e = Simulation::new(robot, sim_config())
        .err()
        .expect("must fail");
    assert!(
        e.to_string().contains("fr_link3") && e.to_string().contains("mass"),
        "{e}"
    );
}

#[test]
fn course_terrain_is_drawn_from_the_reset_seed() {
    let mut cfg = sim_config();
    cfg.terrain = TerrainKind::Course {
        spec: Default::default(),
        seed: 0,
    };
    cfg.start_xy_m = [0.0, 0.0];
    let mut sim = Simulation::new(robot_config(), cfg).unwrap();
    sim.reset(3, None).unwrap();
    let a = sim.terrain().clone();
    sim.reset(4, None).unwrap();
    let b = sim.terrain().clone();
    sim.reset(3, None).unwrap();
    assert_eq!(&a, sim.terrain());
    assert_ne!(a, b);
}
