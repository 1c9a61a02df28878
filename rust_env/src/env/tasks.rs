//! The three tasks: how an episode is built, observed, rewarded and ended.
//!
//! Each runs in its environment's coroutine (see [`super::worker`]): [`episode`] builds the
//! simulation from the reset seed, answers the reset with the first observation, and then
//! serves one action per step until a reset or close interrupts it.

use std::f64::consts::TAU;

use nalgebra::{Quaternion, UnitQuaternion, Vector3};

use super::config::{EnvConfig, EnvFiles, Task};
use super::worker::Ctx;
use super::{Info, StepOut};
use crate::error::{Error, Result};
use crate::locomotion::climb::{Climber, SETTLE_STEPS, START_BEFORE_RISER_M};
use crate::locomotion::gait::Gait;
use crate::locomotion::mode_switch::WalkingEnergyTable;
use crate::locomotion::params::GaitParams;
use crate::locomotion::rolling::{RollController, RollParams};
use crate::locomotion::stance::{GaitClock, MoveRunner, StepHook};
use crate::physics::config::SimConfig;
use crate::physics::sim::{EnergyState, Simulation, State, N_JOINTS, N_TRACKS};
use crate::physics::terrain::{StairsSpec, TerrainKind};
use crate::robot::config::RobotConfig;
use crate::robot::energy::SlidingEnergyWindow;
use crate::robot::kinematics::{CRICKET_LOWER, CRICKET_UPPER};

/// How far below the top level a track's contact may be and still count as on top (m): the
/// tracks sag into the contact solver by a few millimetres.
const ON_TOP_TOLERANCE_M: f64 = 0.02;

/// The gait parameters `CricketGaitTune-v0` sets, in action order.
pub const GAIT_TUNE_PARAMS: [&str; 4] = [
    "stride_m",
    "clearance_m",
    "lift_margin_m",
    "max_joint_acc_rad_s2",
];

/// An action space.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ActionSpace {
    /// `Box(-1, 1, (n,))`.
    Box(usize),
    /// `Discrete(n)`: one integer.
    Discrete(usize),
}

impl ActionSpace {
    /// Numbers per action.
    pub fn dim(&self) -> usize {
        match *self {
            ActionSpace::Box(n) => n,
            ActionSpace::Discrete(_) => 1,
        }
    }
}

/// Observation size and action space of a task, from a probe simulation.
pub(crate) struct Probe {
    pub obs_dim: usize,
    pub action: ActionSpace,
    /// Simulated seconds per step (NaN for the gait-tuning task, whose loops vary).
    pub step_s: f64,
}

/// Build one episode's simulation (checks every config) and size the spaces.
pub(crate) fn probe(task: Task, cfg: &EnvConfig, files: &EnvFiles) -> Result<Probe> {
    let setup = build(task, cfg, files, 0)?;
    let n_scan = setup.sim.state().height_scan.len();
    let dt = setup.sim.sim_config().control_period_s();
    Ok(Probe {
        obs_dim: obs_names(task, n_scan).len(),
        action: match task {
            Task::Stairs => ActionSpace::Box(N_JOINTS + N_TRACKS),
            Task::GaitTune => ActionSpace::Box(GAIT_TUNE_PARAMS.len()),
            Task::ModeSwitch => ActionSpace::Discrete(2),
        },
        step_s: match task {
            Task::Stairs => dt,
            Task::GaitTune => f64::NAN,
            Task::ModeSwitch => ((cfg.decision_period_s / dt).round()).max(1.0) * dt,
        },
    })
}

/// The name of every observation entry of `task`, in order.
pub fn obs_names(task: Task, n_scan: usize) -> Vec<String> {
    let mut v: Vec<String> = Vec::new();
    let mut names = |prefix: &str, n: usize| (0..n).for_each(|i| v.push(format!("{prefix}_{i}")));
    let fixed = |v: &mut Vec<String>, list: &[&str]| v.extend(list.iter().map(|s| s.to_string()));
    match task {
        Task::Stairs => {
            names("q", N_JOINTS);
            names("qd", N_JOINTS);
            names("track_speed", N_TRACKS);
            fixed(&mut v, &["gravity_x", "gravity_y", "gravity_z"]);
            fixed(
                &mut v,
                &[
                    "vel_x", "vel_y", "vel_z", "angvel_x", "angvel_y", "angvel_z",
                ],
            );
            fixed(&mut v, &["height_above_terrain", "phase_sin", "phase_cos"]);
            (0..N_TRACKS).for_each(|i| v.push(format!("contact_{i}")));
            fixed(&mut v, &["stability_margin"]);
        }
        Task::GaitTune => {
            fixed(&mut v, &["rise_ht"]);
            (0..4).for_each(|i| v.push(format!("next_leg_{i}")));
            (0..4).for_each(|i| v.push(format!("on_top_{i}")));
            fixed(&mut v, &["gravity_x", "gravity_y", "gravity_z"]);
            fixed(
                &mut v,
                &["body_z_above_floor", "body_x_to_riser", "stability_margin"],
            );
            v.extend(GAIT_TUNE_PARAMS.iter().map(|p| format!("param_{p}")));
        }
        Task::ModeSwitch => {
            fixed(&mut v, &["rolling_energy_per_m", "walking_energy_per_m"]);
            fixed(&mut v, &["mode", "time_in_mode"]);
            fixed(&mut v, &["gravity_x", "gravity_y", "gravity_z"]);
            fixed(&mut v, &["forward_speed", "stability_margin"]);
        }
    }
    (0..n_scan).for_each(|i| v.push(format!("scan_{i}")));
    v
}

/// One episode's simulation and what it was drawn with.
struct Setup {
    sim: Simulation,
    gait: GaitParams,
    rise_ht: f64,
}

