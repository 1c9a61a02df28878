//! Terrain generator: flat ground, a staircase, or a random obstacle course.
//!
//! World frame: X forward (the robot climbs along +X), Y left, Z up, metres.
//! The floor is the plane `z = 0`; the physics code adds it itself, so it is **not**
//! one of the boxes here. Every other piece of terrain is an axis-aligned solid
//! [`TerrainBox`] standing on the floor (`min[2] == 0`). The physics code turns the
//! boxes into fixed cuboid colliders; the Python layer builds observation scans from
//! [`Terrain::height_at`] / [`Terrain::scan`].
//!
//! Boxes are half-open in x and y (`[min, max)`), so adjacent boxes (stair steps)
//! share a face without overlapping, and a point exactly on a riser belongs to the
//! higher step.

use rand::Rng;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};

/// Friction coefficient used where none is given (e.g. [`TerrainKind::Flat`]).
///
/// Assumption: the paper does not state the ground friction; 0.8 is a typical
/// rubber-on-concrete value.
pub const DEFAULT_FRICTION: f64 = 0.8;

/// Depth (along x) of each step of a short staircase in a random course, metres.
pub const COURSE_STAIR_TREAD_M: f64 = 0.6;

/// One axis-aligned solid box of terrain.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TerrainBox {
    /// Lower corner `[x, y, z]`, metres (`z` is always 0: boxes stand on the floor).
    pub min: [f64; 3],
    /// Upper corner `[x, y, z]`, metres; `max[2]` is the box's top height.
    pub max: [f64; 3],
    /// Coulomb friction coefficient of the box's surfaces.
    pub friction: f64,
}

impl TerrainBox {
    /// Whether `(x, y)` lies in the box's footprint, half-open `[min, max)` in x and y.
    fn contains_xy(&self, x: f64, y: f64) -> bool {
        self.min[0] <= x && x < self.max[0] && self.min[1] <= y && y < self.max[1]
    }
}

/// Parameters of a straight staircase climbed along +X.
///
/// Missing fields take their [`Default`] values when deserialised; unknown fields
/// are rejected.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct StairsSpec {
    /// Length of the flat floor from x = 0 to the first riser, metres (≥ 0).
    /// Default 1.0 (assumption: the paper is silent; enough for the robot to start
    /// fully on the floor).
    pub run_in_m: f64,
    /// Number of steps (≥ 1). Default 1 (a single step).
    pub n_steps: usize,
    /// Rise of each step in multiples of the track height `h_t_m` (> 0, any real).
    /// Default 1.0.
    pub rise_ht: f64,
    /// Track height h_t, metres (> 0). Default 0.1.
    pub h_t_m: f64,
    /// Depth (going) of each step along x, metres (> 0). Default 0.6 (assumption: the
    /// paper is silent; longer than a track so the robot can rest on one tread).
    pub tread_m: f64,
    /// Width of the staircase along y, centred on y = 0, metres (> 0). Default 2.0
    /// (assumption: the paper is silent; wider than the 0.6 m robot).
    pub width_m: f64,
    /// Extra length of the top landing beyond the last tread, metres (≥ 0).
    /// Default 1.5 (assumption: the paper is silent; room for the whole robot on top).
    pub landing_m: f64,
    /// Friction coefficient of the steps and the floor (≥ 0). Default 0.8
    /// (assumption: the paper is silent, see [`DEFAULT_FRICTION`]).
    pub friction: f64,
    /// The same steps going down along +X: the robot starts on the top level (a platform
    /// from x = −[`DESCENT_PLATFORM_M`] to `run_in_m`) and ends on the floor. Default false.
    pub descending: bool,
}

/// How far behind x = 0 the top platform of a descending staircase reaches (m): room for
/// the whole robot on it.
pub const DESCENT_PLATFORM_M: f64 = 2.0;

impl Default for StairsSpec {
    fn default() -> Self {
        StairsSpec {
            run_in_m: 1.0,
            n_steps: 1,
            rise_ht: 1.0,
            h_t_m: 0.1,
            tread_m: 0.6,
            width_m: 2.0,
            landing_m: 1.5,
            friction: DEFAULT_FRICTION,
            descending: false,
        }
    }
}

