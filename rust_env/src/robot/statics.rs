//! Statics of a stance: the contact forces that hold the robot still, and among them the
//! ones that cost the least motor heat.
//!
//! A stance is a set of [`Contact`]s (points where a track rests, with the surface's normal
//! and friction) and the robot's weight acting at its centre of mass `c`. Contact forces
//! `f_i` (the forces of the terrain on the robot, world frame) balance it when
//!
//! ```text
//! Σ f_i + m g = 0,        Σ (p_i − c) × f_i = 0,
//! ```
//!
//! each `f_i` pushes out of its surface with at least a minimum normal force, and each lies
//! inside a linearised friction cone ([`Pyramid`]). For contacts on one horizontal plane
//! this is exactly the paper's test (the COM's ground projection inside the support
//! polygon, [`crate::robot::stability`]), whatever the friction; the same equations hold
//! for non-coplanar contacts (a track on a tread and another against a riser or a nosing),
//! where friction can matter.
//!
//! - [`equilibrium`]: is there such a set of forces? A linear program; when there is none,
//!   [`NoEquilibrium`] says which check fails, with the numbers.
//! - [`least_heat`] / [`optimal_forces`]: with four tracks down the stance is statically
//!   indeterminate, and each balancing force set costs a different armature heat
//!   `Σ_j (τ_j/K_t)² R_a` (the holding heat of eq. 3). Given each leg's map from its contact
//!   forces to its joint torques ([`LegTorqueModel`]) this picks the force set of least heat
//!   (a quadratic program); without the maps, the least force `Σ |f_i|²`, or on request the
//!   least tangential (internal) force.
//!
//! Both are solved by `clarabel`'s interior-point method: deterministic (same input, same
//! bits), no physics step, a fraction of a millisecond for 8 contacts. Units: N, m, kg, W.

use clarabel::algebra::CscMatrix;
use clarabel::solver::{
    DefaultSettingsBuilder, DefaultSolver, IPSolver, SolverStatus, SupportedConeT,
};
use nalgebra::{Matrix3x4, Matrix4x3, Vector3, Vector4};

use crate::robot::config::MotorModel;
use crate::robot::kinematics::LEG_NAMES;
use crate::robot::stability::SupportPolygon;

/// Number of legs; [`Contact::leg`] indexes [`LEG_NAMES`] (fl, fr, rl, rr).
const N_LEGS: usize = 4;

/// How far a contact normal may be from unit length (it is normalised after the check).
pub const NORMAL_LENGTH_TOLERANCE: f64 = 1e-6;

/// A contact force whose normal component is below this fraction of the weight counts as
/// unloaded: its [`Forces::tangential_ratio`] is reported as 0.
pub const UNLOADED_FRACTION: f64 = 1e-9;

/// Tolerance of the a-posteriori check of a solver answer, as a fraction of the weight
/// (forces) and of the weight times the stance's size (moments).
const CHECK_TOLERANCE: f64 = 1e-6;

/// Weight of the `Σ |f|²` tie-break added to the least-heat and least-tangential
/// objectives, relative to the mean diagonal of their quadratic term. Forces that load no
/// joint (two ends of one track squeezing each other) or no tangential component (how the
/// normal load is shared) are otherwise free; this makes the answer unique and smallest.
const TIE_BREAK: f64 = 1e-4;

/// Added to each usable friction ratio when the diagnosis weighs tangential forces by
/// `1 / μ²`, so that a frictionless contact gets a large weight, not an infinite one.
const FRICTIONLESS_SCALE: f64 = 1e-3;

/// One point where the robot rests on the terrain.
#[derive(Clone, Debug, PartialEq)]
pub struct Contact {
    /// The contact point, world frame, m.
    pub point: Vector3<f64>,
    /// The surface's unit normal at the point, pointing out of the terrain into the robot.
    pub normal: Vector3<f64>,
    /// Coulomb friction coefficient μ ≥ 0 (tangential force ≤ μ × normal force).
    pub friction: f64,
    /// Which leg's track this contact belongs to: an index into [`LEG_NAMES`] (0..4).
    pub leg: usize,
}

impl Contact {
    /// A contact at `point` on a surface with unit `normal`, friction `friction`, on `leg`.
    pub fn new(point: Vector3<f64>, normal: Vector3<f64>, friction: f64, leg: usize) -> Self {
        Self {
            point,
            normal,
            friction,
            leg,
        }
    }
}

/// The linearised friction cone: a pyramid inscribed in the Coulomb cone
/// `|f_t| ≤ μ f_n`, so every force it admits is one the real cone admits too (a stance
/// judged balanced is balanced). Its faces sit at `μ cos(π/N)` from the axis.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Pyramid {
    /// 4 faces: keeps at least cos(π/4) = 71 % of the friction, in the worst direction.
    Four,
    /// 8 faces (the default): keeps at least cos(π/8) = 92.4 % of the friction in every
    /// tangential direction, for 4 more inequalities per contact.
    #[default]
    Eight,
}

impl Pyramid {
    /// Number of faces.
    pub fn sides(self) -> usize {
        match self {
            Pyramid::Four => 4,
            Pyramid::Eight => 8,
        }
    }

    /// The fraction of μ it admits in its worst tangential direction, `cos(π/N)`.
    pub fn inner_fraction(self) -> f64 {
        (std::f64::consts::PI / self.sides() as f64).cos()
    }
}

