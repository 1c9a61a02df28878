//! The scripted stair-climbing gait (Section III, Fig. 4) on a single step: the whole climb of
//! a 1 h_t step (and of lower and higher ones) with a positive margin at every control step and
//! no body contact; a staircase climbed step by step; the refusal of lifts without margin; the
//! walking-energy table rebuilt by its command; a robot standing further back rolling to the
//! climb's start (as the mode switch's walk does). Rises above 3.2 h_t do not yet
//! succeed (see `docs/results/README.md`).
mod common;
use common::*;
use cricket_env::locomotion::climb::{
    build_walking_table, run_climb, scale_robot, stairs_climb_setup, stairs_climb_setup_with,
    ClimbReport, Climber, SETTLE_STEPS, START_BEFORE_RISER_M,
};
use cricket_env::locomotion::mode_switch::WalkingEnergyTable;
use cricket_env::locomotion::params::GaitParams;
use cricket_env::physics::terrain::StairsSpec;
use cricket_env::Simulation;

fn gait() -> GaitParams {
    GaitParams::from_file(format!("{CONFIG_DIR}/gait/climb.yaml")).unwrap()
}

/// A robot in the climb posture, front tips 5 cm short of a single step of `rise_ht` h_t.
fn step_sim(rise_ht: f64) -> Simulation {
    let stairs = StairsSpec {
        rise_ht,
        ..Default::default()
    };
    stairs_climb_setup(CONFIG_DIR.as_ref(), stairs).unwrap().0
}

/// [`step_sim`] for a robot with its masses, friction and motor constants scaled (the
/// environments' domain randomisation), with the gait.
fn scaled_step_sim(rise_ht: f64, mass: f64, friction: f64, motor: f64) -> (Simulation, GaitParams) {
    let stairs = StairsSpec {
        rise_ht,
        ..Default::default()
    };
    stairs_climb_setup_with(CONFIG_DIR.as_ref(), stairs, |robot, cfg| {
        scale_robot(robot, cfg, mass, friction, motor)
    })
    .unwrap()
}

/// Heights of the contact points of each leg at the end.
fn contact_heights(sim: &Simulation) -> [Vec<f64>; 4] {
    let s = sim.state();
    let mut by_leg: [Vec<f64>; 4] = Default::default();
    for (p, &leg) in s.contact_points.iter().zip(&s.contact_legs) {
        by_leg[leg].push(p[2]);
    }
    by_leg
}

fn assert_safe(rep: &ClimbReport) {
    assert!(
        rep.min_margin_m > 0.0,
        "stability margin went to {} m ({:?})",
        rep.min_margin_m,
        rep.failure
    );
    assert_eq!(rep.body_contact_steps, 0, "the body touched the terrain");
    assert!(rep.trace.iter().all(|p| p.margin_m > 0.0));
}

/// Climb one step of `rise_ht` and check the whole climb: success, every track on the tread,
/// a positive margin at every control step, no body contact, and the three phases in order.
fn assert_climbs(rise_ht: f64) {
    assert_climbs_in(rise_ht, step_sim(rise_ht));
}

/// [`assert_climbs`] on a given simulation of that step.
fn assert_climbs_in(rise_ht: f64, mut sim: Simulation) {
    let g = gait();
    let rep = run_climb(&mut sim, &g, 20).unwrap();
    let rise = rise_ht * 0.1;
    assert!(
        (rep.rise_m - rise).abs() < 1e-9,
        "sensed rise {}",
        rep.rise_m
    );
    assert!(rep.success, "the climb failed: {:?}", rep.failure);
    assert_safe(&rep);
    let h = contact_heights(&sim);
    for (leg, name) in ["fl", "fr", "rl", "rr"].iter().enumerate() {
        assert!(!h[leg].is_empty(), "{name} has no contact");
        assert!(
            h[leg].iter().all(|&z| z > rise - 0.01),
            "{name} is not on the tread: contact heights {:?}",
            h[leg]
        );
    }
    // Phase 1, then 2, then 3, each for a while; the body ends over the tread.
    // Every phase took place (Phase 2, a roll at 0.2 m/s, is the shortest: about 5 s).
    assert!(
        rep.phase_time_s.iter().all(|&t| t > 2.0),
        "{:?}",
        rep.phase_time_s
    );
    let phases: Vec<u8> = rep.trace.iter().map(|p| p.phase).collect();
    assert!(
        phases.windows(2).all(|w| w[1] >= w[0]),
        "phases out of order"
    );
    assert!(
        sim.state().body_pos[0] > stairs_riser_x(),
        "the body is not over the tread"
    );
}

