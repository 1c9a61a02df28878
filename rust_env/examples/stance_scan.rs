//! Is there any static stance from which a rear leg can lift onto a step of a given rise?
//! `cargo run --release --example stance_scan -- 3 4` (rises in h_t). Optional env:
//! `CRICKET_SCAN_BODIES` (body poses per case, default 40000), `CRICKET_SCAN_SEED` (0),
//! `CRICKET_SCAN_Y="lo hi"` (the tracks' distance from the centre line, m; 0.12-0.4),
//! `CRICKET_SCAN_PITCH` (largest body pitch, rad; 0.4) and `CRICKET_SCAN_FRONT_X="lo hi"`
//! (the front tips' distance past the riser, m; 0-0.9) and `CRICKET_SCAN_YAW` (largest |θ1|,
//! the yaw of a leg's plane, rad; the joint limit π/2) and `CRICKET_SCAN_FRONT_PITCH` (largest
//! |track pitch| of a front leg, rad; π/2). Each best stance is printed with its
//! legs' joint angles. Results: docs/results/README.md.
//!
//! The scripted gait (rust_env/src/climb.rs) climbs 3 h_t but not 4 h_t. This scan asks the
//! question without the gait's planner: over random body poses (position, and pitch, which
//! the gait never uses) and random track placements, with any track pitch the legs can
//! take, is there a stance in which all four legs reach their tracks, no link or track dips
//! into the terrain, the body's underside clears the terrain by `clearance`, the lifting leg
//! reaches straight up over the tread's edge and down onto the tread from the same pose, and
//! the centre of mass lies inside the contacts of the three tracks that stay down with at
//! least the gait's minimum margin (0.02 m)? Two lifts are asked about, as in Phase 3 of
//! Fig. 4:
//!
//! - the first rear lift (rear left): front tracks on the tread, both rear tracks below;
//! - the second (rear right): front tracks and the rear left on the tread, the rear right
//!   below.
//!
//! Each body pose gets 40 random placements per leg; the best combination is found by
//! coordinate ascent on the margin (each leg's mass moves the centre of mass), and the best
//! stances found are refined by random perturbation. A positive answer is a stance to aim
//! the gait at; a negative one is evidence, not proof, that the assumed robot cannot lift
//! that leg statically. It reads `configs/robot/cricket.urdf` for the link masses and uses
//! the gait's kinematics ([`LegKinematics`]), margin ([`stability_margin`]) and track size.
use std::f64::consts::PI;

use cricket_env::robot::kinematics::LegKinematics;
use cricket_env::robot::stability::stability_margin;
use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rapier3d_urdf::urdf_rs;

/// Track radius (h_t / 2) and length (a4), m: `configs/robot/cricket.yaml`, Table I.
const TRACK_R: f64 = 0.05;
/// How far a planted track is aimed into its surface (m; `press_m` of climb.yaml).
const PRESS: f64 = 0.005;
/// Half the body box (m; `configs/robot/cricket.urdf`).
const BODY_HALF: [f64; 3] = [0.185, 0.1425, 0.075];
/// Links' least height above the terrain: their capsule radius, 0.025 m, and 5 mm (looser
/// than the gait's 1.5 cm: the scan asks what is possible).
const LINK_CLEAR: f64 = 0.03;
/// The gait's least knee bend (rad; climb.rs `MIN_KNEE_RAD`).
const MIN_KNEE: f64 = 0.12;
/// The gait's minimum stability margin (m; `min_stability_margin_m`).
const MIN_MARGIN: f64 = 0.02;
/// Track pitches tried in the leg plane (rad, both signs).
const PITCHES: [f64; 12] = [
    0.0, 0.1, 0.2, 0.3, 0.45, 0.6, 0.8, 1.0, 1.2, 1.35, 1.5, 1.57,
];
/// Placements tried per leg and body pose.
const PER_LEG: usize = 40;

/// A single step: the riser at x = 0, ground z = 0 before it, the tread z = rise after it.
#[derive(Clone, Copy)]
struct Step {
    rise: f64,
}

impl Step {
    fn height(&self, x: f64) -> f64 {
        if x >= 0.0 {
            self.rise
        } else {
            0.0
        }
    }