/// One leg's statics: the linear map from its contact forces to its four joint torques and
/// the heat weight of each joint.
///
/// The torques the leg's motors must hold are
/// `τ = Σ_k contact_maps[k] f_k + gravity_torque`, summed over the leg's contacts `k` in
/// the order they appear in [`ForceProblem::contacts`], with `f_k` the force of the terrain
/// on the robot (world frame). With `J` the contact point's Jacobian in world coordinates
/// (the body-frame [`crate::robot::kinematics::LegKinematics::point_jacobian`] rotated by the
/// body's orientation), the map is `−Jᵀ` ([`contact_map`]): the motors hold what the terrain
/// pushes. `gravity_torque` is what they hold against the weight of the leg's own links.
#[derive(Clone, Debug, PartialEq)]
pub struct LegTorqueModel {
    /// One 4×3 matrix per contact of this leg, in contact order (N·m per N, i.e. m).
    pub contact_maps: Vec<Matrix4x3<f64>>,
    /// Joint torques with no contact force, from the leg's own weight, N·m.
    pub gravity_torque: Vector4<f64>,
    /// Heat weight `R_a / K_t²` of each joint's motor, W/(N·m)² ([`heat_weight`]).
    pub heat_weight: Vector4<f64>,
}

/// The heat weight `R_a / K_t²` of a motor: its armature heat rate is this times τ², in W
/// (eqs. 3 and 5: `I_a = τ / K_t`, heat `I_a² R_a`).
pub fn heat_weight(motor: &MotorModel) -> f64 {
    motor.r_a / (motor.k_t * motor.k_t)
}

/// The [`LegTorqueModel::contact_maps`] entry of a contact whose point has the world-frame
/// Jacobian `jacobian_world` (3×4, d(point)/dθ): `−Jᵀ`.
///
/// At rest the joint torques `τ` and the generalised force `Jᵀ f` of the terrain's force
/// `f` on the leg cancel: `τ = −Jᵀ f` (plus the leg's gravity torque).
pub fn contact_map(jacobian_world: &Matrix3x4<f64>) -> Matrix4x3<f64> {
    -jacobian_world.transpose()
}

/// A statics problem: the stance's contacts and the robot's weight.
#[derive(Clone, Debug, PartialEq)]
pub struct ForceProblem {
    /// The contacts; their order is the order of every per-contact output.
    pub contacts: Vec<Contact>,
    /// The robot's total mass, kg (> 0).
    pub mass_kg: f64,
    /// The centre of mass of the whole robot in this pose, world frame, m.
    pub com: Vector3<f64>,
    /// Gravity, m/s² (non-zero).
    pub gravity: Vector3<f64>,
    /// The least normal force each contact must carry, N (≥ 0): a planted track that
    /// carries nothing may slip or lift.
    pub min_normal_n: f64,
    /// The linearised friction cone.
    pub pyramid: Pyramid,
    /// Per leg (in [`LEG_NAMES`] order), its torque map and heat weights; `None` for a leg
    /// without one. [`least_heat`] needs them for every leg with contacts, or for none.
    pub legs: [Option<LegTorqueModel>; N_LEGS],
}

impl ForceProblem {
    /// A problem with gravity `(0, 0, −9.81)`, no minimum normal force, the 8-sided
    /// pyramid and no torque maps.
    pub fn new(contacts: Vec<Contact>, mass_kg: f64, com: Vector3<f64>) -> Self {
        Self {
            contacts,
            mass_kg,
            com,
            gravity: Vector3::new(0.0, 0.0, -9.81),
            min_normal_n: 0.0,
            pyramid: Pyramid::Eight,
            legs: [None, None, None, None],
        }
    }

    /// The robot's weight `m |g|`, N.
    pub fn weight_n(&self) -> f64 {
        self.mass_kg * self.gravity.norm()
    }
}

/// A set of balancing contact forces.
#[derive(Clone, Debug, PartialEq)]
pub struct Forces {
    /// Force of the terrain on the robot at each contact (contact order), world frame, N.
    pub per_contact: Vec<Vector3<f64>>,
    /// Normal component `f · n` of each force, N.
    pub normal_n: Vec<f64>,
    /// Tangential over normal force `|f_t| / f_n` of each contact: the friction it uses
    /// (0 for an unloaded contact, see [`UNLOADED_FRACTION`]).
    pub tangential_ratio: Vec<f64>,
    /// The paper's static stability margin (m, [`SupportPolygon::margin`]) of the COM's
    /// projection along gravity, when every contact normal is parallel to gravity (exactly
    /// the equilibrium test when the contacts also lie in one plane and no minimum normal
    /// force is asked); `None` otherwise.
    pub support_margin_m: Option<f64>,
}

/// What [`optimal_forces`] minimises among the balancing force sets.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Objective {
    /// The armature heat rate `Σ_j w_j τ_j²` over the legs' joints (needs the legs' torque
    /// maps; without any it falls back to [`Objective::LeastForce`]).
    #[default]
    LeastHeat,
    /// `Σ |f_i|²`: on a symmetric stance no internal tangential forces.
    LeastForce,
    /// `Σ |f_t,i|²`, the tangential forces only: the least internal (friction) force,
    /// whatever the normal load sharing costs.
    LeastTangential,
}

