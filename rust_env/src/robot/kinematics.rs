//! Leg kinematics of the Cricket, a leg-tracked quadruped.
//!
//! Each leg (fl, fr, rl, rr) has four revolute joints θ1..θ4 described by standard
//! Denavit-Hartenberg parameters (Table I of the paper), per link
//! `T_i = Rot_z(θ_i) · Trans_z(b_i) · Trans_x(a_i) · Rot_x(α_i)`.
//! The track tip (origin of D-H frame 4) in the shoulder frame 0 has the closed form of
//! eq. 1, with `B = b2 + b3 + b4` and `L = a2 c2 + a3 c23 + a4 c234`:
//!
//! ```text
//! x = B s1 + c1 L,   y = -B c1 + s1 L,   z = a2 s2 + a3 s23 + a4 s234
//! ```
//!
//! Body frame: X forward, Y left, Z up; metres and radians. The shoulder frames
//! ([`LegKinematics::base`]) are placed so that every leg is the mirror image of fl
//! with right-handed frames (see [`LegKinematics::posture_sign`]). The URDF written by
//! `tools/gen_urdf.py` (`configs/robot/cricket.urdf`) uses the same numbers; its link `i`
//! frame is D-H frame `F_{i-1}` rotated by θ_i about z ([`LegKinematics::link_frames`]).

use std::f64::consts::PI;

use nalgebra::{Isometry3, Point3, Translation3, UnitQuaternion, Vector3};

use crate::error::{Error, Result};

/// Leg names in the crate's leg order: front-left, front-right, rear-left, rear-right.
pub const LEG_NAMES: [&str; 4] = ["fl", "fr", "rl", "rr"];

/// Standard Denavit-Hartenberg parameters of one link (θ is the joint variable).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DhParam {
    /// Offset along the previous z axis (often called `d`), metres.
    pub b: f64,
    /// Length along the new x axis, metres.
    pub a: f64,
    /// Twist about the new x axis, radians.
    pub alpha: f64,
}

/// Table I of the paper: D-H parameters of links 1..4 of the front-left leg.
pub const CRICKET_DH: [DhParam; 4] = [
    DhParam {
        b: 0.0,
        a: 0.0,
        alpha: std::f64::consts::FRAC_PI_2,
    },
    DhParam {
        b: 0.102,
        a: 0.133,
        alpha: 0.0,
    },
    DhParam {
        b: 0.0185,
        a: 0.185,
        alpha: 0.0,
    },
    DhParam {
        b: 0.0285,
        a: 0.2196,
        alpha: 0.0,
    },
];

/// Default lower joint limits θ1..θ4, radians (same for every leg). ASSUMPTION (the paper
/// gives none): ±1.5708 for θ1 (a hair beyond ±π/2); ±4.4 for θ2, beyond a half turn
/// either way, because link 2 turns in the leg plane outboard of the body (0.249 m from the
/// centre line, the body is 0.1425 m wide) and HEBI's X-series actuators turn without a stop,
/// so a leg may swing its shoulder past straight back (a rear leg reaching over a riser);
/// ±2.8 for the knee and ankle, which fold against their own links. Same in
/// `configs/robot/cricket.urdf`.
#[allow(clippy::approx_constant)]
pub const CRICKET_LOWER: [f64; 4] = [-1.5708, -4.4, -2.8, -2.8];

/// Default upper joint limits θ1..θ4, radians (same for every leg); see [`CRICKET_LOWER`].
#[allow(clippy::approx_constant)]
pub const CRICKET_UPPER: [f64; 4] = [1.5708, 4.4, 2.8, 2.8];

/// Shoulder (frame 0) positions in the body frame, metres, in [`LEG_NAMES`] order
/// (mount positions of HEBI's Cricket kit).
pub const SHOULDER_POSITIONS: [[f64; 3]; 4] = [
    [0.135, 0.100, 0.030],
    [0.135, -0.100, 0.030],
    [-0.135, 0.100, 0.030],
    [-0.135, -0.100, 0.030],
];

