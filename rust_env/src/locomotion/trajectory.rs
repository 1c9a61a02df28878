//! Quintic joint trajectories (eq. 2 of the paper):
//! θ(t) = a0 + a1 t + a2 t² + a3 t³ + a4 t⁴ + a5 t⁵,
//! meeting position, velocity and acceleration at both ends of a duration T.
//!
//! A trajectory is made from its six boundary conditions and a duration
//! ([`Quintic::new`]), or from the boundary conditions and a joint acceleration or speed
//! limit that sets the shortest duration respecting it ([`Quintic::with_limits`]); the paper
//! held joint accelerations constant across its climbs. [`JointTrajectory`] moves several
//! joints together over the duration of the slowest.
//!
//! The peak speed and acceleration are computed exactly: the acceleration's extremes lie at
//! the ends or at the real roots of the jerk (a quadratic); the speed's at the ends or at the
//! roots of the acceleration (a cubic, bracketed on a fine grid and refined by bisection).
//! A few dozen lines of polynomial algebra: no well-kept crate does this small job.

use crate::error::{Error, Result};

/// Peak rate of [`smoothstep`] over its mean rate: a rest-to-rest move of `d` at a peak
/// speed `v` takes `SMOOTHSTEP_PEAK * d / v`.
pub const SMOOTHSTEP_PEAK: f64 = 1.875;

/// The quintic rest-to-rest profile over `duration_s` at time `t_s`: the fraction done,
/// `10u³ − 15u⁴ + 6u⁵` with `u = t / duration` clamped to [0, 1], and its rate (1/s).
/// Belts and joints that follow it start and stop together.
pub fn smoothstep(t_s: f64, duration_s: f64) -> (f64, f64) {
    let u = (t_s / duration_s).clamp(0.0, 1.0);
    (
        u * u * u * (10.0 - 15.0 * u + 6.0 * u * u),
        30.0 * u * u * (1.0 - u) * (1.0 - u) / duration_s,
    )
}

/// Position, velocity and acceleration of one joint at one instant (rad, rad/s, rad/s²).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointPoint {
    /// θ (rad).
    pub pos: f64,
    /// θ̇ (rad/s).
    pub vel: f64,
    /// θ̈ (rad/s²).
    pub acc: f64,
}

impl JointPoint {
    /// A point at rest.
    pub fn at_rest(pos: f64) -> Self {
        JointPoint {
            pos,
            vel: 0.0,
            acc: 0.0,
        }
    }

    fn check(&self, name: &str) -> Result<()> {
        for (v, what) in [(self.pos, "pos"), (self.vel, "vel"), (self.acc, "acc")] {
            if !v.is_finite() {
                return Err(Error::invalid(
                    format!("{name}.{what}"),
                    format!("must be finite, got {v}"),
                ));
            }
        }
        Ok(())
    }
}

/// Limits that set a trajectory's duration; `None` means unlimited.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct JointLimits {
    /// Largest |θ̈| allowed (rad/s²).
    pub max_acc: Option<f64>,
    /// Largest |θ̇| allowed (rad/s).
    pub max_vel: Option<f64>,
}

/// One joint's quintic polynomial over [0, T].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quintic {
    /// Coefficients b0..b5 in normalised time τ = t/T: θ = Σ b_k τ^k.
    pub normalized: [f64; 6],
    /// Duration T (s).
    pub duration_s: f64,
}

impl Quintic {
    /// The quintic from `start` to `end` in `duration_s` seconds (> 0).
    pub fn new(start: JointPoint, end: JointPoint, duration_s: f64) -> Result<Self> {
        start.check("start")?;
        end.check("end")?;
        if !(duration_s.is_finite() && duration_s > 0.0) {
            return Err(Error::invalid(
                "duration_s",
                format!("must be a finite number > 0, got {duration_s}"),
            ));
        }
        // Solved in normalised time τ = t/T (coefficients in radians), which keeps the end
        // conditions exact to rounding; eq. 2's coefficients are b_k / T^k.
        let t = duration_s;
        let (p0, v0, a0) = (start.pos, start.vel * t, start.acc * t * t);
        let (p1, v1, a1) = (end.pos, end.vel * t, end.acc * t * t);
        let b3 = (20.0 * (p1 - p0) - (8.0 * v1 + 12.0 * v0) - (3.0 * a0 - a1)) / 2.0;
        let b4 = (30.0 * (p0 - p1) + (14.0 * v1 + 16.0 * v0) + (3.0 * a0 - 2.0 * a1)) / 2.0;
        let b5 = (12.0 * (p1 - p0) - 6.0 * (v1 + v0) - (a0 - a1)) / 2.0;
        Ok(Quintic {
            normalized: [p0, v0, a0 / 2.0, b3, b4, b5],
            duration_s,
        })
    }

