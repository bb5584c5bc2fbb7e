//! The current mesh as a registration target, and normal-aware snapping.

use glam::Vec3;
use voltrack_core::{MeshFrame, SurfaceLocation};
use voltrack_spatial::{SurfaceQuery, TriangleBvh, closest_point_on_triangle};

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
        self.closest_with_normal_near(point, max_distance, &mut None)
    }

    fn closest_with_normal_near(
        &self,
        point: Vec3,
        max_distance: f32,
        hint: &mut Option<u32>,
    ) -> Option<(Vec3, Vec3)> {
        // The hinted triangle's distance bounds the closest one's: the index
        // then skips every node farther than that. A little slack keeps the
        // hinted triangle itself inside the bound despite rounding.
        let bound = hint
            .and_then(|t| {
                let [i, j, k] = *self.mesh.triangles.get(t as usize)?;
                let p = &self.mesh.positions;
                let (a, b, c) = (
                    *p.get(i as usize)?,
                    *p.get(j as usize)?,
                    *p.get(k as usize)?,
                );
                let d = closest_point_on_triangle(point, a, b, c)
                    .point
                    .distance(point);
                Some(d * (1.0 + 1e-4) + 1e-4 * max_distance)
            })
            .map_or(max_distance, |d| d.min(max_distance));
        let hit = self.index.project_point_with_max_dist(point, bound);
        *hint = hit.map(|h| h.triangle);
        let hit = hit?;
        let n = face_normal(&self.mesh.positions, &self.mesh.triangles, hit.triangle);
        (n != Vec3::ZERO).then_some((hit.point, n))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A bumpy 40 × 40 grid folded into a half-pipe: queries have near ties.
    fn half_pipe() -> MeshFrame {
        let n = 40u32;
        let mut positions = Vec::new();
        for i in 0..n {
            for j in 0..n {
                let a = std::f32::consts::PI * i as f32 / (n - 1) as f32;
                let bump = 0.01 * ((i * 7 + j * 3) % 5) as f32;
                positions.push(Vec3::new(
                    a.cos() * (1.0 + bump),
                    a.sin() * (1.0 + bump),
                    j as f32 * 0.08,
                ));
            }
        }
        let mut triangles = Vec::new();
        for i in 0..n - 1 {
            for j in 0..n - 1 {
                let v = i * n + j;
                triangles.push([v, v + 1, v + n]);
                triangles.push([v + 1, v + n + 1, v + n]);
            }
        }
        MeshFrame {
            positions,
            triangles,
            ..MeshFrame::default()
        }
    }

    #[test]
    fn a_hinted_query_answers_as_the_plain_one_whatever_the_hint() {
        let mesh = half_pipe();
        let index = TriangleBvh::build(&mesh.positions, &mesh.triangles).unwrap();
        let surface = Surface {
            mesh: &mesh,
            index: &index,
        };
        let mut state = 12345u32;
        let mut next = || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 8) as f32 / (1u32 << 24) as f32
        };
        let triangles = mesh.triangles.len() as u32;
        for k in 0..2000 {
            let query = Vec3::new(next() * 2.4 - 1.2, next() * 1.4 - 0.2, next() * 3.4 - 0.1);
            let gate = [0.02, 0.1, 0.5, f32::INFINITY][k % 4];
            let plain = surface.closest_with_normal(query, gate);
            // No hint, the right piece, a far one, one that does not exist.
            let mut found = None;
            let first = surface.closest_with_normal_near(query, gate, &mut found);
            assert_eq!(first, plain);
            let far = (next() * triangles as f32) as u32;
            for hint in [found, Some(far), Some(triangles + 7)] {
                let mut hint = hint;
                assert_eq!(
                    surface.closest_with_normal_near(query, gate, &mut hint),
                    plain,
                    "query {query} gate {gate}"
                );
                assert_eq!(
                    hint.is_some(),
                    plain.is_some(),
                    "the hint is what was found"
                );
            }
        }
    }
}