/// Slack allowed when comparing a computed IK angle with a joint limit, radians.
const LIMIT_SLACK: f64 = 1e-9;

/// The homogeneous D-H transform of one link:
/// `Rot_z(θ) · Trans_z(b) · Trans_x(a) · Rot_x(α)`.
pub fn dh_transform(p: &DhParam, theta: f64) -> Isometry3<f64> {
    let (s, c) = theta.sin_cos();
    let translation = Translation3::new(p.a * c, p.a * s, p.b);
    let rotation = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), theta)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), p.alpha);
    Isometry3::from_parts(translation, rotation)
}

/// Eq. 1 of the paper: the track tip in the shoulder frame 0, written out in closed form.
///
/// Valid for the Cricket's structure (link 1: `b = a = 0`, `α = π/2`; links 2..4: `α = 0`);
/// only `b2..b4` and `a2..a4` are read.
pub fn eq1_tip(dh: &[DhParam; 4], q: &[f64; 4]) -> Vector3<f64> {
    let (s1, c1) = q[0].sin_cos();
    let (s2, c2) = q[1].sin_cos();
    let (s23, c23) = (q[1] + q[2]).sin_cos();
    let (s234, c234) = (q[1] + q[2] + q[3]).sin_cos();
    let (a2, a3, a4) = (dh[1].a, dh[2].a, dh[3].a);
    let big_b = dh[1].b + dh[2].b + dh[3].b;
    let big_l = a2 * c2 + a3 * c23 + a4 * c234;
    Vector3::new(
        big_b * s1 + c1 * big_l,
        -big_b * c1 + s1 * big_l,
        a2 * s2 + a3 * s23 + a4 * s234,
    )
}

/// Wraps an angle to (−π, π].
pub(crate) fn wrap_angle(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    if w <= -PI {
        w + 2.0 * PI
    } else {
        w
    }
}

/// Kinematic model of one leg: D-H chain, shoulder mount, joint limits and mirror signs.
#[derive(Debug, Clone, PartialEq)]
pub struct LegKinematics {
    /// Leg name (fl, fr, rl, rr); used in error messages.
    pub name: String,
    /// D-H parameters of links 1..4.
    pub dh: [DhParam; 4],
    /// Shoulder frame 0 expressed in the body frame.
    pub base: Isometry3<f64>,
    /// Lower joint limits θ1..θ4, radians.
    pub lower: [f64; 4],
    /// Upper joint limits θ1..θ4, radians.
    pub upper: [f64; 4],
    /// Per-joint factor mapping an fl posture to this leg's mirror-image posture:
    /// `[1, 1, 1, 1]` on fl and rr, `[1, -1, -1, -1]` on fr and rl.
    pub posture_sign: [f64; 4],
}

impl LegKinematics {
    /// The Cricket's default model of leg `leg` (index into [`LEG_NAMES`]): Table I D-H
    /// parameters, HEBI kit mount positions, mirrored shoulder rotations
    /// (fl `Rot_x(π)`, fr identity, rl `Rot_z(π)`, rr `Rot_y(π)`) and default limits.
    ///
    /// # Panics
    /// If `leg >= 4`.
    pub fn cricket(leg: usize) -> LegKinematics {
        assert!(leg < 4, "leg index {leg} out of range 0..4");
        let rotation = match leg {
            0 => UnitQuaternion::from_axis_angle(&Vector3::x_axis(), PI),
            1 => UnitQuaternion::identity(),
            2 => UnitQuaternion::from_axis_angle(&Vector3::z_axis(), PI),
            _ => UnitQuaternion::from_axis_angle(&Vector3::y_axis(), PI),
        };
        let [px, py, pz] = SHOULDER_POSITIONS[leg];
        let sign = if leg == 0 || leg == 3 { 1.0 } else { -1.0 };
        LegKinematics {
            name: LEG_NAMES[leg].to_string(),
            dh: CRICKET_DH,
            base: Isometry3::from_parts(Translation3::new(px, py, pz), rotation),
            lower: CRICKET_LOWER,
            upper: CRICKET_UPPER,
            posture_sign: [1.0, sign, sign, sign],
        }
    }

