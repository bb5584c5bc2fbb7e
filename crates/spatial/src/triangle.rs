//! Exact closest point on one triangle (Ericson, *Real-Time Collision Detection*, 5.1.5).
//!
//! The region tests follow Ericson. Two changes make it robust on bad input:
//! zero-area triangles are answered as the union of their three edges (which is
//! what such a triangle is), and the edge-region tests and face weights use the
//! triple products `n · (bp × cp)` rather than Ericson's equivalent differences
//! of dot products, which cancel catastrophically on sliver triangles and then
//! snap points to the wrong edge.

use glam::{Vec3, Vec3A};

/// A triangle is treated as a segment set when sin² of its corner angle at `a`
/// is below this (sin θ < 1e-6): its area is then under the f32 noise of its edges.
const DEGENERATE_SIN2: f32 = 1e-12;

/// The closest point of a triangle to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrianglePoint {
    /// The closest point on the triangle.
    pub point: Vec3,
    /// Its weights on the corners `a`, `b`, `c`: non-negative, summing to one,
    /// `a * w.x + b * w.y + c * w.z == point` up to rounding.
    pub barycentric: Vec3,
}

/// The point of triangle `abc` (filled, both faces) closest to `p`.
///
/// Exact up to f32 rounding for any triangle, including zero-area ones
/// (collinear corners, repeated corners, all three corners equal), as long as
/// edge lengths and the distance to `p` stay below about 1e9: the region tests
/// multiply four of them, which must not overflow f32.
#[must_use]
pub fn closest_point_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> TrianglePoint {
    let (point, barycentric) = closest_point_a(p.into(), a.into(), b.into(), c.into());
    TrianglePoint {
        point: point.into(),
        barycentric: barycentric.into(),
    }
}

/// [`closest_point_on_triangle`] on SIMD vectors: returns (point, barycentric).
#[inline]
pub(crate) fn closest_point_a(p: Vec3A, a: Vec3A, b: Vec3A, c: Vec3A) -> (Vec3A, Vec3A) {
    let ab = b - a;
    let ac = c - a;
    let n = ab.cross(ac);
    let nn = n.length_squared();
    let ab2 = ab.length_squared();
    let ac2 = ac.length_squared();
    if nn.is_nan() || nn <= DEGENERATE_SIN2 * ab2 * ac2 {
        return closest_on_edges(p, a, b, c);
    }
    closest_point_regions(p, a, b, c, n, nn)
}

/// Like [`closest_point_a`], but `None` when the triangle's plane alone puts it
/// farther from `p` than `sqrt(bound_d2)`: a cheap rejection for a search that
/// already has a candidate at that distance.
#[inline]
pub(crate) fn closest_point_within(
    p: Vec3A,
    a: Vec3A,
    b: Vec3A,
    c: Vec3A,
    bound_d2: f32,
) -> Option<(Vec3A, Vec3A)> {
    let ab = b - a;
    let ac = c - a;
    let n = ab.cross(ac);
    let nn = n.length_squared();
    let ab2 = ab.length_squared();
    let ac2 = ac.length_squared();
    if nn.is_nan() || nn <= DEGENERATE_SIN2 * ab2 * ac2 {
        return Some(closest_on_edges(p, a, b, c));
    }
    // Distance to the plane is a lower bound of the distance to the triangle.
    // The computed normal's direction is off by about eps / sin(angle), so
    // only trust it on triangles that are not slivers, and with a margin.
    let h = n.dot(p - a);
    if nn > PLANE_BOUND_SIN2 * ab2 * ac2 && h * h > bound_d2 * nn * PLANE_BOUND_MARGIN {
        return None;
    }
    Some(closest_point_regions(p, a, b, c, n, nn))
}

/// The plane rejection is used only when sin² of the corner angle exceeds this.
const PLANE_BOUND_SIN2: f32 = 1e-6;
/// Slack on the squared plane distance, far above its rounding error there.
const PLANE_BOUND_MARGIN: f32 = 1.001;

