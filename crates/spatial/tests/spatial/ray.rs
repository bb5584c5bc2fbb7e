//! `cast_ray` against a brute-force scan of every triangle.

use glam::Vec3;
use proptest::prelude::*;
use voltrack_spatial::{BruteForceIndex, BvhPreset, TriangleBvh};

use crate::meshes::{bumpy_sphere, point, soup};

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn nearest_hit_matches_brute_force(
        mesh in soup(40, 120),
        rays in prop::collection::vec((point(), point(), 0.1f32..3.0), 1..24),
        preset in prop::sample::select(BvhPreset::ALL.to_vec()),
        amplitude in 0.0f32..2.0,
    ) {
        let mut bvh = TriangleBvh::build_with_preset(&mesh.positions, &mesh.triangles, preset).unwrap();
        let moved = mesh.deformed(amplitude, 0.3);
        bvh.refit(&moved.positions).unwrap();
        let brute = BruteForceIndex::new(&moved.positions, &moved.triangles).unwrap();
        for (origin, target, reach) in rays {
            // Aim at a random point so most rays cross the mesh.
            let direction = target - origin;
            prop_assume!(direction.length() > 1e-3);
            let max_t = reach;
            let got = bvh.cast_ray(origin, direction, max_t);
            let expected = brute.cast_ray(origin, direction, max_t);
            match (got, expected) {
                (Some(got), Some(expected)) => {
                    prop_assert!((got.t - expected.t).abs() <= 1e-5 * expected.t.max(1.0),
                        "t {} vs {}", got.t, expected.t);
                    prop_assert!(got.t <= max_t);
                    let [a, b, c] = moved.corners(got.triangle);
                    let w = got.barycentric;
                    prop_assert!((w.x + w.y + w.z - 1.0).abs() < 1e-5);
                    prop_assert!(w.min_element() >= -1e-6);
                    let on_ray = origin + direction * got.t;
                    let scale = origin.abs().max(direction.abs()).max_element().max(10.0);
                    prop_assert!((a * w.x + b * w.y + c * w.z).distance(got.point) <= 1e-5 * scale);
                    prop_assert!(on_ray.distance(got.point) <= 1e-4 * scale);
                }
                (None, None) => {}
                (got, expected) => {
                    // Only a grazing hit on an edge may go either way.
                    let hit = got.or(expected).unwrap();
                    prop_assert!(hit.barycentric.min_element() < 1e-4,
                        "bvh {got:?} vs brute {expected:?}");
                }
            }
        }
    }
}

/// Axis-aligned rays running in the plane of box faces: the case a slab test
/// with a finite stand-in for 1/0 gets wrong.
#[test]
fn axis_aligned_rays_along_a_grid_line() {
    // A 4 x 4 grid of unit squares in z = 0, vertices on integer coordinates.
    let mut positions = Vec::new();
    for y in 0..5 {
        for x in 0..5 {
            positions.push(Vec3::new(x as f32, y as f32, 0.0));
        }
    }
    let mut triangles = Vec::new();
    for y in 0..4u32 {
        for x in 0..4u32 {
            let v = y * 5 + x;
            triangles.push([v, v + 1, v + 6]);
            triangles.push([v, v + 6, v + 5]);
        }
    }
    let bvh = TriangleBvh::build(&positions, &triangles).unwrap();
    for x in 0..5 {
        for y in 0..5 {
            // Straight down onto a grid vertex, and down a grid line between vertices.
            for origin in [
                Vec3::new(x as f32, y as f32, 2.0),
                Vec3::new(x as f32, y as f32 + 0.5, 2.0),
            ] {
                if origin.y > 4.0 {
                    continue;
                }
                let hit = bvh.cast_ray(origin, -Vec3::Z, 10.0);
                let hit = hit.unwrap_or_else(|| panic!("ray from {origin} missed"));
                assert!((hit.t - 2.0).abs() < 1e-6);
            }
        }
    }
}

#[test]
fn rays_through_a_sphere_hit_the_near_side() {
    let mesh = bumpy_sphere(30, 40, 1.0, 0.0);
    let bvh = TriangleBvh::build(&mesh.positions, &mesh.triangles).unwrap();
    let brute = BruteForceIndex::new(&mesh.positions, &mesh.triangles).unwrap();
    for i in 0..50 {
        let angle = i as f32 * 0.37;
        let origin = 3.0 * Vec3::new(angle.cos(), angle.sin(), 0.3 * (i as f32 * 0.11).sin());
        let direction = -origin.normalize();
        let hit = bvh
            .cast_ray(origin, direction, 10.0)
            .expect("the sphere is in the way");
        // The near side of a unit sphere (inscribed polygons sit slightly inside it).
        let surface_t = origin.length() - 1.0;
        assert!(
            hit.t > surface_t - 1e-5 && hit.t < surface_t + 0.01,
            "i {i}: t = {}",
            hit.t
        );
        let expected = brute.cast_ray(origin, direction, 10.0).unwrap();
        assert!((hit.t - expected.t).abs() < 1e-5);
        // From inside, both faces count: the ray leaves through the far wall.
        let inside = bvh.cast_ray(Vec3::ZERO, direction, 10.0).unwrap();
        assert!(
            inside.t > 0.98 && inside.t <= 1.0 + 1e-5,
            "t = {}",
            inside.t
        );
        // Too short to reach.
        assert_eq!(bvh.cast_ray(origin, direction, 1.5), None);
    }
}
