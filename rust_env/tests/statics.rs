//! Statics of a stance (`robot::statics`): equilibrium of coplanar and non-coplanar
//! contacts, the reasons given when there is none, and the least-heat force distribution.

use std::time::Instant;

use cricket_env::robot::kinematics::LegKinematics;
use cricket_env::robot::stability::stability_margin;
use cricket_env::robot::statics::{
    contact_map, equilibrium, heat_weight, least_heat, optimal_forces, Contact, ForceProblem,
    Forces, LegTorqueModel, NoEquilibrium, Objective, Pyramid,
};
use cricket_env::RobotConfig;
use nalgebra::{Matrix4x3, Vector3, Vector4};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

const MASS: f64 = 22.569;
const HALF: f64 = 0.25;
const UP: Vector3<f64> = Vector3::new(0.0, 0.0, 1.0);

fn weight() -> f64 {
    MASS * 9.81
}

/// One contact per leg on the corners of a 0.5 m square on the floor (fl, fr, rl, rr).
fn square(friction: f64) -> Vec<Contact> {
    [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)]
        .iter()
        .enumerate()
        .map(|(leg, &(sx, sy))| {
            Contact::new(Vector3::new(sx * HALF, sy * HALF, 0.0), UP, friction, leg)
        })
        .collect()
}

fn square_problem(com_x: f64, com_y: f64) -> ForceProblem {
    ForceProblem::new(square(0.6), MASS, Vector3::new(com_x, com_y, 0.3))
}

/// Σ f + m g and Σ (p − c) × f.
fn residuals(p: &ForceProblem, f: &Forces) -> (f64, f64) {
    let mut force = p.gravity * p.mass_kg;
    let mut moment = Vector3::zeros();
    for (c, fi) in p.contacts.iter().zip(&f.per_contact) {
        force += fi;
        moment += (c.point - p.com).cross(fi);
    }
    (force.norm(), moment.norm())
}

fn assert_balanced(p: &ForceProblem, f: &Forces) {
    let (force, moment) = residuals(p, f);
    assert!(force < 1e-5 * weight(), "force residual {force} N");
    assert!(moment < 1e-5 * weight(), "moment residual {moment} N m");
    for (i, c) in p.contacts.iter().enumerate() {
        assert!(
            f.normal_n[i] >= p.min_normal_n - 1e-5 * weight(),
            "contact {i}: normal {} N below {}",
            f.normal_n[i],
            p.min_normal_n
        );
        // Inside the inscribed pyramid, so inside the cone.
        assert!(
            f.tangential_ratio[i] <= c.friction + 1e-6,
            "contact {i}: ratio {} beyond the cone's {}",
            f.tangential_ratio[i],
            c.friction
        );
    }
}

#[test]
fn square_stance_balances_with_equal_vertical_forces() {
    let p = square_problem(0.0, 0.0);
    let f = equilibrium(&p).expect("COM at the centre balances");
    assert_balanced(&p, &f);
    let total: Vector3<f64> = f.per_contact.iter().sum();
    assert!(
        (total - UP * weight()).norm() < 1e-6 * weight(),
        "{total:?}"
    );
    assert!((f.support_margin_m.expect("horizontal contacts") - HALF).abs() < 1e-12);

    let s = least_heat(&p).expect("balances");
    assert_eq!(
        s.minimised,
        Objective::LeastForce,
        "no torque maps: least force"
    );
    assert_eq!(s.heat_w, None);
    assert!(s.joint_torques.iter().all(Option::is_none));
    assert_balanced(&p, &s.forces);
    for i in 0..4 {
        assert!(
            (s.forces.normal_n[i] - weight() / 4.0).abs() < 1e-6 * weight(),
            "contact {i}: {} N, expected {} N",
            s.forces.normal_n[i],
            weight() / 4.0
        );
        assert!(s.forces.tangential_ratio[i] < 1e-7, "{:?}", s.forces);
    }
}

