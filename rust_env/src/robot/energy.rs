//! Motor energy meter: the paper's DC-motor energy model (eqs. 3-8).
//!
//! For one DC motor the electrical energy drawn is
//! `E = ∫ U_a I_a dt = ∫ τ θ̇ dt + ∫ I_a² R_a dt` (eq. 3), with the armature voltage
//! `U_a = K_emf θ̇ + I_a R_a` (eq. 4) and the torque `τ = K_t I_a` (eq. 5). Negative
//! mechanical power is not recovered, so the energy actually charged is
//! `E = ∫ f(τ θ̇) dt + ∫ I_a² R_a dt` with `f(x) = x` if `x > 0`, else `0` (eq. 6).
//! The distance-normalized cost of walking is `E_walk = Σ_joints E_i / s` (eq. 7), which on
//! sampled data becomes (eq. 8)
//!
//! ```text
//! E_walk = Σ_i Σ_t [ f(τ_i θ̇_i) + (τ_i / K_t)² R_a ] dt  /  Σ_t V_body dt
//! ```
//!
//! [`EnergyMeter::record`] adds one sample `t` of eq. 8 (left rectangle rule: the sample's
//! τ and θ̇ are held over `dt`) for the 16 leg joints and the 4 track motors, and
//! [`EnergyMeter::energy_per_distance`] evaluates the quotient.

use crate::error::{Error, Result};

/// Number of legs (fl, fr, rl, rr, in that order).
pub const N_LEGS: usize = 4;
/// Number of joints per leg.
pub const JOINTS_PER_LEG: usize = 4;
/// Number of leg joints in total; joint index = `leg * JOINTS_PER_LEG + j`.
pub const N_JOINTS: usize = N_LEGS * JOINTS_PER_LEG;
/// Number of track motors, one per leg; track index = leg index.
pub const N_TRACKS: usize = N_LEGS;
/// Leg names in index order.
pub const LEG_NAMES: [&str; N_LEGS] = ["fl", "fr", "rl", "rr"];

/// Path lengths below this (m) count as "no distance travelled" in the normalized energies.
pub const MIN_DISTANCE_M: f64 = 1e-9;

/// Electrical constants of one DC motor (eqs. 4-5).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MotorElectrical {
    /// Torque constant `K_t` in N·m/A (eq. 5); must be finite and > 0.
    pub k_t: f64,
    /// Armature resistance `R_a` in ohm (eq. 4); must be finite and >= 0.
    pub r_a: f64,
}

/// Energy charged to one actuator so far, split as in eq. 6.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ActuatorEnergy {
    /// Positive mechanical work `∫ f(τ θ̇) dt`, in J.
    pub mech_j: f64,
    /// Joule heat in the armature `∫ I_a² R_a dt`, in J.
    pub heat_j: f64,
}

impl ActuatorEnergy {
    /// Mechanical work plus heat, in J.
    pub fn total_j(&self) -> f64 {
        self.mech_j + self.heat_j
    }
}

/// Energy of one recorded sample, summed over all 20 actuators.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StepEnergy {
    /// Positive mechanical work of the sample, in J.
    pub mech_j: f64,
    /// Joule heat of the sample, in J.
    pub heat_j: f64,
}

impl StepEnergy {
    /// Mechanical work plus heat of the sample, in J.
    pub fn total_j(&self) -> f64 {
        self.mech_j + self.heat_j
    }
}

/// Armature current `I_a = τ / K_t` (eq. 5), in A.
pub fn armature_current(tau: f64, m: &MotorElectrical) -> f64 {
    tau / m.k_t
}

/// Instantaneous power of one actuator: `(f(τ ω), I_a² R_a)` in W (eq. 6).
///
/// The first element is the mechanical power with negative values clipped to zero (no
/// regeneration); a NaN product is passed through rather than hidden as zero. The second
/// is the armature heat with `I_a` from [`armature_current`].
pub fn actuator_power(tau: f64, omega: f64, m: &MotorElectrical) -> (f64, f64) {
    let p = tau * omega;
    let mech = if p > 0.0 || p.is_nan() { p } else { 0.0 };
    let i_a = armature_current(tau, m);
    (mech, i_a * i_a * m.r_a)
}

