//! The accuracy report: a fixed matrix of generated cases (character × segment length × noise × tracking
//! method), each generated, tracked and scored, then tabulated.
//!
//! Generating and tracking belong to other crates, so the harness reaches them through [`CaseRunner`]
//! (or two closures wrapped by [`runner`]). A truth is generated once per character, segment length and
//! noise level and shared by every method. A case that fails at any stage is recorded with its message
//! and the report carries on.
//!
//! ```
//! use std::path::Path;
//! use voltrack_eval::report::{CaseError, CaseSpec, Matrix, TruthSpec, format_report, run_report, runner};
//!
//! let work = tempfile::tempdir()?;
//! let mut steps = runner(
//!     // Wire the generator here: write `meta.json`, `truth/` and the OBJ frames into `dir`.
//!     |truth: &TruthSpec, dir: &Path| -> Result<(), CaseError> { Err(format!("{} not generated", truth.slug()).into()) },
//!     // Wire the tracker here: track the frames in `truth_dir`, write `joints.csv` and `points.csv` into `out`.
//!     |_case: &CaseSpec, _truth_dir: &Path, _out: &Path| -> Result<(), CaseError> { Ok(()) },
//! );
//! let report = run_report(&Matrix::standard(&["paper"]), work.path(), &mut steps)?;
//! assert_eq!(report.outcomes.len(), 18);
//! assert!(format_report(&report).contains("0 of 18 cases scored"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use crate::error::EvalError;
use crate::evaluate::{Evaluation, evaluate};
use crate::stats::ErrorStats;
use crate::write::write_atomic;

/// Error type the generate and track steps may return (anything `anyhow` or `thiserror` produces).
pub type CaseError = Box<dyn std::error::Error + Send + Sync>;

/// Characters of the standard report.
pub const STANDARD_CHARACTERS: &[&str] = &["CesiumMan", "RiggedFigure", "RiggedSimple"];
/// Topology segment lengths (frames per mesh connectivity) of the standard report.
pub const STANDARD_SEGMENT_LENGTHS_FRAMES: &[usize] = &[1, 5, 10];
/// Vertex noise levels of the standard report, mm.
pub const STANDARD_NOISE_SIGMAS_MM: &[f64] = &[0.0, 1.0];
/// Frames per case in the standard report.
pub const STANDARD_FRAMES: usize = 270;
/// Seed of the standard report, shared by every case so the cases differ only in their settings.
pub const STANDARD_SEED: u64 = 1;

/// What to generate: one synthetic sequence with its truth.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TruthSpec {
    /// Character (rigged model) name.
    pub character: String,
    /// Frames per mesh topology before connectivity changes.
    pub segment_length_frames: usize,
    /// Standard deviation of the vertex noise, mm.
    pub noise_sigma_mm: f64,
    /// Number of frames.
    pub frames: usize,
    /// Random seed.
    pub seed: u64,
}

impl TruthSpec {
    /// Folder name for this truth, e.g. `CesiumMan_seg5_noise1mm`.
    pub fn slug(&self) -> String {
        format!(
            "{}_seg{}_noise{}mm",
            safe_name(&self.character),
            self.segment_length_frames,
            self.noise_sigma_mm
        )
    }
}

/// One case: a truth and the tracking method run on it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseSpec {
    /// The generated sequence.
    pub truth: TruthSpec,
    /// Tracking method name, as the tracker understands it.
    pub method: String,
}

impl CaseSpec {
    /// Folder name for this case's result, e.g. `CesiumMan_seg5_noise1mm_published`.
    pub fn slug(&self) -> String {
        format!("{}_{}", self.truth.slug(), safe_name(&self.method))
    }
}