    /// The coefficients a0..a5 of eq. 2 (θ in rad, t in s).
    pub fn coefficients(&self) -> [f64; 6] {
        let mut c = self.normalized;
        let mut scale = 1.0;
        for ck in c.iter_mut() {
            *ck /= scale;
            scale *= self.duration_s;
        }
        c
    }

    /// The shortest quintic from `start` to `end` whose peak |θ̈| and |θ̇| respect `limits`
    /// (to 1e-9 relative). At least one limit must be set; a move with nothing to do (same
    /// position, zero speeds and accelerations) takes `min_duration_s`.
    pub fn with_limits(
        start: JointPoint,
        end: JointPoint,
        limits: JointLimits,
        min_duration_s: f64,
    ) -> Result<Self> {
        start.check("start")?;
        end.check("end")?;
        for (v, name) in [(limits.max_acc, "max_acc"), (limits.max_vel, "max_vel")] {
            if let Some(v) = v {
                if !(v.is_finite() && v > 0.0) {
                    return Err(Error::invalid(name, format!("must be > 0, got {v}")));
                }
            }
        }
        if limits.max_acc.is_none() && limits.max_vel.is_none() {
            return Err(Error::invalid(
                "limits",
                "set max_acc or max_vel to derive a duration",
            ));
        }
        if !(min_duration_s.is_finite() && min_duration_s > 0.0) {
            return Err(Error::invalid(
                "min_duration_s",
                format!("must be > 0, got {min_duration_s}"),
            ));
        }
        // A boundary value the limit forbids can never be met.
        if let Some(vmax) = limits.max_vel {
            if start.vel.abs() > vmax || end.vel.abs() > vmax {
                return Err(Error::invalid(
                    "limits.max_vel",
                    format!("{vmax} rad/s is below a boundary speed"),
                ));
            }
        }
        if let Some(amax) = limits.max_acc {
            if start.acc.abs() > amax || end.acc.abs() > amax {
                return Err(Error::invalid(
                    "limits.max_acc",
                    format!("{amax} rad/s² is below a boundary acceleration"),
                ));
            }
        }
        let ok = |q: &Quintic| {
            limits
                .max_acc
                .is_none_or(|a| q.peak_abs_acc() <= a * (1.0 + 1e-9))
                && limits
                    .max_vel
                    .is_none_or(|v| q.peak_abs_vel() <= v * (1.0 + 1e-9))
        };
        let mut lo = min_duration_s;
        let first = Quintic::new(start, end, lo)?;
        if ok(&first) {
            return Ok(first);
        }
        // Grow the duration until the limits hold, then bisect the boundary.
        let mut hi = lo * 2.0;
        let mut best = Quintic::new(start, end, hi)?;
        let mut grow = 0;
        while !ok(&best) {
            lo = hi;
            hi *= 2.0;
            best = Quintic::new(start, end, hi)?;
            grow += 1;
            if grow > 60 {
                return Err(Error::invalid(
                    "limits",
                    "no duration satisfies these limits",
                ));
            }
        }
        for _ in 0..80 {
            let mid = 0.5 * (lo + hi);
            let q = Quintic::new(start, end, mid)?;
            if ok(&q) {
                hi = mid;
                best = q;
            } else {
                lo = mid;
            }
            if hi - lo <= 1e-12 * hi {
                break;
            }
        }
        Ok(best)
    }

    /// θ, θ̇, θ̈ at time `t` (s); held at the end points outside [0, T].
    pub fn eval(&self, t: f64) -> JointPoint {
        let tt = self.duration_s;
        let u = (t / tt).clamp(0.0, 1.0);
        let b = &self.normalized;
        let pos = b[0] + u * (b[1] + u * (b[2] + u * (b[3] + u * (b[4] + u * b[5]))));
        let vel =
            (b[1] + u * (2.0 * b[2] + u * (3.0 * b[3] + u * (4.0 * b[4] + u * 5.0 * b[5])))) / tt;
        JointPoint {
            pos,
            vel,
            acc: self.acc_at(t),
        }
    }

    fn acc_at(&self, t: f64) -> f64 {
        let tt = self.duration_s;
        let u = (t / tt).clamp(0.0, 1.0);
        let b = &self.normalized;
        (2.0 * b[2] + u * (6.0 * b[3] + u * (12.0 * b[4] + u * 20.0 * b[5]))) / (tt * tt)
    }

