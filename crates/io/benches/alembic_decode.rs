//! Decoding every frame of a 270-frame, ~65k-triangle Alembic sequence.
//!
//! The sequence is written by the test writer into a temporary file (topology changes
//! every 9 frames, as in a volumetric capture). Set `VOLTRACK_ALEMBIC_BENCH=path.abc` to
//! time a real archive instead (`tools/alembic-fixtures/make_fixtures.py --bench DIR`
//! writes one with the reference library). The baseline in the same run copies the
//! decoded frames out of memory: the floor any reader pays to hand frames over.

#[path = "../tests/support/ogawa_writer.rs"]
mod ogawa_writer;

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use voltrack_core::MeshFrame;
use voltrack_io::{AlembicSource, FrameSource};

const FRAMES: usize = 270;
const TOPOLOGY_BLOCK: usize = 9;

/// Writes the synthetic sequence: 181 x 181 quads (65 522 triangles), the grid one
/// column wider in every other topology block.
fn write_sequence(dir: &tempfile::TempDir) -> PathBuf {
    let samples: Vec<ogawa_writer::Sample> = (0..FRAMES)
        .map(|f| ogawa_writer::grid(181 + (f / TOPOLOGY_BLOCK) % 2, 181, 0.1 * f as f32))
        .collect();
    let bytes = ogawa_writer::mesh_archive(&samples, None, true);
    let path = dir.path().join("bench_270.abc");
    std::fs::write(&path, bytes).expect("write the bench archive");
    path
}

/// Opens the archive and decodes every frame, handing each on (and dropping it) as a
/// pipeline would.
fn decode_all(path: &Path, mut each: impl FnMut(MeshFrame)) {
    let mut source = AlembicSource::open(path, None).expect("open the bench archive");
    while let Some(frame) = source.next_frame() {
        each(frame.expect("decode a frame"));
    }
}

fn bench(c: &mut Criterion) {
    let dir = tempfile::tempdir().expect("a temporary folder");
    let path = match std::env::var_os("VOLTRACK_ALEMBIC_BENCH") {
        Some(p) => PathBuf::from(p),
        None => write_sequence(&dir),
    };
    if !path.is_file() {
        eprintln!(
            "alembic_decode: skipped, {} does not exist (unset VOLTRACK_ALEMBIC_BENCH to use the synthetic sequence)",
            path.display()
        );
        return;
    }
    let mut reference = Vec::new();
    decode_all(&path, |f| reference.push(f));
    let frames = reference.len() as u64;
    let triangles = reference.first().map_or(0, MeshFrame::triangle_count);
    eprintln!(
        "alembic_decode: {frames} frames of ~{triangles} triangles from {}",
        path.display()
    );

    let mut group = c.benchmark_group("alembic_decode");
    group.throughput(Throughput::Elements(frames));
    group.sample_size(10);
    group.bench_function("all_frames", |b| {
        b.iter(|| decode_all(&path, |f| drop(black_box(f))))
    });
    group.bench_function("baseline_copy_frames", |b| {
        b.iter(|| reference.iter().for_each(|f| drop(black_box(f.clone()))))
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
