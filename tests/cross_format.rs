//! One sequence, four formats, one answer: frames taken from a skinned glTF
//! character are written as an OBJ sequence, a binary PLY sequence and an
//! Alembic archive, each input is opened with `open_sequence` and tracked with
//! the same calibration, and the `joints.csv` outputs are compared.
//!
//! What must agree, and why:
//! - Positions are bit-identical. Every writer stores the `f32` coordinates
//!   exactly (OBJ as the shortest decimal that reads back to the same `f32`,
//!   PLY and Alembic as the raw floats), vertex order and triangles are kept,
//!   and the tracker is deterministic, so the `x,y,z` columns match as text.
//! - Times agree to float rounding. OBJ, PLY and glTF frames are at `i / fps`;
//!   Alembic's uniform time sampling stores a step of `1 / fps` and gives
//!   `i * (1 / fps)`, which may differ from `i / fps` in the last bit.
//! - An Alembic mesh under an animated Xform (stored in the Xform's space and
//!   moved back to world space by the reader, in f64 then rounded to f32)
//!   agrees only to within float rounding of the positions.
//!
//! The second case is a sequence whose mesh is rebuilt every 3 frames (the
//! built-in demo arm) across OBJ, PLY and Alembic; glTF cannot change its
//! triangles, so it is not part of that case.

#[path = "../crates/io/tests/support/ogawa_writer.rs"]
mod ogawa_writer;

use std::path::{Path, PathBuf};

use glam::Vec3;
use voltrack::TrackerBuilder;
use voltrack::core::MeshFrame;
use voltrack::export::joints_csv;
use voltrack::io::calibration::{AnchorSpec, Calibration, JointCalibration};
use voltrack::io::demo::DemoLimb;
use voltrack::io::gltf::GltfSource;
use voltrack::io::{FrameSource, OpenOptions, PlyEncoding, open_sequence, write_obj, write_ply};

const FPS: f64 = 30.0;
// 24 frames: at 30 fps, frame 23 is the first where `23 * (1 / 30)` and `23 / 30`
// differ (by one bit), so the Alembic times are compared where they round apart.
const GLTF_FRAMES: usize = 24;

fn character_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/io/tests/fixtures/gltf/RiggedFigure.glb")
}

fn decode_all(mut source: impl FrameSource) -> Vec<MeshFrame> {
    std::iter::from_fn(|| source.next_frame())
        .map(|f| f.expect("frame decodes"))
        .collect()
}

/// The inputs a sequence was written to.
struct Written {
    obj: PathBuf,
    ply: PathBuf,
    alembic: PathBuf,
}

/// Writes `frames` as `obj/frame_NNNN.obj`, `ply/frame_NNNN.ply` (binary) and
/// `take.abc` (at `FPS`, from 0 s) under `dir`.
fn write_formats(dir: &Path, frames: &[MeshFrame]) -> Written {
    let written = Written {
        obj: dir.join("obj"),
        ply: dir.join("ply"),
        alembic: dir.join("take.abc"),
    };
    std::fs::create_dir(&written.obj).unwrap();
    std::fs::create_dir(&written.ply).unwrap();
    for (i, f) in frames.iter().enumerate() {
        let name = format!("frame_{i:04}");
        write_obj(
            &written.obj.join(format!("{name}.obj")),
            &f.positions,
            &f.triangles,
        )
        .unwrap();
        write_ply(
            &written.ply.join(format!("{name}.ply")),
            &f.positions,
            &f.triangles,
            PlyEncoding::BinaryLittleEndian,
        )
        .unwrap();
    }
    let bytes = ogawa_writer::mesh_archive_at(&samples(frames, None), None, true, FPS);
    std::fs::write(&written.alembic, bytes).unwrap();
    written
}

/// Alembic samples of `frames`, positions moved by `-offset[i]` when the mesh is
/// to sit under an Xform translating it by `offset[i]`.
fn samples(frames: &[MeshFrame], offset: Option<&[[f64; 3]]>) -> Vec<ogawa_writer::Sample> {
    frames
        .iter()
        .enumerate()
        .map(|(i, f)| {
            let shift = offset.map_or(Vec3::ZERO, |t| glam::DVec3::from_array(t[i]).as_vec3());
            let positions: Vec<[f32; 3]> = f
                .positions
                .iter()
                .map(|&p| (p - shift).to_array())
                .collect();
            ogawa_writer::Sample::from_triangles(&positions, &f.triangles)
        })
        .collect()
}

fn open(input: &Path) -> Box<dyn FrameSource> {
    open_sequence(input, &OpenOptions::new(FPS)).expect("input opens")
}

