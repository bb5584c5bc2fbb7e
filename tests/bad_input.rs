//! The bad-input catalogue, one test per case, through the `voltrack` binary:
//! each gets a clear error naming the file and what is wrong, exit code 1, no
//! panic and no output; the cases that real captures contain (zero-area
//! triangles, a gap in the numbering) are tracked through, the gap with a warning.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn voltrack_bin() -> PathBuf {
    // target/<profile>/deps/bad_input-<hash> -> target/<profile>/voltrack
    let exe = std::env::current_exe().unwrap();
    let dir = exe.parent().and_then(Path::parent).unwrap();
    dir.join(format!("voltrack{}", std::env::consts::EXE_SUFFIX))
}

fn voltrack(args: &[&str]) -> Output {
    Command::new(voltrack_bin())
        .args(args)
        .env("NO_COLOR", "1")
        .env_remove("RUST_LOG")
        .output()
        .unwrap()
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// A folder with a small demo sequence (`seq/`, 5 OBJ frames and `calibration.ron`).
struct Take {
    dir: tempfile::TempDir,
}

impl Take {
    fn new() -> Self {
        let dir = tempfile::tempdir().unwrap();
        let seq = dir.path().join("seq");
        let out = voltrack(&[
            "demo",
            "--frames",
            "5",
            "--triangles",
            "400",
            "--remesh-every",
            "3",
            "--write-sequence",
            seq.to_str().unwrap(),
        ]);
        assert!(out.status.success(), "{}", text(&out.stderr));
        Self { dir }
    }
    fn seq(&self) -> PathBuf {
        self.dir.path().join("seq")
    }
    fn calibration(&self) -> PathBuf {
        self.seq().join("calibration.ron")
    }
    fn out(&self) -> PathBuf {
        self.dir.path().join("out")
    }
    fn frame(&self, i: usize) -> PathBuf {
        self.seq().join(format!("frame_{i:05}.obj"))
    }
    /// A calibration any mesh with two vertices satisfies.
    fn simple_calibration(&self) -> PathBuf {
        let path = self.dir.path().join("simple.ron");
        std::fs::write(
            &path,
            r#"(joints: [(name: "j", a: Vertex(0), b: Vertex(1))])"#,
        )
        .unwrap();
        path
    }
    fn track(&self, input: &Path, calibration: &Path) -> Output {
        voltrack(&[
            "track",
            input.to_str().unwrap(),
            "--calibration",
            calibration.to_str().unwrap(),
            "--out",
            self.out().to_str().unwrap(),
            "--quiet",
        ])
    }
    /// Tracks `input`, expecting a failure that mentions every one of `needles`, and no output.
    fn fails(&self, input: &Path, calibration: &Path, needles: &[&str]) {
        let out = self.track(input, calibration);
        let stderr = text(&out.stderr);
        assert_eq!(out.status.code(), Some(1), "stderr: {stderr}");
        for needle in needles {
            assert!(stderr.contains(needle), "expected `{needle}` in: {stderr}");
        }
        assert!(!stderr.contains("panicked"), "{stderr}");
        for file in ["joints.csv", "points.csv", "trajectories.json"] {
            assert!(!self.out().join(file).exists(), "{file} was written");
        }
    }
    /// A file `name` in the take's folder with `bytes`.
    fn file(&self, name: &str, bytes: &[u8]) -> PathBuf {
        let path = self.dir.path().join(name);
        std::fs::write(&path, bytes).unwrap();
        path
    }
}

fn fixture(path: &str) -> Vec<u8> {
    std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join(path)).unwrap()
}

#[test]
fn a_truncated_obj_frame_names_the_file_and_line() {
    let take = Take::new();
    let frame = take.frame(2);
    let bytes = std::fs::read(&frame).unwrap();
    // Cut inside the last face: `f a b` lacks its third corner.
    let last_f = bytes.windows(2).rposition(|w| w == b"\nf").unwrap() + 1;
    let line = 1 + bytes[..last_f].iter().filter(|&&b| b == b'\n').count();
    let second_space = last_f + 2 + bytes[last_f + 2..].iter().position(|&b| b == b' ').unwrap();
    let third_space = second_space
        + 1
        + bytes[second_space + 1..]
            .iter()
            .position(|&b| b == b' ')
            .unwrap();
    std::fs::write(&frame, &bytes[..third_space]).unwrap();
    take.fails(
        &take.seq(),
        &take.calibration(),
        &[&format!("frame_00002.obj:{line}: face has 2 corners")],
    );
}

#[test]
fn a_truncated_binary_ply_names_the_file() {
    let take = Take::new();
    let tri = [glam::Vec3::ZERO, glam::Vec3::X, glam::Vec3::Y];
    let bytes = voltrack::io::ply::ply_bytes(
        &tri,
        &[[0, 1, 2]],
        voltrack::io::PlyEncoding::BinaryLittleEndian,
    );
    let path = take.file("cut.ply", &bytes[..bytes.len() - 5]);
    take.fails(&path, &take.simple_calibration(), &["cut.ply"]);
}

#[test]
fn a_truncated_alembic_archive_names_the_file() {
    let take = Take::new();
    let bytes = fixture("crates/io/tests/fixtures/alembic/constant_topology.abc");
    let path = take.file("cut.abc", &bytes[..bytes.len() / 2]);
    take.fails(&path, &take.simple_calibration(), &["cut.abc"]);
}

