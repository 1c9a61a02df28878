//! Static stability: centre of mass, support polygon and the static stability margin.
//!
//! The paper's gait keeps the robot statically stable: before a leg is lifted, the ground
//! projection of the centre of mass (COM) must lie inside the support polygon formed by the
//! contacts of the remaining legs. This module computes
//!
//! - the COM `c = Σ m_k p_k / Σ m_k` ([`center_of_mass`]);
//! - the support polygon, the convex hull of the contact points ([`convex_hull`],
//!   [`SupportPolygon`]);
//! - the static stability margin: the signed distance from the COM's ground projection to
//!   the polygon boundary, positive inside and negative outside ([`stability_margin`]), also
//!   over the contacts that remain once a leg is lifted ([`margin_without`]).
//!
//! This module has no equation numbers of its own in the paper; the energy model
//! (eqs. 3-8) is in [`crate::robot::energy`]. Lengths are in metres; points are `[x, y]` in the
//! horizontal plane.

use nalgebra::Vector3;

/// Points closer than this (m) are treated as one point by [`convex_hull`], and
/// [`SupportPolygon::contains`] accepts points this far outside the boundary.
pub const POINT_TOLERANCE: f64 = 1e-9;

/// Mass-weighted mean of `positions`: `Σ m_k p_k / Σ m_k`.
///
/// Pairs `masses[k]` with `positions[k]`; if the slices differ in length the extra entries
/// of the longer one are ignored. Never panics: when the total mass is 0 (including empty
/// input) the result is a vector of NaN.
pub fn center_of_mass(masses: &[f64], positions: &[Vector3<f64>]) -> Vector3<f64> {
    let (total, weighted) = masses.iter().zip(positions).fold(
        (0.0, Vector3::zeros()),
        |(m_sum, p_sum): (f64, Vector3<f64>), (&m, p)| (m_sum + m, p_sum + p * m),
    );
    if total == 0.0 {
        return Vector3::repeat(f64::NAN);
    }
    weighted / total
}

fn sub(a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    [a[0] - b[0], a[1] - b[1]]
}

fn norm(v: [f64; 2]) -> f64 {
    v[0].hypot(v[1])
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    norm(sub(a, b))
}

fn norm2(v: [f64; 2]) -> f64 {
    v[0] * v[0] + v[1] * v[1]
}

/// z component of `(a - o) × (b - o)`: > 0 when `o → a → b` turns counter-clockwise.
fn cross(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    let (u, v) = (sub(a, o), sub(b, o));
    u[0] * v[1] - u[1] * v[0]
}

/// True unless `o → a → b` is a strict counter-clockwise turn (collinear within a relative
/// angle of about 1e-12 counts as not a turn).
fn not_left_turn(o: [f64; 2], a: [f64; 2], b: [f64; 2]) -> bool {
    // c ≤ 1e-12·|a−o|·|b−o|, squared where both sides are positive: the planner asks this
    // thousands of times a step, and `hypot` was its largest single cost (perf).
    let c = cross(o, a, b);
    c <= 0.0 || c * c <= 1e-24 * norm2(sub(a, o)) * norm2(sub(b, o))
}

/// The point of the closed segment `a`–`b` nearest `p`.
fn nearest_on_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> [f64; 2] {
    let ab = sub(b, a);
    let len2 = norm2(ab);
    if len2 == 0.0 {
        return a;
    }
    let ap = sub(p, a);
    let t = ((ap[0] * ab[0] + ap[1] * ab[1]) / len2).clamp(0.0, 1.0);
    [a[0] + t * ab[0], a[1] + t * ab[1]]
}

/// Distance from `p` to the closed segment `a`–`b`.
fn dist_to_segment(p: [f64; 2], a: [f64; 2], b: [f64; 2]) -> f64 {
    dist(p, nearest_on_segment(p, a, b))
}

