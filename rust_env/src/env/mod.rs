//! The reinforcement-learning environments behind `cricket_gym`'s Gymnasium classes.
//!
//! [`BatchEnv`] holds N environments of one task, each a coroutine ([`worker`]); one
//! [`BatchEnv::step`] hands the N actions to the calling thread and its helpers, which step
//! the simulations in parallel, and the results come back in order. A single Gymnasium
//! environment is a batch of one, so the vector environment matches N single environments
//! step for step. The tasks ([`tasks`]) build each episode's simulation, observation,
//! reward and termination; [`config`] reads `configs/env/`.

pub mod config;
mod tasks;
mod worker;

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

pub use config::{EnvConfig, EnvFiles, EpisodeDraw, Range, RobotScales, Task};
pub use tasks::{obs_names, ActionSpace, GAIT_TUNE_PARAMS};

use crate::error::{Error, Result};
use crate::physics::sim::Simulation;
use crate::physics::terrain::TerrainBox;
use worker::{Cmd, Pool, Reply};

/// Every observation entry is clipped to ±this (the observation spaces' bounds).
pub const OBS_BOUND: f32 = 100.0;

/// What a step reports besides the observation and reward.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Info {
    /// Named numbers (energies in J, distances in m, reward terms, ...).
    pub values: Vec<(&'static str, f64)>,
    /// Named flags (`success`, ...).
    pub flags: Vec<(&'static str, bool)>,
    /// Named optional texts (`termination`: why the episode ended).
    pub text: Vec<(&'static str, Option<String>)>,
    /// Per-physics-step τ and θ̇ (see [`crate::physics::sim::State::actuator_log`]), when enabled.
    pub actuator_log: Option<Vec<f64>>,
}

impl Info {
    /// The value called `name`.
    pub fn value(&self, name: &str) -> Option<f64> {
        self.values
            .iter()
            .find(|(k, _)| *k == name)
            .map(|(_, v)| *v)
    }

    /// The flag called `name`.
    pub fn flag(&self, name: &str) -> Option<bool> {
        self.flags.iter().find(|(k, _)| *k == name).map(|(_, v)| *v)
    }
}

/// One reset's or step's result.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct StepOut {
    /// The observation.
    pub obs: Vec<f32>,
    /// The reward (0 after a reset).
    pub reward: f64,
    /// The episode ended on its own (success, fall, blow-up, gait failure).
    pub terminated: bool,
    /// The episode hit the batch's step limit.
    pub truncated: bool,
    /// The step's information.
    pub info: Info,
    /// With automatic reset: the last observation of the episode that just ended (`obs` is
    /// then the new episode's first).
    pub final_obs: Option<Vec<f32>>,
}

/// Everything a picture of one environment needs.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct RenderData {
    /// Link name, world position, orientation quaternion (w, x, y, z).
    pub link_poses: Vec<(String, [f64; 3], [f64; 4])>,
    /// The terrain.
    pub terrain_boxes: Vec<TerrainBox>,
    /// Whole-robot centre of mass.
    pub com: [f64; 3],
    /// Track-terrain contact points.
    pub contact_points: Vec<[f64; 3]>,
    /// Whether each track touches.
    pub track_contact: [bool; 4],
    /// Each track's contact force, normal plus friction (world, N), mean over the last
    /// control period.
    pub track_force_n: [[f64; 3]; 4],
    /// Each track's centre of pressure over the last control period (world, m); zeros for a
    /// track that carried nothing.
    pub track_cop_m: [[f64; 3]; 4],
    /// Static stability margin (m).
    pub stability_margin_m: f64,
    /// Simulated time (s).
    pub time_s: f64,
}

impl RenderData {
    fn from_sim(sim: &Simulation) -> RenderData {
        let s = sim.state();
        RenderData {
            link_poses: sim
                .link_poses()
                .into_iter()
                .map(|(n, p)| {
                    let t = p.translation;
                    let r = p.rotation;
                    (
                        n,
                        [t.x as f64, t.y as f64, t.z as f64],
                        [r.w as f64, r.x as f64, r.y as f64, r.z as f64],
                    )
                })
                .collect(),
            terrain_boxes: sim.terrain().boxes.clone(),
            com: s.com,
            contact_points: s.contact_points.clone(),
            track_contact: s.track_contact,
            track_force_n: s.track_force_n,
            track_cop_m: s.track_cop_m,
            stability_margin_m: s.stability_margin_m,
            time_s: s.time_s,
        }
    }
}

/// What [`BatchEnv::reset`] does to one environment.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Reset {
    /// Leave it running.
    Keep,
    /// A new episode from this seed.
    Seed(u64),
    /// A new episode from the next seed of the environment's stream.
    Next,
}