    /// Distance from `p` to the terrain (m; negative inside it): the ground before the
    /// riser, the block of the step after it.
    fn clearance(&self, p: &nalgebra::Point3<f64>) -> f64 {
        if p.x >= 0.0 {
            return p.z - self.rise;
        }
        let to_block = if p.z <= self.rise {
            -p.x
        } else {
            (p.x * p.x + (p.z - self.rise).powi(2)).sqrt()
        };
        p.z.min(to_block)
    }
}

/// One leg's feasible placement: its contact points (world xy), and its mass moment (Σ m·p).
#[derive(Clone)]
struct Placement {
    foot: Vector3<f64>,
    /// The joint angles (rad) and the track pitch in the leg plane that put the tip there.
    q: [f64; 4],
    pitch: f64,
    contacts: Vec<[f64; 2]>,
    moment: Vector3<f64>,
}

/// The legs' kinematics and link masses (link 1..4, centre in the URDF link frame).
struct Robot {
    legs: Vec<LegKinematics>,
    link_mass: [(f64, Vector3<f64>); 4],
    body_mass: f64,
    /// Largest |θ1| (yaw of the leg plane) accepted, rad.
    max_yaw: f64,
    /// Largest |track pitch| of a front leg, rad (the gait tilts front tracks up to 0.6).
    max_front_pitch: f64,
}

impl Robot {
    fn load() -> Robot {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../configs/robot/cricket.urdf");
        let urdf = urdf_rs::read_file(path).expect("configs/robot/cricket.urdf");
        let inertial = |name: &str| {
            let l = urdf
                .links
                .iter()
                .find(|l| l.name == name)
                .unwrap_or_else(|| panic!("no link {name} in the URDF"));
            let o = l.inertial.origin.xyz;
            (l.inertial.mass.value, Vector3::new(o[0], o[1], o[2]))
        };
        Robot {
            legs: (0..4).map(LegKinematics::cricket).collect(),
            link_mass: std::array::from_fn(|i| inertial(&format!("fl_link{}", i + 1))),
            body_mass: inertial("body").0,
            max_yaw: std::env::var("CRICKET_SCAN_YAW")
                .map_or(PI / 2.0, |v| v.parse().expect("yaw")),
            max_front_pitch: std::env::var("CRICKET_SCAN_FRONT_PITCH")
                .map_or(PI / 2.0, |v| v.parse().expect("front pitch")),
        }
    }

    fn total_mass(&self) -> f64 {
        self.body_mass + 4.0 * self.link_mass.iter().map(|m| m.0).sum::<f64>()
    }

    /// `leg` with its track tip at `foot` (world; planted, or in the air) from body pose
    /// `pose`: the first pitch that reaches with every check passed, or `None`.
    fn place(
        &self,
        step: &Step,
        pose: &Isometry3<f64>,
        leg: usize,
        foot: Vector3<f64>,
        planted: bool,
    ) -> Option<Placement> {
        let k = &self.legs[leg];
        let tip_b = pose.inverse_transform_point(&foot.into()).coords;
        // The walking posture's elbow branch (climb.yaml walking_posture_fl, mirrored).
        let seed = k.mirrored(&[0.0, 2.0, -1.6, -0.4]);
        let shoulder_x = k.base.translation.vector.x;
        let front = leg < 2;
        let max_pitch = if front {
            self.max_front_pitch
        } else {
            PI / 2.0
        };
        for &mag in PITCHES.iter().filter(|&&m| m <= max_pitch) {
            for sign in [1.0, -1.0] {
                if mag == 0.0 && sign < 0.0 {
                    continue;
                }
                let Ok(q) = k.solve(&tip_b, sign * mag, &seed) else {
                    continue;
                };
                if q[2].abs() < MIN_KNEE || q[2] * seed[2] < 0.0 || q[0].abs() > self.max_yaw {
                    continue;
                }
                let f = k.frames(&q);
                let w = |i: usize| pose * nalgebra::Point3::from(f[i].translation.vector);
                let wrist_b = f[3].translation.vector;
                // The wrist not far inboard of the shoulder (the gait's WRIST_OUTBOARD_M).
                let outboard = if front {
                    wrist_b.x >= shoulder_x - 0.15
                } else {
                    wrist_b.x <= shoulder_x + 0.15
                };
                let (wrist, tip) = (w(3), w(4));
                // A planted track rests tip down or level.
                if !outboard || (planted && wrist.z < tip.z - 1e-9) {
                    continue;
                }
                let clear = |a: nalgebra::Point3<f64>, b: nalgebra::Point3<f64>, c: f64| {
                    (0..=8).all(|i| {
                        let p = a + (b - a) * (i as f64 / 8.0);
                        step.clearance(&p) >= c
                    })
                };
                let track_ok = clear(wrist, tip, TRACK_R - PRESS - 0.003);
                let links_ok = (1..3).all(|i| clear(w(i), w(i + 1), LINK_CLEAR));
                if !(track_ok && links_ok) {
                    continue;
                }
                // Contacts: the tip, and a level track's length over the same level.
                let level = foot.z - TRACK_R + PRESS;
                let mut contacts = vec![[tip.x, tip.y]];
                if (wrist.z - tip.z) < 0.01 {
                    for i in 1..=8 {
                        let p = tip + (wrist - tip) * (i as f64 / 8.0);
                        if (step.height(p.x) - level).abs() < 1e-6 {
                            contacts.push([p.x, p.y]);
                        }
                    }
                }
                let links = k.link_frames(&q);
                let mut moment = Vector3::zeros();
                for (lf, (m, c)) in links.iter().zip(&self.link_mass) {
                    moment += *m * (pose * lf * nalgebra::Point3::from(*c)).coords;
                }
                return Some(Placement {
                    foot,
                    q,
                    pitch: sign * mag,
                    contacts,
                    moment,
                });
            }
        }
        None
    }
}

