//! The locomotion mode transition rule of the paper's Fig. 7, as a state machine with no
//! physics in it.
//!
//! Fig. 7 reads: the robot starts rolling; it measures the energy it spends rolling in the
//! current situation, `E_R`; from the obstacle its sensors see it predicts the energy
//! walking would spend, `E_W`; from `E_W` it sets a threshold `T_R`; if `E_R > T_R` it
//! switches to walking, walks for one vehicle length and switches back to rolling,
//! otherwise it keeps rolling. The text after the figure adds that `T_R` may simply equal
//! `E_W` (or be derived from it) and that a time window should keep the robot from
//! switching unless `E_R` stays above `T_R` for a certain time. The pieces here:
//!
//! - `E_R`: [`crate::robot::energy::SlidingEnergyWindow`], the rolling energy per metre over the
//!   last [`ModeSwitchParams::energy_window_s`] seconds, fed with the cumulative energy and
//!   path distance. The window is cleared at every mode change, so after a walk `E_R`
//!   measures rolling again, not the walk.
//! - `E_W`: [`WalkingEnergyTable`], the walking energy per metre (eq. 8) measured by scripted
//!   climbs over a grid of stair rises (`configs/walking_energy.yaml`, rebuilt by the
//!   command that runs those climbs), linearly interpolated at the sensed rise. A sensed rise
//!   below [`ModeSwitchParams::min_rise_m`] counts as flat ground (rise 0).
//! - `T_R = threshold_factor × E_W` ([`ModeSwitchParams::threshold_factor`]; 1 is the
//!   paper's "`T_R` can directly equal `E_W`").
//! - The time window: `E_R > T_R` must hold at every update for
//!   [`ModeSwitchParams::window_s`] seconds before the switch; one update at or below `T_R`
//!   restarts the count.
//! - "One vehicle length": the walk lasts [`ModeSwitchParams::walk_distance_m`] of path
//!   distance (default 0.94 m, the robot's tip-to-tip length — an assumption), or ends early
//!   when the caller reports the obstacle cleared ([`ModeSwitch::obstacle_cleared`]).
//! - Not in the paper: a [`ModeSwitchParams::cooldown_s`] after returning to rolling
//!   during which no new switch is counted towards (default 3 s: `E_R` just after a walk
//!   still measures the change into the rolling posture). With the cleared energy window
//!   refilling, the robot rolls for at least `max(cooldown_s, energy_window_s) + window_s`
//!   after each walk.
//!
//! [`ModeSwitch::update`] takes one sample per control step and returns the mode to use;
//! [`ModeSwitch::status`] gives `E_R`, `E_W`, `T_R`, the switch count and the time in each
//! mode for logging and observations.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::robot::energy::SlidingEnergyWindow;
use crate::yaml::{non_negative, parse_yaml, positive, read_file};

/// Source name used in errors for values built in code rather than read from a file.
const IN_MEMORY: &str = "<in memory>";

/// Slack on time comparisons (s), so that sampled times like `k * 0.01` hit the window.
const TIME_EPS_S: f64 = 1e-9;

/// Largest allowed mismatch between a point's `rise_m` and `rise_ht × h_t_m` (m).
const RISE_TOL_M: f64 = 1e-6;

// ---------------------------------------------------------------------------------------
// E_W: the walking energy table
// ---------------------------------------------------------------------------------------

/// One measured point of [`WalkingEnergyTable`]: walking over a stair of this rise cost this
/// much energy per metre.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WalkingEnergyPoint {
    /// Rise in multiples of the track height h_t (>= 0; 0 is flat ground).
    pub rise_ht: f64,
    /// The same rise in metres; must equal `rise_ht × h_t_m` (within 1 µm).
    pub rise_m: f64,
    /// Walking energy per metre E_W (eq. 8), J/m; finite and >= 0.
    pub energy_j_per_m: f64,
}

/// The walking energy per metre E_W over a grid of obstacle rises (`configs/walking_energy.yaml`),
/// the "predicted energy consumption of walking" of Fig. 7.
///
/// Points are sorted by strictly increasing rise; [`predict`](Self::predict) interpolates
/// linearly between them and holds the end values outside the grid.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WalkingEnergyTable {
    /// Track height h_t (m) the `rise_ht` values are measured in; > 0.
    pub h_t_m: f64,
    /// Free text on how the table was made (command, gait config, date); optional.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub source: Option<String>,
    /// At least two points, rises strictly increasing.
    pub points: Vec<WalkingEnergyPoint>,
}

impl WalkingEnergyTable {
    /// A validated table from `(rise in h_t, E_W in J/m)` pairs; `rise_m` is computed as
    /// `rise_ht × h_t_m`.
    pub fn from_rises_ht(h_t_m: f64, points: &[(f64, f64)]) -> Result<Self> {
        let table = WalkingEnergyTable {
            h_t_m,
            source: None,
            points: points
                .iter()
                .map(|&(rise_ht, energy_j_per_m)| WalkingEnergyPoint {
                    rise_ht,
                    rise_m: rise_ht * h_t_m,
                    energy_j_per_m,
                })
                .collect(),
        };
        table.validate(IN_MEMORY)?;
        Ok(table)
    }

