//! `evaluate` on small hand-built truth and result folders: exact scores and the errors for mismatches.

mod common;

use std::path::{Path, PathBuf};

use common::{Scene, edit, folders};
use voltrack_eval::{ALL_JOINTS, ErrorStats, EvalError, evaluate};

fn run(dir: &Path) -> Result<voltrack_eval::Evaluation, EvalError> {
    evaluate(&dir.join("truth_root"), &dir.join("result"))
}

fn assert_all_stats(stats: &ErrorStats, expected_mm: f64, what: &str) {
    for (name, value) in [
        ("rmse", stats.rmse_mm),
        ("mean", stats.mean_mm),
        ("median", stats.median_mm),
        ("p95", stats.p95_mm),
        ("max", stats.max_mm),
        ("first window", stats.first_window_mean_mm),
        ("last window", stats.last_window_mean_mm),
    ] {
        assert!(
            (value - expected_mm).abs() < 1e-9,
            "{what} {name}: {value} mm, expected {expected_mm} mm"
        );
    }
}

#[test]
fn result_equal_to_truth_scores_zero() {
    let scene = Scene::small();
    let dir = folders(&scene, |_, _| [0.0; 3]);
    let eval = run(dir.path()).unwrap();
    assert_eq!(eval.frames.len(), scene.frames);
    assert_eq!(eval.joints, scene.joints);
    assert_eq!(eval.errors.len(), scene.frames * scene.joints.len());
    for e in &eval.errors {
        assert_eq!(e.joint_error_mm, 0.0);
        assert_eq!(e.point_a_error_mm, 0.0);
        assert_eq!(e.point_b_error_mm, 0.0);
    }
    for s in eval.per_joint.iter().chain([&eval.overall]) {
        assert_all_stats(&s.centre, 0.0, &s.joint);
        assert_all_stats(&s.surface, 0.0, &s.joint);
        assert_eq!(s.centre.growth_ratio, 0.0);
    }
}

#[test]
fn constant_offset_is_reported_in_every_statistic() {
    let scene = Scene::small();
    let dir = folders(&scene, |_, _| [0.012, 0.0, 0.0]);
    let eval = run(dir.path()).unwrap();
    for e in &eval.errors {
        assert!((e.joint_error_mm - 12.0).abs() < 1e-9, "{e:?}");
        assert!((e.point_a_error_mm - 12.0).abs() < 1e-9, "{e:?}");
        assert!((e.point_b_error_mm - 12.0).abs() < 1e-9, "{e:?}");
    }
    assert_eq!(eval.per_joint.len(), 3);
    for s in eval.per_joint.iter().chain([&eval.overall]) {
        assert_all_stats(&s.centre, 12.0, &s.joint);
        assert_all_stats(&s.surface, 12.0, &s.joint);
        assert!((s.centre.growth_ratio - 1.0).abs() < 1e-9);
        assert!((s.surface.growth_ratio - 1.0).abs() < 1e-9);
    }
    assert_eq!(eval.overall.joint, ALL_JOINTS);
    assert_eq!(eval.overall.centre.count, 60);
    assert_eq!(eval.overall.surface.count, 120);
    // 12 mm of a 1.6 m body is 0.75 %.
    assert!((eval.pct_of_height(eval.overall.centre.rmse_mm) - 0.75).abs() < 1e-9);
}

#[test]
fn linearly_growing_error_gives_the_window_ratio() {
    // Error (frame + 1) mm on joint 0 only, zero elsewhere; 20 frames so each window is 2 frames.
    let scene = Scene::small();
    let dir = folders(&scene, |frame, joint| {
        if joint == 0 {
            [0.0, (frame as f64 + 1.0) / 1000.0, 0.0]
        } else {
            [0.0; 3]
        }
    });
    let eval = run(dir.path()).unwrap();
    let hips = &eval.per_joint[0];
    assert!((hips.centre.first_window_mean_mm - 1.5).abs() < 1e-9);
    assert!((hips.centre.last_window_mean_mm - 19.5).abs() < 1e-9);
    assert!((hips.centre.growth_ratio - 13.0).abs() < 1e-9);
    assert!((hips.centre.max_mm - 20.0).abs() < 1e-9);
    assert!((hips.centre.median_mm - 10.5).abs() < 1e-9);
    // Pooled over three joints, the windows' means are a third of the joint's; 0.5 mm is floored to 1 mm.
    assert!((eval.overall.centre.first_window_mean_mm - 0.5).abs() < 1e-9);
    assert!((eval.overall.centre.last_window_mean_mm - 6.5).abs() < 1e-9);
    assert!((eval.overall.centre.growth_ratio - 6.5).abs() < 1e-9);
    assert_eq!(eval.per_joint[1].centre.max_mm, 0.0);
}