fn safe_name(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The axes of a report; every combination is one case.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Matrix {
    /// Character names.
    pub characters: Vec<String>,
    /// Segment lengths, frames.
    pub segment_lengths_frames: Vec<usize>,
    /// Noise levels, mm.
    pub noise_sigmas_mm: Vec<f64>,
    /// Tracking method names.
    pub methods: Vec<String>,
    /// Frames per case.
    pub frames: usize,
    /// Seed for every case.
    pub seed: u64,
}

impl Matrix {
    /// The standard report matrix (3 characters × segment lengths 1, 5, 10 × noise 0 and 1 mm, 270 frames)
    /// for the given tracking methods.
    pub fn standard(methods: &[&str]) -> Self {
        Self {
            characters: STANDARD_CHARACTERS.iter().map(|c| c.to_string()).collect(),
            segment_lengths_frames: STANDARD_SEGMENT_LENGTHS_FRAMES.to_vec(),
            noise_sigmas_mm: STANDARD_NOISE_SIGMAS_MM.to_vec(),
            methods: methods.iter().map(|m| m.to_string()).collect(),
            frames: STANDARD_FRAMES,
            seed: STANDARD_SEED,
        }
    }

    /// Every truth to generate, character-major.
    pub fn truths(&self) -> Vec<TruthSpec> {
        let mut truths = Vec::new();
        for character in &self.characters {
            for &segment_length_frames in &self.segment_lengths_frames {
                for &noise_sigma_mm in &self.noise_sigmas_mm {
                    truths.push(TruthSpec {
                        character: character.clone(),
                        segment_length_frames,
                        noise_sigma_mm,
                        frames: self.frames,
                        seed: self.seed,
                    });
                }
            }
        }
        truths
    }

    /// Every case, in report order (each truth followed by its methods).
    pub fn cases(&self) -> Vec<CaseSpec> {
        self.truths()
            .into_iter()
            .flat_map(|truth| {
                self.methods.iter().map(move |method| CaseSpec {
                    truth: truth.clone(),
                    method: method.clone(),
                })
            })
            .collect()
    }
}

/// The two steps the harness cannot do itself.
pub trait CaseRunner {
    /// Generates the sequence and its truth folder (`meta.json`, `truth/`) into `truth_dir`, which exists.
    fn generate(&mut self, truth: &TruthSpec, truth_dir: &Path) -> Result<(), CaseError>;
    /// Tracks the sequence in `truth_dir` with `case.method`, writing `joints.csv` and `points.csv` into
    /// `result_dir`, which exists and is empty.
    fn track(
        &mut self,
        case: &CaseSpec,
        truth_dir: &Path,
        result_dir: &Path,
    ) -> Result<(), CaseError>;
    /// Called after each case, for progress display; does nothing by default.
    fn finished(&mut self, _outcome: &CaseOutcome, _done: usize, _total: usize) {}
}

/// A [`CaseRunner`] made of two closures; see [`runner`].
pub struct FnRunner<G, T> {
    generate: G,
    track: T,
}

/// Wraps a generate closure and a track closure as a [`CaseRunner`].
pub fn runner<G, T>(generate: G, track: T) -> FnRunner<G, T>
where
    G: FnMut(&TruthSpec, &Path) -> Result<(), CaseError>,
    T: FnMut(&CaseSpec, &Path, &Path) -> Result<(), CaseError>,
{
    FnRunner { generate, track }
}

impl<G, T> CaseRunner for FnRunner<G, T>
where
    G: FnMut(&TruthSpec, &Path) -> Result<(), CaseError>,
    T: FnMut(&CaseSpec, &Path, &Path) -> Result<(), CaseError>,
{
    fn generate(&mut self, truth: &TruthSpec, truth_dir: &Path) -> Result<(), CaseError> {
        (self.generate)(truth, truth_dir)
    }

    fn track(
        &mut self,
        case: &CaseSpec,
        truth_dir: &Path,
        result_dir: &Path,
    ) -> Result<(), CaseError> {
        (self.track)(case, truth_dir, result_dir)
    }
}

/// The scores of a case that ran through.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseScore {
    /// Joint-centre error over all joints and frames.
    pub centre: ErrorStats,
    /// Surface-point error over all joints and frames.
    pub surface: ErrorStats,
    /// Joint-centre RMSE as a percentage of body height.
    pub centre_rmse_pct_height: f64,
    /// Wall-clock time of the track step, seconds.
    pub track_s: f64,
    /// Joint-angle RMSE, where the truth and the result have `angles.csv`.
    pub angles: crate::angles::AngleSummary,
}