/// Where a leg's track may go: x range (m, riser at 0), |y| range, and its level.
#[derive(Clone, Copy)]
struct Region {
    x: (f64, f64),
    y: (f64, f64),
    top: bool,
}

/// A body pose: x, y, z of the centre, pitch (rad, about y).
type Body = [f64; 4];

fn pose_of(b: &Body) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::new(b[0], b[1], b[2]),
        UnitQuaternion::from_axis_angle(&Vector3::y_axis(), b[3]),
    )
}

/// Lowest clearance of the body box's underside over the terrain (m).
fn body_clearance(step: &Step, b: &Body) -> f64 {
    let pose = pose_of(b);
    let mut least = f64::INFINITY;
    let (hx, hz) = (BODY_HALF[0], BODY_HALF[2]);
    for i in 0..=20 {
        let u = i as f64 / 20.0;
        for sy in [-1.0, 1.0] {
            // The underside, and the front and rear faces.
            for (x, z) in [
                (-hx + 2.0 * hx * u, -hz),
                (hx, -hz + 2.0 * hz * u),
                (-hx, -hz + 2.0 * hz * u),
            ] {
                let p = pose * nalgebra::Point3::new(x, sy * BODY_HALF[1], z);
                least = least.min(step.clearance(&p));
            }
        }
    }
    least
}

/// The best stance found for one body pose, and its margin.
struct Best {
    margin: f64,
    body: Body,
    feet: [Vector3<f64>; 4],
    /// Each leg's joint angles and track pitch (rad).
    poses: [([f64; 4], f64); 4],
}

struct Scan<'a> {
    robot: &'a Robot,
    step: Step,
    /// The leg that lifts, and where each leg's track may be.
    lifting: usize,
    regions: [Region; 4],
}

