//! Triangle geometry: closest points, ray hits, and pseudo-normals for signs.

use std::collections::HashMap;

use glam::Vec3;

/// The closest point of triangle `abc` to `p`, and its barycentric weights.
#[must_use]
pub fn closest_point_on_triangle(p: Vec3, a: Vec3, b: Vec3, c: Vec3) -> (Vec3, Vec3) {
    // Voronoi-region walk over the triangle's vertices, edges and face.
    let ab = b - a;
    let ac = c - a;
    let ap = p - a;
    let d1 = ab.dot(ap);
    let d2 = ac.dot(ap);
    if d1 <= 0.0 && d2 <= 0.0 {
        return (a, Vec3::X);
    }
    let bp = p - b;
    let d3 = ab.dot(bp);
    let d4 = ac.dot(bp);
    if d3 >= 0.0 && d4 <= d3 {
        return (b, Vec3::Y);
    }
    let vc = d1 * d4 - d3 * d2;
    if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
        let v = d1 / (d1 - d3);
        return (a + ab * v, Vec3::new(1.0 - v, v, 0.0));
    }
    let cp = p - c;
    let d5 = ab.dot(cp);
    let d6 = ac.dot(cp);
    if d6 >= 0.0 && d5 <= d6 {
        return (c, Vec3::Z);
    }
    let vb = d5 * d2 - d1 * d6;
    if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
        let w = d2 / (d2 - d6);
        return (a + ac * w, Vec3::new(1.0 - w, 0.0, w));
    }
    let va = d3 * d6 - d5 * d4;
    if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
        let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
        return (b + (c - b) * w, Vec3::new(0.0, 1.0 - w, w));
    }
    let denom = va + vb + vc;
    if denom.abs() < f32::MIN_POSITIVE {
        // Degenerate triangle: fall back to its nearest corner.
        let corners = [(a, Vec3::X), (b, Vec3::Y), (c, Vec3::Z)];
        return corners
            .into_iter()
            .min_by(|x, y| (x.0 - p).length_squared().total_cmp(&(y.0 - p).length_squared()))
            .unwrap_or((a, Vec3::X));
    }
    let v = vb / denom;
    let w = vc / denom;
    (a + ab * v + ac * w, Vec3::new(1.0 - v - w, v, w))
}

/// Distance along the ray `origin + t·dir` to triangle `abc`, both faces, if hit with `t > 0`.
#[must_use]
pub fn ray_triangle(origin: Vec3, dir: Vec3, a: Vec3, b: Vec3, c: Vec3) -> Option<f32> {
    let e1 = b - a;
    let e2 = c - a;
    let h = dir.cross(e2);
    let det = e1.dot(h);
    if det.abs() < 1e-12 {
        return None;
    }
    let f = 1.0 / det;
    let s = origin - a;
    let u = f * s.dot(h);
    if !(0.0..=1.0).contains(&u) {
        return None;
    }
    let q = s.cross(e1);
    let v = f * dir.dot(q);
    if v < 0.0 || u + v > 1.0 {
        return None;
    }
    let t = f * e2.dot(q);
    (t > 0.0).then_some(t)
}

/// Angle-weighted pseudo-normals of a triangle mesh (Bærentzen and Aanæs):
/// the sign of `(p - closest) · n` tells inside from outside, with `n` the
/// normal of the face, edge or vertex the closest point lies on.
#[derive(Debug, Clone)]
pub struct PseudoNormals {
    face: Vec<Vec3>,
    vertex: Vec<Vec3>,
    edge: HashMap<(u32, u32), Vec3>,
}

impl PseudoNormals {
    /// Normals of a mesh whose triangle indices are all below `positions.len()`.
    #[must_use]
    pub fn new(positions: &[Vec3], triangles: &[[u32; 3]]) -> Self {
        let mut face = Vec::with_capacity(triangles.len());
        let mut vertex = vec![Vec3::ZERO; positions.len()];
        let mut edge: HashMap<(u32, u32), Vec3> = HashMap::with_capacity(triangles.len() * 3 / 2);
        for tri in triangles {
            let p = tri.map(|i| positions[i as usize]);
            let n = (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero();
            face.push(n);
            for k in 0..3 {
                let (i, j, l) = (tri[k], tri[(k + 1) % 3], tri[(k + 2) % 3]);
                let pi = positions[i as usize];
                let u = (positions[j as usize] - pi).normalize_or_zero();
                let v = (positions[l as usize] - pi).normalize_or_zero();
                let angle = u.dot(v).clamp(-1.0, 1.0).acos();
                vertex[i as usize] += n * angle;
                *edge.entry((i.min(j), i.max(j))).or_default() += n;
            }
        }
        Self { face, vertex, edge }
    }

    /// The pseudo-normal at a point of triangle `t` with weights `bary`.
    #[must_use]
    pub fn at(&self, triangles: &[[u32; 3]], t: u32, bary: Vec3) -> Vec3 {
        let Some(tri) = triangles.get(t as usize) else {
            return Vec3::ZERO;
        };
        const EPS: f32 = 1e-5;
        let on: Vec<usize> = (0..3).filter(|&k| bary[k] > EPS).collect();
        match on.as_slice() {
            [k] => self.vertex.get(tri[*k] as usize).copied().unwrap_or_default(),
            [k, l] => {
                let (i, j) = (tri[*k], tri[*l]);
                self.edge.get(&(i.min(j), i.max(j))).copied().unwrap_or_default()
            }
            _ => self.face.get(t as usize).copied().unwrap_or_default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn closest_point_regions() {
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        let (p, w) = closest_point_on_triangle(Vec3::new(0.2, 0.2, 1.0), a, b, c);
        assert!((p - Vec3::new(0.2, 0.2, 0.0)).length() < 1e-6);
        assert!((w - Vec3::new(0.6, 0.2, 0.2)).length() < 1e-6);
        let (p, w) = closest_point_on_triangle(Vec3::new(-1.0, -1.0, 0.0), a, b, c);
        assert_eq!((p, w), (a, Vec3::X));
        let (p, _) = closest_point_on_triangle(Vec3::new(1.0, 1.0, 0.0), a, b, c);
        assert!((p - Vec3::new(0.5, 0.5, 0.0)).length() < 1e-6);
    }

    #[test]
    fn rays_hit_from_both_sides() {
        let (a, b, c) = (Vec3::ZERO, Vec3::X, Vec3::Y);
        let o = Vec3::new(0.2, 0.2, 1.0);
        assert!((ray_triangle(o, -Vec3::Z, a, b, c).unwrap() - 1.0).abs() < 1e-6);
        assert!(ray_triangle(o, Vec3::Z, a, b, c).is_none());
        let o = Vec3::new(0.2, 0.2, -2.0);
        assert!((ray_triangle(o, Vec3::Z, a, b, c).unwrap() - 2.0).abs() < 1e-6);
    }
}