fn build(task: Task, cfg: &EnvConfig, files: &EnvFiles, seed: u64) -> Result<Setup> {
    let draw = cfg.draw(seed);
    let (rise_ht, s, course_seed) = (draw.rise_ht, draw.scales, draw.course_seed);
    let tweak = |robot: &mut RobotConfig, sim: &mut SimConfig| {
        crate::locomotion::climb::scale_robot(robot, sim, s.mass, s.friction, s.motor)
    };
    let (mut sim, gait) = match task {
        Task::Stairs | Task::GaitTune => {
            let stairs = StairsSpec {
                rise_ht,
                tread_m: cfg.tread_m,
                n_steps: cfg.n_steps,
                friction: cfg.friction,
                ..StairsSpec::default()
            };
            files.climb.stairs_setup(stairs, tweak)?
        }
        Task::ModeSwitch => {
            let mut robot = files.climb.robot.clone();
            let gait = files.climb.gait.clone();
            let mut sc = files.climb.sim.clone();
            let mut spec = cfg.course.clone();
            spec.friction = cfg.friction;
            sc.terrain = TerrainKind::Course {
                spec,
                seed: course_seed,
            };
            sc.start_xy_m = [0.0, 0.0];
            tweak(&mut robot, &mut sc);
            (
                Simulation::with_urdf(robot, sc, files.climb.urdf.clone())?,
                gait,
            )
        }
    };
    sim.reset(seed, None)?;
    sim.set_actuator_log(cfg.log_actuators);
    Ok(Setup { sim, gait, rise_ht })
}

/// Run one episode on the worker; returns when a reset or close interrupts it.
pub(crate) fn episode(ctx: &mut Ctx<'_>, seed: u64) -> Result<()> {
    let setup = build(ctx.task, &ctx.cfg, &ctx.files, seed)?;
    match ctx.task {
        Task::Stairs => stairs_episode(ctx, setup),
        Task::GaitTune => gait_tune_episode(ctx, setup),
        Task::ModeSwitch => mode_switch_episode(ctx, setup),
    }
}

/// Hold the start posture for [`SETTLE_STEPS`] so that the robot rests on the ground.
fn settle(sim: &mut Simulation) -> Result<()> {
    let q0 = sim.state().q_target;
    for _ in 0..SETTLE_STEPS {
        sim.step(&q0, &[0.0; N_TRACKS])?;
    }
    Ok(())
}

fn body_rot(s: &State) -> UnitQuaternion<f64> {
    let [w, x, y, z] = s.body_quat;
    UnitQuaternion::from_quaternion(Quaternion::new(w, x, y, z))
}

/// How an episode ended.
#[derive(Clone, Debug, PartialEq)]
enum End {
    Success,
    /// Tipping, body contact, a blow-up, a gait failure or a time-out: the reason.
    Failure(String),
}

/// Energy, distance and the end conditions of one episode, counted from its first
/// observation (after the settling steps).
struct Tracker {
    e0: EnergyState,
    t0: f64,
    x0: f64,
    x_prev: f64,
    floor_z: f64,
    top_z: f64,
    rise_ht: f64,
    /// Success is all four tracks on the top level (stairs) or the body past this x (course).
    goal_x: Option<f64>,
    max_tilt: f64,
    end_on_body_contact: bool,
    min_margin: f64,
    end: Option<End>,
    /// A failure the next [`Tracker::check`] reports whatever the state (the gait gave up).
    fail_next: Option<String>,
    log: bool,
}

impl Tracker {
    fn new(sim: &Simulation, cfg: &EnvConfig, rise_ht: f64, goal_x: Option<f64>) -> Tracker {
        let s = sim.state();
        Tracker {
            e0: s.energy.clone(),
            t0: s.time_s,
            x0: s.body_pos[0],
            x_prev: s.body_pos[0],
            floor_z: sim.terrain().height_at(s.body_pos[0], s.body_pos[1]),
            top_z: sim.terrain().top_z_m,
            rise_ht,
            goal_x,
            max_tilt: cfg.max_tilt_rad,
            end_on_body_contact: cfg.terminate_on_body_contact,
            min_margin: f64::INFINITY,
            end: None,
            fail_next: None,
            log: cfg.log_actuators,
        }
    }

    /// `leg`'s track rests on the top level: every contact of it is within
    /// [`ON_TOP_TOLERANCE_M`] of the top, or within half the rise on a lower step (so that
    /// a track on the floor below never counts).
    fn on_top(&self, s: &State, leg: usize) -> bool {
        let tolerance = ON_TOP_TOLERANCE_M.min(0.5 * (self.top_z - self.floor_z));
        s.track_contact[leg]
            && s.contact_points
                .iter()
                .zip(&s.contact_legs)
                .filter(|(_, &l)| l == leg)
                .all(|(p, _)| p[2] > self.top_z - tolerance)
    }

    /// After a step: did the episode end, and how?
    fn check(&mut self, s: &State) -> Option<End> {
        self.min_margin = self.min_margin.min(s.stability_margin_m);
        let end = if let Some(w) = self.fail_next.take() {
            Some(End::Failure(w))
        } else if let Some(t) = &s.termination {
            Some(End::Failure(t.kind().to_string()))
        } else if (-s.gravity_body[2]).clamp(-1.0, 1.0).acos() > self.max_tilt {
            Some(End::Failure("tipped".into()))
        } else if s.body_contact && self.end_on_body_contact {
            Some(End::Failure("body_contact".into()))
        } else if match self.goal_x {
            Some(g) => s.body_pos[0] > g,
            None => self.top_z > self.floor_z && (0..4).all(|l| self.on_top(s, l)),
        } {
            Some(End::Success)
        } else {
            None
        };
        if end.is_some() && self.end.is_none() {
            self.end = end.clone();
        }
        end
    }

