//! The environments' configuration: `configs/env/<task>.yaml`, overlaid key by key (nested
//! mappings merged) with the keyword arguments a user passes, then validated. Every range
//! check names its field and the allowed range.

use std::path::Path;

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::locomotion::climb::ClimbConfigs;
use crate::locomotion::mode_switch::WalkingEnergyTable;
use crate::locomotion::rolling::RollParams;
use crate::physics::terrain::CourseSpec;
use crate::yaml::{in_range, parse_yaml, positive, read_file};

/// The lowest step rise (h_t) a stairs or gait-tuning episode accepts: lower steps count as
/// flat ground (`ModeSwitchParams::min_rise_m`, 0.02 m = 0.2 h_t of the default robot).
pub const MIN_STEP_RISE_HT: f64 = 0.2;

/// The lowest terrain friction an environment accepts (with domain randomisation: friction
/// times the lowest friction scale). Measured with each task's first episode on a 1 h_t step
/// (zero actions): at 0.40 the stairs and gait-tuning climbs fail at their first step (the
/// tracks slip out from under the stance while it settles; the mode switch's walking mode is
/// the same gait), at 0.42 the gait-tuning climb fails in Phase 3, from 0.44 both climb; 0.45
/// keeps a small margin.
pub const MIN_FRICTION: f64 = 0.45;

/// Largest reward weight, bonus or penalty: with it the reward stays far from f64's range
/// (energies of a step are at most some 1e4 J, energies per metre some 1e10 J/m).
pub const MAX_REWARD_WEIGHT: f64 = 1e6;

/// Allowed `[low, high]` of `efficiency.min_distance_m` (m).
pub const MIN_DISTANCE_RANGE_M: (f64, f64) = (1e-6, 1e3);

/// A reward weight: finite and in `[0, MAX_REWARD_WEIGHT]`.
fn weight(src: &str, field: &str, v: f64) -> Result<()> {
    if v.is_finite() && (0.0..=MAX_REWARD_WEIGHT).contains(&v) {
        Ok(())
    } else {
        Err(Error::config(
            src,
            field,
            format!(
                "must be in [0, {MAX_REWARD_WEIGHT:e}], got {v}: a larger weight overflows the \
                 reward to infinity"
            ),
        ))
    }
}

/// The three tasks.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Task {
    /// `CricketStairs-v0`: joint-level control (residual on the scripted gait, or absolute).
    Stairs,
    /// `CricketGaitTune-v0`: gait parameters for each movement loop.
    GaitTune,
    /// `CricketModeSwitch-v0`: roll or walk, every decision period.
    ModeSwitch,
}

impl Task {
    /// From its name: `stairs`, `gait_tune` or `mode_switch`.
    pub fn from_name(name: &str) -> Result<Task> {
        match name {
            "stairs" => Ok(Task::Stairs),
            "gait_tune" => Ok(Task::GaitTune),
            "mode_switch" => Ok(Task::ModeSwitch),
            other => Err(Error::invalid(
                "task",
                format!("unknown task {other:?}; expected stairs, gait_tune or mode_switch"),
            )),
        }
    }

    /// The config file name under `configs/env/`.
    pub fn file_name(self) -> &'static str {
        match self {
            Task::Stairs => "stairs.yaml",
            Task::GaitTune => "gait_tune.yaml",
            Task::ModeSwitch => "mode_switch.yaml",
        }
    }
}

/// A number, or a `[low, high]` range drawn uniformly at each reset.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum Range {
    /// Always this value.
    Fixed(f64),
    /// Uniform in `[low, high]`.
    Uniform([f64; 2]),
}

impl Range {
    /// The bounds (equal for a fixed value).
    pub fn bounds(&self) -> (f64, f64) {
        match *self {
            Range::Fixed(v) => (v, v),
            Range::Uniform([a, b]) => (a, b),
        }
    }