    /// D-H frames F0..F4 in the body frame: `F0 = base`, `F_i = F_{i-1} · T_i(θ_i)`.
    pub fn frames(&self, q: &[f64; 4]) -> [Isometry3<f64>; 5] {
        let mut f = [self.base; 5];
        for i in 0..4 {
            f[i + 1] = f[i] * dh_transform(&self.dh[i], q[i]);
        }
        f
    }

    /// Body-frame poses of URDF links 1..4: link `i` is `F_{i-1} · Rot_z(θ_i)`
    /// (origin on joint `i`'s axis, z along the axis).
    pub fn link_frames(&self, q: &[f64; 4]) -> [Isometry3<f64>; 4] {
        self.frames_and_links(q).1
    }

    /// [`LegKinematics::frames`] and [`LegKinematics::link_frames`] in one pass down the
    /// chain: link `i` is `F_{i-1} · Rot_z(θ_i)` and `F_i` is link `i` times the joint's
    /// fixed part `Trans(a_i, 0, b_i) · Rot_x(α_i)` (the D-H transform split at its
    /// rotation about z), so each joint costs one rotation built from its angle.
    pub fn frames_and_links(&self, q: &[f64; 4]) -> ([Isometry3<f64>; 5], [Isometry3<f64>; 4]) {
        let mut f = [self.base; 5];
        let mut links = [self.base; 4];
        for i in 0..4 {
            let p = &self.dh[i];
            links[i] = f[i] * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), q[i]);
            let fixed = Isometry3::from_parts(
                Translation3::new(p.a, 0.0, p.b),
                UnitQuaternion::from_axis_angle(&Vector3::x_axis(), p.alpha),
            );
            f[i + 1] = links[i] * fixed;
        }
        (f, links)
    }

    /// Track tip (origin of F4) in the body frame.
    pub fn tip_body(&self, q: &[f64; 4]) -> Vector3<f64> {
        self.frames(q)[4].translation.vector
    }

    /// Track tip (origin of F4) in the shoulder frame 0.
    pub fn tip_shoulder(&self, q: &[f64; 4]) -> Vector3<f64> {
        let mut t = Isometry3::identity();
        for (p, &theta) in self.dh.iter().zip(q) {
            t *= dh_transform(p, theta);
        }
        t.translation.vector
    }

    /// The mirror image on this leg of the front-left posture `q_fl`
    /// (`q_fl[i] * posture_sign[i]`).
    pub fn mirrored(&self, q_fl: &[f64; 4]) -> [f64; 4] {
        std::array::from_fn(|i| q_fl[i] * self.posture_sign[i])
    }

    /// Analytic inverse kinematics: joint angles putting the track tip at `target_body`
    /// (body frame) with track pitch `θ2 + θ3 + θ4 = tip_pitch` in the leg plane.
    ///
    /// θ1 comes from the target's x, y in frame 0 (`r² = B² + L²`, both signs of `L`), then
    /// θ2, θ3 solve a planar 2R problem at the wrist point `(L − a4 cos φ, z − a4 sin φ)`
    /// (both elbow branches) and `θ4 = φ − θ2 − θ3`. Angles are wrapped to (−π, π] or taken
    /// within π of the seed's, only solutions inside `[lower, upper]` are kept, and the one
    /// nearest `seed` (least sum of squared joint differences) is returned.
    ///
    /// # Errors
    /// [`Error::InvalidInput`] for a non-finite target, pitch or seed, or a D-H table
    /// without the Cricket's structure (`α1 = π/2`, `α2 = α3 = α4 = 0`);
    /// [`Error::Unreachable`] if the target is out of reach or every solution violates a
    /// joint limit (the message says which).
    pub fn ik(
        &self,
        target_body: &Vector3<f64>,
        tip_pitch: f64,
        seed: &[f64; 4],
    ) -> Result<[f64; 4]> {
        self.solve(target_body, tip_pitch, seed)
            .map_err(|m| m.into_error(self))
    }

    /// [`LegKinematics::ik`] with the reason for a miss kept as numbers, formatted only if
    /// asked ([`IkMiss::into_error`]): the gait's planner tries many poses that miss, and
    /// formatting every message cost several per cent of a control step.
    pub fn solve(
        &self,
        target_body: &Vector3<f64>,
        tip_pitch: f64,
        seed: &[f64; 4],
    ) -> std::result::Result<[f64; 4], IkMiss> {
        self.solve_branch(target_body, tip_pitch, seed, None)
    }

    /// [`LegKinematics::solve`] keeping only the solutions whose knee angle θ3 has the sign
    /// of `knee` (when given): the knee branch, which the nearest-to-seed choice alone does
    /// not fix (the nearest solution to a seed on one branch may lie on the other).
    pub fn solve_branch(
        &self,
        target_body: &Vector3<f64>,
        tip_pitch: f64,
        seed: &[f64; 4],
        knee: Option<f64>,
    ) -> std::result::Result<[f64; 4], IkMiss> {
        if !target_body.iter().all(|v| v.is_finite()) {
            return Err(IkMiss::Invalid(Error::invalid(
                "target_body",
                format!("must be finite, got {:?}", target_body.as_slice()),
            )));
        }
        if !tip_pitch.is_finite() {
            return Err(IkMiss::Invalid(Error::invalid(
                "tip_pitch",
                format!("must be finite, got {tip_pitch}"),
            )));
        }
        if !seed.iter().all(|v| v.is_finite()) {
            return Err(IkMiss::Invalid(Error::invalid(
                "seed",
                format!("must be finite, got {seed:?}"),
            )));
        }
        let [d1, d2, d3, d4] = self.dh;
        let twist_ok = (d1.alpha - std::f64::consts::FRAC_PI_2).abs() < 1e-12
            && d2.alpha.abs() < 1e-12
            && d3.alpha.abs() < 1e-12
            && d4.alpha.abs() < 1e-12;
        if !twist_ok || d2.a <= 0.0 || d3.a <= 0.0 {
            return Err(IkMiss::Invalid(Error::invalid(
                "dh",
                "analytic IK needs alpha1 = pi/2, alpha2 = alpha3 = alpha4 = 0 and a2, a3 > 0",
            )));
        }

        let p = self
            .base
            .inverse_transform_point(&Point3::from(*target_body))
            .coords;
        let (a2, a3, a4) = (d2.a, d3.a, d4.a);
        let big_b = d2.b + d3.b + d4.b;
        let r2 = p.x * p.x + p.y * p.y;
        let l_abs2 = r2 - big_b * big_b;
        let reach = (big_b * big_b + (d1.a + a2 + a3 + a4).powi(2)).sqrt();
        let dist = (p - Vector3::new(0.0, 0.0, d1.b)).norm();
        if l_abs2 < -1e-10 {
            return Err(IkMiss::InsideOffset {
                r: r2.sqrt(),
                big_b,
            });
        }
        let l_abs = l_abs2.max(0.0).sqrt();
        let psi = p.y.atan2(p.x);
        let (sp, cp) = tip_pitch.sin_cos();

        let mut candidates: Vec<[f64; 4]> = Vec::with_capacity(8);
        let mut wrist_dists = [0.0; 2];
        for (k, l_sign) in [1.0, -1.0].into_iter().enumerate() {
            let big_l = l_sign * l_abs;
            let theta1 = psi - (-big_b).atan2(big_l);
            let u = big_l - d1.a - a4 * cp;
            let v = p.z - d1.b - a4 * sp;
            let w2 = u * u + v * v;
            wrist_dists[k] = w2.sqrt();
            let c3 = (w2 - a2 * a2 - a3 * a3) / (2.0 * a2 * a3);
            if !(-1.0 - 1e-9..=1.0 + 1e-9).contains(&c3) {
                continue;
            }
            let c3 = c3.clamp(-1.0, 1.0);
            let s3_abs = (1.0 - c3 * c3).max(0.0).sqrt();
            for elbow in [1.0, -1.0] {
                let s3 = elbow * s3_abs;
                let theta3 = s3.atan2(c3);
                let theta2 = v.atan2(u) - (a3 * s3).atan2(a2 + a3 * c3);
                let theta4 = tip_pitch - theta2 - theta3;
                // Each angle wrapped to (−π, π], and also taken within π of the seed's (a
                // joint whose range exceeds a half turn either way reaches the same pose in
                // two turns; the limits and the distance to the seed choose).
                let raw = [theta1, theta2, theta3, theta4];
                candidates.push(raw.map(wrap_angle));
                candidates.push(std::array::from_fn(|i| {
                    seed[i] + wrap_angle(raw[i] - seed[i])
                }));
            }
        }
        if candidates.is_empty() {
            return Err(IkMiss::OutOfReach {
                dist,
                reach,
                tip_pitch,
                wrist_dists,
                annulus: [(a2 - a3).abs(), a2 + a3],
            });
        }

        let within = |q: &[f64; 4]| {
            (0..4)
                .all(|i| q[i] >= self.lower[i] - LIMIT_SLACK && q[i] <= self.upper[i] + LIMIT_SLACK)
        };
        let cost = |q: &[f64; 4]| -> f64 { (0..4).map(|i| (q[i] - seed[i]).powi(2)).sum() };
        let on_branch = |q: &[f64; 4]| knee.is_none_or(|k| q[2] * k > 0.0);
        let best = candidates
            .iter()
            .filter(|q| within(q) && on_branch(q))
            .min_by(|a, b| cost(a).total_cmp(&cost(b)));
        match best {
            Some(q) => Ok(std::array::from_fn(|i| {
                q[i].clamp(self.lower[i], self.upper[i])
            })),
            None => Err(IkMiss::Limits {
                dist,
                reach,
                solutions: candidates.len(),
                nearest: candidates
                    .iter()
                    .min_by(|a, b| cost(a).total_cmp(&cost(b)))
                    .copied()
                    .unwrap_or_default(),
            }),
        }
    }
}

