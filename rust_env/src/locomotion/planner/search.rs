//! The stance graph and its search: weighted A* (`pathfinding`) from a stance to the goal
//! level, over steps, slides and rolls, each costed by its predicted energy.

use std::cell::RefCell;
use std::collections::{BTreeMap, HashMap};
use std::time::Instant;

use nalgebra::Vector3;
use pathfinding::directed::astar::astar;

use crate::locomotion::planner::model::{
    BodyPose, Clearances, Collision, Placement, PlanModel, LEVEL_TOL_M,
};
use crate::locomotion::planner::PlannerParams;
use crate::locomotion::posture::leg_q;
use crate::locomotion::trajectory::{JointPath, SMOOTHSTEP_PEAK};
use crate::physics::sim::N_JOINTS;
use crate::physics::terrain::Terrain;
use crate::robot::kinematics::LEG_NAMES;

/// Grid of the graph's nodes: two stances whose tracks are within this along x (m), whose
/// bodies are within `KEY_BODY_M` and `KEY_PITCH_RAD`, are one node (the first found).
const KEY_TRACK_M: f64 = 0.02;
/// See [`KEY_TRACK_M`] (m).
const KEY_BODY_M: f64 = 0.04;
/// See [`KEY_TRACK_M`] (rad).
const KEY_PITCH_RAD: f64 = 0.1;

/// An edge found by the search: its motion, predicted energy (J) and duration (s).
type EdgeRecord = (Motion, f64, f64);
/// The expanded stance nearest the goal: its heuristic, key, and the failed checks of its
/// candidate edges.
type Nearest = (f64, Key, BTreeMap<&'static str, usize>);

/// A body pose and the placements and knee branches it stands over, exactly (micrometres,
/// microradians, tilt indices): the key of the checks that depend on nothing else, cached
/// across the stances that share them (a stance's placements recur under many body poses,
/// and its lift poses lie on the same lattice of body shifts).
/// The placements are numbered as they are first met (`Planner::place_ids`), to keep the
/// key small.
type PoseKey = (u32, [bool; 4], [i32; 4]);

/// A body pose over four planted tracks, checked: the joint angles reaching them, the
/// centre of mass, and what collides there (`None`: clear).
struct PoseCheck {
    q: [f64; N_JOINTS],
    com: Vector3<f64>,
    collision: Option<Collision>,
}

/// What a step from a lift pose to a placement needs of that pose and placement alone
/// ([`Planner::step_core`]): the landing's joint angles, the swing, its duration (s), the
/// heat rates (W) of holding the lift pose on four and on three tracks and of the landed
/// stance.
struct StepCore {
    q_land: [f64; N_JOINTS],
    swing: Vec<[f64; N_JOINTS]>,
    lift: f64,
    t_path: f64,
    h4: f64,
    h3: f64,
    h4b: f64,
}

/// A step's core, or the check that failed it (`None`: none worth reporting, see
/// [`Planner::step`]).
type StepResult = Result<std::rc::Rc<StepCore>, Option<&'static str>>;

/// A step's cache key: the lift pose, the leg, its new placement ([`Planner::place_key`])
/// and whether it flips its knee.
type StepKey = (PoseKey, usize, (i64, i8), bool);
/// A lift pose's holding heat rates on four tracks and on the three that stay down (W), or
/// `None` when no contact forces within the torque limits hold it.
type HeatCache = HashMap<(PoseKey, usize), Option<(f64, f64)>>;

/// Most entries a cache of the search holds: a full one is emptied and fills again (about
/// 0.2 kB an entry; the checks are deterministic, so this changes the planning time only,
/// up to the micrometre its keys round to).
const CACHE_ENTRIES: usize = 500_000;

/// `map[key]`, computed by `f` (with `map` not borrowed) and kept when not there yet; a
/// map holding [`CACHE_ENTRIES`] is emptied first.
fn cached<K: std::hash::Hash + Eq, V: Clone>(
    map: &RefCell<HashMap<K, V>>,
    key: K,
    f: impl FnOnce() -> V,
) -> V {
    if let Some(v) = map.borrow().get(&key) {
        return v.clone();
    }
    let v = f();
    let mut m = map.borrow_mut();
    if m.len() >= CACHE_ENTRIES {
        m.clear();
    }
    m.insert(key, v.clone());
    v
}

/// Most steps kept per leg and stance (see [`Planner::successors`]).
const STEPS_PER_LEG: usize = 3;
/// Most back steps kept per leg and stance.
const BACK_STEPS_PER_LEG: usize = 2;
/// A step to a tip x lands at the first tilt (of the configured ones) that rests there and
/// steps, of at most two tried ([`Planner::steps_to`]).
const FIRST_OF_TWO: (usize, usize) = (2, 1);
/// Most steps in place to another tilt kept per leg and stance.
const RETILTS_PER_LEG: usize = 2;
/// Least spacing of the steps kept (m).
const STEP_SPREAD_M: f64 = 0.1;

/// Spacing of a swing's waypoints along the track's path (m).
const SWING_STEP_M: f64 = 0.04;

/// How far a swinging track clears the terrain (m) over its path.
const AIR_CLEARANCE_M: f64 = 0.005;

/// Most lift poses kept per leg and stance.
const LIFT_POSES: usize = 36;
/// Most body heights kept per body shift of a lift (at least `LIFT_HEIGHT_SPREAD_M` apart): a
/// swing up a high step needs the body higher than the lowest pose that holds the lift.
const LIFT_HEIGHTS: usize = 3;
/// See [`LIFT_HEIGHTS`] (m).
const LIFT_HEIGHT_SPREAD_M: f64 = 0.05;
/// Most body poses tried for them.
const MAX_LIFT_CHECKS: usize = 1500;

/// A body pose from which a leg can lift, the joint targets and the centre of mass there.
#[derive(Clone, Debug)]
struct LiftPose {
    body: BodyPose,
    q_shift: [f64; N_JOINTS],
    com: Vector3<f64>,
}

/// A swing's joint targets ([`Planner::swing`]), whether the track may touch the terrain
/// on the way to each, the index of the waypoint that flips the knee (if the swing changes
/// branch), and the highest tip lift (m).
struct Swing {
    waypoints: Vec<[f64; N_JOINTS]>,
    touching: Vec<bool>,
    flip_at: Option<usize>,
    lift: f64,
}

/// Pitches (rad, leading end up) a swing may carry its track at the top of its lift, tried
/// in turn: at its own pitch first.
const SWING_PITCHES_RAD: [f64; 3] = [0.0, 0.3, 0.6];

/// Samples of the joint path into a knee flip (the leg sweeps through its stretched pose
/// there, so the path between the two waypoints is checked densely).
const FLIP_SAMPLES: usize = 12;

/// A stance of the plan: the four placements, the body pose, the joint angles and the heat
/// rate of holding it (W).
#[derive(Clone, Debug)]
pub struct StanceNode {
    /// Where each track rests.
    pub place: [Placement; 4],
    /// The body pose.
    pub body: BodyPose,
    /// Joint angles (rad).
    pub q: [f64; N_JOINTS],
    /// Least-heat holding rate (W).
    pub heat_w: f64,
    /// Which legs stand on the other knee branch than the climbing posture's.
    pub flipped: [bool; 4],
}

/// A stance's identity in the graph: each track's tip x (cm), tilt index and knee branch,
/// the body pose on a centimetre / 0.01 rad grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct Key {
    place: [(i32, i8, bool); 4],
    body: [i32; 4],
}