#[test]
fn least_force_shares_an_offset_load_by_the_lever_rule() {
    // COM 0.1 m ahead of the centre: the front pair carries (0.25 + 0.1) / 0.5 of the weight.
    let p = square_problem(0.1, 0.0);
    let s = optimal_forces(&p, Objective::LeastForce).expect("balances");
    let front = s.forces.normal_n[0] + s.forces.normal_n[1];
    assert!(
        (front - 0.7 * weight()).abs() < 1e-6 * weight(),
        "front {front} N"
    );
    assert!(
        (s.forces.normal_n[0] - s.forces.normal_n[1]).abs() < 1e-6 * weight(),
        "{:?}",
        s.forces.normal_n
    );
    assert!(s.forces.tangential_ratio.iter().all(|&r| r < 1e-7));
}

#[test]
fn com_outside_the_square_names_the_support_polygon() {
    let p = square_problem(HALF + 0.01, 0.05);
    for result in [equilibrium(&p).map(|_| ()), least_heat(&p).map(|_| ())] {
        let e = result.expect_err("COM 1 cm beyond the front edge");
        match &e {
            NoEquilibrium::ComOutsideSupport {
                com_xy,
                margin_m,
                vertices,
            } => {
                assert!((margin_m + 0.01).abs() < 1e-12, "margin {margin_m}");
                assert_eq!(*com_xy, [HALF + 0.01, 0.05]);
                assert_eq!(vertices.len(), 4);
            }
            other => panic!("wrong reason: {other:?}"),
        }
        let msg = e.to_string();
        assert!(
            msg.contains(
                "COM projection (0.2600, 0.0500) m lies 0.0100 m outside the support polygon"
            ),
            "{msg}"
        );
        assert!(msg.contains("(0.2500, 0.2500)"), "{msg}");
    }
}

#[test]
fn com_just_inside_balances_and_just_outside_does_not() {
    let inside = square_problem(HALF - 0.001, -HALF + 0.001);
    let f = equilibrium(&inside).expect("1 mm inside the corner");
    assert_balanced(&inside, &f);
    assert!((f.support_margin_m.unwrap() - 0.001).abs() < 1e-12);
    assert!(least_heat(&inside).is_ok());
    let outside = square_problem(HALF + 0.001, 0.0);
    assert!(matches!(
        equilibrium(&outside),
        Err(NoEquilibrium::ComOutsideSupport { .. })
    ));
}

#[test]
fn minimum_normal_force_moves_the_boundary_inward() {
    // The rear pair carries W d / L with the COM d from the front edge: each rear contact
    // gets at least f_min only for d >= 2 f_min L / W.
    let f_min = 5.0;
    let d_star = 2.0 * f_min * (2.0 * HALF) / weight();
    let with = |d: f64| {
        let mut p = square_problem(HALF - d, 0.0);
        p.min_normal_n = f_min;
        p
    };
    let ok = with(d_star + 0.001);
    let f = equilibrium(&ok).expect("1 mm more than needed");
    assert_balanced(&ok, &f);
    let s = least_heat(&ok).expect("balances");
    assert!(s.forces.normal_n.iter().all(|&n| n >= f_min - 1e-4));

    let e = equilibrium(&with(d_star - 0.001)).expect_err("1 mm short");
    match e {
        NoEquilibrium::MinNormalForce {
            min_normal_n,
            contacts,
            margin_m,
        } => {
            assert_eq!((min_normal_n, contacts), (f_min, 4));
            assert!((margin_m.unwrap() - (d_star - 0.001)).abs() < 1e-12);
        }
        other => panic!("wrong reason: {other:?}"),
    }
    let msg = e.to_string();
    assert!(
        msg.contains("at least 5 N of normal force at each of the 4 contacts"),
        "{msg}"
    );
    // Without the minimum the same COM balances.
    let mut p = with(d_star - 0.001);
    p.min_normal_n = 0.0;
    assert!(equilibrium(&p).is_ok());
}