    fn fail(&mut self, why: impl Into<String>) {
        if self.end.is_none() {
            self.end = Some(End::Failure(why.into()));
        }
    }

    /// The energy keys every task reports.
    fn energy_info(&self, s: &State) -> Info {
        let e = &s.energy;
        let energy_j = e.total_j - self.e0.total_j;
        let distance_m = e.distance_m - self.e0.distance_m;
        Info {
            values: vec![
                ("energy_j", energy_j),
                ("energy_mech_j", e.mech_j - self.e0.mech_j),
                ("energy_heat_j", e.heat_j - self.e0.heat_j),
                ("step_energy_j", e.step_j),
                ("distance_m", distance_m),
                ("energy_per_m", per_m(energy_j, distance_m)),
                ("progress_m", s.body_pos[0] - self.x_start()),
                ("stability_margin_m", s.stability_margin_m),
                ("min_stability_margin_m", self.min_margin),
                ("time_s", s.time_s - self.t0),
                ("rise_ht", self.rise_ht),
                ("body_x_m", s.body_pos[0]),
                ("body_z_m", s.body_pos[2]),
            ],
            flags: vec![
                ("success", self.end == Some(End::Success)),
                ("body_contact", s.body_contact),
            ],
            text: vec![(
                "termination",
                match &self.end {
                    Some(End::Failure(w)) => Some(w.clone()),
                    Some(End::Success) => Some("success".into()),
                    None => None,
                },
            )],
            actuator_log: self.log.then(|| s.actuator_log.clone()),
        }
    }

    fn x_start(&self) -> f64 {
        self.x0
    }
}

/// Energy per metre (eq. 8) for the info dicts: infinite when energy was spent without
/// moving, 0 when neither happened (never NaN, so that infos compare equal).
fn per_m(energy_j: f64, distance_m: f64) -> f64 {
    if distance_m > 0.0 {
        energy_j / distance_m
    } else if energy_j > 0.0 {
        f64::INFINITY
    } else {
        0.0
    }
}

fn scan_rel(s: &State) -> impl Iterator<Item = f32> + '_ {
    let z = s.body_pos[2];
    s.height_scan.iter().map(move |h| (h - z) as f32)
}

fn clip_margin(m: f64) -> f32 {
    m.clamp(-0.5, 0.5) as f32
}

// ---------------------------------------------------------------------------------------
// CricketStairs-v0
// ---------------------------------------------------------------------------------------

fn stairs_obs(s: &State, phase: f64) -> Vec<f32> {
    let rot = body_rot(s);
    let v = rot.inverse() * Vector3::from(s.body_linvel);
    let w = rot.inverse() * Vector3::from(s.body_angvel);
    let mut o = Vec::with_capacity(64 + s.height_scan.len());
    o.extend(s.q.iter().map(|&x| x as f32));
    o.extend(s.qd.iter().map(|&x| x.clamp(-50.0, 50.0) as f32));
    o.extend(s.track_speed.iter().map(|&x| x as f32));
    o.extend(s.gravity_body.iter().map(|&x| x as f32));
    o.extend(
        v.iter()
            .chain(w.iter())
            .map(|&x| x.clamp(-50.0, 50.0) as f32),
    );
    o.push(s.height_above_terrain_m.clamp(-1.0, 2.0) as f32);
    o.push(phase.sin() as f32);
    o.push(phase.cos() as f32);
    o.extend(s.track_contact.iter().map(|&c| f32::from(u8::from(c))));
    o.push(clip_margin(s.stability_margin_m));
    o.extend(scan_rel(s));
    o
}

/// The gait phase angle: which of the cycle's four movement loops (FR, FL, RL, RR) runs and
/// how far its current move is.
fn clock_phase(c: &GaitClock) -> f64 {
    let slot = match c.leg {
        Some(1) | None => 0.0,
        Some(0) => 1.0,
        Some(2) => 2.0,
        _ => 3.0,
    };
    TAU * (slot + c.move_fraction.clamp(0.0, 1.0)) / 4.0
}

/// One control step of the stairs task with final targets `q`, `v`.
fn stairs_step(
    cfg: &EnvConfig,
    tr: &mut Tracker,
    sim: &mut Simulation,
    q: &[f64; N_JOINTS],
    v: &[f64; N_TRACKS],
    phase: f64,
    gait_phase: u8,
) -> Result<StepOut> {
    let s = sim.step(q, v)?;
    let end = tr.check(s);
    let w = &cfg.reward;
    let progress = w.progress_per_m * (s.body_pos[0] - tr.x_prev);
    tr.x_prev = s.body_pos[0];
    let energy = -w.energy_per_j * s.energy.step_j;
    let m = s.stability_margin_m;
    let stability = w.stability
        * if m.is_finite() {
            (m / w.stability_clip_m).clamp(-1.0, 1.0)
        } else {
            -1.0
        };
    let (fall, success) = match &end {
        Some(End::Failure(_)) => (-w.fall_penalty, 0.0),
        Some(End::Success) => (0.0, w.success_bonus),
        None => (0.0, 0.0),
    };
    let mut info = tr.energy_info(s);
    info.values.extend([
        ("reward_progress", progress),
        ("reward_energy", energy),
        ("reward_stability", stability),
        ("reward_fall", fall),
        ("reward_success", success),
        ("phase", f64::from(gait_phase)),
    ]);
    Ok(StepOut {
        obs: stairs_obs(s, phase),
        reward: progress + energy + stability + fall + success,
        terminated: end.is_some(),
        info,
        ..StepOut::default()
    })
}

/// Residual mode: the gait's targets plus the agent's offsets, one control step each.
struct ResidualHook<'c, 'y> {
    ctx: &'c mut Ctx<'y>,
    tr: &'c mut Tracker,
}

