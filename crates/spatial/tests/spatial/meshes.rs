//! Test meshes and the checks every closest-point answer must pass.

use glam::{Vec3, vec3};
use proptest::prelude::*;
use voltrack_spatial::SurfaceHit;

/// A mesh as the index takes it.
#[derive(Debug, Clone)]
pub struct Mesh {
    pub positions: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
}

impl Mesh {
    pub fn corners(&self, triangle: u32) -> [Vec3; 3] {
        self.triangles[triangle as usize].map(|v| self.positions[v as usize])
    }

    /// Distance to the nearest vertex used by a triangle: an upper bound on the surface distance.
    pub fn nearest_corner_distance(&self, p: Vec3) -> f32 {
        self.triangles
            .iter()
            .flatten()
            .map(|&v| self.positions[v as usize].distance(p))
            .fold(f32::INFINITY, f32::min)
    }

    /// The same triangles over smoothly moved vertices (a non-rigid deformation).
    pub fn deformed(&self, amplitude: f32, phase: f32) -> Mesh {
        let positions = self
            .positions
            .iter()
            .map(|&p| {
                p + amplitude
                    * vec3(
                        (1.3 * p.y + phase).sin(),
                        (0.7 * p.z - phase).cos(),
                        (1.1 * p.x + 2.0 * phase).sin(),
                    )
            })
            .collect();
        Mesh {
            positions,
            triangles: self.triangles.clone(),
        }
    }
}

/// A UV sphere of radius `radius` with `rings` × `segments` quads, bumped by
/// `bump` along the radius so it is not convex.
pub fn bumpy_sphere(rings: u32, segments: u32, radius: f32, bump: f32) -> Mesh {
    let mut positions = vec![vec3(0.0, 0.0, radius), vec3(0.0, 0.0, -radius)];
    for ring in 1..rings {
        let theta = std::f32::consts::PI * ring as f32 / rings as f32;
        for seg in 0..segments {
            let phi = std::f32::consts::TAU * seg as f32 / segments as f32;
            let r = radius * (1.0 + bump * (3.0 * phi).sin() * (2.0 * theta).sin());
            positions.push(
                r * vec3(
                    theta.sin() * phi.cos(),
                    theta.sin() * phi.sin(),
                    theta.cos(),
                ),
            );
        }
    }
    let ring_vertex = |ring: u32, seg: u32| 2 + (ring - 1) * segments + seg % segments;
    let mut triangles = Vec::new();
    for seg in 0..segments {
        triangles.push([0, ring_vertex(1, seg), ring_vertex(1, seg + 1)]);
        triangles.push([
            1,
            ring_vertex(rings - 1, seg + 1),
            ring_vertex(rings - 1, seg),
        ]);
    }
    for ring in 1..rings - 1 {
        for seg in 0..segments {
            let (a, b) = (ring_vertex(ring, seg), ring_vertex(ring, seg + 1));
            let (c, d) = (ring_vertex(ring + 1, seg), ring_vertex(ring + 1, seg + 1));
            triangles.push([a, c, d]);
            triangles.push([a, d, b]);
        }
    }
    Mesh {
        positions,
        triangles,
    }
}

pub fn coord() -> impl Strategy<Value = f32> {
    -10.0f32..10.0
}

pub fn point() -> impl Strategy<Value = Vec3> {
    (coord(), coord(), coord()).prop_map(|(x, y, z)| vec3(x, y, z))
}

/// A triangle soup: random vertices, random triangles over them (some with
/// repeated corners, so zero-area ones occur).
pub fn soup(max_vertices: usize, max_triangles: usize) -> impl Strategy<Value = Mesh> {
    prop::collection::vec(point(), 3..max_vertices).prop_flat_map(move |positions| {
        let n = positions.len() as u32;
        prop::collection::vec([0..n, 0..n, 0..n], 1..max_triangles).prop_map(move |triangles| {
            Mesh {
                positions: positions.clone(),
                triangles,
            }
        })
    })
}

/// Needle and cap triangles: the third corner within 1e-7 to 1e-1 of the
/// line through the other two (relative to their distance).
pub fn slivers(max_triangles: usize) -> impl Strategy<Value = Mesh> {
    prop::collection::vec(
        (point(), point(), 0.0f32..1.2, point(), -7.0f32..-1.0),
        1..max_triangles,
    )
    .prop_map(|specs| {
        let mut positions = Vec::new();
        let mut triangles = Vec::new();
        for (a, b, t, offset, log_thinness) in specs {
            let c = a.lerp(b, t)
                + offset.normalize_or_zero() * a.distance(b) * 10f32.powf(log_thinness);
            let v = positions.len() as u32;
            positions.extend([a, b, c]);
            triangles.push([v, v + 1, v + 2]);
        }
        Mesh {
            positions,
            triangles,
        }
    })
}

/// Asserts `hit` is a valid answer for `query` on `mesh` and matches the
/// oracle's distance `expected` within 1e-5 relative.
pub fn check_hit(mesh: &Mesh, query: Vec3, hit: &SurfaceHit, expected: f32) {
    // f32 rounding of the coordinates puts an absolute floor under the agreement.
    let coordinate_scale = query.abs().max_element().max(1.0);
    let tol = 1e-5 * expected + 4.0 * f32::EPSILON * coordinate_scale;
    assert!(
        (hit.distance - expected).abs() <= tol,
        "query {query}: distance {} but the oracle says {expected}",
        hit.distance
    );
    assert!(
        (hit.triangle as usize) < mesh.triangles.len(),
        "triangle {} out of range",
        hit.triangle
    );
    let [a, b, c] = mesh.corners(hit.triangle);
    let w = hit.barycentric;
    assert!(
        (w.x + w.y + w.z - 1.0).abs() <= 1e-5,
        "barycentric {w} does not sum to one"
    );
    assert!(
        w.min_element() >= -1e-6,
        "barycentric {w} has a negative weight"
    );
    let scale = a.abs().max(b.abs()).max(c.abs()).max_element().max(1.0);
    let reproduced = a * w.x + b * w.y + c * w.z;
    assert!(
        reproduced.distance(hit.point) <= 1e-5 * scale,
        "barycentric {w} gives {reproduced}, not the point {}",
        hit.point
    );
    assert!(
        (hit.point.distance(query) - hit.distance).abs() <= 1e-5 * scale,
        "distance {} is not |point - query| = {}",
        hit.distance,
        hit.point.distance(query)
    );
    let corner = mesh.nearest_corner_distance(query);
    assert!(
        hit.distance <= corner * (1.0 + 1e-6) + 1e-6,
        "distance {} above the nearest corner's {corner}",
        hit.distance
    );
}