    /// A draw from `u`, a uniform number in [0, 1).
    pub fn draw(&self, u: f64) -> f64 {
        let (a, b) = self.bounds();
        a + (b - a) * u
    }

    fn check(&self, src: &str, field: &str, lo: f64, hi: f64) -> Result<()> {
        let (a, b) = self.bounds();
        for v in [a, b] {
            if !(v.is_finite() && v >= lo && v <= hi) {
                return Err(Error::config(
                    src,
                    field,
                    format!("must be a number or a [low, high] pair inside [{lo}, {hi}], got {v}"),
                ));
            }
        }
        if a > b {
            return Err(Error::config(
                src,
                field,
                format!("low {a} is above high {b}"),
            ));
        }
        Ok(())
    }
}

/// Domain randomisation: relative scales drawn at each reset (`[1, 1]` turns one off).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Randomization {
    /// Scale on every link mass.
    pub mass_scale: Range,
    /// Scale on every friction coefficient.
    pub friction_scale: Range,
    /// Scale on every motor's torque constant K_t and back-EMF constant (together).
    pub motor_scale: Range,
}

/// The robot's relative scales of one episode (1: nominal), as
/// [`crate::locomotion::climb::scale_robot`] applies them.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RobotScales {
    /// Scale on every link mass.
    pub mass: f64,
    /// Scale on terrain and belt friction.
    pub friction: f64,
    /// Scale on every motor's K_t and K_emf together.
    pub motor: f64,
}

impl RobotScales {
    /// The nominal robot.
    pub const NOMINAL: RobotScales = RobotScales {
        mass: 1.0,
        friction: 1.0,
        motor: 1.0,
    };
}

/// What an episode draws from its reset seed ([`EnvConfig::draw`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EpisodeDraw {
    /// The step rise (h_t).
    pub rise_ht: f64,
    /// The robot's scales: [`RobotScales::NOMINAL`] without domain randomisation.
    pub scales: RobotScales,
    /// The obstacle course's seed (mode switch).
    pub course_seed: u64,
}

/// Reward weights of `CricketStairs-v0`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StairsReward {
    /// Reward per metre of forward body progress.
    pub progress_per_m: f64,
    /// Penalty per joule of the step's energy (eq. 8 terms: mechanical plus heat).
    pub energy_per_j: f64,
    /// Weight of the stability term: margin / clip, clipped to [-1, 1], per step.
    pub stability: f64,
    /// Margin (m) at which the stability term saturates.
    pub stability_clip_m: f64,
    /// Penalty when the episode ends by tipping, body contact or a blow-up.
    pub fall_penalty: f64,
    /// Bonus when all four tracks rest on the top tread.
    pub success_bonus: f64,
}

/// Reward of `CricketGaitTune-v0` and `CricketModeSwitch-v0`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EfficiencyReward {
    /// The reward is minus energy per metre (J/m) times this.
    pub energy_per_m_scale: f64,
    /// A loop or period is divided by at least this distance (m), so that standing still is
    /// expensive rather than infinite.
    pub min_distance_m: f64,
    /// Bonus on success.
    pub success_bonus: f64,
    /// Penalty on failure.
    pub failure_penalty: f64,
    /// `CricketModeSwitch-v0`: penalty on each change of mode, charged to the decision
    /// period it starts (0 when absent; `CricketGaitTune-v0` has no modes).
    #[serde(default)]
    pub switch_penalty: f64,
}

/// Safe bounds of the tunable gait parameters: `[low, high]`; action 0 is the value in
/// `configs/gait/climb.yaml`, −1 and +1 the bounds.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GaitBounds {
    /// Stride of a level step (m).
    pub stride_m: [f64; 2],
    /// Swing clearance (m).
    pub clearance_m: [f64; 2],
    /// Body shift beyond the minimum stability margin before a lift (m).
    pub lift_margin_m: [f64; 2],
    /// Joint acceleration limit (rad/s²).
    pub max_joint_acc_rad_s2: [f64; 2],
}