#[test]
fn rows_may_come_in_any_order() {
    let scene = Scene::small();
    let dir = folders(&scene, |_, _| [0.0, 0.0, 0.003]);
    edit(&dir.path().join("result/joints.csv"), |text| {
        let mut lines: Vec<&str> = text.lines().collect();
        let header = lines.remove(0);
        lines.reverse();
        format!("{header}\n{}\n", lines.join("\n"))
    });
    let eval = run(dir.path()).unwrap();
    assert_eq!(eval.frames.first().map(|f| f.frame), Some(0));
    // Reversed file order also reverses joint order.
    assert_eq!(eval.joints, ["RightKnee", "LeftKnee", "Hips"]);
    assert!((eval.overall.centre.max_mm - 3.0).abs() < 1e-9);
}

fn result_file(dir: &Path, name: &str) -> PathBuf {
    dir.join("result").join(name)
}

fn truth_file(dir: &Path, name: &str) -> PathBuf {
    dir.join("truth_root").join(name)
}

/// Drops the lines of `file` for which `drop` holds (the header is kept).
fn drop_lines(file: &Path, drop: impl Fn(&str) -> bool) {
    edit(file, |text| {
        let mut out = String::new();
        for (i, line) in text.lines().enumerate() {
            if i == 0 || !drop(line) {
                out.push_str(line);
                out.push('\n');
            }
        }
        out
    });
}

