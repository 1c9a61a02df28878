//! Internal forces of the rolling posture, with and without the posture loop
//! (`rust_env/src/locomotion/posture.rs`), measured in the simulation:
//!
//! - standing on flat ground (the rolling controller at 0 m/s for 3 s): each track's
//!   tangential over normal contact force, mean over the last second;
//! - rolling at 0.2 m/s on flat ground: energy per metre (mechanical and heat), each belt's
//!   mean load;
//! - rolling at 0.2 m/s over single steps of 0.5 and 1 h_t: energy per metre, success;
//! - the lowest track friction (0.1 to 0.9 by 0.05) on which the robot stands (no track
//!   slides 5 mm in 3 s), rolls 1 m on flat ground, and rolls onto a 1 h_t step.
//!
//! `cargo run --release --example internal_forces -- [--out DIR] [--quick] [--posture Q]`
//! prints a table and, with `--out`, writes `DIR/internal_forces.md` and
//! `DIR/internal_forces.csv`. Three columns: the former rolling posture held as it is
//! (`posture.enabled: false`: the joints hold the posture itself and every belt holds its own
//! speed), the rolling posture of `configs/robot/cricket.yaml` (or `--posture a,b,c,d`, fl's
//! four angles) held as it is, and the same with the posture loop (`configs/gait/roll.yaml`).
//! `--quick` leaves out the friction sweeps.

use std::fmt::Write as _;

use cricket_env::locomotion::rolling::{run_roll, RollController, RollParams};
use cricket_env::physics::terrain::StairsSpec;
use cricket_env::robot::kinematics::LegKinematics;
use cricket_env::{RobotConfig, SimConfig, Simulation, TerrainKind};

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs");

/// The rolling posture of fl before the legs were put under the body (tracks far ahead of and
/// behind the shoulders): the splayed stance the belts fought. Also `configs/gait/roll.yaml`'s
/// brace posture.
const FORMER: [f64; 4] = [0.0, 1.3, -0.5, -0.8];

struct Setup {
    robot: RobotConfig,
    sim: SimConfig,
    roll: RollParams,
}

thread_local! {
    /// The fore-aft part of the last `stand`'s tangential/normal ratios.
    static FORE_AFT: std::cell::Cell<[f64; 4]> = const { std::cell::Cell::new([0.0; 4]) };
    /// The rolling posture of the front-left leg under test (`--posture`); `None`: the config's.
    static POSTURE: std::cell::Cell<Option<[f64; 4]>> = const { std::cell::Cell::new(None) };
}

fn setup(posture: bool, friction: Option<f64>, rise_ht: f64) -> cricket_env::Result<Setup> {
    let mut robot = RobotConfig::from_file(format!("{DIR}/robot/cricket.yaml"))?;
    if let Some(q) = POSTURE.with(|p| p.get()) {
        robot.initial_posture_fl = q;
    }
    if let Some(mu) = friction {
        robot.track_friction = mu;
    }
    let mut sim = SimConfig::from_file(format!("{DIR}/sim.yaml"))?;
    if rise_ht > 0.0 {
        sim.terrain = TerrainKind::Stairs(StairsSpec {
            rise_ht,
            ..StairsSpec::default()
        });
    }
    let mut roll = RollParams::from_file(format!("{DIR}/gait/roll.yaml"))?;
    roll.posture.enabled = posture;
    Ok(Setup { robot, sim, roll })
}

