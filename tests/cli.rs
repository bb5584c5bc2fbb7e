//! The `voltrack` binary end to end: outputs, snapshots, and bad input.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn voltrack_bin() -> PathBuf {
    // target/<profile>/deps/cli-<hash> -> target/<profile>/voltrack
    let exe = std::env::current_exe().unwrap();
    let dir = exe.parent().and_then(Path::parent).unwrap();
    let bin = dir.join(format!("voltrack{}", std::env::consts::EXE_SUFFIX));
    assert!(
        bin.exists(),
        "{} is missing: run the workspace's tests (`cargo test --workspace`), which build it",
        bin.display()
    );
    bin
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

/// A small demo sequence written as OBJ files with its calibration.
fn demo_sequence(dir: &Path, frames: usize) {
    let out = voltrack(&[
        "demo",
        "--frames",
        &frames.to_string(),
        "--triangles",
        "600",
        "--remesh-every",
        "3",
        "--write-sequence",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
}

fn track(input: &Path, calibration: &Path, out: &Path) -> Output {
    voltrack(&[
        "track",
        input.to_str().unwrap(),
        "--calibration",
        calibration.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
    ])
}

#[test]
fn tracks_an_obj_sequence_into_csv_and_json() {
    let tmp = tempfile::tempdir().unwrap();
    let seq = tmp.path().join("seq");
    let out = tmp.path().join("out");
    demo_sequence(&seq, 6);
    let result = track(&seq, &seq.join("calibration.ron"), &out);
    assert!(result.status.success(), "{}", text(&result.stderr));
    // The run summary says how each segment's pose held.
    let stdout = text(&result.stdout);
    assert!(
        stdout.contains("segment poses (marker clusters):"),
        "{stdout}"
    );
    assert!(
        stdout.contains("  shoulder → elbow: 40 markers"),
        "{stdout}"
    );
    let joints = std::fs::read_to_string(out.join("joints.csv")).unwrap();
    let points = std::fs::read_to_string(out.join("points.csv")).unwrap();
    insta::assert_snapshot!("joints_csv", joints);
    insta::assert_snapshot!("points_csv", points);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("trajectories.json")).unwrap())
            .unwrap();
    assert_eq!(json["frames"], 6);
    assert_eq!(json["joints"][1]["name"], "elbow");
    assert_eq!(json["joints"][1]["samples"].as_array().unwrap().len(), 6);
    // The JSON carries the same numbers as the CSV.
    let row = joints.lines().nth(2).unwrap();
    let x: f64 = row.split(',').nth(3).unwrap().parse().unwrap();
    assert_eq!(
        json["joints"][1]["samples"][0]["position"][0]
            .as_f64()
            .unwrap() as f32,
        x as f32
    );
}