    /// Largest |θ̈| over [0, T]: at an end or where the jerk (6b3 + 24b4 τ + 60b5 τ², in
    /// normalised time) vanishes.
    pub fn peak_abs_acc(&self) -> f64 {
        let b = &self.normalized;
        let tt = self.duration_s;
        let mut peak = self.acc_at(0.0).abs().max(self.acc_at(tt).abs());
        for u in quadratic_roots(60.0 * b[5], 24.0 * b[4], 6.0 * b[3]) {
            if u > 0.0 && u < 1.0 {
                peak = peak.max(self.acc_at(u * tt).abs());
            }
        }
        peak
    }

    /// Largest |θ̇| over [0, T]: at an end or where θ̈ vanishes (roots of a cubic, bracketed
    /// on 256 intervals and bisected to machine precision).
    pub fn peak_abs_vel(&self) -> f64 {
        let t_end = self.duration_s;
        let mut peak = self.eval(0.0).vel.abs().max(self.eval(t_end).vel.abs());
        const N: usize = 256;
        let mut t0 = 0.0;
        let mut f0 = self.acc_at(t0);
        for i in 1..=N {
            let t1 = t_end * i as f64 / N as f64;
            let f1 = self.acc_at(t1);
            if f0 == 0.0 {
                peak = peak.max(self.eval(t0).vel.abs());
            } else if f0.signum() != f1.signum() {
                let (mut a, mut b, mut fa) = (t0, t1, f0);
                for _ in 0..100 {
                    let m = 0.5 * (a + b);
                    let fm = self.acc_at(m);
                    if fm == 0.0 || (b - a) < 1e-15 * t_end {
                        a = m;
                        b = m;
                        break;
                    }
                    if fm.signum() == fa.signum() {
                        a = m;
                        fa = fm;
                    } else {
                        b = m;
                    }
                }
                peak = peak.max(self.eval(0.5 * (a + b)).vel.abs());
            }
            t0 = t1;
            f0 = f1;
        }
        peak
    }
}

/// Real roots of a·t² + b·t + c (a may be 0).
fn quadratic_roots(a: f64, b: f64, c: f64) -> Vec<f64> {
    if a.abs() < 1e-300 {
        if b.abs() < 1e-300 {
            return Vec::new();
        }
        return vec![-c / b];
    }
    let d = b * b - 4.0 * a * c;
    if d < 0.0 {
        return Vec::new();
    }
    let s = d.sqrt();
    // Numerically stable form.
    let q = -0.5 * (b + b.signum() * s);
    let mut r = vec![q / a];
    if q != 0.0 {
        r.push(c / q);
    }
    r
}

/// Several joints moved together: each its own quintic, all over one duration, the
/// shortest that respects every joint's limits.
#[derive(Clone, Debug, PartialEq)]
pub struct JointTrajectory {
    /// One quintic per joint, all of the same duration.
    pub joints: Vec<Quintic>,
}

impl JointTrajectory {
    /// Rest-to-rest or general moves of every joint from `start` to `end` under `limits`.
    pub fn with_limits(
        start: &[JointPoint],
        end: &[JointPoint],
        limits: JointLimits,
        min_duration_s: f64,
    ) -> Result<Self> {
        if start.len() != end.len() {
            return Err(Error::invalid(
                "end",
                format!("expected {} joints, got {}", start.len(), end.len()),
            ));
        }
        let mut duration = min_duration_s;
        for (s, e) in start.iter().zip(end) {
            duration =
                duration.max(Quintic::with_limits(*s, *e, limits, min_duration_s)?.duration_s);
        }
        let joints = start
            .iter()
            .zip(end)
            .map(|(s, e)| Quintic::new(*s, *e, duration))
            .collect::<Result<Vec<_>>>()?;
        Ok(JointTrajectory { joints })
    }

    /// The common duration (s).
    pub fn duration_s(&self) -> f64 {
        self.joints.first().map(|q| q.duration_s).unwrap_or(0.0)
    }

    /// Every joint's position at `t`, written into `out`.
    pub fn positions_at(&self, t: f64, out: &mut [f64]) {
        for (o, q) in out.iter_mut().zip(&self.joints) {
            *o = q.eval(t).pos;
        }
    }

    /// Largest |θ̈| of any joint.
    pub fn peak_abs_acc(&self) -> f64 {
        self.joints
            .iter()
            .map(Quintic::peak_abs_acc)
            .fold(0.0, f64::max)
    }
}