/// Standing: per track (tangential/normal ratio), and the largest track slide (m).
fn stand(posture: bool, friction: Option<f64>) -> cricket_env::Result<([f64; 4], f64)> {
    let st = setup(posture, friction, 0.0)?;
    let mut sim = Simulation::new(st.robot, st.sim)?;
    let mut c = RollController::new(&sim, st.roll, 0.0)?;
    let dt = sim.sim_config().control_period_s();
    let n = (3.0 / dt).round() as usize;
    let last = (1.0 / dt).round() as usize;
    let (mut t, mut nn, mut fa) = ([0.0; 4], [0.0; 4], [0.0; 4]);
    let mut start: Option<Vec<[f64; 3]>> = None;
    let mut slide: f64 = 0.0;
    for k in 0..n {
        let s = match c.step(&mut sim) {
            Ok(s) => s.clone(),
            Err(_) => return Ok(([f64::INFINITY; 4], f64::INFINITY)),
        };
        // Track slide: each track tip's drift (world) from where it was after 0.5 s.
        let tips = track_tips(&s);
        if k == (0.5 / dt) as usize {
            start = Some(tips.to_vec());
        }
        if let Some(p0) = &start {
            for (a, b) in p0.iter().zip(&tips) {
                let d = ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)).sqrt();
                if d.is_finite() {
                    slide = slide.max(d);
                } else {
                    slide = f64::INFINITY;
                }
            }
        }
        if k + last >= n {
            for i in 0..4 {
                let f = s.track_friction_n[i];
                t[i] += (f[0] * f[0] + f[1] * f[1] + f[2] * f[2]).sqrt();
                fa[i] += f[0].abs();
                nn[i] += s.track_normal_n[i];
            }
        }
    }
    FORE_AFT.with(|c| c.set(std::array::from_fn(|i| fa[i] / nn[i])));
    Ok((std::array::from_fn(|i| t[i] / nn[i]), slide))
}

/// World positions of the four track tips (origin of D-H frame 4).
fn track_tips(s: &cricket_env::State) -> [[f64; 3]; 4] {
    let iso = cricket_env::locomotion::posture::body_iso(s);
    std::array::from_fn(|leg| {
        let k = LegKinematics::cricket(leg);
        let q: [f64; 4] = std::array::from_fn(|j| s.q[leg * 4 + j]);
        let p = iso.transform_point(&k.tip_body(&q).into());
        [p.x, p.y, p.z]
    })
}

struct Roll {
    success: bool,
    per_m: f64,
    mech_per_m: f64,
    failure: Option<String>,
}

fn roll(posture: bool, friction: Option<f64>, rise_ht: f64, dist: f64) -> Roll {
    let r = (|| {
        let st = setup(posture, friction, rise_ht)?;
        let mut sim = Simulation::new(st.robot, st.sim)?;
        let rep = run_roll(&mut sim, &st.roll, 0.2, dist, 30.0)?;
        let mech = rep.energy.mech_j;
        Ok::<_, cricket_env::Error>((rep, mech))
    })();
    match r {
        Ok((rep, mech)) => Roll {
            success: rep.success,
            per_m: rep.energy_per_m,
            mech_per_m: mech / rep.path_m,
            failure: rep.failure,
        },
        Err(e) => Roll {
            success: false,
            per_m: f64::NAN,
            mech_per_m: f64::NAN,
            failure: Some(e.to_string()),
        },
    }
}

/// Mean belt loads while rolling 1 m on flat ground after 0.5 m of run-up.
fn flat_loads(posture: bool) -> cricket_env::Result<[f64; 4]> {
    let st = setup(posture, None, 0.0)?;
    let mut sim = Simulation::new(st.robot, st.sim)?;
    let mut c = RollController::new(&sim, st.roll, 0.2)?;
    let mut sum = [0.0; 4];
    let mut n = 0.0;
    loop {
        let s = c.step(&mut sim)?;
        let x = s.body_pos[0];
        if x > 0.5 {
            for (a, l) in sum.iter_mut().zip(&s.track_load_n) {
                *a += l;
            }
            n += 1.0;
        }
        if x > 1.5 || s.time_s > 30.0 {
            break;
        }
    }
    Ok(sum.map(|v| v / n))
}

