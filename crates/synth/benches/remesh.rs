//! Rebuilding CesiumMan's posed surface (1.75 m tall) at a few triangle targets,
//! with the BVH and, as the baseline at the small target, the brute-force index.

use criterion::{Criterion, criterion_group, criterion_main};
use voltrack_io::gltf::Character;
use voltrack_spatial::{BruteForceIndex, TriangleBvh};
use voltrack_synth::remesh::remesh_to_target;

fn bench(c: &mut Criterion) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../io/tests/fixtures/gltf/CesiumMan.glb");
    let man = Character::load(&path).expect("fixture");
    let mut surface = Vec::new();
    man.posed_positions(&man.pose_at(0.0), &mut surface);
    let (lo, hi) = surface
        .iter()
        .fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), p| {
            (lo.min(p.y), hi.max(p.y))
        });
    let scale = 1.75 / (hi - lo);
    for p in &mut surface {
        *p *= scale;
    }
    let triangles = man.triangles();
    // Start from the voxel the search settles on, so each sample is one rebuild.
    for target in [20_000usize, 65_000] {
        let voxel = remesh_to_target::<TriangleBvh>(&surface, triangles, target, None, 4 << 30)
            .expect("remesh")
            .voxel;
        let mut group = c.benchmark_group(format!("remesh_{target}"));
        group.sample_size(10);
        group.bench_function("bvh", |b| {
            b.iter(|| {
                remesh_to_target::<TriangleBvh>(&surface, triangles, target, Some(voxel), 4 << 30)
            })
        });
        // The brute-force baseline takes seconds a rebuild: only at the small target.
        if target <= 20_000 {
            group.bench_function("brute_force", |b| {
                b.iter(|| {
                    remesh_to_target::<BruteForceIndex>(
                        &surface,
                        triangles,
                        target,
                        Some(voxel),
                        4 << 30,
                    )
                })
            });
        }
        group.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
