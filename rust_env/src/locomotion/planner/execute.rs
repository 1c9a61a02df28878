//! Carrying a plan out through the simulation: each motion becomes quintic joint
//! trajectories ([`MoveRunner`]) and belt speeds; after each motion the measured tracks are
//! compared with the plan, and beyond `replan_track_m` the planner plans again from the
//! measured stance.

use nalgebra::Vector3;

use crate::error::{Error, Result};
use crate::locomotion::params::GaitParams;
use crate::locomotion::planner::model::{BodyPose, PlanModel};
use crate::locomotion::planner::search::{Goal, Motion, Plan, Planner, StanceGoal, StanceNode};
use crate::locomotion::posture::{body_iso, leg_q};
use crate::locomotion::stance::{MoveRunner, StepHook, TracePoint};
use crate::locomotion::trajectory::{smoothstep, SMOOTHSTEP_PEAK};
use crate::physics::sim::{Simulation, State, N_JOINTS};
use crate::physics::terrain::Terrain;
use crate::robot::kinematics::LEG_NAMES;

/// What the plans of one climb predicted and took.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct PlanStats {
    /// Predicted energy of the motions carried out (J).
    pub predicted_j: f64,
    /// Wall time spent planning (s).
    pub planning_s: f64,
    /// Plans made (the first, and each re-plan).
    pub plans: usize,
    /// Motions carried out.
    pub motions: usize,
    /// Nodes expanded over all plans.
    pub expansions: usize,
    /// The motions carried out, named, and the re-plans between them.
    pub log: Vec<String>,
    /// Each motion carried out: what the plan predicted and what the meter measured.
    pub records: Vec<MotionRecord>,
}

/// One motion carried out ([`PlanStats::records`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MotionRecord {
    /// The motion, named.
    pub motion: String,
    /// Predicted energy (J).
    pub predicted_j: f64,
    /// Measured energy (J): the energy meter over the motion.
    pub measured_j: f64,
    /// Predicted duration (s).
    pub predicted_s: f64,
    /// Measured duration (s).
    pub measured_s: f64,
    /// Least measured stability margin over the motion (m).
    pub min_margin_m: f64,
}

/// The search-based climber on one simulation.
pub struct SearchClimber<'a> {
    r: MoveRunner<'a>,
    gait: GaitParams,
    model: PlanModel,
    terrain: Terrain,
    goal: Goal,
    track_y: [f64; 4],
    /// A stance the climb passes on its way to the goal level, if any ([`SearchClimber::plan`]).
    pub via: Option<StanceGoal>,
    /// What the plans predicted and took.
    pub stats: PlanStats,
}

/// The measured body pose (its roll and yaw dropped: the planner keeps the body level
/// sideways and square to the climb).
fn body_pose_of(state: &State) -> BodyPose {
    let (_, pitch, _) = body_iso(state).rotation.euler_angles();
    BodyPose {
        x: state.body_pos[0],
        y: state.body_pos[1],
        z: state.body_pos[2],
        pitch: -pitch,
    }
}

impl<'a> SearchClimber<'a> {
    /// A climber toward the level `goal_level` (m) past `edge_x` (m), the tracks on lines `gait.foot_y_m` either
    /// side of the body's present y.
    pub fn new(
        sim: &'a mut Simulation,
        gait: GaitParams,
        goal_level: f64,
        edge_x: f64,
    ) -> Result<Self> {
        gait.planner.validate("gait")?;
        let model = PlanModel::new(
            sim.robot_config(),
            sim.sim_config(),
            sim.urdf(),
            &gait.climb_posture_fl,
        )?;
        let terrain = sim.terrain().clone();
        let y0 = sim.state().body_pos[1];
        let fy = gait.foot_y_m;
        let mut r = MoveRunner::new(sim, gait.max_joint_acc_rad_s2).with_trace();
        r.belt_hold_gain = gait.belt_hold_gain;
        Ok(SearchClimber {
            r,
            model,
            terrain,
            goal: Goal {
                level: goal_level,
                edge_x,
            },
            track_y: [y0 + fy, y0 - fy, y0 + fy, y0 - fy],
            via: None,
            gait,
            stats: PlanStats::default(),
        })
    }

