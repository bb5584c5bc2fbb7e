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
            "--matrix",
            "standard",
            "--methods",
            "paper",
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

    // 3 segment lengths × 2 noise levels × 1 method, all scored, each with its two floors.
    assert!(stdout.contains("6 of 6 cases scored"), "{stdout}");
    assert!(!stdout.contains("FAILED"), "{stdout}");
    let rows: Vec<&str> = stdout
        .lines()
        .filter(|l| l.starts_with("RiggedSimple"))
        .collect();
    assert_eq!(rows.len(), 18, "{stdout}");
    for (i, row) in rows.iter().enumerate() {
        let fields: Vec<&str> = row.split_whitespace().collect();
        // character, seg, noise, "mm", variant, method, then the centre RMSE.
        let expected = ["paper", "floor:snapped", "floor:midpoint"][i % 3];
        assert_eq!(fields[5], expected, "{row}");
        let rmse_mm: f64 = fields[6].parse().unwrap_or(f64::NAN);
        assert!(rmse_mm.is_finite() && rmse_mm >= 0.0, "{row}");
    }
    assert!(rows[0].contains("    1      0 mm"), "{stdout}");

    // The same table is written, with the CSV beside it, and the tracked frames are cleaned up.
    let table = std::fs::read_to_string(work.path().join("report.txt")).unwrap();
    assert!(stdout.contains(&table), "{table}");
    let csv = std::fs::read_to_string(work.path().join("report.csv")).unwrap();
    assert_eq!(csv.lines().count(), 19, "{csv}");
    assert_eq!(
        csv.lines().filter(|l| l.contains(",paper,ok,")).count(),
        6,
        "{csv}"
    );
    assert_eq!(csv.lines().filter(|l| l.contains(",ok,")).count(), 18);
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

/// The full matrix's new cases on a smoke-sized run: random segment lengths, rebuilds that differ and
/// the contact case, each tracked and scored beside its floors.
#[test]
fn quick_report_runs_the_new_cases_with_their_floors() {
    let work = tempfile::tempdir().unwrap();
    let characters = Path::new(env!("CARGO_MANIFEST_DIR")).join("../io/tests/fixtures/gltf");
    let out = Command::new(env!("CARGO_BIN_EXE_voltrack"))
        .args([
            "report",
            "--quick",
            "--frames",
            "6",
            "--characters",
            "RiggedFigure",
            "--noise-mm",
            "1",
            "--cases",
            "seg1-15,smooth,contact",
            "--methods",
            "paper",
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
    assert!(stdout.contains("3 of 3 cases scored"), "{stdout}");
    assert!(!stdout.contains("FAILED"), "{stdout}");
    let rows: Vec<Vec<&str>> = stdout
        .lines()
        .filter(|l| l.starts_with("RiggedFigure"))
        .map(|l| l.split_whitespace().collect())
        .collect();
    assert_eq!(rows.len(), 9, "{stdout}");
    let variants: Vec<(&str, &str)> = rows.iter().step_by(3).map(|r| (r[1], r[4])).collect();
    assert_eq!(
        variants,
        [("1..15", "-"), ("5", "smooth6"), ("5", "contact")],
        "{stdout}"
    );
    for row in &rows {
        // Centre rmse, median, p95, max, growth, growthN; then the same for the surface points.
        let numbers: Vec<f64> = row[6..18].iter().map(|f| f.parse().unwrap()).collect();
        assert!(
            numbers.iter().all(|v| v.is_finite() && *v >= 0.0),
            "{row:?}"
        );
        match row[5] {
            // The true points themselves: no surface error.
            "floor:midpoint" => assert_eq!(numbers[6], 0.0, "{row:?}"),
            // Noisy, rebuilt meshes lie off the true surface, by millimetres, not more.
            "floor:snapped" => assert!(numbers[7] > 0.0 && numbers[7] < 10.0, "{row:?}"),
            method => assert_eq!(method, "paper"),
        }
    }
    let contact = work.path().join("truth/RiggedFigure_seg5_noise1mm_contact");
    let meta = std::fs::read_to_string(contact.join("meta.json")).unwrap();
    assert!(meta.contains("arm_joint_L_1"), "{meta}");
}