/// Tracks `source` and returns its `joints.csv`.
fn track(source: Box<dyn FrameSource>, calibration: &Calibration) -> String {
    let mut tracker = TrackerBuilder::new(source, calibration.clone())
        .build()
        .expect("tracker builds");
    joints_csv(&tracker.run().expect("tracking runs"))
}

/// One `joints.csv` row.
#[derive(Debug)]
struct Row {
    frame: String,
    time_s: f64,
    joint: String,
    xyz: [String; 3],
}

fn rows(csv: &str) -> Vec<Row> {
    let mut lines = csv.lines();
    assert_eq!(
        lines.next(),
        Some("frame,time,joint,x,y,z,confidence,flag,filled")
    );
    lines
        .map(|line| {
            let cells: Vec<&str> = line.split(',').collect();
            assert_eq!(cells.len(), 9, "{line}");
            Row {
                frame: cells[0].to_owned(),
                time_s: cells[1].parse().unwrap(),
                joint: cells[2].to_owned(),
                xyz: [cells[3], cells[4], cells[5]].map(str::to_owned),
            }
        })
        .collect()
}

fn xyz(row: &Row) -> Vec3 {
    let [x, y, z] = row.xyz.each_ref().map(|c| c.parse::<f32>().unwrap());
    Vec3::new(x, y, z)
}

/// Largest time difference, largest position difference, and whether every
/// position matches as text. Panics unless frames and joints line up.
fn compare(name: &str, reference: &[Row], other: &[Row]) -> (f64, f32, bool) {
    assert_eq!(reference.len(), other.len(), "{name}: row count");
    let (mut dt, mut dp, mut same_text) = (0.0f64, 0.0f32, true);
    for (a, b) in reference.iter().zip(other) {
        assert_eq!((&a.frame, &a.joint), (&b.frame, &b.joint), "{name}");
        dt = dt.max((a.time_s - b.time_s).abs());
        dp = dp.max(xyz(a).distance(xyz(b)));
        same_text &= a.xyz == b.xyz;
    }
    (dt, dp, same_text)
}

/// A pair for each joint of the character on frame 0: the vertex nearest the
/// joint and the vertex nearest its mirror image through the joint.
fn character_calibration(source: &GltfSource, frame0: &MeshFrame) -> Calibration {
    let character = source.character();
    let centres = character.joint_positions(&character.pose_at(0.0));
    let nearest = |target: Vec3| -> u32 {
        let mut best = (f32::INFINITY, 0);
        for (i, p) in frame0.positions.iter().enumerate() {
            let d = p.distance_squared(target);
            if d < best.0 {
                best = (d, i as u32);
            }
        }
        best.1
    };
    let mut joints = Vec::new();
    for (name, &c) in character.joint_names().into_iter().zip(&centres) {
        let a = nearest(c);
        let b = nearest(2.0 * c - frame0.positions[a as usize]);
        if a != b && !joints.iter().any(|j: &JointCalibration| j.name == name) {
            joints.push(JointCalibration::new(
                name,
                AnchorSpec::Vertex(a),
                AnchorSpec::Vertex(b),
            ));
        }
    }
    Calibration {
        joints,
        frame1: Vec::new(),
    }
}

/// Every decoded sequence has the reference's meshes, frame for frame, and
/// its times to float rounding.
fn assert_same_frames(name: &str, reference: &[MeshFrame], other: &[MeshFrame]) {
    assert_eq!(reference.len(), other.len(), "{name}: frame count");
    for (i, (a, b)) in reference.iter().zip(other).enumerate() {
        assert_eq!(a.frame_index, b.frame_index, "{name}: frame {i}");
        assert!(
            (a.time_s - b.time_s).abs() < 1e-12,
            "{name}: frame {i} at {} s, not {} s",
            b.time_s,
            a.time_s
        );
        assert!(a.positions == b.positions, "{name}: frame {i} positions");
        assert!(a.triangles == b.triangles, "{name}: frame {i} triangles");
    }
}

/// Which frames start a new topology (by the frames' keys, whose values each
/// format numbers its own way).
fn topology_changes(frames: &[MeshFrame]) -> Vec<usize> {
    frames
        .windows(2)
        .enumerate()
        .filter(|(_, w)| w[0].topology != w[1].topology)
        .map(|(i, _)| i + 1)
        .collect()
}