#[test]
fn the_demo_runs_and_reports_drift() {
    let out = voltrack(&["demo", "--frames", "20", "--triangles", "1500", "--quiet"]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    let stdout = text(&out.stdout);
    assert!(
        stdout.contains("tracked 3 joints over 20 frames"),
        "{stdout}"
    );
    assert!(
        stdout.contains("joint-centre error against the true centre (mm)"),
        "{stdout}"
    );
    for joint in ["shoulder", "elbow", "wrist"] {
        assert!(stdout.contains(joint), "{stdout}");
    }
}

fn assert_fails(out: &Output, needle: &str) {
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "stderr: {stderr}");
    assert!(stderr.contains(needle), "expected `{needle}` in: {stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn bad_input_gets_a_clear_error_and_no_output() {
    let tmp = tempfile::tempdir().unwrap();
    let seq = tmp.path().join("seq");
    demo_sequence(&seq, 4);
    let calibration = seq.join("calibration.ron");
    let out = tmp.path().join("out");

    // A missing input, and an empty one.
    let missing = tmp.path().join("nowhere");
    assert_fails(
        &track(&missing, &calibration, &out),
        "nowhere: no such file or folder",
    );
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    assert_fails(
        &track(&empty, &calibration, &out),
        "no OBJ/PLY/ABC/GLB/GLTF files found",
    );

    // An OBJ that does not parse: the file and the line.
    let broken = tmp.path().join("broken");
    copy_dir(&seq, &broken);
    std::fs::write(
        broken.join("frame_00002.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 x\n",
    )
    .unwrap();
    assert_fails(
        &track(&broken, &calibration, &out),
        "frame_00002.obj:4: face index `x` is not an integer",
    );

    // A frame with no triangles, and non-finite coordinates.
    std::fs::write(broken.join("frame_00002.obj"), "v 0 0 0\n").unwrap();
    assert_fails(&track(&broken, &calibration, &out), "frame 2 (");
    std::fs::write(
        broken.join("frame_00002.obj"),
        "v 0 0 NaN\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    )
    .unwrap();
    assert_fails(
        &track(&broken, &calibration, &out),
        "vertex 0 has a non-finite coordinate",
    );

    // A vertex index out of range names the joint and the frame.
    let bad_vertex = tmp.path().join("bad_vertex.ron");
    std::fs::write(
        &bad_vertex,
        r#"(joints: [(name: "elbow", a: Vertex(0), b: Vertex(123456))])"#,
    )
    .unwrap();
    assert_fails(
        &track(&seq, &bad_vertex, &out),
        "joint `elbow` point b: Vertex(123456) is out of range: frame 0 has",
    );

    // Duplicate joint names.
    let duplicate = tmp.path().join("duplicate.ron");
    std::fs::write(
        &duplicate,
        r#"(joints: [(name: "elbow", a: Vertex(0), b: Vertex(1)), (name: "elbow", a: Vertex(2), b: Vertex(3))])"#,
    )
    .unwrap();
    assert_fails(
        &track(&seq, &duplicate, &out),
        "joint `elbow` is listed twice",
    );

    // An unwritable output folder (a path through a file).
    let file = tmp.path().join("a_file");
    std::fs::write(&file, "").unwrap();
    assert_fails(
        &track(&seq, &calibration, &file.join("out")),
        "cannot create the output folder",
    );

    // None of the failures left an output behind.
    assert!(!out.join("joints.csv").exists());
}

#[test]
fn a_calibration_point_far_from_the_surface_is_a_warning_with_the_distance() {
    let tmp = tempfile::tempdir().unwrap();
    let seq = tmp.path().join("seq");
    demo_sequence(&seq, 3);
    let far = tmp.path().join("far.ron");
    std::fs::write(
        &far,
        r#"(joints: [(name: "elbow", a: Point(0.3, 1.4, 0.5), b: Vertex(1))])"#,
    )
    .unwrap();
    let result = track(&seq, &far, &tmp.path().join("out"));
    assert!(result.status.success(), "{}", text(&result.stderr));
    let stderr = text(&result.stderr);
    assert!(
        stderr.contains("joint `elbow` point a: the calibration point is 0.")
            && stderr.contains("from frame 0's surface"),
        "{stderr}"
    );
}

fn copy_dir(from: &Path, to: &Path) {
    std::fs::create_dir_all(to).unwrap();
    for entry in std::fs::read_dir(from).unwrap() {
        let path = entry.unwrap().path();
        std::fs::copy(&path, to.join(path.file_name().unwrap())).unwrap();
    }
}

#[test]
fn tracks_an_alembic_archive_and_asks_for_an_object_when_it_holds_several() {
    let tmp = tempfile::tempdir().unwrap();
    let calibration = tmp.path().join("c.ron");
    std::fs::write(
        &calibration,
        r#"(joints: [(name: "c", a: Vertex(0), b: Vertex(3))])"#,
    )
    .unwrap();
    let fixtures = Path::new(env!("CARGO_MANIFEST_DIR")).join("crates/io/tests/fixtures/alembic");
    let out = tmp.path().join("out");
    let result = track(&fixtures.join("constant_topology.abc"), &calibration, &out);
    assert!(result.status.success(), "{}", text(&result.stderr));
    let joints = std::fs::read_to_string(out.join("joints.csv")).unwrap();
    assert!(joints.lines().count() > 2, "{joints}");
    let two = track(
        &fixtures.join("two_animated.abc"),
        &calibration,
        &tmp.path().join("o2"),
    );
    assert_fails(&two, "choose one of: /a, /b (with --object PATH)");
}

#[test]
fn export_writes_the_chosen_formats_and_refuses_a_cutoff_above_nyquist() {
    let tmp = tempfile::tempdir().unwrap();
    let seq = tmp.path().join("seq");
    demo_sequence(&seq, 6);
    let calibration = seq.join("calibration.ron");
    let out = tmp.path().join("out");
    let result = voltrack(&[
        "track",
        seq.to_str().unwrap(),
        "--calibration",
        calibration.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--quiet",
        "--export",
        "trc,c3d,bvh,glb,abc",
        "--units",
        "m",
        "--up",
        "z",
        "--cutoff-hz",
        "5",
        "--fill-gaps",
    ]);
    assert!(result.status.success(), "{}", text(&result.stderr));
    for ext in ["trc", "c3d", "bvh", "glb", "abc"] {
        let file = out.join(format!("trajectories.{ext}"));
        assert!(
            std::fs::metadata(&file).unwrap().len() > 0,
            "{}",
            file.display()
        );
    }
    assert!(out.join("trajectories.json").exists());
    assert!(!out.join("joints.csv").exists(), "csv was not asked for");
    let trc = std::fs::read_to_string(out.join("trajectories.trc")).unwrap();
    let values: Vec<&str> = trc.lines().nth(2).unwrap().split('\t').collect();
    assert_eq!((values[2], values[4]), ("6", "m"), "{trc}");

    let refused = tmp.path().join("refused");
    let result = voltrack(&[
        "track",
        seq.to_str().unwrap(),
        "--calibration",
        calibration.to_str().unwrap(),
        "--out",
        refused.to_str().unwrap(),
        "--quiet",
        "--cutoff-hz",
        "20",
    ]);
    assert!(!result.status.success());
    let stderr = text(&result.stderr);
    assert!(
        stderr.contains("cutoff 20 Hz") && stderr.contains("30"),
        "{stderr}"
    );
    assert!(!refused.join("joints.csv").exists());
}