impl CaseScore {
    /// Takes the overall figures of `evaluation`.
    pub fn from_evaluation(evaluation: &Evaluation, track_s: f64) -> Self {
        Self {
            centre: evaluation.overall.centre,
            surface: evaluation.overall.surface,
            centre_rmse_pct_height: evaluation.pct_of_height(evaluation.overall.centre.rmse_mm),
            track_s,
            angles: crate::angles::AngleSummary::default(),
        }
    }
}

/// The step a failed case failed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Stage {
    /// Generating the sequence and truth.
    Generate,
    /// Tracking.
    Track,
    /// Scoring the result.
    Evaluate,
}

impl Stage {
    fn as_str(self) -> &'static str {
        match self {
            Self::Generate => "generate",
            Self::Track => "track",
            Self::Evaluate => "evaluate",
        }
    }
}

/// Why a case has no score.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseFailure {
    /// The step that failed.
    pub stage: Stage,
    /// The error, with its causes.
    pub message: String,
}

/// One row of the report.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseOutcome {
    /// The case.
    pub case: CaseSpec,
    /// Its scores, or why there are none.
    pub score: Result<CaseScore, CaseFailure>,
    /// Where its result was written.
    pub result_dir: PathBuf,
}

/// All outcomes of a matrix, in [`Matrix::cases`] order.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// The matrix that was run.
    pub matrix: Matrix,
    /// One outcome per case.
    pub outcomes: Vec<CaseOutcome>,
}

/// Runs every case of `matrix` under `work_dir` (truths in `work_dir/truth/<truth slug>`, results in
/// `work_dir/results/<case slug>`, each result folder emptied first so a stale file is never scored).
/// Fails only if the work folders cannot be made; a failing case is recorded in the report.
pub fn run_report(
    matrix: &Matrix,
    work_dir: &Path,
    runner: &mut dyn CaseRunner,
) -> Result<Report, EvalError> {
    let total = matrix.truths().len() * matrix.methods.len();
    let mut outcomes = Vec::with_capacity(total);
    for truth in matrix.truths() {
        let truth_dir = work_dir.join("truth").join(truth.slug());
        std::fs::create_dir_all(&truth_dir).map_err(|e| EvalError::io(&truth_dir, e))?;
        let generated = runner
            .generate(&truth, &truth_dir)
            .map_err(|e| failure(Stage::Generate, e.as_ref()));
        for method in &matrix.methods {
            let case = CaseSpec {
                truth: truth.clone(),
                method: method.clone(),
            };
            let result_dir = work_dir.join("results").join(case.slug());
            fresh_dir(&result_dir)?;
            let score = match &generated {
                Err(failed) => Err(failed.clone()),
                Ok(()) => score_case(runner, &case, &truth_dir, &result_dir),
            };
            let outcome = CaseOutcome {
                case,
                score,
                result_dir,
            };
            runner.finished(&outcome, outcomes.len() + 1, total);
            outcomes.push(outcome);
        }
    }
    Ok(Report {
        matrix: matrix.clone(),
        outcomes,
    })
}

fn score_case(
    runner: &mut dyn CaseRunner,
    case: &CaseSpec,
    truth_dir: &Path,
    result_dir: &Path,
) -> Result<CaseScore, CaseFailure> {
    let started = Instant::now();
    runner
        .track(case, truth_dir, result_dir)
        .map_err(|e| failure(Stage::Track, e.as_ref()))?;
    let track_s = started.elapsed().as_secs_f64();
    let evaluation = evaluate(truth_dir, result_dir).map_err(|e| failure(Stage::Evaluate, &e))?;
    let mut score = CaseScore::from_evaluation(&evaluation, track_s);
    let (truth_angles, result_angles) = (
        truth_dir.join("truth").join(crate::angles::ANGLES_FILE),
        result_dir.join(crate::angles::ANGLES_FILE),
    );
    if truth_angles.exists() && result_angles.exists() {
        let scores = crate::angles::score_angles(&truth_angles, &result_angles)
            .map_err(|e| failure(Stage::Evaluate, &e))?;
        score.angles = crate::angles::AngleSummary::of(&scores);
    }
    Ok(score)
}