/// The optimal balancing forces and what they cost.
#[derive(Clone, Debug, PartialEq)]
pub struct Solution {
    /// The forces, their normal components and friction ratios.
    pub forces: Forces,
    /// Per leg with a [`LegTorqueModel`], its four joint torques, N·m.
    pub joint_torques: [Option<Vector4<f64>>; N_LEGS],
    /// Predicted armature heat rate `Σ_j w_j τ_j²` over the legs with a torque model, W;
    /// `None` when no leg has one.
    pub heat_w: Option<f64>,
    /// What was minimised ([`Objective::LeastHeat`] falls back to
    /// [`Objective::LeastForce`] when no leg has a torque model or every weight is 0).
    pub minimised: Objective,
}

/// Why no set of contact forces holds the robot still (or why the question could not be
/// asked). Its `Display` is a sentence for an error message.
#[derive(Clone, Debug, PartialEq)]
pub enum NoEquilibrium {
    /// There are no contacts.
    NoContacts,
    /// Every contact normal is parallel to gravity and the COM's projection lies outside the
    /// support polygon (the paper's test).
    ComOutsideSupport {
        /// The COM projected along gravity (x, y for vertical gravity), m.
        com_xy: [f64; 2],
        /// Signed stability margin, m (negative outside).
        margin_m: f64,
        /// The support polygon, counter-clockwise, m.
        vertices: Vec<[f64; 2]>,
    },
    /// The stance balances only with some contact carrying less than the minimum normal
    /// force.
    MinNormalForce {
        /// The minimum asked, N.
        min_normal_n: f64,
        /// Number of contacts.
        contacts: usize,
        /// The stability margin when every normal is parallel to gravity, m.
        margin_m: Option<f64>,
    },
    /// No forces pushing out of the surfaces balance the weight and its moment, even with
    /// unlimited friction (non-coplanar contacts).
    NoPushingForces {
        /// The weight, N.
        weight_n: f64,
        /// The force left unbalanced by the best pushing forces, N.
        residual_force_n: f64,
        /// The moment about the COM left unbalanced by them, N·m.
        residual_moment_nm: f64,
    },
    /// The stance balances with unlimited friction but not with the contacts' own. The
    /// numbers are those of the balance with unlimited friction that uses each contact's
    /// friction least (`Σ |f_t,i|² / μ_i²`), at the contact where it exceeds the friction
    /// most.
    FrictionInsufficient {
        /// The contact.
        contact: usize,
        /// Its leg ([`LEG_NAMES`] index).
        leg: usize,
        /// Its tangential force in that balance, N.
        tangential_n: f64,
        /// Its normal force in that balance, N.
        normal_n: f64,
        /// Its friction coefficient μ.
        friction: f64,
        /// The tangential/normal ratio the pyramid admits in its worst direction,
        /// `μ cos(π/N)`.
        usable: f64,
        /// Faces of the pyramid.
        sides: usize,
    },
    /// An input is malformed (non-finite, out of range, inconsistent sizes).
    InvalidInput {
        /// The field, e.g. `contacts[2].normal`.
        name: String,
        /// What was wrong and what was expected.
        message: String,
    },
    /// The solver stopped without an answer.
    Solver {
        /// clarabel's status.
        status: String,
        /// Iterations run.
        iterations: u32,
    },
}

impl std::fmt::Display for NoEquilibrium {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            NoEquilibrium::NoContacts => {
                write!(
                    f,
                    "static equilibrium: no contacts (every track in the air)"
                )
            }
            NoEquilibrium::ComOutsideSupport {
                com_xy,
                margin_m,
                vertices,
            } => {
                let poly: Vec<String> = vertices
                    .iter()
                    .map(|v| format!("({:.4}, {:.4})", v[0], v[1]))
                    .collect();
                let place = if *margin_m < 0.0 {
                    format!("{:.4} m outside", -margin_m)
                } else {
                    format!("on the edge ({margin_m:.2e} m) of")
                };
                write!(
                    f,
                    "static equilibrium: the COM projection ({:.4}, {:.4}) m lies {place} the \
                     support polygon [{}] (contact normals parallel to gravity: the \
                     support-polygon test)",
                    com_xy[0],
                    com_xy[1],
                    poly.join(", ")
                )
            }
            NoEquilibrium::MinNormalForce {
                min_normal_n,
                contacts,
                margin_m,
            } => {
                write!(
                    f,
                    "static equilibrium: no balance with at least {min_normal_n} N of normal \
                     force at each of the {contacts} contacts (it balances only with some \
                     contact carrying less)"
                )?;
                if let Some(m) = margin_m {
                    write!(
                        f,
                        "; the COM projection is {m:.4} m inside the support polygon, too \
                         close to its edge"
                    )?;
                }
                Ok(())
            }
            NoEquilibrium::NoPushingForces {
                weight_n,
                residual_force_n,
                residual_moment_nm,
            } => write!(
                f,
                "static equilibrium: no contact forces pushing out of the surfaces balance the \
                 weight ({weight_n:.1} N) and its moment about the COM, even with unlimited \
                 friction; the nearest leave {residual_force_n:.2} N and \
                 {residual_moment_nm:.3} N·m unbalanced"
            ),
            NoEquilibrium::FrictionInsufficient {
                contact,
                leg,
                tangential_n,
                normal_n,
                friction,
                usable,
                sides,
            } => {
                write!(
                    f,
                    "static equilibrium: friction insufficient: it balances only with more \
                     friction; the balance using friction least needs {tangential_n:.2} N \
                     tangential on {normal_n:.2} N normal"
                )?;
                if *normal_n > 0.0 {
                    write!(f, " (ratio {:.3})", tangential_n / normal_n)?;
                }
                write!(
                    f,
                    " at contact {contact} (leg {}), whose friction {friction:.3} admits a \
                     ratio of {usable:.3} inside the {sides}-sided pyramid",
                    LEG_NAMES.get(*leg).unwrap_or(&"?")
                )
            }
            NoEquilibrium::InvalidInput { name, message } => {
                write!(f, "invalid input `{name}`: {message}")
            }
            NoEquilibrium::Solver { status, iterations } => write!(
                f,
                "static equilibrium: the solver (clarabel) stopped with status {status} after \
                 {iterations} iterations"
            ),
        }
    }
}