/// Several joints through a sequence of waypoints without stopping at the ones between:
/// one quintic per joint and segment, at rest at the first and last waypoint, passing each
/// waypoint between at a velocity from its neighbours (a central difference over the two
/// segments' durations) and zero acceleration, so speed and acceleration are continuous.
///
/// The segments' durations are first made proportional to their largest joint move, then
/// balanced (30 damped passes) toward every moving segment reaching the same peak
/// acceleration (the ones starting and ending at rest need longer), and finally scaled
/// together so that the peak is the limit: all durations × k scales every speed by 1/k and every acceleration by 1/k².
/// Compared with a stop at every waypoint (rest-to-rest quintics, the time of each growing
/// with the square root of its move), a path of n equal parts takes about 1/√n as long.
#[derive(Clone, Debug, PartialEq)]
pub struct JointPath {
    /// One trajectory per segment.
    pub segments: Vec<JointTrajectory>,
}

impl JointPath {
    /// The path through `points` (each a position of every joint) under `max_acc`
    /// (rad/s²); at least `min_duration_s` long.
    pub fn through(points: &[Vec<f64>], max_acc: f64, min_duration_s: f64) -> Result<Self> {
        if points.len() < 2 {
            return Err(Error::invalid(
                "points",
                format!("need at least 2 waypoints, got {}", points.len()),
            ));
        }
        let n_joints = points[0].len();
        if n_joints == 0 {
            return Err(Error::invalid("points", "need at least one joint"));
        }
        if let Some(p) = points.iter().find(|p| p.len() != n_joints) {
            return Err(Error::invalid(
                "points",
                format!(
                    "expected {n_joints} joints in every waypoint, got {}",
                    p.len()
                ),
            ));
        }
        if let Some(v) = points.iter().flatten().find(|v| !v.is_finite()) {
            return Err(Error::invalid("points", format!("must be finite, got {v}")));
        }
        if !(max_acc.is_finite() && max_acc > 0.0) {
            return Err(Error::invalid(
                "max_acc",
                format!("must be > 0, got {max_acc}"),
            ));
        }
        if !(min_duration_s.is_finite() && min_duration_s > 0.0) {
            return Err(Error::invalid(
                "min_duration_s",
                format!("must be > 0, got {min_duration_s}"),
            ));
        }
        let n_seg = points.len() - 1;
        let span = |i: usize| {
            points[i]
                .iter()
                .zip(&points[i + 1])
                .map(|(a, b)| (b - a).abs())
                .fold(0.0, f64::max)
        };
        let longest = (0..n_seg).map(span).fold(0.0, f64::max);
        if longest == 0.0 {
            // Nothing moves: hold for the shortest duration.
            let rest: Vec<JointPoint> = points[0].iter().map(|&q| JointPoint::at_rest(q)).collect();
            let seg = JointTrajectory::with_limits(
                &rest,
                &rest,
                JointLimits {
                    max_acc: Some(max_acc),
                    max_vel: None,
                },
                min_duration_s,
            )?;
            return Ok(JointPath {
                segments: vec![seg],
            });
        }
        // A segment that barely moves still gets a little time (its neighbours set its
        // speed through it).
        let mut tau: Vec<f64> = (0..n_seg).map(|i| span(i).max(1e-3 * longest)).collect();
        let mut path = Self::build(points, &tau)?;
        for _ in 0..30 {
            let peaks: Vec<f64> = path
                .segments
                .iter()
                .map(JointTrajectory::peak_abs_acc)
                .collect();
            let top = peaks.iter().copied().fold(0.0, f64::max);
            // Shorten the segments below the top peak (damped: neighbours are coupled).
            // A segment that does not move at all (zero peak) keeps its time.
            for (t, p) in tau.iter_mut().zip(&peaks) {
                if *p > 0.0 {
                    *t *= (p / top).powf(0.25);
                }
            }
            path = Self::build(points, &tau)?;
        }
        let top = path.peak_abs_acc();
        let mut k = (top / max_acc).sqrt() * (1.0 + 1e-12);
        let total: f64 = tau.iter().sum();
        k = k.max(min_duration_s / total);
        for t in &mut tau {
            *t *= k;
        }
        Self::build(points, &tau)
    }