#[test]
fn fewer_result_frames_is_a_frame_count_error() {
    let scene = Scene::small();
    let dir = folders(&scene, |_, _| [0.0; 3]);
    drop_lines(&result_file(dir.path(), "joints.csv"), |l| {
        l.starts_with("19,")
    });
    match run(dir.path()) {
        Err(EvalError::FrameCountMismatch {
            truth_frames: 20,
            result_frames: 19,
            result_path,
            ..
        }) => assert!(result_path.ends_with("result/joints.csv")),
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn shifted_frame_numbers_name_the_missing_frame() {
    let scene = Scene::small();
    let dir = folders(&scene, |_, _| [0.0; 3]);
    // Renumber frame 7 as 70 in the result points: same count, one frame missing.
    edit(&result_file(dir.path(), "points.csv"), |text| {
        text.lines()
            .map(|l| match l.strip_prefix("7,") {
                Some(rest) => format!("70,{rest}\n"),
                None => format!("{l}\n"),
            })
            .collect()
    });
    match run(dir.path()) {
        Err(EvalError::FrameMissing { frame: 7, path, .. }) => {
            assert!(path.ends_with("result/points.csv"))
        }
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn result_joint_unknown_to_the_truth() {
    let scene = Scene::small();
    let dir = folders(&scene, |_, _| [0.0; 3]);
    edit(&result_file(dir.path(), "joints.csv"), |t| {
        t.replace(",LeftKnee,", ",LeftKneeX,")
    });
    let err = run(dir.path()).unwrap_err();
    match &err {
        EvalError::UnknownJoint {
            joint, frame: 0, ..
        } => assert_eq!(joint, "LeftKneeX"),
        other => panic!("unexpected {other:?}"),
    }
    let message = err.to_string();
    assert!(
        message.contains("LeftKneeX") && message.contains("joints.csv"),
        "{message}"
    );
}

#[test]
fn calibrated_joint_absent_from_the_result() {
    let scene = Scene::small();
    let dir = folders(&scene, |_, _| [0.0; 3]);
    drop_lines(&result_file(dir.path(), "joints.csv"), |l| {
        l.contains(",RightKnee,")
    });
    match run(dir.path()) {
        Err(EvalError::CalibratedJointMissing { joint, .. }) => assert_eq!(joint, "RightKnee"),
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn missing_joint_row_names_frame_and_joint() {
    let scene = Scene::small();
    let dir = folders(&scene, |_, _| [0.0; 3]);
    drop_lines(&result_file(dir.path(), "joints.csv"), |l| {
        l.starts_with("3,") && l.contains(",LeftKnee,")
    });
    let err = run(dir.path()).unwrap_err();
    match &err {
        EvalError::MissingRow {
            frame: 3,
            joint,
            point: None,
            path,
        } => {
            assert_eq!(joint, "LeftKnee");
            assert!(path.ends_with("result/joints.csv"));
        }
        other => panic!("unexpected {other:?}"),
    }
    assert!(
        err.to_string().contains("frame 3, joint `LeftKnee`"),
        "{err}"
    );
}

#[test]
fn missing_truth_point_names_the_point() {
    let scene = Scene::small();
    let dir = folders(&scene, |_, _| [0.0; 3]);
    drop_lines(&truth_file(dir.path(), "truth/points.csv"), |l| {
        l.starts_with("5,") && l.contains(",Hips,b,")
    });
    match run(dir.path()) {
        Err(EvalError::MissingRow {
            frame: 5,
            joint,
            point: Some('b'),
            path,
        }) => {
            assert_eq!(joint, "Hips");
            assert!(path.ends_with("truth/points.csv"));
        }
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn missing_file_names_the_path() {
    let scene = Scene::small();
    let dir = folders(&scene, |_, _| [0.0; 3]);
    std::fs::remove_file(result_file(dir.path(), "points.csv")).unwrap();
    match run(dir.path()) {
        Err(EvalError::Io { path, .. }) => assert!(path.ends_with("result/points.csv")),
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn bad_number_names_file_line_and_field() {
    let scene = Scene::small();
    let dir = folders(&scene, |_, _| [0.0; 3]);
    // Line 3 of the file is frame 0, joint LeftKnee (line 1 is the header).
    edit(&result_file(dir.path(), "joints.csv"), |text| {
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        let fields: Vec<&str> = lines[2].split(',').collect();
        lines[2] = format!(
            "{},{},{},{},12..5,{}",
            fields[0], fields[1], fields[2], fields[3], fields[5]
        );
        lines.join("\n") + "\n"
    });
    let err = run(dir.path()).unwrap_err();
    match &err {
        EvalError::BadField {
            line: 3,
            field: "y",
            value,
            path,
            ..
        } => {
            assert_eq!(value, "12..5");
            assert!(path.ends_with("result/joints.csv"));
        }
        other => panic!("unexpected {other:?}"),
    }
    assert!(err.to_string().contains("joints.csv:3:"), "{err}");
}

#[test]
fn nan_coordinate_is_rejected() {
    let scene = Scene::small();
    let dir = folders(&scene, |_, _| [0.0; 3]);
    edit(&result_file(dir.path(), "points.csv"), |text| {
        let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
        let mut fields: Vec<String> = lines[4].split(',').map(str::to_string).collect();
        fields[6] = "NaN".into();
        lines[4] = fields.join(",");
        lines.join("\n") + "\n"
    });
    match run(dir.path()) {
        Err(EvalError::NonFinite {
            line: 5,
            frame: 0,
            joint,
            field: "z",
            ..
        }) => assert_eq!(joint, "LeftKnee"),
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn wrong_header_and_bad_point_label_and_short_row() {
    let scene = Scene::small();
    let dir = folders(&scene, |_, _| [0.0; 3]);
    let points = result_file(dir.path(), "points.csv");
    let original = std::fs::read_to_string(&points).unwrap();

    std::fs::write(&points, original.replace(",snap_distance\n", "\n")).unwrap();
    assert!(matches!(run(dir.path()), Err(EvalError::Header { .. })));

    std::fs::write(&points, original.replacen(",Hips,b,", ",Hips,c,", 1)).unwrap();
    match run(dir.path()) {
        Err(EvalError::BadField {
            field: "point",
            line: 3,
            ..
        }) => {}
        other => panic!("unexpected {other:?}"),
    }

    std::fs::write(&points, original.replacen(",0.001\n", "\n", 1)).unwrap();
    match run(dir.path()) {
        Err(EvalError::FieldCount {
            line: 2,
            expected: 8,
            found: 7,
            ..
        }) => {}
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn duplicate_row_is_rejected() {
    let scene = Scene::small();
    let dir = folders(&scene, |_, _| [0.0; 3]);
    edit(&result_file(dir.path(), "joints.csv"), |text| {
        let second = text.lines().nth(1).unwrap().to_string();
        format!("{text}{second}\n")
    });
    match run(dir.path()) {
        Err(EvalError::DuplicateRow {
            frame: 0, joint, ..
        }) => assert_eq!(joint, "Hips"),
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn result_time_off_by_a_frame_is_rejected() {
    let scene = Scene::small();
    let dir = folders(&scene, |_, _| [0.0; 3]);
    // Write frame 4's rows with the time of frame 5.
    edit(&result_file(dir.path(), "joints.csv"), |text| {
        let t4 = format!("4,{},", Scene::time_s(4));
        let t5 = format!("4,{},", Scene::time_s(5));
        text.replace(&t4, &t5)
    });
    match run(dir.path()) {
        Err(EvalError::TimeMismatch { frame: 4, .. }) => {}
        other => panic!("unexpected {other:?}"),
    }
}

#[test]
fn meta_problems_are_reported() {
    let scene = Scene::small();
    let dir = folders(&scene, |_, _| [0.0; 3]);
    let meta = truth_file(dir.path(), "meta.json");
    let original = std::fs::read_to_string(&meta).unwrap();

    std::fs::write(&meta, original.replace("\"frames\":20", "\"frames\":21")).unwrap();
    match run(dir.path()) {
        Err(EvalError::MetaInvalid { what, .. }) => {
            assert!(what.contains("frames is 21"), "{what}")
        }
        other => panic!("unexpected {other:?}"),
    }
    std::fs::write(
        &meta,
        original.replace("\"height_m\":1.6", "\"height_m\":0.0"),
    )
    .unwrap();
    assert!(matches!(
        run(dir.path()),
        Err(EvalError::MetaInvalid { .. })
    ));
    std::fs::write(&meta, "{\"character\": \"x\"}").unwrap();
    assert!(matches!(run(dir.path()), Err(EvalError::Meta { .. })));
    // Optional fields may be left out.
    let minimal = serde_json::json!({
        "character": "TestFigure", "height_m": 1.6, "fps": 30.0, "frames": 20, "joints": scene.joints
    });
    std::fs::write(&meta, minimal.to_string()).unwrap();
    assert!(run(dir.path()).is_ok());
}
