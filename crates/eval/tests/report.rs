//! The report harness with stand-in generate and track steps, and its table and CSV.

mod common;

use std::cell::RefCell;
use std::path::{Path, PathBuf};

use common::Scene;
use voltrack_eval::ErrorStats;
use voltrack_eval::report::{
    CaseError, CaseFailure, CaseOutcome, CaseScore, CaseSpec, Matrix, REPORT_HEADER, Report, Stage,
    TruthSpec, format_report, run_report, runner, write_report_outputs,
};

fn small_matrix(methods: &[&str]) -> Matrix {
    Matrix {
        characters: vec!["Alpha".into(), "Beta".into()],
        segment_lengths_frames: vec![1, 5],
        noise_sigmas_mm: vec![0.0],
        methods: methods.iter().map(|m| m.to_string()).collect(),
        frames: 20,
        seed: 3,
    }
}

#[test]
fn standard_matrix_covers_every_combination() {
    let matrix = Matrix::standard(&["published", "improved"]);
    assert_eq!(matrix.truths().len(), 3 * 3 * 2);
    let cases = matrix.cases();
    assert_eq!(cases.len(), 3 * 3 * 2 * 2);
    assert!(cases.iter().all(|c| c.truth.frames == 270));
    assert_eq!(cases[0].slug(), "CesiumMan_seg1_noise0mm_published");
    assert_eq!(cases[1].slug(), "CesiumMan_seg1_noise0mm_improved");
    assert_eq!(cases[3].truth.noise_sigma_mm, 1.0);
    assert_eq!(
        cases.last().unwrap().slug(),
        "RiggedSimple_seg10_noise1mm_improved"
    );
    let mut slugs: Vec<String> = cases.iter().map(CaseSpec::slug).collect();
    slugs.sort();
    slugs.dedup();
    assert_eq!(slugs.len(), cases.len(), "case folders must not collide");
}

#[test]
fn run_report_generates_once_per_truth_and_scores_each_method() {
    let work = tempfile::tempdir().unwrap();
    let scene = Scene::small();
    let generated = RefCell::new(Vec::<PathBuf>::new());
    let matrix = small_matrix(&["exact", "offset12", "broken", "short"]);

    let generate = |truth: &TruthSpec, dir: &Path| -> Result<(), CaseError> {
        if truth.character == "Beta" && truth.segment_length_frames == 5 {
            return Err("no such rig".into());
        }
        assert_eq!(truth.frames, 20);
        generated.borrow_mut().push(dir.to_path_buf());
        scene.write_truth(dir);
        Ok(())
    };
    let track = |case: &CaseSpec, truth_dir: &Path, result_dir: &Path| -> Result<(), CaseError> {
        assert!(truth_dir.join("meta.json").exists());
        assert_eq!(
            std::fs::read_dir(result_dir)?.count(),
            0,
            "result folder not emptied"
        );
        match case.method.as_str() {
            "exact" => scene.write_result(result_dir, |_, _| [0.0; 3]),
            "offset12" => scene.write_result(result_dir, |_, _| [0.012, 0.0, 0.0]),
            "short" => {
                scene.write_result(result_dir, |_, _| [0.0; 3]);
                let joints = result_dir.join("joints.csv");
                let text = std::fs::read_to_string(&joints)?;
                let kept: Vec<&str> = text.lines().filter(|l| !l.starts_with("19,")).collect();
                std::fs::write(&joints, kept.join("\n") + "\n")?;
            }
            _ => return Err(std::io::Error::other("tracker lost the hips").into()),
        }
        Ok(())
    };
    let mut run = runner(generate, track);
    let report = run_report(&matrix, work.path(), &mut run).unwrap();

    assert_eq!(
        generated.borrow().len(),
        3,
        "one generation per successful truth"
    );
    assert_eq!(report.outcomes.len(), 16);
    for outcome in &report.outcomes {
        let beta5 =
            outcome.case.truth.character == "Beta" && outcome.case.truth.segment_length_frames == 5;
        match (outcome.case.method.as_str(), &outcome.score) {
            (_, Err(f)) if beta5 => {
                assert_eq!(f.stage, Stage::Generate);
                assert_eq!(f.message, "no such rig");
            }
            ("exact", Ok(s)) => {
                assert_eq!(s.centre.max_mm, 0.0);
                assert_eq!(s.surface.max_mm, 0.0);
            }
            ("offset12", Ok(s)) => {
                assert!((s.centre.rmse_mm - 12.0).abs() < 1e-9);
                assert!((s.surface.p95_mm - 12.0).abs() < 1e-9);
                assert!((s.centre_rmse_pct_height - 0.75).abs() < 1e-9);
            }
            ("broken", Err(f)) => {
                assert_eq!(f.stage, Stage::Track);
                assert!(f.message.contains("lost the hips"));
            }
            ("short", Err(f)) => {
                assert_eq!(f.stage, Stage::Evaluate);
                assert!(f.message.contains("has 19"), "{}", f.message);
            }
            (method, score) => panic!("{method}: unexpected {score:?}"),
        }
    }

    let table = format_report(&report);
    assert_eq!(table.lines().count(), 16 + 7);
    assert!(table.contains("6 of 16 cases scored"), "{table}");

    let [table_path, csv_path] = write_report_outputs(&report, &work.path().join("out")).unwrap();
    assert_eq!(std::fs::read_to_string(table_path).unwrap(), table);
    let mut reader = csv::Reader::from_path(&csv_path).unwrap();
    let header: Vec<String> = reader
        .headers()
        .unwrap()
        .iter()
        .map(str::to_string)
        .collect();
    assert_eq!(header, REPORT_HEADER);
    let rows: Vec<csv::StringRecord> = reader.records().map(Result::unwrap).collect();
    assert_eq!(rows.len(), 16);
    assert_eq!(&rows[1][3], "offset12");
    assert_eq!(&rows[1][4], "ok");
    assert!((rows[1][5].parse::<f64>().unwrap() - 12.0).abs() < 1e-6);
    assert_eq!(&rows[2][4], "failed:track");
    assert_eq!(&rows[2][19], "tracker lost the hips");
}