/// Accumulates eq. 8 over a run for 4 legs × 4 joints plus 4 track motors, together with
/// the body's horizontal path length `s = Σ_t |V_body| dt`.
#[derive(Clone, Debug)]
pub struct EnergyMeter {
    joint_motors: [MotorElectrical; N_JOINTS],
    track_motors: [MotorElectrical; N_TRACKS],
    joints: [ActuatorEnergy; N_JOINTS],
    tracks: [ActuatorEnergy; N_TRACKS],
    distance_m: f64,
    start_xy: [f64; 2],
    xy: [f64; 2],
    elapsed_s: f64,
}

fn check_motor(name: &str, m: &MotorElectrical) -> Result<()> {
    if !(m.k_t.is_finite() && m.k_t > 0.0) {
        return Err(Error::invalid(
            format!("{name}.k_t"),
            format!("torque constant must be finite and > 0, got {}", m.k_t),
        ));
    }
    if !(m.r_a.is_finite() && m.r_a >= 0.0) {
        return Err(Error::invalid(
            format!("{name}.r_a"),
            format!("armature resistance must be finite and >= 0, got {}", m.r_a),
        ));
    }
    Ok(())
}

impl EnergyMeter {
    /// Creates a meter with all energies, the distance and the time at zero.
    ///
    /// `joint_motors` must hold exactly 16 entries (index `leg * 4 + j`, legs fl, fr, rl,
    /// rr) and `track_motors` exactly 4 (index = leg). Every motor needs a finite `k_t > 0`
    /// and a finite `r_a >= 0`, and `start_xy` must be finite; otherwise
    /// [`Error::InvalidInput`] names the offending entry, e.g. `joint_motors[7].k_t`.
    pub fn new(
        joint_motors: Vec<MotorElectrical>,
        track_motors: Vec<MotorElectrical>,
        start_xy: [f64; 2],
    ) -> Result<Self> {
        let joint_motors: [MotorElectrical; N_JOINTS] =
            joint_motors.try_into().map_err(|v: Vec<_>| {
                Error::invalid(
                    "joint_motors",
                    format!(
                        "expected {N_JOINTS} entries ({N_LEGS} legs x {JOINTS_PER_LEG} joints), got {}",
                        v.len()
                    ),
                )
            })?;
        let track_motors: [MotorElectrical; N_TRACKS] =
            track_motors.try_into().map_err(|v: Vec<_>| {
                Error::invalid(
                    "track_motors",
                    format!("expected {N_TRACKS} entries (one per leg), got {}", v.len()),
                )
            })?;
        for (i, m) in joint_motors.iter().enumerate() {
            let leg = LEG_NAMES[i / JOINTS_PER_LEG];
            let j = i % JOINTS_PER_LEG;
            check_motor(&format!("joint_motors[{i}] ({leg} joint {j})"), m)?;
        }
        for (i, m) in track_motors.iter().enumerate() {
            check_motor(&format!("track_motors[{i}] ({} track)", LEG_NAMES[i]), m)?;
        }
        if !start_xy.iter().all(|c| c.is_finite()) {
            return Err(Error::invalid(
                "start_xy",
                format!("must be finite, got {start_xy:?}"),
            ));
        }
        Ok(Self {
            joint_motors,
            track_motors,
            joints: [ActuatorEnergy::default(); N_JOINTS],
            tracks: [ActuatorEnergy::default(); N_TRACKS],
            distance_m: 0.0,
            start_xy,
            xy: start_xy,
            elapsed_s: 0.0,
        })
    }