/// Why [`LegKinematics::solve`] found no solution, as numbers.
#[derive(Debug)]
pub enum IkMiss {
    /// A non-finite input or an unsupported chain (already an error).
    Invalid(Error),
    /// The target is closer to the joint-1 axis than the lateral offset B.
    InsideOffset { r: f64, big_b: f64 },
    /// No wrist point lies within the 2R annulus.
    OutOfReach {
        dist: f64,
        reach: f64,
        tip_pitch: f64,
        wrist_dists: [f64; 2],
        annulus: [f64; 2],
    },
    /// Every solution breaks a joint limit.
    Limits {
        dist: f64,
        reach: f64,
        solutions: usize,
        nearest: [f64; 4],
    },
}

impl IkMiss {
    /// The error [`LegKinematics::ik`] reports for this miss.
    pub fn into_error(self, k: &LegKinematics) -> Error {
        let message = match self {
            IkMiss::Invalid(e) => return e,
            IkMiss::InsideOffset { r, big_b } => format!(
                "target out of reach: it is {r:.4} m from the joint-1 axis, closer than the \
                 lateral offset B = {big_b:.4} m"
            ),
            IkMiss::OutOfReach {
                dist,
                reach,
                tip_pitch,
                wrist_dists,
                annulus,
            } => format!(
                "target out of reach: it is {dist:.4} m from the shoulder (reach {reach:.4} m); \
                 with tip pitch {tip_pitch:.4} rad the wrist point is {:.4} m / {:.4} m from \
                 joint 2 (L > 0 / L < 0), outside the 2R annulus [{:.4}, {:.4}] m",
                wrist_dists[0], wrist_dists[1], annulus[0], annulus[1]
            ),
            IkMiss::Limits {
                dist,
                reach,
                solutions,
                nearest,
            } => {
                let violations: Vec<String> = (0..4)
                    .filter(|&i| nearest[i] < k.lower[i] || nearest[i] > k.upper[i])
                    .map(|i| {
                        format!(
                            "theta{} = {:.4} outside [{:.4}, {:.4}]",
                            i + 1,
                            nearest[i],
                            k.lower[i],
                            k.upper[i]
                        )
                    })
                    .collect();
                format!(
                    "target within reach ({dist:.4} m from the shoulder, reach {reach:.4} m) \
                     but the joint limits exclude all {solutions} solutions; nearest to the seed \
                     has {}",
                    violations.join(", ")
                )
            }
        };
        Error::Unreachable {
            leg: k.name.clone(),
            message,
        }
    }
}

