//! Decoding speed of each format through its `FrameSource`, side by side.
//!
//! The sequence is 30 frames of a deforming sphere with 32,514 vertices and
//! 65,024 triangles (the size of one volumetric-capture frame), written into a
//! temporary folder as OBJ and as PLY. Each benchmark decodes the whole
//! sequence; throughput is reported in frames per second, and the per-frame
//! cost is what matters (a capture is hundreds of frames of this size). The
//! frame count only has to be large enough to hide opening the sequence.
//!
//! The peers to beat read the same files: `tobj_load_obj` with tobj 4.0.5, the
//! usual Rust OBJ loader, and `ply_rs_bw_read_ply` with ply-rs-bw 4.0.1, the
//! maintained Rust PLY crate, into its generic records. Neither tracks
//! topology nor validates, so they do less work than the sources.
//!
//! ```text
//! cargo bench -p voltrack-io --bench decode -- --warm-up-time 1 --measurement-time 3
//! ```

use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use voltrack_io::{FrameSource, ObjSequence, PlyEncoding, PlySequence, write_obj, write_ply};

const FRAMES: usize = 30;
const STACKS: u32 = 128;
const SLICES: u32 = 256;

/// A UV sphere with pole fans: `(STACKS - 1) * SLICES + 2` vertices and
/// `2 * SLICES * (STACKS - 1)` triangles.
fn sphere_triangles() -> Vec<[u32; 3]> {
    let ring = |s: u32, j: u32| 1 + (s - 1) * SLICES + j % SLICES;
    let south = 1 + (STACKS - 1) * SLICES;
    let mut tris = Vec::new();
    for j in 0..SLICES {
        tris.push([0, ring(1, j), ring(1, j + 1)]);
        tris.push([south, ring(STACKS - 1, j + 1), ring(STACKS - 1, j)]);
    }
    for s in 1..STACKS - 1 {
        for j in 0..SLICES {
            let (a, b, c, d) = (
                ring(s, j),
                ring(s, j + 1),
                ring(s + 1, j),
                ring(s + 1, j + 1),
            );
            tris.push([a, c, b]);
            tris.push([b, c, d]);
        }
    }
    tris
}

/// The sphere at frame `f`: its radius ripples with latitude, longitude and time.
fn sphere_positions(f: usize) -> Vec<Vec3> {
    let t = f as f32 * 0.1;
    let point = |theta: f32, phi: f32| {
        let r = 1.0 + 0.05 * (3.0 * theta + t).sin() * (2.0 * phi - t).cos();
        r * Vec3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        )
    };
    let mut p = vec![point(0.0, 0.0)];
    for s in 1..STACKS {
        let theta = std::f32::consts::PI * s as f32 / STACKS as f32;
        for j in 0..SLICES {
            p.push(point(
                theta,
                std::f32::consts::TAU * j as f32 / SLICES as f32,
            ));
        }
    }
    p.push(point(std::f32::consts::PI, 0.0));
    p
}

struct Fixture {
    _dir: tempfile::TempDir,
    obj: PathBuf,
    ply_binary: PathBuf,
    ply_ascii: PathBuf,
}

fn write_fixture() -> Fixture {
    let dir = tempfile::tempdir().expect("temporary folder");
    let sub = |name: &str| {
        let p = dir.path().join(name);
        std::fs::create_dir(&p).expect("sub-folder");
        p
    };
    let (obj, ply_binary, ply_ascii) = (sub("obj"), sub("ply_le"), sub("ply_ascii"));
    let triangles = sphere_triangles();
    for f in 0..FRAMES {
        let positions = sphere_positions(f);
        let name = format!("frame_{f:04}");
        write_obj(&obj.join(format!("{name}.obj")), &positions, &triangles).expect("obj");
        let binary = ply_binary.join(format!("{name}.ply"));
        write_ply(
            &binary,
            &positions,
            &triangles,
            PlyEncoding::BinaryLittleEndian,
        )
        .expect("ply");
        let ascii = ply_ascii.join(format!("{name}.ply"));
        write_ply(&ascii, &positions, &triangles, PlyEncoding::Ascii).expect("ply");
    }
    Fixture {
        _dir: dir,
        obj,
        ply_binary,
        ply_ascii,
    }
}

fn drain(mut source: impl FrameSource) -> usize {
    let mut triangles = 0;
    while let Some(frame) = source.next_frame() {
        triangles += black_box(frame.expect("frame decodes")).triangles.len();
    }
    triangles
}

fn obj_files(dir: &Path) -> Vec<PathBuf> {
    ObjSequence::open(dir, 30.0)
        .expect("sequence")
        .files()
        .to_vec()
}

fn decode(c: &mut Criterion) {
    let fixture = write_fixture();
    let expected = FRAMES * sphere_triangles().len();
    let mut group = c.benchmark_group("decode_65k_triangles");
    group.throughput(Throughput::Elements(FRAMES as u64));
    group.sample_size(10);

    group.bench_function("obj_sequence", |b| {
        b.iter(|| {
            let n = drain(ObjSequence::open(&fixture.obj, 30.0).expect("open"));
            assert_eq!(n, expected);
        });
    });
    group.bench_function("ply_binary_le_sequence", |b| {
        b.iter(|| {
            let n = drain(PlySequence::open(&fixture.ply_binary, 30.0).expect("open"));
            assert_eq!(n, expected);
        });
    });
    group.bench_function("ply_ascii_sequence", |b| {
        b.iter(|| {
            let n = drain(PlySequence::open(&fixture.ply_ascii, 30.0).expect("open"));
            assert_eq!(n, expected);
        });
    });

    let files = obj_files(&fixture.obj);
    group.bench_function("tobj_load_obj", |b| {
        b.iter(|| {
            let mut n = 0;
            for file in &files {
                let (models, _) =
                    tobj::load_obj(file, &tobj::GPU_LOAD_OPTIONS).expect("tobj reads the file");
                n += models
                    .iter()
                    .map(|m| m.mesh.indices.len() / 3)
                    .sum::<usize>();
            }
            assert_eq!(n, expected);
        });
    });

    let ply_files = PlySequence::open(&fixture.ply_binary, 30.0)
        .expect("sequence")
        .files()
        .to_vec();
    group.bench_function("ply_rs_bw_read_ply", |b| {
        let parser = ply_rs_bw::parser::Parser::<ply_rs_bw::ply::DefaultElement>::new();
        b.iter(|| {
            let mut n = 0;
            for file in &ply_files {
                let mut f = std::io::BufReader::new(std::fs::File::open(file).expect("file"));
                let ply = parser.read_ply(&mut f).expect("ply-rs-bw reads the file");
                n += ply.payload.get("face").map_or(0, Vec::len);
            }
            assert_eq!(n, expected);
        });
    });

    // ALEMBIC: add the Alembic source here, decoding the same 30 frames
    // (written as one `.abc` archive) through its `FrameSource`.

    group.finish();
}

criterion_group!(benches, decode);
criterion_main!(benches);
