//! The index that scans every triangle: the oracle the BVH is tested against, and its baseline.

use glam::{DVec3, Vec3, Vec3A};

use crate::exact::closest_point_f64;
use crate::ray::{intersect_a, ray_is_valid};
use crate::validate::validate_mesh;
use crate::{RayHit, SpatialError, SurfaceHit, SurfaceQuery};

/// A mesh answered by scanning all of its triangles: O(n) per query, no build cost.
#[derive(Debug, Clone, Default)]
pub struct BruteForceIndex {
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
}

impl BruteForceIndex {
    /// Copies the mesh, checking every triangle corner is a valid vertex index.
    ///
    /// # Errors
    /// [`SpatialError`] naming the first bad triangle or vertex.
    pub fn new(positions: &[Vec3], triangles: &[[u32; 3]]) -> Result<Self, SpatialError> {
        validate_mesh(positions, triangles)?;
        Ok(Self {
            positions: positions.to_vec(),
            triangles: triangles.to_vec(),
        })
    }

    /// Number of triangles.
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The vertex positions.
    #[must_use]
    pub fn positions(&self) -> &[Vec3] {
        &self.positions
    }

    /// The triangles, as vertex index triples.
    #[must_use]
    pub fn triangles(&self) -> &[[u32; 3]] {
        &self.triangles
    }

    fn corners(&self, corners: [u32; 3]) -> [Vec3A; 3] {
        // In range: checked in `new`.
        corners.map(|v| Vec3A::from(self.positions[v as usize]))
    }

    /// The nearest intersection of `origin + direction * t`, `0 <= t <= max_t`,
    /// with the surface (either face), or `None`.
    #[must_use]
    pub fn cast_ray(&self, origin: Vec3, direction: Vec3, max_t: f32) -> Option<RayHit> {
        if !ray_is_valid(origin, direction, max_t) {
            return None;
        }
        let (o, d) = (Vec3A::from(origin), Vec3A::from(direction));
        let mut best: Option<RayHit> = None;
        let mut best_t = max_t;
        for (index, &tri) in self.triangles.iter().enumerate() {
            let [a, b, c] = self.corners(tri);
            if let Some((t, w)) = intersect_a(o, d, best_t, a, b, c)
                && (best.is_none() || t < best_t)
            {
                best_t = t;
                best = Some(RayHit {
                    point: (a * w.x + b * w.y + c * w.z).into(),
                    triangle: index as u32,
                    barycentric: w.into(),
                    t,
                });
            }
        }
        best
    }
}

impl SurfaceQuery for BruteForceIndex {
    fn project_point_with_max_dist(&self, point: Vec3, max_dist: f32) -> Option<SurfaceHit> {
        if !point.is_finite() || max_dist.is_nan() || max_dist < 0.0 {
            return None;
        }
        // The oracle works in f64 throughout, so it is exact up to the f32
        // rounding of its answer.
        let p = DVec3::from(point);
        let mut best_d2 = f64::from(max_dist) * f64::from(max_dist);
        let mut best: Option<(DVec3, DVec3, u32)> = None;
        for (index, &tri) in self.triangles.iter().enumerate() {
            let [a, b, c] = tri.map(|v| DVec3::from(self.positions[v as usize]));
            let (q, w) = closest_point_f64(p, a, b, c);
            let d2 = p.distance_squared(q);
            if d2 < best_d2 || (best.is_none() && d2 <= best_d2) {
                best_d2 = d2;
                best = Some((q, w, index as u32));
            }
        }
        best.map(|(q, w, triangle)| SurfaceHit {
            point: q.as_vec3(),
            triangle,
            barycentric: w.as_vec3(),
            distance: best_d2.sqrt() as f32,
        })
    }
}