impl std::error::Error for NoEquilibrium {}

/// Is there a set of contact forces that holds the robot still? Returns one: the balancing
/// forces of least total normal force (a linear program, so a vertex of the feasible set:
/// some contacts may sit on their friction or minimum-normal bound; for forces to command,
/// use [`least_heat`]).
///
/// # Errors
/// [`NoEquilibrium`] naming the failed check: no contacts; the COM projection outside the
/// support polygon (normals parallel to gravity); the minimum normal force; no pushing
/// forces balance even with unlimited friction; friction insufficient; a malformed input.
pub fn equilibrium(problem: &ForceProblem) -> Result<Forces, NoEquilibrium> {
    let s = Setup::new(problem)?;
    let prog = s.constraints(true, problem.min_normal_n);
    let n = 3 * s.n;
    let q: Vec<f64> = (0..n).map(|k| s.normals[k / 3][k % 3]).collect();
    match solve(&Quadratic::zero(n), &q, &prog) {
        Outcome::Solved(x) => Ok(s.forces(&x)),
        Outcome::Infeasible => Err(s.diagnose()),
        Outcome::Failed(e) => Err(e),
    }
}

/// The balancing forces of least armature heat rate `Σ_j w_j τ_j²` when the legs' torque
/// maps are given, else of least force `Σ |f_i|²`; [`optimal_forces`] with
/// [`Objective::LeastHeat`].
///
/// # Errors
/// As [`equilibrium`]; also [`NoEquilibrium::InvalidInput`] when some but not all legs with
/// contacts have a torque model.
pub fn least_heat(problem: &ForceProblem) -> Result<Solution, NoEquilibrium> {
    optimal_forces(problem, Objective::LeastHeat)
}

/// The balancing forces that minimise `objective` (a quadratic program), with the joint
/// torques and heat rate of every leg that has a torque model.
///
/// # Errors
/// As [`least_heat`].
pub fn optimal_forces(
    problem: &ForceProblem,
    objective: Objective,
) -> Result<Solution, NoEquilibrium> {
    let s = Setup::new(problem)?;
    let prog = s.constraints(true, problem.min_normal_n);
    let (quad, q, minimised) = s.objective(objective)?;
    let x = match solve(&quad, &q, &prog) {
        Outcome::Solved(x) => x,
        Outcome::Infeasible => return Err(s.diagnose()),
        Outcome::Failed(e) => return Err(e),
    };
    let forces = s.forces(&x);
    let mut joint_torques = [None; N_LEGS];
    let mut heat = None;
    for (leg, model) in problem.legs.iter().enumerate() {
        if let Some(model) = model {
            let mut tau = model.gravity_torque;
            for (map, &c) in model.contact_maps.iter().zip(&s.leg_contacts[leg]) {
                tau += map * forces.per_contact[c];
            }
            let h: f64 = (0..4).map(|j| model.heat_weight[j] * tau[j] * tau[j]).sum();
            *heat.get_or_insert(0.0) += h;
            joint_torques[leg] = Some(tau);
        }
    }
    Ok(Solution {
        forces,
        joint_torques,
        heat_w: heat,
        minimised,
    })
}

/// A checked problem with the quantities every program shares. Forces are scaled by the
/// weight (`x = f / W`) and moments by the stance's size `ell`, so the programs are O(1).
struct Setup<'a> {
    p: &'a ForceProblem,
    /// Number of contacts.
    n: usize,
    /// `m |g|`, N.
    weight: f64,
    /// Unit vector against gravity.
    up: Vector3<f64>,
    /// Largest distance from the COM to a contact (at least 1 mm), m.
    ell: f64,
    /// Unit normals.
    normals: Vec<Vector3<f64>>,
    /// Two unit tangents per contact, `t2 = n × t1`.
    tangents: Vec<[Vector3<f64>; 2]>,
    /// Contact indices of each leg, in contact order.
    leg_contacts: [Vec<usize>; N_LEGS],
}

fn invalid(name: impl Into<String>, message: impl Into<String>) -> NoEquilibrium {
    NoEquilibrium::InvalidInput {
        name: name.into(),
        message: message.into(),
    }
}