fn lowest<F: Fn(f64) -> bool>(ok: F) -> Option<f64> {
    let mut best = None;
    for k in (2..=18).rev() {
        let mu = k as f64 * 0.05;
        if ok(mu) {
            best = Some(mu);
        } else {
            break;
        }
    }
    best
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let out = args
        .iter()
        .position(|a| a == "--out")
        .and_then(|i| args.get(i + 1))
        .cloned();
    let quick = args.iter().any(|a| a == "--quick");
    if let Some(q) = args
        .iter()
        .position(|a| a == "--posture")
        .and_then(|i| args.get(i + 1))
    {
        let v: Vec<f64> = q.split(',').map(str::parse).collect::<Result<_, _>>()?;
        let q: [f64; 4] = v
            .try_into()
            .map_err(|_| "--posture takes four comma-separated angles (rad)")?;
        POSTURE.with(|p| p.set(Some(q)));
    }
    let chosen = POSTURE.with(|p| p.get());
    // (label, rolling posture of fl (None: configs/robot/cricket.yaml's), posture loop on)
    let columns: [(&str, Option<[f64; 4]>, bool); 3] = [
        (
            "the former rolling posture [0, 1.3, -0.5, -0.8] held as it is",
            Some(FORMER),
            false,
        ),
        ("the rolling posture held as it is", chosen, false),
        ("the rolling posture with the posture loop", chosen, true),
    ];
    let fmt4 = |v: [f64; 4]| {
        v.iter()
            .map(|x| format!("{x:.3}"))
            .collect::<Vec<_>>()
            .join(" / ")
    };
    let fmt_roll = |r: &Roll| {
        if r.success {
            format!("{:.1} J/m ({:.1} mechanical)", r.per_m, r.mech_per_m)
        } else {
            format!("fails: {}", r.failure.clone().unwrap_or_default())
        }
    };
    let mut names: Vec<String> = vec![
        "standing: tangential/normal force, fl / fr / rl / rr".into(),
        "standing: fore-aft/normal force (the part the joints and belts set)".into(),
        "standing: largest track slide in 2.5 s (mm)".into(),
        "rolling 0.2 m/s, flat: mean belt load fl / fr / rl / rr (N)".into(),
        "rolling 0.2 m/s, flat: energy per metre".into(),
        "rolling 0.2 m/s over a 0.5 h_t step: energy per metre".into(),
        "rolling 0.2 m/s over a 1 h_t step: energy per metre".into(),
    ];
    if !quick {
        names.push("lowest friction: stands (no track slides 5 mm)".into());
        names.push("lowest friction: rolls 1 m on flat ground".into());
        names.push("lowest friction: rolls onto a 1 h_t step".into());
    }
    let mut cells: Vec<Vec<String>> = vec![Vec::new(); names.len()];
    for (_, posture, on) in columns {
        POSTURE.with(|p| p.set(posture));
        let (ratio, slide) = stand(on, None)?;
        let fore_aft = FORE_AFT.with(|c| c.get());
        let mut col = vec![
            fmt4(ratio),
            fmt4(fore_aft),
            format!("{:.2}", slide * 1e3),
            fmt4(flat_loads(on)?),
        ];
        for rise in [0.0, 0.5, 1.0] {
            col.push(fmt_roll(&roll(on, None, rise, 1.9)));
        }
        if !quick {
            for test in 0..3 {
                let m = lowest(|mu| match test {
                    0 => stand(on, Some(mu)).is_ok_and(|(_, sl)| sl < 0.005),
                    1 => roll(on, Some(mu), 0.0, 1.0).success,
                    _ => roll(on, Some(mu), 1.0, 1.9).success,
                });
                col.push(m.map_or("none of 0.1-0.9".to_string(), |m| format!("{m:.2}")));
            }
        }
        for (c, v) in cells.iter_mut().zip(col) {
            c.push(v);
        }
    }
    let mut md = format!(
        "| measure | {} |\n|---|---|---|---|\n",
        columns.map(|c| c.0).join(" | ")
    );
    let mut csv = String::from("measure,former_posture_held,posture_held,posture_loop\n");
    for (name, c) in names.iter().zip(&cells) {
        let _ = writeln!(md, "| {name} | {} |", c.join(" | "));
        let _ = writeln!(csv, "{name},{}", c.join(","));
    }
    print!("{md}");
    if let Some(dir) = out {
        std::fs::create_dir_all(&dir)?;
        let mut text = String::from(
            "# Internal forces: the rolling posture with and without the posture loop\n\n\
             Written by `cargo run --release --example internal_forces -- --out docs/results` \
             (rust_env/examples/internal_forces.rs); nominal robot, `configs/`.\n\n",
        );
        text.push_str(&md);
        let p = format!("{dir}/internal_forces.md");
        std::fs::write(&p, text)?;
        let p = format!("{dir}/internal_forces.csv");
        std::fs::write(&p, &csv)?;
    }
    Ok(())
}
