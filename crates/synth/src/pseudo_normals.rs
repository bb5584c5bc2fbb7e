//! Angle-weighted pseudo-normals, which give the sign of a distance to a mesh.

use std::collections::HashMap;

use glam::Vec3;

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
            [k] => self
                .vertex
                .get(tri[*k] as usize)
                .copied()
                .unwrap_or_default(),
            [k, l] => {
                let (i, j) = (tri[*k], tri[*l]);
                self.edge
                    .get(&(i.min(j), i.max(j)))
                    .copied()
                    .unwrap_or_default()
            }
            _ => self.face.get(t as usize).copied().unwrap_or_default(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cube_corner_normal_points_outward_diagonally() {
        let p: Vec<Vec3> = (0..8)
            .map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32))
            .collect();
        let t = vec![
            [0, 2, 1],
            [1, 2, 3],
            [4, 5, 6],
            [5, 7, 6],
            [0, 1, 4],
            [1, 5, 4],
            [2, 6, 3],
            [3, 6, 7],
            [0, 4, 2],
            [2, 4, 6],
            [1, 3, 5],
            [3, 7, 5],
        ];
        let n = PseudoNormals::new(&p, &t);
        // Corner 7 = (1,1,1) is the third corner of triangle 3 ([5, 7, 6]).
        let corner = n.at(&t, 3, Vec3::new(0.0, 1.0, 0.0)).normalize();
        assert!((corner - Vec3::ONE.normalize()).length() < 1e-5, "{corner}");
        let face = n.at(&t, 2, Vec3::splat(1.0 / 3.0));
        assert!((face - Vec3::Z).length() < 1e-6, "{face}");
    }
}