fn residual_targets(
    cfg: &EnvConfig,
    q: &[f64; N_JOINTS],
    v: &[f64; N_TRACKS],
    a: &[f64],
) -> ([f64; N_JOINTS], [f64; N_TRACKS]) {
    let qt = std::array::from_fn(|i| q[i] + cfg.residual_scale_rad * a[i]);
    let vt = std::array::from_fn(|i| v[i] + cfg.track_residual_scale_m_s * a[N_JOINTS + i]);
    (qt, vt)
}

impl StepHook for ResidualHook<'_, '_> {
    fn step(
        &mut self,
        sim: &mut Simulation,
        q: &[f64; N_JOINTS],
        speeds: &[f64; N_TRACKS],
        clock: &GaitClock,
    ) -> Result<()> {
        let a = self.ctx.next_action(sim)?;
        let (qt, vt) = residual_targets(&self.ctx.cfg, q, speeds, &a);
        let out = stairs_step(
            &self.ctx.cfg,
            self.tr,
            sim,
            &qt,
            &vt,
            clock_phase(clock),
            clock.phase,
        )?;
        let ended = out.terminated;
        self.ctx.reply(out);
        if ended {
            return Err(Error::Interrupted("episode ended".into()));
        }
        Ok(())
    }
}

fn stairs_episode(ctx: &mut Ctx<'_>, setup: Setup) -> Result<()> {
    let Setup {
        mut sim,
        gait,
        rise_ht,
    } = setup;
    settle(&mut sim)?;
    let mut tr = Tracker::new(&sim, &ctx.cfg, rise_ht, None);
    ctx.time_origin_s = tr.t0;
    let s = sim.state();
    let mut first = StepOut {
        obs: stairs_obs(s, 0.0),
        info: tr.energy_info(s),
        ..StepOut::default()
    };
    first.info.values.push(("phase", 0.0));
    ctx.reply(first);
    let cfg = ctx.cfg.clone();
    // The reference the agent's action is added to after the gait has stopped (or in
    // absolute mode: the joint-range centres).
    let (q_ref, gait_failure) = if cfg.residual {
        let mut c = Climber::new(&mut sim, gait)?;
        c.set_hook(Box::new(ResidualHook { ctx, tr: &mut tr }));
        let r = c.climb(cfg.max_cycles);
        let q_last = c.runner().targets;
        drop(c);
        match r {
            Err(Error::Interrupted(_)) if tr.end.is_none() => return Ok(()),
            Err(Error::Interrupted(_)) => return ctx.serve_ended(&sim),
            Err(e) => (q_last, Some(e.to_string())),
            Ok(_) => (q_last, None),
        }
    } else {
        (std::array::from_fn(|_| 0.0), None)
    };
    let (lo, hi): ([f64; N_JOINTS], [f64; N_JOINTS]) = (
        std::array::from_fn(|i| CRICKET_LOWER[i % 4]),
        std::array::from_fn(|i| CRICKET_UPPER[i % 4]),
    );
    let period = (cfg.phase_period_s / sim.sim_config().control_period_s()).max(1.0);
    let mut k = 0u64;
    loop {
        let a = ctx.next_action(&sim)?;
        let (q, v) = if cfg.residual {
            residual_targets(&cfg, &q_ref, &[0.0; N_TRACKS], &a)
        } else {
            (
                std::array::from_fn(|i| 0.5 * (lo[i] + hi[i]) + 0.5 * (hi[i] - lo[i]) * a[i]),
                std::array::from_fn(|i| cfg.max_track_speed_m_s * a[N_JOINTS + i]),
            )
        };
        k += 1;
        let phase = if cfg.residual {
            0.0
        } else {
            TAU * (k as f64 / period).fract()
        };
        if gait_failure.is_some() && cfg.terminate_on_gait_failure {
            // The gait gave up: nothing is left to add a residual to.
            tr.fail_next = Some("gait_failure".into());
        }
        let mut out = stairs_step(&cfg, &mut tr, &mut sim, &q, &v, phase, 0)?;
        if let Some(g) = &gait_failure {
            out.info.text.push(("gait_failure", Some(g.clone())));
        }
        let ended = out.terminated;
        ctx.reply(out);
        if ended {
            return ctx.serve_ended(&sim);
        }
    }
}

// ---------------------------------------------------------------------------------------
// CricketGaitTune-v0
// ---------------------------------------------------------------------------------------

/// Action `a` in [-1, 1] to a value: 0 is `base`, −1 `lo`, +1 `hi` (piecewise linear), so
/// the zero action runs the scripted gait unchanged.
fn around(a: f64, base: f64, [lo, hi]: [f64; 2]) -> f64 {
    let base = base.clamp(lo, hi);
    if a >= 0.0 {
        base + a * (hi - base)
    } else {
        base + a * (base - lo)
    }
}

fn tune_values(p: &GaitParams) -> [f64; 4] {
    [
        p.stride_m,
        p.clearance_m,
        p.lift_margin_m,
        p.max_joint_acc_rad_s2,
    ]
}

fn tune_obs(tr: &Tracker, s: &State, leg: usize, p: &GaitParams, riser_x: f64) -> Vec<f32> {
    let mut o = vec![tr.rise_ht as f32];
    o.extend((0..4).map(|l| f32::from(u8::from(l == leg))));
    o.extend((0..4).map(|l| f32::from(u8::from(tr.on_top(s, l)))));
    o.extend(s.gravity_body.iter().map(|&x| x as f32));
    o.push((s.body_pos[2] - tr.floor_z) as f32);
    o.push((riser_x - s.body_pos[0]) as f32);
    o.push(clip_margin(s.stability_margin_m));
    o.extend(tune_values(p).iter().map(|&x| x as f32));
    o.extend(scan_rel(s));
    o
}