impl Scan<'_> {
    /// Whether `foot` lies in `leg`'s region, on the level it is planned on.
    fn in_region(&self, leg: usize, foot: &Vector3<f64>) -> bool {
        let r = self.regions[leg];
        let ay = foot.y.abs();
        let side_ok = (foot.y > 0.0) == (leg == 0 || leg == 2);
        side_ok && (r.x.0..=r.x.1).contains(&foot.x) && (r.y.0..=r.y.1).contains(&ay)
    }

    /// Whether the lifting leg, from `foot` below, reaches straight up to clear the tread's
    /// edge and some place on the tread (at most 0.35 m past the riser), from the same body
    /// pose: the lift and the landing of a step-up.
    fn swing_ok(&self, pose: &Isometry3<f64>, leg: usize, foot: &Vector3<f64>) -> bool {
        let top = self.step.rise + TRACK_R + 0.03;
        let lift = Vector3::new(foot.x, foot.y, top);
        let lands = (0..=7).any(|i| {
            let land = Vector3::new(i as f64 * 0.05, foot.y, self.step.rise + TRACK_R - PRESS);
            self.robot
                .place(&self.step, pose, leg, land, true)
                .is_some()
        });
        lands
            && self
                .robot
                .place(&self.step, pose, leg, lift, false)
                .is_some()
    }

    fn sample_foot(&self, rng: &mut ChaCha8Rng, leg: usize) -> Vector3<f64> {
        let r = self.regions[leg];
        let side = if leg == 0 || leg == 2 { 1.0 } else { -1.0 };
        let level = if r.top { self.step.rise } else { 0.0 };
        Vector3::new(
            rng.random_range(r.x.0..r.x.1),
            side * rng.random_range(r.y.0..r.y.1),
            level + TRACK_R - PRESS,
        )
    }

    /// Best margin over placements for body `b` (each leg's candidates in `cands`).
    fn best_for(&self, b: &Body, cands: &[Vec<Placement>; 4]) -> Option<(f64, [usize; 4])> {
        if cands.iter().any(|c| c.is_empty()) {
            return None;
        }
        let mass = self.robot.total_mass();
        let body_moment = self.robot.body_mass * Vector3::new(b[0], b[1], b[2]);
        let eval = |idx: &[usize; 4]| {
            let mut moment = body_moment;
            let mut contacts = Vec::with_capacity(30);
            for l in 0..4 {
                let p = &cands[l][idx[l]];
                moment += p.moment;
                if l != self.lifting {
                    contacts.extend_from_slice(&p.contacts);
                }
            }
            let com = moment / mass;
            stability_margin([com.x, com.y], &contacts)
        };
        let mut idx = [0usize; 4];
        let mut best = eval(&idx);
        for _ in 0..3 {
            for l in 0..4 {
                for i in 0..cands[l].len() {
                    let mut t = idx;
                    t[l] = i;
                    let m = eval(&t);
                    if m > best {
                        best = m;
                        idx = t;
                    }
                }
            }
        }
        Some((best, idx))
    }

    fn try_body(
        &self,
        rng: &mut ChaCha8Rng,
        b: &Body,
        fixed: Option<&[Vector3<f64>; 4]>,
    ) -> Option<Best> {
        let pose = pose_of(b);
        let cands: [Vec<Placement>; 4] = std::array::from_fn(|leg| {
            let mut v = Vec::new();
            if let Some(f) = fixed {
                v.extend(self.robot.place(&self.step, &pose, leg, f[leg], true));
            }
            for _ in 0..PER_LEG {
                let foot = match fixed {
                    // Around the given stance, within 3 cm.
                    Some(f) => {
                        let mut p = f[leg];
                        p.x += rng.random_range(-0.03..0.03);
                        p.y += rng.random_range(-0.03..0.03);
                        if !self.in_region(leg, &p) {
                            continue;
                        }
                        p
                    }
                    None => self.sample_foot(rng, leg),
                };
                if leg == self.lifting && !self.swing_ok(&pose, leg, &foot) {
                    continue;
                }
                v.extend(self.robot.place(&self.step, &pose, leg, foot, true));
            }
            v
        });
        let (margin, idx) = self.best_for(b, &cands)?;
        Some(Best {
            margin,
            body: *b,
            feet: std::array::from_fn(|l| cands[l][idx[l]].foot),
            poses: std::array::from_fn(|l| (cands[l][idx[l]].q, cands[l][idx[l]].pitch)),
        })
    }
}