/// Everything an environment needs besides the robot, sim and gait configs.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvConfig {
    /// Step rise in track heights h_t: a number, or `[low, high]` drawn at reset.
    pub rise_ht: Range,
    /// Tread depth (m).
    pub tread_m: f64,
    /// Number of steps of the staircase.
    pub n_steps: usize,
    /// Terrain friction coefficient.
    pub friction: f64,
    /// Whether each reset draws the robot's scales from [`EnvConfig::randomize`]; off, the
    /// nominal robot.
    pub domain_randomization: bool,
    /// The domain-randomisation ranges (relative scales), used when `domain_randomization`.
    pub randomize: Randomization,
    /// Tilt (rad) of the body's up axis from vertical beyond which the robot has tipped.
    pub max_tilt_rad: f64,
    /// Whether body-terrain contact ends the episode.
    pub terminate_on_body_contact: bool,
    /// Stairs (residual) and the mode switch's walking mode: whether the scripted gait giving
    /// up (a refused lift, no reachable foothold, a stall) ends the episode as a failure, on
    /// the step after.
    pub terminate_on_gait_failure: bool,
    /// Gait cycles the scripted climb may use.
    pub max_cycles: usize,
    /// Fill `info["actuator_log"]` with the per-physics-step τ and θ̇ (for checking eq. 8).
    pub log_actuators: bool,
    /// Stairs: add the action to the scripted gait's targets (true) or use it as absolute
    /// targets (false).
    pub residual: bool,
    /// Stairs, residual: joint offset (rad) of action ±1.
    pub residual_scale_rad: f64,
    /// Stairs, residual: belt speed offset (m/s) of action ±1.
    pub track_residual_scale_m_s: f64,
    /// Stairs, absolute: belt speed (m/s) of action ±1.
    pub max_track_speed_m_s: f64,
    /// Stairs, absolute: the gait phase observation cycles with this period (s).
    pub phase_period_s: f64,
    /// Stairs reward.
    pub reward: StairsReward,
    /// Gait tune: parameter bounds.
    pub gait_bounds: GaitBounds,
    /// Gait tune: a loop longer than this (s) is a failure.
    pub max_loop_s: f64,
    /// Gait tune and mode switch reward.
    pub efficiency: EfficiencyReward,
    /// Mode switch: the course.
    pub course: CourseSpec,
    /// Mode switch: seconds between decisions.
    pub decision_period_s: f64,
    /// Mode switch: rolling speed (m/s).
    pub roll_speed_m_s: f64,
    /// Mode switch: sliding window of the rolling energy per metre E_R (s).
    pub energy_window_s: f64,
    /// Mode switch: the walking-energy table, relative to the configs directory.
    pub walking_energy_table: String,
    /// Mode switch: the body beyond this fraction of the course length is a success.
    pub goal_fraction: f64,
}

/// Deep-merge `over` into `base`: mappings merge key by key, anything else replaces.
pub fn merge_yaml(base: &mut serde_yaml::Value, over: &serde_yaml::Value) {
    match (base, over) {
        (serde_yaml::Value::Mapping(b), serde_yaml::Value::Mapping(o)) => {
            for (k, v) in o {
                match b.get_mut(k) {
                    Some(slot) => merge_yaml(slot, v),
                    None => {
                        b.insert(k.clone(), v.clone());
                    }
                }
            }
        }
        (b, o) => *b = o.clone(),
    }
}