#[test]
fn horizontal_contacts_balance_exactly_when_the_com_is_in_the_support_polygon() {
    // The generalised test agrees with the paper's on random coplanar stances.
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let (mut inside, mut outside) = (0, 0);
    for case in 0..300 {
        let n = rng.random_range(1..=6);
        let contacts: Vec<Contact> = (0..n)
            .map(|k| {
                let p = Vector3::new(
                    rng.random_range(-0.4..0.4),
                    rng.random_range(-0.3..0.3),
                    0.0,
                );
                Contact::new(p, UP, rng.random_range(0.0..1.0), k % 4)
            })
            .collect();
        let com = Vector3::new(
            rng.random_range(-0.4..0.4),
            rng.random_range(-0.3..0.3),
            0.35,
        );
        let xy: Vec<[f64; 2]> = contacts.iter().map(|c| [c.point.x, c.point.y]).collect();
        let margin = stability_margin([com.x, com.y], &xy);
        if margin.abs() < 1e-4 {
            continue;
        }
        let p = ForceProblem::new(contacts, MASS, com);
        match equilibrium(&p) {
            Ok(f) => {
                assert!(margin > 0.0, "case {case}: balanced with margin {margin}");
                assert_balanced(&p, &f);
                inside += 1;
            }
            Err(NoEquilibrium::ComOutsideSupport { margin_m, .. }) => {
                assert!(margin < 0.0, "case {case}: refused with margin {margin}");
                assert_eq!(margin_m, margin);
                outside += 1;
            }
            Err(e) => panic!("case {case}: {e}"),
        }
    }
    assert!(
        inside > 20 && outside > 20,
        "{inside} inside, {outside} outside"
    );
}

/// Two tracks on a tread (x = 0, y = ±0.2) and one pressed against a frictionless riser at
/// x = 0.3, 0.2 m up, with the COM 5 cm beyond the tread contacts' line: the riser must push
/// back R = W · 0.05 / 0.2, and only tread friction can balance R.
fn riser_problem(tread_friction: f64) -> ForceProblem {
    let contacts = vec![
        Contact::new(Vector3::new(0.0, 0.2, 0.0), UP, tread_friction, 2),
        Contact::new(Vector3::new(0.0, -0.2, 0.0), UP, tread_friction, 3),
        Contact::new(Vector3::new(0.3, 0.0, 0.2), -Vector3::x(), 0.0, 0),
    ];
    ForceProblem::new(contacts, MASS, Vector3::new(0.05, 0.0, 0.3))
}

#[test]
fn riser_contact_balances_only_with_tread_friction() {
    let p = riser_problem(0.5);
    let f = equilibrium(&p).expect("tread friction 0.5 holds a ratio of 0.25");
    assert_balanced(&p, &f);
    assert_eq!(f.support_margin_m, None, "a riser normal is horizontal");
    let s = least_heat(&p).expect("balances");
    assert_balanced(&p, &s.forces);
    let r = 0.25 * weight();
    assert!(
        (s.forces.normal_n[2] - r).abs() < 1e-5 * weight(),
        "riser {:?}",
        s.forces
    );
    assert!(s.forces.per_contact[2].yz().norm() < 1e-6 * weight());
    let tread_x = s.forces.per_contact[0].x + s.forces.per_contact[1].x;
    assert!(
        (tread_x - r).abs() < 1e-5 * weight(),
        "tread friction {tread_x} N"
    );
    for i in 0..2 {
        assert!(
            (s.forces.tangential_ratio[i] - 0.25).abs() < 1e-5,
            "{:?}",
            s.forces
        );
    }

    // Friction 0.2 admits 0.185 < 0.25: the tread contacts are short of friction.
    let e = equilibrium(&riser_problem(0.2)).expect_err("too little tread friction");
    match &e {
        NoEquilibrium::FrictionInsufficient {
            contact,
            tangential_n,
            normal_n,
            friction,
            usable,
            sides,
            ..
        } => {
            assert!(*contact < 2, "a tread contact, got {contact}");
            assert!((tangential_n / normal_n - 0.25).abs() < 1e-3, "{e:?}");
            assert!((normal_n - weight() / 2.0).abs() < 1e-3 * weight(), "{e:?}");
            assert_eq!((*friction, *sides), (0.2, 8));
            assert!((usable - 0.2 * (std::f64::consts::PI / 8.0).cos()).abs() < 1e-12);
        }
        other => panic!("wrong reason: {other:?}"),
    }
    let msg = e.to_string();
    assert!(msg.contains("friction insufficient"), "{msg}");
    assert!(msg.contains("(ratio 0.250) at contact"), "{msg}");
    assert!(
        msg.contains("friction 0.200 admits a ratio of 0.185"),
        "{msg}"
    );
    // Frictionless tread: the same reason.
    let e = least_heat(&riser_problem(0.0)).expect_err("no tread friction");
    assert!(
        matches!(e, NoEquilibrium::FrictionInsufficient { .. }),
        "{e:?}"
    );
}