    /// Load and validate a table YAML file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = read_file(path)?;
        Self::from_yaml(&text, &path.display().to_string())
    }

    /// Parse and validate table YAML text.
    pub fn from_yaml(text: &str, source_name: &str) -> Result<Self> {
        let table: WalkingEnergyTable = parse_yaml(text, source_name)?;
        table.validate(source_name)?;
        Ok(table)
    }

    /// The table as YAML text (validated first, so an invalid table is never written).
    pub fn to_yaml(&self) -> Result<String> {
        self.validate(IN_MEMORY)?;
        serde_yaml::to_string(self)
            .map_err(|e| Error::invalid("walking energy table", format!("cannot serialize: {e}")))
    }

    /// Write [`to_yaml`](Self::to_yaml) to `path`.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let text = self.to_yaml()?;
        std::fs::write(path, text)
            .map_err(|e| Error::invalid("path", format!("cannot write {}: {e}", path.display())))
    }

    /// Check every value; errors are [`Error::Config`] naming the field, e.g.
    /// `points[2].rise_m`.
    pub fn validate(&self, source_name: &str) -> Result<()> {
        let src = source_name;
        positive(src, "h_t_m", self.h_t_m)?;
        if self.points.len() < 2 {
            return Err(Error::config(
                src,
                "points",
                format!(
                    "need at least 2 points to interpolate, got {}",
                    self.points.len()
                ),
            ));
        }
        for (i, p) in self.points.iter().enumerate() {
            non_negative(src, &format!("points[{i}].rise_ht"), p.rise_ht)?;
            non_negative(src, &format!("points[{i}].rise_m"), p.rise_m)?;
            non_negative(
                src,
                &format!("points[{i}].energy_j_per_m"),
                p.energy_j_per_m,
            )?;
            let expected = p.rise_ht * self.h_t_m;
            if (p.rise_m - expected).abs() > RISE_TOL_M {
                return Err(Error::config(
                    src,
                    format!("points[{i}].rise_m"),
                    format!(
                        "must equal rise_ht × h_t_m = {} × {} = {expected} m, got {}",
                        p.rise_ht, self.h_t_m, p.rise_m
                    ),
                ));
            }
            if i > 0 && p.rise_m <= self.points[i - 1].rise_m {
                return Err(Error::config(
                    src,
                    format!("points[{i}].rise_m"),
                    format!(
                        "rises must be strictly increasing: {} m follows {} m",
                        p.rise_m,
                        self.points[i - 1].rise_m
                    ),
                ));
            }
        }
        Ok(())
    }

    /// E_W (J/m) at a rise of `rise_m` metres: linear between the points, the first/last
    /// point's value below/above the grid (a negative rise gets the first value). NaN in,
    /// NaN out.
    pub fn predict(&self, rise_m: f64) -> f64 {
        let pts = &self.points;
        let (first, last) = (&pts[0], &pts[pts.len() - 1]);
        if rise_m.is_nan() {
            return f64::NAN;
        }
        if rise_m <= first.rise_m {
            return first.energy_j_per_m;
        }
        if rise_m >= last.rise_m {
            return last.energy_j_per_m;
        }
        // First point strictly above the rise; 1 <= hi < len by the checks above.
        let hi = pts.partition_point(|p| p.rise_m <= rise_m);
        let (a, b) = (&pts[hi - 1], &pts[hi]);
        let f = (rise_m - a.rise_m) / (b.rise_m - a.rise_m);
        a.energy_j_per_m + f * (b.energy_j_per_m - a.energy_j_per_m)
    }

    /// [`predict`](Self::predict) at a rise given in multiples of h_t.
    pub fn predict_ht(&self, rise_ht: f64) -> f64 {
        self.predict(rise_ht * self.h_t_m)
    }
}

// ---------------------------------------------------------------------------------------
// Parameters
// ---------------------------------------------------------------------------------------

/// Parameters of the Fig. 7 rule. Every field may be left out of the YAML and then takes
/// the [`Default`] value; all defaults except `threshold_factor` are assumptions, the paper
/// gives no numbers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ModeSwitchParams {
    /// `T_R = threshold_factor × E_W`; finite, > 0. Default 1 (the paper: `T_R` can equal
    /// `E_W`). Measured with `fig7_rule` (`tools/sweep_fig7.py`): on 100
    /// mode-switch courses 0.8 and 1 reach as many goals, and 1.25 rolls into blocks it
    /// should walk over (3 × the tip-overs and body contacts, 22 % more energy per metre); on
    /// 40 of them 1.5 (with windows of 2 s or more) and 2 reach fewer goals
    /// (docs/results/README.md).
    pub threshold_factor: f64,
    /// How long `E_R > T_R` must hold without a break before switching to walking (s);
    /// finite, >= 0. Default 1 s, one decision period of the mode-switch environment:
    /// measured as above, 3 s reached 28 goals of 100 against 21 (paired
    /// exact p = 0.14) and cost 11 % more energy per metre on the single-block courses both
    /// finished (the climb done 7.9 s later); neither is beyond chance, so the quickest
    /// response is kept.
    pub window_s: f64,
    /// Length of the sliding window that measures `E_R` (s); finite, > 0. Default 1 s.
    pub energy_window_s: f64,
    /// Path distance walked before returning to rolling, "one vehicle length" (m); finite,
    /// > 0. Default 0.94 m, the robot's tip-to-tip length (an assumption).
    pub walk_distance_m: f64,
    /// Sensed rises below this count as flat ground (m); finite, >= 0. Default 0.02 m
    /// (0.2 h_t: bumps the tracks roll over).
    pub min_rise_m: f64,
    /// After returning to rolling, time during which `E_R > T_R` is not counted (s);
    /// finite, >= 0. Not in the paper. Default 3 s, the roll hold of the scripted baseline
    /// (`cricket_gym.evaluate.fig7_rule`'s `roll_hold_s`, an assumption measured in the
    /// mode-switch environment, whose `E_R` window is 2 s and whose decisions come
    /// every 1 s): `E_R` over the first 2 s of rolling after a walk includes the change from the
    /// climb's stance into the rolling posture (598-602 J/m after a 1.5 h_t block, against
    /// 478 J/m predicted for walking on the flat top; 417 J/m by 3 s), and the rule walked
    /// again on the flat top; with holds of 0, 1, 2, 3 and 5 s, 2, 2, 4, 4 and 4 of 4
    /// single-block courses at 1.5 h_t reached the goal.
    pub cooldown_s: f64,
}