/// One motion of a plan.
#[derive(Clone, Debug)]
pub enum Motion {
    /// The body shifts to `body` over the four planted tracks (joint targets `shift`), then
    /// `leg` swings through `swing` (joint targets; the last puts the track down at `to`).
    Step {
        /// The swinging leg.
        leg: usize,
        /// Joint targets after the body shift.
        shift: [f64; N_JOINTS],
        /// Joint targets of the swing's waypoints: lift, over the terrain, above the
        /// placement, down.
        swing: Vec<[f64; N_JOINTS]>,
    },
    /// `leg`'s level track slides `dx` along its level (its belt drives, the leg follows to
    /// `end`), the body still.
    Slide {
        /// The sliding leg.
        leg: usize,
        /// How far (m, +x forward).
        dx: f64,
        /// Joint targets at the end.
        end: [f64; N_JOINTS],
    },
    /// Every track rolls `dx` on its belt, the joints still.
    Roll {
        /// How far (m).
        dx: f64,
    },
    /// The body moves `dx` along x (and to the height and pitch of the pose it ends in) over
    /// the four planted tracks, the joints through `path` (inverse kinematics of the body's
    /// path every few centimetres; the last is the end), the belts still.
    Shift {
        /// How far (m, +x forward).
        dx: f64,
        /// Joint targets along the shift.
        path: Vec<[f64; N_JOINTS]>,
    },
}

impl Motion {
    /// A short name for reports.
    pub fn describe(&self) -> String {
        match self {
            Motion::Step { leg, .. } => format!("step {}", LEG_NAMES[*leg]),
            Motion::Slide { leg, dx, .. } => format!("slide {} {dx:+.2} m", LEG_NAMES[*leg]),
            Motion::Roll { dx } => format!("roll {dx:+.2} m"),
            Motion::Shift { dx, .. } => format!("shift body {dx:+.2} m"),
        }
    }
}

/// An edge of the plan: the motion, the stance it ends in, and its predicted energy and time.
#[derive(Clone, Debug)]
pub struct Edge {
    /// What the robot does.
    pub motion: Motion,
    /// Predicted energy (J, eqs. 3-8).
    pub energy_j: f64,
    /// Predicted duration (s).
    pub duration_s: f64,
    /// The stance it ends in.
    pub to: StanceNode,
}

/// A plan: the stance it starts from, its motions, what it predicts, what it took to find.
#[derive(Clone, Debug)]
pub struct Plan {
    /// The start.
    pub start: StanceNode,
    /// The motions in order.
    pub edges: Vec<Edge>,
    /// Sum of the edges' predicted energy (J).
    pub predicted_j: f64,
    /// Sum of their predicted durations (s).
    pub duration_s: f64,
    /// Nodes expanded.
    pub expansions: usize,
    /// Wall time of the search (s).
    pub planning_s: f64,
}

/// Why no plan was found: the stance nearest the goal that the search could not leave, and
/// how every edge out of it failed.
#[derive(Clone, Debug, PartialEq)]
pub struct NoPlan {
    /// Nodes expanded.
    pub expansions: usize,
    /// The stance, described.
    pub stance: String,
    /// Per check, how many candidate edges out of that stance failed it.
    pub failures: BTreeMap<&'static str, usize>,
}

impl std::fmt::Display for NoPlan {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let fails: Vec<String> = self
            .failures
            .iter()
            .map(|(k, v)| format!("{k} x{v}"))
            .collect();
        write!(
            f,
            "no plan after {} expansions: the stance nearest the goal ({}) could not be left; \
             its candidate edges failed on: {}",
            self.expansions,
            self.stance,
            if fails.is_empty() {
                "nothing (no candidates)".to_string()
            } else {
                fails.join(", ")
            }
        )
    }
}

/// Where the climb ends: every track resting on `level`, past `edge_x`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Goal {
    /// The level (m).
    pub level: f64,
    /// The x of the last edge before it (m).
    pub edge_x: f64,
}

/// A stance a search may end at instead of a goal level ([`Planner::plan_to_stance`]):
/// each track's tip x (m), tilt (rad) and level (m), within `tol_x_m` and `tol_tilt_rad`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StanceGoal {
    /// Each track's tip x (m; fl, fr, rl, rr).
    pub tips_x: [f64; 4],
    /// Each track's tilt (rad).
    pub tilts: [f64; 4],
    /// The level each track rests on (m).
    pub levels: [f64; 4],
    /// How far a tip may be from its goal (m).
    pub tol_x_m: f64,
    /// How far a tilt may be from its goal (rad).
    pub tol_tilt_rad: f64,
}

impl StanceGoal {
    /// Whether every track of `n` is within the tolerances of its goal placement.
    pub fn reached(&self, n: &StanceNode) -> bool {
        (0..4).all(|l| {
            let p = &n.place[l];
            (p.tip.x - self.tips_x[l]).abs() < self.tol_x_m
                && (p.tilt - self.tilts[l]).abs() < self.tol_tilt_rad
                && (p.level - self.levels[l]).abs() < 2.0 * LEVEL_TOL_M
        })
    }

    /// The goal level's heuristic carried over ([`Planner::heuristic`]): a swing
    /// (`heuristic_step_j`) for each track on another level, and for each track
    /// `HEURISTIC_J_PER_M` per metre of its tip's distance, `HEURISTIC_J_PER_RAD` per radian
    /// of its tilt's.
    fn heuristic(&self, n: &StanceNode, p: &PlannerParams) -> f64 {
        (0..4)
            .map(|l| {
                let pl = &n.place[l];
                let off = (pl.level - self.levels[l]).abs() >= 2.0 * LEVEL_TOL_M;
                f64::from(u8::from(off)) * p.heuristic_step_j[l]
                    + HEURISTIC_J_PER_M * (pl.tip.x - self.tips_x[l]).abs()
                    + HEURISTIC_J_PER_RAD * (pl.tilt - self.tilts[l]).abs()
            })
            .sum()
    }
}

/// A stance goal's heuristic energy per radian a track's tilt is off its goal (J/rad;
/// ASSUMPTION, search guidance: with it the search from the start of a 2 h_t climb reaches
/// the rule-based gait's stance before its rear lifts, docs/results/README.md).
const HEURISTIC_J_PER_RAD: f64 = 20.0;

/// The heuristic's energy per metre a track's contacts still travel (J/m).
const HEURISTIC_J_PER_M: f64 = 25.0;

/// The planner over one terrain.
pub struct Planner<'t> {
    /// The robot.
    pub model: &'t PlanModel,
    /// The terrain.
    pub terrain: &'t Terrain,
    /// Its parameters.
    pub params: PlannerParams,
    /// How far a planted track is aimed into its surface (m).
    pub press: f64,
    /// Joint acceleration limit (rad/s²).
    pub max_acc: f64,
    /// Hold after each move (s).
    pub settle_s: f64,
    /// Belt speed of a slide (m/s).
    pub slide_speed: f64,
    /// Belt speed of a roll (m/s).
    pub roll_speed: f64,
    /// Each track's lateral line (world y, m).
    pub track_y: [f64; 4],
    /// Friction of the contacts.
    pub friction: f64,
    nodes: RefCell<HashMap<Key, StanceNode>>,
    edges: RefCell<HashMap<(Key, Key), EdgeRecord>>,
    tally: RefCell<BTreeMap<&'static str, usize>>,
    poses: RefCell<HashMap<PoseKey, Option<std::rc::Rc<PoseCheck>>>>,
    steps: RefCell<HashMap<StepKey, StepResult>>,
    heats: RefCell<HeatCache>,
    place_ids: RefCell<HashMap<[(i64, i8); 4], u32>>,
    /// Print each expansion and why its steps failed (`CRICKET_PLAN_DEBUG`, for tuning).
    pub debug: bool,
}

fn round(v: f64, unit: f64) -> i32 {
    (v / unit).round() as i32
}