impl LegKinematics {
    /// Body-frame Jacobian `d p / d θ` (3×4) of a point `point_body` fixed to the track
    /// (link 4, which carries D-H frame 4), at joint angles `q`: column `i` is
    /// `z_i × (p − o_i)`, with `z_i` and `o_i` the z axis and origin of frame `F_i`, the axis
    /// of joint `i + 1`. A force `f` (body frame) on the track at that point loads the joints
    /// with the generalised force `Jᵀ f`.
    pub fn point_jacobian(
        &self,
        q: &[f64; 4],
        point_body: &Vector3<f64>,
    ) -> nalgebra::Matrix3x4<f64> {
        let mut j = nalgebra::Matrix3x4::zeros();
        for (i, frame) in self.frames(q).iter().take(4).enumerate() {
            let axis = frame.rotation * Vector3::z();
            j.set_column(i, &axis.cross(&(point_body - frame.translation.vector)));
        }
        j
    }

    /// [`LegKinematics::point_jacobian`] of the track tip (origin of F4).
    pub fn tip_jacobian(&self, q: &[f64; 4]) -> nalgebra::Matrix3x4<f64> {
        self.point_jacobian(q, &self.tip_body(q))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;
    use nalgebra::Matrix3;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;
    use std::f64::consts::FRAC_PI_2;

    fn random_q(rng: &mut ChaCha8Rng, leg: &LegKinematics) -> [f64; 4] {
        std::array::from_fn(|i| rng.random_range(leg.lower[i]..leg.upper[i]))
    }

    /// Test 1: eq. 1 equals the chained D-H product.
    #[test]
    fn eq1_matches_chained_product() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..1000 {
            let q: [f64; 4] = std::array::from_fn(|_| rng.random_range(-PI..PI));
            let chained = dh_transform(&CRICKET_DH[0], q[0])
                * dh_transform(&CRICKET_DH[1], q[1])
                * dh_transform(&CRICKET_DH[2], q[2])
                * dh_transform(&CRICKET_DH[3], q[3]);
            let closed = eq1_tip(&CRICKET_DH, &q);
            assert_abs_diff_eq!(closed, chained.translation.vector, epsilon = 1e-9);
            let leg = LegKinematics::cricket(0);
            assert_abs_diff_eq!(closed, leg.tip_shoulder(&q), epsilon = 1e-9);
        }
    }

