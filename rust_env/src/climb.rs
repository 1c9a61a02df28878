//! The stair-climbing gait of Section III and Fig. 4, for any rise and any number of steps.
//!
//! The gait is planned in Cartesian space in the world frame: where each track rests, and
//! where the body centre is. Each move turns that plan into body-frame tip targets, then joint
//! targets by inverse kinematics, carried out by quintic joint trajectories under the joint
//! acceleration limit ([`MoveRunner::move_joints`]). One cycle is the paper's pair of moves:
//! body backward, front legs forward (front right, then front left); body forward, rear legs
//! forward (rear left, then rear right). The phases of Fig. 4 come out of the same cycle:
//!
//! - **Phase 1**: a front leg whose next foothold would straddle the riser reaches past it,
//!   onto the tread, as soon as the leg can reach a foothold there (the body walks forward
//!   until it can); the body rises with its supports.
//! - **Phase 2**: front legs on the tread, rear legs below, the cycle walks the robot forward
//!   until the rear legs reach the riser.
//! - **Phase 3**: the body moves forward (and sideways if forward/backward shifts cannot give
//!   the minimum margin, as the paper needed above 3 h_t), then the rear legs reach up onto
//!   the tread.
//!
//! Everything that depends on the rise is computed from the terrain height map under and
//! ahead of the robot (the robot's perception of the step), never from a per-height table:
//! footholds are the nearest reachable places where a whole track rests on one level surface
//! at least `edge_margin_m` from an edge; swing heights clear the highest terrain under the
//! swing; the body keeps `body_height_m` above its supports and `body_clearance_m` above the
//! terrain under it. When a track cannot reach lying flat, the inverse kinematics tilts it,
//! tip down, until it can. Before every lift the body moves until the stability margin over
//! the three other legs is at least `min_stability_margin_m`: first along x only, then toward
//! the three legs' centroid (a sideways shift); if no shift within `max_body_shift_m` gives
//! it, the lift is refused with an error. After every move a leveller corrects part of the
//! body's height, roll and pitch error (the joints are PD-compliant and sag under load).

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use crate::error::{Error, Result};
use crate::gait::GaitParams;
use crate::sim::{EnergyState, Simulation, N_JOINTS};
use crate::stability::stability_margin;
use crate::stance::{MoveRunner, TracePoint};

/// Half the body's length, width and height (m); `configs/robot/cricket.urdf`'s body box.
const BODY_HALF: [f64; 3] = [0.185, 0.1425, 0.075];
/// Offsets from the preferred track pitch tried, in order, when it cannot reach (rad).
const PITCH_OFFSETS: [f64; 11] = [0.0, -0.1, 0.1, -0.2, 0.2, -0.3, 0.3, -0.45, 0.45, -0.6, 0.6];
/// Smallest knee bend accepted from the inverse kinematics (rad): keeps away from the
/// stretched-leg singularity, where the joints cannot hold the body.
const MIN_KNEE_RAD: f64 = 0.12;
/// Share of a body displacement that moves the robot's centre of mass when the tracks stay
/// planted (the body and the upper links move, the tracks stay): 8.6 kg body plus about half
/// of the 14 kg of legs, over 22.6 kg. Used only to predict how far to shift before a lift.
const COM_SHARE: f64 = 0.7;
/// Largest change of a joint angle in one move (rad): keeps the IK on the seed's branch.
const MAX_JOINT_JUMP_RAD: f64 = 1.6;
/// How far the wrist stays outboard of the shoulder along x (m).
const WRIST_OUTBOARD_M: f64 = -0.06;
/// Sampling step of the height map along a footprint (m).
const SAMPLE_M: f64 = 0.01;

/// What a climb measured.
#[derive(Clone, Debug)]
pub struct ClimbReport {
    /// All four tracks rest on the top level at the end.
    pub success: bool,
    /// Why the climb stopped short, if it did.
    pub failure: Option<String>,
    /// Simulated time of the climb (s).
    pub time_s: f64,
    /// Energy counters at the end (eqs. 3-8).
    pub energy: EnergyState,
    /// Smallest stability margin over every control step (m).
    pub min_margin_m: f64,
    /// Control steps on which the body touched the terrain.
    pub body_contact_steps: usize,
    /// Rise sensed from the height map (m): top level minus the start level.
    pub rise_m: f64,
    /// Gait cycles run.
    pub cycles: usize,
    /// Seconds spent in phases 1, 2 and 3.
    pub phase_time_s: [f64; 3],
    /// Every control step.
    pub trace: Vec<TracePoint>,
}