/// N environments of one task, stepped together.
pub struct BatchEnv {
    task: Task,
    cfg: EnvConfig,
    pool: Pool,
    obs_dim: usize,
    action: ActionSpace,
    step_s: f64,
    max_episode_steps: Option<u64>,
    auto_reset: bool,
    elapsed: Vec<u64>,
    /// Seeds of the automatic resets, drawn from the seed of the last explicit reset.
    seed_rng: Vec<ChaCha8Rng>,
    /// An environment needs a reset before its next step.
    needs_reset: Vec<bool>,
}

impl BatchEnv {
    /// `n` environments of `task` with the configs under `config_dir` and `overrides`
    /// merged over `configs/env/`. `max_episode_steps` truncates episodes; with
    /// `auto_reset` an ended episode is reset inside the step that ended it (the
    /// stable-baselines3 convention; the last observation goes to
    /// [`StepOut::final_obs`]).
    pub fn new(
        task: Task,
        config_dir: &Path,
        overrides: &serde_yaml::Value,
        n: usize,
        max_episode_steps: Option<u64>,
        auto_reset: bool,
    ) -> Result<BatchEnv> {
        if !(1..=256).contains(&n) {
            return Err(Error::invalid(
                "n_envs",
                format!("must be in [1, 256], got {n}"),
            ));
        }
        if max_episode_steps == Some(0) {
            return Err(Error::invalid("max_episode_steps", "must be >= 1"));
        }
        let cfg = EnvConfig::load(config_dir, task, overrides)?;
        // Build one simulation up front so that a bad robot or sim config is reported here,
        // and to size the observation.
        let files = std::sync::Arc::new(EnvFiles::load(config_dir, task, &cfg)?);
        let probe = tasks::probe(task, &cfg, &files)?;
        let pool = Pool::new(task, &cfg, files, n, tasks::episode)?;
        Ok(BatchEnv {
            task,
            cfg,
            pool,
            obs_dim: probe.obs_dim,
            action: probe.action,
            step_s: probe.step_s,
            max_episode_steps,
            auto_reset,
            elapsed: vec![0; n],
            seed_rng: (0..n)
                .map(|i| ChaCha8Rng::seed_from_u64(i as u64))
                .collect(),
            needs_reset: vec![true; n],
        })
    }

    /// The task.
    pub fn task(&self) -> Task {
        self.task
    }

    /// The resolved configuration.
    pub fn config(&self) -> &EnvConfig {
        &self.cfg
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.pool.len()
    }

    /// Whether the batch is empty (never: at least one environment).
    pub fn is_empty(&self) -> bool {
        self.pool.len() == 0
    }

    /// Length of an observation.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Simulated seconds per step (NaN where steps vary: gait tuning).
    pub fn step_s(&self) -> f64 {
        self.step_s
    }

    /// The action space.
    pub fn action_space(&self) -> ActionSpace {
        self.action
    }

    /// Reset the environments whose entry of `seeds` is not [`Reset::Keep`]: a
    /// [`Reset::Seed`] starts the episode from that seed and restarts the stream of seeds
    /// the later resets draw from; [`Reset::Next`] takes the next seed of the stream (what
    /// an automatic reset does). Returns one result per reset environment, in order.
    pub fn reset(&mut self, seeds: &[Reset]) -> Result<Vec<(usize, StepOut)>> {
        if seeds.len() != self.len() {
            return Err(Error::invalid(
                "seeds",
                format!("expected {} entries, got {}", self.len(), seeds.len()),
            ));
        }
        let mut cmds = Vec::new();
        for (i, s) in seeds.iter().enumerate() {
            let seed = match *s {
                Reset::Keep => continue,
                Reset::Seed(s) => {
                    self.seed_rng[i] = ChaCha8Rng::seed_from_u64(s);
                    // The first episode's seed is `s` itself, as a user would expect.
                    s
                }
                Reset::Next => self.next_seed(i),
            };
            cmds.push((i, Cmd::Reset(seed)));
        }
        let which: Vec<usize> = cmds.iter().map(|(i, _)| *i).collect();
        let mut out = Vec::new();
        let mut first_err = None;
        for (i, r) in which.into_iter().zip(self.pool.call(cmds)?) {
            match r {
                Reply::Out(o) => {
                    self.elapsed[i] = 0;
                    self.needs_reset[i] = false;
                    out.push((i, *o));
                }
                Reply::Err(e) => {
                    first_err.get_or_insert(e);
                }
                Reply::Render(_) => return Err(protocol()),
            }
        }
        match first_err {
            Some(e) => Err(e),
            None => Ok(out),
        }
    }

    fn next_seed(&mut self, i: usize) -> u64 {
        self.seed_rng[i].random::<u64>() >> 1
    }