/// Gait tuning: the agent sets the parameters of every movement loop.
struct TuneHook<'c, 'y> {
    ctx: &'c mut Ctx<'y>,
    tr: &'c mut Tracker,
    base: GaitParams,
    riser_x: f64,
    /// No loop has started yet: the first loop start answers the reset.
    first: bool,
    loop_e0: f64,
    loop_x0: f64,
    loop_t0: f64,
}

impl TuneHook<'_, '_> {
    /// The finished loop's energy (J), forward progress (m) and reward.
    fn loop_result(&self, s: &State) -> (f64, f64, f64) {
        let e = s.energy.total_j - self.loop_e0;
        let dx = s.body_pos[0] - self.loop_x0;
        let c = &self.ctx.cfg.efficiency;
        let per_m = e / dx.max(c.min_distance_m);
        (e, dx, -c.energy_per_m_scale * per_m)
    }

    fn out(&self, s: &State, leg: usize, p: &GaitParams, reward: f64, ended: bool) -> StepOut {
        let (e, dx, r) = self.loop_result(s);
        let mut info = self.tr.energy_info(s);
        info.values.extend([
            ("loop_energy_j", e),
            ("loop_progress_m", dx),
            (
                "loop_energy_per_m",
                e / dx.max(self.ctx.cfg.efficiency.min_distance_m),
            ),
            ("reward_efficiency", r),
            ("reward_terminal", reward - r),
        ]);
        for (name, v) in GAIT_TUNE_PARAMS.iter().zip(tune_values(p)) {
            info.values.push((name, v));
        }
        StepOut {
            obs: tune_obs(self.tr, s, leg, p, self.riser_x),
            reward,
            terminated: ended,
            info,
            ..StepOut::default()
        }
    }

    fn start_loop(&mut self, s: &State) {
        self.loop_e0 = s.energy.total_j;
        self.loop_x0 = s.body_pos[0];
        self.loop_t0 = s.time_s;
    }
}

impl StepHook for TuneHook<'_, '_> {
    fn step(
        &mut self,
        sim: &mut Simulation,
        q: &[f64; N_JOINTS],
        speeds: &[f64; N_TRACKS],
        _clock: &GaitClock,
    ) -> Result<()> {
        let s = sim.step(q, speeds)?;
        if self.tr.check(s).is_some() {
            return Err(Error::Interrupted("episode ended".into()));
        }
        if s.time_s - self.loop_t0 > self.ctx.cfg.max_loop_s {
            self.tr.fail(format!(
                "a movement loop took longer than max_loop_s = {} s",
                self.ctx.cfg.max_loop_s
            ));
            return Err(Error::Interrupted("episode ended".into()));
        }
        Ok(())
    }

    fn loop_start(&mut self, sim: &Simulation, leg: usize, params: &mut GaitParams) -> Result<()> {
        let s = sim.state();
        // The first loop start answers the reset (reward 0); later ones end a loop.
        let reward = if self.first {
            0.0
        } else {
            self.loop_result(s).2
        };
        self.first = false;
        let out = self.out(s, leg, params, reward, false);
        self.ctx.reply(out);
        let a = self.ctx.next_action(sim)?;
        let b = &self.ctx.cfg.gait_bounds;
        let base = tune_values(&self.base);
        params.stride_m = around(a[0], base[0], b.stride_m);
        params.clearance_m = around(a[1], base[1], b.clearance_m);
        params.lift_margin_m = around(a[2], base[2], b.lift_margin_m);
        params.max_joint_acc_rad_s2 = around(a[3], base[3], b.max_joint_acc_rad_s2);
        self.start_loop(s);
        Ok(())
    }
}

fn gait_tune_episode(ctx: &mut Ctx<'_>, setup: Setup) -> Result<()> {
    let Setup {
        mut sim,
        gait,
        rise_ht,
    } = setup;
    settle(&mut sim)?;
    let mut tr = Tracker::new(&sim, &ctx.cfg, rise_ht, None);
    ctx.time_origin_s = tr.t0;
    let riser_x = sim
        .terrain()
        .obstacles
        .first()
        .map_or(sim.state().body_pos[0], |o| o.x_start_m);
    let cfg = ctx.cfg.clone();
    let mut hook = TuneHook {
        ctx,
        tr: &mut tr,
        base: gait.clone(),
        riser_x,
        first: true,
        loop_e0: 0.0,
        loop_x0: 0.0,
        loop_t0: 0.0,
    };
    let mut c = Climber::new(&mut sim, gait)?;
    hook.start_loop(c.runner().sim.state());
    // The climber borrows the hook for the climb; its bookkeeping is read afterwards.
    c.set_hook(Box::new(HookRef(&mut hook)));
    let r = c.climb(cfg.max_cycles);
    let params = c.params().clone();
    drop(c);
    let s = sim.state();
    // Why the scripted gait gave up, if it did (`info["gait_failure"]`).
    let mut gait_failure = None;
    match r {
        Err(Error::Interrupted(_)) if hook.tr.end.is_none() => return Ok(()),
        Err(Error::Interrupted(_)) => {}
        Err(e) => {
            hook.tr.fail("gait_failure");
            gait_failure = Some(e.to_string());
        }
        Ok(_) => {
            if hook.tr.end.is_none() {
                hook.tr.end = Some(End::Success);
            }
        }
    }
    if hook.first {
        // The gait stopped before its first loop: answer the reset, then end at the step.
        hook.first = false;
        let out = hook.out(s, 0, &params, 0.0, false);
        hook.ctx.reply(out);
        hook.ctx.next_action(&sim)?;
    }
    let e = &cfg.efficiency;
    let (_, _, r_loop) = hook.loop_result(s);
    let terminal = match hook.tr.end {
        Some(End::Success) => e.success_bonus,
        _ => -e.failure_penalty,
    };
    let mut out = hook.out(s, 0, &params, r_loop + terminal, true);
    if let Some(g) = gait_failure {
        out.info.text.push(("gait_failure", Some(g)));
    }
    hook.ctx.reply(out);
    hook.ctx.serve_ended(&sim)
}