/// The climbing gait on one simulation.
pub struct Climber<'a> {
    r: MoveRunner<'a>,
    p: GaitParams,
    /// Planned world position of each track tip (m).
    feet: [Vector3<f64>; 4],
    /// Planned world position of the body centre (m); the body is planned level.
    body: Vector3<f64>,
    /// Leveller offsets: height (m), roll and pitch (rad) added to the commanded body pose.
    lev: Vector3<f64>,
    /// Measured heading of the body (rad); the plan is made in it.
    yaw: f64,
    track_len: f64,
    track_r: f64,
    top_z: f64,
    /// Print every move to stderr (for tuning).
    pub verbose: bool,
}

fn body_rotation(quat: &[f64; 4]) -> UnitQuaternion<f64> {
    UnitQuaternion::from_quaternion(Quaternion::new(quat[0], quat[1], quat[2], quat[3]))
}

fn is_front(leg: usize) -> bool {
    leg < 2
}

impl<'a> Climber<'a> {
    /// Start on a simulation whose robot stands in the walking posture; the planned feet are
    /// where the tracks are now.
    pub fn new(sim: &'a mut Simulation, params: GaitParams) -> Result<Self> {
        let track_r = sim.robot_config().h_t_m / 2.0;
        let top_z = sim.terrain().top_z_m;
        let mut r = MoveRunner::new(sim, params.max_joint_acc_rad_s2).with_trace();
        r.belt_hold_gain = params.belt_hold_gain;
        let track_len = r.legs.legs[0].dh[3].a;
        let s = r.sim.state();
        let rot = body_rotation(&s.body_quat);
        let pos = Vector3::from(s.body_pos);
        let mut feet = [Vector3::zeros(); 4];
        for (leg, f) in feet.iter_mut().enumerate() {
            let ql: [f64; 4] = std::array::from_fn(|j| s.q_target[leg * 4 + j]);
            *f = pos + rot * r.legs.legs[leg].tip_body(&ql);
        }
        Ok(Climber {
            r,
            p: params,
            feet,
            body: pos,
            lev: Vector3::zeros(),
            yaw: 0.0,
            track_len,
            track_r,
            top_z,
            verbose: std::env::var_os("CRICKET_CLIMB_VERBOSE").is_some(),
        })
    }

    /// Surface height under a track tip, if the surface is level within `edge_margin_m` of
    /// it (the rest of the track is checked by [`Climber::leg_ik`]: it must not dip into the
    /// terrain, so a track that cannot lie flat tilts, tip down).
    fn tip_level(&self, x: f64, y: f64) -> Option<f64> {
        let m = self.p.edge_margin_m;
        let t = self.r.sim.terrain();
        let h0 = t.height_at(x, y);
        let n = (2.0 * m / SAMPLE_M).ceil() as usize;
        (0..=n)
            .map(|i| t.height_at((x - m + i as f64 * SAMPLE_M).min(x + m), y))
            .all(|h| (h - h0).abs() < 1e-9)
            .then_some(h0)
    }

    /// Whether the track of a leg at joint angles `q`, on a body at `pos`/`rot`, stays out of
    /// the terrain (its underside at most `press_m` into it).
    fn track_clear(
        &self,
        leg: usize,
        q: &[f64; 4],
        pos: &Vector3<f64>,
        rot: &UnitQuaternion<f64>,
    ) -> bool {
        let f = self.r.legs.legs[leg].frames(q);
        let (wrist, tip) = (f[3].translation.vector, f[4].translation.vector);
        let t = self.r.sim.terrain();
        (0..=8).all(|i| {
            let p = pos + rot * (wrist + (tip - wrist) * (i as f64 / 8.0));
            p.z >= t.height_at(p.x, p.y) + self.track_r - self.p.press_m - 0.003
        })
    }

    /// Highest terrain under a track swinging from tip x0 to tip x1.
    fn swing_ceiling(&self, leg: usize, x0: f64, x1: f64, y: f64) -> f64 {
        let m = self.p.edge_margin_m + self.track_r;
        let (lo, hi) = (x0.min(x1), x0.max(x1));
        let (lo, hi) = if is_front(leg) {
            (lo - self.track_len - m, hi + m)
        } else {
            (lo - m, hi + self.track_len + m)
        };
        self.r.sim.terrain().max_height_between(lo, hi, y)
    }

