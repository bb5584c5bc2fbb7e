//! Decoding speed of each format through its `FrameSource`, side by side.
//!
//! The sequence is 270 frames (9 s at 30 fps) of a deforming sphere with about
//! 32,500 vertices and 65,000 triangles (the size of one volumetric-capture
//! frame), its mesh rebuilt every 9 frames as a capture's is (alternately 256
//! and 257 slices around). It is written into a temporary folder as OBJ, as
//! binary and ASCII PLY, and as one Alembic archive (by the test writer in
//! `tests/support/ogawa_writer.rs`), each format only when a benchmark that
//! reads it is run. Each benchmark decodes the whole sequence; throughput is
//! reported in frames per second, and the per-frame cost is what matters.
//! `VOLTRACK_DECODE_FRAMES=30` shortens the sequence for a quick run.
//!
//! The peers to beat read the same files: `tobj_load_obj` with tobj 4.0.5, the
//! usual Rust OBJ loader, and `ply_rs_bw_read_ply` with ply-rs-bw 4.0.1, the
//! maintained Rust PLY crate, into its generic records. Neither tracks
//! topology nor validates, so they do less work than the sources. The
//! baseline `copy_decoded_frames` clones the decoded frames out of memory: the
//! floor any reader pays to hand frames over.
//!
//! `obj_frame_parse` parses one such frame (2.2 MB of OBJ text) from memory
//! and reports MB/s: `voltrack_1_thread` and `voltrack_all_threads` (the
//! parser split across every core), `line_by_line` (the reader it replaced,
//! kept in `tests/support/obj_reference.rs`) and `tobj` (`load_obj_buf`).
//! Before those it prints MB per core-second for the one-thread parsers (40
//! parses each, timed by the thread's own run time): on a shared machine wall
//! time also counts the time other processes held the core.
//!
//! `VOLTRACK_ALEMBIC_BENCH=path.abc` also times a real archive
//! (`tools/alembic-fixtures/make_fixtures.py --bench DIR` writes one with the
//! reference library) as `alembic_external`.
//!
//! ```text
//! cargo bench -p voltrack-io --bench decode -- --warm-up-time 1 --measurement-time 3
//! cargo bench -p voltrack-io --bench decode -- --warm-up-time 1 --measurement-time 3 'obj_sequence|ply_binary|alembic_archive|copy'
//! cargo bench -p voltrack-io --bench decode -- --warm-up-time 1 --measurement-time 3 obj_frame_parse
//! ```

#[path = "../tests/support/obj_reference.rs"]
mod obj_reference;
#[path = "../tests/support/ogawa_writer.rs"]
mod ogawa_writer;
#[path = "../tests/support/sphere.rs"]
mod sphere;

use std::cell::OnceCell;
use std::hint::black_box;
use std::path::{Path, PathBuf};

use criterion::{Criterion, SamplingMode, Throughput, criterion_group, criterion_main};
use glam::Vec3;
use voltrack_core::MeshFrame;
use voltrack_io::{
    AlembicSource, FrameSource, ObjSequence, PlyEncoding, PlySequence, write_obj, write_ply,
};

use sphere::{SLICES, STACKS, sphere_positions, sphere_triangles};

const DEFAULT_FRAMES: usize = 270;
const FPS: f64 = 30.0;
/// Frames between mesh rebuilds.
const TOPOLOGY_BLOCK: usize = 9;

/// The frame count: `VOLTRACK_DECODE_FRAMES`, else 270.
fn frame_count() -> usize {
    match std::env::var("VOLTRACK_DECODE_FRAMES") {
        Ok(v) => v
            .parse()
            .ok()
            .filter(|&n| n > 0)
            .unwrap_or_else(|| panic!("VOLTRACK_DECODE_FRAMES={v} is not a positive number")),
        Err(_) => DEFAULT_FRAMES,
    }
}

