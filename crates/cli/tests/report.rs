//! `voltrack report` on a smoke-sized matrix: every case is generated, tracked, scored and tabulated.

use std::path::Path;
use std::process::Command;

#[test]
fn quick_report_lists_every_case_with_a_score() {
    let work = tempfile::tempdir().unwrap();
    let characters = Path::new(env!("CARGO_MANIFEST_DIR")).join("../io/tests/fixtures/gltf");
    let out = Command::new(env!("CARGO_BIN_EXE_voltrack"))
        .args([
            "report",
            "--quick",
            "--frames",
            "6",
            "--characters",
            "RiggedSimple",
        ])
        .arg("--characters-dir")
        .arg(&characters)
        .arg("--out")
        .arg(work.path())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stdout}\n{stderr}");

    // 3 segment lengths × 2 noise levels × 1 method, all scored.
    assert!(stdout.contains("6 of 6 cases scored"), "{stdout}");
    assert!(!stdout.contains("FAILED"), "{stdout}");
    let rows: Vec<&str> = stdout
        .lines()
        .filter(|l| l.starts_with("RiggedSimple"))
        .collect();
    assert_eq!(rows.len(), 6, "{stdout}");
    for row in &rows {
        let fields: Vec<&str> = row.split_whitespace().collect();
        // character, seg, noise, "mm", method, then the centre RMSE.
        assert_eq!(fields[4], "paper", "{row}");
        let rmse_mm: f64 = fields[5].parse().unwrap_or(f64::NAN);
        assert!(rmse_mm.is_finite() && rmse_mm >= 0.0, "{row}");
    }
    assert!(rows[0].contains("   1      0 mm"), "{stdout}");

    // The same table is written, with the CSV beside it, and the tracked frames are cleaned up.
    let table = std::fs::read_to_string(work.path().join("report.txt")).unwrap();
    assert!(stdout.contains(&table), "{table}");
    let csv = std::fs::read_to_string(work.path().join("report.csv")).unwrap();
    assert_eq!(csv.lines().count(), 7, "{csv}");
    assert!(
        csv.lines().skip(1).all(|l| l.contains(",paper,ok,")),
        "{csv}"
    );
    let truth = work.path().join("truth/RiggedSimple_seg5_noise1mm");
    assert!(truth.join("meta.json").is_file());
    assert!(!truth.join("mesh").exists());
}

#[test]
fn a_missing_character_is_reported_as_failed_cases() {
    let work = tempfile::tempdir().unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_voltrack"))
        .args(["report", "--quick", "--characters", "Nobody"])
        .arg("--characters-dir")
        .arg(work.path())
        .arg("--out")
        .arg(work.path().join("out"))
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "{stdout}\n{stderr}");
    assert!(stdout.contains("FAILED (generate)"), "{stdout}");
    assert!(stdout.contains("Nobody"), "{stdout}");
    assert!(!stderr.contains("panicked"), "{stderr}");
}
