//! Edge cases of the public API: empty and tiny meshes, degenerate triangles, errors.

use glam::{Vec3, vec3};
use voltrack_spatial::{BruteForceIndex, BvhPreset, SpatialError, SurfaceQuery, TriangleBvh};

use crate::meshes::{Mesh, check_hit};

#[test]
fn empty_mesh_answers_nothing() {
    for preset in BvhPreset::ALL {
        let mut bvh = TriangleBvh::build_with_preset(&[], &[], preset).unwrap();
        assert_eq!(bvh.triangle_count(), 0);
        assert_eq!(bvh.bounds(), None);
        assert_eq!(bvh.project_point(Vec3::ZERO), None);
        assert_eq!(bvh.distance_to_point(Vec3::ONE), f32::INFINITY);
        assert_eq!(bvh.cast_ray(Vec3::ZERO, Vec3::X, f32::INFINITY), None);
        bvh.refit(&[]).unwrap();
        assert_eq!(bvh.project_point(Vec3::ZERO), None);
    }
    // Vertices but no triangles is empty too.
    let bvh = TriangleBvh::build(&[Vec3::ZERO, Vec3::X], &[]).unwrap();
    assert_eq!(bvh.project_point(Vec3::ZERO), None);
    let brute = BruteForceIndex::new(&[Vec3::ZERO], &[]).unwrap();
    assert_eq!(brute.project_point(Vec3::ZERO), None);
}

#[test]
fn empty_then_rebuilt_then_emptied() {
    let mut bvh = TriangleBvh::default();
    assert_eq!(bvh.project_point(Vec3::ZERO), None);
    bvh.rebuild(&[Vec3::ZERO, Vec3::X, Vec3::Y], &[[0, 1, 2]])
        .unwrap();
    assert!(bvh.project_point(Vec3::Z).is_some());
    bvh.rebuild(&[], &[]).unwrap();
    assert_eq!(bvh.project_point(Vec3::Z), None);
    assert_eq!(bvh.triangle_count(), 0);
}

#[test]
fn single_triangle() {
    let mesh = Mesh {
        positions: vec![
            vec3(1.0, 0.0, 0.0),
            vec3(0.0, 1.0, 0.0),
            vec3(0.0, 0.0, 1.0),
        ],
        triangles: vec![[0, 1, 2]],
    };
    for preset in BvhPreset::ALL {
        let bvh = TriangleBvh::build_with_preset(&mesh.positions, &mesh.triangles, preset).unwrap();
        assert_eq!(bvh.node_count(), 1, "a single triangle is a root leaf");
        // The centroid's normal line projects onto the centroid.
        let centroid = Vec3::splat(1.0 / 3.0);
        let q = centroid + Vec3::ONE;
        let hit = bvh.project_point(q).unwrap();
        check_hit(&mesh, q, &hit, 3f32.sqrt());
        assert!((hit.barycentric - Vec3::splat(1.0 / 3.0)).length() < 1e-5);
        // Beyond a corner.
        let hit = bvh.project_point(vec3(5.0, -1.0, -1.0)).unwrap();
        assert!(hit.point.distance(vec3(1.0, 0.0, 0.0)) < 1e-6);
        assert!((hit.barycentric - Vec3::X).length() < 1e-6);
    }
}

#[test]
fn degenerate_triangles_are_segments_and_points() {
    // A collinear triangle along x from 0 to 4, a point triangle at (0, 5, 0),
    // and a triangle with a repeated corner from (10, 0, 0) to (10, 3, 0).
    let mesh = Mesh {
        positions: vec![
            vec3(0.0, 0.0, 0.0),
            vec3(4.0, 0.0, 0.0),
            vec3(1.0, 0.0, 0.0),
            vec3(0.0, 5.0, 0.0),
            vec3(10.0, 0.0, 0.0),
            vec3(10.0, 3.0, 0.0),
        ],
        triangles: vec![[0, 1, 2], [3, 3, 3], [4, 5, 5]],
    };
    let bvh = TriangleBvh::build(&mesh.positions, &mesh.triangles).unwrap();
    let brute = BruteForceIndex::new(&mesh.positions, &mesh.triangles).unwrap();
    let cases = [
        (vec3(3.0, 1.0, 1.0), vec3(3.0, 0.0, 0.0), 0),
        (vec3(-2.0, 0.0, 0.0), vec3(0.0, 0.0, 0.0), 0),
        (vec3(0.2, 5.5, 0.0), vec3(0.0, 5.0, 0.0), 1),
        (vec3(11.0, 1.5, -1.0), vec3(10.0, 1.5, 0.0), 2),
    ];
    for (q, expected_point, expected_triangle) in cases {
        for hit in [
            bvh.project_point(q).unwrap(),
            brute.project_point(q).unwrap(),
        ] {
            assert_eq!(hit.triangle, expected_triangle, "query {q}");
            assert!(
                hit.point.distance(expected_point) < 1e-5,
                "query {q}: {hit:?}"
            );
            check_hit(&mesh, q, &hit, q.distance(expected_point));
        }
    }
}