/// Slices around the sphere at frame `f`: the mesh changes every block.
fn slices_at(f: usize) -> u32 {
    SLICES + ((f / TOPOLOGY_BLOCK) % 2) as u32
}

/// The sequence's files, each format written the first time it is asked for.
struct Fixture {
    dir: tempfile::TempDir,
    frames: usize,
    obj: OnceCell<PathBuf>,
    ply_binary: OnceCell<PathBuf>,
    ply_ascii: OnceCell<PathBuf>,
    alembic: OnceCell<PathBuf>,
}

impl Fixture {
    fn new(frames: usize) -> Self {
        Self {
            dir: tempfile::tempdir().expect("temporary folder"),
            frames,
            obj: OnceCell::new(),
            ply_binary: OnceCell::new(),
            ply_ascii: OnceCell::new(),
            alembic: OnceCell::new(),
        }
    }

    /// Triangles in the whole sequence.
    fn triangle_total(&self) -> usize {
        (0..self.frames)
            .map(|f| 2 * slices_at(f) as usize * (STACKS as usize - 1))
            .sum()
    }

    /// A folder with frame `f` written by `write` as `frame_NNNN.<extension>`.
    fn folder(
        &self,
        name: &str,
        extension: &str,
        write: impl Fn(&Path, &[Vec3], &[[u32; 3]]),
    ) -> PathBuf {
        let folder = self.dir.path().join(name);
        std::fs::create_dir(&folder).expect("sub-folder");
        for f in 0..self.frames {
            let slices = slices_at(f);
            let file = folder.join(format!("frame_{f:04}.{extension}"));
            write(
                &file,
                &sphere_positions(f, slices),
                &sphere_triangles(slices),
            );
        }
        folder
    }

    fn obj(&self) -> &Path {
        self.obj.get_or_init(|| {
            self.folder("obj", "obj", |file, p, t| {
                write_obj(file, p, t).expect("write obj");
            })
        })
    }

    fn ply_folder(&self, name: &str, encoding: PlyEncoding) -> PathBuf {
        self.folder(name, "ply", |file, p, t| {
            write_ply(file, p, t, encoding).expect("write ply");
        })
    }

    fn ply_binary(&self) -> &Path {
        self.ply_binary
            .get_or_init(|| self.ply_folder("ply_binary", PlyEncoding::BinaryLittleEndian))
    }

    fn ply_ascii(&self) -> &Path {
        self.ply_ascii
            .get_or_init(|| self.ply_folder("ply_ascii", PlyEncoding::Ascii))
    }

    /// One archive at 30 fps; equal connectivity is stored once, as Alembic does.
    fn alembic(&self) -> &Path {
        self.alembic.get_or_init(|| {
            let samples: Vec<ogawa_writer::Sample> = (0..self.frames)
                .map(|f| {
                    let slices = slices_at(f);
                    let p: Vec<[f32; 3]> = sphere_positions(f, slices)
                        .iter()
                        .map(|v| v.to_array())
                        .collect();
                    ogawa_writer::Sample::from_triangles(&p, &sphere_triangles(slices))
                })
                .collect();
            let path = self.dir.path().join("sequence.abc");
            let bytes = ogawa_writer::mesh_archive_at(&samples, None, true, FPS);
            std::fs::write(&path, bytes).expect("write the archive");
            path
        })
    }
}

/// Decodes every frame, dropping each as a pipeline would once it is used;
/// returns the triangles seen.
fn drain(mut source: impl FrameSource) -> usize {
    let mut triangles = 0;
    while let Some(frame) = source.next_frame() {
        triangles += black_box(frame.expect("frame decodes")).triangles.len();
    }
    triangles
}

fn alembic(path: &Path) -> AlembicSource {
    AlembicSource::open(path, None).expect("open the archive")
}

