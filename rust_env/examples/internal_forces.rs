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
//! `cargo run --release --example internal_forces -- [--out DIR] [--quick]`
//! prints a table and, with `--out`, writes `DIR/internal_forces.md` and
//! `DIR/internal_forces.csv`. "without" is `posture.enabled: false` (the joints hold the
//! posture itself and every belt holds its own speed), "with" is `configs/gait/roll.yaml`.

use std::fmt::Write as _;

use cricket_env::locomotion::rolling::{run_roll, RollController, RollParams};
use cricket_env::physics::terrain::StairsSpec;
use cricket_env::robot::kinematics::LegKinematics;
use cricket_env::{RobotConfig, SimConfig, Simulation, TerrainKind};

const DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs");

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
    loads: [f64; 4],
    failure: Option<String>,
}

fn roll(posture: bool, friction: Option<f64>, rise_ht: f64, dist: f64) -> Roll {
    let r = (|| {
        let st = setup(posture, friction, rise_ht)?;
        let mut sim = Simulation::new(st.robot, st.sim)?;
        // Mean belt loads over the steady part of a flat roll, from a second run's trace.
        let rep = run_roll(&mut sim, &st.roll, 0.2, dist, 30.0)?;
        let mech = rep.energy.mech_j;
        Ok::<_, cricket_env::Error>((rep, mech))
    })();
    match r {
        Ok((rep, mech)) => Roll {
            success: rep.success,
            per_m: rep.energy_per_m,
            mech_per_m: mech / rep.path_m,
            loads: [f64::NAN; 4],
            failure: rep.failure,
        },
        Err(e) => Roll {
            success: false,
            per_m: f64::NAN,
            mech_per_m: f64::NAN,
            loads: [f64::NAN; 4],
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
            for i in 0..4 {
                sum[i] += s.track_load_n[i];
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
    let mut md = String::new();
    let mut csv = String::from("measure,without,with\n");
    let mut row = |md: &mut String, name: &str, a: String, b: String| {
        let _ = writeln!(md, "| {name} | {a} | {b} |");
        let _ = writeln!(csv, "{name},{a},{b}");
    };
    md.push_str("| measure | without the posture loop | with it |\n|---|---|---|\n");
    let (s0, slide0) = stand(false, None)?;
    let fa0 = FORE_AFT.with(|c| c.get());
    let (s1, slide1) = stand(true, None)?;
    let fa1 = FORE_AFT.with(|c| c.get());
    let fmt4 = |v: [f64; 4]| {
        v.iter()
            .map(|x| format!("{x:.3}"))
            .collect::<Vec<_>>()
            .join(" / ")
    };
    row(
        &mut md,
        "standing: tangential/normal force, fl / fr / rl / rr",
        fmt4(s0),
        fmt4(s1),
    );
    row(
        &mut md,
        "standing: fore-aft/normal force (the part the joints and belts set)",
        fmt4(fa0),
        fmt4(fa1),
    );
    row(
        &mut md,
        "standing: largest track slide in 2.5 s (mm)",
        format!("{:.2}", slide0 * 1e3),
        format!("{:.2}", slide1 * 1e3),
    );
    let (l0, l1) = (flat_loads(false)?, flat_loads(true)?);
    row(
        &mut md,
        "rolling 0.2 m/s, flat: mean belt load fl / fr / rl / rr (N)",
        fmt4(l0).replace(".000", ""),
        fmt4(l1),
    );
    for rise in [0.0, 0.5, 1.0] {
        let (a, b) = (roll(false, None, rise, 1.9), roll(true, None, rise, 1.9));
        let f = |r: &Roll| {
            if r.success {
                format!("{:.1} J/m ({:.1} mechanical)", r.per_m, r.mech_per_m)
            } else {
                format!("fails: {}", r.failure.clone().unwrap_or_default())
            }
        };
        let name = if rise == 0.0 {
            "rolling 0.2 m/s, flat: energy per metre".to_string()
        } else {
            format!("rolling 0.2 m/s over a {rise} h_t step: energy per metre")
        };
        row(&mut md, &name, f(&a), f(&b));
        let _ = (a.loads, b.loads);
    }
    if !quick {
        for (name, test) in [
            ("lowest friction: stands (no slide over 5 mm)", 0),
            ("lowest friction: rolls 1 m on flat ground", 1),
            ("lowest friction: rolls onto a 1 h_t step", 2),
        ] {
            let run = |posture: bool| {
                lowest(|mu| match test {
                    0 => stand(posture, Some(mu)).is_ok_and(|(_, sl)| sl < 0.005),
                    1 => roll(posture, Some(mu), 0.0, 1.0).success,
                    _ => {
                        let r = roll(posture, Some(mu), 1.0, 1.9);
                        r.success
                    }
                })
                .map_or("none of 0.1-0.9".to_string(), |m| format!("{m:.2}"))
            };
            row(&mut md, name, run(false), run(true));
        }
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