impl EnvConfig {
    /// `configs/env/common.yaml`, then `configs/env/<task>.yaml` merged on it, then
    /// `overrides` merged on top.
    pub fn load(config_dir: &Path, task: Task, overrides: &serde_yaml::Value) -> Result<Self> {
        let read = |name: &str| -> Result<(String, serde_yaml::Value)> {
            let path = config_dir.join("env").join(name);
            let src = path.display().to_string();
            let v = serde_yaml::from_str(&read_file(&path)?)
                .map_err(|e| Error::config(&src, "(document)", e.to_string()))?;
            Ok((src, v))
        };
        let (_, mut base) = read("common.yaml")?;
        let (src, task_doc) = read(task.file_name())?;
        merge_yaml(&mut base, &task_doc);
        if !overrides.is_null() {
            if !overrides.is_mapping() {
                return Err(Error::invalid("config", "overrides must be a mapping"));
            }
            merge_yaml(&mut base, overrides);
        }
        let merged = serde_yaml::to_string(&base)
            .map_err(|e| Error::config(&src, "(document)", e.to_string()))?;
        let name = if overrides.is_null() {
            src
        } else {
            format!("{src} with overrides")
        };
        let cfg: EnvConfig = parse_yaml(&merged, &name).map_err(strip_location)?;
        cfg.validate(&name)?;
        cfg.validate_for(task, &name)?;
        Ok(cfg)
    }

    /// What an episode reset with `seed` draws, in this order from one ChaCha8 stream seeded
    /// with `seed`: the rise, the mass, friction and motor scales (drawn whether or not
    /// `domain_randomization` is on, so that the course seed after them is the same either
    /// way; off, the scales are 1), then the course seed.
    pub fn draw(&self, seed: u64) -> EpisodeDraw {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let rise_ht = self.rise_ht.draw(rng.random());
        let r = &self.randomize;
        let mut scale = |range: &Range| {
            let u: f64 = rng.random();
            if self.domain_randomization {
                range.draw(u)
            } else {
                1.0
            }
        };
        let scales = RobotScales {
            mass: scale(&r.mass_scale),
            friction: scale(&r.friction_scale),
            motor: scale(&r.motor_scale),
        };
        let course_seed: u64 = rng.random::<u64>() >> 1;
        EpisodeDraw {
            rise_ht,
            scales,
            course_seed,
        }
    }

    /// What only some tasks need: a stairs or gait-tuning episode needs a step the robot can
    /// tell from flat ground.
    pub fn validate_for(&self, task: Task, src: &str) -> Result<()> {
        let lowest = if self.domain_randomization {
            self.friction * self.randomize.friction_scale.bounds().0
        } else {
            self.friction
        };
        if lowest < MIN_FRICTION {
            let (field, what) = if self.domain_randomization && self.friction >= MIN_FRICTION {
                (
                    "randomize.friction_scale",
                    format!(
                        "its lowest scale puts the friction at {lowest:.3} ({} x {})",
                        self.friction,
                        self.randomize.friction_scale.bounds().0
                    ),
                )
            } else {
                ("friction", format!("got {lowest:.3}"))
            };
            return Err(Error::config(
                src,
                field,
                format!(
                    "the friction must be at least {MIN_FRICTION}, {what}: below it the planted \
                     tracks slip out from under the scripted gait's stance and every episode \
                     fails at its first step; allowed: friction in [{MIN_FRICTION}, 3]"
                ),
            ));
        }
        if task != Task::ModeSwitch {
            let (low, _) = self.rise_ht.bounds();
            if low < MIN_STEP_RISE_HT {
                return Err(Error::config(
                    src,
                    "rise_ht",
                    format!(
                        "must be at least {MIN_STEP_RISE_HT} h_t for a stairs task, got {low}: \
                         a lower step is a bump the gait and the mode switch treat as flat \
                         ground (ModeSwitchParams::min_rise_m), so there is nothing to climb; \
                         allowed: [{MIN_STEP_RISE_HT}, 4.5]"
                    ),
                ));
            }
        }
        Ok(())
    }