fn decode(c: &mut Criterion) {
    let fixture = Fixture::new(frame_count());
    let expected = fixture.triangle_total();
    let mut group = c.benchmark_group("decode_65k_triangles");
    group.throughput(Throughput::Elements(fixture.frames as u64));
    // Each iteration is a whole sequence (seconds): the fewest samples, one
    // iteration each, keep a run short.
    group.sample_size(10);
    group.sampling_mode(SamplingMode::Flat);

    group.bench_function("obj_sequence", |b| {
        let dir = fixture.obj();
        b.iter(|| {
            let n = drain(ObjSequence::open(dir, FPS).expect("open"));
            assert_eq!(n, expected);
        });
    });
    group.bench_function("ply_binary_le_sequence", |b| {
        let dir = fixture.ply_binary();
        b.iter(|| {
            let n = drain(PlySequence::open(dir, FPS).expect("open"));
            assert_eq!(n, expected);
        });
    });
    group.bench_function("ply_ascii_sequence", |b| {
        let dir = fixture.ply_ascii();
        b.iter(|| {
            let n = drain(PlySequence::open(dir, FPS).expect("open"));
            assert_eq!(n, expected);
        });
    });
    group.bench_function("alembic_archive", |b| {
        let path = fixture.alembic();
        b.iter(|| {
            let n = drain(alembic(path));
            assert_eq!(n, expected);
        });
    });

    group.bench_function("tobj_load_obj", |b| {
        let files = ObjSequence::open(fixture.obj(), FPS)
            .expect("sequence")
            .files()
            .to_vec();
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
    group.bench_function("ply_rs_bw_read_ply", |b| {
        let files = PlySequence::open(fixture.ply_binary(), FPS)
            .expect("sequence")
            .files()
            .to_vec();
        let parser = ply_rs_bw::parser::Parser::<ply_rs_bw::ply::DefaultElement>::new();
        b.iter(|| {
            let mut n = 0;
            for file in &files {
                let mut f = std::io::BufReader::new(std::fs::File::open(file).expect("file"));
                let ply = parser.read_ply(&mut f).expect("ply-rs-bw reads the file");
                n += ply.payload.get("face").map_or(0, Vec::len);
            }
            assert_eq!(n, expected);
        });
    });

    group.bench_function("copy_decoded_frames", |b| {
        let mut frames = Vec::with_capacity(fixture.frames);
        let mut source = alembic(fixture.alembic());
        while let Some(frame) = source.next_frame() {
            frames.push(frame.expect("frame decodes"));
        }
        b.iter(|| {
            let n: usize = frames
                .iter()
                .map(|f| black_box(f.clone()).triangles.len())
                .sum();
            assert_eq!(n, expected);
        });
    });

    if let Some(path) = std::env::var_os("VOLTRACK_ALEMBIC_BENCH").map(PathBuf::from) {
        external_alembic(&mut group, &path);
    }
    group.finish();
}

/// Times a real archive, at its own frame count.
fn external_alembic(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    path: &Path,
) {
    if !path.is_file() {
        eprintln!(
            "decode: alembic_external skipped, {} does not exist",
            path.display()
        );
        return;
    }
    let mut first: Option<MeshFrame> = None;
    let mut frames = 0u64;
    let mut source = alembic(path);
    while let Some(frame) = source.next_frame() {
        let frame = frame.expect("frame decodes");
        frames += 1;
        first.get_or_insert(frame);
    }
    eprintln!(
        "decode: alembic_external is {frames} frames of ~{} triangles from {}",
        first.as_ref().map_or(0, MeshFrame::triangle_count),
        path.display()
    );
    group.throughput(Throughput::Elements(frames));
    group.bench_function("alembic_external", |b| {
        b.iter(|| drain(alembic(path)));
    });
}

/// One 65k-triangle OBJ frame parsed from memory, in MB/s.
fn obj_frame(c: &mut Criterion) {
    let slices = slices_at(0);
    let text =
        voltrack_io::obj::obj_string(&sphere_positions(0, slices), &sphere_triangles(slices));
    let bytes = text.as_bytes();
    let expected = sphere_triangles(slices).len();
    let path = Path::new("frame.obj");
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    eprintln!(
        "decode: obj_frame_parse is {:.2} MB, {expected} triangles; {threads} threads",
        bytes.len() as f64 / 1e6
    );
    report_cpu_throughput(bytes, expected, path);
    let mut group = c.benchmark_group("obj_frame_parse");
    group.throughput(Throughput::Bytes(bytes.len() as u64));
    group.bench_function("voltrack_1_thread", |b| {
        b.iter(|| {
            let m = voltrack_io::obj::parse_obj_threads(black_box(bytes), path, 1).expect("parses");
            assert_eq!(m.triangles.len(), expected);
        });
    });
    group.bench_function("voltrack_all_threads", |b| {
        b.iter(|| {
            let m = voltrack_io::obj::parse_obj_threads(black_box(bytes), path, threads)
                .expect("parses");
            assert_eq!(m.triangles.len(), expected);
        });
    });
    group.bench_function("line_by_line", |b| {
        b.iter(|| {
            let m = obj_reference::parse_obj_line_by_line(black_box(bytes), path).expect("parses");
            assert_eq!(m.triangles.len(), expected);
        });
    });
    group.bench_function("tobj", |b| {
        b.iter(|| {
            let (models, _) =
                tobj::load_obj_buf(&mut black_box(bytes), &tobj::GPU_LOAD_OPTIONS, |_| {
                    Err(tobj::LoadError::OpenFileFailed)
                })
                .expect("tobj parses");
            assert_eq!(models[0].mesh.indices.len() / 3, expected);
        });
    });
    group.finish();
}

/// Nanoseconds this thread has run on a core (Linux: `/proc/thread-self/schedstat`).
fn thread_cpu_ns() -> Option<u64> {
    let stat = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    stat.split_whitespace().next()?.parse().ok()
}

/// MB per second of the thread's own core time, for one-thread parsers: on a
/// shared machine wall time also counts the time other processes had the core.
fn report_cpu_throughput(bytes: &[u8], expected: usize, path: &Path) {
    const RUNS: usize = 40;
    let parsers: [(&str, &dyn Fn() -> usize); 3] = [
        ("voltrack_1_thread", &|| {
            voltrack_io::obj::parse_obj_threads(black_box(bytes), path, 1)
                .expect("parses")
                .triangles
                .len()
        }),
        ("line_by_line", &|| {
            obj_reference::parse_obj_line_by_line(black_box(bytes), path)
                .expect("parses")
                .triangles
                .len()
        }),
        ("tobj", &|| {
            let (models, _) =
                tobj::load_obj_buf(&mut black_box(bytes), &tobj::GPU_LOAD_OPTIONS, |_| {
                    Err(tobj::LoadError::OpenFileFailed)
                })
                .expect("tobj parses");
            models[0].mesh.indices.len() / 3
        }),
    ];
    for (name, parse) in parsers {
        assert_eq!(parse(), expected);
        let (Some(cpu0), wall0) = (thread_cpu_ns(), std::time::Instant::now()) else {
            return;
        };
        for _ in 0..RUNS {
            assert_eq!(parse(), expected);
        }
        let wall = wall0.elapsed().as_secs_f64();
        let cpu = (thread_cpu_ns().unwrap_or(cpu0) - cpu0) as f64 * 1e-9;
        let mb = (RUNS * bytes.len()) as f64 / 1e6;
        eprintln!(
            "decode: obj_frame_parse/{name}: {:.0} MB per core-second ({:.0} MB/s wall, {:.0} % of a core)",
            mb / cpu.max(1e-9),
            mb / wall,
            100.0 * cpu / wall
        );
    }
}

criterion_group!(benches, decode, obj_frame);
criterion_main!(benches);
