//! `voltrack track` end to end on a capture-sized sequence: a 270-frame,
//! 65,000-triangle OBJ sequence from the demo generator (rebuilt every 5
//! frames), side by side with decoding alone and with tracking alone; and
//! the same frames as one Alembic archive (connectivity stored once per
//! rebuild, as Alembic does), decoded alone and tracked, with and without
//! the stages' preps (each rebuild's index and adjacency built ahead on a
//! background thread).
//!
//! ```text
//! cargo bench --bench pipeline
//! VOLTRACK_BENCH_FRAMES=90 VOLTRACK_BENCH_TRIANGLES=20000 cargo bench --bench pipeline
//! ```
//!
//! The sequence is written once to `target/bench-data/` and reused.

#[path = "../crates/io/tests/support/ogawa_writer.rs"]
mod ogawa_writer;

use std::path::{Path, PathBuf};
use std::time::Duration;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use voltrack::core::{FramePreps, StageTimings, TrackSystems};
use voltrack::io::demo::DemoLimb;
use voltrack::io::{AlembicSource, DecodeStats, FrameSource, MemorySource, ObjSequence, write_obj};
use voltrack::prelude::*;

fn env_usize(name: &str, default: usize) -> usize {
    std::env::var(name)
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(default)
}

fn demo() -> DemoLimb {
    DemoLimb {
        frames: env_usize("VOLTRACK_BENCH_FRAMES", 270),
        triangles: env_usize("VOLTRACK_BENCH_TRIANGLES", 65_000),
        remesh_every: 5,
        ..DemoLimb::default()
    }
}

fn sequence_dir(demo: &DemoLimb) -> PathBuf {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("target/bench-data")
        .join(format!("demo-{}f-{}t", demo.frames, demo.triangles));
    let complete = dir.join("complete");
    if !complete.exists() {
        std::fs::create_dir_all(&dir).unwrap();
        let mut source = demo.source();
        while let Some(frame) = source.next_frame() {
            let frame = frame.unwrap();
            write_obj(
                &dir.join(format!("frame_{:05}.obj", frame.frame_index)),
                &frame.positions,
                &frame.triangles,
            )
            .unwrap();
        }
        std::fs::write(&complete, "").unwrap();
    }
    dir
}

/// The demo's frames as one Alembic archive beside the OBJ folder.
fn alembic_archive(demo: &DemoLimb, frames: &[MeshFrame]) -> PathBuf {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("target/bench-data")
        .join(format!("demo-{}f-{}t.abc", demo.frames, demo.triangles));
    if !path.exists() {
        let samples: Vec<ogawa_writer::Sample> = frames
            .iter()
            .map(|f| {
                let p: Vec<[f32; 3]> = f.positions.iter().map(|v| v.to_array()).collect();
                ogawa_writer::Sample::from_triangles(&p, &f.triangles)
            })
            .collect();
        let bytes = ogawa_writer::mesh_archive_at(&samples, None, true, demo.fps);
        let partial = path.with_extension("abc.partial");
        std::fs::write(&partial, bytes).unwrap();
        std::fs::rename(&partial, &path).unwrap();
    }
    path
}

fn track(source: impl FrameSource + 'static, demo: &DemoLimb) -> Tracker {
    track_with(source, demo, Method::default())
}

fn track_with(source: impl FrameSource + 'static, demo: &DemoLimb, method: Method) -> Tracker {
    track_prepared(source, demo, method, true)
}

/// Tracks with the stages' preps (indices and adjacencies of rebuilt meshes
/// built ahead on a background thread), or with the stages doing that work themselves.
fn track_prepared(
    source: impl FrameSource + 'static,
    demo: &DemoLimb,
    method: Method,
    preps: bool,
) -> Tracker {
    let mut tracker = TrackerBuilder::new(source, demo.calibration())
        .method(method)
        .build()
        .unwrap();
    if !preps {
        tracker
            .pipeline_mut()
            .world_mut()
            .resource_mut::<FramePreps>()
            .take();
    }
    let run = tracker.run().unwrap();
    assert_eq!(run.frame_count(), demo.frames);
    tracker
}

fn report_shares(dir: &Path, demo: &DemoLimb) {
    let mut tracker = track(ObjSequence::open(dir, 30.0).unwrap(), demo);
    let world = tracker.pipeline_mut().world();
    let stages = world.resource::<StageTimings>();
    let decode = world.resource::<DecodeStats>().0.get();
    let total = stages.total().as_secs_f64();
    eprintln!(
        "one run of {} frames: {:.2} s in the pipeline, {:.2} s decoding and preparing on the background threads",
        demo.frames,
        total,
        decode.as_secs_f64()
    );
    for stage in TrackSystems::ALL {
        let s = stages.stage(stage).as_secs_f64();
        eprintln!(
            "  {stage:?}: {s:.3} s ({:.1} %)",
            100.0 * s / total.max(1e-12)
        );
    }
}

fn bench_pipeline(c: &mut Criterion) {
    let demo = demo();
    let dir = sequence_dir(&demo);
    report_shares(&dir, &demo);
    let frames: Vec<MeshFrame> = {
        let mut source = ObjSequence::open(&dir, 30.0).unwrap();
        std::iter::from_fn(|| source.next_frame())
            .map(Result::unwrap)
            .collect()
    };

    let mut group = c.benchmark_group(format!("track_{}x{}", demo.frames, demo.triangles));
    group.sample_size(10);
    group.measurement_time(Duration::from_secs(30));
    group.throughput(Throughput::Elements(demo.frames as u64));
    group.bench_function("obj_decode_only", |b| {
        b.iter(|| {
            let mut source = ObjSequence::open(&dir, 30.0).unwrap();
            let mut n = 0;
            while let Some(f) = source.next_frame() {
                n += f.unwrap().triangles.len();
            }
            n
        })
    });
    group.bench_function("track_in_memory", |b| {
        b.iter_batched(
            || MemorySource::new(frames.clone(), 30.0),
            |source| track(source, &demo),
            criterion::BatchSize::PerIteration,
        )
    });
    group.bench_function("track_obj_prefetched", |b| {
        b.iter(|| track(ObjSequence::open(&dir, 30.0).unwrap(), &demo))
    });
    // The published method in the same run: the default's cost is read against it.
    group.bench_function("track_obj_prefetched_paper", |b| {
        b.iter(|| track_with(ObjSequence::open(&dir, 30.0).unwrap(), &demo, Method::Paper))
    });
    let abc = alembic_archive(&demo, &frames);
    group.bench_function("alembic_decode_only", |b| {
        b.iter(|| {
            let mut source = AlembicSource::open(&abc, None).unwrap();
            let mut n = 0;
            while let Some(f) = source.next_frame() {
                n += f.unwrap().triangles.len();
            }
            n
        })
    });
    group.bench_function("track_alembic", |b| {
        b.iter(|| track(AlembicSource::open(&abc, None).unwrap(), &demo))
    });
    // The same, with the rebuilds' indices and adjacencies built by the
    // stages on the pipeline's thread: what the preps save.
    group.bench_function("track_alembic_without_preps", |b| {
        b.iter(|| {
            track_prepared(
                AlembicSource::open(&abc, None).unwrap(),
                &demo,
                Method::default(),
                false,
            )
        })
    });
    group.bench_function("track_alembic_paper", |b| {
        b.iter(|| {
            track_with(
                AlembicSource::open(&abc, None).unwrap(),
                &demo,
                Method::Paper,
            )
        })
    });
    group.finish();
}

criterion_group!(benches, bench_pipeline);
criterion_main!(benches);