impl Default for ModeSwitchParams {
    fn default() -> Self {
        ModeSwitchParams {
            threshold_factor: 1.0,
            window_s: 1.0,
            energy_window_s: 1.0,
            walk_distance_m: 0.94,
            min_rise_m: 0.02,
            cooldown_s: 3.0,
        }
    }
}

impl ModeSwitchParams {
    /// Load and validate a parameter YAML file.
    pub fn from_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = read_file(path)?;
        Self::from_yaml(&text, &path.display().to_string())
    }

    /// Parse and validate parameter YAML text.
    pub fn from_yaml(text: &str, source_name: &str) -> Result<Self> {
        let p: ModeSwitchParams = parse_yaml(text, source_name)?;
        p.validate(source_name)?;
        Ok(p)
    }

    /// Check every value; errors are [`Error::Config`] naming the field.
    pub fn validate(&self, source_name: &str) -> Result<()> {
        let src = source_name;
        positive(src, "threshold_factor", self.threshold_factor)?;
        non_negative(src, "window_s", self.window_s)?;
        positive(src, "energy_window_s", self.energy_window_s)?;
        positive(src, "walk_distance_m", self.walk_distance_m)?;
        non_negative(src, "min_rise_m", self.min_rise_m)?;
        non_negative(src, "cooldown_s", self.cooldown_s)
    }
}

// ---------------------------------------------------------------------------------------
// The state machine
// ---------------------------------------------------------------------------------------

/// Locomotion mode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Mode {
    /// Rolling on the tracks: the default mode.
    #[default]
    Roll,
    /// Walking with the climbing gait.
    Walk,
}

impl Mode {
    /// 0 for rolling, 1 for walking (for observation vectors).
    pub fn index(self) -> usize {
        match self {
            Mode::Roll => 0,
            Mode::Walk => 1,
        }
    }
}

/// Snapshot of [`ModeSwitch`] for logging and observations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ModeSwitchStatus {
    /// The current mode.
    pub mode: Mode,
    /// Energy per metre over the sliding window in the current mode (J/m). While rolling
    /// this is `E_R`; while walking it is the measured walking cost. NaN until the window
    /// holds two samples with energy or distance, `+inf` for energy spent without moving.
    pub e_r_j_per_m: f64,
    /// Predicted walking energy per metre `E_W` at the last sensed rise (J/m).
    pub e_w_j_per_m: f64,
    /// Threshold `T_R = threshold_factor × E_W` (J/m).
    pub t_r_j_per_m: f64,
    /// The rise used for `E_W` (m): the sensed rise, or 0 when below `min_rise_m`.
    pub rise_m: f64,
    /// How long `E_R > T_R` has held without a break while rolling (s); 0 otherwise.
    pub above_threshold_s: f64,
    /// Path distance walked in the current walk (m); 0 while rolling.
    pub walked_m: f64,
    /// Number of mode changes so far (both directions).
    pub n_switches: u32,
    /// Number of walks started so far (roll → walk changes).
    pub n_walks: u32,
    /// Time spent rolling (s), summed between updates.
    pub time_rolling_s: f64,
    /// Time spent walking (s), summed between updates.
    pub time_walking_s: f64,
}

/// The Fig. 7 rule: roll by default, walk one vehicle length when rolling has cost more than
/// `T_R` per metre for `window_s`, then roll again. See the module documentation.
#[derive(Clone, Debug)]
pub struct ModeSwitch {
    params: ModeSwitchParams,
    table: WalkingEnergyTable,
    window: SlidingEnergyWindow,
    mode: Mode,
    last_time_s: Option<f64>,
    last_distance_m: f64,
    /// Time of the first update of the current unbroken run of `E_R > T_R`.
    above_since_s: Option<f64>,
    /// Path distance at the start of the current walk.
    walk_start_m: f64,
    /// No run of `E_R > T_R` starts before this time.
    cooldown_until_s: f64,
    rise_m: f64,
    e_w: f64,
    n_switches: u32,
    n_walks: u32,
    time_rolling_s: f64,
    time_walking_s: f64,
}