    /// The commanded body pose: the plan plus the leveller's offsets.
    fn body_cmd(&self, body: &Vector3<f64>) -> (Vector3<f64>, UnitQuaternion<f64>) {
        (
            body + Vector3::new(0.0, 0.0, self.lev.x),
            UnitQuaternion::from_euler_angles(self.lev.y, self.lev.z, self.yaw),
        )
    }

    /// Joint angles of one leg with its tip at `foot` (world) for a body at `body`: a level
    /// track if it reaches, else the least tip-down tilt that does.
    fn leg_ik(&self, leg: usize, foot: &Vector3<f64>, body: &Vector3<f64>) -> Result<[f64; 4]> {
        let seed: [f64; 4] = std::array::from_fn(|j| self.r.targets[leg * 4 + j]);
        self.leg_ik_from(leg, foot, body, &seed)
    }

    /// [`Climber::leg_ik`] from an explicit seed (the joint angles the move starts from).
    fn leg_ik_from(
        &self,
        leg: usize,
        foot: &Vector3<f64>,
        body: &Vector3<f64>,
        seed: &[f64; 4],
    ) -> Result<[f64; 4]> {
        let (pos, rot) = self.body_cmd(body);
        let tip_b = rot.inverse() * (foot - pos);
        let k = &self.r.legs.legs[leg];
        let seed = *seed;
        // A planted track tilts only tip down (it rests on its tip); one in the air may tilt
        // either way.
        let in_air = foot.z > self.r.sim.terrain().height_at(foot.x, foot.y) + self.track_r + 0.01;
        // Why the level track (pitch 0) was rejected, for the error message.
        let mut flat_reason = String::new();
        for &off in &PITCH_OFFSETS {
            let mag = (self.p.track_pitch_rad + off).clamp(0.0, 1.55);
            for sign in [1.0, -1.0] {
                if mag == 0.0 && sign < 0.0 {
                    continue;
                }
                let reason = match k.ik(&tip_b, sign * mag, &seed) {
                    Ok(q) => {
                        let wrist = k.frames(&q)[3].translation.vector;
                        // Stay on the seed's branch, with the wrist not far inboard of the
                        // shoulder along x (the walking configuration): a flip to another
                        // branch sweeps the leg through the ground.
                        let shoulder_x = k.base.translation.vector.x;
                        let outboard = if is_front(leg) {
                            wrist.x >= shoulder_x + WRIST_OUTBOARD_M
                        } else {
                            wrist.x <= shoulder_x - WRIST_OUTBOARD_M
                        };
                        if !(in_air || mag == 0.0 || wrist.z > tip_b.z) {
                            "the track would tilt tip up".to_string()
                        } else if !q
                            .iter()
                            .zip(&seed)
                            .all(|(a, b)| (a - b).abs() <= MAX_JOINT_JUMP_RAD)
                        {
                            format!("the solution {q:.2?} jumps branch from {seed:.2?}")
                        } else if !outboard {
                            "the wrist would pass inboard of the shoulder".to_string()
                        } else if q[2].abs() < MIN_KNEE_RAD {
                            "the knee would be nearly straight".to_string()
                        } else if !self.track_clear(leg, &q, &pos, &rot) {
                            "the track would dip into the terrain".to_string()
                        } else {
                            return Ok(q);
                        }
                    }
                    Err(e) => e.to_string(),
                };
                if off == 0.0 {
                    flat_reason = reason;
                }
            }
        }
        Err(Error::invalid(
            "climb",
            format!(
                "leg {}: no track pitch puts the tip at {:.3?} (body frame) in a safe pose; \
                 preferred pitch: {flat_reason}",
                k.name,
                tip_b.as_slice()
            ),
        ))
    }

    fn all_targets(
        &self,
        feet: &[Vector3<f64>; 4],
        body: &Vector3<f64>,
    ) -> Result<[f64; N_JOINTS]> {
        let mut q = [0.0; N_JOINTS];
        for leg in 0..4 {
            let ql = self.leg_ik(leg, &feet[leg], body)?;
            q[leg * 4..leg * 4 + 4].copy_from_slice(&ql);
        }
        Ok(q)
    }