#[test]
fn pyramid_is_inscribed_in_the_cone() {
    // The riser stance needs a ratio of 0.25 along x, a face direction of both pyramids:
    // μ = 0.28 admits 0.28 cos(π/8) = 0.259 with 8 faces but 0.28 cos(π/4) = 0.198 with 4.
    let mut p = riser_problem(0.28);
    assert!(equilibrium(&p).is_ok());
    p.pyramid = Pyramid::Four;
    let e = equilibrium(&p).expect_err("4 faces admit less");
    assert!(e.to_string().contains("4-sided pyramid"), "{e}");
    // μ = 0.26 is enough for the cone (0.26 > 0.25) but not for its inner pyramid.
    let p = riser_problem(0.26);
    assert!(matches!(
        equilibrium(&p),
        Err(NoEquilibrium::FrictionInsufficient { .. })
    ));
}

#[test]
fn frictionless_walls_cannot_hold_the_weight_but_rough_ones_can() {
    // Four tracks pressed against two facing walls, no floor (chimney climbing).
    let walls = |mu: f64| {
        let contacts = vec![
            Contact::new(Vector3::new(-0.3, 0.1, 0.3), Vector3::x(), mu, 0),
            Contact::new(Vector3::new(-0.3, -0.1, 0.3), Vector3::x(), mu, 1),
            Contact::new(Vector3::new(0.3, 0.1, 0.3), -Vector3::x(), mu, 2),
            Contact::new(Vector3::new(0.3, -0.1, 0.3), -Vector3::x(), mu, 3),
        ];
        ForceProblem::new(contacts, MASS, Vector3::new(0.0, 0.0, 0.3))
    };
    let e = equilibrium(&walls(0.0)).expect_err("nothing holds the weight");
    match &e {
        NoEquilibrium::FrictionInsufficient {
            tangential_n,
            friction,
            ..
        } => {
            // The weight shared by the four walls' friction.
            assert!(
                (tangential_n - weight() / 4.0).abs() < 1e-3 * weight(),
                "{e:?}"
            );
            assert_eq!(*friction, 0.0);
        }
        other => panic!("wrong reason: {other:?}"),
    }
    assert!(e.to_string().contains("friction insufficient"), "{e}");
    let p = walls(0.5);
    let f = equilibrium(&p).expect("friction 0.5 on both walls");
    assert_balanced(&p, &f);
    let s = least_heat(&p).expect("balances");
    assert_balanced(&p, &s.forces);
}

/// A 0.5 m × 0.4 m stance on a 20° slope rising along +x, the COM 0.3 m above the slope
/// and `along` m up it from the stance's centre. The vertical through the COM meets the
/// slope `0.3 tan 20° = 0.109` m further downhill.
fn slope_problem(friction: f64, along: f64) -> ForceProblem {
    let a = 20f64.to_radians();
    let n = Vector3::new(-a.sin(), 0.0, a.cos());
    let e1 = Vector3::new(a.cos(), 0.0, a.sin());
    let contacts = [(1.0, 1.0), (1.0, -1.0), (-1.0, 1.0), (-1.0, -1.0)]
        .iter()
        .enumerate()
        .map(|(leg, &(s1, s2))| {
            Contact::new(
                e1 * (0.25 * s1) + Vector3::y() * (0.2 * s2),
                n,
                friction,
                leg,
            )
        })
        .collect();
    ForceProblem::new(contacts, MASS, n * 0.3 + e1 * along)
}

