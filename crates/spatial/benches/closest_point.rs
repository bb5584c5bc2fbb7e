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

const QUERIES: usize = 10_000;
const BRUTE_QUERIES: usize = 200;

struct Mesh {
    name: &'static str,
    positions: Vec<Vec3>,
    triangles: Vec<[u32; 3]>,
}

/// SplitMix64: deterministic points without a dependency.
struct Rng(u64);

impl Rng {
    fn next_f32(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// A UV sphere of 128 rings × 256 segments (32,514 vertices, 65,024
/// triangles) with each point moved by `shape(theta, phi)`.
fn uv_mesh(name: &'static str, shape: impl Fn(f32, f32) -> Vec3) -> Mesh {
    let (rings, segments) = (128u32, 256u32);
    let mut positions = vec![shape(0.0, 0.0), shape(std::f32::consts::PI, 0.0)];
    for ring in 1..rings {
        let theta = std::f32::consts::PI * ring as f32 / rings as f32;
        for seg in 0..segments {
            let phi = std::f32::consts::TAU * seg as f32 / segments as f32;
            positions.push(shape(theta, phi));
        }
    }
    let v = |ring: u32, seg: u32| 2 + (ring - 1) * segments + seg % segments;
    let mut triangles = Vec::new();
    for seg in 0..segments {
        triangles.push([0, v(1, seg), v(1, seg + 1)]);
        triangles.push([1, v(rings - 1, seg + 1), v(rings - 1, seg)]);
    }
    for ring in 1..rings - 1 {
        for seg in 0..segments {
            let (a, b, c, d) = (
                v(ring, seg),
                v(ring, seg + 1),
                v(ring + 1, seg),
                v(ring + 1, seg + 1),
            );
            triangles.push([a, c, d]);
            triangles.push([a, d, b]);
        }
    }
    Mesh {
        name,
        positions,
        triangles,
    }
}

fn meshes() -> Vec<Mesh> {
    let sphere = uv_mesh("deformed_sphere", |theta, phi| {
        let r = 0.9
            * (1.0 + 0.12 * (5.0 * phi).sin() * (3.0 * theta).sin() + 0.05 * (9.0 * theta).cos());
        r * vec3(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        )
    });
    // A limb: two lobes (upper and lower segment) joined by a waist, 0.5 m long.
    let limb = uv_mesh("two_lobe_limb", |theta, phi| {
        let lobes = 0.35 + 0.65 * (2.0 * theta).sin().powi(2);
        let r = 0.06 * lobes * (1.0 + 0.08 * (3.0 * phi).cos());
        vec3(
            r * theta.sin() * phi.cos(),
            r * theta.sin() * phi.sin(),
            0.25 * theta.cos(),
        )
    });
    vec![sphere, limb]
}

fn bounds(positions: &[Vec3]) -> (Vec3, Vec3) {
    positions
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        })
}

/// Points 1 % of the bounding-box diagonal off random surface points (either side).
fn near_points(mesh: &Mesh, rng: &mut Rng, count: usize) -> Vec<Vec3> {
    let (lo, hi) = bounds(&mesh.positions);
    let offset = 0.01 * (hi - lo).length();
    (0..count)
        .map(|_| {
            let t = ((rng.next_f32() * mesh.triangles.len() as f32) as usize)
                .min(mesh.triangles.len() - 1);
            let [a, b, c] = mesh.triangles[t].map(|v| mesh.positions[v as usize]);
            let (mut u, mut v) = (rng.next_f32(), rng.next_f32());
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let normal = (b - a).cross(c - a).normalize_or_zero();
            let side = if rng.next_f32() < 0.5 { -1.0 } else { 1.0 };
            a + (b - a) * u + (c - a) * v + normal * offset * side
        })
        .collect()
}

/// Points uniform in the bounding box (a joint centre deep inside the body).
fn bbox_points(mesh: &Mesh, rng: &mut Rng, count: usize) -> Vec<Vec3> {
    let (lo, hi) = bounds(&mesh.positions);
    (0..count)
        .map(|_| lo + (hi - lo) * vec3(rng.next_f32(), rng.next_f32(), rng.next_f32()))
        .collect()
}

/// The same triangles after a smooth non-rigid motion of about 1.5 % of the diagonal.
fn deformed(mesh: &Mesh) -> Vec<Vec3> {
    let (lo, hi) = bounds(&mesh.positions);
    let amplitude = 0.015 * (hi - lo).length();
    let k = 6.0 / (hi - lo).max_element();
    mesh.positions
        .iter()
        .map(|&p| p + amplitude * vec3((k * p.y).sin(), (k * p.z).cos(), (k * p.x).sin()))
        .collect()
}

fn to_parry(positions: &[Vec3]) -> Vec<Vector> {
    positions
        .iter()
        .map(|p| Vector::new(p.x, p.y, p.z))
        .collect()
}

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
        let mut bvh = TriangleBvh::build(&mesh.positions, &mesh.triangles).unwrap();
        group.bench_function(format!("{}/bvh_very_fast_rebuild", mesh.name), |b| {
            b.iter(|| {
                bvh.rebuild(black_box(&mesh.positions), &mesh.triangles)
                    .unwrap()
            })
        });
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