/// Ericson's region tests for a triangle that is not degenerate;
/// `n = (b - a) × (c - a)`, `nn = |n|²`.
#[inline(always)]
fn closest_point_regions(
    p: Vec3A,
    a: Vec3A,
    b: Vec3A,
    c: Vec3A,
    n: Vec3A,
    nn: f32,
) -> (Vec3A, Vec3A) {
    let ab = b - a;
    let ac = c - a;
    let ab2 = ab.length_squared();
    let ac2 = ac.length_squared();

    // Vertex region A.
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Vec3A::X);
    }
    // Vertex region B.
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Vec3A::Y);
    }
    // Edge region AB.
    let vc = n.dot(ap.cross(bp));
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let t = (d1 / ab2).clamp(0.0, 1.0);
        return (a + ab * t, Vec3A::new(1.0 - t, t, 0.0));
    }
    // Vertex region C.
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Vec3A::Z);
    }
    // Edge region AC.
    let vb = n.dot(cp.cross(ap));
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let t = (d2 / ac2).clamp(0.0, 1.0);
        return (a + ac * t, Vec3A::new(1.0 - t, 0.0, t));
    }
    // Edge region BC.
    let va = n.dot(bp.cross(cp));
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let bc = c - b;
        let t = (bc.dot(bp) / bc.length_squared()).clamp(0.0, 1.0);
        if t.is_finite() {
            return (b + bc * t, Vec3A::new(0.0, 1.0 - t, t));
        }
        return closest_on_edges(p, a, b, c);
    }

    // Face region: p projects inside. vb and vc are the areas of (a, q, c) and
    // (a, b, q) times 2|n|, q being p's projection (p - q is parallel to n, so
    // p gives the same triple products), and nn the whole triangle's.
    let inv_nn = 1.0 / nn;
    let mut v = vb * inv_nn;
    let mut w = vc * inv_nn;
    // Rounding near an edge can push a weight a hair outside [0, 1].
    v = v.max(0.0);
    w = w.max(0.0);
    let vw = v + w;
    if vw > 1.0 {
        v /= vw;
        w /= vw;
    }
    (a + ab * v + ac * w, Vec3A::new(1.0 - v - w, v, w))
}

/// Closest point on the three edges of `abc`; exact for a zero-area triangle.
fn closest_on_edges(p: Vec3A, a: Vec3A, b: Vec3A, c: Vec3A) -> (Vec3A, Vec3A) {
    let (q_ab, t_ab) = closest_on_segment(p, a, b);
    let (q_bc, t_bc) = closest_on_segment(p, b, c);
    let (q_ca, t_ca) = closest_on_segment(p, c, a);
    let d_ab = p.distance_squared(q_ab);
    let d_bc = p.distance_squared(q_bc);
    let d_ca = p.distance_squared(q_ca);
    if d_ab <= d_bc && d_ab <= d_ca {
        (q_ab, Vec3A::new(1.0 - t_ab, t_ab, 0.0))
    } else if d_bc <= d_ca {
        (q_bc, Vec3A::new(0.0, 1.0 - t_bc, t_bc))
    } else {
        (q_ca, Vec3A::new(t_ca, 0.0, 1.0 - t_ca))
    }
}