    /// Adds one sample of eq. 8, holding the sample's τ and θ̇ over `dt` (left rectangle
    /// rule), and returns that sample's energy summed over all 20 actuators.
    ///
    /// `joint_tau`/`joint_qd` (N·m, rad/s) have 16 entries and `track_tau`/`track_omega`
    /// 4; the lengths are the caller's responsibility (checked only by `debug_assert!`).
    /// Per actuator, `f(τ θ̇) dt` goes to the mechanical and `(τ / K_t)² R_a dt` to the
    /// heat account. The path length grows by `|body_vel_xy| dt` (m/s · s), `body_xy`
    /// becomes the current position and `dt` is added to the elapsed time. Does not
    /// allocate.
    #[allow(clippy::too_many_arguments)]
    pub fn record(
        &mut self,
        dt: f64,
        joint_tau: &[f64],
        joint_qd: &[f64],
        track_tau: &[f64],
        track_omega: &[f64],
        body_vel_xy: [f64; 2],
        body_xy: [f64; 2],
    ) -> StepEnergy {
        debug_assert!(dt >= 0.0, "dt must be >= 0, got {dt}");
        debug_assert_eq!(joint_tau.len(), N_JOINTS, "joint_tau length");
        debug_assert_eq!(joint_qd.len(), N_JOINTS, "joint_qd length");
        debug_assert_eq!(track_tau.len(), N_TRACKS, "track_tau length");
        debug_assert_eq!(track_omega.len(), N_TRACKS, "track_omega length");

        let mut step = StepEnergy::default();
        let joint_iter = self
            .joints
            .iter_mut()
            .zip(&self.joint_motors)
            .zip(joint_tau.iter().zip(joint_qd));
        let track_iter = self
            .tracks
            .iter_mut()
            .zip(&self.track_motors)
            .zip(track_tau.iter().zip(track_omega));
        for ((acc, m), (&tau, &omega)) in joint_iter.chain(track_iter) {
            let (p_mech, p_heat) = actuator_power(tau, omega, m);
            let mech = p_mech * dt;
            let heat = p_heat * dt;
            acc.mech_j += mech;
            acc.heat_j += heat;
            step.mech_j += mech;
            step.heat_j += heat;
        }
        self.distance_m += body_vel_xy[0].hypot(body_vel_xy[1]) * dt;
        self.xy = body_xy;
        self.elapsed_s += dt;
        step
    }

    /// (K_t, R_a) of the 16 joint motors, then the 4 track motors.
    pub fn motor_constants(&self) -> Vec<(f64, f64)> {
        self.joint_motors
            .iter()
            .chain(&self.track_motors)
            .map(|m| (m.k_t, m.r_a))
            .collect()
    }

    /// Energy of each leg joint (16 entries, index `leg * 4 + j`).
    pub fn joints(&self) -> &[ActuatorEnergy] {
        &self.joints
    }

    /// Energy of each track motor (4 entries, index = leg).
    pub fn tracks(&self) -> &[ActuatorEnergy] {
        &self.tracks
    }

    /// Total energy (J) of leg `leg` (0..4 = fl, fr, rl, rr): its 4 joints plus its track.
    ///
    /// # Panics
    /// If `leg >= 4`.
    pub fn leg_total_j(&self, leg: usize) -> f64 {
        let joints = &self.joints[leg * JOINTS_PER_LEG..(leg + 1) * JOINTS_PER_LEG];
        joints.iter().map(ActuatorEnergy::total_j).sum::<f64>() + self.tracks[leg].total_j()
    }

    /// [`leg_total_j`](Self::leg_total_j) of every leg, in the order fl, fr, rl, rr.
    pub fn legs_j(&self) -> [f64; N_LEGS] {
        std::array::from_fn(|leg| self.leg_total_j(leg))
    }

    fn all(&self) -> impl Iterator<Item = &ActuatorEnergy> {
        self.joints.iter().chain(&self.tracks)
    }

    /// Positive mechanical work of all 20 actuators, in J.
    pub fn mech_j(&self) -> f64 {
        self.all().map(|a| a.mech_j).sum()
    }

    /// Armature heat of all 20 actuators, in J.
    pub fn heat_j(&self) -> f64 {
        self.all().map(|a| a.heat_j).sum()
    }

    /// Total energy of all 20 actuators (numerator of eq. 8), in J.
    pub fn total_j(&self) -> f64 {
        self.all().map(ActuatorEnergy::total_j).sum()
    }

    /// Total energy of the 16 leg joints, in J.
    pub fn joints_total_j(&self) -> f64 {
        self.joints.iter().map(ActuatorEnergy::total_j).sum()
    }

    /// Total energy of the 4 track motors, in J.
    pub fn tracks_total_j(&self) -> f64 {
        self.tracks.iter().map(ActuatorEnergy::total_j).sum()
    }

    /// Horizontal path length `s = Σ_t |V_body| dt` (denominator of eq. 8), in m.
    pub fn distance_m(&self) -> f64 {
        self.distance_m
    }