fn finite3(v: &Vector3<f64>) -> bool {
    v.iter().all(|c| c.is_finite())
}

/// A deterministic tangent pair: world x (or y, for a normal near x) made orthogonal to `n`.
fn tangent_basis(n: &Vector3<f64>) -> [Vector3<f64>; 2] {
    let a = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    let t1 = (a - n * n.dot(&a)).normalize();
    [t1, n.cross(&t1)]
}

impl<'a> Setup<'a> {
    fn new(p: &'a ForceProblem) -> Result<Self, NoEquilibrium> {
        if !(p.mass_kg.is_finite() && p.mass_kg > 0.0) {
            return Err(invalid(
                "mass_kg",
                format!("must be finite and > 0, got {}", p.mass_kg),
            ));
        }
        if !finite3(&p.com) {
            return Err(invalid(
                "com",
                format!("must be finite, got {:?}", p.com.as_slice()),
            ));
        }
        let g = p.gravity.norm();
        if !(finite3(&p.gravity) && g > 0.0) {
            return Err(invalid(
                "gravity",
                format!(
                    "must be finite and non-zero, got {:?}",
                    p.gravity.as_slice()
                ),
            ));
        }
        if !(p.min_normal_n.is_finite() && p.min_normal_n >= 0.0) {
            return Err(invalid(
                "min_normal_n",
                format!("must be finite and >= 0, got {}", p.min_normal_n),
            ));
        }
        let mut normals = Vec::with_capacity(p.contacts.len());
        let mut leg_contacts: [Vec<usize>; N_LEGS] = Default::default();
        let mut ell: f64 = 1e-3;
        for (i, c) in p.contacts.iter().enumerate() {
            if !finite3(&c.point) {
                return Err(invalid(
                    format!("contacts[{i}].point"),
                    format!("must be finite, got {:?}", c.point.as_slice()),
                ));
            }
            let len = c.normal.norm();
            if !(finite3(&c.normal) && (len - 1.0).abs() <= NORMAL_LENGTH_TOLERANCE) {
                return Err(invalid(
                    format!("contacts[{i}].normal"),
                    format!(
                        "must be a finite unit vector, got {:?}",
                        c.normal.as_slice()
                    ),
                ));
            }
            if !(c.friction.is_finite() && c.friction >= 0.0) {
                return Err(invalid(
                    format!("contacts[{i}].friction"),
                    format!("must be finite and >= 0, got {}", c.friction),
                ));
            }
            if c.leg >= N_LEGS {
                return Err(invalid(
                    format!("contacts[{i}].leg"),
                    format!("must be a leg index 0..4 (fl, fr, rl, rr), got {}", c.leg),
                ));
            }
            normals.push(c.normal / len);
            leg_contacts[c.leg].push(i);
            ell = ell.max((c.point - p.com).norm());
        }
        for (leg, model) in p.legs.iter().enumerate() {
            let Some(m) = model else { continue };
            let name = LEG_NAMES[leg];
            let k = leg_contacts[leg].len();
            if m.contact_maps.len() != k {
                return Err(invalid(
                    format!("legs[{leg}].contact_maps"),
                    format!(
                        "leg {name} has {k} contacts, so needs {k} maps (one per contact, in \
                         contact order), got {}",
                        m.contact_maps.len()
                    ),
                ));
            }
            if !m
                .contact_maps
                .iter()
                .all(|a| a.iter().all(|v| v.is_finite()))
            {
                return Err(invalid(
                    format!("legs[{leg}].contact_maps"),
                    "must be finite",
                ));
            }
            if !m.gravity_torque.iter().all(|v| v.is_finite()) {
                return Err(invalid(
                    format!("legs[{leg}].gravity_torque"),
                    format!("must be finite, got {:?}", m.gravity_torque.as_slice()),
                ));
            }
            if !m.heat_weight.iter().all(|v| v.is_finite() && *v >= 0.0) {
                return Err(invalid(
                    format!("legs[{leg}].heat_weight"),
                    format!(
                        "must be finite and >= 0, got {:?}",
                        m.heat_weight.as_slice()
                    ),
                ));
            }
        }
        if p.contacts.is_empty() {
            return Err(NoEquilibrium::NoContacts);
        }
        Ok(Self {
            p,
            n: p.contacts.len(),
            weight: p.mass_kg * g,
            up: -p.gravity / g,
            ell,
            tangents: normals.iter().map(tangent_basis).collect(),
            normals,
            leg_contacts,
        })
    }