/// Closest point on segment `s0 s1` and its parameter `t` (point = s0 + t (s1 - s0)).
fn closest_on_segment(p: Vec3A, s0: Vec3A, s1: Vec3A) -> (Vec3A, f32) {
    let d = s1 - s0;
    let dd = d.length_squared();
    let t = if dd > 0.0 {
        ((p - s0).dot(d) / dd).clamp(0.0, 1.0)
    } else {
        0.0
    };
    (s0 + d * t, t)
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::vec3;

    fn check(p: Vec3, a: Vec3, b: Vec3, c: Vec3, expected: Vec3) {
        let hit = closest_point_on_triangle(p, a, b, c);
        assert!(
            hit.point.distance(expected) < 1e-5,
            "p {p}: got {} expected {expected}",
            hit.point
        );
        let w = hit.barycentric;
        assert!((w.x + w.y + w.z - 1.0).abs() < 1e-6);
        assert!(w.min_element() >= 0.0);
        assert!((a * w.x + b * w.y + c * w.z).distance(hit.point) < 1e-5);
    }

    #[test]
    fn every_voronoi_region_of_a_right_triangle() {
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        check(vec3(-1.0, -1.0, 0.3), a, b, c, a);
        check(vec3(2.0, -0.5, -1.0), a, b, c, b);
        check(vec3(-0.5, 2.0, 0.0), a, b, c, c);
        check(vec3(0.5, -1.0, 2.0), a, b, c, vec3(0.5, 0.0, 0.0));
        check(vec3(-1.0, 0.25, 2.0), a, b, c, vec3(0.0, 0.25, 0.0));
        check(vec3(1.0, 1.0, 0.5), a, b, c, vec3(0.5, 0.5, 0.0));
        check(vec3(0.2, 0.3, -4.0), a, b, c, vec3(0.2, 0.3, 0.0));
        check(vec3(0.2, 0.3, 4.0), a, b, c, vec3(0.2, 0.3, 0.0));
    }

    #[test]
    fn face_weights_reproduce_the_projection() {
        let (a, b, c) = (
            vec3(1.0, 0.0, 0.0),
            vec3(0.0, 2.0, 0.0),
            vec3(0.0, 0.0, 3.0),
        );
        let hit = closest_point_on_triangle(vec3(1.0, 1.0, 1.0), a, b, c);
        let w = hit.barycentric;
        assert!(w.min_element() > 0.0, "interior point expected, got {w}");
        let n = (b - a).cross(c - a).normalize();
        // The offset from the surface point to the query is along the normal.
        let offset = vec3(1.0, 1.0, 1.0) - hit.point;
        assert!(offset.cross(n).length() < 1e-5);
    }

    #[test]
    fn collinear_triangle_is_its_longest_segment() {
        let (a, b, c) = (Vec3::ZERO, vec3(2.0, 0.0, 0.0), vec3(1.0, 0.0, 0.0));
        check(vec3(1.5, 1.0, 0.0), a, b, c, vec3(1.5, 0.0, 0.0));
        check(vec3(3.0, 1.0, 0.0), a, b, c, b);
        check(vec3(-3.0, 0.0, 1.0), a, b, c, a);
    }

    #[test]
    fn repeated_corners() {
        let a = vec3(1.0, 2.0, 3.0);
        check(Vec3::ZERO, a, a, a, a);
        let b = vec3(2.0, 2.0, 3.0);
        check(vec3(1.5, 5.0, 3.0), a, a, b, vec3(1.5, 2.0, 3.0));
        check(vec3(1.5, 5.0, 3.0), a, b, b, vec3(1.5, 2.0, 3.0));
        check(vec3(1.5, 5.0, 3.0), b, a, a, vec3(1.5, 2.0, 3.0));
    }

    #[test]
    fn sliver_triangle_stays_on_the_triangle() {
        let (a, b, c) = (Vec3::ZERO, vec3(1.0, 0.0, 0.0), vec3(0.5, 1e-4, 0.0));
        check(vec3(0.5, 0.5e-4, 1.0), a, b, c, vec3(0.5, 0.5e-4, 0.0));
        check(vec3(0.3, -1.0, 0.0), a, b, c, vec3(0.3, 0.0, 0.0));
    }

    #[test]
    fn plane_rejection_never_drops_a_nearer_triangle() {
        let mut state = 0x2545_f491_u32;
        let mut r = move || {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            state as f32 / u32::MAX as f32 * 2.0 - 1.0
        };
        let mut rejected = 0;
        for i in 0..20_000 {
            let a = Vec3A::new(r(), r(), r()) * 5.0;
            let b = a + Vec3A::new(r(), r(), r());
            // Every other triangle a sliver of random thinness down to f32 noise.
            let thinness = 10f32.powf(-7.0 * (r() * 0.5 + 0.5));
            let c = if i % 2 == 0 {
                a + Vec3A::new(r(), r(), r())
            } else {
                a.lerp(b, r() * 0.5 + 0.5) + Vec3A::new(r(), r(), r()) * thinness
            };
            let p = Vec3A::new(r(), r(), r()) * 6.0;
            let (q, w) = closest_point_a(p, a, b, c);
            let d2 = p.distance_squared(q);
            for factor in [0.25, 0.9, 0.999, 1.0, 1.001, 4.0] {
                match closest_point_within(p, a, b, c, d2 * factor) {
                    None => {
                        assert!(factor < 1.0, "rejected at {factor} x its own distance");
                        rejected += 1;
                    }
                    Some(hit) => assert_eq!(hit, (q, w)),
                }
            }
        }
        // The rejection does fire (else it would be pointless).
        assert!(rejected > 1000, "only {rejected} rejections");
    }
}