    /// Check every value; the error names the field and the allowed range.
    pub fn validate(&self, src: &str) -> Result<()> {
        self.rise_ht.check(src, "rise_ht", 0.0, 4.5)?;
        in_range(src, "tread_m", self.tread_m, 0.2, 3.0)?;
        if !(1..=20).contains(&self.n_steps) {
            return Err(Error::config(
                src,
                "n_steps",
                format!("must be in [1, 20], got {}", self.n_steps),
            ));
        }
        in_range(src, "friction", self.friction, 0.0, 3.0)?;
        let r = &self.randomize;
        r.mass_scale.check(src, "randomize.mass_scale", 0.5, 2.0)?;
        r.friction_scale
            .check(src, "randomize.friction_scale", 0.1, 3.0)?;
        r.motor_scale
            .check(src, "randomize.motor_scale", 0.5, 2.0)?;
        in_range(src, "max_tilt_rad", self.max_tilt_rad, 0.0, 1.6)?;
        if !(1..=1000).contains(&self.max_cycles) {
            return Err(Error::config(
                src,
                "max_cycles",
                format!("must be in [1, 1000], got {}", self.max_cycles),
            ));
        }
        in_range(
            src,
            "residual_scale_rad",
            self.residual_scale_rad,
            -1e-12,
            1.0,
        )?;
        in_range(
            src,
            "track_residual_scale_m_s",
            self.track_residual_scale_m_s,
            -1e-12,
            1.0,
        )?;
        in_range(
            src,
            "max_track_speed_m_s",
            self.max_track_speed_m_s,
            0.0,
            2.0,
        )?;
        positive(src, "phase_period_s", self.phase_period_s)?;
        let w = &self.reward;
        for (f, v) in [
            ("reward.progress_per_m", w.progress_per_m),
            ("reward.energy_per_j", w.energy_per_j),
            ("reward.stability", w.stability),
            ("reward.fall_penalty", w.fall_penalty),
            ("reward.success_bonus", w.success_bonus),
        ] {
            weight(src, f, v)?;
        }
        positive(src, "reward.stability_clip_m", w.stability_clip_m)?;
        let b = &self.gait_bounds;
        for (f, [lo, hi], min, max) in [
            ("gait_bounds.stride_m", b.stride_m, 0.0, 0.3),
            ("gait_bounds.clearance_m", b.clearance_m, 0.0, 0.5),
            ("gait_bounds.lift_margin_m", b.lift_margin_m, -1e-12, 0.2),
            (
                "gait_bounds.max_joint_acc_rad_s2",
                b.max_joint_acc_rad_s2,
                0.0,
                100.0,
            ),
        ] {
            in_range(src, f, lo, min, max)?;
            in_range(src, f, hi, min, max)?;
            if lo > hi {
                return Err(Error::config(
                    src,
                    f,
                    format!("low {lo} is above high {hi}"),
                ));
            }
        }
        positive(src, "max_loop_s", self.max_loop_s)?;
        let e = &self.efficiency;
        weight(src, "efficiency.energy_per_m_scale", e.energy_per_m_scale)?;
        if !(e.min_distance_m.is_finite()
            && (MIN_DISTANCE_RANGE_M.0..=MIN_DISTANCE_RANGE_M.1).contains(&e.min_distance_m))
        {
            return Err(Error::config(
                src,
                "efficiency.min_distance_m",
                format!(
                    "must be in [{}, {}] m, got {}: the energy is divided by at least this \
                     distance, and a shorter one overflows the reward",
                    MIN_DISTANCE_RANGE_M.0, MIN_DISTANCE_RANGE_M.1, e.min_distance_m
                ),
            ));
        }
        weight(src, "efficiency.success_bonus", e.success_bonus)?;
        weight(src, "efficiency.failure_penalty", e.failure_penalty)?;
        weight(src, "efficiency.switch_penalty", e.switch_penalty)?;
        self.course.validate().map_err(|e| match e {
            Error::InvalidInput { name, message }
            | Error::Config {
                field: name,
                message,
                ..
            } => Error::config(src, format!("course.{name}"), message),
            other => other,
        })?;
        in_range(src, "decision_period_s", self.decision_period_s, 0.0, 30.0)?;
        in_range(src, "roll_speed_m_s", self.roll_speed_m_s, 0.0, 1.0)?;
        in_range(src, "energy_window_s", self.energy_window_s, 0.0, 30.0)?;
        in_range(src, "goal_fraction", self.goal_fraction, 0.0, 1.0)?;
        Ok(())
    }
}