fn main() {
    let rises: Vec<f64> = std::env::args()
        .skip(1)
        .map(|a| a.parse().expect("rises in h_t"))
        .collect();
    let env_num = |k: &str, d: usize| std::env::var(k).map_or(d, |v| v.parse().expect(k));
    let n_bodies = env_num("CRICKET_SCAN_BODIES", 40_000);
    let seed = env_num("CRICKET_SCAN_SEED", 0) as u64;
    let robot = Robot::load();
    println!(
        "robot mass {:.1} kg (body {:.1}); {n_bodies} random body poses per case, {PER_LEG} placements per leg",
        robot.total_mass(),
        robot.body_mass
    );
    let env_pair = |k: &str, d: (f64, f64)| {
        std::env::var(k).map_or(d, |v| {
            let v: Vec<f64> = v.split_whitespace().map(|a| a.parse().expect(k)).collect();
            (v[0], v[1])
        })
    };
    // CRICKET_SCAN_Y="lo hi": the tracks' distance from the climb's centre line (m);
    // CRICKET_SCAN_PITCH: the largest body pitch (rad; the gait keeps the body level).
    let ys = env_pair("CRICKET_SCAN_Y", (0.12, 0.4));
    let max_pitch: f64 =
        std::env::var("CRICKET_SCAN_PITCH").map_or(0.4, |v| v.parse().expect("pitch"));
    println!(
        "tracks {:.2}-{:.2} m from the centre line, body pitch within ±{max_pitch:.2} rad",
        ys.0, ys.1
    );
    for &rise_ht in &rises {
        let step = Step {
            rise: rise_ht * 2.0 * TRACK_R,
        };
        let front = Region {
            x: env_pair("CRICKET_SCAN_FRONT_X", (0.0, 0.9)),
            y: ys,
            top: true,
        };
        let rear_low = Region {
            x: (-0.7, -0.05),
            y: ys,
            top: false,
        };
        let rear_top = Region {
            x: (0.0, 0.5),
            y: ys,
            top: true,
        };
        let cases = [
            (
                "first rear lift (rl; rr below)",
                2,
                [front, front, rear_low, rear_low],
            ),
            (
                "second rear lift (rr; rl up)",
                3,
                [front, front, rear_top, rear_low],
            ),
        ];
        for (name, lifting, regions) in cases {
            let scan = Scan {
                robot: &robot,
                step,
                lifting,
                regions,
            };
            for clearance in [0.04, 0.02, 0.0] {
                let mut rng = ChaCha8Rng::seed_from_u64(seed);
                let mut found: Vec<Best> = Vec::new();
                let mut bodies_ok = 0;
                for _ in 0..n_bodies {
                    let b: Body = [
                        rng.random_range(-0.35..0.4),
                        rng.random_range(-0.15..0.15),
                        rng.random_range(step.rise - 0.1..step.rise + 0.3),
                        if max_pitch > 0.0 {
                            rng.random_range(-max_pitch..max_pitch)
                        } else {
                            0.0
                        },
                    ];
                    if body_clearance(&step, &b) < clearance {
                        continue;
                    }
                    bodies_ok += 1;
                    if let Some(best) = scan.try_body(&mut rng, &b, None) {
                        found.push(best);
                    }
                }
                found.sort_by(|a, b| b.margin.total_cmp(&a.margin));
                found.truncate(20);
                // Refine the best by perturbing the body and the tracks.
                for _ in 0..6 {
                    let mut next = Vec::new();
                    for f in &found {
                        for _ in 0..10 {
                            let mut b = f.body;
                            b[0] += rng.random_range(-0.02..0.02);
                            b[1] += rng.random_range(-0.02..0.02);
                            b[2] += rng.random_range(-0.02..0.02);
                            b[3] =
                                (b[3] + rng.random_range(-0.05..0.05)).clamp(-max_pitch, max_pitch);
                            if body_clearance(&step, &b) < clearance {
                                continue;
                            }
                            next.extend(scan.try_body(&mut rng, &b, Some(&f.feet)));
                        }
                    }
                    found.extend(next);
                    found.sort_by(|a, b| b.margin.total_cmp(&a.margin));
                    found.truncate(20);
                }
                let Some(b) = found.first() else {
                    println!(
                        "rise {rise_ht} h_t, {name}, clearance {clearance:.2}: {bodies_ok} bodies clear, none with all four legs placed"
                    );
                    continue;
                };
                println!(
                    "rise {rise_ht} h_t, {name}, clearance {clearance:.2}: {bodies_ok} bodies clear, best margin {:+.3} m ({}) at body x {:+.3} y {:+.3} z {:.3} pitch {:+.2} rad; tracks {}",
                    b.margin,
                    if b.margin >= MIN_MARGIN { "LIFTS" } else { "below the minimum" },
                    b.body[0],
                    b.body[1],
                    b.body[2],
                    b.body[3],
                    b.feet
                        .iter()
                        .map(|f| format!("({:+.3},{:+.3},{:.3})", f.x, f.y, f.z - TRACK_R + PRESS))
                        .collect::<Vec<_>>()
                        .join(" ")
                );
                // Each leg's pose, and how far its forward kinematics puts the tip from the
                // planned track (a check of the search itself).
                let pose = pose_of(&b.body);
                for (leg, (q, pitch)) in b.poses.iter().enumerate() {
                    let tip = pose * nalgebra::Point3::from(robot.legs[leg].tip_body(q));
                    println!(
                        "    {}: q {:+.2?} rad, track pitch {:+.2} rad, tip {:.1e} m from its place",
                        robot.legs[leg].name,
                        q,
                        pitch,
                        (tip.coords - b.feet[leg]).norm()
                    );
                }
            }
        }
    }
}