    /// Net horizontal distance from the start position to the last recorded position, in m.
    pub fn displacement_m(&self) -> f64 {
        (self.xy[0] - self.start_xy[0]).hypot(self.xy[1] - self.start_xy[1])
    }

    /// Sum of the recorded `dt`, in s.
    pub fn elapsed_s(&self) -> f64 {
        self.elapsed_s
    }

    /// Eq. 8: total energy over path length, in J/m; `None` while the path length is below
    /// [`MIN_DISTANCE_M`].
    pub fn energy_per_distance(&self) -> Option<f64> {
        (self.distance_m >= MIN_DISTANCE_M).then(|| self.total_j() / self.distance_m)
    }

    /// Total energy over net displacement, in J/m; `None` while the displacement is below
    /// [`MIN_DISTANCE_M`].
    pub fn energy_per_displacement(&self) -> Option<f64> {
        let d = self.displacement_m();
        (d >= MIN_DISTANCE_M).then(|| self.total_j() / d)
    }

    /// Zeroes all energies, the path length and the time, and restarts at `start_xy`.
    pub fn reset(&mut self, start_xy: [f64; 2]) {
        self.joints = [ActuatorEnergy::default(); N_JOINTS];
        self.tracks = [ActuatorEnergy::default(); N_TRACKS];
        self.distance_m = 0.0;
        self.start_xy = start_xy;
        self.xy = start_xy;
        self.elapsed_s = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;
    use std::f64::consts::{PI, TAU};

    const M: MotorElectrical = MotorElectrical { k_t: 0.5, r_a: 2.0 };

    fn meter(m: MotorElectrical) -> EnergyMeter {
        EnergyMeter::new(vec![m; N_JOINTS], vec![m; N_TRACKS], [0.0, 0.0]).unwrap()
    }

    /// Drives joint 0 only with `f(t) -> (tau, qd)` for `n` steps of `dt` from t = 0.
    fn drive_joint0(
        m: &mut EnergyMeter,
        n: usize,
        dt: f64,
        f: impl Fn(f64) -> (f64, f64),
    ) -> StepEnergy {
        let mut sum = StepEnergy::default();
        let mut tau = [0.0; N_JOINTS];
        let mut qd = [0.0; N_JOINTS];
        for k in 0..n {
            (tau[0], qd[0]) = f(k as f64 * dt);
            let s = m.record(dt, &tau, &qd, &[0.0; 4], &[0.0; 4], [0.0; 2], [0.0; 2]);
            sum.mech_j += s.mech_j;
            sum.heat_j += s.heat_j;
        }
        sum
    }

    #[test]
    fn constant_torque_and_speed() {
        let mut m = meter(M);
        let step = drive_joint0(&mut m, 1000, 1e-3, |_| (2.0, 1.5));
        // mech = 2 * 1.5 * 1 s = 3 J; heat = (2 / 0.5)^2 * 2 ohm * 1 s = 32 J.
        assert_relative_eq!(m.joints()[0].mech_j, 3.0, epsilon = 1e-9);
        assert_relative_eq!(m.joints()[0].heat_j, 32.0, epsilon = 1e-9);
        assert_relative_eq!(m.total_j(), 35.0, epsilon = 1e-9);
        assert_relative_eq!(step.total_j(), 35.0, epsilon = 1e-9);
        assert_relative_eq!(m.elapsed_s(), 1.0, epsilon = 1e-9);
        assert!(m.joints()[1..].iter().all(|a| a.total_j() == 0.0));
    }

    #[test]
    fn negative_work_is_not_recovered() {
        let mut m = meter(M);
        drive_joint0(&mut m, 1000, 1e-3, |_| (2.0, -1.5));
        assert_eq!(m.mech_j(), 0.0);
        assert_relative_eq!(m.heat_j(), 32.0, epsilon = 1e-9);
    }

    #[test]
    fn holding_still_costs_heat_only() {
        let mut m = meter(M);
        drive_joint0(&mut m, 500, 1e-3, |_| (3.0, 0.0));
        assert_eq!(m.mech_j(), 0.0);
        // (3 / 0.5)^2 * 2 * 0.5 s = 36 J.
        assert_relative_eq!(m.heat_j(), 36.0, epsilon = 1e-9);
    }

    #[test]
    fn power_and_current() {
        assert_eq!(armature_current(2.0, &M), 4.0);
        assert_eq!(actuator_power(2.0, 1.5, &M), (3.0, 32.0));
        assert_eq!(actuator_power(-2.0, 1.5, &M), (0.0, 32.0));
        assert!(actuator_power(1.0, f64::NAN, &M).0.is_nan());
    }

    #[test]
    fn sinusoids_match_analytic_integrals() {
        let n = 100_000;
        let dt = TAU / n as f64;
        // tau = qd = sin t over 2π: mech = ∫ sin² = π; heat = π R_a / K_t² = 8π.
        let mut m = meter(M);
        drive_joint0(&mut m, n, dt, |t| (t.sin(), t.sin()));
        assert_relative_eq!(m.mech_j(), PI, max_relative = 1e-6);
        assert_relative_eq!(m.heat_j(), 8.0 * PI, max_relative = 1e-6);
        // tau = sin t, qd = cos t: the product changes sign; ∫ max(sin t cos t, 0) = 1
        // (it would be 0 without the clipping f).
        let mut m = meter(M);
        drive_joint0(&mut m, n, dt, |t| (t.sin(), t.cos()));
        assert_relative_eq!(m.mech_j(), 1.0, max_relative = 1e-6);
    }

    #[test]
    fn per_leg_sums() {
        let joint_motors: Vec<_> = (0..N_JOINTS)
            .map(|i| MotorElectrical {
                k_t: 0.1 + 0.05 * i as f64,
                r_a: 0.5 + 0.1 * i as f64,
            })
            .collect();
        let track_motors: Vec<_> = (0..N_TRACKS)
            .map(|i| MotorElectrical {
                k_t: 0.2 + 0.1 * i as f64,
                r_a: 1.0 + i as f64,
            })
            .collect();
        let mut m = EnergyMeter::new(joint_motors.clone(), track_motors.clone(), [0.0; 2]).unwrap();
        let tau: Vec<f64> = (0..N_JOINTS).map(|i| 0.3 * i as f64 - 2.0).collect();
        let qd: Vec<f64> = (0..N_JOINTS).map(|i| 1.0 - 0.2 * i as f64).collect();
        let ttau = [0.5, -1.0, 1.5, 2.0];
        let tom = [3.0, 2.0, -1.0, 4.0];
        let dt = 0.01;
        for _ in 0..10 {
            m.record(dt, &tau, &qd, &ttau, &tom, [0.0; 2], [0.0; 2]);
        }
        // Hand formula, 10 samples of 0.01 s = 0.1 s of constant power.
        let e = |t: f64, w: f64, mo: &MotorElectrical| {
            0.1 * ((t * w).max(0.0) + (t / mo.k_t).powi(2) * mo.r_a)
        };
        for leg in 0..N_LEGS {
            let mut want = e(ttau[leg], tom[leg], &track_motors[leg]);
            for j in 0..JOINTS_PER_LEG {
                let i = leg * JOINTS_PER_LEG + j;
                want += e(tau[i], qd[i], &joint_motors[i]);
            }
            assert_relative_eq!(m.leg_total_j(leg), want, max_relative = 1e-12);
            assert_relative_eq!(m.legs_j()[leg], want, max_relative = 1e-12);
        }
        assert_relative_eq!(
            m.legs_j().iter().sum::<f64>(),
            m.total_j(),
            max_relative = 1e-12
        );
        assert_relative_eq!(
            m.joints_total_j() + m.tracks_total_j(),
            m.total_j(),
            max_relative = 1e-12
        );
        assert_relative_eq!(m.mech_j() + m.heat_j(), m.total_j(), max_relative = 1e-12);
    }

    #[test]
    fn only_one_leg_loaded() {
        let mut m = meter(M);
        let mut tau = [0.0; N_JOINTS];
        tau[2 * JOINTS_PER_LEG + 3] = 1.0; // rl joint 3
        let ttau = [0.0, 0.0, 0.5, 0.0]; // rl track
        m.record(
            1.0,
            &tau,
            &[0.0; 16],
            &ttau,
            &[2.0, 0.0, 2.0, 0.0],
            [0.0; 2],
            [0.0; 2],
        );
        // joint: (1/0.5)^2 * 2 = 8 J heat; track: 1 J mech + (0.5/0.5)^2 * 2 = 2 J heat.
        assert_eq!(m.legs_j(), [0.0, 0.0, 11.0, 0.0]);
        assert_eq!(
            m.tracks()[2],
            ActuatorEnergy {
                mech_j: 1.0,
                heat_j: 2.0
            }
        );
    }

    fn drive_body(m: &mut EnergyMeter, n: usize, dt: f64, v: [f64; 2], xy: &mut [f64; 2]) {
        for _ in 0..n {
            xy[0] += v[0] * dt;
            xy[1] += v[1] * dt;
            m.record(dt, &[1.0; 16], &[0.0; 16], &[0.0; 4], &[0.0; 4], v, *xy);
        }
    }

    #[test]
    fn distance_and_displacement() {
        let mut m = meter(M);
        let mut xy = [0.0; 2];
        drive_body(&mut m, 1000, 1e-3, [3.0, 4.0], &mut xy);
        assert_relative_eq!(m.distance_m(), 5.0, epsilon = 1e-9);
        assert_relative_eq!(m.displacement_m(), 5.0, epsilon = 1e-9);

        let start = [1.0, -2.0];
        m.reset(start);
        assert_eq!(
            (m.total_j(), m.distance_m(), m.elapsed_s()),
            (0.0, 0.0, 0.0)
        );
        let mut xy = start;
        drive_body(&mut m, 500, 1e-3, [1.0, 0.0], &mut xy);
        drive_body(&mut m, 500, 1e-3, [-1.0, 0.0], &mut xy);
        assert_relative_eq!(m.distance_m(), 2.0 * 0.5, epsilon = 1e-9);
        assert!(m.displacement_m() < 1e-9);
        assert_eq!(m.energy_per_displacement(), None);
    }

    #[test]
    fn energy_per_distance() {
        let mut m = meter(M);
        assert_eq!(m.energy_per_distance(), None);
        let mut xy = [0.0; 2];
        // Energy but no motion: still None.
        drive_body(&mut m, 10, 1e-3, [0.0, 0.0], &mut xy);
        assert!(m.total_j() > 0.0);
        assert_eq!(m.energy_per_distance(), None);
        drive_body(&mut m, 1000, 1e-3, [3.0, 4.0], &mut xy);
        // 16 joints at 1 N·m stalled: 16 * (1/0.5)^2 * 2 W * 1.01 s = 129.28 J over 5 m.
        assert_relative_eq!(m.total_j(), 129.28, max_relative = 1e-9);
        let e = m.energy_per_distance().unwrap();
        assert_relative_eq!(e, m.total_j() / 5.0, max_relative = 1e-9);
        assert_relative_eq!(m.energy_per_displacement().unwrap(), e, max_relative = 1e-9);
    }

    #[test]
    fn new_rejects_bad_motors() {
        let err = EnergyMeter::new(vec![M; 15], vec![M; 4], [0.0; 2]).unwrap_err();
        let msg = err.to_string();
        assert!(msg.contains("joint_motors") && msg.contains("15"), "{msg}");

        let err = EnergyMeter::new(vec![M; 16], vec![M; 3], [0.0; 2]).unwrap_err();
        assert!(err.to_string().contains("track_motors"), "{err}");

        let mut joints = vec![M; 16];
        joints[7].k_t = 0.0;
        let msg = EnergyMeter::new(joints, vec![M; 4], [0.0; 2])
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("joint_motors[7]") && msg.contains("k_t"),
            "{msg}"
        );

        let mut tracks = vec![M; 4];
        tracks[2].r_a = -1.0;
        let msg = EnergyMeter::new(vec![M; 16], tracks, [0.0; 2])
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("track_motors[2]") && msg.contains("r_a"),
            "{msg}"
        );

