//! Plan (without carrying it out) a climb of one step: `cargo run --release --example plan_step -- 2`
//! (rises in h_t; `PLAN_DOWN=1` descends them, `PLAN_EXP` sets the search's expansions, 200;
//! `PLAN_START="fl fr rl rr x z pitch"` plans from the stance with those level tracks' tip x and
//! that body pose, m and rad, instead of the robot's start; four more numbers, 0 or 1, say which
//! legs stand on the other knee branch, and `PLAN_START_TILTS="fl fr rl rr"` sets the tracks'
//! tilts (rad); `PLAN_FROM_LOOP=N` plans from the state the rule-based
//! gait leaves when its N-th movement loop (one leg's step) is about to begin, as measured in
//! the simulation; `PLAN_STANCES=1` prints the stance each motion ends in;
//! `PLAN_GOAL="x x x x t t t t z z z z"` plans to the stance with those tips x, tilts (rad)
//! and levels (m), each track within 5 cm and 0.05 rad, instead of the goal level, and
//! `PLAN_VIA` (the same numbers) plans through that stance to the goal level and carries the
//! plan out in the simulation, printing each motion's predicted and measured energy;
//! `CRICKET_GYM_CONFIG_DIR` another configs/).
use cricket_env::error::Error;
use cricket_env::locomotion::climb::{stairs_climb_setup, Climber, SETTLE_STEPS};
use cricket_env::locomotion::planner::execute::SearchClimber;
use cricket_env::locomotion::planner::model::BodyPose;
use cricket_env::locomotion::planner::search::{Goal, StanceGoal};
use cricket_env::locomotion::stance::StopAtLoop;
use cricket_env::physics::terrain::StairsSpec;
fn main() {
    // CRICKET_GYM_CONFIG_DIR points the example at another configs/.
    let dir = std::env::var("CRICKET_GYM_CONFIG_DIR")
        .unwrap_or(concat!(env!("CARGO_MANIFEST_DIR"), "/../configs").to_string());
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    let exp: usize = std::env::var("PLAN_EXP").map_or(200, |v| v.parse().unwrap());
    for &rise in &args {
        let stairs = StairsSpec {
            rise_ht: rise,
            descending: std::env::var_os("PLAN_DOWN").is_some(),
            ..StairsSpec::default()
        };
        let (mut sim, mut g) = stairs_climb_setup(std::path::Path::new(&dir), stairs).unwrap();
        g.planner.max_expansions = exp;
        let q0 = sim.state().q_target;
        for _ in 0..SETTLE_STEPS {
            sim.step(&q0, &[0.0; 4]).unwrap();
        }
        let (top, edge) = (sim.terrain().top_z_m, sim.terrain().goal_x_m);
        if let Ok(v) = std::env::var("PLAN_FROM_LOOP") {
            let mut rules = Climber::with_top(&mut sim, g.clone(), top).unwrap();
            rules.set_hook(Box::new(StopAtLoop::new(v.parse().unwrap())));
            match rules.climb(20) {
                Err(Error::Interrupted(at)) => eprintln!("rule-based gait stopped at {at}"),
                other => eprintln!("rule-based gait ended before that loop: {other:?}"),
            }
        }
        let mut c = SearchClimber::new(&mut sim, g, top, edge).unwrap();
        let t = std::time::Instant::now();
        if let Ok(v) = std::env::var("PLAN_VIA") {
            // Plan through that stance to the goal level and carry the plan out.
            c.via = Some(stance_goal("PLAN_VIA", &v));
            let result = c.climb();
            for m in &c.stats.records {
                println!(
                    "  {:<18} predicted {:6.1} J {:5.2} s, measured {:6.1} J {:5.2} s, margin {:.3} m",
                    m.motion, m.predicted_j, m.predicted_s, m.measured_j, m.measured_s, m.min_margin_m
                );
            }
            let measured: f64 = c.stats.records.iter().map(|m| m.measured_j).sum();
            let seconds: f64 = c.stats.records.iter().map(|m| m.measured_s).sum();
            let margin = c
                .stats
                .records
                .iter()
                .map(|m| m.min_margin_m)
                .fold(f64::INFINITY, f64::min);
            println!(
                "rise {rise} via: {}; {} motions in {seconds:.1} s, least margin {margin:.3} m, \
                 predicted {:.1} J, measured {:.1} J, {} plans, {} expansions, planning \
                 {:.1} s; off the goal: {}",
                result.map_or_else(|e| e.to_string(), |_| "climbed".to_string()),
                c.stats.motions,
                c.stats.predicted_j,
                measured,
                c.stats.plans,
                c.stats.expansions,
                c.stats.planning_s,
                c.off_goal().unwrap_or_else(|| "none".to_string())
            );
            continue;
        }
        let planner = c.planner();
        let start = match std::env::var("PLAN_START") {
            Ok(v) => {
                let a: Vec<f64> = v.split_whitespace().map(|x| x.parse().unwrap()).collect();
                assert!(
                    a.len() == 7 || a.len() == 11,
                    "PLAN_START takes 7 or 11 numbers, got {v:?}"
                );
                let flipped = std::array::from_fn(|l| a.get(7 + l).is_some_and(|&f| f != 0.0));
                let body = BodyPose {
                    x: a[4],
                    y: 0.0,
                    z: a[5],
                    pitch: a[6],
                };
                // PLAN_START_TILTS="fl fr rl rr": the tracks' tilts (rad, tip down), 0 unless set.
                let tilts: Vec<f64> = std::env::var("PLAN_START_TILTS")
                    .map(|v| v.split_whitespace().map(|x| x.parse().unwrap()).collect())
                    .unwrap_or_else(|_| vec![0.0; 4]);
                let tilts = [tilts[0], tilts[1], tilts[2], tilts[3]];
                planner
                    .stance_from([a[0], a[1], a[2], a[3]], tilts, flipped, body)
                    .map_err(|e| format!("the start stance: {e}"))
            }
            Err(_) => c.measured_stance(&planner).map_err(|e| e.to_string()),
        };
        let planned = start.and_then(|start| match std::env::var("PLAN_GOAL") {
            // PLAN_GOAL="4 tips x, 4 tilts, 4 levels": plan to that stance instead.
            Ok(v) => {
                let goal = stance_goal("PLAN_GOAL", &v);
                planner
                    .plan_to_stance(&start, &goal)
                    .map_err(|e| e.to_string())
            }
            Err(_) => planner
                .plan(
                    &start,
                    &Goal {
                        level: top,
                        edge_x: edge,
                    },
                )
                .map_err(|e| e.to_string()),
        });
        match planned {
            Ok(p) => {
                println!(
                    "rise {rise}: {} edges, predicted {:.1} J, {:.1} s, {} expansions, {:.2} s",
                    p.edges.len(),
                    p.predicted_j,
                    p.duration_s,
                    p.expansions,
                    p.planning_s
                );
                println!("  from: {}", c.planner().describe(&p.start));
                for e in &p.edges {
                    println!(
                        "  {} E {:.1} J T {:.2} s{}",
                        e.motion.describe(),
                        e.energy_j,
                        e.duration_s,
                        if e.to.flipped.contains(&true) {
                            format!(" (knees on the other branch: {:?})", e.to.flipped)
                        } else {
                            String::new()
                        }
                    );
                    if std::env::var_os("PLAN_STANCES").is_some() {
                        println!("    to: {}", c.planner().describe(&e.to));
                    }
                }
            }
            Err(e) => println!("rise {rise}: {e} ({:.2} s)", t.elapsed().as_secs_f64()),
        }
    }
}

/// A stance goal from 12 numbers (4 tips x, 4 tilts, 4 levels), each track within 5 cm and
/// 0.05 rad; `var` names the variable they came from.
fn stance_goal(var: &str, v: &str) -> StanceGoal {
    let a: Vec<f64> = v.split_whitespace().map(|x| x.parse().unwrap()).collect();
    assert!(a.len() == 12, "{var} takes 12 numbers, got {v:?}");
    StanceGoal {
        tips_x: [a[0], a[1], a[2], a[3]],
        tilts: [a[4], a[5], a[6], a[7]],
        levels: [a[8], a[9], a[10], a[11]],
        tol_x_m: 0.05,
        tol_tilt_rad: 0.05,
    }
}