#[test]
fn a_truncated_glb_names_the_file() {
    let take = Take::new();
    let bytes = fixture("crates/io/tests/fixtures/gltf/RiggedSimple.glb");
    let path = take.file("cut.glb", &bytes[..bytes.len() / 2]);
    take.fails(&path, &take.simple_calibration(), &["cut.glb"]);
}

#[test]
fn wrong_magic_is_an_error_for_each_binary_format() {
    let take = Take::new();
    let obj_text = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n";
    for name in ["text.abc", "text.glb", "text.ply"] {
        let path = take.file(name, obj_text);
        take.fails(&path, &take.simple_calibration(), &[name]);
    }
}

#[test]
fn infinite_coordinates_name_the_frame_and_vertex() {
    let take = Take::new();
    std::fs::write(take.frame(1), "v 0 0 0\nv inf 0 0\nv 0 1 0\nf 1 2 3\n").unwrap();
    take.fails(
        &take.seq(),
        &take.calibration(),
        &[
            "frame 1 (",
            "frame_00001.obj",
            "vertex 1 has a non-finite coordinate",
        ],
    );
}

#[test]
fn an_empty_obj_file_is_a_mesh_without_triangles() {
    let take = Take::new();
    std::fs::write(take.frame(3), "").unwrap();
    take.fails(
        &take.seq(),
        &take.calibration(),
        &["frame 3 (", "frame_00003.obj", "the mesh has no triangles"],
    );
}

#[test]
fn a_face_index_out_of_range_names_the_file_and_line() {
    let take = Take::new();
    std::fs::write(take.frame(2), "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 99\n").unwrap();
    take.fails(
        &take.seq(),
        &take.calibration(),
        &["frame_00002.obj:4: face index 99 refers to a vertex that does not exist (3 vertices so far)"],
    );
}

#[test]
fn zero_area_triangles_are_tracked_through() {
    // Real reconstructions hold slivers and collapsed triangles: the closest
    // point on them is still a point of the surface.
    let take = Take::new();
    for i in 0..5 {
        let frame = take.frame(i);
        let mut t = std::fs::read_to_string(&frame).unwrap();
        // A collapsed triangle (one vertex thrice) and a sliver (three collinear vertices).
        t.push_str("f 1 1 1\nv 0 0 0\nv 0 0 0.5\nv 0 0 1\nf -1 -2 -3\n");
        std::fs::write(&frame, t).unwrap();
    }
    let out = take.track(&take.seq(), &take.calibration());
    assert!(out.status.success(), "{}", text(&out.stderr));
    let joints = std::fs::read_to_string(take.out().join("joints.csv")).unwrap();
    assert_eq!(joints.lines().count(), 1 + 5 * 3, "{joints}");
    for row in joints.lines().skip(1) {
        for v in row.split(',').skip(3) {
            assert!(v.parse::<f64>().unwrap().is_finite(), "{row}");
        }
    }
}

#[test]
fn a_frame_missing_from_the_numbering_is_named_in_a_warning() {
    let take = Take::new();
    std::fs::remove_file(take.frame(2)).unwrap();
    let out = take.track(&take.seq(), &take.calibration());
    let stderr = text(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(
        stderr.contains("1 frame file is missing from the numbering (frame_00002.obj)"),
        "{stderr}"
    );
}

#[test]
fn a_calibration_naming_a_vertex_that_does_not_exist_names_joint_and_frame() {
    let take = Take::new();
    let bad = take.file(
        "bad.ron",
        br#"(joints: [(name: "elbow", a: Vertex(0), b: Vertex(4000000))])"#,
    );
    take.fails(
        &take.seq(),
        &bad,
        &["joint `elbow` point b: Vertex(4000000) is out of range: frame 0 has"],
    );
}

#[test]
fn an_output_folder_that_cannot_be_created_is_named() {
    let take = Take::new();
    let blocker = take.file("a_file", b"");
    let out = voltrack(&[
        "track",
        take.seq().to_str().unwrap(),
        "--calibration",
        take.calibration().to_str().unwrap(),
        "--out",
        blocker.join("out").to_str().unwrap(),
        "--quiet",
    ]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(
        stderr.contains("cannot create the output folder"),
        "{stderr}"
    );
    assert!(stderr.contains("a_file"), "{stderr}");
}

#[test]
fn results_do_not_depend_on_the_number_of_decoding_threads() {
    let take = Take::new();
    let mut outputs = Vec::new();
    for threads in ["1", "3", "1", "8"] {
        let out = take.dir.path().join(format!("out_{}", outputs.len()));
        let run = voltrack(&[
            "track",
            take.seq().to_str().unwrap(),
            "--calibration",
            take.calibration().to_str().unwrap(),
            "--out",
            out.to_str().unwrap(),
            "--threads",
            threads,
            "--quiet",
        ]);
        assert!(run.status.success(), "{}", text(&run.stderr));
        let files: Vec<Vec<u8>> = ["joints.csv", "points.csv", "trajectories.json"]
            .iter()
            .map(|f| std::fs::read(out.join(f)).unwrap())
            .collect();
        outputs.push(files);
    }
    assert!(outputs[0][0].len() > 100);
    for (k, other) in outputs.iter().enumerate().skip(1) {
        assert!(other == &outputs[0], "run {k} differs from the first");
    }
}