    /// The constraints in scaled variables: the 6 balance equations, then per contact the
    /// normal bound and (with `friction`) the pyramid faces; a frictionless contact's two
    /// tangential components are equations instead.
    fn constraints(&self, friction: bool, min_normal_n: f64) -> Program {
        let mut prog = Program::default();
        for axis in 0..3 {
            let row: Vec<(usize, f64)> = (0..self.n).map(|i| (3 * i + axis, 1.0)).collect();
            prog.eq.push((row, self.up[axis]));
        }
        for axis in 0..3 {
            let mut row = Vec::with_capacity(2 * self.n);
            for (i, c) in self.p.contacts.iter().enumerate() {
                // Row `axis` of [r]× with r = (p − c) / ell: (r × f)_axis.
                let r = (c.point - self.p.com) / self.ell;
                let (a, b) = ((axis + 1) % 3, (axis + 2) % 3);
                row.push((3 * i + b, r[a]));
                row.push((3 * i + a, -r[b]));
            }
            prog.eq.push((row, 0.0));
        }
        let sides = self.p.pyramid.sides();
        let inner = self.p.pyramid.inner_fraction();
        for (i, c) in self.p.contacts.iter().enumerate() {
            let n = self.normals[i];
            let vec_row = |v: Vector3<f64>| -> Vec<(usize, f64)> {
                (0..3).map(|k| (3 * i + k, v[k])).collect()
            };
            prog.ineq.push((vec_row(-n), -min_normal_n / self.weight));
            if !friction {
                continue;
            }
            let [t1, t2] = self.tangents[i];
            if c.friction == 0.0 {
                prog.eq.push((vec_row(t1), 0.0));
                prog.eq.push((vec_row(t2), 0.0));
                continue;
            }
            for k in 0..sides {
                let (s, co) = (2.0 * std::f64::consts::PI * k as f64 / sides as f64).sin_cos();
                let d = t1 * co + t2 * s;
                prog.ineq.push((vec_row(d - n * (c.friction * inner)), 0.0));
            }
        }
        prog
    }

    /// The objective's quadratic and linear terms in scaled variables.
    fn objective(
        &self,
        objective: Objective,
    ) -> Result<(Quadratic, Vec<f64>, Objective), NoEquilibrium> {
        let n = 3 * self.n;
        let mut quad = Quadratic::zero(n);
        let mut q = vec![0.0; n];
        let mut objective = objective;
        if objective == Objective::LeastHeat {
            let with_model: Vec<usize> =
                (0..N_LEGS).filter(|&l| self.p.legs[l].is_some()).collect();
            let weights: Vec<f64> = with_model
                .iter()
                .filter_map(|&l| self.p.legs[l].as_ref())
                .flat_map(|m| m.heat_weight.iter().copied())
                .filter(|&w| w > 0.0)
                .collect();
            if weights.is_empty() {
                objective = Objective::LeastForce;
            } else {
                for (leg, name) in LEG_NAMES.iter().enumerate() {
                    if !self.leg_contacts[leg].is_empty() && self.p.legs[leg].is_none() {
                        return Err(invalid(
                            format!("legs[{leg}]"),
                            format!(
                                "leg {name} has contacts but no torque model while other legs \
                                 have one; give one for every leg with contacts, or none"
                            ),
                        ));
                    }
                }
                let mean_w = weights.iter().sum::<f64>() / weights.len() as f64;
                for &leg in &with_model {
                    let Some(m) = &self.p.legs[leg] else { continue };
                    for j in 0..4 {
                        let w = m.heat_weight[j] / mean_w;
                        if w == 0.0 {
                            continue;
                        }
                        // τ_j / W = a · x + g_j / W, a over the leg's contact columns.
                        let mut a: Vec<(usize, f64)> = Vec::new();
                        for (map, &c) in m.contact_maps.iter().zip(&self.leg_contacts[leg]) {
                            for k in 0..3 {
                                a.push((3 * c + k, map[(j, k)]));
                            }
                        }
                        let g = m.gravity_torque[j] / self.weight;
                        for &(r, ar) in &a {
                            q[r] += 2.0 * w * g * ar;
                            for &(c, ac) in &a {
                                quad.add(r, c, 2.0 * w * ar * ac);
                            }
                        }
                    }
                }
                quad.tie_break(TIE_BREAK);
            }
        }
        match objective {
            Objective::LeastHeat => {}
            Objective::LeastForce => quad.add_diagonal(2.0),
            Objective::LeastTangential => {
                for (i, n_i) in self.normals.iter().enumerate() {
                    for r in 0..3 {
                        for c in 0..3 {
                            let id = if r == c { 1.0 } else { 0.0 };
                            quad.add(3 * i + r, 3 * i + c, 2.0 * (id - n_i[r] * n_i[c]));
                        }
                    }
                }
                quad.tie_break(TIE_BREAK);
            }
        }
        Ok((quad, q, objective))
    }

    /// Forces, normal components, ratios and margin from a scaled solution.
    fn forces(&self, x: &[f64]) -> Forces {
        let per_contact: Vec<Vector3<f64>> = (0..self.n)
            .map(|i| Vector3::new(x[3 * i], x[3 * i + 1], x[3 * i + 2]) * self.weight)
            .collect();
        let normal_n: Vec<f64> = per_contact
            .iter()
            .zip(&self.normals)
            .map(|(f, n)| f.dot(n))
            .collect();
        let tangential_ratio = per_contact
            .iter()
            .zip(&self.normals)
            .zip(&normal_n)
            .map(|((f, n), &fn_)| {
                if fn_ <= UNLOADED_FRACTION * self.weight {
                    0.0
                } else {
                    (f - n * fn_).norm() / fn_
                }
            })
            .collect();
        Forces {
            per_contact,
            normal_n,
            tangential_ratio,
            support_margin_m: self.support().map(|(_, poly, com)| poly.margin(com)),
        }
    }