    /// Correct part of the body's height, roll and pitch error, and re-anchor the plan to
    /// where the tracks and the body really are in the plane (planted tracks creep and the
    /// compliant legs let the body drift; planning from the old positions would compound it).
    fn level(&mut self) {
        let s = self.r.sim.state();
        let rot = body_rotation(&s.body_quat);
        let pos = Vector3::from(s.body_pos);
        for leg in 0..4 {
            let ql: [f64; 4] = std::array::from_fn(|j| s.q[leg * 4 + j]);
            let t = pos + rot * self.r.legs.legs[leg].tip_body(&ql);
            self.feet[leg].x = t.x;
            self.feet[leg].y = t.y;
            // A track that slid off a level (over an edge) rests where it now is.
            let h = self.r.sim.terrain().height_at(t.x, t.y);
            let planned = self.feet[leg].z - self.track_r + self.p.press_m;
            if (h - planned).abs() > 0.02 && (t.z - self.track_r - h).abs() < 0.03 {
                self.feet[leg].z = h + self.track_r - self.p.press_m;
            }
        }
        self.body.x = pos.x;
        self.body.y = pos.y;
        self.yaw = rot.euler_angles().2;
        let (roll, pitch, _) = body_rotation(&s.body_quat).euler_angles();
        let g = self.p.leveller_gain;
        self.lev.x = (self.lev.x + g * (self.body.z - s.body_pos[2])).clamp(-0.05, 0.05);
        self.lev.y = (self.lev.y - g * roll).clamp(-0.1, 0.1);
        self.lev.z = (self.lev.z - g * pitch).clamp(-0.1, 0.1);
    }

    /// Move every leg to `feet` and the body to `body`.
    fn go(&mut self, feet: [Vector3<f64>; 4], body: Vector3<f64>, planted: bool) -> Result<()> {
        let q = self.all_targets(&feet, &body)?;
        self.r.move_joints(&q, self.p.settle_s)?;
        self.feet = feet;
        self.body = body;
        if planted {
            self.level();
        }
        if self.verbose {
            let s = self.r.sim.state();
            eprintln!(
                "t {:6.2} ph {} body plan ({:.3},{:.3},{:.3}) act ({:.3},{:.3},{:.3}) lev ({:.3},{:.3},{:.3}) margin {:.3} feet {}",
                s.time_s, self.r.phase, body.x, body.y, body.z, s.body_pos[0], s.body_pos[1], s.body_pos[2],
                self.lev.x, self.lev.y, self.lev.z, s.stability_margin_m,
                feet.iter().map(|f| format!("({:.3},{:.3})", f.x, f.z)).collect::<Vec<_>>().join(" ")
            );
            let rot = body_rotation(&s.body_quat);
            let pos = Vector3::from(s.body_pos);
            let act: Vec<String> = (0..4)
                .map(|leg| {
                    let ql: [f64; 4] = std::array::from_fn(|j| s.q[leg * 4 + j]);
                    let t = pos + rot * self.r.legs.legs[leg].tip_body(&ql);
                    format!("({:.3},{:.3},{:.3})", t.x, t.y, t.z)
                })
                .collect();
            eprintln!(
                "      actual tips {} belts {:?}",
                act.join(" "),
                s.track_speed
            );
        }
        Ok(())
    }

    /// The body height for a body centre at x: above its supports, and above the terrain.
    fn body_z(&self, x: f64) -> f64 {
        let support = self.feet.iter().map(|f| f.z).sum::<f64>() / 4.0 - self.track_r
            + self.p.press_m
            + self.p.body_height_m;
        let m = 0.05;
        let under = self.r.sim.terrain().max_height_between(
            x - BODY_HALF[0] - m,
            x + BODY_HALF[0] + m,
            self.body.y,
        );
        support.max(under + BODY_HALF[2] + self.p.body_clearance_m)
    }

    /// Move the body toward `target` (x, y); z follows [`Climber::body_z`]. If the legs
    /// cannot reach, a shorter move is tried. Returns the fraction moved.
    fn move_body(&mut self, x: f64, y: f64) -> Result<f64> {
        let start = self.body;
        let mut last_err = None;
        for frac in [1.0, 0.75, 0.5, 0.25] {
            let bx = start.x + frac * (x - start.x);
            let by = start.y + frac * (y - start.y);
            let target = Vector3::new(bx, by, self.body_z(bx));
            match self.all_targets(&self.feet, &target) {
                Ok(_) => {
                    self.go(self.feet, target, true)?;
                    return Ok(frac);
                }
                Err(e) => last_err = Some(e),
            }
        }
        Err(last_err.expect("tried at least one move"))
    }

