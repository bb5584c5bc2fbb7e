//! parry3d's `TriMesh` as a second, independent closest-point oracle.

use glam::Vec3;
use parry3d::math::Vector;
use parry3d::query::PointQuery;
use parry3d::shape::TriMesh;
use voltrack_spatial::{BvhPreset, SurfaceQuery, TriangleBvh};

use crate::meshes::{bumpy_sphere, check_hit};

#[test]
fn matches_parry_on_a_bumpy_sphere() {
    let mesh = bumpy_sphere(48, 64, 1.0, 0.25);
    let parry = TriMesh::new(
        mesh.positions
            .iter()
            .map(|p| Vector::new(p.x, p.y, p.z))
            .collect(),
        mesh.triangles.clone(),
    )
    .unwrap();
    let moved = mesh.deformed(0.05, 0.4);
    let parry_moved = TriMesh::new(
        moved
            .positions
            .iter()
            .map(|p| Vector::new(p.x, p.y, p.z))
            .collect(),
        moved.triangles.clone(),
    )
    .unwrap();

    let mut queries = Vec::new();
    // Points on a few shells: inside, near the surface, outside, far.
    for (k, radius) in [0.0, 0.3, 0.9, 1.02, 1.3, 4.0].into_iter().enumerate() {
        for i in 0..60 {
            let t = i as f32 + 0.5 * k as f32;
            let dir = Vec3::new((t * 0.618).sin(), (t * 1.3).cos(), (t * 0.29).sin()).normalize();
            queries.push(dir * radius + Vec3::splat(0.01 * k as f32));
        }
    }

    for preset in BvhPreset::ALL {
        let mut bvh =
            TriangleBvh::build_with_preset(&mesh.positions, &mesh.triangles, preset).unwrap();
        for (m, oracle) in [(&mesh, &parry), (&moved, &parry_moved)] {
            if std::ptr::eq(m, &moved) {
                bvh.refit(&moved.positions).unwrap();
            }
            for &q in &queries {
                let proj = oracle.project_local_point(Vector::new(q.x, q.y, q.z), false);
                let parry_point = Vec3::new(proj.point.x, proj.point.y, proj.point.z);
                let expected = parry_point.distance(q);
                let hit = bvh.project_point(q).unwrap();
                check_hit(m, q, &hit, expected);
            }
        }
    }
}
