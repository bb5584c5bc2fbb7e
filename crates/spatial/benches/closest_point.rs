//! Build, refit and closest-point query times of `TriangleBvh`, side by side
//! with parry3d's `TriMesh` and brute force, on two 65,024-triangle meshes the
//! size of one volumetric-capture frame.
//!
//! `cargo bench -p voltrack-spatial --bench closest_point -- --warm-up-time 1 --measurement-time 3`
//!
//! Query groups time a batch of points; divide by the batch size (10,000, and
//! 200 for brute force) for the time per query.

use std::hint::black_box;

use criterion::{BatchSize, Criterion, criterion_group, criterion_main};
use glam::{Vec3, vec3};
use parry3d::math::Vector;
use parry3d::query::PointQuery;
use parry3d::shape::TriMesh;
use voltrack_spatial::{BruteForceIndex, BvhPreset, SurfaceQuery, TriangleBvh};

mod meshes;

use meshes::{Mesh, Rng, bbox_points, bounds, deformed, meshes, near_points, to_parry};

const QUERIES: usize = 10_000;
const BRUTE_QUERIES: usize = 200;

fn parry_mesh(mesh: &Mesh) -> TriMesh {
    TriMesh::new(to_parry(&mesh.positions), mesh.triangles.clone()).expect("valid mesh")
}

fn parry_distance(trimesh: &TriMesh, q: Vec3) -> f32 {
    let proj = trimesh.project_local_point(Vector::new(q.x, q.y, q.z), false);
    vec3(proj.point.x, proj.point.y, proj.point.z).distance(q)
}

/// Not timed: the figures below mean nothing unless the answers agree. f32
/// points carry about 1e-7 of absolute rounding, so very near the surface the
/// agreement is absolute, not relative.
fn check_against_parry(bvh: &TriangleBvh, trimesh: &TriMesh, points: &[Vec3], diagonal: f32) {
    for &q in points {
        let d = bvh.project_point(q).expect("non-empty").distance;
        let expected = parry_distance(trimesh, q);
        assert!(
            (d - expected).abs() <= 1e-5 * expected + 1e-6 * diagonal,
            "query {q}: BVH distance {d}, parry3d {expected}"
        );
    }
}

fn bench_build(c: &mut Criterion, meshes: &[Mesh]) {
    let mut group = c.benchmark_group("build");
    group.sample_size(20);
    for mesh in meshes {
        for preset in BvhPreset::ALL {
            group.bench_function(format!("{}/bvh_{}", mesh.name, preset.name()), |b| {
                b.iter(|| {
                    TriangleBvh::build_with_preset(
                        black_box(&mesh.positions),
                        &mesh.triangles,
                        preset,
                    )
                    .unwrap()
                })
            });
        }
        // A topology change with allocations kept from the previous frame.
        for preset in [BvhPreset::FastestBuild, BvhPreset::VeryFastBuild] {
            let mut bvh =
                TriangleBvh::build_with_preset(&mesh.positions, &mesh.triangles, preset).unwrap();
            group.bench_function(
                format!("{}/bvh_{}_rebuild", mesh.name, preset.name()),
                |b| {
                    b.iter(|| {
                        bvh.rebuild(black_box(&mesh.positions), &mesh.triangles)
                            .unwrap()
                    })
                },
            );
        }
        group.bench_function(format!("{}/parry_trimesh", mesh.name), |b| {
            b.iter_batched(
                || (to_parry(&mesh.positions), mesh.triangles.clone()),
                |(vertices, triangles)| TriMesh::new(vertices, triangles).unwrap(),
                BatchSize::LargeInput,
            )
        });
    }
    group.finish();
}

fn bench_refit(c: &mut Criterion, meshes: &[Mesh]) {
    let mut group = c.benchmark_group("refit");
    for mesh in meshes {
        let moved = deformed(mesh);
        for preset in [BvhPreset::FastestBuild, BvhPreset::VeryFastBuild] {
            let mut bvh =
                TriangleBvh::build_with_preset(&mesh.positions, &mesh.triangles, preset).unwrap();
            let mut flip = false;
            group.bench_function(format!("{}/bvh_{}", mesh.name, preset.name()), |b| {
                b.iter(|| {
                    flip = !flip;
                    let positions = if flip { &moved } else { &mesh.positions };
                    bvh.refit(black_box(positions)).unwrap();
                })
            });
        }
        let mut trimesh = parry_mesh(mesh);
        let (moved_parry, rest_parry) = (to_parry(&moved), to_parry(&mesh.positions));
        let mut flip = false;
        group.bench_function(format!("{}/parry_set_vertices", mesh.name), |b| {
            b.iter(|| {
                flip = !flip;
                trimesh.set_vertices(black_box(if flip { &moved_parry } else { &rest_parry }));
            })
        });
    }
    group.finish();
}

fn bench_queries(c: &mut Criterion, meshes: &[Mesh]) {
    let mut rng = Rng(7);
    for mesh in meshes {
        let trimesh = parry_mesh(mesh);
        let brute = BruteForceIndex::new(&mesh.positions, &mesh.triangles).unwrap();
        let moved = deformed(mesh);
        let (lo, hi) = bounds(&mesh.positions);
        let diagonal = (hi - lo).length();
        for (kind, points) in [
            ("near", near_points(mesh, &mut rng, QUERIES)),
            ("bbox", bbox_points(mesh, &mut rng, QUERIES)),
        ] {
            let mut group = c.benchmark_group(format!("query_{kind}_x{QUERIES}"));
            group.sample_size(20);
            for preset in BvhPreset::ALL {
                let bvh = TriangleBvh::build_with_preset(&mesh.positions, &mesh.triangles, preset)
                    .unwrap();
                check_against_parry(&bvh, &trimesh, &points, diagonal);
                group.bench_function(format!("{}/bvh_{}", mesh.name, preset.name()), |b| {
                    b.iter(|| {
                        for &q in &points {
                            black_box(bvh.project_point(black_box(q)));
                        }
                    })
                });
            }
            // Query speed after a refit to a deformed frame, against a fresh build of it.
            let mut refitted = TriangleBvh::build(&mesh.positions, &mesh.triangles).unwrap();
            refitted.refit(&moved).unwrap();
            let fresh = TriangleBvh::build(&moved, &mesh.triangles).unwrap();
            for (label, bvh) in [("deformed_refitted", &refitted), ("deformed_fresh", &fresh)] {
                group.bench_function(format!("{}/bvh_very_fast_{label}", mesh.name), |b| {
                    b.iter(|| {
                        for &q in &points {
                            black_box(bvh.project_point(black_box(q)));
                        }
                    })
                });
            }
            group.bench_function(format!("{}/parry_project_point", mesh.name), |b| {
                b.iter(|| {
                    for &q in &points {
                        black_box(
                            trimesh
                                .project_local_point(black_box(Vector::new(q.x, q.y, q.z)), false),
                        );
                    }
                })
            });
            group.finish();

            let mut group = c.benchmark_group(format!("query_{kind}_x{BRUTE_QUERIES}"));
            group.sample_size(10);
            group.bench_function(format!("{}/brute_force", mesh.name), |b| {
                b.iter(|| {
                    for &q in &points[..BRUTE_QUERIES] {
                        black_box(brute.project_point(black_box(q)));
                    }
                })
            });
            group.finish();
        }
    }
}

fn benches(c: &mut Criterion) {
    let meshes = meshes();
    bench_build(c, &meshes);
    bench_refit(c, &meshes);
    bench_queries(c, &meshes);
}

criterion_group!(closest_point, benches);
criterion_main!(closest_point);