impl ModeSwitch {
    /// A rule in rolling mode with no samples yet; checks `params` and `table`.
    pub fn new(params: ModeSwitchParams, table: WalkingEnergyTable) -> Result<Self> {
        params.validate(IN_MEMORY)?;
        table.validate(IN_MEMORY)?;
        let window = SlidingEnergyWindow::new(params.energy_window_s)?;
        let e_w = table.predict(0.0);
        Ok(ModeSwitch {
            params,
            table,
            window,
            mode: Mode::Roll,
            last_time_s: None,
            last_distance_m: 0.0,
            above_since_s: None,
            walk_start_m: 0.0,
            cooldown_until_s: f64::NEG_INFINITY,
            rise_m: 0.0,
            e_w,
            n_switches: 0,
            n_walks: 0,
            time_rolling_s: 0.0,
            time_walking_s: 0.0,
        })
    }

    /// The parameters.
    pub fn params(&self) -> &ModeSwitchParams {
        &self.params
    }

    /// The walking energy table.
    pub fn table(&self) -> &WalkingEnergyTable {
        &self.table
    }

    /// The current mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Back to the state of [`new`](Self::new): rolling, no samples, counters at zero.
    pub fn reset(&mut self) {
        self.window.clear();
        self.mode = Mode::Roll;
        self.last_time_s = None;
        self.last_distance_m = 0.0;
        self.above_since_s = None;
        self.walk_start_m = 0.0;
        self.cooldown_until_s = f64::NEG_INFINITY;
        self.rise_m = 0.0;
        self.e_w = self.table.predict(0.0);
        self.n_switches = 0;
        self.n_walks = 0;
        self.time_rolling_s = 0.0;
        self.time_walking_s = 0.0;
    }

    /// One control step: the time (s), the cumulative energy of all motors (J), the
    /// cumulative path distance (m) and the rise of the obstacle ahead as sensed (m; below
    /// `min_rise_m`, negative or NaN means flat ground). Returns the mode to use from now on.
    ///
    /// Rolling: `E_R` (sliding window) is compared with `T_R = threshold_factor × E_W(rise)`;
    /// after `window_s` of `E_R > T_R` at every update (and not during the cooldown) the
    /// mode becomes [`Mode::Walk`]. `E_R` counts only once the window spans
    /// `energy_window_s`; NaN counts as not above, `+inf` (a stall) as above.
    /// Walking: once `walk_distance_m` of path has been covered since the switch the mode
    /// returns to [`Mode::Roll`]. Each change clears the energy window.
    ///
    /// A sample with a non-finite time, energy or distance, or a time earlier than the last
    /// accepted one, is ignored (the current mode is returned unchanged).
    pub fn update(
        &mut self,
        time_s: f64,
        cumulative_energy_j: f64,
        cumulative_distance_m: f64,
        sensed_rise_m: f64,
    ) -> Mode {
        let finite = time_s.is_finite()
            && cumulative_energy_j.is_finite()
            && cumulative_distance_m.is_finite();
        if !finite || self.last_time_s.is_some_and(|t| time_s < t) {
            return self.mode;
        }
        let dt = self.last_time_s.map_or(0.0, |t| time_s - t);
        match self.mode {
            Mode::Roll => self.time_rolling_s += dt,
            Mode::Walk => self.time_walking_s += dt,
        }
        self.last_time_s = Some(time_s);
        self.last_distance_m = cumulative_distance_m;

        self.rise_m = if sensed_rise_m >= self.params.min_rise_m {
            sensed_rise_m
        } else {
            0.0
        };
        self.e_w = self.table.predict(self.rise_m);
        self.window
            .push(time_s, cumulative_energy_j, cumulative_distance_m);

        match self.mode {
            Mode::Roll => {
                let e_r = self.window.energy_per_m();
                // NaN > x is false: an undefined E_R never counts as above.
                let above = self.window.is_full()
                    && e_r > self.t_r()
                    && time_s >= self.cooldown_until_s - TIME_EPS_S;
                if !above {
                    self.above_since_s = None;
                } else {
                    let since = *self.above_since_s.get_or_insert(time_s);
                    if time_s - since >= self.params.window_s - TIME_EPS_S {
                        self.start_walk(time_s, cumulative_energy_j, cumulative_distance_m);
                    }
                }
            }
            Mode::Walk => {
                if cumulative_distance_m - self.walk_start_m
                    >= self.params.walk_distance_m - RISE_TOL_M
                {
                    self.start_roll(time_s, cumulative_energy_j, cumulative_distance_m);
                }
            }
        }
        self.mode
    }

    /// The caller's report that the obstacle has been negotiated: if walking, return to
    /// rolling now (before `walk_distance_m`), starting the cooldown at the last update's
    /// time. Does nothing while rolling.
    pub fn obstacle_cleared(&mut self) {
        if self.mode == Mode::Walk {
            let t = self.last_time_s.unwrap_or(0.0);
            self.switch_to(Mode::Roll);
            self.cooldown_until_s = t + self.params.cooldown_s;
        }
    }

    fn switch_to(&mut self, mode: Mode) {
        self.mode = mode;
        self.n_switches += 1;
        self.above_since_s = None;
        self.window.clear();
    }

    /// Switch to walking; the new window starts with the switching sample.
    fn start_walk(&mut self, time_s: f64, energy_j: f64, distance_m: f64) {
        self.switch_to(Mode::Walk);
        self.n_walks += 1;
        self.walk_start_m = distance_m;
        self.window.push(time_s, energy_j, distance_m);
    }