/// serde_yaml's " at line L column C" points into the merged text, not into a user's file.
fn strip_location(e: Error) -> Error {
    match e {
        Error::Config {
            source_name,
            field,
            message,
        } => {
            let message = match message.rfind(" at line ") {
                Some(i) => message[..i].to_string(),
                None => message,
            };
            Error::Config {
                source_name,
                field,
                message,
            }
        }
        other => other,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn dir() -> std::path::PathBuf {
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../configs")
    }

    #[test]
    fn every_task_config_loads() {
        for t in [Task::Stairs, Task::GaitTune, Task::ModeSwitch] {
            EnvConfig::load(&dir(), t, &serde_yaml::Value::Null).unwrap();
        }
    }

    #[test]
    fn overrides_merge_and_bad_values_name_the_field() {
        let over: serde_yaml::Value =
            serde_yaml::from_str("{rise_ht: [1, 3], reward: {energy_per_j: 0.5}}").unwrap();
        let c = EnvConfig::load(&dir(), Task::Stairs, &over).unwrap();
        assert_eq!(c.rise_ht, Range::Uniform([1.0, 3.0]));
        assert_eq!(c.reward.energy_per_j, 0.5);
        // The rest of `reward` survives the nested override.
        assert!(c.reward.progress_per_m > 0.0);
        for (text, field) in [
            ("{rise_ht: 9}", "rise_ht"),
            ("{rise_ht: [3, 1]}", "rise_ht"),
            ("{tread_m: -1}", "tread_m"),
            ("{bogus: 1}", "bogus"),
            ("{reward: {energy: 1}}", "energy"),
            (
                "{gait_bounds: {stride_m: [0.2, 0.1]}}",
                "gait_bounds.stride_m",
            ),
        ] {
            let over: serde_yaml::Value = serde_yaml::from_str(text).unwrap();
            let e = EnvConfig::load(&dir(), Task::Stairs, &over).unwrap_err();
            assert!(e.to_string().contains(field), "{text}: {e}");
        }
    }
}

/// Every file an environment's episodes use besides `configs/env/`, read and validated once
/// when the environment is made and shared by its episodes: a reset does no file I/O, and
/// editing a config file while the environment runs changes nothing in it.
#[derive(Clone, Debug)]
pub struct EnvFiles {
    /// The robot, its URDF, the gait and the simulation.
    pub climb: ClimbConfigs,
    /// The rolling controller (`gait/roll.yaml`; the mode switch's rolling mode).
    pub roll: RollParams,
    /// The walking-energy table the mode switch predicts E_W from (mode switch only).
    pub walking_table: Option<WalkingEnergyTable>,
}

impl EnvFiles {
    /// Read the files of `task` under `config_dir`; `cfg` names the walking-energy table.
    pub fn load(config_dir: &Path, task: Task, cfg: &EnvConfig) -> Result<Self> {
        let climb = ClimbConfigs::load(config_dir)?;
        let roll = RollParams::from_file(config_dir.join("gait").join("roll.yaml"))?;
        let walking_table = match task {
            Task::ModeSwitch => Some(load_table(cfg, config_dir)?),
            Task::Stairs | Task::GaitTune => None,
        };
        Ok(EnvFiles {
            climb,
            roll,
            walking_table,
        })
    }
}

fn load_table(cfg: &EnvConfig, dir: &Path) -> Result<WalkingEnergyTable> {
    let path = dir.join(&cfg.walking_energy_table);
    if !path.is_file() {
        return Err(Error::config(
            "walking_energy_table",
            "walking_energy_table",
            format!(
                "{} does not exist; build it with `cargo run --release --example \
                 walking_table` (the scripted climb over a grid of rises)",
                path.display()
            ),
        ));
    }
    WalkingEnergyTable::from_file(path)
}