    /// When every normal is parallel to gravity: whether the contacts lie in one plane
    /// across gravity, the support polygon and the COM, projected along gravity.
    fn support(&self) -> Option<(bool, SupportPolygon, [f64; 2])> {
        if !self.normals.iter().all(|n| n.dot(&self.up) >= 1.0 - 1e-9) {
            return None;
        }
        // (u, v, up) right-handed; (x, y) when gravity is along −z.
        let a = if self.up.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let u = (a - self.up * self.up.dot(&a)).normalize();
        let v = self.up.cross(&u);
        let proj = |p: &Vector3<f64>| [p.dot(&u), p.dot(&v)];
        let heights: Vec<f64> = self
            .p
            .contacts
            .iter()
            .map(|c| c.point.dot(&self.up))
            .collect();
        let lo = heights.iter().copied().fold(f64::INFINITY, f64::min);
        let hi = heights.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let pts: Vec<[f64; 2]> = self.p.contacts.iter().map(|c| proj(&c.point)).collect();
        Some((
            hi - lo <= 1e-9,
            SupportPolygon::from_contacts(&pts),
            proj(&self.p.com),
        ))
    }

    /// Which check fails, once the full program is infeasible.
    fn diagnose(&self) -> NoEquilibrium {
        let support = self.support();
        let margin = support.as_ref().map(|(_, poly, com)| poly.margin(*com));
        let outside = |m: f64| {
            let (_, poly, com) = support.clone().expect("support exists");
            NoEquilibrium::ComOutsideSupport {
                com_xy: com,
                margin_m: m,
                vertices: poly.vertices,
            }
        };
        let min_normal = self.p.min_normal_n;
        let min_normal_error = NoEquilibrium::MinNormalForce {
            min_normal_n: min_normal,
            contacts: self.n,
            margin_m: margin,
        };
        // Coplanar contacts with normals along gravity: friction cannot help (tangential
        // forces sum to zero, so their moments about the COM do too), and the polygon decides.
        if let (Some((true, _, _)), Some(m)) = (&support, margin) {
            return if m > 0.0 && min_normal > 0.0 {
                min_normal_error
            } else {
                outside(m)
            };
        }
        let n = 3 * self.n;
        let zeros = vec![0.0; n];
        // The tangential forces weighted by 1 / μ²: the balance that leans least on each
        // contact's own friction (a frictionless contact only where nothing else will do).
        let inner = self.p.pyramid.inner_fraction();
        let mut tangential = Quadratic::zero(n);
        for (i, n_i) in self.normals.iter().enumerate() {
            let usable = self.p.contacts[i].friction * inner;
            let w = 1.0 / (usable + FRICTIONLESS_SCALE).powi(2);
            for r in 0..3 {
                for c in 0..3 {
                    let id = if r == c { 1.0 } else { 0.0 };
                    tangential.add(3 * i + r, 3 * i + c, 2.0 * w * (id - n_i[r] * n_i[c]));
                }
            }
        }
        tangential.tie_break(TIE_BREAK);
        // 1. Unlimited friction, same minimum normal force.
        let relaxed = self.constraints(false, min_normal);
        if let Outcome::Solved(x) = solve(&tangential, &zeros, &relaxed) {
            let f = self.forces(&x);
            let parts: Vec<(f64, f64, f64)> = (0..self.n)
                .map(|i| {
                    let usable = self.p.contacts[i].friction * inner;
                    let normal = f.normal_n[i];
                    let t = (f.per_contact[i] - self.normals[i] * normal).norm();
                    (t, normal, t - usable * normal.max(0.0))
                })
                .collect();
            let worst = (0..self.n)
                .max_by(|&a, &b| parts[a].2.total_cmp(&parts[b].2).then(b.cmp(&a)))
                .unwrap_or(0);
            let c = &self.p.contacts[worst];
            return NoEquilibrium::FrictionInsufficient {
                contact: worst,
                leg: c.leg,
                tangential_n: parts[worst].0,
                normal_n: parts[worst].1,
                friction: c.friction,
                usable: c.friction * inner,
                sides: self.p.pyramid.sides(),
            };
        }
        // 2. Unlimited friction and no minimum normal force.
        if min_normal > 0.0 {
            if let Outcome::Solved(_) = solve(&tangential, &zeros, &self.constraints(false, 0.0)) {
                return min_normal_error;
            }
        }
        if let Some(m) = margin {
            return outside(m);
        }
        // 3. The pushing forces nearest to a balance: least squares of the 6 equations.
        let mut prog = self.constraints(false, 0.0);
        let balance = std::mem::take(&mut prog.eq);
        let mut quad = Quadratic::zero(n);
        let mut q = vec![0.0; n];
        for (row, rhs) in &balance {
            for &(r, ar) in row {
                q[r] -= 2.0 * rhs * ar;
                for &(c, ac) in row {
                    quad.add(r, c, 2.0 * ar * ac);
                }
            }
        }
        quad.tie_break(1e-8);
        let Outcome::Solved(x) = solve(&quad, &q, &prog) else {
            return NoEquilibrium::NoPushingForces {
                weight_n: self.weight,
                residual_force_n: f64::NAN,
                residual_moment_nm: f64::NAN,
            };
        };
        let residual: Vec<f64> = balance
            .iter()
            .map(|(row, rhs)| row.iter().map(|&(c, a)| a * x[c]).sum::<f64>() - rhs)
            .collect();
        let norm = |r: &[f64]| r.iter().map(|v| v * v).sum::<f64>().sqrt();
        NoEquilibrium::NoPushingForces {
            weight_n: self.weight,
            residual_force_n: norm(&residual[..3]) * self.weight,
            residual_moment_nm: norm(&residual[3..6]) * self.weight * self.ell,
        }
    }
}