/// x of the first riser of the default single step.
fn stairs_riser_x() -> f64 {
    StairsSpec::default().run_in_m
}

#[test]
fn the_gait_climbs_a_1_ht_step_with_margin_and_no_body_contact() {
    assert_climbs(1.0);
}

#[test]
fn the_gait_climbs_a_half_ht_step_with_the_same_code() {
    assert_climbs(0.5);
}

/// Above h_t, up to 1.3 h_t, the rear legs' step-up needs the body lower than the three raised
/// tracks set it (`Climber::body_drops`).
#[test]
fn the_gait_climbs_a_1_3_ht_step() {
    assert_climbs(1.3);
}

/// 1.5 h_t climbs with the gait values found by `tools/tune_climb.py`: the rear legs walk up
/// close before the front legs step up, with the body 3 cm higher (lower, the first front lift
/// tilts the body onto the lifting leg and is called off).
#[test]
fn the_gait_climbs_a_1_5_ht_step() {
    assert_climbs(1.5);
}

/// 1.6 h_t climbs: a front track lifting high tips up about its wrist, lifts in parts of at
/// most 0.2 m, and is aimed higher by what the joints' compliance lost.
#[test]
fn the_gait_climbs_a_1_6_ht_step() {
    assert_climbs(1.6);
}

/// 2 h_t climbs: the front tracks lift over the riser tipped up (in two parts),
/// and the rear legs step up from a stance retuned for it (`step_up` in `configs/gait/climb.yaml`).
#[test]
fn the_gait_climbs_a_2_ht_step() {
    assert_climbs(2.0);
}

/// 3 h_t climbs: the rear tracks stand steeply, tip down, in the step-up
/// stance (`Climber::steep_stance`): lying level they could not reach the ground from a body
/// high enough to clear the riser's edge.
#[test]
fn the_gait_climbs_a_3_ht_step_with_steep_rear_tracks() {
    assert_climbs(3.0);
}

/// 3.2 h_t climbs: the second rear leg's step-up finds its margin with the
/// front tracks staggered (the one on its side back, the other forward).
#[test]
fn the_gait_climbs_a_3_2_ht_step_with_staggered_front_tracks() {
    assert_climbs(3.2);
}

/// The faster-gait options (on in `configs/gait/climb.yaml`): a swing passing
/// its waypoints without stopping (`swing_through`), rolls at the rolling speed, and
/// re-planned short rear lifts climb 1 h_t in under 85 % of the time the gait takes with
/// them off, with the same safety (positive margin at every step, no body contact, every
/// track on the tread).
#[test]
fn the_faster_gait_options_climb_1_ht_sooner_and_as_safely() {
    let fast = gait();
    assert!(fast.swing_through && fast.retry_short_lifts && fast.rear_lift_relief);
    assert!(fast
        .roll_speed_m_s
        .is_some_and(|v| v > fast.slide_speed_m_s));
    let mut slow = gait();
    slow.swing_through = false;
    slow.roll_speed_m_s = None;
    slow.retry_short_lifts = false;
    slow.rear_lift_relief = false;
    let base = run_climb(&mut step_sim(1.0), &slow, 20).unwrap();
    assert!(base.success, "{:?}", base.failure);
    let mut sim = step_sim(1.0);
    let rep = run_climb(&mut sim, &fast, 20).unwrap();
    assert!(rep.success, "the climb failed: {:?}", rep.failure);
    assert_safe(&rep);
    assert!(
        rep.time_s < 0.85 * base.time_s,
        "{} s with the options, {} s without",
        rep.time_s,
        base.time_s
    );
    for (leg, zs) in contact_heights(&sim).iter().enumerate() {
        assert!(
            !zs.is_empty() && zs.iter().all(|&z| z > 0.09),
            "leg {leg}: {zs:?}"
        );
    }
}