/// Lends a hook to a climber for one call.
struct HookRef<'h, H: StepHook>(&'h mut H);

impl<H: StepHook> StepHook for HookRef<'_, H> {
    fn step(
        &mut self,
        sim: &mut Simulation,
        q: &[f64; N_JOINTS],
        speeds: &[f64; N_TRACKS],
        clock: &GaitClock,
    ) -> Result<()> {
        self.0.step(sim, q, speeds, clock)
    }

    fn loop_start(&mut self, sim: &Simulation, leg: usize, params: &mut GaitParams) -> Result<()> {
        self.0.loop_start(sim, leg, params)
    }
}

// ---------------------------------------------------------------------------------------
// CricketModeSwitch-v0
// ---------------------------------------------------------------------------------------

/// Farthest a walk rolls back before climbing ([`back_off`]): a track length (0.22 m) past
/// the climb's start distance.
const BACK_OFF_MAX_M: f64 = 0.22 + START_BEFORE_RISER_M;

/// Height of the terrain under the body (m), from the body's height above it.
fn ground_under(s: &State) -> f64 {
    s.body_pos[2] - s.height_above_terrain_m
}

/// Roll (0) or walk (1).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    Roll,
    Walk,
}

/// The mode-switch episode between decisions: every control step, in either mode, goes
/// through [`Switcher::control_step`], which ends a decision period, answers the agent and
/// reads its next choice.
struct Switcher<'c, 'y> {
    ctx: &'c mut Ctx<'y>,
    tr: Tracker,
    table: WalkingEnergyTable,
    window: SlidingEnergyWindow,
    mode: Mode,
    /// What the agent chose for the period running now.
    want: Mode,
    mode_since_s: f64,
    period_steps: usize,
    /// Control period (s).
    dt: f64,
    steps: usize,
    period_e0: f64,
    period_d0: f64,
    switches: usize,
    walk_steps: usize,
    /// Why the walking mode's climb or walk gave up, once it has.
    gait_failure: Option<String>,
    /// The switch penalty owed by the running period (charged in its reward).
    switch_cost: f64,
    /// Whether the present walk has climbed its obstacle: all four tracks on the level the
    /// climb went up to and no rise left ahead (Fig. 7's "until the obstacle is cleared";
    /// reset at each change of mode).
    cleared: bool,
}

impl Switcher<'_, '_> {
    /// The highest rise in the scan ahead, above the terrain under the body (m).
    fn rise_ahead(&self, s: &State) -> f64 {
        let here = ground_under(s);
        s.height_scan
            .iter()
            .fold(0.0f64, |m, &h| m.max(h - here))
            .max(0.0)
    }

    /// E_R, the rolling energy per metre over the sliding window (0 until it has samples).
    fn e_r(&self) -> f64 {
        let e = self.window.energy_per_m();
        if e.is_nan() {
            0.0
        } else {
            e
        }
    }

    fn obs(&self, s: &State) -> Vec<f32> {
        let e_r = self.e_r();
        let e_w = self.table.predict(self.rise_ahead(s));
        let fwd = body_rot(s) * Vector3::x();
        let speed = Vector3::from(s.body_linvel).dot(&fwd);
        let mut o = vec![
            // J/m, scaled to order 1 (rolling on flat ground costs about 70 J/m).
            (e_r / 1000.0).min(20.0) as f32,
            (e_w / 1000.0).min(20.0) as f32,
            f32::from(u8::from(self.mode == Mode::Walk)),
            ((s.time_s - self.mode_since_s) / 10.0).min(10.0) as f32,
        ];
        o.extend(s.gravity_body.iter().map(|&x| x as f32));
        o.push(speed.clamp(-5.0, 5.0) as f32);
        o.push(clip_margin(s.stability_margin_m));
        o.extend(scan_rel(s));
        o
    }

    /// The running period's efficiency reward: minus its energy per metre, scaled.
    fn efficiency(&self, s: &State) -> f64 {
        let c = &self.ctx.cfg.efficiency;
        let e = s.energy.total_j - self.period_e0;
        let d = s.energy.distance_m - self.period_d0;
        -c.energy_per_m_scale * e / d.max(c.min_distance_m)
    }

    /// The answer to the agent: the efficiency reward plus `terminal` (bonus or penalty).
    fn out(&self, s: &State, terminal: f64, terminated: bool) -> StepOut {
        let efficiency = self.efficiency(s);
        let reward = efficiency + terminal - self.switch_cost;
        let rise = self.rise_ahead(s);
        let mut info = self.tr.energy_info(s);
        info.values.extend([
            ("period_energy_j", s.energy.total_j - self.period_e0),
            ("period_distance_m", s.energy.distance_m - self.period_d0),
            ("rolling_energy_per_m", self.e_r()),
            ("walking_energy_per_m", self.table.predict(rise)),
            ("rise_ahead_m", rise),
            ("mode", f64::from(u8::from(self.mode == Mode::Walk))),
            ("switches", self.switches as f64),
            ("walk_time_s", self.walk_steps as f64 * self.dt),
            ("obstacle_cleared", f64::from(u8::from(self.cleared))),
            ("reward_efficiency", efficiency),
            ("reward_terminal", terminal),
            // 0 - cost, not -cost: nothing charged reads 0.0, not -0.0.
            ("reward_switch", 0.0 - self.switch_cost),
        ]);
        if let Some(g) = &self.gait_failure {
            info.text.push(("gait_failure", Some(g.clone())));
        }
        StepOut {
            obs: self.obs(s),
            reward,
            terminated,
            info,
            ..StepOut::default()
        }
    }