    /// The quintics through `points` with segment durations `tau`.
    fn build(points: &[Vec<f64>], tau: &[f64]) -> Result<Self> {
        let n = points.len() - 1;
        // A joint passes a waypoint at the central difference of its neighbours. Where it
        // turns back or stops there it may overshoot the waypoint a little (bounded in the
        // tests). Limiting the speeds as monotone interpolation does makes 2.8-3.2 h_t fail
        // (docs/results/README.md, "Tried and not kept").
        let vel = |i: usize, j: usize| {
            if i == 0 || i == n {
                0.0
            } else {
                (points[i + 1][j] - points[i - 1][j]) / (tau[i - 1] + tau[i])
            }
        };
        let segments = (0..n)
            .map(|i| {
                let joints = (0..points[i].len())
                    .map(|j| {
                        let a = JointPoint {
                            pos: points[i][j],
                            vel: vel(i, j),
                            acc: 0.0,
                        };
                        let b = JointPoint {
                            pos: points[i + 1][j],
                            vel: vel(i + 1, j),
                            acc: 0.0,
                        };
                        Quintic::new(a, b, tau[i])
                    })
                    .collect::<Result<Vec<_>>>()?;
                Ok(JointTrajectory { joints })
            })
            .collect::<Result<Vec<_>>>()?;
        Ok(JointPath { segments })
    }

    /// The whole path's duration (s).
    pub fn duration_s(&self) -> f64 {
        self.segments.iter().map(JointTrajectory::duration_s).sum()
    }

    /// Largest |θ̈| of any joint anywhere on the path.
    pub fn peak_abs_acc(&self) -> f64 {
        self.segments
            .iter()
            .map(JointTrajectory::peak_abs_acc)
            .fold(0.0, f64::max)
    }

    /// The segment in force at `t` (s from the start; the last one past the end) and `t`
    /// in that segment's time.
    fn segment_at(&self, t: f64) -> (&JointTrajectory, f64) {
        let mut t0 = 0.0;
        let last = self.segments.len() - 1;
        for (i, seg) in self.segments.iter().enumerate() {
            let d = seg.duration_s();
            if t <= t0 + d || i == last {
                return (seg, t - t0);
            }
            t0 += d;
        }
        unreachable!("a path has at least one segment")
    }

    /// Every joint's position at `t` (s from the start; held at the ends), into `out`.
    pub fn positions_at(&self, t: f64, out: &mut [f64]) {
        let (seg, ts) = self.segment_at(t);
        seg.positions_at(ts, out);
    }

    /// Every joint's position, speed and acceleration at `t` (s from the start).
    pub fn points_at(&self, t: f64) -> Vec<JointPoint> {
        let (seg, ts) = self.segment_at(t);
        seg.joints.iter().map(|q| q.eval(ts)).collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_point(rng: &mut ChaCha8Rng) -> JointPoint {
        JointPoint {
            pos: rng.random_range(-2.0..2.0),
            vel: rng.random_range(-1.0..1.0),
            acc: rng.random_range(-3.0..3.0),
        }
    }

    #[test]
    fn six_boundary_conditions_hold() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for _ in 0..1000 {
            let (s, e) = (random_point(&mut rng), random_point(&mut rng));
            let t = rng.random_range(0.5..5.0);
            let q = Quintic::new(s, e, t).unwrap();
            let (a, b) = (q.eval(0.0), q.eval(t));
            for (x, y) in [
                (a.pos, s.pos),
                (a.vel, s.vel),
                (a.acc, s.acc),
                (b.pos, e.pos),
                (b.vel, e.vel),
                (b.acc, e.acc),
            ] {
                assert!((x - y).abs() < 1e-12, "{x} vs {y} (T = {t})");
            }
        }
    }

    #[test]
    fn eq2_coefficients_reproduce_the_trajectory() {
        let q = Quintic::new(
            JointPoint {
                pos: 0.1,
                vel: -0.2,
                acc: 0.3,
            },
            JointPoint::at_rest(0.9),
            2.5,
        )
        .unwrap();
        let a = q.coefficients();
        for i in 0..=10 {
            let t = 0.25 * i as f64;
            let p: f64 = (0..6).map(|k| a[k] * t.powi(k as i32)).sum();
            assert!((p - q.eval(t).pos).abs() < 1e-12);
        }
        assert_eq!(a[0], 0.1);
        assert!((a[1] + 0.2).abs() < 1e-15 && (a[2] - 0.15).abs() < 1e-15);
    }