fn fresh_dir(dir: &Path) -> Result<(), EvalError> {
    if dir.exists() {
        std::fs::remove_dir_all(dir).map_err(|e| EvalError::io(dir, e))?;
    }
    std::fs::create_dir_all(dir).map_err(|e| EvalError::io(dir, e))
}

/// The error and its chain of causes on one line.
fn failure(stage: Stage, error: &(dyn std::error::Error + 'static)) -> CaseFailure {
    let mut message = error.to_string();
    let mut source = error.source();
    while let Some(cause) = source {
        message.push_str(": ");
        message.push_str(&cause.to_string());
        source = cause.source();
    }
    CaseFailure { stage, message }
}

/// Width of one numeric column of the report table.
const COLUMN: usize = 8;

/// Formats the report as one fixed-width table: a row per case with the overall joint-centre and
/// surface-point errors (mm), the centre RMSE as a share of height and the tracking time.
pub fn format_report(report: &Report) -> String {
    let width =
        |texts: &mut dyn Iterator<Item = usize>, min: usize| texts.max().unwrap_or(0).max(min);
    let character_w = width(
        &mut report
            .outcomes
            .iter()
            .map(|o| o.case.truth.character.chars().count()),
        "character".len(),
    );
    let method_w = width(
        &mut report
            .outcomes
            .iter()
            .map(|o| o.case.method.chars().count()),
        "method".len(),
    );
    let block_centre = COLUMN * 5;
    let block_surface = COLUMN * 4;
    let spec_w = character_w + 2 + 4 + 2 + 8 + 2 + method_w;

    let mut lines = Vec::with_capacity(report.outcomes.len() + 6);
    lines.push(format!(
        "accuracy report: {} cases, {} frames each, seed {}; errors in mm over all joints and frames",
        report.outcomes.len(),
        report.matrix.frames,
        report.matrix.seed
    ));
    lines.push(String::new());
    lines.push(format!(
        "{:spec_w$}  {:^block_centre$}  {:^block_surface$}",
        "", "joint centre", "surface point"
    ));
    let mut header = format!(
        "{:<character_w$}  {:>4}  {:>8}  {:<method_w$}  ",
        "character", "seg", "noise", "method"
    );
    for h in ["rmse", "median", "p95", "max", "growth"] {
        header.push_str(&format!("{h:>COLUMN$}"));
    }
    header.push_str("  ");
    for h in ["rmse", "p95", "max", "growth"] {
        header.push_str(&format!("{h:>COLUMN$}"));
    }
    header.push_str(&format!(
        "  {:>COLUMN$}{:>COLUMN$}{:>COLUMN$}{:>COLUMN$}",
        "rmse %h", "track s", "flex °", "pron °"
    ));
    let rule = "-".repeat(header.chars().count());
    lines.push(header);
    lines.push(rule.clone());
    for outcome in &report.outcomes {
        let case = &outcome.case;
        let mut line = format!(
            "{:<character_w$}  {:>4}  {:>5} mm  {:<method_w$}  ",
            case.truth.character,
            case.truth.segment_length_frames,
            case.truth.noise_sigma_mm,
            case.method
        );
        match &outcome.score {
            Ok(s) => {
                let c = &s.centre;
                line.push_str(&format!(
                    "{:>COLUMN$.2}{:>COLUMN$.2}{:>COLUMN$.2}{:>COLUMN$.2}{:>COLUMN$.2}  ",
                    c.rmse_mm, c.median_mm, c.p95_mm, c.max_mm, c.growth_ratio
                ));
                let p = &s.surface;
                line.push_str(&format!(
                    "{:>COLUMN$.2}{:>COLUMN$.2}{:>COLUMN$.2}{:>COLUMN$.2}",
                    p.rmse_mm, p.p95_mm, p.max_mm, p.growth_ratio
                ));
                line.push_str(&format!(
                    "  {:>COLUMN$.3}{:>COLUMN$.2}",
                    s.centre_rmse_pct_height, s.track_s
                ));
                let degrees = |v: Option<f64>| v.map_or("-".to_owned(), |v| format!("{v:.2}"));
                line.push_str(&format!(
                    "{:>COLUMN$}{:>COLUMN$}",
                    degrees(s.angles.flexion_rmse_deg),
                    degrees(s.angles.pronation_rmse_deg)
                ));
            }
            Err(f) => line.push_str(&format!("FAILED ({}): {}", f.stage.as_str(), f.message)),
        }
        lines.push(line);
    }
    lines.push(rule);
    let failed = report.outcomes.iter().filter(|o| o.score.is_err()).count();
    lines.push(format!(
        "{} of {} cases scored; growth = mean of last 10 % of frames / mean of first 10 % (floored at {} mm)",
        report.outcomes.len() - failed,
        report.outcomes.len(),
        crate::stats::GROWTH_FLOOR_MM
    ));
    let mut out = String::new();
    for line in lines {
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

/// Header of `report.csv`.
pub const REPORT_HEADER: &[&str] = &[
    "character",
    "segment_length_frames",
    "noise_sigma_mm",
    "method",
    "status",
    "centre_rmse_mm",
    "centre_median_mm",
    "centre_p95_mm",
    "centre_max_mm",
    "centre_growth_ratio",
    "surface_rmse_mm",
    "surface_median_mm",
    "surface_p95_mm",
    "surface_max_mm",
    "surface_growth_ratio",
    "centre_rmse_pct_height",
    "track_s",
    "flexion_rmse_deg",
    "pronation_rmse_deg",
    "failure",
];

/// Writes the report as CSV, one row per case; a failed case has empty numbers, `status` naming the
/// stage (`failed:track`) and the message in `failure`.
pub fn write_report_csv(report: &Report, path: &Path) -> Result<(), EvalError> {
    write_atomic(path, |w| {
        let mut out = csv::Writer::from_writer(w);
        out.write_record(REPORT_HEADER)?;
        for outcome in &report.outcomes {
            let case = &outcome.case;
            let mut row = vec![
                case.truth.character.clone(),
                case.truth.segment_length_frames.to_string(),
                case.truth.noise_sigma_mm.to_string(),
                case.method.clone(),
            ];
            match &outcome.score {
                Ok(s) => {
                    row.push("ok".into());
                    for stats in [&s.centre, &s.surface] {
                        for v in [
                            stats.rmse_mm,
                            stats.median_mm,
                            stats.p95_mm,
                            stats.max_mm,
                            stats.growth_ratio,
                        ] {
                            row.push(format!("{v:.6}"));
                        }
                    }
                    row.push(format!("{:.6}", s.centre_rmse_pct_height));
                    row.push(format!("{:.6}", s.track_s));
                    for v in [s.angles.flexion_rmse_deg, s.angles.pronation_rmse_deg] {
                        row.push(v.map_or(String::new(), |v| format!("{v:.6}")));
                    }
                    row.push(String::new());
                }
                Err(f) => {
                    row.push(format!("failed:{}", f.stage.as_str()));
                    row.extend(std::iter::repeat_n(String::new(), 14));
                    row.push(f.message.clone());
                }
            }
            out.write_record(&row)?;
        }
        out.flush()
    })
}

/// File name of the report table.
pub const REPORT_TABLE_FILE: &str = "report.txt";
/// File name of the report CSV.
pub const REPORT_CSV_FILE: &str = "report.csv";

/// Writes `report.txt` ([`format_report`]) and `report.csv` ([`write_report_csv`]) into `dir`, creating it
/// if needed; returns the two paths.
pub fn write_report_outputs(report: &Report, dir: &Path) -> Result<[PathBuf; 2], EvalError> {
    std::fs::create_dir_all(dir).map_err(|e| EvalError::io(dir, e))?;
    let table = dir.join(REPORT_TABLE_FILE);
    let csv = dir.join(REPORT_CSV_FILE);
    let text = format_report(report);
    write_atomic(&table, |w| w.write_all(text.as_bytes()))?;
    write_report_csv(report, &csv)?;
    Ok([table, csv])
}