        let mut tracks = vec![M; 4];
        tracks[0].k_t = f64::NAN;
        assert!(EnergyMeter::new(vec![M; 16], tracks, [0.0; 2]).is_err());
        assert!(EnergyMeter::new(vec![M; 16], vec![M; 4], [f64::NAN, 0.0]).is_err());
    }
}

/// Distance-normalised energy over a sliding time window: the E_R of the paper's mode-switch
/// rule (Fig. 7), "the energy consumption of rolling in the current situation".
///
/// Feed it the cumulative energy and path distance once per control step; it keeps the
/// samples of the last `window_s` seconds and reports ΔE/Δs over them.
#[derive(Clone, Debug)]
pub struct SlidingEnergyWindow {
    window_s: f64,
    samples: std::collections::VecDeque<(f64, f64, f64)>,
}

impl SlidingEnergyWindow {
    /// A window of `window_s` seconds (> 0).
    pub fn new(window_s: f64) -> crate::error::Result<Self> {
        if !(window_s.is_finite() && window_s > 0.0) {
            return Err(crate::error::Error::invalid(
                "window_s",
                format!("must be a finite number > 0, got {window_s}"),
            ));
        }
        Ok(SlidingEnergyWindow {
            window_s,
            samples: std::collections::VecDeque::new(),
        })
    }