    #[test]
    fn derivatives_are_consistent() {
        let q = Quintic::new(
            JointPoint::at_rest(0.3),
            JointPoint {
                pos: 1.2,
                vel: 0.4,
                acc: -1.0,
            },
            1.7,
        )
        .unwrap();
        let h = 1e-6;
        for i in 1..10 {
            let t = 0.17 * i as f64;
            let (p0, p1) = (q.eval(t - h), q.eval(t + h));
            assert!(((p1.pos - p0.pos) / (2.0 * h) - q.eval(t).vel).abs() < 1e-6);
            assert!(((p1.vel - p0.vel) / (2.0 * h) - q.eval(t).acc).abs() < 1e-6);
        }
    }

    #[test]
    fn rest_to_rest_peaks_match_the_closed_form() {
        // Rest to rest over Δ in T: peak speed 15Δ/(8T), peak acceleration 10Δ/(√3 T²).
        let (d, t) = (1.3, 2.0);
        let q = Quintic::new(JointPoint::at_rest(0.0), JointPoint::at_rest(d), t).unwrap();
        assert!((q.peak_abs_vel() - 15.0 * d / (8.0 * t)).abs() < 1e-12);
        assert!((q.peak_abs_acc() - 10.0 * d / (3f64.sqrt() * t * t)).abs() < 1e-12);
    }