#[test]
fn slope_needs_friction_and_the_com_above_the_contacts() {
    let tan = 20f64.to_radians().tan();
    let p = slope_problem(0.5, 0.0);
    let f = equilibrium(&p).expect("friction 0.5 x 0.924 > tan 20°");
    assert_balanced(&p, &f);
    assert_eq!(f.support_margin_m, None, "tilted normals");
    let s = optimal_forces(&p, Objective::LeastTangential).expect("balances");
    assert_balanced(&p, &s.forces);
    let (t, n): (f64, f64) = s
        .forces
        .per_contact
        .iter()
        .zip(&s.forces.normal_n)
        .fold((0.0, 0.0), |(t, n), (f, &fn_)| {
            (t + (f - p.contacts[0].normal * fn_).norm(), n + fn_)
        });
    assert!((t / n - tan).abs() < 1e-4, "overall ratio {}", t / n);

    // Friction 0.35 admits 0.323 < tan 20° = 0.364.
    let e = equilibrium(&slope_problem(0.35, 0.0)).expect_err("too steep");
    match &e {
        NoEquilibrium::FrictionInsufficient {
            tangential_n,
            normal_n,
            ..
        } => assert!(tangential_n / normal_n >= tan - 1e-6, "{e:?}"),
        other => panic!("wrong reason: {other:?}"),
    }
    // The vertical through the COM 0.2 m downhill meets the slope 0.309 m from the centre,
    // outside the stance: no friction helps.
    let e = equilibrium(&slope_problem(0.5, -0.2)).expect_err("tips over downhill");
    match &e {
        NoEquilibrium::NoPushingForces {
            residual_moment_nm, ..
        } => assert!(*residual_moment_nm > 1.0, "{e:?}"),
        other => panic!("wrong reason: {other:?}"),
    }
    assert!(
        e.to_string().contains("even with unlimited friction"),
        "{e}"
    );
    // 0.1 m downhill it meets the slope 0.209 m from the centre, inside.
    assert!(equilibrium(&slope_problem(0.5, -0.1)).is_ok());
}

#[test]
fn least_tangential_removes_the_friction_that_least_force_uses() {
    // Two tracks each side of a V-shaped groove with 30° flanks: vertical forces are the
    // least force, but forces along the normals balance too, with no friction at all.
    let (s30, c30) = (0.5, 3f64.sqrt() / 2.0);
    let contacts = vec![
        Contact::new(
            Vector3::new(-0.2, 0.15, 0.0),
            Vector3::new(s30, 0.0, c30),
            0.8,
            0,
        ),
        Contact::new(
            Vector3::new(-0.2, -0.15, 0.0),
            Vector3::new(s30, 0.0, c30),
            0.8,
            1,
        ),
        Contact::new(
            Vector3::new(0.2, 0.15, 0.0),
            Vector3::new(-s30, 0.0, c30),
            0.8,
            2,
        ),
        Contact::new(
            Vector3::new(0.2, -0.15, 0.0),
            Vector3::new(-s30, 0.0, c30),
            0.8,
            3,
        ),
    ];
    let p = ForceProblem::new(contacts, MASS, Vector3::new(0.0, 0.0, 0.3));
    let force = optimal_forces(&p, Objective::LeastForce).expect("balances");
    let tangential = optimal_forces(&p, Objective::LeastTangential).expect("balances");
    assert_balanced(&p, &force.forces);
    assert_balanced(&p, &tangential.forces);
    for i in 0..4 {
        assert!(
            (force.forces.tangential_ratio[i] - s30 / c30).abs() < 1e-5,
            "least force: {:?}",
            force.forces
        );
        assert!(
            tangential.forces.tangential_ratio[i] < 1e-4,
            "least tangential: {:?}",
            tangential.forces
        );
        assert!(force.forces.per_contact[i].x.abs() < 1e-6 * weight());
    }
}

/// A torque map loading joint 1 with `lever` × the vertical force.
fn vertical_map(lever: f64) -> Matrix4x3<f64> {
    let mut m = Matrix4x3::zeros();
    m[(0, 2)] = lever;
    m
}

