//! The search-based planner's model and search, without physics: where a track may rest, the
//! inverse kinematics of a stance, the equilibrium and margin checks, a plan on flat ground
//! (deterministic), and a "no plan" that names the stance it could not leave.
mod common;

use common::{robot_config, sim_config, CONFIG_DIR};
use cricket_env::locomotion::climb::SETTLE_STEPS;
use cricket_env::locomotion::params::GaitParams;
use cricket_env::locomotion::planner::model::{BodyPose, PlanModel};
use cricket_env::locomotion::planner::search::{Goal, Motion, Planner, StanceGoal, StanceNode};
use cricket_env::physics::sim::UrdfModel;
use cricket_env::physics::terrain::{StairsSpec, Terrain};
use cricket_env::robot::kinematics::LEG_NAMES;

fn gait() -> GaitParams {
    GaitParams::from_file(format!("{CONFIG_DIR}/gait/climb.yaml")).expect("gait")
}

fn model(g: &GaitParams) -> PlanModel {
    let robot = robot_config();
    let urdf = UrdfModel::load(&robot).expect("urdf");
    PlanModel::new(&robot, &sim_config(), &urdf, &g.climb_posture_fl).expect("model")
}

fn planner<'a>(m: &'a PlanModel, t: &'a Terrain, g: &GaitParams) -> Planner<'a> {
    let y = g.foot_y_m;
    Planner::new(
        m,
        t,
        g.planner.clone(),
        g.press_m,
        g.max_joint_acc_rad_s2,
        g.settle_s,
        g.slide_speed_m_s,
        g.roll_speed_m_s.unwrap_or(g.slide_speed_m_s),
        [y, -y, y, -y],
    )
}

/// The climbing posture standing level on the floor with the body at `x`: tips 0.47 m ahead
/// of and behind the body centre, 0.163 m below it (`configs/gait/climb.yaml`).
fn posture_stance(p: &Planner, x: f64, press: f64) -> StanceNode {
    let z = p.model.track_r - press + 0.163;
    p.stance_from(
        [x + 0.47, x + 0.47, x - 0.47, x - 0.47],
        [0.0; 4],
        [false; 4],
        BodyPose {
            x,
            y: 0.0,
            z,
            pitch: 0.0,
        },
    )
    .expect("stance")
}

fn one_step(rise_ht: f64) -> Terrain {
    Terrain::stairs(&StairsSpec {
        rise_ht,
        ..StairsSpec::default()
    })
    .unwrap()
}

#[test]
fn a_level_track_needs_its_support_and_no_riser_under_it() {
    let g = gait();
    let m = model(&g);
    let t = one_step(1.0); // riser at x = 1.0, tread 0.1 m high
    let place = |leg, x, tilt| m.place(&t, leg, x, 0.249, tilt, 0.005, 0.12);
    // A front track on the floor, its tip against the riser: rests on the floor.
    let p = place(0, 0.95, 0.0).expect("on the floor");
    assert!(p.level.abs() < 1e-9 && p.contacts.len() == 2);
    // Its tip 5 cm onto the tread: 5 cm of support is less than 12.
    assert!(place(0, 1.05, 0.0).is_none());
    // 20 cm onto the tread: rests on the tread from the edge to the tip.
    let p = place(0, 1.2, 0.0).expect("on the tread");
    assert!((p.level - 0.1).abs() < 1e-9);
    let xs: Vec<f64> = p.contacts.iter().map(|c| c.x).collect();
    assert!(
        (xs[0] - 1.2).abs() < 1e-9 && (xs[1] - 1.0).abs() < 0.011,
        "{xs:?}"
    );
    // A rear track (pointing back) may rest on the tread with its tip overhanging the edge
    // behind it (as the rule-based gait's rear step-up puts it), if enough of it is on the
    // tread.
    let p = place(2, 0.945, 0.0).expect("on the tread, tip overhanging");
    assert!((p.level - 0.1).abs() < 1e-9);
    let xs: Vec<f64> = p.contacts.iter().map(|c| c.x).collect();
    assert!(
        (xs[0] - 1.0).abs() < 0.011 && (xs[1] - 1.165).abs() < 0.011,
        "{xs:?}"
    );
    assert!(
        place(2, 0.9, 0.0).is_none(),
        "11 cm on the tread is less than 12"
    );
    // Tilted tip down, a track rests on its tip's rounded end alone.
    let p = place(2, 0.7, 0.6).expect("tilted");
    assert_eq!(p.contacts.len(), 1);
    assert!(p.wrist.z > p.tip.z + 0.1);
}

