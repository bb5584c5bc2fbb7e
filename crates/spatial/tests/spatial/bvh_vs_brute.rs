//! The BVH against the brute-force oracle on random meshes: fresh, refitted, rebuilt.

use glam::Vec3;
use proptest::prelude::*;
use voltrack_spatial::{BruteForceIndex, BvhPreset, SurfaceQuery, TriangleBvh};

use crate::meshes::{Mesh, bumpy_sphere, check_hit, point, slivers, soup};

fn preset() -> impl Strategy<Value = BvhPreset> {
    prop::sample::select(BvhPreset::ALL.to_vec())
}

/// Every query answered by `bvh` as the oracle built on `mesh` answers it.
fn agree(bvh: &TriangleBvh, mesh: &Mesh, queries: &[Vec3]) {
    let oracle = BruteForceIndex::new(&mesh.positions, &mesh.triangles).unwrap();
    assert_eq!(bvh.triangle_count(), mesh.triangles.len());
    for &q in queries {
        let expected = oracle.project_point(q).expect("non-empty mesh");
        check_hit(mesh, q, &expected, expected.distance);
        let hit = bvh.project_point(q).expect("non-empty mesh");
        check_hit(mesh, q, &hit, expected.distance);
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(48))]

    #[test]
    fn fresh_build_matches_brute_force(
        mesh in soup(40, 120),
        queries in prop::collection::vec(point(), 1..24),
        preset in preset(),
    ) {
        let bvh = TriangleBvh::build_with_preset(&mesh.positions, &mesh.triangles, preset).unwrap();
        agree(&bvh, &mesh, &queries);
    }

    #[test]
    fn refit_after_deformation_matches_brute_force(
        mesh in soup(40, 120),
        queries in prop::collection::vec(point(), 1..24),
        preset in preset(),
        amplitude in 0.0f32..3.0,
        phase in 0.0f32..6.0,
    ) {
        let mut bvh = TriangleBvh::build_with_preset(&mesh.positions, &mesh.triangles, preset).unwrap();
        let moved = mesh.deformed(amplitude, phase);
        bvh.refit(&moved.positions).unwrap();
        agree(&bvh, &moved, &queries);
    }

    #[test]
    fn rebuild_with_new_topology_matches_brute_force(
        first in soup(40, 120),
        second in soup(60, 200),
        queries in prop::collection::vec(point(), 1..24),
        preset in preset(),
    ) {
        let mut bvh = TriangleBvh::build_with_preset(&first.positions, &first.triangles, preset).unwrap();
        bvh.rebuild(&second.positions, &second.triangles).unwrap();
        agree(&bvh, &second, &queries);
        // And back, after a refit in between.
        let moved = second.deformed(0.5, 1.0);
        bvh.refit(&moved.positions).unwrap();
        agree(&bvh, &moved, &queries);
        bvh.rebuild(&first.positions, &first.triangles).unwrap();
        agree(&bvh, &first, &queries);
    }

    #[test]
    fn sliver_meshes_match_brute_force(
        mesh in slivers(60),
        queries in prop::collection::vec(point(), 1..24),
        preset in preset(),
    ) {
        let bvh = TriangleBvh::build_with_preset(&mesh.positions, &mesh.triangles, preset).unwrap();
        agree(&bvh, &mesh, &queries);
    }

    #[test]
    fn max_distance_cuts_off_exactly(
        mesh in soup(30, 60),
        queries in prop::collection::vec(point(), 1..16),
        max_dist in 0.0f32..8.0,
    ) {
        let bvh = TriangleBvh::build(&mesh.positions, &mesh.triangles).unwrap();
        let oracle = BruteForceIndex::new(&mesh.positions, &mesh.triangles).unwrap();
        for q in queries {
            let nearest = oracle.project_point(q).unwrap().distance;
            // Skip the knife edge, where rounding decides.
            prop_assume!((nearest - max_dist).abs() > 1e-4 * nearest.max(1.0));
            let limited = bvh.project_point_with_max_dist(q, max_dist);
            let limited_oracle = oracle.project_point_with_max_dist(q, max_dist);
            prop_assert_eq!(limited.is_some(), nearest <= max_dist);
            prop_assert_eq!(limited_oracle.is_some(), nearest <= max_dist);
            if let Some(hit) = limited {
                check_hit(&mesh, q, &hit, nearest);
                prop_assert!(hit.distance <= max_dist);
            }
        }
    }
}

/// A larger, surface-like mesh exercises deep trees and multi-triangle leaves
/// that the small soups above do not.
#[test]
fn large_sphere_fresh_refit_and_rebuild() {
    let mesh = bumpy_sphere(40, 60, 2.0, 0.2);
    let mut rng = 0x9e37_79b9_u32;
    let mut next = move || {
        // xorshift: deterministic points, no dependency.
        rng ^= rng << 13;
        rng ^= rng >> 17;
        rng ^= rng << 5;
        rng as f32 / u32::MAX as f32 * 6.0 - 3.0
    };
    let queries: Vec<Vec3> = (0..300)
        .map(|_| Vec3::new(next(), next(), next()))
        .collect();
    for preset in BvhPreset::ALL {
        let mut bvh =
            TriangleBvh::build_with_preset(&mesh.positions, &mesh.triangles, preset).unwrap();
        agree(&bvh, &mesh, &queries);
        let moved = mesh.deformed(0.3, 0.7);
        bvh.refit(&moved.positions).unwrap();
        agree(&bvh, &moved, &queries);
        let other = bumpy_sphere(25, 31, 1.5, 0.4);
        bvh.rebuild(&other.positions, &other.triangles).unwrap();
        agree(&bvh, &other, &queries);
    }
}