#[test]
fn out_of_range_vertex_names_the_triangle() {
    let positions = [Vec3::ZERO, Vec3::X, Vec3::Y];
    let err = TriangleBvh::build(&positions, &[[0, 1, 2], [0, 1, 7]]).unwrap_err();
    assert_eq!(
        err,
        SpatialError::VertexIndexOutOfRange {
            triangle: 1,
            corner: 2,
            vertex: 7,
            vertex_count: 3
        }
    );
    assert!(err.to_string().contains("triangle 1"), "{err}");
    assert_eq!(
        BruteForceIndex::new(&positions, &[[3, 0, 0]]).unwrap_err(),
        SpatialError::VertexIndexOutOfRange {
            triangle: 0,
            corner: 0,
            vertex: 3,
            vertex_count: 3
        }
    );
}

#[test]
fn non_finite_positions_are_rejected() {
    let positions = [Vec3::ZERO, Vec3::X, vec3(0.0, f32::NAN, 0.0)];
    assert_eq!(
        TriangleBvh::build(&positions, &[[0, 1, 2]]).unwrap_err(),
        SpatialError::NonFiniteVertex { vertex: 2 }
    );
}

#[test]
fn failed_refit_and_rebuild_leave_the_index_intact() {
    let positions = [Vec3::ZERO, Vec3::X, Vec3::Y];
    let mut bvh = TriangleBvh::build(&positions, &[[0, 1, 2]]).unwrap();
    let before = bvh.project_point(vec3(0.2, 0.2, 1.0)).unwrap();

    assert_eq!(
        bvh.refit(&[Vec3::ZERO, Vec3::X]).unwrap_err(),
        SpatialError::VertexCountMismatch {
            expected: 3,
            actual: 2
        }
    );
    assert_eq!(
        bvh.refit(&[Vec3::ZERO, Vec3::INFINITY, Vec3::Y])
            .unwrap_err(),
        SpatialError::NonFiniteVertex { vertex: 1 }
    );
    assert!(bvh.rebuild(&positions, &[[0, 1, 3]]).is_err());
    assert_eq!(bvh.project_point(vec3(0.2, 0.2, 1.0)), Some(before));
    assert_eq!(bvh.triangle_count(), 1);
}

#[test]
fn refit_moves_the_answers() {
    let mut positions = vec![
        Vec3::ZERO,
        Vec3::X,
        Vec3::Y,
        vec3(5.0, 5.0, 0.0),
        vec3(6.0, 5.0, 0.0),
        vec3(5.0, 6.0, 0.0),
    ];
    let triangles = [[0, 1, 2], [3, 4, 5]];
    let mut bvh = TriangleBvh::build(&positions, &triangles).unwrap();
    assert_eq!(bvh.project_point(vec3(0.1, 0.1, 1.0)).unwrap().triangle, 0);
    // Swap the two triangles' places.
    for p in &mut positions[..3] {
        *p += vec3(10.0, 10.0, 0.0);
    }
    for p in &mut positions[3..] {
        *p -= vec3(5.0, 5.0, 0.0);
    }
    bvh.refit(&positions).unwrap();
    let hit = bvh.project_point(vec3(0.1, 0.1, 1.0)).unwrap();
    assert_eq!(hit.triangle, 1);
    assert!((hit.distance - 1.0).abs() < 1e-6);
    assert_eq!(bvh.bounds(), Some((Vec3::ZERO, vec3(11.0, 11.0, 0.0))));
}

#[test]
fn bad_queries_answer_nothing() {
    let bvh = TriangleBvh::build(&[Vec3::ZERO, Vec3::X, Vec3::Y], &[[0, 1, 2]]).unwrap();
    assert_eq!(bvh.project_point(Vec3::NAN), None);
    assert_eq!(bvh.project_point_with_max_dist(Vec3::Z, -1.0), None);
    assert_eq!(bvh.project_point_with_max_dist(Vec3::Z, f32::NAN), None);
    // A surface exactly at max_dist is found.
    assert!(bvh.project_point_with_max_dist(Vec3::Z, 1.0).is_some());
    assert_eq!(bvh.cast_ray(vec3(0.2, 0.2, 1.0), Vec3::ZERO, 10.0), None);
    assert_eq!(bvh.cast_ray(vec3(0.2, 0.2, 1.0), -Vec3::Z, -1.0), None);
}

#[test]
fn indices_can_live_in_ecs_resources_and_cross_threads() {
    fn assert_shareable<T: Send + Sync + Clone + 'static>() {}
    assert_shareable::<TriangleBvh>();
    assert_shareable::<BruteForceIndex>();
    // A clone answers as the original does, and is independent of it.
    let positions = [Vec3::ZERO, Vec3::X, Vec3::Y];
    let mut bvh = TriangleBvh::build(&positions, &[[0, 1, 2]]).unwrap();
    let copy = bvh.clone();
    bvh.refit(&positions.map(|p| p + Vec3::Z)).unwrap();
    let q = vec3(0.2, 0.2, 3.0);
    assert!((copy.project_point(q).unwrap().distance - 3.0).abs() < 1e-6);
    assert!((bvh.project_point(q).unwrap().distance - 2.0).abs() < 1e-6);
}