/// Linear constraints as sparse rows: `eq` rows `a · x = b`, `ineq` rows `a · x ≤ b`.
#[derive(Default)]
struct Program {
    eq: Vec<(Vec<(usize, f64)>, f64)>,
    ineq: Vec<(Vec<(usize, f64)>, f64)>,
}

/// A dense symmetric matrix for the objective `½ xᵀ P x`.
struct Quadratic {
    n: usize,
    p: Vec<f64>,
}

impl Quadratic {
    fn zero(n: usize) -> Self {
        Self {
            n,
            p: vec![0.0; n * n],
        }
    }

    fn add(&mut self, r: usize, c: usize, v: f64) {
        self.p[r * self.n + c] += v;
    }

    fn add_diagonal(&mut self, v: f64) {
        for i in 0..self.n {
            self.add(i, i, v);
        }
    }

    /// Adds `fraction` × the mean diagonal (or `fraction` if the diagonal is 0) to the
    /// diagonal: the `Σ |x|²` tie-break.
    fn tie_break(&mut self, fraction: f64) {
        let mean = (0..self.n).map(|i| self.p[i * self.n + i]).sum::<f64>() / self.n as f64;
        self.add_diagonal(fraction * if mean > 0.0 { mean } else { 1.0 });
    }

    /// The upper triangle in compressed-column form, as clarabel takes it.
    fn upper_csc(&self) -> CscMatrix<f64> {
        let mut colptr = vec![0];
        let (mut rowval, mut nzval) = (Vec::new(), Vec::new());
        for c in 0..self.n {
            for r in 0..=c {
                let v = self.p[r * self.n + c];
                if v != 0.0 {
                    rowval.push(r);
                    nzval.push(v);
                }
            }
            colptr.push(rowval.len());
        }
        CscMatrix::new(self.n, self.n, colptr, rowval, nzval)
    }
}

enum Outcome {
    /// A point that passes the a-posteriori check.
    Solved(Vec<f64>),
    /// Infeasible (or an answer that fails the check).
    Infeasible,
    /// The solver could not decide.
    Failed(NoEquilibrium),
}

/// Minimises `½ xᵀ P x + qᵀ x` subject to `prog` with clarabel, and checks the answer.
fn solve(quad: &Quadratic, q: &[f64], prog: &Program) -> Outcome {
    let n = quad.n;
    let (m_eq, m_in) = (prog.eq.len(), prog.ineq.len());
    let (mut ri, mut ci, mut vals) = (Vec::new(), Vec::new(), Vec::new());
    let mut b = Vec::with_capacity(m_eq + m_in);
    for (r, (row, rhs)) in prog.eq.iter().chain(&prog.ineq).enumerate() {
        for &(c, v) in row {
            if v != 0.0 {
                ri.push(r);
                ci.push(c);
                vals.push(v);
            }
        }
        b.push(*rhs);
    }
    let a = CscMatrix::new_from_triplets(m_eq + m_in, n, ri, ci, vals);
    let cones = [
        SupportedConeT::ZeroConeT(m_eq),
        SupportedConeT::NonnegativeConeT(m_in),
    ];
    let settings = DefaultSettingsBuilder::default()
        .verbose(false)
        .presolve_enable(false)
        .build()
        .expect("fixed clarabel settings are valid");
    let mut solver = match DefaultSolver::new(&quad.upper_csc(), q, &a, &b, &cones, settings) {
        Ok(s) => s,
        Err(e) => {
            return Outcome::Failed(NoEquilibrium::Solver {
                status: e.to_string(),
                iterations: 0,
            })
        }
    };
    solver.solve();
    let sol = &solver.solution;
    match sol.status {
        SolverStatus::PrimalInfeasible | SolverStatus::AlmostPrimalInfeasible => {
            return Outcome::Infeasible
        }
        SolverStatus::Solved | SolverStatus::AlmostSolved => {}
        SolverStatus::MaxIterations
        | SolverStatus::MaxTime
        | SolverStatus::NumericalError
        | SolverStatus::InsufficientProgress
            if satisfies(prog, &sol.x) => {}
        status => {
            return Outcome::Failed(NoEquilibrium::Solver {
                status: format!("{status:?}"),
                iterations: sol.iterations,
            })
        }
    }
    if satisfies(prog, &sol.x) {
        Outcome::Solved(sol.x.clone())
    } else {
        Outcome::Infeasible
    }
}

/// Whether `x` meets every row of `prog` within [`CHECK_TOLERANCE`].
fn satisfies(prog: &Program, x: &[f64]) -> bool {
    let dot = |row: &[(usize, f64)]| row.iter().map(|&(c, a)| a * x[c]).sum::<f64>();
    x.iter().all(|v| v.is_finite())
        && prog
            .eq
            .iter()
            .all(|(row, b)| (dot(row) - b).abs() <= CHECK_TOLERANCE)
        && prog
            .ineq
            .iter()
            .all(|(row, b)| dot(row) - b <= CHECK_TOLERANCE)
}