    /// Check an action batch: `n × dim` finite numbers, or for a discrete space integers in
    /// range.
    fn check_actions(&self, actions: &[f64]) -> Result<usize> {
        let dim = self.action.dim();
        if actions.len() != self.len() * dim {
            return Err(Error::invalid(
                "action",
                format!(
                    "expected {} values ({} envs × {}), got {}",
                    self.len() * dim,
                    self.len(),
                    dim,
                    actions.len()
                ),
            ));
        }
        for (k, &a) in actions.iter().enumerate() {
            if !a.is_finite() {
                return Err(Error::invalid(
                    "action",
                    format!("element {k} is {a}: actions must be finite"),
                ));
            }
            if let ActionSpace::Discrete(n) = self.action {
                if a.fract() != 0.0 || a < 0.0 || a >= n as f64 {
                    return Err(Error::invalid(
                        "action",
                        format!("element {k} is {a}: expected an integer in [0, {n})"),
                    ));
                }
            }
        }
        Ok(dim)
    }

    /// Step every environment with its row of `actions` (row-major, `n × dim`). Box actions
    /// are clipped to [-1, 1]. Truncation and automatic reset as set at construction.
    pub fn step(&mut self, actions: &[f64]) -> Result<Vec<StepOut>> {
        let dim = self.check_actions(actions)?;
        if let Some(i) = self.needs_reset.iter().position(|&r| r) {
            return Err(Error::invalid(
                "step",
                format!("environment {i} needs reset() before step()"),
            ));
        }
        let cmds = (0..self.len())
            .map(|i| {
                let a: Vec<f64> = actions[i * dim..(i + 1) * dim]
                    .iter()
                    .map(|&v| match self.action {
                        ActionSpace::Box(_) => v.clamp(-1.0, 1.0),
                        ActionSpace::Discrete(_) => v,
                    })
                    .collect();
                (i, Cmd::Step(a))
            })
            .collect();
        let mut outs = Vec::with_capacity(self.len());
        let mut first_err = None;
        for (i, r) in self.pool.call(cmds)?.into_iter().enumerate() {
            match r {
                Reply::Out(o) => outs.push(*o),
                Reply::Err(e) => {
                    first_err.get_or_insert(e);
                    outs.push(StepOut::default());
                }
                Reply::Render(_) => return Err(protocol()),
            }
            self.elapsed[i] += 1;
        }
        if let Some(e) = first_err {
            // Which environments stepped is unknown to the caller: make every one reset.
            self.needs_reset.iter_mut().for_each(|r| *r = true);
            return Err(e);
        }
        let mut to_reset = Vec::new();
        for (i, o) in outs.iter_mut().enumerate() {
            if !o.terminated && self.max_episode_steps.is_some_and(|m| self.elapsed[i] >= m) {
                o.truncated = true;
            }
            if o.terminated || o.truncated {
                if self.auto_reset {
                    to_reset.push(i);
                } else {
                    self.needs_reset[i] = true;
                }
            }
        }
        if !to_reset.is_empty() {
            let cmds = to_reset
                .iter()
                .map(|&i| (i, Cmd::Reset(self.next_seed(i))))
                .collect();
            for (&i, r) in to_reset.iter().zip(self.pool.call(cmds)?) {
                match r {
                    Reply::Out(o) => {
                        let last = std::mem::replace(&mut outs[i].obs, o.obs);
                        outs[i].final_obs = Some(last);
                        self.elapsed[i] = 0;
                    }
                    Reply::Err(e) => {
                        self.needs_reset[i] = true;
                        return Err(e);
                    }
                    Reply::Render(_) => return Err(protocol()),
                }
            }
        }
        Ok(outs)
    }

    /// Test hook: make environment `i` panic inside its episode; the panic comes back as
    /// an error and the environment needs a reset.
    pub fn panic_for_test(&mut self, i: usize) -> Result<()> {
        let r = self.call_one(i, Cmd::Panic)?;
        self.needs_reset[i] = true;
        match r {
            Reply::Err(e) => Err(e),
            _ => Err(protocol()),
        }
    }

    /// What to draw for environment `i`.
    pub fn render_data(&mut self, i: usize) -> Result<RenderData> {
        match self.call_one(i, Cmd::Render)? {
            Reply::Render(d) => Ok(*d),
            Reply::Err(e) => Err(e),
            Reply::Out(_) => Err(protocol()),
        }
    }

    /// One command to environment `i` (an index out of range is [`Pool::call`]'s error).
    fn call_one(&mut self, i: usize, cmd: Cmd) -> Result<Reply> {
        let mut r = self.pool.call(vec![(i, cmd)])?;
        r.pop().ok_or_else(protocol)
    }
}

fn protocol() -> Error {
    Error::invalid("env", "internal error: worker reply out of order")
}
