//! `voltrack track IN1 IN2 ... --out PARENT`: one result folder per take, and
//! a failing take reported without stopping the others.

use std::path::Path;
use std::process::{Command, Output};

fn voltrack(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_voltrack"))
        .args(args)
        .env("NO_COLOR", "1")
        .env_remove("RUST_LOG")
        .output()
        .unwrap()
}

fn text(bytes: &[u8]) -> String {
    String::from_utf8_lossy(bytes).into_owned()
}

/// A small demo take: OBJ frames and its `calibration.ron`.
fn demo_take(dir: &Path, frames: usize, seed: u64) {
    let out = voltrack(&[
        "demo",
        "--frames",
        &frames.to_string(),
        "--triangles",
        "600",
        "--remesh-every",
        "3",
        "--seed",
        &seed.to_string(),
        "--write-sequence",
        dir.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
}

fn folders(dir: &Path) -> Vec<String> {
    let mut names: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    names.sort();
    names
}

#[test]
fn a_batch_writes_one_folder_per_take_and_reports_the_bad_one() {
    let tmp = tempfile::tempdir().unwrap();
    let (walk, jump, broken) = (
        tmp.path().join("walk"),
        tmp.path().join("jump"),
        tmp.path().join("broken"),
    );
    demo_take(&walk, 5, 1);
    demo_take(&jump, 4, 2);
    demo_take(&broken, 5, 3);
    // A damaged frame in the middle: the take fails after tracking started.
    std::fs::write(broken.join("frame_00003.obj"), "v 0.1 oops 0.2\n").unwrap();
    let results = tmp.path().join("results");
    // Each take's own calibration.ron is used (no --calibration).
    let out = voltrack(&[
        "track",
        walk.to_str().unwrap(),
        broken.to_str().unwrap(),
        jump.to_str().unwrap(),
        "--out",
        results.to_str().unwrap(),
        "--quiet",
    ]);
    let (stdout, stderr) = (text(&out.stdout), text(&out.stderr));
    assert_eq!(out.status.code(), Some(1), "{stdout}\n{stderr}");
    assert!(!stderr.contains("panicked"), "{stderr}");
    // The error names the take and what is wrong with it.
    let line = stderr
        .lines()
        .find(|l| l.contains("take 2/3"))
        .unwrap_or_else(|| panic!("no error line for the bad take: {stderr}"));
    assert!(line.contains(broken.to_str().unwrap()), "{line}");
    assert!(line.contains("frame_00003.obj"), "{line}");
    assert!(
        stderr.contains("1 of 3 takes failed") && stderr.contains(broken.to_str().unwrap()),
        "{stderr}"
    );
    assert!(stdout.contains("batch: 2 of 3 takes tracked"), "{stdout}");
    // The takes after the bad one still ran; nothing of the bad one is left.
    assert_eq!(folders(&results), ["jump", "walk"]);
    for (take, frames) in [("walk", 5), ("jump", 4)] {
        let csv = std::fs::read_to_string(results.join(take).join("joints.csv")).unwrap();
        // A header and three joints a frame.
        assert_eq!(csv.lines().count(), 1 + 3 * frames, "{take}: {csv}");
        assert!(results.join(take).join("trajectories.json").is_file());
    }
}

#[test]
fn a_batch_gives_the_same_results_as_single_runs() {
    let tmp = tempfile::tempdir().unwrap();
    let take = tmp.path().join("a").join("take");
    let other = tmp.path().join("b").join("take");
    demo_take(&take, 4, 5);
    demo_take(&other, 4, 6);
    let calibration = take.join("calibration.ron");
    let single = tmp.path().join("single");
    let out = voltrack(&[
        "track",
        take.to_str().unwrap(),
        "--calibration",
        calibration.to_str().unwrap(),
        "--out",
        single.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    // A single input still writes straight into --out.
    assert!(single.join("joints.csv").is_file());
    let batch = tmp.path().join("batch");
    let out = voltrack(&[
        "track",
        take.to_str().unwrap(),
        other.to_str().unwrap(),
        "--calibration",
        calibration.to_str().unwrap(),
        "--out",
        batch.to_str().unwrap(),
        "--quiet",
    ]);
    assert!(out.status.success(), "{}", text(&out.stderr));
    // Two takes named `take`: both numbered, in the order given.
    assert_eq!(folders(&batch), ["take-1", "take-2"]);
    for file in ["joints.csv", "points.csv", "trajectories.json"] {
        assert_eq!(
            std::fs::read(single.join(file)).unwrap(),
            std::fs::read(batch.join("take-1").join(file)).unwrap(),
            "{file}"
        );
    }
}

#[test]
fn a_take_without_calibration_is_named_with_the_file_it_looked_for() {
    let tmp = tempfile::tempdir().unwrap();
    let take = tmp.path().join("take");
    demo_take(&take, 3, 1);
    std::fs::remove_file(take.join("calibration.ron")).unwrap();
    let results = tmp.path().join("results");
    let out = voltrack(&[
        "track",
        take.to_str().unwrap(),
        take.to_str().unwrap(),
        "--out",
        results.to_str().unwrap(),
        "--quiet",
    ]);
    let stderr = text(&out.stderr);
    assert_eq!(out.status.code(), Some(1), "{stderr}");
    assert!(stderr.contains("no --calibration given"), "{stderr}");
    assert!(stderr.contains("calibration.ron"), "{stderr}");
    assert!(stderr.contains("2 of 2 takes failed"), "{stderr}");
    assert!(folders(&results).is_empty());
}