#[test]
fn least_heat_loads_the_joints_with_the_smaller_heat_weight() {
    // The square's one free load split is along the diagonals (fl, rr) against (fr, rl).
    // Joints of fl and rr cost w, those of fr and rl 4w: the least heat loads each contact
    // in inverse proportion to its weight, 0.4 W against 0.1 W (0.25 W each by least force).
    let w = 0.0825;
    let mut p = square_problem(0.0, 0.0);
    for leg in 0..4 {
        let wl = if leg == 0 || leg == 3 { w } else { 4.0 * w };
        p.legs[leg] = Some(LegTorqueModel {
            contact_maps: vec![vertical_map(0.3)],
            gravity_torque: Vector4::zeros(),
            heat_weight: Vector4::repeat(wl),
        });
    }
    let s = least_heat(&p).expect("balances");
    assert_eq!(s.minimised, Objective::LeastHeat);
    assert_balanced(&p, &s.forces);
    let expected = [0.4, 0.1, 0.1, 0.4].map(|k| k * weight());
    for (i, (&got, want)) in s.forces.normal_n.iter().zip(expected).enumerate() {
        assert!(
            (got - want).abs() < 1e-3 * weight(),
            "contact {i}: {got} N, expected {want} N"
        );
    }
    let tau0 = s.joint_torques[0].expect("fl has a model");
    assert!((tau0[0] - 0.3 * s.forces.normal_n[0]).abs() < 1e-9);
    let heat = s.heat_w.expect("models given");
    let by_hand: f64 = (0..4)
        .map(|l| {
            let t = s.joint_torques[l].unwrap();
            p.legs[l]
                .as_ref()
                .unwrap()
                .heat_weight
                .component_mul(&t)
                .dot(&t)
        })
        .sum();
    assert!((heat - by_hand).abs() < 1e-9 * heat);
    // Least force splits evenly and costs (10/16) / 0.4 times as much.
    let even = optimal_forces(&p, Objective::LeastForce).expect("balances");
    let even_heat = even.heat_w.unwrap();
    assert!(
        (even_heat / heat - 0.625 / 0.4).abs() < 1e-3,
        "{even_heat} W vs {heat} W"
    );
    // Equal weights: the split goes back to even.
    for leg in 0..4 {
        p.legs[leg].as_mut().unwrap().heat_weight = Vector4::repeat(w);
    }
    let s = least_heat(&p).expect("balances");
    for i in 0..4 {
        assert!((s.forces.normal_n[i] - 0.25 * weight()).abs() < 1e-4 * weight());
    }
}

#[test]
fn least_heat_counts_the_gravity_torques() {
    // fl's joint 1 already holds 10 N·m against its own links (sign opposite to the
    // contact's): loading fl relieves it, so fl (and with it rr) take more than a quarter,
    // and moving along the free split either way costs more heat.
    let mut p = square_problem(0.0, 0.0);
    for leg in 0..4 {
        p.legs[leg] = Some(LegTorqueModel {
            contact_maps: vec![vertical_map(0.3)],
            gravity_torque: if leg == 0 {
                Vector4::new(-10.0, 0.0, 0.0, 0.0)
            } else {
                Vector4::zeros()
            },
            heat_weight: Vector4::repeat(0.0825),
        });
    }
    let s = least_heat(&p).expect("balances");
    assert!(
        s.forces.normal_n[0] > 0.26 * weight(),
        "{:?}",
        s.forces.normal_n
    );
    let heat_of = |n: [f64; 4]| -> f64 {
        (0..4)
            .map(|l| {
                let m = p.legs[l].as_ref().unwrap();
                let t = m.contact_maps[0] * (UP * n[l]) + m.gravity_torque;
                m.heat_weight.component_mul(&t).dot(&t)
            })
            .sum()
    };
    let n = &s.forces.normal_n;
    let best = heat_of([n[0], n[1], n[2], n[3]]);
    assert!((best - s.heat_w.unwrap()).abs() < 1e-6 * best);
    for h in [-1.0, 1.0] {
        let moved = heat_of([n[0] + h, n[1] - h, n[2] - h, n[3] + h]);
        assert!(moved > best, "moving {h} N: {moved} W <= {best} W");
    }
}

