//! A tree deeper than the on-stack walk stack, so queries take the heap fallback.

use glam::Vec3;
use voltrack_spatial::{BruteForceIndex, BvhPreset, SurfaceQuery, TriangleBvh};

use crate::meshes::{Mesh, check_hit};

/// Triangles at x = 1.2^k for k in -300..100, each 5 % of its distance from
/// the origin in size: 32 orders of magnitude of scale, which PLOC can only
/// cluster into a deep, chain-like tree.
fn geometric_row() -> Mesh {
    let mut positions = Vec::new();
    let mut triangles = Vec::new();
    for k in -300..100 {
        let x = 1.2f32.powi(k);
        let s = 0.05 * x;
        let v = positions.len() as u32;
        positions.extend([
            Vec3::new(x, 0.0, 0.0),
            Vec3::new(x + s, 0.0, 0.0),
            Vec3::new(x, s, s),
        ]);
        triangles.push([v, v + 1, v + 2]);
    }
    Mesh {
        positions,
        triangles,
    }
}

#[test]
fn deep_tree_queries_match_brute_force() {
    let mesh = geometric_row();
    let brute = BruteForceIndex::new(&mesh.positions, &mesh.triangles).unwrap();
    let queries: Vec<Vec3> = (-290..98)
        .step_by(3)
        .map(|k| {
            let x = 1.2f32.powi(k);
            Vec3::new(x * 1.03, x * 0.04, -x * 0.02)
        })
        .collect();
    for preset in BvhPreset::ALL {
        let mut bvh =
            TriangleBvh::build_with_preset(&mesh.positions, &mesh.triangles, preset).unwrap();
        assert!(
            bvh.depth() > 64,
            "{preset:?}: depth {} does not exercise the fallback",
            bvh.depth()
        );
        let moved = mesh.deformed(0.0, 0.0);
        bvh.refit(&moved.positions).unwrap();
        for &q in &queries {
            let expected = brute.project_point(q).unwrap();
            let hit = bvh.project_point(q).unwrap();
            check_hit(&mesh, q, &hit, expected.distance);
            // Rays down onto each triangle from above it.
            let origin = q + Vec3::new(0.0, 0.0, 10.0 * q.x);
            let ray = bvh.cast_ray(origin, Vec3::NEG_Z, f32::INFINITY);
            let ray_expected = brute.cast_ray(origin, Vec3::NEG_Z, f32::INFINITY);
            assert_eq!(
                ray.map(|h| h.triangle),
                ray_expected.map(|h| h.triangle),
                "ray from {origin}"
            );
        }
    }
}