/// Parameters of a random obstacle course (rolling/walking mode-switch task).
///
/// Missing fields take their [`Default`] values when deserialised; unknown fields
/// are rejected. All defaults are assumptions (the paper is silent on them).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct CourseSpec {
    /// Total course length along x, metres (> 0, > `run_in_m`); also the goal x.
    /// Default 12.
    pub length_m: f64,
    /// Track height h_t, metres (> 0). Default 0.1.
    pub h_t_m: f64,
    /// Lowest block height / stair rise in multiples of h_t (≥ 0). Default 0.
    pub min_height_ht: f64,
    /// Highest block height / stair rise in multiples of h_t (≥ `min_height_ht`).
    /// Default 4.
    pub max_height_ht: f64,
    /// Shortest flat gap before a feature, metres (≥ 0). Default 1.5.
    pub min_gap_m: f64,
    /// Longest flat gap before a feature, metres (≥ `min_gap_m`). Default 3.0.
    pub max_gap_m: f64,
    /// Shortest block depth along x, metres (> 0). Default 0.4.
    pub min_depth_m: f64,
    /// Longest block depth along x, metres (≥ `min_depth_m`). Default 1.2.
    pub max_depth_m: f64,
    /// Course width along y, centred on y = 0, metres (> 0). Default 2.
    pub width_m: f64,
    /// Friction coefficient of boxes and floor (≥ 0). Default 0.8.
    pub friction: f64,
    /// Flat floor before the first gap, metres (≥ 0, < `length_m`). Default 1.0.
    pub run_in_m: f64,
    /// Probability that a feature is a short staircase instead of a block, in [0, 1].
    /// Default 0.25.
    pub stairs_probability: f64,
}

impl Default for CourseSpec {
    fn default() -> Self {
        CourseSpec {
            length_m: 12.0,
            h_t_m: 0.1,
            min_height_ht: 0.0,
            max_height_ht: 4.0,
            min_gap_m: 1.5,
            max_gap_m: 3.0,
            min_depth_m: 0.4,
            max_depth_m: 1.2,
            width_m: 2.0,
            friction: DEFAULT_FRICTION,
            run_in_m: 1.0,
            stairs_probability: 0.25,
        }
    }
}

/// Which terrain to build (see [`Terrain::build`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum TerrainKind {
    /// Bare floor with friction [`DEFAULT_FRICTION`].
    Flat,
    /// A staircase.
    Stairs(StairsSpec),
    /// A random obstacle course, deterministic from `seed`.
    Course {
        /// Course parameters.
        #[serde(default)]
        spec: CourseSpec,
        /// Seed of the `ChaCha8Rng` that draws the features.
        #[serde(default)]
        seed: u64,
    },
}

/// A feature the robot meets along +X (a riser with the tread behind it, or a block).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Obstacle {
    /// x of the feature's front face (the riser), metres.
    pub x_start_m: f64,
    /// x where the feature's top surface ends, metres.
    pub x_end_m: f64,
    /// Height of the feature's top above the floor, metres.
    pub height_m: f64,
}

/// A built terrain: boxes on the floor plus task metadata.
#[derive(Clone, Debug, PartialEq)]
pub struct Terrain {
    /// Solid boxes standing on the floor; pairwise non-overlapping.
    pub boxes: Vec<TerrainBox>,
    /// Friction coefficient of the floor plane z = 0.
    pub floor_friction: f64,
    /// Features in the order the robot meets them (increasing `x_start_m`).
    pub obstacles: Vec<Obstacle>,
    /// `"flat"`, `"stairs"` or `"course"`.
    pub kind_name: &'static str,
    /// Task goal along x, metres: the robot has succeeded when all four tracks are
    /// beyond it (`x > goal_x_m`). [`f64::INFINITY`] for flat ground (no goal).
    pub goal_x_m: f64,
    /// Height of the final level the robot should reach, metres (top of the
    /// staircase; 0 for flat ground and courses).
    pub top_z_m: f64,
}

fn check_finite(name: &str, v: f64) -> Result<()> {
    if v.is_finite() {
        Ok(())
    } else {
        Err(Error::invalid(name, format!("must be finite, got {v}")))
    }
}

fn check_non_negative(name: &str, v: f64) -> Result<()> {
    check_finite(name, v)?;
    if v >= 0.0 {
        Ok(())
    } else {
        Err(Error::invalid(
            name,
            format!("must be finite and >= 0, got {v}"),
        ))
    }
}

/// Largest terrain extent (m) of any length, depth, gap or width: far larger boxes break
/// the f32 collision geometry (parry's EPA panics on a 1e20 m box).
pub const MAX_EXTENT_M: f64 = 1e3;

/// Largest track height `h_t_m` (m) a terrain accepts (the robot's is 0.1 m).
pub const MAX_H_T_M: f64 = 1.0;

/// Largest height or rise in track heights (`rise_ht`, `*_height_ht`): 100 h_t.
pub const MAX_HEIGHT_HT: f64 = 100.0;

/// Most steps of a staircase.
pub const MAX_STAIRS_STEPS: usize = 100;

/// Shortest `min_depth_m` of a course block (m). With `length_m` at most [`MAX_EXTENT_M`]
/// a course has at most `MAX_EXTENT_M / MIN_COURSE_DEPTH_M` features.
pub const MIN_COURSE_DEPTH_M: f64 = 0.01;