    /// Predicted three-leg margin if the body moves by (dx, dy).
    fn predicted_margin(&self, leg: usize, dx: f64, dy: f64) -> f64 {
        let s = self.r.sim.state();
        let contacts: Vec<[f64; 2]> = s
            .contact_points
            .iter()
            .zip(&s.contact_legs)
            .filter(|&(_, &l)| l != leg)
            .map(|(p, _)| [p[0], p[1]])
            .collect();
        let com = [s.com[0] + COM_SHARE * dx, s.com[1] + COM_SHARE * dy];
        stability_margin(com, &contacts)
    }

    /// Place the body for lifting `leg`: as far forward as the margin over the other three
    /// legs allows for a front leg (so it reaches furthest onto a step), as little forward
    /// as it needs for a rear leg; along x first (the paper's forward/backward shifts), then
    /// also sideways, toward the other three legs' centroid. Refuses (an error) when no
    /// shift within `max_body_shift_m` of the feet's centre gives the minimum margin.
    fn place_body_for(&mut self, leg: usize) -> Result<()> {
        // The COM prediction is rough (the legs' share of a body move, tilted tracks'
        // point contacts): measure after each shift and shift again if short.
        for attempt in 0..4 {
            if self.place_body_once(leg, attempt == 3)? {
                return Ok(());
            }
        }
        Ok(())
    }

    /// One body shift toward the margin that allows lifting `leg`; `Ok(true)` once the
    /// measured margin reaches the aimed-for value (or, on the `last` try, the minimum).
    fn place_body_once(&mut self, leg: usize, last: bool) -> Result<bool> {
        let need = self.p.min_stability_margin_m;
        let target = need + self.p.lift_margin_m;
        let cx = self.centre_x();
        let y0 = self.body.y;
        let steps = (self.p.max_body_shift_m / 0.01).round() as i64;
        // Candidate body x, nearest the feet's centre first: the smallest shift that
        // gives the margin (backward before a front leg lifts, forward before a rear one).
        let mut xs: Vec<f64> = (-steps..=steps).map(|i| cx + i as f64 * 0.01).collect();
        xs.sort_by(|a, b| (a - cx).abs().total_cmp(&(b - cx).abs()));
        // Only body positions every planted leg can hold count.
        let feasible = |x: f64, dy: f64| {
            let target = Vector3::new(x, y0 + dy, self.body_z(x));
            self.all_targets(&self.feet, &target).is_ok()
        };
        let margin_at = |x: f64, dy: f64| {
            if feasible(x, dy) {
                self.predicted_margin(leg, x - self.body.x, dy)
            } else {
                f64::NEG_INFINITY
            }
        };
        // The first x (forward-most for a front leg) with the aimed-for margin; failing
        // that, the x with the best margin if it reaches the minimum.
        let best_x = |dy: f64| -> Option<f64> {
            if let Some(&x) = xs.iter().find(|&&x| margin_at(x, dy) >= target) {
                return Some(x);
            }
            let (x, m) = xs.iter().map(|&x| (x, margin_at(x, dy))).fold(
                (f64::NAN, f64::NEG_INFINITY),
                |b, c| if c.1 > b.1 { c } else { b },
            );
            (m >= need + 0.01).then_some(x)
        };
        let mut chosen = best_x(0.0).map(|x| (x, y0));
        if chosen.is_none() {
            // Sideways too: toward the centroid of the other three feet.
            let others: Vec<&Vector3<f64>> = (0..4)
                .filter(|&l| l != leg)
                .map(|l| &self.feet[l])
                .collect();
            let gy = others.iter().map(|f| f.y).sum::<f64>() / 3.0;
            let dy = (gy - y0).clamp(-self.p.max_body_shift_m, self.p.max_body_shift_m);
            chosen = best_x(dy).map(|x| (x, y0 + dy));
        }
        let now = crate::stance::margin_without_leg(self.r.sim.state(), leg);
        let Some((bx, by)) = chosen else {
            return Err(Error::invalid(
                "gait",
                format!(
                    "refusing to lift leg {leg}: the other legs' stability margin is {now:.4} m \
                     and no body shift within {:.3} m of the feet's centre raises it to the \
                     minimum {need:.4} m",
                    self.p.max_body_shift_m
                ),
            ));
        };
        if (bx - self.body.x).abs() > 0.005 || (by - self.body.y).abs() > 0.005 {
            self.move_body(bx, by)?;
        }
        let now = crate::stance::margin_without_leg(self.r.sim.state(), leg);
        if now >= target - 0.5 * self.p.lift_margin_m {
            return Ok(true);
        }
        if !last {
            return Ok(false);
        }
        if now < need {
            return Err(Error::invalid(
                "gait",
                format!(
                    "refusing to lift leg {leg}: after the body shift the other legs' stability \
                     margin is {now:.4} m, below the minimum {need:.4} m"
                ),
            ));
        }
        Ok(true)
    }