#[test]
fn stale_results_are_removed_before_tracking() {
    let work = tempfile::tempdir().unwrap();
    let scene = Scene::small();
    let matrix = Matrix {
        characters: vec!["Alpha".into()],
        segment_lengths_frames: vec![1],
        ..small_matrix(&["exact"])
    };
    let mut first = runner(
        |_: &TruthSpec, dir: &Path| -> Result<(), CaseError> {
            scene.write_truth(dir);
            Ok(())
        },
        |_: &CaseSpec, _: &Path, out: &Path| -> Result<(), CaseError> {
            scene.write_result(out, |_, _| [0.0; 3]);
            Ok(())
        },
    );
    assert!(
        run_report(&matrix, work.path(), &mut first)
            .unwrap()
            .outcomes[0]
            .score
            .is_ok()
    );
    // The second tracker writes nothing but claims success: scoring must fail, not reuse old files.
    let mut second = runner(
        |_: &TruthSpec, dir: &Path| -> Result<(), CaseError> {
            scene.write_truth(dir);
            Ok(())
        },
        |_: &CaseSpec, _: &Path, _: &Path| -> Result<(), CaseError> { Ok(()) },
    );
    let report = run_report(&matrix, work.path(), &mut second).unwrap();
    match &report.outcomes[0].score {
        Err(f) => assert_eq!(f.stage, Stage::Evaluate),
        other => panic!("unexpected {other:?}"),
    }
}

fn stats(rmse_mm: f64, growth_ratio: f64) -> ErrorStats {
    ErrorStats {
        count: 270,
        rmse_mm,
        mean_mm: rmse_mm * 0.9,
        median_mm: rmse_mm * 0.85,
        p95_mm: rmse_mm * 1.6,
        max_mm: rmse_mm * 2.5,
        first_window_mean_mm: 1.0,
        last_window_mean_mm: growth_ratio,
        growth_ratio,
    }
}

#[test]
fn report_table_snapshot() {
    let matrix = Matrix {
        characters: vec!["CesiumMan".into(), "RiggedSimple".into()],
        segment_lengths_frames: vec![5],
        noise_sigmas_mm: vec![1.0],
        methods: vec!["published".into(), "bone-constrained".into()],
        frames: 270,
        seed: 1,
    };
    let scores = [
        Ok(CaseScore {
            centre: stats(18.25, 4.5),
            surface: stats(9.5, 3.25),
            centre_rmse_pct_height: 1.2,
            track_s: 3.4,
            angles: voltrack_eval::angles::AngleSummary {
                flexion_rmse_deg: Some(2.5),
                pronation_rmse_deg: Some(4.25),
            },
        }),
        Ok(CaseScore {
            centre: stats(6.125, 1.1),
            surface: stats(4.0, 1.05),
            centre_rmse_pct_height: 0.4,
            track_s: 4.75,
            angles: Default::default(),
        }),
        Ok(CaseScore {
            centre: stats(22.0, 7.0),
            surface: stats(12.0, 5.0),
            centre_rmse_pct_height: 1.1,
            track_s: 1.5,
            angles: Default::default(),
        }),
        Err(CaseFailure {
            stage: Stage::Track,
            message: "frame 12: joint `Knee` lost its pair".into(),
        }),
    ];
    let outcomes = matrix
        .cases()
        .into_iter()
        .zip(scores)
        .map(|(case, score)| CaseOutcome {
            result_dir: PathBuf::from(case.slug()),
            case,
            score,
        })
        .collect();
    let report = Report { matrix, outcomes };
    insta::assert_snapshot!(format_report(&report));
}
