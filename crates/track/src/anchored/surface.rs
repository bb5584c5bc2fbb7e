//! The current mesh as a registration target, and normal-aware snapping.

use glam::Vec3;
use voltrack_core::{MeshFrame, SurfaceLocation};
use voltrack_spatial::{SurfaceQuery, TriangleBvh};

use super::icp::IcpTarget;

/// A frame's mesh with its spatial index.
#[derive(Clone, Copy)]
pub struct Surface<'a> {
    /// The frame.
    pub mesh: &'a MeshFrame,
    /// Its index, in step with `mesh`.
    pub index: &'a TriangleBvh,
}

/// Unit normal of triangle `t` of `positions`/`triangles` (zero for a degenerate one).
#[must_use]
pub fn face_normal(positions: &[Vec3], triangles: &[[u32; 3]], t: u32) -> Vec3 {
    let Some(&[i, j, k]) = triangles.get(t as usize) else {
        return Vec3::ZERO;
    };
    let p = |v: u32| positions.get(v as usize).copied().unwrap_or(Vec3::ZERO);
    (p(j) - p(i)).cross(p(k) - p(i)).normalize_or_zero()
}

/// A normal-aware snap: where it landed and how the normals agreed.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NormalSnap {
    /// The surface point.
    pub point: Vec3,
    /// Where it lies.
    pub location: SurfaceLocation,
    /// Distance from the query, mesh units.
    pub distance: f32,
    /// Cosine between the expected normal and the surface's there.
    pub normal_cos: f32,
}

impl Surface<'_> {
    /// The closest surface point to `query` whose normal agrees with
    /// `expected` (cosine ≥ `min_cos`): the plain closest point when it
    /// agrees, else the nearest compatible hit of rays cast from `query` along
    /// ±`expected` within `search`. The other arm, the torso at a contact, or
    /// the inside of a fold face the wrong way and are passed over. Falls back
    /// to the plain closest point (with its poor cosine) when nothing agrees.
    #[must_use]
    pub fn snap_with_normal(
        &self,
        query: Vec3,
        expected: Vec3,
        min_cos: f32,
        search: f32,
    ) -> Option<NormalSnap> {
        let hit = self.index.project_point(query)?;
        let normal = face_normal(&self.mesh.positions, &self.mesh.triangles, hit.triangle);
        let closest = NormalSnap {
            point: hit.point,
            location: hit.location(),
            distance: hit.distance,
            normal_cos: normal.dot(expected),
        };
        if expected == Vec3::ZERO || closest.normal_cos >= min_cos {
            return Some(closest);
        }
        let mut best: Option<NormalSnap> = None;
        for direction in [-expected, expected] {
            let mut origin = query;
            let mut remaining = search;
            // Step past incompatible layers along the ray (a few at most).
            for _ in 0..4 {
                let Some(ray) = self.index.cast_ray(origin, direction, remaining) else {
                    break;
                };
                let n = face_normal(&self.mesh.positions, &self.mesh.triangles, ray.triangle);
                let distance = ray.point.distance(query);
                if n.dot(expected) >= min_cos {
                    if best.is_none_or(|b| distance < b.distance) {
                        best = Some(NormalSnap {
                            point: ray.point,
                            location: SurfaceLocation {
                                triangle: ray.triangle,
                                barycentric: ray.barycentric,
                            },
                            distance,
                            normal_cos: n.dot(expected),
                        });
                    }
                    break;
                }
                let step = ray.t + search * 1e-4;
                origin += direction * step;
                remaining -= step;
                if remaining <= 0.0 {
                    break;
                }
            }
        }
        Some(best.unwrap_or(closest))
    }
}

impl IcpTarget for Surface<'_> {
    fn closest_with_normal(&self, point: Vec3, max_distance: f32) -> Option<(Vec3, Vec3)> {
        let hit = self
            .index
            .project_point_with_max_dist(point, max_distance)?;
        let n = face_normal(&self.mesh.positions, &self.mesh.triangles, hit.triangle);
        (n != Vec3::ZERO).then_some((hit.point, n))
    }
}
