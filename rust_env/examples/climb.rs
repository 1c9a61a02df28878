//! Run the scripted climbing gait on single steps: `cargo run --release --example climb -- 1 2 3 4`
//! (rises in h_t). Set CRICKET_CLIMB_VERBOSE=1 to print every move, CRICKET_GYM_CONFIG_DIR to use
//! another configs/ folder (for tuning the gait), CRICKET_CLIMB_SCALES="mass friction motor" to
//! scale the robot as the environments' domain randomisation does, CRICKET_CLIMB_STEPS and
//! CRICKET_CLIMB_TREAD (m) to climb a staircase, CRICKET_CLIMB_PLANNER=search to climb with the
//! search-based planner (each motion's predicted and measured energy and time printed),
//! CRICKET_CLIMB_DOWN=1 to descend the steps instead (the robot starts on the top level).
use cricket_env::locomotion::climb::{run_climb, scale_robot, stairs_climb_setup_with};
use cricket_env::physics::terrain::StairsSpec;
fn main() {
    let default_dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs").to_string();
    // CRICKET_GYM_CONFIG_DIR points the example at another configs/ (for tuning the gait).
    let dir = std::env::var("CRICKET_GYM_CONFIG_DIR").unwrap_or(default_dir);
    let args: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().unwrap())
        .collect();
    let scales: Vec<f64> = std::env::var("CRICKET_CLIMB_SCALES")
        .map(|v| v.split_whitespace().map(|a| a.parse().unwrap()).collect())
        .unwrap_or_else(|_| vec![1.0, 1.0, 1.0]);
    // CRICKET_CLIMB_STEPS and CRICKET_CLIMB_TREAD set the staircase's steps and tread (m).
    let env_num = |k: &str| std::env::var(k).ok().map(|v| v.parse::<f64>().unwrap());
    let defaults = StairsSpec::default();
    let n_steps = env_num("CRICKET_CLIMB_STEPS").map_or(defaults.n_steps, |n| n as usize);
    let tread_m = env_num("CRICKET_CLIMB_TREAD").unwrap_or(defaults.tread_m);
    for &rise in &args {
        let stairs = StairsSpec {
            rise_ht: rise,
            n_steps,
            tread_m,
            descending: std::env::var_os("CRICKET_CLIMB_DOWN").is_some(),
            ..defaults
        };
        let (mut sim, g) =
            stairs_climb_setup_with(std::path::Path::new(&dir), stairs, |robot, sim| {
                scale_robot(robot, sim, scales[0], scales[1], scales[2])
            })
            .unwrap();
        let mut g = g;
        // CRICKET_CLIMB_PLANNER=search climbs with the search-based planner.
        g.planner.enabled = std::env::var("CRICKET_CLIMB_PLANNER").is_ok_and(|v| v == "search");
        let t = std::time::Instant::now();
        let rep = run_climb(&mut sim, &g, 20).unwrap();
        if let Some(p) = &rep.plan {
            println!(
                "  plans {} motions {} expansions {} planning {:.2}s predicted {:.1} J: {}",
                p.plans,
                p.motions,
                p.expansions,
                p.planning_s,
                p.predicted_j,
                p.log.join(", ")
            );
            for r in &p.records {
                println!(
                    "    {:<17} predicted {:6.1} J {:5.2} s, measured {:6.1} J {:5.2} s, margin {:.3} m",
                    r.motion, r.predicted_j, r.predicted_s, r.measured_j, r.measured_s, r.min_margin_m
                );
            }
        }
        let s = sim.state();
        println!("rise {rise}: success {} fail {:?} t {:.1}s E {:.1} J E/m {:.1} margin {:.3} bodyc {} cycles {} phases {:?} body {:?} wall {:.2}s",
          rep.success, rep.failure, rep.time_s, rep.energy.total_j, rep.energy.energy_per_m, rep.min_margin_m, rep.body_contact_steps, rep.cycles, rep.phase_time_s, s.body_pos, t.elapsed().as_secs_f64());
    }
}
