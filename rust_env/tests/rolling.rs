//! The rolling controller: flat-ground speed and energy, mounting a 1 h_t step with the legs
//! as flippers, stalling against a 3 h_t step.
mod common;
use common::*;
use cricket_env::locomotion::rolling::{roll_energy_per_m, run_roll, RollParams, RollReport};
use cricket_env::physics::terrain::StairsSpec;
use cricket_env::{Error, JointModel, Simulation, TerrainKind};

fn params() -> RollParams {
    RollParams::from_file(format!("{CONFIG_DIR}/gait/roll.yaml")).expect("roll.yaml")
}

fn step_sim(rise_ht: f64) -> Simulation {
    sim_with(
        JointModel::Impulse,
        TerrainKind::Stairs(StairsSpec {
            rise_ht,
            ..StairsSpec::default()
        }),
    )
}

/// Body x advance and energy over the trace points with time in [t0, t1].
fn window(r: &RollReport, t0: f64, t1: f64) -> (f64, f64, f64) {
    let pts: Vec<_> = r
        .trace
        .iter()
        .filter(|p| p.time_s >= t0 - 1e-9 && p.time_s <= t1 + 1e-9)
        .collect();
    let (first, last) = (pts[0], pts[pts.len() - 1]);
    let energy: f64 = pts[1..].iter().map(|p| p.step_j).sum();
    (last.x_m - first.x_m, last.time_s - first.time_s, energy)
}

#[test]
fn flat_ground_rolls_at_the_commanded_speed() {
    let mut sim = default_sim();
    let v = 0.2;
    let r = run_roll(&mut sim, &params(), v, 1.2, 15.0).expect("roll");
    assert!(r.success && !r.stalled, "{:?}", r.failure);
    assert_eq!(r.body_contact_steps, 0);
    assert!(r.trace.iter().all(|p| p.flippers == [false, false]));
    // Speed after the first second (belt and body acceleration).
    let (dx, dt, e) = window(&r, 1.0, r.time_s);
    let u = dx / dt;
    assert!(
        (0.95 * v..=1.02 * v).contains(&u),
        "body {u} m/s at {v} m/s"
    );
    let j_per_m = e / dx;
    assert!(
        j_per_m.is_finite() && j_per_m > 1.0,
        "rolling cost {j_per_m} J/m"
    );
    assert!(r.energy_per_m.is_finite() && r.energy_per_m > 1.0);
    assert!((r.distance_m - r.path_m).abs() < 0.01, "went straight");

    // The helper for the mode switch: E/m over a few seconds of rolling.
    let mut sim = default_sim();
    let s = roll_energy_per_m(&mut sim, &params(), v, 3.0).expect("roll");
    assert!(!s.stalled);
    assert!((s.time_s - 3.0).abs() < 0.021, "{s:?}");
    assert!(s.path_m > 0.5 && s.energy_j > 0.0, "{s:?}");
    assert!(
        (s.energy_per_m - s.energy_j / s.path_m).abs() < 1e-9,
        "{s:?}"
    );
}

#[test]
fn flippers_mount_a_one_ht_step() {
    let mut sim = step_sim(1.0);
    let r = run_roll(&mut sim, &params(), 0.2, 1.9, 20.0).expect("roll");
    eprintln!(
        "1 h_t: {:.2} s, {:.1} J, {:.1} J/m",
        r.time_s, r.energy_j, r.energy_per_m
    );
    assert!(r.success, "{:?}", r.failure);
    // All four tracks rest on the tread, touching it, and the body never touched anything.
    assert!(r.mounted, "not all tracks on the tread");
    assert_eq!(r.body_contact_steps, 0, "the body touched the terrain");
    assert!(
        (r.max_rise_m - 0.1).abs() < 0.005,
        "sensed {}",
        r.max_rise_m
    );
    assert!(!r.met_unmountable);
    // Both pairs reconfigured on the way, and were back in the rolling posture at the end.
    assert!(r.trace.iter().any(|p| p.flippers[0]));
    assert!(r.trace.iter().any(|p| p.flippers[1]));
    assert_eq!(r.trace.last().expect("trace").flippers, [false, false]);
    let s = sim.state();
    assert!(s.track_contact.iter().all(|&c| c));
    assert!(s.contact_points.iter().all(|p| (p[2] - 0.1).abs() < 0.02));
    // Mounting costs more per metre than the flat roll.
    let mut flat = default_sim();
    let f = run_roll(&mut flat, &params(), 0.2, 1.9, 20.0).expect("roll");
    assert!(
        r.energy_per_m > f.energy_per_m,
        "{} vs {}",
        r.energy_per_m,
        f.energy_per_m
    );
}