    /// One control step in the current mode. Ends with [`Error::Interrupted`] when the
    /// episode ends or the agent chose the other mode.
    fn control_step(
        &mut self,
        sim: &mut Simulation,
        q: &[f64; N_JOINTS],
        v: &[f64; N_TRACKS],
    ) -> Result<()> {
        let s = sim.step(q, v)?;
        self.window
            .push(s.time_s, s.energy.total_j, s.energy.distance_m);
        self.steps += 1;
        self.walk_steps += usize::from(self.mode == Mode::Walk);
        let end = self.tr.check(s);
        if end.is_none() && self.steps < self.period_steps {
            return Ok(());
        }
        let c = &self.ctx.cfg.efficiency;
        let terminal = match &end {
            Some(End::Success) => c.success_bonus,
            Some(End::Failure(_)) => -c.failure_penalty,
            None => 0.0,
        };
        let out = self.out(s, terminal, end.is_some());
        self.ctx.reply(out);
        if end.is_some() {
            return Err(Error::Interrupted("episode ended".into()));
        }
        self.period_e0 = s.energy.total_j;
        self.period_d0 = s.energy.distance_m;
        self.steps = 0;
        self.switch_cost = 0.0;
        let a = self.ctx.next_action(sim)?;
        self.want = if a[0] >= 0.5 { Mode::Walk } else { Mode::Roll };
        if self.want != self.mode {
            return Err(Error::Interrupted("mode switch".into()));
        }
        Ok(())
    }
}

impl StepHook for Switcher<'_, '_> {
    fn step(
        &mut self,
        sim: &mut Simulation,
        q: &[f64; N_JOINTS],
        speeds: &[f64; N_TRACKS],
        _clock: &GaitClock,
    ) -> Result<()> {
        self.control_step(sim, q, speeds)
    }
}

fn mode_switch_episode(ctx: &mut Ctx<'_>, setup: Setup) -> Result<()> {
    let Setup { mut sim, gait, .. } = setup;
    let roll = ctx.files.roll.clone();
    let table = ctx.files.walking_table.clone().ok_or_else(|| {
        Error::invalid(
            "walking_energy_table",
            "the mode switch was made without its table",
        )
    })?;
    settle(&mut sim)?;
    let cfg = ctx.cfg.clone();
    let goal = cfg.goal_fraction * sim.terrain().goal_x_m;
    let dt = sim.sim_config().control_period_s();
    let s = sim.state();
    let mut sw = Switcher {
        tr: Tracker::new(&sim, &cfg, 0.0, Some(goal)),
        table,
        window: SlidingEnergyWindow::new(cfg.energy_window_s)?,
        mode: Mode::Roll,
        want: Mode::Roll,
        mode_since_s: s.time_s,
        period_steps: ((cfg.decision_period_s / dt).round() as usize).max(1),
        dt,
        steps: 0,
        period_e0: s.energy.total_j,
        period_d0: s.energy.distance_m,
        switches: 0,
        walk_steps: 0,
        gait_failure: None,
        switch_cost: 0.0,
        cleared: false,
        ctx,
    };
    sw.ctx.time_origin_s = sw.tr.t0;
    let first = sw.out(sim.state(), 0.0, false);
    sw.ctx.reply(first);
    let a = sw.ctx.next_action(&sim)?;
    sw.want = if a[0] >= 0.5 { Mode::Walk } else { Mode::Roll };
    loop {
        if sw.want != sw.mode {
            sw.switches += 1;
            sw.switch_cost = cfg.efficiency.switch_penalty;
            sw.mode = sw.want;
            sw.mode_since_s = sim.state().time_s;
            sw.cleared = false;
            // E_R measures the mode now running, as `mode_switch.rs`'s does: after a walk
            // it is the rolling energy again, not the climb's.
            sw.window.clear();
        }
        let r = match sw.mode {
            Mode::Roll => roll_until_interrupted(&mut sw, &mut sim, &roll, cfg.roll_speed_m_s),
            Mode::Walk => {
                walk_until_interrupted(&mut sw, &mut sim, &gait, &roll, cfg.roll_speed_m_s)
            }
        };
        match r {
            Err(Error::Interrupted(_)) if sw.tr.end.is_some() => return sw.ctx.serve_ended(&sim),
            // A reset or close is waiting: the main loop handles it.
            Err(Error::Interrupted(_)) if sw.want == sw.mode => return Ok(()),
            Err(Error::Interrupted(_)) => continue,
            Err(e) => return Err(e),
            Ok(()) => unreachable!("the mode loops end only by interruption"),
        }
    }
}

fn roll_until_interrupted(
    sw: &mut Switcher<'_, '_>,
    sim: &mut Simulation,
    params: &RollParams,
    speed: f64,
) -> Result<()> {
    let mut rc = RollController::new(sim, params.clone(), speed)?;
    loop {
        let (q, v) = rc.targets(sim)?;
        sw.control_step(sim, &q, &v)?;
        rc.observe(sim.state());
    }
}