/// Convex hull of `points` by Andrew's monotone chain, counter-clockwise.
///
/// Points closer than [`POINT_TOLERANCE`] to an earlier kept point are dropped as
/// duplicates, non-finite points are ignored, and collinear points (on an edge, not a
/// corner) are removed. The hull starts at the point with the smallest x (then smallest y).
/// Returns 0, 1 or 2 points when the input has that few distinct points or is collinear
/// (2 = the segment's end points).
// Hand-written: no well-kept 2-D hull crate is available to this project, and the
// algorithm is short.
pub fn convex_hull(points: &[[f64; 2]]) -> Vec<[f64; 2]> {
    let mut pts: Vec<[f64; 2]> = Vec::with_capacity(points.len());
    let tol2 = POINT_TOLERANCE * POINT_TOLERANCE;
    for &p in points {
        if p.iter().all(|c| c.is_finite()) && !pts.iter().any(|&q| norm2(sub(p, q)) < tol2) {
            pts.push(p);
        }
    }
    pts.sort_by(|a, b| a[0].total_cmp(&b[0]).then(a[1].total_cmp(&b[1])));
    if pts.len() < 3 {
        return pts;
    }
    let mut hull: Vec<[f64; 2]> = Vec::with_capacity(2 * pts.len());
    // Lower chain, left to right.
    for &p in &pts {
        while hull.len() >= 2 && not_left_turn(hull[hull.len() - 2], hull[hull.len() - 1], p) {
            hull.pop();
        }
        hull.push(p);
    }
    // Upper chain, right to left.
    let lower_len = hull.len() + 1;
    for &p in pts.iter().rev().skip(1) {
        while hull.len() >= lower_len
            && not_left_turn(hull[hull.len() - 2], hull[hull.len() - 1], p)
        {
            hull.pop();
        }
        hull.push(p);
    }
    hull.pop(); // the first point again
    hull
}

/// The support polygon: the convex hull of the ground contacts, counter-clockwise.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SupportPolygon {
    /// Hull vertices, counter-clockwise, without repeats or collinear points (0, 1 or 2
    /// vertices for an empty, point or segment support).
    pub vertices: Vec<[f64; 2]>,
}

impl SupportPolygon {
    /// The convex hull ([`convex_hull`]) of the contact points' ground projections.
    pub fn from_contacts(contacts_xy: &[[f64; 2]]) -> Self {
        Self {
            vertices: convex_hull(contacts_xy),
        }
    }

    /// Static stability margin of `com_xy` (m): signed distance to the polygon boundary,
    /// positive inside, zero on the boundary, negative outside.
    ///
    /// A segment (2 vertices) or point (1 vertex) has no interior, so the margin is minus
    /// the distance to it (≤ 0); with no vertices it is `f64::NEG_INFINITY`. Assumes
    /// `vertices` is a counter-clockwise convex polygon, as built by
    /// [`from_contacts`](Self::from_contacts). A non-finite `com_xy` gives NaN.
    pub fn margin(&self, com_xy: [f64; 2]) -> f64 {
        let v = &self.vertices;
        match v.len() {
            0 => f64::NEG_INFINITY,
            1 => -dist(com_xy, v[0]),
            2 => -dist_to_segment(com_xy, v[0], v[1]),
            n => {
                let mut inside = true;
                // The nearest edge by squared distance, then one `hypot` for its distance.
                let (mut d2, mut nearest) = (f64::INFINITY, v[0]);
                for i in 0..n {
                    let (a, b) = (v[i], v[(i + 1) % n]);
                    if cross(a, b, com_xy) < 0.0 {
                        inside = false;
                    }
                    let q = nearest_on_segment(com_xy, a, b);
                    let e2 = norm2(sub(com_xy, q));
                    if e2 < d2 {
                        (d2, nearest) = (e2, q);
                    }
                }
                let d = dist(com_xy, nearest);
                if inside {
                    d
                } else {
                    -d
                }
            }
        }
    }

    /// Whether `p` lies in the closed polygon (its margin is at least
    /// `-POINT_TOLERANCE`); for a segment or point support, whether `p` lies on it.
    /// Always false for an empty support.
    pub fn contains(&self, p: [f64; 2]) -> bool {
        self.margin(p) >= -POINT_TOLERANCE
    }

    /// Area of the polygon (m², shoelace formula); 0 for fewer than 3 vertices.
    pub fn area(&self) -> f64 {
        let v = &self.vertices;
        if v.len() < 3 {
            return 0.0;
        }
        let twice: f64 = (0..v.len())
            .map(|i| {
                let (a, b) = (v[i], v[(i + 1) % v.len()]);
                a[0] * b[1] - b[0] * a[1]
            })
            .sum();
        0.5 * twice.abs()
    }
}