#[test]
fn rolling_into_a_three_ht_step_stalls() {
    let p = params();
    let mut sim = step_sim(3.0);
    let r = run_roll(&mut sim, &p, 0.2, 1.9, 20.0).expect("roll");
    eprintln!(
        "3 h_t: stalled after {:.2} s at x {:.3} m, {:.1} J",
        r.time_s, r.distance_m, r.energy_j
    );
    assert!(!r.success && r.stalled && !r.mounted, "{r:?}");
    assert!(
        (r.max_rise_m - 0.3).abs() < 0.005,
        "sensed {}",
        r.max_rise_m
    );
    assert!(r.met_unmountable);
    // The rear tracks never left the floor: in this simulation the belts may drag the front
    // pair up the riser, but the rear pair stays below it, pushing.
    let s = sim.state();
    for (pt, &leg) in s.contact_points.iter().zip(&s.contact_legs) {
        if leg >= 2 {
            assert!(pt[2] < 0.02, "rear track {leg} touches at z {}", pt[2]);
        }
    }
    assert!(s.track_contact[2] && s.track_contact[3]);
    // Over the stall window the body stays put while the meter keeps counting: the belts
    // slip against the riser and the joints hold the load.
    let (dx, dt, e) = window(&r, r.time_s - p.stall_window_s, r.time_s);
    assert!(dx.abs() < p.stall_min_progress_m, "moved {dx} m");
    let power = e / dt;
    assert!(power > 20.0, "stalled power {power} W");
    // Stalling costs more per second than rolling on the flat at the same speed.
    let mut flat = default_sim();
    let f = run_roll(&mut flat, &p, 0.2, 1.0, 20.0).expect("roll");
    let (_, fdt, fe) = window(&f, 1.0, f.time_s);
    assert!(power > fe / fdt, "stall {power} W vs flat {} W", fe / fdt);
}

#[test]
fn roll_params_are_validated() {
    let text = std::fs::read_to_string(format!("{CONFIG_DIR}/gait/roll.yaml")).expect("read");
    RollParams::from_yaml(&text, "roll.yaml").expect("valid");
    let unknown = format!("{text}\nbogus_key: 1\n");
    match RollParams::from_yaml(&unknown, "roll.yaml") {
        Err(Error::Config { message, .. }) => assert!(message.contains("bogus_key"), "{message}"),
        other => panic!("expected a config error, got {other:?}"),
    }
    let bad = text.replace("max_flipper_pitch_rad: 0.8", "max_flipper_pitch_rad: -0.1");
    assert_ne!(bad, text);
    match RollParams::from_yaml(&bad, "roll.yaml") {
        Err(Error::Config { field, .. }) => assert_eq!(field, "max_flipper_pitch_rad"),
        other => panic!("expected a config error, got {other:?}"),
    }
    let bad = text.replace("trigger_distance_m: 0.20", "trigger_distance_m: 0.9");
    assert_ne!(bad, text);
    match RollParams::from_yaml(&bad, "roll.yaml") {
        Err(Error::Config { field, .. }) => assert_eq!(field, "trigger_distance_m"),
        other => panic!("expected a config error, got {other:?}"),
    }
}