    /// Forget every sample.
    pub fn clear(&mut self) {
        self.samples.clear();
    }

    /// Add a sample: time (s), cumulative energy (J), cumulative path distance (m).
    pub fn push(&mut self, time_s: f64, energy_j: f64, distance_m: f64) {
        self.samples.push_back((time_s, energy_j, distance_m));
        // Keep one sample at or before the window's start so ΔE spans the whole window.
        while self.samples.len() > 2 && self.samples[1].0 <= time_s - self.window_s {
            self.samples.pop_front();
        }
    }

    /// Whether the samples span the whole window.
    pub fn is_full(&self) -> bool {
        match (self.samples.front(), self.samples.back()) {
            (Some(a), Some(b)) => b.0 - a.0 >= self.window_s - 1e-9,
            _ => false,
        }
    }

    /// Energy (J) spent over the window.
    pub fn energy_j(&self) -> f64 {
        match (self.samples.front(), self.samples.back()) {
            (Some(a), Some(b)) => b.1 - a.1,
            _ => 0.0,
        }
    }

    /// Distance (m) travelled over the window.
    pub fn distance_m(&self) -> f64 {
        match (self.samples.front(), self.samples.back()) {
            (Some(a), Some(b)) => b.2 - a.2,
            _ => 0.0,
        }
    }