    #[test]
    fn acceleration_limit_sets_the_shortest_duration() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..300 {
            let s = JointPoint {
                acc: 0.0,
                ..random_point(&mut rng)
            };
            let e = JointPoint {
                acc: 0.0,
                ..random_point(&mut rng)
            };
            let amax = rng.random_range(0.5..4.0);
            let lim = JointLimits {
                max_acc: Some(amax),
                max_vel: None,
            };
            let q = Quintic::with_limits(s, e, lim, 0.01).unwrap();
            // Respected on a dense sample too, not only by the analytic peak.
            let n = 2000;
            let sampled = (0..=n)
                .map(|i| q.eval(q.duration_s * i as f64 / n as f64).acc.abs())
                .fold(0.0, f64::max);
            assert!(sampled <= amax * (1.0 + 1e-9), "{sampled} > {amax}");
            // And tight: 0.5 % shorter would break the limit (unless at the minimum duration).
            if q.duration_s > 0.011 {
                let shorter = Quintic::new(s, e, q.duration_s * 0.995).unwrap();
                assert!(
                    shorter.peak_abs_acc() > amax,
                    "duration is not the shortest"
                );
            }
        }
        // Rest to rest: T = sqrt(10Δ/(√3 a)).
        let lim = JointLimits {
            max_acc: Some(2.0),
            max_vel: None,
        };
        let q = Quintic::with_limits(
            JointPoint::at_rest(0.0),
            JointPoint::at_rest(1.0),
            lim,
            0.01,
        )
        .unwrap();
        let expected = (10.0 / (3f64.sqrt() * 2.0)).sqrt();
        assert!(
            (q.duration_s - expected).abs() < 1e-9,
            "{} vs {expected}",
            q.duration_s
        );
    }

    #[test]
    fn speed_limit_sets_the_duration() {
        let lim = JointLimits {
            max_acc: None,
            max_vel: Some(0.5),
        };
        let q = Quintic::with_limits(
            JointPoint::at_rest(0.0),
            JointPoint::at_rest(-2.0),
            lim,
            0.01,
        )
        .unwrap();
        // Within the 1e-9 relative tolerance the limits are checked with.
        assert!(
            (q.duration_s / (15.0 * 2.0 / (8.0 * 0.5)) - 1.0).abs() < 1e-8,
            "{}",
            q.duration_s
        );
        assert!(q.peak_abs_vel() <= 0.5 * (1.0 + 1e-9));
    }

    #[test]
    fn joints_move_together_over_the_slowest_duration() {
        let start = [JointPoint::at_rest(0.0), JointPoint::at_rest(1.0)];
        let end = [JointPoint::at_rest(0.2), JointPoint::at_rest(-1.0)];
        let lim = JointLimits {
            max_acc: Some(1.0),
            max_vel: None,
        };
        let tr = JointTrajectory::with_limits(&start, &end, lim, 0.01).unwrap();
        let slowest = Quintic::with_limits(start[1], end[1], lim, 0.01)
            .unwrap()
            .duration_s;
        assert!((tr.duration_s() - slowest).abs() < 1e-12);
        let mut out = [0.0; 2];
        tr.positions_at(tr.duration_s(), &mut out);
        assert!((out[0] - 0.2).abs() < 1e-12 && (out[1] + 1.0).abs() < 1e-12);
        assert!(tr.joints.iter().all(|q| q.peak_abs_acc() <= 1.0 + 1e-9));
    }

    #[test]
    fn bad_input_is_refused_by_name() {
        let p = JointPoint::at_rest(0.0);
        let e = Quintic::new(p, p, 0.0).unwrap_err();
        assert!(e.to_string().contains("duration_s"), "{e}");
        let e = Quintic::new(JointPoint { pos: f64::NAN, ..p }, p, 1.0).unwrap_err();
        assert!(e.to_string().contains("start.pos"), "{e}");
        let e = Quintic::with_limits(p, p, JointLimits::default(), 0.1).unwrap_err();
        assert!(e.to_string().contains("limits"), "{e}");
        let fast = JointPoint { vel: 2.0, ..p };
        let lim = JointLimits {
            max_acc: None,
            max_vel: Some(1.0),
        };
        let e = Quintic::with_limits(fast, p, lim, 0.1).unwrap_err();
        assert!(e.to_string().contains("max_vel"), "{e}");
        let e = JointTrajectory::with_limits(&[p], &[p, p], lim, 0.1).unwrap_err();
        assert!(e.to_string().contains("expected 1"), "{e}");
    }

    fn random_path(rng: &mut ChaCha8Rng, n: usize, joints: usize) -> Vec<Vec<f64>> {
        let mut q: Vec<f64> = (0..joints).map(|_| rng.random_range(-1.0..1.0)).collect();
        let mut pts = vec![q.clone()];
        for _ in 1..n {
            for v in &mut q {
                *v += rng.random_range(-0.3..0.3);
            }
            pts.push(q.clone());
        }
        pts
    }

    #[test]
    fn a_path_passes_its_waypoints_smoothly_within_the_limit() {
        let mut rng = ChaCha8Rng::seed_from_u64(5);
        for _ in 0..50 {
            let n = rng.random_range(2..8);
            let pts = random_path(&mut rng, n, 4);
            let amax = rng.random_range(1.0..8.0);
            let path = JointPath::through(&pts, amax, 0.05).unwrap();
            assert_eq!(path.segments.len(), n - 1);
            // Exactly on every waypoint, at rest at both ends.
            let mut t = 0.0;
            for (i, p) in pts.iter().enumerate() {
                let here = path.points_at(t);
                for (q, want) in here.iter().zip(p) {
                    assert!((q.pos - want).abs() < 1e-12, "waypoint {i}");
                }
                if i == 0 || i == n - 1 {
                    assert!(here
                        .iter()
                        .all(|q| q.vel.abs() < 1e-12 && q.acc.abs() < 1e-12));
                }
                if i + 1 < n {
                    t += path.segments[i].duration_s();
                }
            }
            // Speed and acceleration continuous where segments meet.
            let mut t0 = 0.0;
            for w in path.segments.windows(2) {
                t0 += w[0].duration_s();
                for (a, b) in w[0].joints.iter().zip(&w[1].joints) {
                    let (ea, sb) = (a.eval(a.duration_s), b.eval(0.0));
                    assert!((ea.vel - sb.vel).abs() < 1e-12 && (ea.acc - sb.acc).abs() < 1e-12);
                }
            }
            assert!(
                (t0 + path.segments.last().unwrap().duration_s() - path.duration_s()).abs() < 1e-9
            );
            // The limit holds (exact peaks, and sampled) and is reached.
            let peak = path.peak_abs_acc();
            assert!(
                peak <= amax * (1.0 + 1e-9) && peak >= amax * 0.999,
                "{peak} vs {amax}"
            );
            let d = path.duration_s();
            for k in 0..=2000 {
                let t = d * k as f64 / 2000.0;
                for q in path.points_at(t) {
                    assert!(q.acc.abs() <= amax * (1.0 + 1e-9));
                }
            }
        }
    }

    #[test]
    fn a_path_overshoots_its_waypoints_little() {
        // Joints that turn back, stop (a repeated waypoint) or change pace between waypoints
        // overshoot a segment's end positions by less than a quarter of the largest step of
        // that segment and its neighbours (measured: 0.18), and the positions are continuous
        // in value and slope across the segments' ends (finite differences of `positions_at`).
        let mut rng = ChaCha8Rng::seed_from_u64(9);
        let mut worst: f64 = 0.0;
        for _ in 0..200 {
            let n = rng.random_range(3..9);
            let mut pts = random_path(&mut rng, n, 3);
            let k = rng.random_range(1..n);
            pts[k] = pts[k - 1].clone();
            for p in pts.iter_mut().skip(1) {
                if rng.random_range(0.0..1.0) < 0.3 {
                    p[0] *= rng.random_range(0.01..5.0);
                }
            }
            let path = JointPath::through(&pts, 3.5, 0.05).unwrap();
            let mut t0 = 0.0;
            let mut out = [0.0; 3];
            for (i, seg) in path.segments.iter().enumerate() {
                let d = seg.duration_s();
                for m in 0..=200 {
                    path.positions_at(t0 + d * m as f64 / 200.0, &mut out);
                    for (j, q) in out.iter().enumerate() {
                        let (a, b) = (pts[i][j].min(pts[i + 1][j]), pts[i][j].max(pts[i + 1][j]));
                        // The largest step of this segment and its neighbours.
                        let step = (i.saturating_sub(1)..(i + 2).min(n - 1))
                            .map(|k| (pts[k + 1][j] - pts[k][j]).abs())
                            .fold(0.0, f64::max);
                        let over = (a - q).max(q - b).max(0.0);
                        worst = worst.max(over / step.max(1e-12));
                    }
                }
                t0 += d;
                if i + 1 < path.segments.len() {
                    let h = 1e-6;
                    let (mut l, mut c, mut r) = ([0.0; 3], [0.0; 3], [0.0; 3]);
                    path.positions_at(t0 - h, &mut l);
                    path.positions_at(t0, &mut c);
                    path.positions_at(t0 + h, &mut r);
                    for j in 0..3 {
                        let (sl, sr) = ((c[j] - l[j]) / h, (r[j] - c[j]) / h);
                        assert!(
                            (sl - sr).abs() < 1e-4 * (1.0 + sl.abs()),
                            "slope jumps at {t0}"
                        );
                    }
                }
            }
            // Past the end the path holds its last waypoint.
            path.positions_at(path.duration_s() + 1.0, &mut out);
            for (q, want) in out.iter().zip(&pts[n - 1]) {
                assert!((q - want).abs() < 1e-12);
            }
        }
        assert!(worst < 0.25, "overshoot {worst} of the neighbouring steps");
    }

    #[test]
    fn a_path_beats_stopping_at_every_waypoint() {
        // Five equal parts of one straight move: one rest-to-rest move per part takes
        // √5 as long as the whole move at once; the path takes little more than that.
        let pts: Vec<Vec<f64>> = (0..=5)
            .map(|i| vec![0.1 * i as f64, -0.05 * i as f64])
            .collect();
        let amax = 3.5;
        let path = JointPath::through(&pts, amax, 0.05).unwrap();
        let limits = JointLimits {
            max_acc: Some(amax),
            max_vel: None,
        };
        let part = |a: f64, b: f64| {
            Quintic::with_limits(JointPoint::at_rest(a), JointPoint::at_rest(b), limits, 0.05)
                .unwrap()
                .duration_s
        };
        let stops: f64 = (0..5)
            .map(|i| part(0.1 * i as f64, 0.1 * (i + 1) as f64))
            .sum();
        let once = part(0.0, 0.5);
        assert!(
            path.duration_s() < 0.6 * stops,
            "{} vs {stops}",
            path.duration_s()
        );
        assert!(path.duration_s() > 0.99 * once && path.duration_s() < 1.3 * once);
        // Two waypoints: the rest-to-rest quintic itself.
        let two = JointPath::through(&[vec![0.0, 0.0], vec![0.5, -0.25]], amax, 0.05).unwrap();
        assert!((two.duration_s() - once).abs() < 1e-9 * once);
    }

    #[test]
    fn a_bad_path_is_refused_by_name() {
        let e = JointPath::through(&[vec![0.0]], 1.0, 0.05).unwrap_err();
        assert!(e.to_string().contains("points"), "{e}");
        let e = JointPath::through(&[vec![0.0], vec![0.0, 1.0]], 1.0, 0.05).unwrap_err();
        assert!(e.to_string().contains("joints"), "{e}");
        let e = JointPath::through(&[vec![0.0], vec![f64::NAN]], 1.0, 0.05).unwrap_err();
        assert!(e.to_string().contains("finite"), "{e}");
        let e = JointPath::through(&[vec![], vec![]], 1.0, 0.05).unwrap_err();
        assert!(e.to_string().contains("joint"), "{e}");
        let e = JointPath::through(&[vec![0.0], vec![1.0]], 0.0, 0.05).unwrap_err();
        assert!(e.to_string().contains("max_acc"), "{e}");
        // Nothing to move: a hold of the shortest duration.
        let p = JointPath::through(&[vec![0.3], vec![0.3]], 1.0, 0.05).unwrap();
        assert!((p.duration_s() - 0.05).abs() < 1e-12);
    }
}