/// `v` must be finite, `>= lo` (`> lo` when `open_low`) and `<= hi`; `why` says what the
/// range is about.
fn check_range(name: &str, v: f64, lo: f64, hi: f64, open_low: bool, why: &str) -> Result<()> {
    let low_ok = if open_low { v > lo } else { v >= lo };
    if v.is_finite() && low_ok && v <= hi {
        Ok(())
    } else {
        let op = if open_low { ">" } else { ">=" };
        Err(Error::invalid(
            name,
            format!("must be finite, {op} {lo} and <= {hi} ({why}), got {v}"),
        ))
    }
}

/// A length in `[0, MAX_EXTENT_M]` m (`open_low`: > 0).
fn check_extent(name: &str, v: f64, open_low: bool) -> Result<()> {
    check_range(
        name,
        v,
        0.0,
        MAX_EXTENT_M,
        open_low,
        "metres; larger terrain breaks the f32 collision geometry",
    )
}

fn check_h_t(v: f64) -> Result<()> {
    check_range(
        "h_t_m",
        v,
        0.0,
        MAX_H_T_M,
        true,
        "metres; the robot's track height is 0.1 m",
    )
}

fn check_height_ht(name: &str, v: f64, open_low: bool) -> Result<()> {
    check_range(name, v, 0.0, MAX_HEIGHT_HT, open_low, "track heights h_t")
}

fn check_min_max(min_name: &str, min: f64, max_name: &str, max: f64) -> Result<()> {
    if min <= max {
        Ok(())
    } else {
        Err(Error::invalid(
            min_name,
            format!("must be <= {max_name} ({max}), got {min}"),
        ))
    }
}

impl StairsSpec {
    /// Checks every field's range.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] whose `name` is the offending field and whose message
    /// states the allowed range.
    pub fn validate(&self) -> Result<()> {
        check_extent("run_in_m", self.run_in_m, false)?;
        if !(1..=MAX_STAIRS_STEPS).contains(&self.n_steps) {
            return Err(Error::invalid(
                "n_steps",
                format!(
                    "must be in [1, {MAX_STAIRS_STEPS}] (one terrain box each), got {}",
                    self.n_steps
                ),
            ));
        }
        check_height_ht("rise_ht", self.rise_ht, true)?;
        check_h_t(self.h_t_m)?;
        check_extent("tread_m", self.tread_m, true)?;
        check_extent("width_m", self.width_m, true)?;
        check_extent("landing_m", self.landing_m, false)?;
        check_non_negative("friction", self.friction)?;
        Ok(())
    }

    /// Rise of one step, metres (`rise_ht · h_t_m`).
    pub fn rise_m(&self) -> f64 {
        self.rise_ht * self.h_t_m
    }
}

impl CourseSpec {
    /// Checks every field's range.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] whose `name` is the offending field and whose message
    /// states the allowed range.
    pub fn validate(&self) -> Result<()> {
        check_extent("length_m", self.length_m, true)?;
        check_h_t(self.h_t_m)?;
        check_height_ht("min_height_ht", self.min_height_ht, false)?;
        check_height_ht("max_height_ht", self.max_height_ht, false)?;
        check_min_max(
            "min_height_ht",
            self.min_height_ht,
            "max_height_ht",
            self.max_height_ht,
        )?;
        check_extent("min_gap_m", self.min_gap_m, false)?;
        check_extent("max_gap_m", self.max_gap_m, false)?;
        check_min_max("min_gap_m", self.min_gap_m, "max_gap_m", self.max_gap_m)?;
        check_range(
            "min_depth_m",
            self.min_depth_m,
            MIN_COURSE_DEPTH_M,
            MAX_EXTENT_M,
            false,
            "metres; a shallower block would let the course hold an unbounded number of \
             features",
        )?;
        check_extent("max_depth_m", self.max_depth_m, true)?;
        check_min_max(
            "min_depth_m",
            self.min_depth_m,
            "max_depth_m",
            self.max_depth_m,
        )?;
        check_extent("width_m", self.width_m, true)?;
        check_non_negative("friction", self.friction)?;
        check_extent("run_in_m", self.run_in_m, false)?;
        if self.run_in_m >= self.length_m {
            return Err(Error::invalid(
                "run_in_m",
                format!(
                    "must be < length_m ({}), got {}",
                    self.length_m, self.run_in_m
                ),
            ));
        }
        if !(0.0..=1.0).contains(&self.stairs_probability) {
            return Err(Error::invalid(
                "stairs_probability",
                format!("must be in [0, 1], got {}", self.stairs_probability),
            ));
        }
        Ok(())
    }
}

impl Terrain {
    /// Bare floor with the given friction: no boxes, no obstacles, `goal_x_m` =
    /// [`f64::INFINITY`] (no goal), `top_z_m` = 0. `friction` is not validated.
    pub fn flat(friction: f64) -> Terrain {
        Terrain {
            boxes: Vec::new(),
            floor_friction: friction,
            obstacles: Vec::new(),
            kind_name: "flat",
            goal_x_m: f64::INFINITY,
            top_z_m: 0.0,
        }
    }