#[test]
fn the_ik_of_the_posture_stance_gives_back_the_posture() {
    let g = gait();
    let m = model(&g);
    let t = Terrain::flat(0.8);
    let p = planner(&m, &t, &g);
    let n = posture_stance(&p, 0.0, 0.0);
    for leg in 0..4 {
        for j in 0..4 {
            let d = n.q[leg * 4 + j] - m.seeds[leg][j];
            // The tips snap to the centimetre.
            assert!(d.abs() < 0.05, "leg {leg} joint {j}: {d}");
        }
    }
    assert!(n.heat_w > 0.0);
}

#[test]
fn a_com_outside_the_support_has_no_holding_forces() {
    let g = gait();
    let m = model(&g);
    let t = Terrain::flat(0.8);
    let p = planner(&m, &t, &g);
    let n = posture_stance(&p, 0.0, g.press_m);
    let four = [0, 1, 2, 3].map(|l| Some(&n.place[l]));
    let com = m.com(&n.body, &n.q);
    assert!(PlanModel::margin(&com, &four) > 0.2);
    assert!(m.holding(&n.body, &n.q, &four, 0.8, 2.0).is_some());
    // The same joint angles with the body (and so the COM) 0.8 m ahead of the tracks.
    let ahead = BodyPose { x: 0.8, ..n.body };
    let com = m.com(&ahead, &n.q);
    assert!(PlanModel::margin(&com, &four) < 0.0);
    assert!(m.holding(&ahead, &n.q, &four, 0.8, 2.0).is_none());
}

#[test]
fn a_plan_on_flat_ground_rolls_and_is_the_same_every_time() {
    let g = gait();
    let m = model(&g);
    let t = Terrain::flat(0.8);
    let p = planner(&m, &t, &g);
    let start = posture_stance(&p, 0.0, g.press_m);
    // The goal: every contact past x = 1.0 (the rear tracks' contacts start at -0.47).
    let goal = Goal {
        level: 0.0,
        edge_x: 1.0,
    };
    let a = p.plan(&start, &goal).expect("a plan");
    let b = p.plan(&start, &goal).expect("a plan");
    assert!(a
        .edges
        .iter()
        .all(|e| matches!(e.motion, Motion::Roll { .. })));
    let rolled: f64 = a
        .edges
        .iter()
        .map(|e| match e.motion {
            Motion::Roll { dx } => dx,
            _ => 0.0,
        })
        .sum();
    assert!(rolled >= 1.47, "rolled {rolled}");
    assert!(a.predicted_j > 0.0);
    let names = |p: &cricket_env::locomotion::planner::search::Plan| {
        p.edges
            .iter()
            .map(|e| (e.motion.describe(), e.energy_j.to_bits()))
            .collect::<Vec<_>>()
    };
    assert_eq!(names(&a), names(&b));
}

