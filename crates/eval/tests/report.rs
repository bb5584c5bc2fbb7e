//! The report harness with stand-in generate and track steps, and its table and CSV.

mod common;

use std::cell::RefCell;
use std::path::{Path, PathBuf};

use common::Scene;
use voltrack_eval::ErrorStats;
use voltrack_eval::floors::Floor;
use voltrack_eval::report::{
    CaseError, CaseFailure, CaseOutcome, CaseScore, CaseSpec, Matrix, REPORT_HEADER, Report,
    Segments, Stage, TruthSpec, format_report, run_report, runner, write_report_outputs,
};

fn truth(character: &str, segment_length_frames: usize) -> TruthSpec {
    TruthSpec {
        frames: 20,
        seed: 3,
        ..TruthSpec::plain(character, segment_length_frames, 0.0)
    }
}

fn small_matrix(methods: &[&str]) -> Matrix {
    Matrix {
        truths: vec![
            truth("Alpha", 1),
            truth("Alpha", 5),
            truth("Beta", 1),
            truth("Beta", 5),
        ],
        methods: methods.iter().map(|m| m.to_string()).collect(),
        floors: false,
    }
}

#[test]
fn standard_matrix_covers_every_combination() {
    let matrix = Matrix::standard(&["published", "improved"]);
    assert_eq!(matrix.truths().len(), 3 * 3 * 2);
    let cases = matrix.cases();
    // Two methods and two floors per truth.
    assert_eq!(cases.len(), 3 * 3 * 2 * 4);
    assert!(cases.iter().all(|c| c.truth.frames == 270));
    assert_eq!(cases[0].slug(), "CesiumMan_seg1_noise0mm_published");
    assert_eq!(cases[1].slug(), "CesiumMan_seg1_noise0mm_improved");
    assert_eq!(cases[2].slug(), "CesiumMan_seg1_noise0mm_floor_snapped");
    assert_eq!(cases[3].floor(), Some(Floor::Midpoint));
    assert_eq!(cases[4].truth.noise_sigma_mm, 1.0);
    assert_eq!(
        cases.last().unwrap().slug(),
        "RiggedSimple_seg10_noise1mm_floor_midpoint"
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
        if truth.character == "Beta" && truth.segments == Segments::Fixed(5) {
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
        let beta5 = outcome.case.truth.character == "Beta"
            && outcome.case.truth.segments == Segments::Fixed(5);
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
    assert_eq!(table.lines().count(), 16 + 8);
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
    assert_eq!(&rows[1][3], "-");
    assert_eq!(&rows[1][4], "offset12");
    assert_eq!(&rows[1][5], "ok");
    assert!((rows[1][6].parse::<f64>().unwrap() - 12.0).abs() < 1e-6);
    assert_eq!(&rows[2][5], "failed:track");
    assert_eq!(rows[2].len(), REPORT_HEADER.len());
    assert_eq!(&rows[2][REPORT_HEADER.len() - 1], "tracker lost the hips");
}

#[test]
fn stale_results_are_removed_before_tracking() {
    let work = tempfile::tempdir().unwrap();
    let scene = Scene::small();
    let matrix = Matrix {
        truths: vec![truth("Alpha", 1)],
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
        truths: vec![
            TruthSpec::plain("CesiumMan", 5, 1.0),
            TruthSpec {
                segments: Segments::Random { min: 1, max: 15 },
                contact: true,
                ..TruthSpec::plain("RiggedSimple", 5, 2.0)
            },
        ],
        methods: vec!["published".into(), "bone-constrained".into()],
        floors: false,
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

/// Copies `truth/points.csv` into `truth/snapped_points.csv`, every point moved by `offset_m` in x.
fn write_snapped(truth_dir: &Path, offset_m: f64) {
    let text = std::fs::read_to_string(truth_dir.join("truth/points.csv")).unwrap();
    let mut out = String::new();
    for (i, line) in text.lines().enumerate() {
        if i == 0 {
            out.push_str(line);
        } else {
            let mut fields: Vec<String> = line.split(',').map(str::to_string).collect();
            let x: f64 = fields[4].parse().unwrap();
            fields[4] = (x + offset_m).to_string();
            out.push_str(&fields.join(","));
        }
        out.push('\n');
    }
    std::fs::write(truth_dir.join("truth/snapped_points.csv"), out).unwrap();
}

#[test]
fn floors_are_scored_from_the_truth_without_tracking() {
    let work = tempfile::tempdir().unwrap();
    let scene = Scene::small();
    let matrix = Matrix {
        truths: vec![truth("Alpha", 1), truth("Beta", 1), truth("Gamma", 1)],
        methods: vec!["offset12".into()],
        floors: true,
    };
    let tracked = RefCell::new(0);
    let mut run = runner(
        |truth: &TruthSpec, dir: &Path| -> Result<(), CaseError> {
            scene.write_truth(dir);
            match truth.character.as_str() {
                // Truth points exactly on the mesh: the snapped floor is zero.
                "Alpha" => write_snapped(dir, 0.0),
                "Beta" => write_snapped(dir, 0.003),
                // No snapped file: only that floor fails.
                _ => {}
            }
            Ok(())
        },
        |case: &CaseSpec, _: &Path, out: &Path| -> Result<(), CaseError> {
            assert!(case.floor().is_none(), "floors are never tracked");
            *tracked.borrow_mut() += 1;
            scene.write_result(out, |_, _| [0.012, 0.0, 0.0]);
            Ok(())
        },
    );
    let report = run_report(&matrix, work.path(), &mut run).unwrap();
    assert_eq!(*tracked.borrow(), 3);
    assert_eq!(report.outcomes.len(), 9);
    let score = |i: usize| report.outcomes[i].score.as_ref();
    let alpha_snapped = score(1).unwrap();
    assert_eq!(report.outcomes[1].case.method, "floor:snapped");
    assert_eq!(alpha_snapped.surface.max_mm, 0.0);
    assert!(alpha_snapped.centre.max_mm < 1e-9);
    // The scene's pairs straddle the centre symmetrically, so the midpoint model is exact.
    let alpha_midpoint = score(2).unwrap();
    assert!(alpha_midpoint.centre.max_mm < 1e-9);
    assert_eq!(alpha_midpoint.surface.max_mm, 0.0);
    let beta_snapped = score(4).unwrap();
    assert!((beta_snapped.surface.median_mm - 3.0).abs() < 1e-6);
    assert!((beta_snapped.centre.rmse_mm - 3.0).abs() < 1e-6);
    match score(7) {
        Err(f) => {
            assert_eq!(f.stage, Stage::Evaluate);
            assert!(f.message.contains("snapped_points.csv"), "{}", f.message);
        }
        other => panic!("unexpected {other:?}"),
    }
    assert!(score(8).is_ok());
    let table = format_report(&report);
    // Floors are not counted as cases.
    assert!(table.contains("3 of 3 cases scored"), "{table}");
    assert!(table.contains("floor:midpoint"), "{table}");
}