    /// A staircase: flat floor from x = 0 to `run_in_m`, then `n_steps` steps of rise
    /// `rise_ht · h_t_m` and depth `tread_m`.
    ///
    /// Step k (1-based) is one solid box from z = 0 to z = k·rise over
    /// x ∈ [run_in + (k−1)·tread, run_in + k·tread); the last step's box is longer by
    /// `landing_m` (the top landing). y ∈ [−width/2, width/2). One [`Obstacle`] per
    /// riser. `goal_x_m` is the x of the last riser (run_in + (n−1)·tread): the robot
    /// has climbed when all four tracks are beyond the last riser, x > `goal_x_m`.
    /// `top_z_m` = n·rise.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the field if the spec is out of range
    /// (see [`StairsSpec::validate`]).
    pub fn stairs(spec: &StairsSpec) -> Result<Terrain> {
        spec.validate()?;
        if spec.descending {
            return Ok(Terrain::descent(spec));
        }
        let rise = spec.rise_m();
        let n = spec.n_steps;
        let steps = (1..=n).map(|k| {
            let x0 = spec.run_in_m + (k - 1) as f64 * spec.tread_m;
            let mut x1 = spec.run_in_m + k as f64 * spec.tread_m;
            if k == n {
                x1 += spec.landing_m;
            }
            (x0, x1, k as f64 * rise)
        });
        Ok(Terrain::steps(spec, steps, n as f64 * rise))
    }

    /// A descending staircase (`spec` validated, `descending` set): the top platform at
    /// `n_steps · rise` from x = −[`DESCENT_PLATFORM_M`] to `run_in_m`, then steps down of
    /// depth `tread_m`, box k (1-based, k < n) at height (n − k)·rise over
    /// x ∈ [run_in + (k−1)·tread, run_in + k·tread), then the floor. `goal_x_m` is the
    /// last edge (run_in + (n−1)·tread): the robot has descended when all four tracks rest
    /// on the floor beyond it. `top_z_m`, the level the climb ends on, is 0.
    fn descent(spec: &StairsSpec) -> Terrain {
        let rise = spec.rise_m();
        let n = spec.n_steps;
        let steps = (0..n).map(|k| {
            let x0 = if k == 0 {
                -DESCENT_PLATFORM_M
            } else {
                spec.run_in_m + (k - 1) as f64 * spec.tread_m
            };
            let x1 = spec.run_in_m + k as f64 * spec.tread_m;
            (x0, x1, (n - k) as f64 * rise)
        });
        Terrain::steps(spec, steps, 0.0)
    }

    /// A staircase of `spec`'s width and friction from its steps `(x0, x1, top)` (each one
    /// box from the floor and one [`Obstacle`]), its goal the last edge
    /// (run_in + (n−1)·tread), ending on level `top_z_m`.
    fn steps(
        spec: &StairsSpec,
        steps: impl Iterator<Item = (f64, f64, f64)>,
        top_z_m: f64,
    ) -> Terrain {
        let half_w = 0.5 * spec.width_m;
        let (boxes, obstacles) = steps
            .map(|(x0, x1, top)| {
                (
                    TerrainBox {
                        min: [x0, -half_w, 0.0],
                        max: [x1, half_w, top],
                        friction: spec.friction,
                    },
                    Obstacle {
                        x_start_m: x0,
                        x_end_m: x1,
                        height_m: top,
                    },
                )
            })
            .unzip();
        Terrain {
            boxes,
            floor_friction: spec.friction,
            obstacles,
            kind_name: "stairs",
            goal_x_m: spec.run_in_m + (spec.n_steps - 1) as f64 * spec.tread_m,
            top_z_m,
        }
    }