    /// The next foothold (tip x) of a leg: the reachable place nearest one stride ahead
    /// where the whole track rests level; one on a higher level wins.
    fn foothold(&self, leg: usize) -> Option<(f64, f64)> {
        let f = self.feet[leg];
        let want = f.x + self.p.stride_m;
        let mut best: Option<(f64, f64, f64)> = None; // (x, surface, score)
        let n = (self.p.max_step_m / 0.005).round() as usize;
        let cur_level = f.z - self.track_r + self.p.press_m;
        for i in 1..=n {
            let x = f.x + i as f64 * 0.005;
            // Tracks of the same side must not overlap: a rear tip stays behind the front
            // track's rear end, a front tip ahead of the rear track's front end.
            let side_mate = match leg {
                0 => 2,
                1 => 3,
                2 => 0,
                _ => 1,
            };
            let mate = self.feet[side_mate].x;
            let gap = self.p.min_foot_gap_m;
            if !is_front(leg) && x > mate - gap {
                break;
            }
            // A front leg keeps the stance no longer than `max_span_m`, so that the rear
            // legs can still lift (the COM must reach forward of the front-rear diagonal).
            let rear_min = self.feet[2].x.min(self.feet[3].x);
            if is_front(leg) && x > rear_min + self.p.max_span_m {
                break;
            }
            if is_front(leg) && x < mate + gap {
                continue;
            }
            let Some(h) = self.tip_level(x, f.y) else {
                continue;
            };
            let ceiling = self.swing_ceiling(leg, f.x, x, f.y);
            let z_air = ceiling + self.track_r + self.p.clearance_m;
            let z_touch = h + self.track_r - self.p.press_m;
            // The swing's three moves, each seeded by the one before.
            let lift = Vector3::new(f.x, f.y, z_air.max(f.z + self.p.clearance_m));
            let air = Vector3::new(x, self.foot_y(leg), lift.z);
            let touch = Vector3::new(x, self.foot_y(leg), z_touch);
            let reach = self.leg_ik(leg, &lift, &self.body).and_then(|q_lift| {
                let q_air = self.leg_ik_from(leg, &air, &self.body, &q_lift)?;
                self.leg_ik_from(leg, &touch, &self.body, &q_air)
            });
            if let Err(e) = reach {
                if self.verbose && is_front(leg) {
                    eprintln!("    foothold leg {leg} x {x:.3} on the upper level rejected: {e}");
                }
                continue;
            }
            let up = h > cur_level + 0.01;
            let score = (x - want).abs() - if up { 10.0 } else { 0.0 };
            if best.is_none_or(|b| score < b.2) {
                best = Some((x, h, score));
            }
        }
        best.map(|(x, h, _)| (x, h))
    }

    /// Swing a leg to its next foothold: lift, forward, down. Returns whether it moved.
    fn swing(&mut self, leg: usize) -> Result<bool> {
        let Some((x1, _)) = self.foothold(leg) else {
            return Ok(false);
        };
        let f = self.feet[leg];
        if x1 - f.x < 0.03 {
            return Ok(false);
        }
        self.place_body_for(leg)?;
        // The body moved: re-plan the foothold from where it is now.
        let Some((x1, h)) = self.foothold(leg) else {
            return Ok(false);
        };
        let f = self.feet[leg];
        if x1 - f.x < 0.03 {
            return Ok(false);
        }
        let ceiling = self.swing_ceiling(leg, f.x, x1, f.y);
        let z_air = ceiling + self.track_r + self.p.clearance_m;
        let mut feet = self.feet;
        feet[leg] = Vector3::new(f.x, f.y, z_air.max(f.z + self.p.clearance_m));
        self.go(feet, self.body, false)?;
        feet[leg].x = x1;
        feet[leg].y = self.foot_y(leg);
        self.go(feet, self.body, false)?;
        feet[leg].z = h + self.track_r - self.p.press_m;
        self.go(feet, self.body, true)?;
        Ok(true)
    }