    /// ΔE/Δs over the window (J/m); `f64::INFINITY` when energy was spent without moving
    /// (a stall), NaN before two samples.
    pub fn energy_per_m(&self) -> f64 {
        if self.samples.len() < 2 {
            return f64::NAN;
        }
        let (e, s) = (self.energy_j(), self.distance_m());
        if s > MIN_DISTANCE_M {
            e / s
        } else if e > 0.0 {
            f64::INFINITY
        } else {
            f64::NAN
        }
    }
}

#[cfg(test)]
mod window_tests {
    use super::*;

    #[test]
    fn window_reports_the_recent_energy_per_metre() {
        let mut w = SlidingEnergyWindow::new(1.0).unwrap();
        assert!(w.energy_per_m().is_nan());
        // 10 J/m for 2 s at 0.5 m/s, then 40 J/m.
        let (mut e, mut s) = (0.0, 0.0);
        for k in 0..=100 {
            let t = k as f64 * 0.02;
            w.push(t, e, s);
            e += 10.0 * 0.5 * 0.02;
            s += 0.5 * 0.02;
        }
        assert!(w.is_full());
        assert!(
            (w.energy_per_m() - 10.0).abs() < 1e-9,
            "{}",
            w.energy_per_m()
        );
        assert!((w.distance_m() - 0.5).abs() < 1e-9);
        for k in 101..=200 {
            let t = k as f64 * 0.02;
            e += 40.0 * 0.5 * 0.02;
            s += 0.5 * 0.02;
            w.push(t, e, s);
        }
        // The last second is all at the new rate.
        assert!(
            (w.energy_per_m() - 40.0).abs() < 1e-9,
            "{}",
            w.energy_per_m()
        );
        // A stall: energy without distance.
        for k in 201..=260 {
            e += 1.0;
            w.push(k as f64 * 0.02, e, s);
        }
        assert_eq!(w.energy_per_m(), f64::INFINITY);
        w.clear();
        assert!(!w.is_full());
        assert!(SlidingEnergyWindow::new(0.0).is_err());
    }
}