#[test]
fn a_gltf_character_tracks_the_same_from_obj_ply_and_alembic() {
    let dir = tempfile::tempdir().unwrap();
    let gltf = character_path();
    let mut source = GltfSource::open(&gltf, FPS, Some(GLTF_FRAMES)).unwrap();
    let frames: Vec<MeshFrame> = std::iter::from_fn(|| source.next_frame())
        .map(Result::unwrap)
        .collect();
    let calibration = character_calibration(&source, &frames[0]);
    assert_eq!(frames.len(), GLTF_FRAMES);
    assert!(
        calibration.joints.len() >= 5,
        "{} joints",
        calibration.joints.len()
    );
    let written = write_formats(dir.path(), &frames);
    // The same sequence under an Xform that slides it along x over time.
    let offset: Vec<[f64; 3]> = (0..frames.len())
        .map(|i| [0.25 + 0.01 * i as f64, -0.5, 0.125])
        .collect();
    let under_xform = dir.path().join("under_xform.abc");
    std::fs::write(
        &under_xform,
        ogawa_writer::mesh_archive_at(&samples(&frames, Some(&offset)), Some(&offset), true, FPS),
    )
    .unwrap();

    for (name, input) in [
        ("OBJ", &written.obj),
        ("PLY", &written.ply),
        ("Alembic", &written.alembic),
    ] {
        assert_same_frames(name, &frames, &decode_all(open(input)));
    }

    let options = OpenOptions {
        frames: Some(GLTF_FRAMES),
        ..OpenOptions::new(FPS)
    };
    let reference = track(open_sequence(&gltf, &options).unwrap(), &calibration);
    let reference_rows = rows(&reference);
    assert_eq!(
        reference_rows.len(),
        GLTF_FRAMES * calibration.joints.len(),
        "every joint on every frame"
    );
    // The character moves, so equal outputs are not equal by being constant.
    let travel = reference_rows
        .iter()
        .zip(&reference_rows[reference_rows.len() - calibration.joints.len()..])
        .map(|(first, last)| xyz(first).distance(xyz(last)))
        .fold(0.0f32, f32::max);
    assert!(travel > 0.01, "joints move by at most {travel}");

    for (name, input) in [("OBJ", &written.obj), ("PLY", &written.ply)] {
        // Same positions, same `i / fps` times: the very same file.
        assert_eq!(track(open(input), &calibration), reference, "{name}");
    }
    let alembic = rows(&track(open(&written.alembic), &calibration));
    let (dt, dp, same_text) = compare("Alembic", &reference_rows, &alembic);
    assert!(same_text && dp == 0.0, "Alembic positions differ by {dp}");
    assert!(dt < 1e-12, "Alembic times differ by {dt} s");

    let moved = rows(&track(open(&under_xform), &calibration));
    let (dt, dp, _) = compare("Alembic under an Xform", &reference_rows, &moved);
    assert!(dt < 1e-12, "Alembic under an Xform: times differ by {dt} s");
    // Positions round twice (into the Xform's space, back to world); tracking
    // keeps that at the scale of an f32 ulp of the coordinates.
    assert!(
        dp < 1e-5,
        "Alembic under an Xform: positions differ by {dp}"
    );
}

#[test]
fn a_remeshed_sequence_tracks_the_same_from_obj_ply_and_alembic() {
    let demo = DemoLimb {
        frames: 24,
        triangles: 3_000,
        remesh_every: 3,
        ..DemoLimb::default()
    };
    assert_eq!(demo.fps, FPS);
    let frames = decode_all(demo.source());
    assert_eq!(topology_changes(&frames), [3, 6, 9, 12, 15, 18, 21]);
    let dir = tempfile::tempdir().unwrap();
    let written = write_formats(dir.path(), &frames);
    for (name, input) in [
        ("OBJ", &written.obj),
        ("PLY", &written.ply),
        ("Alembic", &written.alembic),
    ] {
        let decoded = decode_all(open(input));
        assert_same_frames(name, &frames, &decoded);
        assert_eq!(
            topology_changes(&decoded),
            topology_changes(&frames),
            "{name}: new topologies"
        );
    }

    let calibration = demo.calibration();
    let reference = track(Box::new(demo.source()), &calibration);
    let reference_rows = rows(&reference);
    assert_eq!(reference_rows.len(), demo.frames * calibration.joints.len());
    for (name, input) in [("OBJ", &written.obj), ("PLY", &written.ply)] {
        assert_eq!(track(open(input), &calibration), reference, "{name}");
    }
    let alembic = rows(&track(open(&written.alembic), &calibration));
    let (dt, dp, same_text) = compare("Alembic", &reference_rows, &alembic);
    assert!(same_text && dp == 0.0, "Alembic positions differ by {dp}");
    assert!(dt < 1e-12, "Alembic times differ by {dt} s");
}