/// With the faster options but not `rear_lift_relief`, the 3-step 1 h_t staircase on 0.6 m
/// treads stalls at its second step: no rear foothold and body position give a rear lift
/// its full `lift_margin_m` on the short tread. With it (the default) such a lift is planned
/// with less, as front lifts are, and the staircase is climbed safely.
#[test]
fn rear_lift_relief_lets_the_faster_gait_climb_a_short_tread_staircase() {
    let stairs = StairsSpec {
        rise_ht: 1.0,
        n_steps: 3,
        tread_m: 0.6,
        ..Default::default()
    };
    let mut g = gait();
    assert!(g.rear_lift_relief);
    let (mut sim, _) = stairs_climb_setup(CONFIG_DIR.as_ref(), stairs.clone()).unwrap();
    let rep = run_climb(&mut sim, &g, 30).unwrap();
    assert!(rep.success, "the climb failed: {:?}", rep.failure);
    assert_safe(&rep);
    g.rear_lift_relief = false;
    let (mut sim, _) = stairs_climb_setup(CONFIG_DIR.as_ref(), stairs).unwrap();
    let rep = run_climb(&mut sim, &g, 30).unwrap();
    assert!(!rep.success);
    let why = rep.failure.unwrap_or_default();
    assert!(
        why.contains("stalled") && why.contains("refusing to lift leg r"),
        "{why}"
    );
}

/// 4 h_t does not climb yet. The attempt gets through Phases 1
/// and 2 (the roll stops short of the edge, the rear tracks close up under the body and
/// stand steeply, the body rises over the edge) and is refused at the first rear lift of
/// Phase 3, with no body contact: no body position both gives the lift its margin and
/// keeps every leg in reach. This pins how far it gets; a change that climbs 4 h_t replaces
/// it with `assert_climbs(4.0)`.
#[test]
fn the_4_ht_attempt_reaches_the_rear_step_up_and_is_refused_there() {
    let mut sim = step_sim(4.0);
    let rep = run_climb(&mut sim, &gait(), 20).unwrap();
    assert!(!rep.success);
    let why = rep.failure.as_deref().unwrap_or("");
    assert!(
        why.contains("phase 3: rear leg 2 cannot step up") && why.contains("leg rl"),
        "{why}"
    );
    assert_eq!(rep.body_contact_steps, 0);
    assert!(
        rep.phase_time_s[1] > 5.0 && rep.phase_time_s[2] > 0.0,
        "{:?}",
        rep.phase_time_s
    );
}

/// The walking-energy table under `configs/` is what its command
/// (`cargo run --release --example walking_table`) builds from the scripted climb: two of its
/// rises rebuilt here (1 h_t, and 3 h_t with the steep step-up) match the committed values.
#[test]
fn the_walking_energy_table_is_rebuilt_by_its_command() {
    let saved = WalkingEnergyTable::from_file(format!("{CONFIG_DIR}/walking_energy.yaml")).unwrap();
    assert!(saved
        .source
        .as_deref()
        .is_some_and(|s| s.contains("--example walking_table")));
    let built = build_walking_table(CONFIG_DIR.as_ref(), &[1.0, 3.0], 20).unwrap();
    for p in &built.points {
        let s = saved
            .points
            .iter()
            .find(|q| (q.rise_ht - p.rise_ht).abs() < 1e-12)
            .unwrap_or_else(|| panic!("no {} h_t entry in the saved table", p.rise_ht));
        let rel = (s.energy_j_per_m - p.energy_j_per_m).abs() / p.energy_j_per_m;
        assert!(
            rel < 1e-9,
            "{} h_t: saved {} J/m, rebuilt {} J/m (rebuild configs/walking_energy.yaml)",
            p.rise_ht,
            s.energy_j_per_m,
            p.energy_j_per_m
        );
    }
}