    /// Test 2: FK → IK → FK round trip on every leg, answers inside the limits.
    #[test]
    fn ik_round_trip() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for k in 0..2000 {
            let leg = LegKinematics::cricket(k % 4);
            let q = random_q(&mut rng, &leg);
            let tip = leg.tip_body(&q);
            let pitch = q[1] + q[2] + q[3];
            let sol = leg
                .ik(&tip, pitch, &q)
                .unwrap_or_else(|e| panic!("q = {q:?}: {e}"));
            let err = (leg.tip_body(&sol) - tip).norm();
            assert!(err < 1e-4, "q = {q:?}, sol = {sol:?}, error {err} m");
            assert!(
                wrap_angle(sol[1] + sol[2] + sol[3] - pitch).abs() < 1e-6,
                "pitch not kept: q = {q:?}, sol = {sol:?}"
            );
            for i in 0..4 {
                assert!(sol[i] >= leg.lower[i] && sol[i] <= leg.upper[i], "{sol:?}");
            }
            // The seed is itself a solution, so the nearest one is the seed.
            for i in 0..4 {
                assert!((sol[i] - q[i]).abs() < 1e-5, "q = {q:?}, sol = {sol:?}");
            }
        }
    }

    /// Test 3: each leg with the mirrored posture is the mirror image of fl; tips are
    /// outboard of their mounts at q = 0.
    #[test]
    fn legs_are_mirror_images() {
        let fl = LegKinematics::cricket(0);
        let mirrors = [
            Matrix3::from_diagonal(&Vector3::new(1.0, 1.0, 1.0)),
            Matrix3::from_diagonal(&Vector3::new(1.0, -1.0, 1.0)),
            Matrix3::from_diagonal(&Vector3::new(-1.0, 1.0, 1.0)),
            Matrix3::from_diagonal(&Vector3::new(-1.0, -1.0, 1.0)),
        ];
        let expected_signs = [
            [1.0, 1.0, 1.0, 1.0],
            [1.0, -1.0, -1.0, -1.0],
            [1.0, -1.0, -1.0, -1.0],
            [1.0, 1.0, 1.0, 1.0],
        ];
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        for (k, m) in mirrors.iter().enumerate() {
            let leg = LegKinematics::cricket(k);
            assert_eq!(leg.name, LEG_NAMES[k]);
            assert_eq!(leg.posture_sign, expected_signs[k]);
            for _ in 0..200 {
                let q = random_q(&mut rng, &fl);
                let f_fl = fl.frames(&q);
                let f_leg = leg.frames(&leg.mirrored(&q));
                for i in 0..5 {
                    assert_abs_diff_eq!(
                        f_leg[i].translation.vector,
                        m * f_fl[i].translation.vector,
                        epsilon = 1e-12
                    );
                }
            }
            let tip0 = leg.tip_body(&[0.0; 4]);
            let mount_y = SHOULDER_POSITIONS[k][1];
            assert!(tip0.y.abs() > 0.1 && tip0.y.signum() == mount_y.signum());
            assert!(
                tip0.y.abs() > mount_y.abs() + 0.14,
                "{} tip {tip0:?}",
                leg.name
            );
        }
    }

    /// Test 4: far and non-finite targets are refused with the right error.
    #[test]
    fn unreachable_and_invalid_targets() {
        for (k, name) in LEG_NAMES.iter().enumerate() {
            let leg = LegKinematics::cricket(k);
            let far = leg.base.translation.vector + Vector3::new(2.0, 0.0, 0.0);
            match leg.ik(&far, 0.0, &[0.0; 4]) {
                Err(Error::Unreachable {
                    leg: leg_name,
                    message,
                }) => {
                    assert_eq!(&leg_name, name);
                    assert!(message.contains("out of reach"), "{message}");
                    assert!(message.contains("2.0000 m"), "{message}");
                }
                other => panic!("expected Unreachable, got {other:?}"),
            }
            let nan = Vector3::new(f64::NAN, 0.0, 0.0);
            assert!(matches!(
                leg.ik(&nan, 0.0, &[0.0; 4]),
                Err(Error::InvalidInput { .. })
            ));
            let tip = leg.tip_body(&[0.0; 4]);
            assert!(matches!(
                leg.ik(&tip, f64::INFINITY, &[0.0; 4]),
                Err(Error::InvalidInput { .. })
            ));
        }
    }

    /// Test 5: a target reachable only with θ1 beyond its limit is refused.
    #[test]
    fn joint_limits_exclude_target() {
        let leg = LegKinematics::cricket(0);
        let mut free = leg.clone();
        free.lower = [-PI - 0.1; 4];
        free.upper = [PI + 0.1; 4];
        // Folded postures (small |L|), so that both signs of L reach the target: one
        // needs θ1 above the upper limit on both branches, one below the lower limit.
        for q in [[2.2, 1.2, 0.6, -0.3], [-2.2, 1.2, 0.6, -0.3]] {
            let tip = leg.tip_body(&q);
            let pitch = q[1] + q[2] + q[3];
            // Without limits the target is reachable on both L branches, and every
            // solution has θ1 beyond the same limit as q's.
            let plane_l = |s: &[f64; 4]| {
                let d = &free.dh;
                d[1].a * s[1].cos()
                    + d[2].a * (s[1] + s[2]).cos()
                    + d[3].a * (s[1] + s[2] + s[3]).cos()
            };
            let mut signs = (false, false);
            let mut rng = ChaCha8Rng::seed_from_u64(5);
            for _ in 0..200 {
                let seed: [f64; 4] = std::array::from_fn(|_| rng.random_range(-PI..PI));
                let s = free
                    .ik(&tip, pitch, &seed)
                    .expect("reachable without limits");
                assert!((free.tip_body(&s) - tip).norm() < 1e-9, "{s:?}");
                assert!(s[0] * q[0].signum() > FRAC_PI_2 + 0.05, "q = {q:?}, {s:?}");
                if plane_l(&s) > 0.0 {
                    signs.0 = true;
                } else {
                    signs.1 = true;
                }
            }
            assert!(
                signs.0 && signs.1,
                "both L branches should be feasible for {q:?}"
            );
            match leg.ik(&tip, pitch, &[0.0; 4]) {
                Err(Error::Unreachable { message, .. }) => {
                    assert!(message.contains("joint limits"), "{message}");
                    assert!(message.contains("theta1"), "{message}");
                }
                other => panic!("expected Unreachable for {q:?}, got {other:?}"),
            }
        }
    }

    /// Test 6: the body-frame tip matches the URDF frame chain computed by
    /// `tools/gen_urdf.py`'s check (fl, q = (0.3, 0.5, -0.4, 0.2)).
    #[test]
    fn tip_matches_urdf_chain() {
        let tip = LegKinematics::cricket(0).tip_body(&[0.3, 0.5, -0.4, 0.2]);
        let urdf = Vector3::new(0.6668140853032332, 0.0914566139919004, -0.11712901609685183);
        assert_abs_diff_eq!(tip, urdf, epsilon = 1e-9);
    }

    /// Test 7: URDF link i is F_{i-1}·Rot_z(θ_i) (same origin and z axis as F_{i-1}), and
    /// link i composed with the next URDF joint origin Trans(a_i, 0, b_i)·Rot_x(α_i) is F_i.
    #[test]
    fn link_frames_follow_urdf_convention() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for k in 0..4 {
            let leg = LegKinematics::cricket(k);
            for _ in 0..100 {
                let q = random_q(&mut rng, &leg);
                let f = leg.frames(&q);
                let l = leg.link_frames(&q);
                for i in 0..4 {
                    assert_abs_diff_eq!(
                        l[i].translation.vector,
                        f[i].translation.vector,
                        epsilon = 1e-12
                    );
                    let z_link = l[i].rotation * Vector3::z();
                    let z_frame = f[i].rotation * Vector3::z();
                    assert_abs_diff_eq!(z_link, z_frame, epsilon = 1e-12);
                    let p = &leg.dh[i];
                    let joint_next = Isometry3::from_parts(
                        Translation3::new(p.a, 0.0, p.b),
                        UnitQuaternion::from_axis_angle(&Vector3::x_axis(), p.alpha),
                    );
                    let next = l[i] * joint_next;
                    assert_abs_diff_eq!(
                        next.translation.vector,
                        f[i + 1].translation.vector,
                        epsilon = 1e-12
                    );
                    let r = next.rotation.to_rotation_matrix();
                    let r_f = f[i + 1].rotation.to_rotation_matrix();
                    assert_abs_diff_eq!(r.matrix(), r_f.matrix(), epsilon = 1e-12);
                }
                // The one-pass chain gives the same frames as the D-H transforms.
                let (f1, _) = leg.frames_and_links(&q);
                for i in 0..5 {
                    let d = f1[i].inverse() * f[i];
                    assert!(d.translation.vector.norm() < 1e-12, "F{i} of {q:?}");
                    assert!(d.rotation.angle() < 1e-9, "F{i} of {q:?}");
                }
            }
        }
    }
}