#[test]
fn a_stance_goal_is_planned_to_and_a_track_re_tilts_where_it_stands() {
    let g = gait();
    let m = model(&g);
    let t = Terrain::flat(0.8);
    let p = planner(&m, &t, &g);
    let start = posture_stance(&p, 0.0, g.press_m);
    let tips = start.place.clone().map(|pl| pl.tip.x);
    // The rear-left track tilted 0.4 rad where it stands, the others where they are.
    let goal = StanceGoal {
        tips_x: tips,
        tilts: [0.0, 0.0, 0.4, 0.0],
        levels: [0.0; 4],
        tol_x_m: 0.05,
        tol_tilt_rad: 0.05,
    };
    assert!(!goal.reached(&start));
    let plan = p.plan_to_stance(&start, &goal).expect("a plan");
    let end = &plan.edges.last().expect("motions").to;
    assert!(goal.reached(end), "{}", p.describe(end));
    assert!((end.place[2].tilt - 0.4).abs() < 1e-9);
    assert!((end.place[2].tip.x - tips[2]).abs() < 0.05);
    assert!(plan
        .edges
        .iter()
        .any(|e| matches!(e.motion, Motion::Step { leg: 2, .. })));
    // The level goal is not a stance goal: the same planner still rolls to it.
    let rolled = p
        .plan(
            &start,
            &Goal {
                level: 0.0,
                edge_x: 1.0,
            },
        )
        .expect("a plan");
    assert!(rolled
        .edges
        .iter()
        .all(|e| matches!(e.motion, Motion::Roll { .. })));
}

#[test]
fn no_plan_names_the_stance_it_could_not_leave() {
    let mut g = gait();
    g.planner.max_expansions = 20;
    let m = model(&g);
    // A 0.8 m wall: nothing reaches its top.
    let t = one_step(8.0);
    let p = planner(&m, &t, &g);
    let start = posture_stance(&p, 1.0 - 0.52, g.press_m);
    let e = p
        .plan(
            &start,
            &Goal {
                level: 0.8,
                edge_x: 1.0,
            },
        )
        .expect_err("no plan");
    let msg = e.to_string();
    assert!(msg.contains("could not be left"), "{msg}");
    assert!(msg.contains("fl x") && msg.contains("body at"), "{msg}");
    assert!(!e.failures.is_empty(), "{msg}");
}