/// The Cricket standing in its initial posture on flat ground, each track resting on its
/// two end points (8 contacts), with each leg's torque map from its D-H Jacobian and the
/// heat weights of its joint motors.
fn cricket_stance() -> ForceProblem {
    let robot = RobotConfig::from_file(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../configs/robot/cricket.yaml"
    ))
    .expect("robot config");
    let q_fl = robot.initial_posture_fl;
    let mut contacts = Vec::new();
    let mut legs: [Option<LegTorqueModel>; 4] = Default::default();
    for (leg, slot) in legs.iter_mut().enumerate() {
        let k = LegKinematics::cricket(leg);
        let q = k.mirrored(&q_fl);
        let f = k.frames(&q);
        let tip = f[4].translation.vector;
        let rear = tip - (f[4].rotation * Vector3::x()) * k.dh[3].a;
        let name = &robot.legs[leg];
        let weights = Vector4::from_fn(|j, _| {
            let joint = &robot.joints[&format!("{name}_joint{}", j + 1)];
            heat_weight(&robot.motor_models[&joint.motor])
        });
        let mut maps = Vec::new();
        for point in [rear, tip] {
            contacts.push(Contact::new(point, UP, 0.8, leg));
            maps.push(contact_map(&k.point_jacobian(&q, &point)));
        }
        *slot = Some(LegTorqueModel {
            contact_maps: maps,
            gravity_torque: Vector4::zeros(),
            heat_weight: weights,
        });
    }
    let z = contacts[0].point.z;
    assert!(
        contacts.iter().all(|c| (c.point.z - z).abs() < 1e-9),
        "tracks flat"
    );
    let mut p = ForceProblem::new(contacts, MASS, Vector3::new(0.02, 0.01, z + 0.25));
    p.legs = legs;
    p.min_normal_n = 1.0;
    p
}

#[test]
fn cricket_stance_least_heat_beats_least_force() {
    let p = cricket_stance();
    let heat = least_heat(&p).expect("balances");
    let force = optimal_forces(&p, Objective::LeastForce).expect("balances");
    assert_balanced(&p, &heat.forces);
    assert_balanced(&p, &force.forces);
    let (h, hf) = (heat.heat_w.unwrap(), force.heat_w.unwrap());
    assert!(h > 0.0 && h < hf, "least heat {h} W, least force {hf} W");
    // The torques are the maps applied to the forces.
    for leg in 0..4 {
        let m = p.legs[leg].as_ref().unwrap();
        let tau = m.contact_maps[0] * heat.forces.per_contact[2 * leg]
            + m.contact_maps[1] * heat.forces.per_contact[2 * leg + 1];
        assert!((tau - heat.joint_torques[leg].unwrap()).norm() < 1e-9);
    }
    println!("8-contact stance: least heat {h:.3} W, least force {hf:.3} W");
}

#[test]
fn same_input_gives_bit_identical_output() {
    let bits = |f: &Forces| -> Vec<u64> {
        f.per_contact
            .iter()
            .flat_map(|v| v.iter().map(|c| c.to_bits()).collect::<Vec<_>>())
            .collect()
    };
    for p in [
        cricket_stance(),
        riser_problem(0.5),
        square_problem(0.03, -0.02),
    ] {
        let (a, b) = (least_heat(&p).unwrap(), least_heat(&p).unwrap());
        assert_eq!(bits(&a.forces), bits(&b.forces));
        assert_eq!(a.heat_w.map(f64::to_bits), b.heat_w.map(f64::to_bits));
        assert_eq!(a, b);
        assert_eq!(
            bits(&equilibrium(&p).unwrap()),
            bits(&equilibrium(&p).unwrap())
        );
    }
    let e = riser_problem(0.1);
    assert_eq!(equilibrium(&e).unwrap_err(), equilibrium(&e).unwrap_err());
}