impl<'t> Planner<'t> {
    /// A planner of `model` over `terrain`.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        model: &'t PlanModel,
        terrain: &'t Terrain,
        params: PlannerParams,
        press: f64,
        max_acc: f64,
        settle_s: f64,
        slide_speed: f64,
        roll_speed: f64,
        track_y: [f64; 4],
    ) -> Self {
        let surface = terrain
            .boxes
            .iter()
            .map(|b| b.friction)
            .fold(terrain.floor_friction, f64::min);
        Planner {
            friction: model.friction.min(surface),
            model,
            terrain,
            params,
            press,
            max_acc,
            settle_s,
            slide_speed,
            roll_speed,
            track_y,
            nodes: RefCell::new(HashMap::new()),
            edges: RefCell::new(HashMap::new()),
            tally: RefCell::new(BTreeMap::new()),
            poses: RefCell::new(HashMap::new()),
            steps: RefCell::new(HashMap::new()),
            heats: RefCell::new(HashMap::new()),
            place_ids: RefCell::new(HashMap::new()),
            debug: std::env::var_os("CRICKET_PLAN_DEBUG").is_some(),
        }
    }

    fn tilt_index(&self, tilt: f64) -> i8 {
        self.params
            .tilts_rad
            .iter()
            .enumerate()
            .min_by(|a, b| (a.1 - tilt).abs().total_cmp(&(b.1 - tilt).abs()))
            .map_or(0, |(i, _)| i as i8)
    }

    fn key(&self, n: &StanceNode) -> Key {
        Key {
            place: std::array::from_fn(|l| {
                (
                    round(n.place[l].tip.x, KEY_TRACK_M),
                    self.tilt_index(n.place[l].tilt),
                    n.flipped[l],
                )
            }),
            body: [
                round(n.body.x, KEY_BODY_M),
                round(n.body.y, KEY_BODY_M),
                round(n.body.z, KEY_BODY_M),
                round(n.body.pitch, KEY_PITCH_RAD),
            ],
        }
    }

    fn fail(&self, what: &'static str) {
        *self.tally.borrow_mut().entry(what).or_insert(0) += 1;
    }

    fn place(&self, leg: usize, x: f64, tilt: f64) -> Option<Placement> {
        self.model.place(
            self.terrain,
            leg,
            x,
            self.track_y[leg],
            tilt,
            self.press,
            self.params.min_support_m,
        )
    }

    /// A stance from measured track tips, tilts, knee branches and a body pose: each track
    /// snapped to the nearest placement (within 3 cm along x), the joint angles by inverse
    /// kinematics on the given branches.
    pub fn stance_from(
        &self,
        tips_x: [f64; 4],
        tilts: [f64; 4],
        flipped: [bool; 4],
        body: BodyPose,
    ) -> Result<StanceNode, String> {
        let mut place: Vec<Placement> = Vec::with_capacity(4);
        for leg in 0..4 {
            let tilt = self.params.tilts_rad[self.tilt_index(tilts[leg]) as usize];
            let x0 = (tips_x[leg] / 0.01).round() * 0.01;
            let found = [0.0, 0.01, -0.01, 0.02, -0.02, 0.03, -0.03]
                .iter()
                .find_map(|d| self.place(leg, x0 + d, tilt))
                .or_else(|| {
                    [0.0, 0.01, -0.01, 0.02, -0.02, 0.03, -0.03]
                        .iter()
                        .find_map(|d| self.place(leg, x0 + d, 0.0))
                });
            match found {
                Some(p) => place.push(p),
                None => {
                    return Err(format!(
                        "track {} at x = {:.3} (tilt {:.2}) rests on no level the planner knows",
                        LEG_NAMES[leg], tips_x[leg], tilts[leg]
                    ))
                }
            }
        }
        let place: [Placement; 4] = place.try_into().expect("four placements");
        let mut q = [0.0; N_JOINTS];
        for leg in 0..4 {
            let ql = self
                .model
                .leg_ik(leg, &body, &place[leg].tip, &place[leg].wrist, flipped[leg])
                .ok_or_else(|| {
                    format!(
                        "leg {} cannot reach its track at x = {:.3} from the body at \
                         ({:.3}, {:.3}, {:.3})",
                        LEG_NAMES[leg], place[leg].tip.x, body.x, body.y, body.z
                    )
                })?;
            q[leg * 4..leg * 4 + 4].copy_from_slice(&ql);
        }
        let placed = [0, 1, 2, 3].map(|l| Some(&place[l]));
        let heat_w = self
            .model
            .holding(&body, &q, &placed, self.friction, 0.0)
            .map_or(0.0, |h| h.0);
        Ok(StanceNode {
            place,
            body,
            q,
            heat_w,
            flipped,
        })
    }

    fn at_goal(&self, n: &StanceNode, goal: &Goal) -> bool {
        n.place.iter().all(|p| {
            (p.level - goal.level).abs() < 2.0 * LEVEL_TOL_M
                && p.contacts.iter().all(|c| c.x >= goal.edge_x)
        })
    }

    /// Estimate of the energy still needed (J): each track not yet on the goal level needs
    /// a swing (`heuristic_step_j`, per leg), and each track's contacts must still travel to the far
    /// side of the goal edge (`HEURISTIC_J_PER_M`). Not a lower bound: weighted A* trades
    /// optimality for speed anyway, and the weight is in `heuristic_weight`.
    fn heuristic(&self, n: &StanceNode, goal: &Goal) -> f64 {
        n.place
            .iter()
            .zip(self.params.heuristic_step_j)
            .map(|(p, step_j)| {
                let off = (p.level - goal.level).abs() >= 2.0 * LEVEL_TOL_M;
                let x = p.contacts.iter().map(|c| c.x).fold(f64::INFINITY, f64::min);
                let dist = (goal.edge_x + 0.01 - x).max(0.0);
                f64::from(u8::from(off)) * step_j + dist * HEURISTIC_J_PER_M
            })
            .sum()
    }

    /// The body pitches a pose over tracks of `slope` may take: around the tracks' slope,
    /// then around level (a rear leg reaching up onto a step needs the body levelled, its
    /// rear shoulders raised), none within 0.05 rad of one before it.
    fn body_pitches(&self, slope: f64) -> Vec<f64> {
        let dps = &self.params.body_dpitch_rad;
        let mut pitches: Vec<f64> = dps.iter().map(|dp| slope.atan() + dp).collect();
        for &dp in dps {
            if pitches.iter().all(|q| (q - dp).abs() > 0.05) {
                pitches.push(dp);
            }
        }
        pitches
    }

    /// The body's preferred height and pitch over a set of placements, at body x `x`: the
    /// least-squares line through the tracks' axis ends, `body_height_m` above it.
    fn body_line(&self, place: &[&Placement]) -> (f64, f64, f64) {
        let pts: Vec<Vector3<f64>> = place.iter().flat_map(|p| [p.tip, p.wrist]).collect();
        let n = pts.len() as f64;
        let mx = pts.iter().map(|p| p.x).sum::<f64>() / n;
        let mz = pts.iter().map(|p| p.z).sum::<f64>() / n;
        let sxx: f64 = pts.iter().map(|p| (p.x - mx).powi(2)).sum();
        let sxz: f64 = pts.iter().map(|p| (p.x - mx) * (p.z - mz)).sum();
        let slope = if sxx > 1e-9 { sxz / sxx } else { 0.0 };
        (mx, mz, slope)
    }

    fn all_ik(
        &self,
        body: &BodyPose,
        place: &[&Placement; 4],
        flipped: [bool; 4],
    ) -> Option<[f64; N_JOINTS]> {
        let mut q = [0.0; N_JOINTS];
        for leg in 0..4 {
            let ql =
                self.model
                    .leg_ik(leg, body, &place[leg].tip, &place[leg].wrist, flipped[leg])?;
            q[leg * 4..leg * 4 + 4].copy_from_slice(&ql);
        }
        Some(q)
    }

    /// A placement's exact identity: its tip x (µm) and tilt index (a placement is made
    /// from these alone, [`Planner::place`]).
    fn place_key(&self, p: &Placement) -> (i64, i8) {
        ((p.tip.x * 1e6).round() as i64, self.tilt_index(p.tilt))
    }

    /// The number of a stance's four placements, in the order they are first met.
    fn places_id(&self, place: &[Placement; 4]) -> u32 {
        let keys: [(i64, i8); 4] = std::array::from_fn(|l| self.place_key(&place[l]));
        let mut ids = self.place_ids.borrow_mut();
        let next = ids.len() as u32;
        *ids.entry(keys).or_insert(next)
    }

    fn pose_key(places: u32, flipped: [bool; 4], body: &BodyPose) -> PoseKey {
        let um = |v: f64| (v * 1e6).round() as i32;
        (
            places,
            flipped,
            [um(body.x), um(body.y), um(body.z), um(body.pitch)],
        )
    }

    /// `body` over the four placements (numbered `places`, [`Planner::places_id`]),
    /// checked ([`PoseCheck`]; `None` when a leg cannot reach its track), cached.
    fn pose_check(
        &self,
        place: &[Placement; 4],
        places: u32,
        flipped: [bool; 4],
        body: &BodyPose,
    ) -> Option<std::rc::Rc<PoseCheck>> {
        cached(&self.poses, Self::pose_key(places, flipped, body), || {
            let all: [&Placement; 4] = [0, 1, 2, 3].map(|l| &place[l]);
            self.all_ik(body, &all, flipped).map(|q| {
                std::rc::Rc::new(PoseCheck {
                    q,
                    com: self.model.com(body, &q),
                    collision: self.collision(body, &q, [true; 4], AIR_CLEARANCE_M),
                })
            })
        })
    }

    fn with_leg(q: &[f64; N_JOINTS], leg: usize, ql: &[f64; 4]) -> [f64; N_JOINTS] {
        let mut out = *q;
        out[leg * 4..leg * 4 + 4].copy_from_slice(ql);
        out
    }

    fn clear(&self, body: &BodyPose, q: &[f64; N_JOINTS], planted: [bool; 4]) -> bool {
        self.collision(body, q, planted, AIR_CLEARANCE_M).is_none()
    }

    /// What collides ([`PlanModel::collision`]) with a track in the air clearing the terrain
    /// by `air` (m; negative: touching it, as a track does when it leaves or reaches a
    /// surface).
    fn collision(
        &self,
        body: &BodyPose,
        q: &[f64; N_JOINTS],
        planted: [bool; 4],
        air: f64,
    ) -> Option<Collision> {
        self.model
            .collision(self.terrain, body, q, planted, &self.clearances(air))
    }

    /// The clearances of the parameters, a track in the air clearing the terrain by `air`.
    fn clearances(&self, air: f64) -> Clearances {
        Clearances {
            press: self.press,
            body: self.params.body_clearance_m,
            link: self.params.link_clearance_m,
            air,
        }
    }

    /// The swing of `leg` from `a` to `b` with the body at `body` and the other legs at `q`:
    /// its joint targets (the track's path in Cartesian space, lift, over the terrain, above
    /// the placement, down, solved by inverse kinematics every `SWING_STEP_M` of tip travel so
    /// that the joint path follows it) and the highest tip lift (m), or the check that
    /// failed. A swing from one knee branch to the other (`flips`) flips the knee at the top
    /// of the lift, in the air. Its clearance is checked by [`Planner::swing_path`], last
    /// (it is the costliest check), on the [`JointPath`] that execution follows, sampled
    /// along its time.
    /// Whether waypoint `i` of a swing is reached through a knee flip (the two joint paths
    /// into and out of the stretched pose, see [`Planner::knee_flip`]).
    fn in_flip(flip_at: Option<usize>, i: usize) -> bool {
        flip_at.is_some_and(|f| i == f || i == f + 1)
    }

    /// The stretched pose (knee straight, θ3 = 0) through which `leg` crosses from the knee
    /// branch of `from` to that of `to` in the air, the track keeping its pitch: the first
    /// of a few hip angles around the two branches' mean (nearest it first) whose joint paths
    /// in and out, sampled densely, keep the leg clear of the terrain. Between two
    /// solutions of the same tip the direct joint path swings the straightened leg out past
    /// the tip, into the ground under it; through a stretched pose turned up, it does not.
    fn knee_flip(
        &self,
        body: &BodyPose,
        q: &[f64; N_JOINTS],
        leg: usize,
        from: &[f64; 4],
        to: &[f64; 4],
    ) -> Option<[f64; 4]> {
        let kin = &self.model.legs[leg];
        let pitch = from[1] + from[2] + from[3];
        let mid = 0.5 * (from[1] + to[1]);
        let iso = body.iso();
        let c_air = self.clearances(AIR_CLEARANCE_M);
        let mut full = *q;
        let mut clear_path = |a: &[f64; 4], b: &[f64; 4]| {
            (1..=FLIP_SAMPLES).all(|k| {
                let f = k as f64 / FLIP_SAMPLES as f64;
                let qs: [f64; 4] = std::array::from_fn(|j| a[j] + f * (b[j] - a[j]));
                full[leg * 4..leg * 4 + 4].copy_from_slice(&qs);
                self.model
                    .leg_collision(self.terrain, &iso, &full, leg, false, &c_air)
                    .is_none()
            })
        };
        for d in [0.0, 0.3, -0.3, 0.6, -0.6, 0.9, -0.9, 1.2, -1.2] {
            let th2 = mid + d;
            let st = [from[0], th2, 0.0, pitch - th2];
            if (0..4).any(|j| st[j] < kin.lower[j] || st[j] > kin.upper[j]) {
                continue;
            }
            if clear_path(from, &st) && clear_path(&st, to) {
                return Some(st);
            }
        }
        None
    }

    #[allow(clippy::too_many_arguments)]
    fn swing(
        &self,
        body: &BodyPose,
        q: &[f64; N_JOINTS],
        leg: usize,
        a: &Placement,
        b: &Placement,
        flipped: bool,
        flips: bool,
        nose_up: f64,
    ) -> Result<Swing, &'static str> {
        let c = self.params.clearance_m;
        let r = self.model.track_r;
        let xs = [a.tip.x, a.wrist.x, b.tip.x, b.wrist.x];
        let lo = xs.iter().cloned().fold(f64::INFINITY, f64::min) - 0.02;
        let hi = xs.iter().cloned().fold(f64::NEG_INFINITY, f64::max) + 0.02;
        let top = self.terrain.max_height_between(lo, hi, self.track_y[leg]);
        let z_top = top + r + c;
        let up = Vector3::z();
        let lift_a = (a.tip.z.max(a.wrist.z) + c).max(z_top) - a.tip.z.max(a.wrist.z);
        let over_b = z_top - b.tip.z.max(b.wrist.z);
        // At the top of the lift the track may be pitched `nose_up` (rad), its leading end
        // (the one ahead in the swing's direction) up at the clearance height and its
        // trailing end below it, as tracked robots meet a step: the leg folds less than
        // lifting the whole track to that height.
        let top_a = if nose_up > 0.0 {
            let fwd = if b.tip.x >= a.tip.x { 1.0 } else { -1.0 };
            let lead_is_tip = fwd * (a.tip.x - a.wrist.x) >= 0.0;
            let (lead, trail) = if lead_is_tip {
                (a.tip, a.wrist)
            } else {
                (a.wrist, a.tip)
            };
            let len = (lead - trail).norm();
            let lead_up = lead + up * lift_a;
            let trail_up = lead_up - Vector3::new(fwd * nose_up.cos(), 0.0, nose_up.sin()) * len;
            if trail_up.z < trail.z + c.min(lift_a) {
                return Err("swing pitch");
            }
            if lead_is_tip {
                (lead_up, trail_up)
            } else {
                (trail_up, lead_up)
            }
        } else {
            (a.tip + up * lift_a, a.wrist + up * lift_a)
        };
        let ends: [(Vector3<f64>, Vector3<f64>); 6] = [
            (a.tip, a.wrist),
            (a.tip + up * c.min(lift_a), a.wrist + up * c.min(lift_a)),
            top_a,
            (
                b.tip + up * over_b.max(0.02),
                b.wrist + up * over_b.max(0.02),
            ),
            (b.tip + up * 0.02, b.wrist + up * 0.02),
            (b.tip, b.wrist),
        ];
        // Waypoints every `SWING_STEP_M` of tip travel along each leg of the path, each
        // tagged with whether the track may touch the terrain there: leaving its surface (the
        // first leg of the path: a lift straight up along a riser it stands against) and
        // reaching the new one (the last).
        let mut out = Vec::new();
        let mut touching = Vec::new();
        let mut flip_at = None;
        let last_seg = ends.len() - 2;
        for (k, w) in ends.windows(2).enumerate() {
            // The branch of this part of the path: the new one after the top of the lift.
            let on = flipped ^ (flips && k >= 2);
            if flips && k == 2 {
                let old = leg_q(out.last().unwrap_or(q), leg);
                let ql = self
                    .model
                    .leg_ik(leg, body, &w[0].0, &w[0].1, on)
                    .ok_or("swing reach")?;
                let stretched = self
                    .knee_flip(body, q, leg, &old, &ql)
                    .ok_or("knee flip clearance")?;
                flip_at = Some(out.len());
                out.push(Self::with_leg(q, leg, &stretched));
                out.push(Self::with_leg(q, leg, &ql));
                touching.extend([false, false]);
            }
            let n = ((w[1].0 - w[0].0).norm() / SWING_STEP_M).ceil().max(1.0) as usize;
            for i in 1..=n {
                let f = i as f64 / n as f64;
                let tip = w[0].0 + (w[1].0 - w[0].0) * f;
                let wrist = w[0].1 + (w[1].1 - w[0].1) * f;
                let ql = self
                    .model
                    .leg_ik(leg, body, &tip, &wrist, on)
                    .ok_or("swing reach")?;
                out.push(Self::with_leg(q, leg, &ql));
                touching.push(k == 0 || k == last_seg);
            }
        }
        // A cheap first check: each waypoint and the joint-space midpoint before it (the
        // path's samples are checked later, on the edges that pass everything else).
        let iso = body.iso();
        let c_touch = self.clearances(-0.003 - self.press);
        let c_air = self.clearances(AIR_CLEARANCE_M);
        let mut prev = leg_q(q, leg);
        let mut full = *q;
        for (i, w) in out.iter().enumerate() {
            let ql = leg_q(w, leg);
            let c = if touching[i] { &c_touch } else { &c_air };
            // The joint-space points before this waypoint: its midpoint, or many through a
            // knee flip; and the waypoint itself, except the placement.
            let n = if Self::in_flip(flip_at, i) {
                FLIP_SAMPLES
            } else {
                2
            };
            let mut ends: Vec<[f64; 4]> = (1..n)
                .map(|k| {
                    let f = k as f64 / n as f64;
                    std::array::from_fn(|j| prev[j] + f * (ql[j] - prev[j]))
                })
                .collect();
            if i + 1 < out.len() {
                ends.push(ql);
            }
            for qs in &ends {
                full[leg * 4..leg * 4 + 4].copy_from_slice(qs);
                if self
                    .model
                    .leg_collision(self.terrain, &iso, &full, leg, false, c)
                    .is_some()
                {
                    return Err("swing clearance");
                }
            }
            prev = ql;
        }
        Ok(Swing {
            waypoints: out,
            touching,
            flip_at,
            lift: lift_a.max(over_b),
        })
    }

    /// The duration (s) of `swing`'s joint path from `q` (the [`JointPath`] execution
    /// follows), or `Err` if the path, sampled in time, brings the leg into the terrain or
    /// its partner's track (a track may touch the terrain leaving and reaching a surface).
    fn swing_path(
        &self,
        body: &BodyPose,
        q: &[f64; N_JOINTS],
        leg: usize,
        swing: &Swing,
    ) -> Result<f64, &'static str> {
        let (out, touching) = (&swing.waypoints, &swing.touching);
        let mut points: Vec<Vec<f64>> = vec![leg_q(q, leg).to_vec()];
        points.extend(out.iter().map(|w| leg_q(w, leg).to_vec()));
        let path = JointPath::through(&points, self.max_acc, 0.05).map_err(|_| "swing path")?;
        let iso = body.iso();
        let c_touch = self.clearances(-0.003 - self.press);
        let c_air = self.clearances(AIR_CLEARANCE_M);
        let mut full = *q;
        let mut ql = [0.0; 4];
        for (seg, traj) in path.segments.iter().enumerate() {
            let dur = traj.duration_s();
            // The track's last waypoint is its placement: no check there (it rests on it). A
            // knee flip is sampled densely.
            let n = if Self::in_flip(swing.flip_at, seg) {
                FLIP_SAMPLES
            } else {
                2
            };
            let mut samples: Vec<f64> = (1..n).map(|k| k as f64 / n as f64).collect();
            if seg + 1 < path.segments.len() {
                samples.push(1.0);
            }
            for &f in &samples {
                traj.positions_at(f * dur, &mut ql);
                full[leg * 4..leg * 4 + 4].copy_from_slice(&ql);
                let c = if touching[seg] { &c_touch } else { &c_air };
                if self
                    .model
                    .leg_collision(self.terrain, &iso, &full, leg, false, c)
                    .is_some()
                {
                    return Err("swing clearance");
                }
            }
        }
        Ok(path.duration_s())
    }

    /// Body poses from which `leg` can lift out of stance `n`: the four tracks reached and
    /// clear, the three others holding the robot with the margin, nearest the present pose
    /// first (at most `LIFT_POSES`; per body shift along x and y, up to `LIFT_HEIGHTS` body
    /// heights, over pitches around the tracks' slope and around level).
    fn lift_poses(&self, n: &StanceNode, leg: usize) -> Result<Vec<LiftPose>, &'static str> {
        let p = &self.params;
        let mut three: [Option<&Placement>; 4] = [0, 1, 2, 3].map(|l| Some(&n.place[l]));
        three[leg] = None;
        let need = p.min_margin_m + p.lift_margin_m;
        // Where the COM would be after a body shift (dx, dy): about 70 % of the shift moves
        // it (the tracks stay put). Shifts whose estimate falls 3 cm short are skipped.
        let com0 = self.model.com(&n.body, &n.q);
        let steps = (p.max_body_shift_m / p.body_step_m).floor() as i32;
        let mut shifts: Vec<(f64, f64)> = Vec::new();
        for k in -steps..=steps {
            for &dy in &p.side_shifts_m {
                let dx = k as f64 * p.body_step_m;
                let com = com0 + Vector3::new(0.7 * dx, 0.7 * dy, 0.0);
                if PlanModel::margin(&com, &three) >= need - 0.03 {
                    shifts.push((dx, dy));
                }
            }
        }
        if shifts.is_empty() {
            return Err("margin");
        }
        shifts.sort_by(|a, b| {
            (a.0.abs() + 2.0 * a.1.abs()).total_cmp(&(b.0.abs() + 2.0 * b.1.abs()))
        });
        let before: [&Placement; 4] = [0, 1, 2, 3].map(|l| &n.place[l]);
        let places = self.places_id(&n.place);
        let (mx, mz, slope) = self.body_line(&before);
        let mut first_fail = "reach";
        let mut out = Vec::new();
        let mut checks = 0;
        'shift: for (dx, dy) in shifts {
            let x = n.body.x + dx;
            let y = n.body.y + dy;
            let z_line = mz + slope * (x - mx) + p.body_height_m;
            let pitches = self.body_pitches(slope);
            let mut kept_dz: Vec<f64> = Vec::new();
            for &pitch in &pitches {
                for &dz in &p.body_dz_m {
                    checks += 1;
                    if checks > MAX_LIFT_CHECKS || out.len() >= LIFT_POSES {
                        break 'shift;
                    }
                    if kept_dz
                        .iter()
                        .any(|k| (k - dz).abs() < LIFT_HEIGHT_SPREAD_M)
                    {
                        continue;
                    }
                    let body = BodyPose {
                        x,
                        y,
                        z: z_line + dz,
                        pitch,
                    };
                    let Some(check) = self.pose_check(&n.place, places, n.flipped, &body) else {
                        continue;
                    };
                    let q_shift = check.q;
                    if PlanModel::margin(&check.com, &three) < need {
                        first_fail = "margin";
                        continue;
                    }
                    if let Some(what) = check.collision {
                        if self.debug {
                            eprintln!("      lift pose {body:.2?}: {what}");
                        }
                        first_fail = "clearance";
                        continue;
                    }
                    // The shift itself: half way in joint space.
                    let mid: [f64; N_JOINTS] = std::array::from_fn(|j| 0.5 * (n.q[j] + q_shift[j]));
                    let mid_body = BodyPose {
                        x: 0.5 * (n.body.x + body.x),
                        y: 0.5 * (n.body.y + body.y),
                        z: 0.5 * (n.body.z + body.z),
                        pitch: 0.5 * (n.body.pitch + body.pitch),
                    };
                    if !self.clear(&mid_body, &mid, [true; 4]) {
                        first_fail = "clearance";
                        continue;
                    }
                    out.push(LiftPose {
                        body,
                        q_shift,
                        com: check.com,
                    });
                    kept_dz.push(dz);
                    if kept_dz.len() >= LIFT_HEIGHTS {
                        continue 'shift;
                    }
                }
            }
        }
        if out.is_empty() {
            self.fail(first_fail);
            return Err(first_fail);
        }
        Ok(out)
    }

    /// The step of `leg` from stance `n` to placement `to` (landing on the other knee branch
    /// if `flip`), from the first of `poses` that lets it land: the edge.
    fn step(
        &self,
        n: &StanceNode,
        leg: usize,
        to: &Placement,
        flip: bool,
        poses: &[LiftPose],
    ) -> Result<Edge, &'static str> {
        let com0 = self.model.com(&n.body, &n.q);
        let mut first_fail = "reach";
        let mut flipped = n.flipped;
        flipped[leg] ^= flip;
        let places = self.places_id(&n.place);
        let to_key = self.place_key(to);
        for lp in poses {
            let pose = Self::pose_key(places, n.flipped, &lp.body);
            let core = cached(&self.steps, (pose, leg, to_key, flip), || {
                self.step_core(n, pose, leg, to, flip, lp)
                    .map(std::rc::Rc::new)
            });
            let core = match core {
                Ok(c) => c,
                Err(e) => {
                    if let Some(e) = e {
                        first_fail = e;
                    }
                    continue;
                }
            };
            let body = lp.body;
            // Energy: holding heat over each move's duration, plus positive work.
            let t_shift =
                PlanModel::move_time(&n.q, &lp.q_shift, self.max_acc, 0.05) + self.settle_s;
            let t_swing = core.t_path + self.settle_s;
            let com_b = lp.com;
            let weight = self.model.mass * self.model.g;
            let leg_share = self.model.leg_mass(leg) / self.model.mass;
            let lift_work =
                (com_b.z - com0.z).max(0.0) * weight + leg_share * weight * core.lift * 0.6;
            let energy = 0.5 * (n.heat_w + core.h4) * t_shift + core.h3 * t_swing + lift_work;
            let mut place = n.place.clone();
            place[leg] = to.clone();
            let to_node = StanceNode {
                place,
                body,
                q: core.q_land,
                heat_w: core.h4b,
                flipped,
            };
            return Ok(Edge {
                motion: Motion::Step {
                    leg,
                    shift: lp.q_shift,
                    swing: core.swing.clone(),
                },
                energy_j: energy,
                duration_s: t_shift + t_swing,
                to: to_node,
            });
        }
        self.fail(first_fail);
        Err(first_fail)
    }

    /// What the step of [`Planner::step`] from lift pose `lp` (its cache key `pose`) needs
    /// of that pose and `to` alone (cached there, so stances sharing placements and lift poses check it once),
    /// or the check that failed (`None` when only a swing pitch too steep for the lift did).
    fn step_core(
        &self,
        n: &StanceNode,
        pose: PoseKey,
        leg: usize,
        to: &Placement,
        flip: bool,
        lp: &LiftPose,
    ) -> Result<StepCore, Option<&'static str>> {
        let p = &self.params;
        let need = p.min_margin_m + p.lift_margin_m;
        let mut flipped = n.flipped;
        flipped[leg] ^= flip;
        let mut three: [Option<&Placement>; 4] = [0, 1, 2, 3].map(|l| Some(&n.place[l]));
        three[leg] = None;
        let mut after: [&Placement; 4] = [0, 1, 2, 3].map(|l| &n.place[l]);
        after[leg] = to;
        let body = lp.body;
        let ql = self
            .model
            .leg_ik(leg, &body, &to.tip, &to.wrist, flipped[leg])
            .ok_or(None)?;
        let q_land = Self::with_leg(&lp.q_shift, leg, &ql);
        if PlanModel::margin(&self.model.com(&body, &q_land), &three) < need {
            return Err(Some("margin"));
        }
        if !self.clear(&body, &q_land, [true; 4]) {
            return Err(Some("clearance"));
        }
        // The swing: the track carried at its own pitch, else lifted leading end up.
        let mut fail = None;
        let mut found = None;
        for &pitch in &SWING_PITCHES_RAD {
            match self.swing(
                &body,
                &lp.q_shift,
                leg,
                &n.place[leg],
                to,
                n.flipped[leg],
                flip,
                pitch,
            ) {
                Ok(s) => {
                    found = Some(s);
                    break;
                }
                Err(e) => {
                    if self.debug {
                        eprintln!("      lift pose {body:.3?}, swing pitch {pitch}: {e}");
                    }
                    // A pitch too steep for the lift is no reason: the level swing's is.
                    if e != "swing pitch" {
                        fail = Some(e);
                    }
                }
            }
        }
        let sw = found.ok_or(fail)?;
        // Margins along the swing (the leg's mass moves the COM).
        if sw.waypoints[..sw.waypoints.len() - 1]
            .iter()
            .any(|qs| PlanModel::margin(&self.model.com(&body, qs), &three) < need)
        {
            return Err(Some("margin"));
        }
        // The holding forces of the lift pose on four tracks and on three (once per pose).
        let heat = cached(&self.heats, (pose, leg), || {
            let four = [0, 1, 2, 3].map(|l| Some(&n.place[l]));
            self.model
                .holding(&body, &lp.q_shift, &four, self.friction, p.min_normal_n)
                .and_then(|(h4, _)| {
                    self.model
                        .holding(&body, &lp.q_shift, &three, self.friction, p.min_normal_n)
                        .map(|(h3, _)| (h4, h3))
                })
        });
        let Some((h4, h3)) = heat else {
            return Err(Some("equilibrium"));
        };
        let t_path = self
            .swing_path(&body, &lp.q_shift, leg, &sw)
            .map_err(Some)?;
        let four_b = after.map(Some);
        let (h4b, _) = self
            .model
            .holding(&body, &q_land, &four_b, self.friction, p.min_normal_n)
            .ok_or(Some("equilibrium"))?;
        Ok(StepCore {
            q_land,
            lift: sw.lift,
            swing: sw.waypoints,
            t_path,
            h4,
            h3,
            h4b,
        })
    }

    fn slide(&self, n: &StanceNode, leg: usize, dx: f64) -> Option<Edge> {
        let a = &n.place[leg];
        if a.tilt != 0.0 {
            return None;
        }
        let b = self.place(leg, a.tip.x + dx, 0.0)?;
        if (b.level - a.level).abs() > LEVEL_TOL_M {
            return None;
        }
        let mid = self.place(leg, a.tip.x + 0.5 * dx, 0.0)?;
        let f = n.flipped[leg];
        let qm = self.model.leg_ik(leg, &n.body, &mid.tip, &mid.wrist, f)?;
        let ql = self.model.leg_ik(leg, &n.body, &b.tip, &b.wrist, f)?;
        let end = Self::with_leg(&n.q, leg, &ql);
        if !self.clear(&n.body, &Self::with_leg(&n.q, leg, &qm), [true; 4])
            || !self.clear(&n.body, &end, [true; 4])
        {
            self.fail("slide clearance");
            return None;
        }
        let mut place = n.place.clone();
        place[leg] = b;
        let four = [0, 1, 2, 3].map(|l| Some(&place[l]));
        if PlanModel::margin(&self.model.com(&n.body, &end), &four) < self.params.min_margin_m {
            self.fail("slide margin");
            return None;
        }
        let (h, _) = self.model.holding(
            &n.body,
            &end,
            &four,
            self.friction,
            self.params.min_normal_n,
        )?;
        let t = SMOOTHSTEP_PEAK * dx.abs() / self.slide_speed + self.settle_s;
        let load = self.model.mass * self.model.g / 4.0;
        let energy = 0.5 * (n.heat_w + h) * t + self.params.rolling_resistance * load * dx.abs();
        Some(Edge {
            motion: Motion::Slide { leg, dx, end },
            energy_j: energy,
            duration_s: t,
            to: StanceNode {
                place,
                body: n.body,
                q: end,
                heat_w: h,
                flipped: n.flipped,
            },
        })
    }

    /// The body moved `dx` along x over the four planted tracks, to the first of the body
    /// heights and pitches of a lift pose (around the tracks' line, then level) from which
    /// the joint angles reach every track, solved along the body's straight path every
    /// `SWING_STEP_M` (joint-space interpolation between two stances would drag the planted
    /// tracks through their surfaces), each clear of the terrain, with the margin and
    /// holding forces on all four at the end: the edge.
    fn shift(&self, n: &StanceNode, dx: f64) -> Option<Edge> {
        let p = &self.params;
        let place: [&Placement; 4] = [0, 1, 2, 3].map(|l| &n.place[l]);
        let four = place.map(Some);
        let (mx, mz, slope) = self.body_line(&place);
        let x = n.body.x + dx;
        let z_line = mz + slope * (x - mx) + p.body_height_m;
        let pitches = self.body_pitches(slope);
        let waypoints = (dx.abs() / SWING_STEP_M).ceil().max(1.0) as usize;
        'pose: for &pitch in &pitches {
            for &dz in &p.body_dz_m {
                let body = BodyPose {
                    x,
                    y: n.body.y,
                    z: z_line + dz,
                    pitch,
                };
                let Some(end) = self.all_ik(&body, &place, n.flipped) else {
                    continue;
                };
                if PlanModel::margin(&self.model.com(&body, &end), &four) < p.min_margin_m {
                    continue;
                }
                let mut path = Vec::with_capacity(waypoints);
                for k in 1..=waypoints {
                    let f = k as f64 / waypoints as f64;
                    let at = BodyPose {
                        x: n.body.x + f * (body.x - n.body.x),
                        y: body.y,
                        z: n.body.z + f * (body.z - n.body.z),
                        pitch: n.body.pitch + f * (body.pitch - n.body.pitch),
                    };
                    let Some(q) = self.all_ik(&at, &place, n.flipped) else {
                        continue 'pose;
                    };
                    if !self.clear(&at, &q, [true; 4]) {
                        continue 'pose;
                    }
                    path.push(q);
                }
                let Some((h, _)) =
                    self.model
                        .holding(&body, &end, &four, self.friction, p.min_normal_n)
                else {
                    continue;
                };
                // The duration of the joint path execution follows through the waypoints.
                let points: Vec<Vec<f64>> = std::iter::once(n.q.to_vec())
                    .chain(path.iter().map(|q| q.to_vec()))
                    .collect();
                let t = JointPath::through(&points, self.max_acc, 0.05)
                    .ok()?
                    .duration_s()
                    + self.settle_s;
                let weight = self.model.mass * self.model.g;
                let rise = self.model.com(&body, &end).z - self.model.com(&n.body, &n.q).z;
                let energy = 0.5 * (n.heat_w + h) * t + rise.max(0.0) * weight;
                return Some(Edge {
                    motion: Motion::Shift { dx, path },
                    energy_j: energy,
                    duration_s: t,
                    to: StanceNode {
                        place: n.place.clone(),
                        body,
                        q: end,
                        heat_w: h,
                        flipped: n.flipped,
                    },
                });
            }
        }
        self.fail("shift");
        None
    }

    fn roll(&self, n: &StanceNode, dx: f64) -> Option<Edge> {
        if n.place.iter().any(|p| p.tilt != 0.0) {
            return None;
        }
        let mut place = Vec::with_capacity(4);
        for leg in 0..4 {
            let a = &n.place[leg];
            for f in [0.5, 1.0] {
                let b = self.place(leg, a.tip.x + f * dx, 0.0)?;
                if (b.level - a.level).abs() > LEVEL_TOL_M {
                    return None;
                }
                if f == 1.0 {
                    place.push(b);
                }
            }
        }
        let place: [Placement; 4] = place.try_into().ok()?;
        let body = BodyPose {
            x: n.body.x + dx,
            ..n.body
        };
        let mid = BodyPose {
            x: n.body.x + 0.5 * dx,
            ..n.body
        };
        if !self.clear(&mid, &n.q, [true; 4]) || !self.clear(&body, &n.q, [true; 4]) {
            self.fail("roll clearance");
            return None;
        }
        let four = [0, 1, 2, 3].map(|l| Some(&place[l]));
        let (h, _) =
            self.model
                .holding(&body, &n.q, &four, self.friction, self.params.min_normal_n)?;
        let t = SMOOTHSTEP_PEAK * dx.abs() / self.roll_speed + self.settle_s;
        let weight = self.model.mass * self.model.g;
        let energy = 0.5 * (n.heat_w + h) * t + self.params.rolling_resistance * weight * dx.abs();
        Some(Edge {
            motion: Motion::Roll { dx },
            energy_j: energy,
            duration_s: t,
            to: StanceNode {
                place,
                body,
                q: n.q,
                heat_w: h,
                flipped: n.flipped,
            },
        })
    }

    /// Every edge out of `n`, in a fixed order.
    pub fn successors(&self, n: &StanceNode) -> Vec<Edge> {
        let p = &self.params;
        let tilts = &p.tilts_rad;
        let mut out = Vec::new();
        for &dx in &p.rolls_m {
            out.extend(self.roll(n, dx));
        }
        for &dx in &p.shifts_m {
            out.extend(self.shift(n, dx));
        }
        for leg in 0..4 {
            for &dx in &p.slides_m {
                out.extend(self.slide(n, leg, dx));
            }
        }
        for (leg, name) in LEG_NAMES.iter().enumerate() {
            let poses = match self.lift_poses(n, leg) {
                Ok(p) => p,
                Err(why) => {
                    if self.debug {
                        eprintln!("    {name} cannot lift: {why}");
                    }
                    continue;
                }
            };
            if self.debug {
                eprintln!("    {} lifts from {} poses", LEG_NAMES[leg], poses.len());
            }
            let x0 = n.place[leg].tip.x;
            let flips = p.knee_flip_legs.contains(&leg);
            let k_lo = -((p.max_back_step_m / p.lattice_m).floor() as i32);
            let k_hi = (p.max_step_m / p.lattice_m).floor() as i32;
            // Forward steps farthest first, back steps farthest back first; kept: the first
            // feasible one and the next ones at least `STEP_SPREAD_M` nearer, at most
            // `STEPS_PER_LEG` forward and `BACK_STEPS_PER_LEG` back (a lattice step of a few
            // cm makes many near-equal edges).
            let forward: Vec<i32> = (1..=k_hi).rev().collect();
            let back: Vec<i32> = (k_lo..=-1).collect();
            for (ks, most) in [(forward, STEPS_PER_LEG), (back, BACK_STEPS_PER_LEG)] {
                let mut kept: Vec<f64> = Vec::new();
                for k in ks {
                    if kept.len() >= most {
                        break;
                    }
                    let x = x0 + k as f64 * p.lattice_m;
                    if kept
                        .last()
                        .is_some_and(|&xk| (xk - x).abs() < STEP_SPREAD_M)
                    {
                        continue;
                    }
                    if self.steps_to(n, leg, x, &poses, false, tilts, FIRST_OF_TWO, &mut out) > 0 {
                        kept.push(x);
                    }
                    if flips {
                        self.steps_to(n, leg, x, &poses, true, tilts, FIRST_OF_TWO, &mut out);
                    }
                }
            }
            // The track lifted and put back where its tip is at another tilt: how a rear
            // track comes to lean against the riser it is to step up (the rule-based gait's
            // stance before its rear lifts at 2 h_t has them at 0.4 rad, and from 0.3 rad no
            // rear lift plans: docs/results/README.md).
            let now = n.place[leg].tilt;
            let others: Vec<f64> = tilts
                .iter()
                .copied()
                .filter(|t| (t - now).abs() >= 0.05)
                .collect();
            let retilts = (usize::MAX, RETILTS_PER_LEG);
            self.steps_to(n, leg, x0, &poses, false, &others, retilts, &mut out);
            // A knee flip in place: the track lifted and put back on the other branch.
            if flips {
                self.steps_to(n, leg, x0, &poses, true, tilts, FIRST_OF_TWO, &mut out);
            }
        }
        out
    }

    /// The steps of `leg` out of `n` to placements at tip x `x` (on the other knee branch if
    /// `flip`), pushed onto `out`: the tilts of `tilts` (in order) that rest there and step,
    /// at most `most_tried` of those resting tried and `most_kept` kept. How many were kept.
    #[allow(clippy::too_many_arguments)]
    fn steps_to(
        &self,
        n: &StanceNode,
        leg: usize,
        x: f64,
        poses: &[LiftPose],
        flip: bool,
        tilts: &[f64],
        (most_tried, most_kept): (usize, usize),
        out: &mut Vec<Edge>,
    ) -> usize {
        let (mut tried, mut kept) = (0, 0);
        for &tilt in tilts {
            let Some(to) = self.place(leg, x, tilt) else {
                continue;
            };
            tried += 1;
            match self.step(n, leg, &to, flip, poses) {
                Ok(e) => {
                    out.push(e);
                    kept += 1;
                    if kept >= most_kept {
                        break;
                    }
                }
                Err(why) if self.debug => eprintln!(
                    "    {} to x {:.2} tilt {tilt:.1} (level {:.2}){}: {why}",
                    LEG_NAMES[leg],
                    x,
                    to.level,
                    if flip { " flipping its knee" } else { "" }
                ),
                Err(_) => {}
            }
            if tried >= most_tried {
                break;
            }
        }
        kept
    }

    /// Search for the plan of least cost from `start` to `goal`.
    pub fn plan(&self, start: &StanceNode, goal: &Goal) -> Result<Plan, NoPlan> {
        self.search(
            start,
            |n| self.at_goal(n, goal),
            |n| self.heuristic(n, goal),
        )
    }

    /// Search for the plan of least cost from `start` to a stance near `goal` (each track
    /// within its tolerances of the goal's placement): a waypoint of a longer climb.
    pub fn plan_to_stance(&self, start: &StanceNode, goal: &StanceGoal) -> Result<Plan, NoPlan> {
        self.search(
            start,
            |n| goal.reached(n),
            |n| goal.heuristic(n, &self.params),
        )
    }

    /// Weighted A* from `start` until a stance satisfies `at_goal`, guided by `heuristic` (J).
    fn search(
        &self,
        start: &StanceNode,
        at_goal: impl Fn(&StanceNode) -> bool,
        heuristic: impl Fn(&StanceNode) -> f64,
    ) -> Result<Plan, NoPlan> {
        let t0 = Instant::now();
        self.nodes.borrow_mut().clear();
        self.edges.borrow_mut().clear();
        self.poses.borrow_mut().clear();
        self.steps.borrow_mut().clear();
        self.heats.borrow_mut().clear();
        self.place_ids.borrow_mut().clear();
        let k0 = self.key(start);
        self.nodes.borrow_mut().insert(k0, start.clone());
        let expansions = RefCell::new(0usize);
        // The expanded stance nearest the goal (least heuristic, then latest), and how its
        // edges failed.
        let nearest: RefCell<Option<Nearest>> = RefCell::new(None);
        let w = self.params.heuristic_weight;
        let result = astar(
            &k0,
            |k| {
                let mut e = expansions.borrow_mut();
                if *e >= self.params.max_expansions {
                    return Vec::new();
                }
                *e += 1;
                let n = self.nodes.borrow()[k].clone();
                self.tally.borrow_mut().clear();
                let h = heuristic(&n);
                if self.debug {
                    eprintln!("expand {}: h {h:.1}: {}", *e, self.describe(&n));
                }
                let succ = self.successors(&n);
                if self.debug {
                    let names: Vec<String> = succ
                        .iter()
                        .map(|s| format!("{} {:.0}J", s.motion.describe(), s.energy_j))
                        .collect();
                    eprintln!("  -> {}", names.join(", "));
                }
                {
                    let mut best = nearest.borrow_mut();
                    if best.as_ref().is_none_or(|b| h <= b.0) {
                        *best = Some((h, *k, self.tally.borrow().clone()));
                    }
                }
                let mut out = Vec::with_capacity(succ.len());
                for e in succ {
                    let kk = self.key(&e.to);
                    let cost = e.energy_j + self.params.time_weight_j_per_s * e.duration_s;
                    let c = (cost * 1000.0).round().max(1.0) as u64;
                    self.edges
                        .borrow_mut()
                        .insert((*k, kk), (e.motion.clone(), e.energy_j, e.duration_s));
                    self.nodes.borrow_mut().entry(kk).or_insert(e.to);
                    out.push((kk, c));
                }
                out
            },
            |k| {
                let n = &self.nodes.borrow()[k];
                (w * heuristic(n) * 1000.0) as u64
            },
            |k| at_goal(&self.nodes.borrow()[k]),
        );
        let expansions = *expansions.borrow();
        let Some((path, _)) = result else {
            let best = nearest.borrow().clone();
            let (stance, failures) = match best {
                Some((_, k, f)) => (self.describe(&self.nodes.borrow()[&k]), f),
                None => (self.describe(start), BTreeMap::new()),
            };
            return Err(NoPlan {
                expansions,
                stance,
                failures,
            });
        };
        let mut edges = Vec::with_capacity(path.len());
        for pair in path.windows(2) {
            let (motion, energy_j, duration_s) = self.edges.borrow()[&(pair[0], pair[1])].clone();
            edges.push(Edge {
                motion,
                energy_j,
                duration_s,
                to: self.nodes.borrow()[&pair[1]].clone(),
            });
        }
        Ok(Plan {
            start: start.clone(),
            predicted_j: edges.iter().map(|e| e.energy_j).sum(),
            duration_s: edges.iter().map(|e| e.duration_s).sum(),
            edges,
            expansions,
            planning_s: t0.elapsed().as_secs_f64(),
        })
    }

    /// A stance in words: each track's tip x, level and tilt (and a knee on the other
    /// branch), the body pose.
    pub fn describe(&self, n: &StanceNode) -> String {
        let tracks: Vec<String> = (0..4)
            .map(|l| {
                format!(
                    "{} x {:.2} on {:.2} tilt {:.1}{}",
                    LEG_NAMES[l],
                    n.place[l].tip.x,
                    n.place[l].level,
                    n.place[l].tilt,
                    if n.flipped[l] { " knee flipped" } else { "" }
                )
            })
            .collect();
        format!(
            "{}; body at x {:.2}, y {:.2}, z {:.2}, pitch {:.2}",
            tracks.join(", "),
            n.body.x,
            n.body.y,
            n.body.z,
            n.body.pitch
        )
    }
}