#[test]
fn planner_parameters_are_checked_by_name() {
    let text = std::fs::read_to_string(format!("{CONFIG_DIR}/gait/climb.yaml")).unwrap();
    // The file without its own `planner:` section.
    let text = text.split("\nplanner:").next().unwrap().to_string();
    let bad = format!("{text}\nplanner: {{heuristic_weight: 0.5}}\n");
    let e = GaitParams::from_yaml(&bad, "climb.yaml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("planner.heuristic_weight"), "{e}");
    let unknown = format!("{text}\nplanner: {{lattice: 0.02}}\n");
    let e = GaitParams::from_yaml(&unknown, "climb.yaml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("lattice"), "{e}");
    let far = format!("{text}\nplanner: {{shifts_m: [0.1, 5.0]}}\n");
    let e = GaitParams::from_yaml(&far, "climb.yaml")
        .unwrap_err()
        .to_string();
    assert!(e.contains("planner.shifts_m") && e.contains("5.0"), "{e}");
}

/// The robot in the climbing posture on flat ground, settled.
fn flat_sim(g: &GaitParams) -> cricket_env::Simulation {
    let mut robot = robot_config();
    robot.initial_posture_fl = g.climb_posture_fl;
    let mut cfg = sim_config();
    cfg.terrain = cricket_env::TerrainKind::Flat;
    let mut sim = cricket_env::Simulation::new(robot, cfg).expect("simulation");
    let q0 = sim.state().q_target;
    common::run(&mut sim, &q0, [0.0; 4], SETTLE_STEPS);
    sim
}

#[test]
fn a_plan_is_carried_out_through_the_simulation() {
    use cricket_env::locomotion::planner::execute::SearchClimber;
    let g = gait();
    let mut sim = flat_sim(&g);
    let x0 = sim.state().body_pos[0];
    // Every contact past 0.3 m ahead of the rear tracks' tips (0.47 m behind the body).
    let mut c = SearchClimber::new(&mut sim, g, 0.0, x0 - 0.47 + 0.3).expect("climber");
    c.climb().expect("climbed");
    assert!(c.at_goal());
    assert!(c.stats.plans >= 1 && c.stats.motions >= 1, "{:?}", c.stats);
    assert!(c.stats.predicted_j > 0.0);
    let steps = c.runner().trace.as_ref().map_or(0, |t| t.len());
    let min_margin = c.runner().min_margin_m;
    assert_eq!(c.runner().body_contact_steps, 0);
    drop(c);
    assert!(steps > 10);
    assert!(min_margin > 0.05, "{min_margin}");
    assert!(
        sim.state().body_pos[0] > x0 + 0.25,
        "{:?}",
        sim.state().body_pos
    );
}

#[test]
fn a_climb_without_a_plan_ends_with_its_reason() {
    use cricket_env::locomotion::climb::{run_climb, stairs_climb_setup};
    let stairs = StairsSpec {
        rise_ht: 8.0,
        ..StairsSpec::default()
    };
    let (mut sim, mut g) =
        stairs_climb_setup(std::path::Path::new(CONFIG_DIR), stairs).expect("setup");
    g.planner.enabled = true;
    g.planner.max_expansions = 10;
    let rep = run_climb(&mut sim, &g, 20).expect("a report");
    assert!(!rep.success);
    let why = rep.failure.expect("a reason");
    assert!(
        why.contains("could not be left") && why.contains("failed on"),
        "{why}"
    );
    assert_eq!(rep.plan.expect("plan stats").motions, 0);
}

/// The robot on `stairs` (`configs/`), settled in its start posture: the simulation and
/// the gait parameters.
fn settled_step(stairs: StairsSpec) -> (cricket_env::Simulation, GaitParams) {
    use cricket_env::locomotion::climb::stairs_climb_setup;
    let (mut sim, g) = stairs_climb_setup(std::path::Path::new(CONFIG_DIR), stairs).expect("setup");
    let q0 = sim.state().q_target;
    for _ in 0..SETTLE_STEPS {
        sim.step(&q0, &[0.0; 4]).expect("settle");
    }
    (sim, g)
}

/// Plan and climb one step of `rise_ht` through the simulation, checking what every climb
/// must give; the simulation at the end and its report.
fn climb_one_step(rise_ht: f64) -> (cricket_env::Simulation, GaitParams) {
    walk_one_step(rise_ht, false)
}

/// One step of `rise_ht` climbed (or, `descending`, descended) by the search-based planner
/// through the simulation, checked motion by motion.
fn walk_one_step(rise_ht: f64, descending: bool) -> (cricket_env::Simulation, GaitParams) {
    use cricket_env::locomotion::climb::{run_climb, stairs_climb_setup};
    let stairs = StairsSpec {
        rise_ht,
        descending,
        ..StairsSpec::default()
    };
    let (mut sim, mut g) =
        stairs_climb_setup(std::path::Path::new(CONFIG_DIR), stairs).expect("setup");
    g.planner.enabled = true;
    let rep = run_climb(&mut sim, &g, 40).expect("a report");
    assert!(rep.success, "{:?}", rep.failure);
    assert_eq!(rep.body_contact_steps, 0);
    let stats = rep.plan.expect("plan stats");
    for leg in LEG_NAMES {
        let step = format!("step {leg}");
        assert!(stats.log.contains(&step), "{leg} never steps: {stats:?}");
    }
    assert!(stats.predicted_j > 0.0 && stats.planning_s > 0.0);
    // Each motion carried out is recorded, predicted beside measured; the durations agree.
    assert_eq!(stats.records.len(), stats.motions);
    for r in &stats.records {
        assert!(r.measured_j > 0.0 && r.predicted_j > 0.0, "{r:?}");
        assert!(r.min_margin_m > 0.0, "{r:?}");
        assert!(
            (r.measured_s - r.predicted_s).abs() < 0.05 * r.predicted_s + 0.05,
            "{r:?}"
        );
    }
    assert!(rep.energy.total_j > 0.0);
    // Every track on the goal level, past its edge.
    let s = sim.state();
    assert!(s.body_pos[0] > sim.terrain().goal_x_m, "{:?}", s.body_pos);
    let goal_z = sim.terrain().top_z_m;
    for (leg, cop) in s.track_cop_m.iter().enumerate() {
        assert!(
            (cop[2] - goal_z).abs() < 0.02,
            "{}: {cop:?}",
            LEG_NAMES[leg]
        );
    }
    (sim, g)
}

#[test]
fn a_two_track_height_step_is_climbed_through_the_stance_with_the_rear_tracks_on_the_riser() {
    use cricket_env::locomotion::planner::execute::SearchClimber;
    let stairs = StairsSpec {
        rise_ht: 2.0,
        ..StairsSpec::default()
    };
    let (mut sim, g) = settled_step(stairs);
    let (top, edge) = (sim.terrain().top_z_m, sim.terrain().goal_x_m);
    let mut c = SearchClimber::new(&mut sim, g, top, edge).expect("climber");
    // The rule-based gait's stance before its rear lifts: the front tracks on the tread, the
    // rear ones leaning 0.4 rad against the riser (`PLAN_FROM_LOOP=3 ... plan_step -- 2`).
    c.via = Some(StanceGoal {
        tips_x: [1.42, 1.42, 0.69, 0.69],
        tilts: [0.0, 0.0, 0.4, 0.4],
        levels: [top, top, 0.0, 0.0],
        tol_x_m: 0.05,
        tol_tilt_rad: 0.05,
    });
    c.climb().expect("climbed");
    assert!(c.off_goal().is_none(), "{:?}", c.off_goal());
    for leg in LEG_NAMES {
        let step = format!("step {leg}");
        assert!(c.stats.log.contains(&step), "{leg} never steps");
    }
    assert_eq!(c.stats.records.len(), c.stats.motions);
    for r in &c.stats.records {
        assert!(r.min_margin_m > 0.0 && r.measured_j > 0.0, "{r:?}");
    }
}

#[test]
fn a_half_track_height_step_down_is_planned_and_descended_through_the_simulation() {
    walk_one_step(0.5, true);
}

#[test]
fn a_half_track_height_step_up_is_planned_and_climbed_through_the_simulation() {
    climb_one_step(0.5);
}

#[test]
fn a_one_track_height_step_up_is_planned_and_climbed_through_the_simulation() {
    climb_one_step(1.0);
}

#[test]
fn from_the_rule_based_pre_lift_stance_only_flipped_rear_knees_plan_a_way_up() {
    let mut g = gait();
    g.planner.knee_flip_legs = vec![2, 3];
    let m = model(&g);
    let t = one_step(1.0);
    let p = planner(&m, &t, &g);
    // Front tips on the 1 h_t tread, rear tips on the floor below the riser at x = 1.0.
    let body = BodyPose {
        x: 1.15,
        y: 0.0,
        z: 0.28,
        pitch: 0.1,
    };
    let goal = Goal {
        level: 0.1,
        edge_x: 1.0,
    };
    let tips = [1.64, 1.64, 0.70, 0.70];
    let start = |flipped| p.stance_from(tips, [0.0; 4], flipped, body);
    let plan = p
        .plan(&start([false, false, true, true]).expect("stance"), &goal)
        .expect("a plan with the rear knees on the other branch");
    assert!(!plan.edges.is_empty());
    // On the posture's branch the rear shanks fold into the riser: nothing leaves.
    let e = p
        .plan(&start([false; 4]).expect("stance"), &goal)
        .expect_err("no plan on the posture's branch");
    assert!(e.to_string().contains("could not be left"), "{e}");
}

#[test]
fn only_the_configured_legs_flip_their_knees_and_each_flip_crosses_the_branch() {
    let mut g = gait();
    g.planner.knee_flip_legs = vec![2, 3];
    let m = model(&g);
    let t = one_step(1.0);
    let stance_at = |p: &Planner| posture_stance(p, 0.3, g.press_m);
    let p = planner(&m, &t, &g);
    let edges = p.successors(&stance_at(&p));
    let flips: Vec<&cricket_env::locomotion::planner::search::Edge> = edges
        .iter()
        .filter(|e| e.to.flipped.contains(&true))
        .collect();
    assert!(!flips.is_empty(), "no knee flip out of the posture stance");
    for e in &flips {
        for l in 0..4 {
            let crossed = m.knee_flipped(l, &e.to.q);
            assert_eq!(crossed, e.to.flipped[l], "leg {l}: {}", e.motion.describe());
            assert!(!e.to.flipped[l] || g.planner.knee_flip_legs.contains(&l));
        }
    }
    g.planner.knee_flip_legs.clear();
    let p = planner(&m, &t, &g);
    assert!(p
        .successors(&stance_at(&p))
        .iter()
        .all(|e| !e.to.flipped.contains(&true)));
}

#[test]
fn a_climber_off_its_goal_level_names_the_track_and_the_level() {
    use cricket_env::locomotion::planner::execute::SearchClimber;
    let g = gait();
    let mut sim = flat_sim(&g);
    let x0 = sim.state().body_pos[0];
    let on = SearchClimber::new(&mut sim, g.clone(), 0.0, x0 - 1.0).expect("climber");
    assert_eq!(on.off_goal(), None);
    drop(on);
    let off = SearchClimber::new(&mut sim, g, 0.05, x0 - 1.0).expect("climber");
    let why = off.off_goal().expect("off the goal level");
    assert!(
        why.contains("track fl") && why.contains("goal level is 0.050"),
        "{why}"
    );
    assert!(!off.at_goal());
}

/// The plan from the state the rule-based gait reaches at `rise_ht` just before its first
/// rear lift (its third movement loop), as measured in the simulation.
fn plan_from_the_rule_based_pre_lift_state(
    rise_ht: f64,
) -> Result<cricket_env::locomotion::planner::search::Plan, cricket_env::Error> {
    use cricket_env::locomotion::climb::Climber;
    use cricket_env::locomotion::planner::execute::SearchClimber;
    use cricket_env::locomotion::stance::StopAtLoop;
    let stairs = StairsSpec {
        rise_ht,
        ..StairsSpec::default()
    };
    let (mut sim, g) = settled_step(stairs);
    let (top, edge) = (sim.terrain().top_z_m, sim.terrain().goal_x_m);
    {
        let mut rules = Climber::with_top(&mut sim, g.clone(), top).expect("climber");
        rules.set_hook(Box::new(StopAtLoop::new(3)));
        let stopped = rules.climb(20).expect_err("stopped before its third loop");
        assert!(stopped.to_string().contains("movement loop 3"), "{stopped}");
    }
    // Both front tracks press on the tread, both rear ones on the floor.
    let cop: Vec<f64> = sim.state().track_cop_m.iter().map(|p| p[2]).collect();
    assert!(cop[0] > top - 0.02 && cop[1] > top - 0.02, "{cop:?}");
    assert!(cop[2] < 0.02 && cop[3] < 0.02, "{cop:?}");
    let climber = SearchClimber::new(&mut sim, g, top, edge).expect("search climber");
    climber.plan()
}

#[test]
fn from_the_rule_based_pre_lift_state_the_rear_legs_are_planned_up_two_and_three_track_heights() {
    for rise_ht in [2.0, 3.0] {
        let plan = plan_from_the_rule_based_pre_lift_state(rise_ht)
            .unwrap_or_else(|e| panic!("{rise_ht} h_t: {e}"));
        let last = &plan.edges.last().expect("motions").to;
        let top = 0.1 * rise_ht;
        for (leg, p) in last.place.iter().enumerate() {
            assert!(
                (p.level - top).abs() < 0.01,
                "{rise_ht} h_t: {} ends on {} ({plan:?})",
                LEG_NAMES[leg],
                p.level
            );
        }
        for leg in ["rl", "rr"] {
            assert!(
                plan.edges
                    .iter()
                    .any(|e| e.motion.describe() == format!("step {leg}")),
                "{rise_ht} h_t: {leg} never steps"
            );
        }
    }
}