    /// Switch back to rolling; the new window starts with the switching sample.
    fn start_roll(&mut self, time_s: f64, energy_j: f64, distance_m: f64) {
        self.switch_to(Mode::Roll);
        self.cooldown_until_s = time_s + self.params.cooldown_s;
        self.window.push(time_s, energy_j, distance_m);
    }

    /// `E_R` (J/m) while rolling, the walking cost while walking; see
    /// [`ModeSwitchStatus::e_r_j_per_m`].
    pub fn e_r(&self) -> f64 {
        self.window.energy_per_m()
    }

    /// `E_W` (J/m) at the last sensed rise.
    pub fn e_w(&self) -> f64 {
        self.e_w
    }

    /// `T_R = threshold_factor × E_W` (J/m).
    pub fn t_r(&self) -> f64 {
        self.params.threshold_factor * self.e_w
    }

    /// Everything worth logging, at the last update.
    pub fn status(&self) -> ModeSwitchStatus {
        let now = self.last_time_s.unwrap_or(0.0);
        ModeSwitchStatus {
            mode: self.mode,
            e_r_j_per_m: self.e_r(),
            e_w_j_per_m: self.e_w,
            t_r_j_per_m: self.t_r(),
            rise_m: self.rise_m,
            above_threshold_s: self.above_since_s.map_or(0.0, |t| now - t),
            walked_m: match self.mode {
                Mode::Walk => self.last_distance_m - self.walk_start_m,
                Mode::Roll => 0.0,
            },
            n_switches: self.n_switches,
            n_walks: self.n_walks,
            time_rolling_s: self.time_rolling_s,
            time_walking_s: self.time_walking_s,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.01;
    const H_T: f64 = 0.1;

    /// E_W: 400 J/m on flat ground, 300 J/m at 1 h_t, 320 at 2 h_t, 350 at 4 h_t.
    fn table() -> WalkingEnergyTable {
        WalkingEnergyTable::from_rises_ht(
            H_T,
            &[(0.0, 400.0), (1.0, 300.0), (2.0, 320.0), (4.0, 350.0)],
        )
        .unwrap()
    }

    fn params() -> ModeSwitchParams {
        ModeSwitchParams {
            threshold_factor: 1.0,
            window_s: 1.0,
            energy_window_s: 0.5,
            walk_distance_m: 0.94,
            min_rise_m: 0.02,
            cooldown_s: 0.0,
        }
    }

    fn config_field(e: Error) -> String {
        match e {
            Error::Config { field, .. } => field,
            other => panic!("expected a config error, got {other}"),
        }
    }

    /// One step of a scripted run: (mode returned, status after the update, time).
    struct Step {
        t: f64,
        mode: Mode,
        status: ModeSwitchStatus,
    }

    /// Drives the rule for `n` steps of [`DT`] at speed `v(t, mode)` (m/s) with a cost
    /// `c(t, mode)` (J/m) and a sensed rise `rise(t)`; the robot's mode is what the rule
    /// returned at the previous step.
    fn run(
        sw: &mut ModeSwitch,
        n: usize,
        v: impl Fn(f64, Mode) -> f64,
        c: impl Fn(f64, Mode) -> f64,
        rise: impl Fn(f64) -> f64,
    ) -> Vec<Step> {
        let (mut e, mut s) = (0.0, 0.0);
        let mut mode = sw.mode();
        let mut out = Vec::with_capacity(n + 1);
        for k in 0..=n {
            let t = k as f64 * DT;
            if k > 0 {
                let t0 = t - DT;
                let ds = v(t0, mode) * DT;
                e += c(t0, mode) * ds;
                s += ds;
            }
            mode = sw.update(t, e, s, rise(t));
            out.push(Step {
                t,
                mode,
                status: sw.status(),
            });
        }
        out
    }

    fn first_walk(steps: &[Step]) -> Option<&Step> {
        steps.iter().find(|s| s.mode == Mode::Walk)
    }

    #[test]
    fn interpolation_is_linear_and_clamped_at_the_ends() {
        let t = table();
        assert_eq!(t.predict(0.0), 400.0);
        assert!((t.predict(0.05) - 350.0).abs() < 1e-9);
        assert!((t.predict(0.1) - 300.0).abs() < 1e-9);
        assert!((t.predict(0.15) - 310.0).abs() < 1e-9);
        assert!((t.predict(0.3) - 335.0).abs() < 1e-9);
        assert!((t.predict_ht(3.0) - 335.0).abs() < 1e-9);
        assert_eq!(t.predict(-0.5), 400.0);
        assert_eq!(t.predict(0.4), 350.0);
        assert_eq!(t.predict(10.0), 350.0);
        assert!(t.predict(f64::NAN).is_nan());
        // A table without a flat-ground entry holds its first value down to rise 0.
        let t = WalkingEnergyTable::from_rises_ht(H_T, &[(1.0, 300.0), (2.0, 320.0)]).unwrap();
        assert_eq!(t.predict(0.0), 300.0);
        assert!((t.predict(0.12) - 304.0).abs() < 1e-9);
    }

    #[test]
    fn yaml_round_trip() {
        let mut t = table();
        t.source = Some("test table".into());
        let text = t.to_yaml().unwrap();
        let back = WalkingEnergyTable::from_yaml(&text, "round trip").unwrap();
        assert_eq!(back, t);
        // Through a file too.
        let path = std::env::temp_dir().join(format!(
            "cricket_walking_energy_{}.yaml",
            std::process::id()
        ));
        t.save(&path).unwrap();
        let back = WalkingEnergyTable::from_file(&path).unwrap();
        std::fs::remove_file(&path).ok();
        assert_eq!(back, t);
        // Parameters.
        let p = params();
        let text = serde_yaml::to_string(&p).unwrap();
        assert_eq!(ModeSwitchParams::from_yaml(&text, "p").unwrap(), p);
        // Missing parameter fields take the defaults.
        let p = ModeSwitchParams::from_yaml("window_s: 2.5\n", "p").unwrap();
        assert_eq!(p.window_s, 2.5);
        assert_eq!(p.walk_distance_m, 0.94);
        assert_eq!(p.threshold_factor, 1.0);
    }

    #[test]
    fn table_validation_errors_name_the_field() {
        let ok = "h_t_m: 0.1\npoints:\n  - {rise_ht: 0, rise_m: 0, energy_j_per_m: 400}\n  - {rise_ht: 1, rise_m: 0.1, energy_j_per_m: 300}\n";
        assert!(WalkingEnergyTable::from_yaml(ok, "t").is_ok());
        let cases = [
            (ok.replace("h_t_m: 0.1", "h_t_m: 0"), "h_t_m"),
            (
                "h_t_m: 0.1\npoints:\n  - {rise_ht: 1, rise_m: 0.1, energy_j_per_m: 300}\n"
                    .to_string(),
                "points",
            ),
            (
                ok.replace("rise_ht: 1, rise_m: 0.1", "rise_ht: 0, rise_m: 0"),
                "points[1].rise_m",
            ),
            (ok.replace("rise_m: 0.1", "rise_m: 0.2"), "points[1].rise_m"),
            (
                ok.replace("energy_j_per_m: 300", "energy_j_per_m: -1"),
                "points[1].energy_j_per_m",
            ),
            (
                ok.replace("energy_j_per_m: 400", "energy_j_per_m: .nan"),
                "points[0].energy_j_per_m",
            ),
            (
                ok.replace("rise_ht: 0, rise_m: 0", "rise_ht: -1, rise_m: -0.1"),
                "points[0].rise_ht",
            ),
            (
                ok.replace("energy_j_per_m: 300", "energy_j_per_m: 300, extra: 1"),
                "points[1]",
            ),
            (format!("{ok}bogus: 1\n"), "bogus"),
        ];
        for (text, field) in cases {
            let err = WalkingEnergyTable::from_yaml(&text, "t").unwrap_err();
            let msg = err.to_string();
            let got = config_field(err);
            assert!(
                got.starts_with(field) || msg.contains(field),
                "{field}: got {got} ({msg})"
            );
        }
        // Built in code, decreasing rises.
        let err = WalkingEnergyTable::from_rises_ht(H_T, &[(2.0, 1.0), (1.0, 1.0)]).unwrap_err();
        assert_eq!(config_field(err), "points[1].rise_m");
        // An invalid table is never written.
        let mut t = table();
        t.points.truncate(1);
        assert_eq!(config_field(t.to_yaml().unwrap_err()), "points");
    }

    #[test]
    fn params_validation_errors_name_the_field() {
        for (text, field) in [
            ("threshold_factor: 0", "threshold_factor"),
            ("window_s: -1", "window_s"),
            ("energy_window_s: 0", "energy_window_s"),
            ("walk_distance_m: .inf", "walk_distance_m"),
            ("min_rise_m: -0.01", "min_rise_m"),
            ("cooldown_s: .nan", "cooldown_s"),
        ] {
            let err = ModeSwitchParams::from_yaml(text, "p").unwrap_err();
            assert!(err.to_string().contains(field), "{err}");
            assert_eq!(config_field(err), field);
        }
        let err = ModeSwitchParams::from_yaml("hysteresis: 1", "p").unwrap_err();
        assert!(err.to_string().contains("hysteresis"), "{err}");
        let bad = ModeSwitchParams {
            window_s: f64::NAN,
            ..params()
        };
        assert_eq!(
            config_field(ModeSwitch::new(bad, table()).unwrap_err()),
            "window_s"
        );
    }

    #[test]
    fn stays_rolling_on_cheap_rolling_signal() {
        let mut sw = ModeSwitch::new(params(), table()).unwrap();
        // Rolling at 100 J/m in front of a 2 h_t stair (E_W = 320 J/m) for 20 s.
        let steps = run(&mut sw, 2000, |_, _| 0.3, |_, _| 100.0, |_| 0.2);
        assert!(steps.iter().all(|s| s.mode == Mode::Roll));
        let st = sw.status();
        assert_eq!(st.n_switches, 0);
        assert!((st.e_r_j_per_m - 100.0).abs() < 1e-6, "{}", st.e_r_j_per_m);
        assert!((st.e_w_j_per_m - 320.0).abs() < 1e-9);
        assert!((st.t_r_j_per_m - 320.0).abs() < 1e-9);
        assert!((st.time_rolling_s - 20.0).abs() < 1e-9);
        assert_eq!(st.time_walking_s, 0.0);
    }

    #[test]
    fn switches_after_exactly_the_time_window_and_not_before() {
        let p = params();
        let mut sw = ModeSwitch::new(p.clone(), table()).unwrap();
        // Cheap (100 J/m) until t = 3 s, then 600 J/m against a 1 h_t step (T_R = 300).
        let cost = |t: f64, _| if t < 3.0 { 100.0 } else { 600.0 };
        let steps = run(&mut sw, 1000, |_, _| 0.3, cost, |_| 0.1);
        let t_above = steps
            .iter()
            .find(|s| s.status.e_r_j_per_m > s.status.t_r_j_per_m)
            .unwrap()
            .t;
        assert!(
            t_above > 3.0 && t_above < 3.0 + p.energy_window_s,
            "{t_above}"
        );
        let walk = first_walk(&steps).unwrap();
        assert!(
            (walk.t - (t_above + p.window_s)).abs() < 1e-6,
            "switched at {} s, E_R above T_R since {t_above} s",
            walk.t
        );
        for s in steps.iter().filter(|s| s.t < walk.t) {
            assert_eq!(s.mode, Mode::Roll, "walking early at {} s", s.t);
        }
        assert_eq!(walk.status.n_walks, 1);
        assert_eq!(walk.status.n_switches, 1);

        // From the first sample on expensive ground: window fill, then the time window.
        let mut sw = ModeSwitch::new(p.clone(), table()).unwrap();
        let steps = run(&mut sw, 300, |_, _| 0.3, |_, _| 600.0, |_| 0.1);
        let walk = first_walk(&steps).unwrap();
        assert!(
            (walk.t - (p.energy_window_s + p.window_s)).abs() < 1e-6,
            "{}",
            walk.t
        );
    }

    #[test]
    fn brief_spike_shorter_than_the_window_does_not_switch() {
        let p = params();
        let mut sw = ModeSwitch::new(p.clone(), table()).unwrap();
        // 100 J/m with a 0.3 s burst of 2000 J/m at t = 4 s: E_R (0.5 s window) exceeds
        // T_R for less than 0.3 + 0.5 = 0.8 s < window_s = 1 s.
        let cost = |t: f64, _| {
            if (4.0..4.3).contains(&t) {
                2000.0
            } else {
                100.0
            }
        };
        let steps = run(&mut sw, 1000, |_, _| 0.3, cost, |_| 0.1);
        let max_above = steps
            .iter()
            .map(|s| s.status.above_threshold_s)
            .fold(0.0, f64::max);
        assert!(max_above > 0.3, "the spike should exceed T_R: {max_above}");
        assert!(max_above < p.window_s, "{max_above}");
        assert!(steps.iter().all(|s| s.mode == Mode::Roll));
        assert_eq!(sw.status().n_switches, 0);
    }

    #[test]
    fn a_stall_counts_as_expensive_rolling_and_standing_idle_does_not() {
        let p = params();
        // Rolling at 100 J/m, then from t = 2 s stuck: 5 W drawn without moving.
        let mut sw = ModeSwitch::new(p.clone(), table()).unwrap();
        let (mut e, mut s) = (0.0, 0.0);
        let mut walked_at = None;
        for k in 0..=500 {
            let t = k as f64 * DT;
            if k > 0 && t - DT < 2.0 {
                e += 100.0 * 0.3 * DT;
                s += 0.3 * DT;
            } else if k > 0 {
                e += 5.0 * DT;
            }
            if sw.update(t, e, s, 0.1) == Mode::Walk && walked_at.is_none() {
                walked_at = Some(t);
            }
        }
        let t = walked_at.expect("a stall should switch to walking");
        // E_R passes T_R while the window still holds some motion and is +inf from 2.5 s
        // (no distance in the window); the switch follows window_s later.
        assert!(t > 2.0 + p.window_s, "{t}");
        assert!(t <= 2.0 + p.energy_window_s + p.window_s + 1e-6, "{t}");
        // Standing still without spending energy: E_R is undefined, never above T_R.
        let mut sw = ModeSwitch::new(p, table()).unwrap();
        let steps = run(&mut sw, 500, |_, _| 0.0, |_, _| 100.0, |_| 0.1);
        assert!(steps.iter().all(|s| s.mode == Mode::Roll));
        assert!(sw.e_r().is_nan());
    }

    #[test]
    fn returns_to_rolling_after_the_walk_distance() {
        let p = params();
        let mut sw = ModeSwitch::new(p.clone(), table()).unwrap();
        // Expensive rolling (600 J/m); walking at 0.05 m/s.
        let v = |_, m| if m == Mode::Walk { 0.05 } else { 0.3 };
        let steps = run(&mut sw, 4000, v, |_, _| 600.0, |_| 0.1);
        let i_walk = steps.iter().position(|s| s.mode == Mode::Walk).unwrap();
        let i_roll = i_walk
            + steps[i_walk..]
                .iter()
                .position(|s| s.mode == Mode::Roll)
                .unwrap();
        let walk_s = steps[i_roll].t - steps[i_walk].t;
        // 0.94 m at 0.05 m/s = 18.8 s.
        assert!(
            (walk_s - p.walk_distance_m / 0.05).abs() < 1.5 * DT,
            "{walk_s}"
        );
        let last_walk = &steps[i_roll - 1].status;
        assert!(last_walk.walked_m < p.walk_distance_m);
        assert!(last_walk.walked_m > p.walk_distance_m - 0.05 * DT - 1e-9);
        assert_eq!(steps[i_roll].status.n_switches, 2);
        assert_eq!(steps[i_roll].status.walked_m, 0.0);
        let st = &steps[i_roll].status;
        assert!((st.time_walking_s - walk_s).abs() < 1e-6);
        assert!((st.time_rolling_s + st.time_walking_s - steps[i_roll].t).abs() < 1e-6);

        // obstacle_cleared() ends a walk early.
        let mut sw = ModeSwitch::new(p.clone(), table()).unwrap();
        let steps = run(&mut sw, 200, v, |_, _| 600.0, |_| 0.1);
        assert_eq!(steps.last().unwrap().mode, Mode::Walk);
        sw.obstacle_cleared();
        assert_eq!(sw.mode(), Mode::Roll);
        assert_eq!(sw.status().n_switches, 2);
        sw.obstacle_cleared();
        assert_eq!(sw.status().n_switches, 2);
        sw.reset();
        assert_eq!(sw.status().n_switches, 0);
        assert_eq!(sw.status().time_rolling_s, 0.0);
    }

    #[test]
    fn below_min_rise_counts_as_flat_ground() {
        let mut sw = ModeSwitch::new(params(), table()).unwrap();
        // 350 J/m rolling: above T_R at 1 h_t (300), below flat walking (400).
        let steps = run(&mut sw, 1000, |_, _| 0.3, |_, _| 350.0, |_| 0.01);
        assert!(steps.iter().all(|s| s.mode == Mode::Roll));
        assert_eq!(sw.status().rise_m, 0.0);
        assert_eq!(sw.e_w(), 400.0);
        let mut sw = ModeSwitch::new(params(), table()).unwrap();
        let steps = run(&mut sw, 1000, |_, _| 0.3, |_, _| 350.0, |_| 0.1);
        assert!(first_walk(&steps).is_some());
    }

    #[test]
    fn no_chattering_around_the_threshold() {
        // Rolling cost hovering around T_R = 300 J/m (1 h_t step): ±10 % sine of period
        // 3 s, for 120 s; walking at 0.3 m/s (a 3.1 s walk).
        let p = ModeSwitchParams {
            cooldown_s: 2.0,
            ..params()
        };
        let mut sw = ModeSwitch::new(p.clone(), table()).unwrap();
        let cost = |t: f64, _| 300.0 * (1.0 + 0.1 * (std::f64::consts::TAU * t / 3.0).sin());
        let v = |_, _| 0.3;
        let steps = run(&mut sw, 12000, v, cost, |_| 0.1);
        let st = sw.status();
        // Each cycle takes at least the walk (3.1 s) plus cooldown + window: the count is
        // bounded, and every rolling spell between walks lasts at least cooldown + window.
        let min_cycle = p.walk_distance_m / 0.3 + p.cooldown_s + p.window_s;
        let bound = 2 * (120.0 / min_cycle).ceil() as u32;
        assert!(
            st.n_switches <= bound,
            "{} switches > {bound}",
            st.n_switches
        );
        let mut roll_start = None;
        for w in steps.windows(2) {
            if w[0].mode == Mode::Walk && w[1].mode == Mode::Roll {
                roll_start = Some(w[1].t);
            }
            if w[0].mode == Mode::Roll && w[1].mode == Mode::Walk {
                if let Some(t0) = roll_start {
                    let dwell = w[1].t - t0;
                    assert!(
                        dwell >= p.cooldown_s + p.window_s - 1e-6,
                        "rolled only {dwell} s"
                    );
                }
            }
        }
        // Square wave exactly at the threshold on average never holds E_R above it.
        let mut sw = ModeSwitch::new(params(), table()).unwrap();
        let cost = |t: f64, _| {
            let sq = if (t / 0.2).floor() as i64 % 2 == 0 {
                1.0
            } else {
                -1.0
            };
            300.0 * (0.98 + 0.5 * sq)
        };
        let steps = run(&mut sw, 6000, |_, _| 0.3, cost, |_| 0.1);
        assert!(steps
            .iter()
            .any(|s| s.status.e_r_j_per_m > s.status.t_r_j_per_m));
        assert_eq!(sw.status().n_switches, 0);
    }

    #[test]
    fn bad_samples_are_ignored() {
        let mut sw = ModeSwitch::new(params(), table()).unwrap();
        assert_eq!(sw.update(0.0, 0.0, 0.0, 0.0), Mode::Roll);
        assert_eq!(sw.update(1.0, 10.0, 1.0, f64::NAN), Mode::Roll);
        assert_eq!(sw.update(0.5, 20.0, 2.0, 0.0), Mode::Roll);
        assert_eq!(sw.update(f64::NAN, 20.0, 2.0, 0.0), Mode::Roll);
        assert_eq!(sw.update(2.0, f64::INFINITY, 2.0, 0.0), Mode::Roll);
        let st = sw.status();
        assert!((st.time_rolling_s - 1.0).abs() < 1e-12);
        assert!((st.e_r_j_per_m - 10.0).abs() < 1e-12);
        assert_eq!(st.rise_m, 0.0);
    }
}
