//! Closest point on a triangle in f64, for settling near ties and for the
//! final answer of a query.
//!
//! The BVH walk runs in f32, where a closest point is off by a few ulps of the
//! coordinates: large next to the small distances of a tracked point. The
//! published predictor amplifies any such difference from frame to frame, so
//! two correct implementations would drift apart. Recomputing the winner (and
//! any near tie) here makes the answer the exact one, rounded once to f32.

use glam::DVec3;

/// The point of triangle `abc` closest to `p`, and its barycentric weights.
/// Zero-area triangles are answered as their three edges.
pub(crate) fn closest_point_f64(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> (DVec3, DVec3) {
    let ab = b - a;
    let ac = c - a;
    let n = ab.cross(ac);
    let nn = n.length_squared();
    if nn.is_nan() || nn <= 1e-24 * ab.length_squared() * ac.length_squared() {
        return closest_on_edges(p, a, b, c);
    }
    let ap = p - a;
    let (d1, d2) = (ab.dot(ap), ac.dot(ap));
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, DVec3::X);
    }
    let bp = p - b;
    let (d3, d4) = (ab.dot(bp), ac.dot(bp));
    if d3 >= 0.0 && d4 <= d3 {
        return (b, DVec3::Y);
    }
    let vc = n.dot(ap.cross(bp));
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let t = (d1 / ab.length_squared()).clamp(0.0, 1.0);
        return (a + ab * t, DVec3::new(1.0 - t, t, 0.0));
    }
    let cp = p - c;
    let (d5, d6) = (ab.dot(cp), ac.dot(cp));
    if d6 >= 0.0 && d5 <= d6 {
        return (c, DVec3::Z);
    }
    let vb = n.dot(cp.cross(ap));
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let t = (d2 / ac.length_squared()).clamp(0.0, 1.0);
        return (a + ac * t, DVec3::new(1.0 - t, 0.0, t));
    }
    let va = n.dot(bp.cross(cp));
    if va <= 0.0 && d4 - d3 >= 0.0 && d5 - d6 >= 0.0 {
        let bc = c - b;
        let t = (bc.dot(bp) / bc.length_squared()).clamp(0.0, 1.0);
        return (b + bc * t, DVec3::new(0.0, 1.0 - t, t));
    }
    let v = (vb / nn).max(0.0);
    let w = (vc / nn).max(0.0);
    let (v, w) = if v + w > 1.0 {
        (v / (v + w), w / (v + w))
    } else {
        (v, w)
    };
    (a + ab * v + ac * w, DVec3::new(1.0 - v - w, v, w))
}

fn closest_on_edges(p: DVec3, a: DVec3, b: DVec3, c: DVec3) -> (DVec3, DVec3) {
    let on = |s0: DVec3, s1: DVec3| {
        let d = s1 - s0;
        let dd = d.length_squared();
        let t = if dd > 0.0 {
            ((p - s0).dot(d) / dd).clamp(0.0, 1.0)
        } else {
            0.0
        };
        (s0 + d * t, t)
    };
    let (q_ab, t_ab) = on(a, b);
    let (q_bc, t_bc) = on(b, c);
    let (q_ca, t_ca) = on(c, a);
    let (d_ab, d_bc, d_ca) = (
        p.distance_squared(q_ab),
        p.distance_squared(q_bc),
        p.distance_squared(q_ca),
    );
    if d_ab <= d_bc && d_ab <= d_ca {
        (q_ab, DVec3::new(1.0 - t_ab, t_ab, 0.0))
    } else if d_bc <= d_ca {
        (q_bc, DVec3::new(0.0, 1.0 - t_bc, t_bc))
    } else {
        (q_ca, DVec3::new(t_ca, 0.0, 1.0 - t_ca))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{Vec3, Vec3A};

    #[test]
    fn agrees_with_the_f32_version_within_its_rounding() {
        let tris = [
            [Vec3::ZERO, Vec3::X, Vec3::Y],
            [
                Vec3::new(1.0, 0.0, 0.0),
                Vec3::new(0.0, 2.0, 0.0),
                Vec3::new(0.0, 0.0, 3.0),
            ],
            [
                Vec3::ZERO,
                Vec3::new(2.0, 0.0, 0.0),
                Vec3::new(1.0, 0.0, 0.0),
            ],
            [Vec3::ONE, Vec3::ONE, Vec3::ONE],
        ];
        let queries = [
            Vec3::new(-1.0, -1.0, 0.3),
            Vec3::new(2.0, -0.5, -1.0),
            Vec3::new(0.2, 0.3, 4.0),
            Vec3::new(1.0, 1.0, 1.0),
            Vec3::new(0.5, 2.0, -0.2),
        ];
        for [a, b, c] in tris {
            for p in queries {
                let (q32, _) =
                    crate::triangle::closest_point_a(p.into(), a.into(), b.into(), c.into());
                let (q64, w) = closest_point_f64(p.into(), a.into(), b.into(), c.into());
                assert!(
                    Vec3A::from(q64.as_vec3()).distance(q32) < 1e-5,
                    "{p} on {a} {b} {c}"
                );
                assert!((w.x + w.y + w.z - 1.0).abs() < 1e-12);
                let back = DVec3::from(a) * w.x + DVec3::from(b) * w.y + DVec3::from(c) * w.z;
                assert!(back.distance(q64) < 1e-12);
            }
        }
    }
}