/// The environments' domain randomisation draws friction within ±20 % and masses and motor
/// constants within ±10 % (`cricket_gym/envs/_base.py`); the gait climbs 1 h_t at the corners
/// that failed before lifts that drag on the riser were called off and the centre line was
/// re-taken after the roll (friction 0.8 and 1.2 with the other scales at 1, and light
/// and slippery with weak motors).
#[test]
fn the_gait_climbs_1_ht_at_the_domain_randomisation_extremes() {
    for (mass, friction, motor) in [(1.0, 0.8, 1.0), (1.0, 1.2, 1.0), (0.9, 0.8, 0.9)] {
        let (sim, _) = scaled_step_sim(1.0, mass, friction, motor);
        assert_climbs_in(1.0, sim);
    }
}

#[test]
fn planted_tracks_rest_on_one_level_and_never_straddle_the_edge() {
    let g = gait();
    let mut sim = step_sim(1.0);
    run_climb(&mut sim, &g, 20).unwrap();
    for (leg, zs) in contact_heights(&sim).iter().enumerate() {
        let (lo, hi) = zs
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &z| {
                (a.min(z), b.max(z))
            });
        assert!(
            zs.is_empty() || hi - lo < 0.02,
            "leg {leg} touches two levels: contact heights {zs:?}"
        );
    }
}

#[test]
fn a_lift_without_the_minimum_margin_is_refused_naming_the_leg() {
    // No body shift can give 0.3 m of three-leg margin: every lift is refused, none executed.
    let mut g = gait();
    g.min_stability_margin_m = 0.3;
    let mut sim = step_sim(1.0);
    let rep = run_climb(&mut sim, &g, 5).unwrap();
    assert!(!rep.success);
    let f = rep.failure.expect("the climb must fail");
    assert!(f.contains("refusing to lift leg"), "{f}");
    assert!(["fl", "fr", "rl", "rr"]
        .iter()
        .any(|n| f.contains(&format!("leg {n}"))));
    // No leg left the ground: a lift drops the margin to the three-leg value (< 0.1 m).
    assert!(
        rep.min_margin_m > 0.15,
        "a leg lifted: margin {}",
        rep.min_margin_m
    );
}

/// A staircase is climbed one step at a time, each with the whole cycle: after a
/// step-up the front tracks slide forward to the next riser and Phase 1 starts again. Three
/// 1 h_t steps, with the default 0.6 m treads and with 0.8 m treads: every track on the top
/// tread, a positive margin at every control step, no body contact, and each step's three
/// phases in order (1, 2, 3, then 1 again). On 0.6 m treads the stance after a step-up is
/// short, and the next step's front lifts are planned with less than their full margin
/// buffer (with the full buffer they are refused).
#[test]
fn the_gait_climbs_a_three_step_staircase_step_by_step() {
    for tread_m in [StairsSpec::default().tread_m, 0.8] {
        let stairs = StairsSpec {
            rise_ht: 1.0,
            n_steps: 3,
            tread_m,
            ..Default::default()
        };
        let (mut sim, g) = stairs_climb_setup(CONFIG_DIR.as_ref(), stairs.clone()).unwrap();
        let rep = run_climb(&mut sim, &g, 30).unwrap();
        assert!(
            (rep.rise_m - 0.3).abs() < 1e-9,
            "sensed rise {}",
            rep.rise_m
        );
        assert!(
            rep.success,
            "tread {tread_m} m: the climb failed: {:?}",
            rep.failure
        );
        assert_safe(&rep);
        for (leg, zs) in contact_heights(&sim).iter().enumerate() {
            assert!(
                !zs.is_empty() && zs.iter().all(|&z| z > 0.29),
                "tread {tread_m} m: leg {leg} is not on the top tread: contact heights {zs:?}"
            );
        }
        // Phase 1 begins three times: once per step.
        let phases: Vec<u8> = rep.trace.iter().map(|p| p.phase).collect();
        let starts = phases.windows(2).filter(|w| w[1] == 1 && w[0] == 3).count();
        assert_eq!(
            starts, 2,
            "tread {tread_m} m: Phase 1 restarted {starts} times after a Phase 3"
        );
        let top_tread = stairs.run_in_m + 2.0 * stairs.tread_m;
        assert!(
            sim.state().body_pos[0] > top_tread,
            "tread {tread_m} m: the body is not over the top tread"
        );
    }
}