#[test]
fn malformed_inputs_are_named() {
    let name_of = |p: &ForceProblem| match least_heat(p) {
        Err(NoEquilibrium::InvalidInput { name, .. }) => name,
        other => panic!("expected InvalidInput, got {other:?}"),
    };
    let mut p = square_problem(0.0, 0.0);
    p.contacts[2].normal = Vector3::new(0.0, 0.0, 2.0);
    assert_eq!(name_of(&p), "contacts[2].normal");
    let mut p = square_problem(0.0, 0.0);
    p.contacts[1].leg = 4;
    assert_eq!(name_of(&p), "contacts[1].leg");
    let mut p = square_problem(0.0, 0.0);
    p.contacts[0].friction = f64::NAN;
    assert_eq!(name_of(&p), "contacts[0].friction");
    let mut p = square_problem(0.0, 0.0);
    p.mass_kg = 0.0;
    assert_eq!(name_of(&p), "mass_kg");
    let mut p = square_problem(0.0, 0.0);
    p.min_normal_n = -1.0;
    assert_eq!(name_of(&p), "min_normal_n");
    // Two maps for a leg with one contact.
    let mut p = square_problem(0.0, 0.0);
    p.legs[1] = Some(LegTorqueModel {
        contact_maps: vec![vertical_map(0.3); 2],
        gravity_torque: Vector4::zeros(),
        heat_weight: Vector4::repeat(0.08),
    });
    assert_eq!(name_of(&p), "legs[1].contact_maps");
    let msg = least_heat(&p).unwrap_err().to_string();
    assert!(
        msg.contains("leg fr has 1 contacts, so needs 1 maps"),
        "{msg}"
    );
    // A model for fr only: the other loaded legs lack one.
    p.legs[1].as_mut().unwrap().contact_maps.pop();
    assert_eq!(name_of(&p), "legs[0]");
    // ... which least force does not need.
    assert!(optimal_forces(&p, Objective::LeastForce).is_ok());
    let p = ForceProblem::new(Vec::new(), MASS, Vector3::zeros());
    assert_eq!(equilibrium(&p), Err(NoEquilibrium::NoContacts));
}

#[test]
fn point_jacobian_matches_finite_differences() {
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    for leg in 0..4 {
        let k = LegKinematics::cricket(leg);
        for _ in 0..50 {
            let q: [f64; 4] = std::array::from_fn(|i| rng.random_range(k.lower[i]..k.upper[i]));
            // A point fixed to the track: the tip moved in frame 4's coordinates.
            let local = Vector3::new(
                rng.random_range(-0.25..0.0),
                0.0,
                rng.random_range(-0.05..0.05),
            );
            let point = |q: &[f64; 4]| k.frames(q)[4] * nalgebra::Point3::from(local);
            let j = k.point_jacobian(&q, &point(&q).coords);
            for i in 0..4 {
                let h = 1e-6;
                let (mut qp, mut qm) = (q, q);
                qp[i] += h;
                qm[i] -= h;
                let fd = (point(&qp) - point(&qm)) / (2.0 * h);
                assert!((fd - j.column(i)).norm() < 1e-7, "leg {leg} joint {i}");
            }
            assert_eq!(k.tip_jacobian(&q), k.point_jacobian(&q, &k.tip_body(&q)));
        }
    }
}

/// Solve time of the 8-contact stance (two end points per track). Not asserted: run with
/// `cargo test -p cricket_env --test statics -- --ignored --nocapture`.
#[test]
#[ignore]
fn bench_eight_contacts() {
    let p = cricket_stance();
    let mut lp = cricket_stance();
    lp.legs = Default::default();
    let n = 2000;
    for (name, run) in [
        (
            "equilibrium (LP)",
            Box::new(|| equilibrium(&p).map(|_| ())) as Box<dyn Fn() -> _>,
        ),
        (
            "least_heat (QP, torque maps)",
            Box::new(|| least_heat(&p).map(|_| ())),
        ),
        (
            "least_heat (QP, least force)",
            Box::new(|| least_heat(&lp).map(|_| ())),
        ),
        (
            "refused: friction insufficient",
            Box::new(|| {
                let e = equilibrium(&riser_problem(0.1));
                assert!(e.is_err());
                Ok(())
            }),
        ),
    ] {
        run().expect("balances");
        let t = Instant::now();
        for _ in 0..n {
            run().expect("balances");
        }
        let us = t.elapsed().as_secs_f64() / n as f64 * 1e6;
        println!("{name}: {us:.1} us per solve");
    }
}