    /// A random obstacle course from x = `run_in_m` to `length_m`, deterministic from
    /// `seed` (a `ChaCha8Rng`, the only randomness).
    ///
    /// Repeatedly, in this draw order: a flat gap uniform in [min_gap, max_gap]; a
    /// uniform u ∈ [0, 1) — if u < `stairs_probability` a short staircase: the step
    /// count (2 or 3) then one rise uniform in [min, max]·h_t, each step
    /// [`COURSE_STAIR_TREAD_M`] deep (the top step ends in a drop back to the floor);
    /// otherwise a block: height uniform in [min_height_ht, max_height_ht]·h_t then
    /// depth uniform in [min_depth, max_depth]. A height/rise of 0 is a flat stretch
    /// with no box and no obstacle. Generation stops at the first gap or feature that
    /// would end beyond `length_m`. Every box (block or step) is also an [`Obstacle`].
    /// `goal_x_m` = `length_m`, `top_z_m` = 0.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] naming the field if the spec is out of range
    /// (see [`CourseSpec::validate`]).
    pub fn course(spec: &CourseSpec, seed: u64) -> Result<Terrain> {
        spec.validate()?;
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let half_w = 0.5 * spec.width_m;
        let h_lo = spec.min_height_ht * spec.h_t_m;
        let h_hi = spec.max_height_ht * spec.h_t_m;
        let mut boxes = Vec::new();
        let mut obstacles = Vec::new();
        let mut x = spec.run_in_m;
        loop {
            let gap = rng.random_range(spec.min_gap_m..=spec.max_gap_m);
            x += gap;
            if x >= spec.length_m {
                break;
            }
            let u: f64 = rng.random();
            if u < spec.stairs_probability {
                let steps: usize = rng.random_range(2..=3);
                let rise = rng.random_range(h_lo..=h_hi);
                let end = x + steps as f64 * COURSE_STAIR_TREAD_M;
                if end > spec.length_m {
                    break;
                }
                if rise > 0.0 {
                    for k in 1..=steps {
                        let x0 = x + (k - 1) as f64 * COURSE_STAIR_TREAD_M;
                        let x1 = if k == steps {
                            end
                        } else {
                            x + k as f64 * COURSE_STAIR_TREAD_M
                        };
                        let top = k as f64 * rise;
                        boxes.push(TerrainBox {
                            min: [x0, -half_w, 0.0],
                            max: [x1, half_w, top],
                            friction: spec.friction,
                        });
                        obstacles.push(Obstacle {
                            x_start_m: x0,
                            x_end_m: x1,
                            height_m: top,
                        });
                    }
                }
                x = end;
            } else {
                let height = rng.random_range(h_lo..=h_hi);
                let depth = rng.random_range(spec.min_depth_m..=spec.max_depth_m);
                let end = x + depth;
                if end > spec.length_m {
                    break;
                }
                if height > 0.0 {
                    boxes.push(TerrainBox {
                        min: [x, -half_w, 0.0],
                        max: [end, half_w, height],
                        friction: spec.friction,
                    });
                    obstacles.push(Obstacle {
                        x_start_m: x,
                        x_end_m: end,
                        height_m: height,
                    });
                }
                x = end;
            }
        }
        Ok(Terrain {
            boxes,
            floor_friction: spec.friction,
            obstacles,
            kind_name: "course",
            goal_x_m: spec.length_m,
            top_z_m: 0.0,
        })
    }

    /// Builds the terrain `kind` describes ([`TerrainKind::Flat`] uses
    /// [`DEFAULT_FRICTION`]).
    ///
    /// # Errors
    /// As [`Terrain::stairs`] and [`Terrain::course`].
    pub fn build(kind: &TerrainKind) -> Result<Terrain> {
        match kind {
            TerrainKind::Flat => Ok(Terrain::flat(DEFAULT_FRICTION)),
            TerrainKind::Stairs(spec) => Terrain::stairs(spec),
            TerrainKind::Course { spec, seed } => Terrain::course(spec, *seed),
        }
    }

    /// Terrain height at `(x, y)`: the highest top of the boxes whose footprint
    /// (half-open `[min, max)` in x and y) contains the point, else 0 (the floor).
    /// NaN coordinates give 0.
    pub fn height_at(&self, x: f64, y: f64) -> f64 {
        self.boxes
            .iter()
            .filter(|b| b.contains_xy(x, y))
            .fold(0.0, |h, b| h.max(b.max[2]))
    }

    /// Heights on a grid in the frame of a robot at `(x, y)` with heading `yaw`
    /// (radians, about +Z). Point (f, l) is at
    /// `(x + f·cos yaw − l·sin yaw, y + f·sin yaw + l·cos yaw)`; forward offsets are
    /// the outer index, lateral (left-positive) the inner:
    /// `out[i·lateral_m.len() + j]` = height at (`forward_m[i]`, `lateral_m[j]`).
    /// Does not allocate.
    ///
    /// # Panics
    /// If `out.len() != forward_m.len() * lateral_m.len()`.
    pub fn scan(
        &self,
        x: f64,
        y: f64,
        yaw: f64,
        forward_m: &[f64],
        lateral_m: &[f64],
        out: &mut [f64],
    ) {
        assert_eq!(
            out.len(),
            forward_m.len() * lateral_m.len(),
            "scan: out.len() must equal forward_m.len() * lateral_m.len()"
        );
        let (s, c) = yaw.sin_cos();
        let nl = lateral_m.len();
        for (i, &f) in forward_m.iter().enumerate() {
            for (j, &l) in lateral_m.iter().enumerate() {
                let px = x + f * c - l * s;
                let py = y + f * s + l * c;
                out[i * nl + j] = self.height_at(px, py);
            }
        }
    }