    /// The planner over this climb's terrain.
    pub fn planner(&self) -> Planner<'_> {
        Planner::new(
            &self.model,
            &self.terrain,
            self.gait.planner.clone(),
            self.gait.press_m,
            self.gait.max_joint_acc_rad_s2,
            self.gait.settle_s,
            self.gait.slide_speed_m_s,
            self.gait
                .roll_speed_m_s
                .unwrap_or(self.gait.slide_speed_m_s),
            self.track_y,
        )
    }

    /// Each track's measured tip and wrist (world), from the measured joint angles and body.
    fn measured_tracks(&self) -> ([Vector3<f64>; 4], [Vector3<f64>; 4]) {
        let s = self.r.sim.state();
        let iso = body_iso(s);
        let mut tips = [Vector3::zeros(); 4];
        let mut wrists = [Vector3::zeros(); 4];
        for leg in 0..4 {
            let (wrist, tip, _) = self.model.leg_segments(leg, &iso, &leg_q(&s.q, leg))[2];
            tips[leg] = tip;
            wrists[leg] = wrist;
        }
        (tips, wrists)
    }

    /// The measured stance, snapped to the planner's placements.
    pub fn measured_stance(&self, planner: &Planner) -> Result<StanceNode> {
        let body = body_pose_of(self.r.sim.state());
        let (tips, wrists) = self.measured_tracks();
        let tilts = std::array::from_fn(|l| {
            let d = tips[l] - wrists[l];
            (-d.z).atan2(d.x.abs())
        });
        let q = &self.r.sim.state().q;
        let flipped = std::array::from_fn(|l| self.model.knee_flipped(l, q));
        planner
            .stance_from(tips.map(|t| t.x), tilts, flipped, body)
            .map_err(|m| Error::gait("climb", format!("the measured stance: {m}")))
    }

    /// Whether the tracks are where the plan put them (within `replan_track_m`); else which
    /// one is not.
    fn drift(&self, plan: &StanceNode) -> Option<String> {
        let (tips, _) = self.measured_tracks();
        let tol = self.gait.planner.replan_track_m;
        (0..4).find_map(|l| {
            let d = tips[l] - plan.place[l].tip;
            (d.x.abs() > tol || d.z.abs() > tol).then(|| {
                format!(
                    "track {} is {:.3} m off its plan along x, {:.3} m in z",
                    LEG_NAMES[l], d.x, d.z
                )
            })
        })
    }

    fn execute(&mut self, motion: &Motion) -> Result<()> {
        let settle = self.gait.settle_s;
        match motion {
            Motion::Step { leg, shift, swing } => {
                self.r.clock.leg = Some(*leg);
                self.r.clock.loops += 1;
                self.r.move_joints(shift, settle)?;
                self.r.move_through(swing, settle)?;
            }
            Motion::Slide { leg, dx, end } => {
                let speed = self.gait.slide_speed_m_s;
                let mut dxs = [0.0; 4];
                dxs[*leg] = *dx;
                self.drive(dxs, *end, speed)?;
            }
            Motion::Shift { path, .. } => {
                self.r.move_through(path, settle)?;
            }
            Motion::Roll { dx } => {
                let speed = self
                    .gait
                    .roll_speed_m_s
                    .unwrap_or(self.gait.slide_speed_m_s);
                let end = self.r.targets;
                self.drive([*dx; 4], end, speed)?;
            }
        }
        Ok(())
    }

    /// Drive each belt `dxs[leg]` (smoothstep in time) while the joints go to `end`.
    fn drive(&mut self, dxs: [f64; 4], end: [f64; N_JOINTS], speed: f64) -> Result<()> {
        let dist = dxs.iter().fold(0.0f64, |m, d| m.max(d.abs()));
        if dist < 1e-4 {
            return Ok(());
        }
        let dur = SMOOTHSTEP_PEAK * dist / speed;
        let start = self.r.targets;
        let s = move |t: f64| smoothstep(t, dur);
        let targets_at = |t: f64, out: &mut [f64]| {
            let w = s(t).0;
            for (j, o) in out.iter_mut().enumerate() {
                *o = start[j] + w * (end[j] - start[j]);
            }
        };
        let speeds_at = |t: f64, _: &crate::physics::sim::State| dxs.map(|d| d * s(t).1);
        self.r.drive(dur, targets_at, &speeds_at, &end)?;
        self.r.hold(self.gait.settle_s)?;
        Ok(())
    }

    /// A plan from the measured stance to the goal, without carrying it out: through the
    /// stance `via` when one is set and not yet reached (two searches, their motions in turn).
    pub fn plan(&self) -> Result<Plan> {
        let planner = self.planner();
        let start = self.measured_stance(&planner)?;
        let fail =
            |e: crate::locomotion::planner::search::NoPlan| Error::gait("climb", e.to_string());
        let Some(via) = self.via.filter(|v| !v.reached(&start)) else {
            return planner.plan(&start, &self.goal).map_err(fail);
        };
        let first = planner.plan_to_stance(&start, &via).map_err(fail)?;
        let middle = first.edges.last().map_or(start.clone(), |e| e.to.clone());
        let second = planner.plan(&middle, &self.goal).map_err(fail)?;
        let mut edges = first.edges;
        edges.extend(second.edges);
        Ok(Plan {
            start,
            edges,
            predicted_j: first.predicted_j + second.predicted_j,
            duration_s: first.duration_s + second.duration_s,
            expansions: first.expansions + second.expansions,
            planning_s: first.planning_s + second.planning_s,
        })
    }

    /// Plan from the measured stance and carry the plan out, re-planning when the robot
    /// drifts from it, until every track rests on the goal level. A plan that does not exist
    /// is an error naming the stance it could not leave and why.
    pub fn climb(&mut self) -> Result<()> {
        let mut replans = 0;
        loop {
            let plan: Plan = self.plan()?;
            self.stats.plans += 1;
            self.stats.planning_s += plan.planning_s;
            self.stats.expansions += plan.expansions;
            let mut drifted = false;
            for (i, e) in plan.edges.iter().enumerate() {
                let (e0, t0) = {
                    let st = self.r.sim.state();
                    (st.energy.total_j, st.time_s)
                };
                let margin_before = std::mem::replace(&mut self.r.min_margin_m, f64::INFINITY);
                self.execute(&e.motion)?;
                let min_margin_m = self.r.min_margin_m;
                self.r.min_margin_m = margin_before.min(min_margin_m);
                let st = self.r.sim.state();
                self.stats.records.push(MotionRecord {
                    motion: e.motion.describe(),
                    predicted_j: e.energy_j,
                    measured_j: st.energy.total_j - e0,
                    predicted_s: e.duration_s,
                    measured_s: st.time_s - t0,
                    min_margin_m,
                });
                self.stats.predicted_j += e.energy_j;
                self.stats.motions += 1;
                self.stats.log.push(e.motion.describe());
                if i + 1 < plan.edges.len() {
                    if let Some(why) = self.drift(&e.to) {
                        replans += 1;
                        if replans > self.gait.planner.max_replans {
                            return Err(Error::gait(
                                "climb",
                                format!(
                                    "drifted from the plan {replans} times (last: {why}); \
                                     re-plans allowed: {}",
                                    self.gait.planner.max_replans
                                ),
                            ));
                        }
                        self.stats.log.push(format!("re-plan: {why}"));
                        drifted = true;
                        break;
                    }
                }
            }
            if !drifted {
                return Ok(());
            }
        }
    }

    /// Whether every track rests on the goal level now (measured).
    pub fn at_goal(&self) -> bool {
        self.off_goal().is_none()
    }

    /// The first track not resting on the goal level now (measured), described: a track
    /// rests where its underside comes nearest the terrain under it (it may overhang lower
    /// ground, as a rear track does with its tip past the edge behind it).
    pub fn off_goal(&self) -> Option<String> {
        let (tips, wrists) = self.measured_tracks();
        let r = self.model.track_r;
        (0..4).find_map(|l| {
            let (gap, at, h) = (0..=20)
                .map(|i| {
                    let p = wrists[l] + (tips[l] - wrists[l]) * (i as f64 / 20.0);
                    let h = self.terrain.height_at(p.x, p.y);
                    (p.z - r - h, p.x, h)
                })
                .fold(
                    (f64::INFINITY, 0.0, 0.0),
                    |a, b| if b.0 < a.0 { b } else { a },
                );
            let on = (h - self.goal.level).abs() < 0.01 && gap < 0.03;
            (!on).then(|| {
                format!(
                    "track {} comes nearest the ground at x {at:.3}, {gap:.3} m above level \
                     {h:.3} (the goal level is {:.3})",
                    LEG_NAMES[l], self.goal.level
                )
            })
        })
    }

    /// Let `hook` carry out every control step.
    pub fn set_hook(&mut self, hook: Box<dyn StepHook + 'a>) {
        self.r.hook = Some(hook);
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