/// Static stability margin (m) of the COM's ground projection `com_xy` over the support
/// polygon of `contacts_xy`: the signed distance to the boundary of their convex hull,
/// positive inside, negative outside.
///
/// Degenerate supports: when the hull is a segment (2 points) or a single point there is
/// no interior, so the margin is minus the distance to the segment or point (≤ 0, and 0
/// exactly on it). With no contacts the margin is `f64::NEG_INFINITY`.
pub fn stability_margin(com_xy: [f64; 2], contacts_xy: &[[f64; 2]]) -> f64 {
    SupportPolygon::from_contacts(contacts_xy).margin(com_xy)
}

/// [`stability_margin`] over the contacts of every leg except `lifted_leg` (legs in the
/// order fl, fr, rl, rr): the margin the robot will have once that leg is lifted.
///
/// A `lifted_leg` of 4 or more lifts no leg, so all four legs' contacts are used.
pub fn margin_without(
    contacts_by_leg: &[Vec<[f64; 2]>; 4],
    lifted_leg: usize,
    com_xy: [f64; 2],
) -> f64 {
    let contacts: Vec<[f64; 2]> = contacts_by_leg
        .iter()
        .enumerate()
        .filter(|&(leg, _)| leg != lifted_leg)
        .flat_map(|(_, c)| c.iter().copied())
        .collect();
    stability_margin(com_xy, &contacts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_relative_eq;

    const SQUARE: [[f64; 2]; 4] = [[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]];

    #[test]
    fn unit_square_margins() {
        assert_relative_eq!(stability_margin([0.5, 0.5], &SQUARE), 0.5, epsilon = 1e-12);
        assert_relative_eq!(stability_margin([0.9, 0.5], &SQUARE), 0.1, epsilon = 1e-12);
        assert_relative_eq!(stability_margin([1.5, 0.5], &SQUARE), -0.5, epsilon = 1e-12);
        assert_relative_eq!(
            stability_margin([2.0, 2.0], &SQUARE),
            -std::f64::consts::SQRT_2,
            epsilon = 1e-12
        );
        assert_eq!(stability_margin([1.0, 0.3], &SQUARE), 0.0);
        // Contact order must not matter.
        let shuffled = [SQUARE[2], SQUARE[0], SQUARE[3], SQUARE[1]];
        assert_relative_eq!(
            stability_margin([0.9, 0.5], &shuffled),
            0.1,
            epsilon = 1e-12
        );
    }

    #[test]
    fn triangle_incentre() {
        // Right triangle with legs 4 and 3: inradius (3 + 4 - 5) / 2 = 1 at (1, 1).
        let tri = [[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]];
        assert_relative_eq!(stability_margin([1.0, 1.0], &tri), 1.0, epsilon = 1e-12);
        // Beyond the hypotenuse 3x + 4y = 12: (4, 3) is (12 + 12 - 12) / 5 = 2.4 outside.
        assert_relative_eq!(stability_margin([4.0, 3.0], &tri), -2.4, epsilon = 1e-12);
    }

    #[test]
    fn segment_support() {
        let seg = [[0.0, 0.0], [2.0, 0.0]];
        assert_eq!(stability_margin([1.0, 0.0], &seg), 0.0);
        assert_relative_eq!(stability_margin([1.0, 0.5], &seg), -0.5, epsilon = 1e-12);
        assert_relative_eq!(stability_margin([3.0, 0.0], &seg), -1.0, epsilon = 1e-12);
        // Collinear contacts collapse to the same segment.
        let seg3 = [[0.0, 0.0], [2.0, 0.0], [1.0, 0.0]];
        assert_relative_eq!(stability_margin([1.0, -0.5], &seg3), -0.5, epsilon = 1e-12);
    }

    #[test]
    fn point_and_empty_support() {
        assert_eq!(stability_margin([1.0, 1.0], &[[1.0, 1.0]]), 0.0);
        assert_relative_eq!(
            stability_margin([4.0, 5.0], &[[1.0, 1.0]]),
            -5.0,
            epsilon = 1e-12
        );
        assert_eq!(stability_margin([0.0, 0.0], &[]), f64::NEG_INFINITY);
        assert!(!SupportPolygon::from_contacts(&[]).contains([0.0, 0.0]));
    }

    #[test]
    fn hull_drops_collinear_and_duplicates_and_is_ccw() {
        let pts = [
            [1.0, 1.0],
            [0.5, 0.0], // on an edge
            [0.0, 0.0],
            [1.0, 0.0],
            [0.5, 0.5], // interior
            [1.0, 0.5], // on an edge
            [0.0, 1.0],
            [1.0, 1.0],           // exact duplicate
            [1e-10, 1.0 + 1e-10], // near duplicate
            [0.0, 0.25],          // on an edge
        ];
        let hull = convex_hull(&pts);
        assert_eq!(hull, vec![[0.0, 0.0], [1.0, 0.0], [1.0, 1.0], [0.0, 1.0]]);
        for i in 0..hull.len() {
            let (a, b, c) = (hull[i], hull[(i + 1) % 4], hull[(i + 2) % 4]);
            assert!(cross(a, b, c) > 0.0, "not a strict CCW turn at {i}");
        }
        let poly = SupportPolygon::from_contacts(&pts);
        assert_relative_eq!(poly.area(), 1.0, epsilon = 1e-12);
        assert!(poly.contains([0.5, 0.5]) && poly.contains([1.0, 0.5]));
        assert!(!poly.contains([1.1, 0.5]));
        // All collinear: the two end points; NaN points are ignored.
        let line = convex_hull(&[[2.0, 2.0], [0.0, 0.0], [1.0, 1.0], [f64::NAN, 0.0]]);
        assert_eq!(line, vec![[0.0, 0.0], [2.0, 2.0]]);
        assert_eq!(convex_hull(&[[3.0, 1.0], [3.0, 1.0]]), vec![[3.0, 1.0]]);
        assert!(convex_hull(&[]).is_empty());
    }

    #[test]
    fn triangle_area() {
        let poly = SupportPolygon::from_contacts(&[[0.0, 0.0], [4.0, 0.0], [0.0, 3.0]]);
        assert_relative_eq!(poly.area(), 6.0, epsilon = 1e-12);
        assert_eq!(
            SupportPolygon::from_contacts(&[[0.0, 0.0], [1.0, 0.0]]).area(),
            0.0
        );
    }

    #[test]
    fn com_of_two_masses() {
        let c = center_of_mass(
            &[1.0, 3.0],
            &[Vector3::new(0.0, 0.0, 0.0), Vector3::new(4.0, 2.0, -8.0)],
        );
        assert_relative_eq!(c, Vector3::new(3.0, 1.5, -6.0), epsilon = 1e-12);
        assert!(center_of_mass(&[0.0], &[Vector3::new(1.0, 2.0, 3.0)])
            .iter()
            .all(|x| x.is_nan()));
        assert!(center_of_mass(&[], &[]).iter().all(|x| x.is_nan()));
    }

    #[test]
    fn margin_without_a_leg() {
        // fl, fr, rl, rr on a 4 m x 2 m rectangle; fl has a second contact on the front edge.
        let legs: [Vec<[f64; 2]>; 4] = [
            vec![[2.0, 1.0], [2.0, 0.5]],
            vec![[2.0, -1.0]],
            vec![[-2.0, 1.0]],
            vec![[-2.0, -1.0]],
        ];
        let com = [-0.5, -0.2];
        // All four legs: nearest edge is y = -1, 0.8 away.
        assert_relative_eq!(margin_without(&legs, 4, com), 0.8, epsilon = 1e-12);
        // Lift fl: triangle fr, rl, rr; the diagonal fr-rl is the line x + 2y = 0 and the
        // COM is on the rr side at |-0.5 - 0.4| / √5 from it (closer than 0.8 and 1.5).
        let d = 0.9 / 5f64.sqrt();
        assert_relative_eq!(margin_without(&legs, 0, com), d, epsilon = 1e-12);
        // Lift rr: triangle fl, fr, rl; the COM is outside, beyond the same diagonal.
        assert_relative_eq!(margin_without(&legs, 3, com), -d, epsilon = 1e-12);
        // Lift fr: fl's second contact (2, 0.5) lies outside triangle fl-rl-rr, so the
        // support is the quadrilateral (2, 1), (2, 0.5), (-2, -1), (-2, 1). Its edge from
        // (2, 0.5) to (-2, -1) has normal (1.5, -4) / √18.25; the COM is
        // |1.5 (-0.5 - 2) - 4 (-0.2 - 0.5)| / √18.25 = 0.95 / √18.25 inside it, closer than
        // the other edges (1.2, 1.5 and 2.5 away).
        assert_relative_eq!(
            margin_without(&legs, 1, com),
            0.95 / 18.25f64.sqrt(),
            epsilon = 1e-12
        );
    }
}