#[test]
fn a_robot_standing_further_back_rolls_to_the_climbs_start_and_climbs() {
    // As the mode switch's walk starts a climb: 12 cm further back than the stairs task's
    // start, the tracks taken as resting on the ground, a roll with the joints still to the
    // start distance, then the climb. (The robot is spawned in the posture, so the sag that
    // `rest_on_terrain` is for is not exercised here: the mode-switch tests in
    // tests/test_envs.py climb after taking the posture standing.)
    let stairs = StairsSpec {
        rise_ht: 1.0,
        ..Default::default()
    };
    let start = stairs.run_in_m - START_BEFORE_RISER_M;
    let (mut sim, g) = stairs_climb_setup_with(CONFIG_DIR.as_ref(), stairs, |_, cfg| {
        cfg.start_xy_m[0] -= 0.12;
    })
    .unwrap();
    let q0 = sim.state().q_target;
    for _ in 0..SETTLE_STEPS {
        sim.step(&q0, &[0.0; 4]).unwrap();
    }
    let mut c = Climber::new(&mut sim, g).unwrap();
    c.rest_on_terrain();
    c.roll_to_start().unwrap();
    let x = c.runner().sim.state().body_pos[0];
    assert!(
        (x - start).abs() < 0.015,
        "body at {x:.3} m, the start is {start:.3} m"
    );
    c.climb(20).unwrap();
    assert!(c.runner().min_margin_m > 0.0 && c.runner().body_contact_steps == 0);
    drop(c);
    let top = 0.1 - 1e-3;
    for (leg, hs) in contact_heights(&sim).iter().enumerate() {
        assert!(
            !hs.is_empty() && hs.iter().all(|&h| h > top),
            "leg {leg}: {hs:?}"
        );
    }
}

/// A heavy, grippy robot (mass × 1.096, friction × 1.074, motors × 1.030: one of the 30
/// randomised robots) at 3 h_t fails at the second rear lift. Before that, regaining reach
/// had planned a body move in which the overhanging first rear track's θ2 turned 3.0 rad
/// while planted: the robot lurched 14 cm forward and 13 cm sideways and the margin went to
/// −0.028 m. Such a move is now refused (and regaining reach takes another), so whatever the
/// outcome the margin stays positive and the body stays on its line.
#[test]
fn no_body_move_swings_a_planted_track_off_its_foothold() {
    let (mut sim, g) = scaled_step_sim(3.0, 1.096, 1.074, 1.030);
    let rep = run_climb(&mut sim, &g, 20).unwrap();
    assert!(
        rep.min_margin_m > 0.0,
        "margin went to {} ({:?})",
        rep.min_margin_m,
        rep.failure
    );
    let y = sim.state().body_pos[1];
    assert!(
        y.abs() < 0.08,
        "the body ended {y:.3} m off the centre line"
    );
}