/// Before a walk: a roll that stalled with its front tracks dragged up onto a block (the
/// flippers mount about 1.3 h_t; at 1.5-2 h_t the front pair gets up, the rear pair cannot)
/// leaves the robot straddling the edge, where the scan ahead sees no rise and the climb
/// cannot start. Roll back, in the rolling posture, while a track contact ahead of the body
/// is higher than the lowest one (an up-edge straddled) or a riser is within
/// [`START_BEFORE_RISER_M`] ahead of the body; stop there, on a stall, or after
/// [`BACK_OFF_MAX_M`] (a staircase's lower steps are not given up).
fn back_off(
    sw: &mut Switcher<'_, '_>,
    sim: &mut Simulation,
    params: &RollParams,
    speed_m_s: f64,
    flat: f64,
) -> Result<()> {
    let clear = |s: &State, t: &crate::physics::terrain::Terrain| {
        let (x, y) = (s.body_pos[0], s.body_pos[1]);
        let lo = s
            .contact_points
            .iter()
            .fold(f64::INFINITY, |m, p| m.min(p[2]));
        let straddles = s
            .contact_points
            .iter()
            .any(|p| p[0] > x && p[2] > lo + flat);
        let near = t.max_height_between(x, x + START_BEFORE_RISER_M, y) > ground_under(s) + flat;
        !(straddles || near)
    };
    if clear(sim.state(), sim.terrain()) {
        return Ok(());
    }
    let x0 = sim.state().body_pos[0];
    let mut rc = RollController::new(sim, params.clone(), -speed_m_s)?;
    // Back off in the brace posture (tracks spread), the one the roll met the obstacle in.
    rc.brace(sim)?;
    let steps = (BACK_OFF_MAX_M / speed_m_s / sw.dt).ceil() as usize * 2;
    for _ in 0..steps {
        let (q, v) = rc.targets(sim)?;
        sw.control_step(sim, &q, &v)?;
        rc.observe(sim.state());
        let s = sim.state();
        if clear(s, sim.terrain()) || rc.stalled() || x0 - s.body_pos[0] > BACK_OFF_MAX_M {
            break;
        }
    }
    Ok(())
}

/// Walk: (rolling back first from a straddled edge, [`back_off`]) into the climbing
/// posture; then, while a rise is sensed ahead, the scripted climb toward the highest level
/// in the scan (rolling first, the joints still, to the stairs task's start distance from the
/// riser, [`Climber::roll_to_start`]), and on flat ground (a rise below the rule's
/// `min_rise_m`) the paper's movement loops, one stride per cycle ([`Gait::walk_cycle`]).
/// When a climb or a cycle fails, the episode ends as a failure (`gait_failure`) on the next
/// control step, as the stairs task's does (`terminate_on_gait_failure`; off, the robot holds
/// its posture: neither mode then moves it past the obstacle, and a walk measured in
/// progress never ends); so does a climb or cycle that does nothing (one it cannot start).
fn walk_until_interrupted(
    sw: &mut Switcher<'_, '_>,
    sim: &mut Simulation,
    gait: &GaitParams,
    roll: &RollParams,
    roll_speed_m_s: f64,
) -> Result<()> {
    let flat = crate::locomotion::mode_switch::ModeSwitchParams::default().min_rise_m;
    back_off(sw, sim, roll, roll_speed_m_s, flat)?;
    let q_walk = {
        let mut robot = sim.robot_config().clone();
        robot.initial_posture_fl = gait.climb_posture_fl;
        robot.initial_posture()
    };
    {
        let mut r = MoveRunner::new(sim, gait.max_joint_acc_rad_s2);
        r.hook = Some(Box::new(HookRef(&mut *sw)));
        r.move_joints(&q_walk, gait.settle_s)?;
    }
    let max_cycles = sw.ctx.cfg.max_cycles;
    let loops = Gait {
        params: gait.clone(),
    };
    let q_last = loop {
        let rise = sw.rise_ahead(sim.state());
        let t0 = sim.state().time_s;
        let (q, r) = if rise < flat {
            let mut r = MoveRunner::new(sim, gait.max_joint_acc_rad_s2);
            r.hook = Some(Box::new(HookRef(&mut *sw)));
            let out = loops.walk_cycle(&mut r);
            (r.targets, out)
        } else {
            let top = ground_under(sim.state()) + rise;
            let mut c = Climber::with_top(sim, gait.clone(), top)?;
            c.set_hook(Box::new(HookRef(&mut *sw)));
            // The posture was taken standing (after a roll), not spawned as the stairs
            // task's is: the tracks rest on the ground, and the climb starts from the stairs
            // task's distance to the riser.
            c.rest_on_terrain();
            let out = c
                .roll_to_start()
                .and_then(|()| c.climb(max_cycles))
                .map(|_| ());
            let done = out.is_ok() && c.at_goal();
            let targets = c.runner().targets;
            drop(c);
            // Cleared only with no rise left ahead: the climb goes up to the highest level
            // the scan saw, which on a staircase may be its first step; the next iteration
            // then climbs on (marking the first step cleared made the rule roll back off
            // it and climb it again until the time limit).
            sw.cleared |= done && sw.rise_ahead(sim.state()) < flat;
            (targets, out)
        };
        let why = match r {
            Err(e @ Error::Interrupted(_)) => return Err(e),
            // The obstacle is cleared and the walk is done (Fig. 7: "walk ... until the
            // obstacle is cleared"): hold the climb's stance until the agent switches. The
            // walking loops cannot start from that compact stance (measured: their first
            // lift refused, or a rear tip inside its joint-1 offset, within the decision
            // period that saw the climb end).
            Ok(()) if sw.cleared => break q,
            Ok(()) if sim.state().time_s > t0 => continue,
            Err(e) => e.to_string(),
            // Nothing done (a climb with nothing to do, a rise still ahead): it would do
            // nothing again.
            Ok(()) => format!("the walk did nothing with a rise of {rise:.3} m ahead"),
        };
        if sw.ctx.cfg.terminate_on_gait_failure {
            sw.tr.fail_next = Some("gait_failure".into());
        }
        sw.gait_failure = Some(why);
        break q;
    };
    loop {
        sw.control_step(sim, &q_last, &[0.0; N_TRACKS])?;
    }
}