    /// Nominal lateral position of a leg's tip (world y, m): the body's y plus or minus
    /// `foot_y_m` (left legs are fl and rl).
    fn foot_y(&self, leg: usize) -> f64 {
        let side = if leg == 0 || leg == 2 { 1.0 } else { -1.0 };
        self.body.y + side * self.p.foot_y_m
    }

    fn on_top(&self, leg: usize) -> bool {
        (self.feet[leg].z - self.track_r + self.p.press_m - self.top_z).abs() < 1e-6
    }

    fn centre_x(&self) -> f64 {
        self.feet.iter().map(|f| f.x).sum::<f64>() / 4.0
    }

    /// Climb until all four tracks rest on the top level, or `max_cycles` cycles.
    pub fn climb(&mut self, max_cycles: usize) -> Result<usize> {
        let y0 = self.body.y;
        for cycle in 0..max_cycles {
            if (0..4).all(|l| self.on_top(l)) {
                let cx = self.centre_x();
                self.move_body(cx, y0)?;
                return Ok(cycle);
            }
            let front_up = self.on_top(0) && self.on_top(1);
            self.r.phase = if !front_up { 1 } else { 2 };
            // Front right then front left, each after a body shift (backward unless the
            // margin allows forward); then rear left, rear right, each after a forward shift.
            let mut moved = self.swing(1)?;
            moved |= self.swing(0)?;
            let rear_level = self.feet[2].z;
            let climbs = |c: &Self, leg: usize| {
                c.foothold(leg)
                    .is_some_and(|(_, h)| h + c.track_r - c.p.press_m > rear_level + 1e-6)
            };
            if front_up && (climbs(self, 2) || climbs(self, 3)) {
                self.r.phase = 3;
            }
            moved |= self.swing(2)?;
            moved |= self.swing(3)?;
            if !moved {
                return Err(Error::invalid(
                    "climb",
                    format!(
                        "stalled in cycle {cycle}: no leg found a reachable foothold \
                         (feet at x = {:.3}, {:.3}, {:.3}, {:.3})",
                        self.feet[0].x, self.feet[1].x, self.feet[2].x, self.feet[3].x
                    ),
                ));
            }
        }
        Err(Error::invalid(
            "climb",
            format!("not on top after {max_cycles} cycles"),
        ))
    }

    /// The moves' bookkeeping.
    pub fn runner(&self) -> &MoveRunner<'a> {
        &self.r
    }

    /// Take the trace out.
    pub fn take_trace(&mut self) -> Vec<TracePoint> {
        self.r.trace.take().unwrap_or_default()
    }
}

/// Settle `sim` (already reset, robot in the walking posture) and climb; errors of the gait
/// (refused lifts, unreachable footholds, stalls, blow-ups) end the climb as a failure with
/// their message.
pub fn run_climb(
    sim: &mut Simulation,
    params: &GaitParams,
    max_cycles: usize,
) -> Result<ClimbReport> {
    let start_level = {
        let s = sim.state();
        sim.terrain().height_at(s.body_pos[0], s.body_pos[1])
    };
    let q0 = sim.state().q_target;
    for _ in 0..25 {
        sim.step(&q0, &[0.0; 4])?;
    }
    let t0 = sim.state().time_s;
    let mut c = Climber::new(sim, params.clone())?;
    let rise_m = c.top_z - start_level;
    let outcome = c.climb(max_cycles);
    let (cycles, failure) = match outcome {
        Ok(n) => (n, None),
        Err(e) => (0, Some(e.to_string())),
    };
    let success = failure.is_none() && (0..4).all(|l| c.on_top(l));
    let min_margin_m = c.runner().min_margin_m;
    let body_contact_steps = c.runner().body_contact_steps;
    let trace = c.take_trace();
    let mut phase_time_s = [0.0; 3];
    let dt = sim.sim_config().control_period_s();
    for p in &trace {
        if (1..=3).contains(&p.phase) {
            phase_time_s[p.phase as usize - 1] += dt;
        }
    }
    let s = sim.state();
    Ok(ClimbReport {
        success,
        failure,
        time_s: s.time_s - t0,
        energy: s.energy.clone(),
        min_margin_m,
        body_contact_steps,
        rise_m,
        cycles,
        phase_time_s,
        trace,
    })
}
