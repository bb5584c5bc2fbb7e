//! The `closest_point` comparisons again, robust to a busy machine: the
//! contenders run in alternation, in short batches, many rounds, and each
//! keeps its fastest batch. On a shared machine sequential criterion groups
//! see different loads; this prints ratios that hold up.
//!
//! `cargo bench -p voltrack-spatial --bench interleaved`

use std::hint::black_box;
use std::time::{Duration, Instant};

use parry3d::math::Vector;
use parry3d::query::PointQuery;
use parry3d::shape::TriMesh;
use voltrack_spatial::{BvhPreset, SurfaceQuery, TriangleBvh};

mod meshes;

use meshes::{Rng, bbox_points, deformed, meshes, near_points, to_parry};

const ROUNDS: usize = 40;
const BATCH: usize = 1_000;

/// Runs every contender once per round, in turn; returns each one's fastest run.
fn fastest_of(rounds: usize, contenders: &mut [&mut dyn FnMut()]) -> Vec<Duration> {
    let mut best = vec![Duration::MAX; contenders.len()];
    for _ in 0..rounds {
        for (run, best) in contenders.iter_mut().zip(&mut best) {
            let start = Instant::now();
            run();
            *best = (*best).min(start.elapsed());
        }
    }
    best
}

fn ms(d: Duration) -> f64 {
    d.as_secs_f64() * 1e3
}

fn main() {
    // `cargo bench` passes `--bench`; there is nothing to filter.
    let mut rng = Rng(11);
    for mesh in meshes() {
        println!("== {} ({} triangles)", mesh.name, mesh.triangles.len());

        // Builds: fresh per preset, rebuild into kept allocations, parry3d.
        let mut bvhs: Vec<TriangleBvh> = BvhPreset::ALL
            .iter()
            .map(|&p| TriangleBvh::build_with_preset(&mesh.positions, &mesh.triangles, p).unwrap())
            .collect();
        {
            let mut runs: Vec<Box<dyn FnMut()>> = Vec::new();
            for &preset in &BvhPreset::ALL {
                let m = &mesh;
                runs.push(Box::new(move || {
                    black_box(
                        TriangleBvh::build_with_preset(&m.positions, &m.triangles, preset).unwrap(),
                    );
                }));
            }
            for bvh in bvhs.iter_mut() {
                let m = &mesh;
                runs.push(Box::new(move || {
                    bvh.rebuild(black_box(&m.positions), &m.triangles).unwrap()
                }));
            }
            let m = &mesh;
            runs.push(Box::new(move || {
                black_box(TriMesh::new(to_parry(&m.positions), m.triangles.clone()).unwrap());
            }));
            let mut refs: Vec<&mut dyn FnMut()> = runs
                .iter_mut()
                .map(|r| &mut **r as &mut dyn FnMut())
                .collect();
            let t = fastest_of(12, &mut refs);
            let parry = t[t.len() - 1];
            for (i, preset) in BvhPreset::ALL.iter().enumerate() {
                println!(
                    "build   {:>9}: fresh {:6.2} ms  rebuild {:6.2} ms",
                    preset.name(),
                    ms(t[i]),
                    ms(t[BvhPreset::ALL.len() + i])
                );
            }
            println!("build   parry3d  : {:6.2} ms", ms(parry));
        }

        // Refit after a non-rigid deformation, against parry3d's set_vertices.
        {
            let moved = deformed(&mesh);
            let (rest_parry, moved_parry) = (to_parry(&mesh.positions), to_parry(&moved));
            let mut trimesh = TriMesh::new(rest_parry.clone(), mesh.triangles.clone()).unwrap();
            let t = {
                let mut runs: Vec<Box<dyn FnMut()>> = Vec::new();
                for bvh in bvhs.iter_mut() {
                    let (rest, moved) = (&mesh.positions, &moved);
                    let mut flip = false;
                    runs.push(Box::new(move || {
                        flip = !flip;
                        bvh.refit(black_box(if flip { moved } else { rest }))
                            .unwrap();
                    }));
                }
                let (rest_parry, moved_parry, trimesh) = (&rest_parry, &moved_parry, &mut trimesh);
                let mut flip = false;
                runs.push(Box::new(move || {
                    flip = !flip;
                    trimesh.set_vertices(black_box(if flip { moved_parry } else { rest_parry }));
                }));
                let mut refs: Vec<&mut dyn FnMut()> = runs
                    .iter_mut()
                    .map(|r| &mut **r as &mut dyn FnMut())
                    .collect();
                fastest_of(30, &mut refs)
            };
            let line: Vec<String> = BvhPreset::ALL
                .iter()
                .zip(&t)
                .map(|(p, d)| format!("{} {:.3} ms", p.name(), ms(*d)))
                .collect();
            println!(
                "refit   {}  | parry3d set_vertices {:.3} ms",
                line.join(", "),
                ms(t[t.len() - 1])
            );
            for bvh in bvhs.iter_mut() {
                bvh.refit(&mesh.positions).unwrap();
            }
        }

        // Queries.
        let trimesh = TriMesh::new(to_parry(&mesh.positions), mesh.triangles.clone()).unwrap();
        for (kind, points) in [
            ("near", near_points(&mesh, &mut rng, BATCH)),
            ("bbox", bbox_points(&mesh, &mut rng, BATCH)),
        ] {
            let mut runs: Vec<Box<dyn FnMut()>> = Vec::new();
            for bvh in &bvhs {
                let points = &points;
                runs.push(Box::new(move || {
                    for &q in points {
                        black_box(bvh.project_point(black_box(q)));
                    }
                }));
            }
            let (points_ref, trimesh_ref) = (&points, &trimesh);
            runs.push(Box::new(move || {
                for &q in points_ref {
                    black_box(
                        trimesh_ref
                            .project_local_point(black_box(Vector::new(q.x, q.y, q.z)), false),
                    );
                }
            }));
            let mut refs: Vec<&mut dyn FnMut()> = runs
                .iter_mut()
                .map(|r| &mut **r as &mut dyn FnMut())
                .collect();
            let t = fastest_of(ROUNDS, &mut refs);
            let per_query = |d: Duration| d.as_secs_f64() * 1e6 / BATCH as f64;
            let parry = per_query(t[t.len() - 1]);
            let line: Vec<String> = BvhPreset::ALL
                .iter()
                .zip(&t)
                .map(|(p, d)| {
                    format!(
                        "{} {:.2} µs ({:.2}×)",
                        p.name(),
                        per_query(*d),
                        per_query(*d) / parry
                    )
                })
                .collect();
            println!("query {kind}: {}  | parry3d {parry:.2} µs", line.join(", "));
        }
    }
}
