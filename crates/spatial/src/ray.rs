//! Ray casts against triangles.

use glam::{Vec3, Vec3A};

/// The nearest intersection of a ray with a surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RayHit {
    /// The hit point, `origin + direction * t`, evaluated on the triangle.
    pub point: Vec3,
    /// The triangle hit, as an index into the mesh's triangles.
    pub triangle: u32,
    /// Weights of the hit point on that triangle's corners (they sum to one).
    pub barycentric: Vec3,
    /// Ray parameter of the hit, in units of the direction's length.
    pub t: f32,
}

/// Intersection of the ray `origin + direction * t`, `0 <= t <= max_t`, with
/// triangle `abc` from either side (Möller–Trumbore). Returns `(t, barycentric)`.
///
/// A ray in the triangle's plane and a zero-area triangle are misses.
#[must_use]
pub fn intersect_ray_triangle(
    origin: Vec3,
    direction: Vec3,
    max_t: f32,
    a: Vec3,
    b: Vec3,
    c: Vec3,
) -> Option<(f32, Vec3)> {
    intersect_a(
        origin.into(),
        direction.into(),
        max_t,
        a.into(),
        b.into(),
        c.into(),
    )
    .map(|(t, w)| (t, w.into()))
}

#[inline]
pub(crate) fn intersect_a(
    origin: Vec3A,
    direction: Vec3A,
    max_t: f32,
    a: Vec3A,
    b: Vec3A,
    c: Vec3A,
) -> Option<(f32, Vec3A)> {
    let ab = b - a;
    let ac = c - a;
    let pvec = direction.cross(ac);
    let det = ab.dot(pvec);
    if det == 0.0 || det.is_nan() {
        return None;
    }
    let inv_det = 1.0 / det;
    let tvec = origin - a;
    let u = tvec.dot(pvec) * inv_det;
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let qvec = tvec.cross(ab);
    let v = direction.dot(qvec) * inv_det;
    if !(v >= 0.0 && u + v <= 1.0) {
        return None;
    }
    let t = ac.dot(qvec) * inv_det;
    if !(t >= 0.0 && t <= max_t) {
        return None;
    }
    Some((t, Vec3A::new(1.0 - u - v, u, v)))
}

/// Whether a ray is usable: finite origin, finite non-zero direction, `max_t >= 0`.
pub(crate) fn ray_is_valid(origin: Vec3, direction: Vec3, max_t: f32) -> bool {
    origin.is_finite() && direction.is_finite() && direction != Vec3::ZERO && max_t >= 0.0
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::vec3;

    #[test]
    fn hits_both_faces_with_barycentrics() {
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        let (t, w) = intersect_ray_triangle(vec3(0.25, 0.5, 2.0), -Vec3::Z, 10.0, a, b, c).unwrap();
        assert!((t - 2.0).abs() < 1e-6);
        assert!((w - vec3(0.25, 0.25, 0.5)).length() < 1e-6);
        let (t, _) =
            intersect_ray_triangle(vec3(0.25, 0.5, -3.0), Vec3::Z * 2.0, 10.0, a, b, c).unwrap();
        assert!((t - 1.5).abs() < 1e-6);
    }

    #[test]
    fn misses() {
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        // Outside the triangle.
        assert!(intersect_ray_triangle(vec3(0.9, 0.9, 1.0), -Vec3::Z, 10.0, a, b, c).is_none());
        // Behind the origin.
        assert!(intersect_ray_triangle(vec3(0.2, 0.2, 1.0), Vec3::Z, 10.0, a, b, c).is_none());
        // Beyond max_t.
        assert!(intersect_ray_triangle(vec3(0.2, 0.2, 1.0), -Vec3::Z, 0.5, a, b, c).is_none());
        // In the plane.
        assert!(intersect_ray_triangle(vec3(-1.0, 0.2, 0.0), Vec3::X, 10.0, a, b, c).is_none());
        // Zero-area triangle.
        assert!(intersect_ray_triangle(vec3(0.5, 0.0, 1.0), -Vec3::Z, 10.0, a, b, b).is_none());
    }
}