    /// Highest terrain along the segment from `(x0, y)` to `(x1, y)` (either order,
    /// endpoints included), computed exactly from the box extents: the highest top of
    /// the boxes whose y-range `[min, max)` contains `y` and whose x-range
    /// `[min, max)` meets the segment; 0 if none.
    pub fn max_height_between(&self, x0: f64, x1: f64, y: f64) -> f64 {
        let (lo, hi) = if x0 <= x1 { (x0, x1) } else { (x1, x0) };
        self.boxes
            .iter()
            .filter(|b| b.min[1] <= y && y < b.max[1] && b.min[0] <= hi && b.max[0] > lo)
            .fold(0.0, |h, b| h.max(b.max[2]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EPS: f64 = 1e-9;

    fn boxes_overlap(a: &TerrainBox, b: &TerrainBox) -> bool {
        (0..3).all(|i| a.min[i] < b.max[i] && b.min[i] < a.max[i])
    }

    fn assert_no_overlap(boxes: &[TerrainBox]) {
        for (i, a) in boxes.iter().enumerate() {
            for b in &boxes[i + 1..] {
                assert!(!boxes_overlap(a, b), "boxes overlap: {a:?} and {b:?}");
            }
        }
    }

    fn invalid_name(r: Result<Terrain>) -> (String, String) {
        match r {
            Err(Error::InvalidInput { name, message }) => (name, message),
            other => panic!("expected InvalidInput, got {other:?}"),
        }
    }

    #[test]
    fn stairs_geometry() {
        for &rise_ht in &[1.0, 2.5, 4.0] {
            let spec = StairsSpec {
                n_steps: 4,
                rise_ht,
                h_t_m: 0.1,
                ..StairsSpec::default()
            };
            let t = Terrain::stairs(&spec).unwrap();
            let rise = rise_ht * 0.1;
            assert_eq!(t.boxes.len(), 4);
            assert_eq!(t.obstacles.len(), 4);
            assert_eq!(t.kind_name, "stairs");
            assert!((t.top_z_m - 4.0 * rise).abs() < EPS);
            assert!((t.goal_x_m - (1.0 + 3.0 * 0.6)).abs() < EPS);
            // Run-in is bare floor.
            for &x in &[0.0, 0.5, 1.0 - EPS] {
                assert_eq!(t.height_at(x, 0.0), 0.0);
            }
            for k in 1..=4usize {
                let b = &t.boxes[k - 1];
                assert!((b.max[2] - k as f64 * rise).abs() < EPS);
                assert_eq!(b.min[2], 0.0);
                let xr = 1.0 + (k - 1) as f64 * 0.6;
                assert!((b.min[0] - xr).abs() < EPS);
                assert!((t.height_at(xr - 1e-6, 0.3) - (k - 1) as f64 * rise).abs() < EPS);
                assert!((t.height_at(xr + 1e-6, 0.3) - k as f64 * rise).abs() < EPS);
                assert!((t.obstacles[k - 1].x_start_m - xr).abs() < EPS);
            }
            // Landing: last box runs tread + landing; beyond it is floor.
            let last = t.boxes.last().unwrap();
            assert!((last.max[0] - last.min[0] - (0.6 + 1.5)).abs() < EPS);
            let end = 1.0 + 4.0 * 0.6 + 1.5;
            assert!((t.height_at(end - 1e-6, 0.0) - 4.0 * rise).abs() < EPS);
            assert_eq!(t.height_at(end + 1e-6, 0.0), 0.0);
            // Width: y in [-1, 1).
            assert_eq!(t.height_at(1.3, 1.0), 0.0);
            assert!(t.height_at(1.3, -1.0) > 0.0);
            assert_no_overlap(&t.boxes);
        }
    }

    #[test]
    fn stairs_non_integer_rise_and_zero_landing() {
        let spec = StairsSpec {
            n_steps: 3,
            rise_ht: 1.37,
            landing_m: 0.0,
            ..StairsSpec::default()
        };
        let t = Terrain::stairs(&spec).unwrap();
        assert!((t.height_at(1.9, 0.0) - 2.0 * 0.137).abs() < EPS);
        assert!((t.height_at(2.3, 0.0) - 3.0 * 0.137).abs() < EPS);
        assert!((t.top_z_m - 3.0 * 0.137).abs() < EPS);
        let last = t.boxes.last().unwrap();
        assert!((last.max[0] - last.min[0] - 0.6).abs() < EPS);
        assert_eq!(t.height_at(1.0 + 1.8 + 1e-6, 0.0), 0.0);
    }

    #[test]
    fn scan_yaw_zero_crosses_riser_at_right_index() {
        let t = Terrain::stairs(&StairsSpec::default()).unwrap();
        let forward: Vec<f64> = (0..10).map(|i| 0.05 + 0.1 * i as f64).collect();
        let lateral = [0.0];
        let mut out = [f64::NAN; 10];
        t.scan(0.5, 0.0, 0.0, &forward, &lateral, &mut out);
        // Riser at x = 1.0: points at x = 0.55, 0.65, ... → first on the step is index 5.
        for (i, &h) in out.iter().enumerate() {
            let expect = if i >= 5 { 0.1 } else { 0.0 };
            assert!((h - expect).abs() < EPS, "index {i}: {h}");
        }
    }

    #[test]
    fn scan_yaw_quarter_turn_runs_along_y() {
        // Standing on the single step (x ∈ [1, 3.1), y ∈ [-1, 1)) at (1.3, 0.5).
        let t = Terrain::stairs(&StairsSpec::default()).unwrap();
        let forward = [0.0, 0.4, 0.8];
        let lateral = [-0.5, 0.0, 0.5];
        let mut out = [f64::NAN; 9];
        t.scan(
            1.3,
            0.5,
            std::f64::consts::FRAC_PI_2,
            &forward,
            &lateral,
            &mut out,
        );
        // Facing +Y: forward f → y = 0.5 + f (off the edge at y = 1 for f = 0.8);
        // left l → x = 1.3 − l (off the riser at x = 0.8 for l = +0.5).
        let expect = [
            0.1, 0.1, 0.0, // f = 0.0
            0.1, 0.1, 0.0, // f = 0.4
            0.0, 0.0, 0.0, // f = 0.8
        ];
        for (i, (&h, &e)) in out.iter().zip(expect.iter()).enumerate() {
            assert!((h - e).abs() < EPS, "index {i}: got {h}, want {e}");
        }
        // The same scan at yaw 0 runs along +X and stays on the 2.1 m step; its
        // lateral axis is +Y, so only l = +0.5 (y = 1.0) falls off the side.
        t.scan(1.3, 0.5, 0.0, &forward, &lateral, &mut out);
        let expect0 = [0.1, 0.1, 0.0, 0.1, 0.1, 0.0, 0.1, 0.1, 0.0];
        assert_eq!(out, expect0);
        // Yaw −π/2 (facing −Y) stays on the step for every forward point.
        t.scan(
            1.3,
            0.5,
            -std::f64::consts::FRAC_PI_2,
            &forward,
            &[0.0],
            &mut out[..3],
        );
        assert_eq!(&out[..3], &[0.1, 0.1, 0.1]);
    }

    #[test]
    #[should_panic]
    fn scan_wrong_out_len_panics() {
        let t = Terrain::flat(0.8);
        let mut out = [0.0; 3];
        t.scan(0.0, 0.0, 0.0, &[0.0, 1.0], &[0.0, 1.0], &mut out);
    }

    #[test]
    fn course_deterministic_and_seed_dependent() {
        let spec = CourseSpec::default();
        let a = Terrain::course(&spec, 7).unwrap();
        let b = Terrain::course(&spec, 7).unwrap();
        assert_eq!(a.boxes, b.boxes);
        assert_eq!(a.obstacles, b.obstacles);
        assert_eq!(a, b);
        assert!(!a.boxes.is_empty());
        let c = Terrain::course(&spec, 8).unwrap();
        assert_ne!(a.boxes, c.boxes);
        let built = Terrain::build(&TerrainKind::Course { spec, seed: 7 }).unwrap();
        assert_eq!(built, a);
    }

    #[test]
    fn course_bounds_order_and_no_overlap() {
        let spec = CourseSpec {
            min_height_ht: 0.5,
            max_height_ht: 3.0,
            stairs_probability: 0.5,
            length_m: 30.0,
            ..CourseSpec::default()
        };
        let (lo, hi) = (0.05, 0.3);
        let mut saw_stairs = false;
        for seed in 0..50 {
            let t = Terrain::course(&spec, seed).unwrap();
            assert_eq!(t.goal_x_m, 30.0);
            assert_eq!(t.top_z_m, 0.0);
            assert_eq!(t.boxes.len(), t.obstacles.len());
            assert_no_overlap(&t.boxes);
            let mut prev_end = spec.run_in_m;
            let mut prev_height = 0.0;
            let mut run = 0;
            for o in &t.obstacles {
                assert!(o.x_start_m >= prev_end - EPS, "{o:?} before {prev_end}");
                assert!(o.x_end_m > o.x_start_m);
                assert!(o.x_end_m <= spec.length_m + EPS);
                // Adjacent obstacles form a staircase: check each step's rise.
                let adjacent = (o.x_start_m - prev_end).abs() < EPS && prev_height > 0.0;
                let base = if adjacent { prev_height } else { 0.0 };
                run = if adjacent { run + 1 } else { 1 };
                if run > 1 {
                    saw_stairs = true;
                }
                assert!(run <= 3);
                let rise = o.height_m - base;
                assert!(rise >= lo - EPS && rise <= hi + EPS, "rise {rise}");
                prev_end = o.x_end_m;
                prev_height = o.height_m;
            }
        }
        assert!(saw_stairs);
    }

    #[test]
    fn course_zero_height_is_flat_stretch() {
        let spec = CourseSpec {
            min_height_ht: 0.0,
            max_height_ht: 0.0,
            ..CourseSpec::default()
        };
        let t = Terrain::course(&spec, 3).unwrap();
        assert!(t.boxes.is_empty());
        assert!(t.obstacles.is_empty());
    }

    #[test]
    fn validation_names_field() {
        let (n, m) = invalid_name(Terrain::stairs(&StairsSpec {
            rise_ht: -1.0,
            ..StairsSpec::default()
        }));
        assert_eq!(n, "rise_ht");
        assert!(m.contains("> 0"));
        let (n, _) = invalid_name(Terrain::stairs(&StairsSpec {
            tread_m: 0.0,
            ..StairsSpec::default()
        }));
        assert_eq!(n, "tread_m");
        let (n, _) = invalid_name(Terrain::stairs(&StairsSpec {
            n_steps: 0,
            ..StairsSpec::default()
        }));
        assert_eq!(n, "n_steps");
        let (n, m) = invalid_name(Terrain::stairs(&StairsSpec {
            h_t_m: f64::NAN,
            ..StairsSpec::default()
        }));
        assert_eq!(n, "h_t_m");
        assert!(m.contains("finite"));
        let err = Terrain::stairs(&StairsSpec {
            friction: f64::NAN,
            ..StairsSpec::default()
        })
        .unwrap_err();
        assert!(err.to_string().contains("friction"));
        let (n, m) = invalid_name(Terrain::course(
            &CourseSpec {
                min_gap_m: 4.0,
                max_gap_m: 3.0,
                ..CourseSpec::default()
            },
            0,
        ));
        assert_eq!(n, "min_gap_m");
        assert!(m.contains("max_gap_m"));
        let (n, _) = invalid_name(Terrain::course(
            &CourseSpec {
                stairs_probability: f64::NAN,
                ..CourseSpec::default()
            },
            0,
        ));
        assert_eq!(n, "stairs_probability");
        let (n, _) = invalid_name(Terrain::course(
            &CourseSpec {
                min_height_ht: -0.5,
                ..CourseSpec::default()
            },
            0,
        ));
        assert_eq!(n, "min_height_ht");
    }

    #[test]
    fn a_descending_staircase_starts_on_its_top_and_ends_on_the_floor() {
        let spec = StairsSpec {
            n_steps: 3,
            rise_ht: 1.5,
            tread_m: 0.3,
            descending: true,
            ..StairsSpec::default()
        };
        let t = Terrain::stairs(&spec).unwrap();
        let rise = spec.rise_m();
        // The platform, then two lower treads of 0.3 m, then the floor.
        assert!((t.height_at(-1.5, 0.0) - 3.0 * rise).abs() < EPS);
        assert!((t.height_at(0.99, 0.0) - 3.0 * rise).abs() < EPS);
        assert!((t.height_at(1.1, 0.0) - 2.0 * rise).abs() < EPS);
        assert!((t.height_at(1.4, 0.0) - rise).abs() < EPS);
        assert!(t.height_at(1.61, 0.0).abs() < EPS);
        assert!((t.goal_x_m - 1.6).abs() < EPS);
        assert_eq!(t.top_z_m, 0.0);
        assert_eq!(t.boxes.len(), 3);
        // Not descending: the same spec climbs.
        let up = Terrain::stairs(&StairsSpec {
            descending: false,
            ..spec
        })
        .unwrap();
        assert!((up.top_z_m - 3.0 * rise).abs() < EPS);
    }

    #[test]
    fn max_height_between_finds_thin_box() {
        let t = Terrain {
            boxes: vec![TerrainBox {
                min: [2.0, -1.0, 0.0],
                max: [2.001, 1.0, 0.35],
                friction: 0.8,
            }],
            ..Terrain::flat(0.8)
        };
        assert_eq!(t.max_height_between(0.0, 5.0, 0.0), 0.35);
        assert_eq!(t.max_height_between(5.0, 0.0, 0.0), 0.35);
        assert_eq!(t.max_height_between(2.0005, 2.0006, 0.0), 0.35);
        assert_eq!(t.max_height_between(0.0, 1.99, 0.0), 0.0);
        assert_eq!(t.max_height_between(2.001, 5.0, 0.0), 0.0);
        assert_eq!(t.max_height_between(0.0, 5.0, 1.0), 0.0);
        let s = Terrain::stairs(&StairsSpec {
            n_steps: 3,
            ..StairsSpec::default()
        })
        .unwrap();
        assert!((s.max_height_between(0.0, 1.7, 0.0) - 0.2).abs() < EPS);
    }

    #[test]
    fn flat_and_build() {
        let t = Terrain::build(&TerrainKind::Flat).unwrap();
        assert!(t.boxes.is_empty());
        assert_eq!(t.goal_x_m, f64::INFINITY);
        assert_eq!(t.floor_friction, DEFAULT_FRICTION);
        assert_eq!(t.height_at(3.0, 0.0), 0.0);
        let s = Terrain::build(&TerrainKind::Stairs(StairsSpec::default())).unwrap();
        assert_eq!(s, Terrain::stairs(&StairsSpec::default()).unwrap());
    }
}
