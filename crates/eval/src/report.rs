//! The accuracy report: a matrix of generated cases (character × segment length × noise, plus random
//! segment lengths, rebuilds that differ and a contact case; × tracking method), each generated, tracked
//! and scored, then tabulated beside its two floors (see [`crate::floors`]).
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
//! // 18 truths, each with one method and two floors.
//! assert_eq!(report.outcomes.len(), 18 * 3);
//! assert!(format_report(&report).contains("0 of 18 cases scored"));
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::path::{Path, PathBuf};
use std::time::Instant;

use serde::Serialize;

use crate::error::EvalError;
use crate::evaluate::{Evaluation, evaluate};
use crate::floors::{Floor, write_floor_result};
use crate::stats::{ErrorStats, noise_growth_floor_mm};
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
/// The noise level the full matrix adds to the standard grid, mm.
pub const FULL_EXTRA_NOISE_SIGMA_MM: f64 = 2.0;
/// Random segment lengths of the full matrix's `seg1..15` cases, frames.
pub const FULL_SEGMENT_RANGE_FRAMES: (usize, usize) = (1, 15);
/// Most smoothing passes a rebuild draws in the full matrix's `smooth` cases.
pub const FULL_REBUILD_SMOOTHING_PASSES: usize = 6;
/// Segment length and noise of the full matrix's extra cases (random lengths excepted): a capture's
/// usual rebuild interval and noise.
pub const FULL_EXTRA_SEGMENT_FRAMES: usize = 5;
/// Noise of the full matrix's extra cases, mm.
pub const FULL_EXTRA_CASE_NOISE_MM: f64 = 1.0;
/// Characters of the contact case: the ones with arms.
pub const CONTACT_CHARACTERS: &[&str] = &["CesiumMan", "RiggedFigure"];

/// How often a generated sequence's mesh is rebuilt.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
pub enum Segments {
    /// Every `K` frames.
    Fixed(usize),
    /// After a seeded random number of frames in `min..=max`.
    Random {
        /// Shortest segment, frames.
        min: usize,
        /// Longest segment, frames.
        max: usize,
    },
}

impl std::fmt::Display for Segments {
    /// `5`, or `1..15` for random lengths.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Fixed(k) => write!(f, "{k}"),
            Self::Random { min, max } => write!(f, "{min}..{max}"),
        }
    }
}

/// What to generate: one synthetic sequence with its truth.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TruthSpec {
    /// Character (rigged model) name.
    pub character: String,
    /// How often the mesh topology changes.
    pub segments: Segments,
    /// Standard deviation of the vertex noise, mm.
    pub noise_sigma_mm: f64,
    /// Each rebuild draws 0 to this many smoothing passes of its surface (seeded), so rebuilds differ
    /// from each other systematically; 0 keeps every rebuild the plain surface-nets surface.
    pub rebuild_smoothing_passes: usize,
    /// The arms are posed against the body (a contact case).
    pub contact: bool,
    /// Number of frames.
    pub frames: usize,
    /// Random seed.
    pub seed: u64,
}

impl TruthSpec {
    /// A plain case: fixed segments, no rebuild variation, no contact.
    pub fn plain(character: &str, segment_length_frames: usize, noise_sigma_mm: f64) -> Self {
        Self {
            character: character.to_owned(),
            segments: Segments::Fixed(segment_length_frames),
            noise_sigma_mm,
            rebuild_smoothing_passes: 0,
            contact: false,
            frames: STANDARD_FRAMES,
            seed: STANDARD_SEED,
        }
    }

    /// Folder name for this truth, e.g. `CesiumMan_seg5_noise1mm`, `CesiumMan_seg1-15_noise1mm`,
    /// `CesiumMan_seg5_noise1mm_smooth6`, `CesiumMan_seg5_noise1mm_contact`.
    pub fn slug(&self) -> String {
        let segments = match self.segments {
            Segments::Fixed(k) => k.to_string(),
            Segments::Random { min, max } => format!("{min}-{max}"),
        };
        format!(
            "{}_seg{segments}_noise{}mm{}",
            safe_name(&self.character),
            self.noise_sigma_mm,
            self.variant_suffix()
        )
    }

    /// `_smooth6`, `_contact`, both, or nothing.
    fn variant_suffix(&self) -> String {
        let mut suffix = String::new();
        if self.rebuild_smoothing_passes > 0 {
            suffix.push_str(&format!("_smooth{}", self.rebuild_smoothing_passes));
        }
        if self.contact {
            suffix.push_str("_contact");
        }
        suffix
    }

    /// What the case varies beyond segments and noise, for the report's `variant` column: `smooth6`,
    /// `contact`, both joined by `+`, or `-`.
    pub fn variant(&self) -> String {
        let suffix = self.variant_suffix();
        if suffix.is_empty() {
            "-".into()
        } else {
            suffix.trim_start_matches('_').replace('_', "+")
        }
    }
}

/// One case: a truth and the tracking method run on it (or one of its [`Floor`]s, by [`Floor::name`]).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct CaseSpec {
    /// The generated sequence.
    pub truth: TruthSpec,
    /// Tracking method name, as the tracker understands it, or a floor's name.
    pub method: String,
}

impl CaseSpec {
    /// Folder name for this case's result, e.g. `CesiumMan_seg5_noise1mm_published`.
    pub fn slug(&self) -> String {
        format!("{}_{}", self.truth.slug(), safe_name(&self.method))
    }

    /// The floor this row shows, if it is a floor rather than a tracking method.
    pub fn floor(&self) -> Option<Floor> {
        Floor::from_name(&self.method)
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

/// The cases of a report: every truth is tracked by every method, and (with `floors`) scored against
/// its two floors.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Matrix {
    /// The sequences to generate, in report order.
    pub truths: Vec<TruthSpec>,
    /// Tracking method names.
    pub methods: Vec<String>,
    /// Whether each truth also gets its [`Floor`] rows.
    pub floors: bool,
}

impl Matrix {
    /// The standard report matrix (3 characters × segment lengths 1, 5, 10 × noise 0 and 1 mm, 270
    /// frames, seed 1) for the given tracking methods, with floors.
    pub fn standard(methods: &[&str]) -> Self {
        let mut truths = Vec::new();
        for character in STANDARD_CHARACTERS {
            for &segment in STANDARD_SEGMENT_LENGTHS_FRAMES {
                for &noise in STANDARD_NOISE_SIGMAS_MM {
                    truths.push(TruthSpec::plain(character, segment, noise));
                }
            }
        }
        Self {
            truths,
            methods: methods.iter().map(|m| m.to_string()).collect(),
            floors: true,
        }
    }

    /// The full report matrix: per character the standard grid with a third noise level (2 mm), then
    /// random segment lengths 1..15, rebuilds that differ (0 to 6 smoothing passes each) and, for the
    /// characters with arms, the contact case (each at 1 mm noise, the fixed ones at 5 frames).
    pub fn full(methods: &[&str]) -> Self {
        let mut truths = Vec::new();
        for character in STANDARD_CHARACTERS {
            for &segment in STANDARD_SEGMENT_LENGTHS_FRAMES {
                for &noise in STANDARD_NOISE_SIGMAS_MM
                    .iter()
                    .chain(&[FULL_EXTRA_NOISE_SIGMA_MM])
                {
                    truths.push(TruthSpec::plain(character, segment, noise));
                }
            }
            let (min, max) = FULL_SEGMENT_RANGE_FRAMES;
            truths.push(TruthSpec {
                segments: Segments::Random { min, max },
                ..TruthSpec::plain(character, 0, FULL_EXTRA_CASE_NOISE_MM)
            });
            truths.push(TruthSpec {
                rebuild_smoothing_passes: FULL_REBUILD_SMOOTHING_PASSES,
                ..TruthSpec::plain(
                    character,
                    FULL_EXTRA_SEGMENT_FRAMES,
                    FULL_EXTRA_CASE_NOISE_MM,
                )
            });
            if CONTACT_CHARACTERS.contains(character) {
                truths.push(TruthSpec {
                    contact: true,
                    ..TruthSpec::plain(
                        character,
                        FULL_EXTRA_SEGMENT_FRAMES,
                        FULL_EXTRA_CASE_NOISE_MM,
                    )
                });
            }
        }
        Self {
            truths,
            methods: methods.iter().map(|m| m.to_string()).collect(),
            floors: true,
        }
    }

    /// Sets every truth's frame count.
    pub fn set_frames(&mut self, frames: usize) {
        for truth in &mut self.truths {
            truth.frames = frames;
        }
    }

    /// Keeps the truths `keep` accepts.
    pub fn retain(&mut self, keep: impl FnMut(&TruthSpec) -> bool) {
        self.truths.retain(keep);
    }

    /// Every truth to generate, in report order.
    pub fn truths(&self) -> Vec<TruthSpec> {
        self.truths.clone()
    }

    /// The methods and floors each truth is scored with, in report order.
    pub fn rows_per_truth(&self) -> Vec<String> {
        let floors = Floor::ALL.iter().filter(|_| self.floors);
        self.methods
            .iter()
            .cloned()
            .chain(floors.map(|f| f.name().to_owned()))
            .collect()
    }

    /// Every case, in report order (each truth followed by its methods, then its floors).
    pub fn cases(&self) -> Vec<CaseSpec> {
        let rows = self.rows_per_truth();
        self.truths
            .iter()
            .flat_map(|truth| {
                rows.iter().map(move |method| CaseSpec {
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
    /// For the snapped floor, `truth/snapped_points.csv` ([`crate::floors::SNAPPED_POINTS_FILE`]) too:
    /// without it that floor's row fails and the others are unaffected.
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
/// Floors are written from the truth folder ([`write_floor_result`]) and scored like methods.
/// Fails only if the work folders cannot be made; a failing case is recorded in the report.
pub fn run_report(
    matrix: &Matrix,
    work_dir: &Path,
    runner: &mut dyn CaseRunner,
) -> Result<Report, EvalError> {
    let rows = matrix.rows_per_truth();
    let total = matrix.truths.len() * rows.len();
    let mut outcomes = Vec::with_capacity(total);
    for truth in &matrix.truths {
        let truth_dir = work_dir.join("truth").join(truth.slug());
        std::fs::create_dir_all(&truth_dir).map_err(|e| EvalError::io(&truth_dir, e))?;
        let generated = runner
            .generate(truth, &truth_dir)
            .map_err(|e| failure(Stage::Generate, e.as_ref()));
        for method in &rows {
            let case = CaseSpec {
                truth: truth.clone(),
                method: method.clone(),
            };
            let result_dir = work_dir.join("results").join(case.slug());
            fresh_dir(&result_dir)?;
            let score = match (&generated, case.floor()) {
                (Err(failed), _) => Err(failed.clone()),
                (Ok(()), None) => score_case(runner, &case, &truth_dir, &result_dir),
                (Ok(()), Some(floor)) => score_floor(floor, &truth_dir, &result_dir),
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

/// A floor needs no tracking: its result is made from the truth folder, then scored.
fn score_floor(
    floor: Floor,
    truth_dir: &Path,
    result_dir: &Path,
) -> Result<CaseScore, CaseFailure> {
    write_floor_result(floor, truth_dir, result_dir)
        .and_then(|()| evaluate(truth_dir, result_dir))
        .map(|evaluation| CaseScore::from_evaluation(&evaluation, 0.0))
        .map_err(|e| failure(Stage::Evaluate, &e))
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
/// Numeric columns per error kind: rmse, median, p95, max, growth, growthN.
const STATS_PER_KIND: usize = 6;

/// Formats the report as one fixed-width table: a row per case with the overall joint-centre and
/// surface-point errors (mm), the centre RMSE as a share of height and the tracking time; each truth's
/// methods are followed by its floors.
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
    let variant_w = width(
        &mut report
            .outcomes
            .iter()
            .map(|o| o.case.truth.variant().chars().count()),
        "variant".len(),
    );
    let method_w = width(
        &mut report
            .outcomes
            .iter()
            .map(|o| o.case.method.chars().count()),
        "method".len(),
    );
    let block = COLUMN * STATS_PER_KIND;
    let spec_w = character_w + 2 + 5 + 2 + 8 + 2 + variant_w + 2 + method_w;

    let mut lines = Vec::with_capacity(report.outcomes.len() + 8);
    let first = report.matrix.truths.first();
    lines.push(format!(
        "accuracy report: {} cases, {} frames each, seed {}; errors in mm over all joints and frames",
        report.outcomes.len(),
        first.map_or(0, |t| t.frames),
        first.map_or(0, |t| t.seed),
    ));
    lines.push(String::new());
    lines.push(format!(
        "{:spec_w$}  {:^block$}  {:^block$}",
        "", "joint centre", "surface point"
    ));
    let mut header = format!(
        "{:<character_w$}  {:>5}  {:>8}  {:<variant_w$}  {:<method_w$}  ",
        "character", "seg", "noise", "variant", "method"
    );
    for kind in 0..2 {
        if kind == 1 {
            header.push_str("  ");
        }
        for h in ["rmse", "median", "p95", "max", "growth", "growthN"] {
            header.push_str(&format!("{h:>COLUMN$}"));
        }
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
            "{:<character_w$}  {:>5}  {:>5} mm  {:<variant_w$}  {:<method_w$}  ",
            case.truth.character,
            case.truth.segments.to_string(),
            case.truth.noise_sigma_mm,
            case.truth.variant(),
            case.method
        );
        match &outcome.score {
            Ok(s) => {
                let floor_mm = noise_growth_floor_mm(case.truth.noise_sigma_mm);
                line.push_str(&stat_cells(&s.centre, floor_mm));
                line.push_str("  ");
                line.push_str(&stat_cells(&s.surface, floor_mm));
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
    let tracked: Vec<&CaseOutcome> = report
        .outcomes
        .iter()
        .filter(|o| o.case.floor().is_none())
        .collect();
    let failed = tracked.iter().filter(|o| o.score.is_err()).count();
    lines.push(format!(
        "{} of {} cases scored; growth = mean of last 10 % of frames / mean of first 10 % (floored at {} mm)",
        tracked.len() - failed,
        tracked.len(),
        crate::stats::GROWTH_FLOOR_MM
    ));
    lines.push(
        "growthN = the same, the first 10 % floored at twice the noise (at least 1 mm)".to_owned(),
    );
    if report.matrix.floors {
        lines.push(
            "floor:snapped = the true points snapped to each frame's mesh, joint = their midpoint (the best a \
             surface tracker can do); floor:midpoint = the true points, joint = their midpoint"
                .to_owned(),
        );
    }
    let mut out = String::new();
    for line in lines {
        out.push_str(line.trim_end());
        out.push('\n');
    }
    out
}

/// The six numeric cells of one error kind; `noise_floor_mm` floors growthN.
fn stat_cells(s: &ErrorStats, noise_floor_mm: f64) -> String {
    format!(
        "{:>COLUMN$.2}{:>COLUMN$.2}{:>COLUMN$.2}{:>COLUMN$.2}{:>COLUMN$.2}{:>COLUMN$.2}",
        s.rmse_mm,
        s.median_mm,
        s.p95_mm,
        s.max_mm,
        s.growth_ratio,
        s.growth_ratio_floored(noise_floor_mm)
    )
}

/// Header of `report.csv`.
pub const REPORT_HEADER: &[&str] = &[
    "character",
    "segment_length_frames",
    "noise_sigma_mm",
    "variant",
    "method",
    "status",
    "centre_rmse_mm",
    "centre_median_mm",
    "centre_p95_mm",
    "centre_max_mm",
    "centre_growth_ratio",
    "centre_growth_ratio_noise_floor",
    "surface_rmse_mm",
    "surface_median_mm",
    "surface_p95_mm",
    "surface_max_mm",
    "surface_growth_ratio",
    "surface_growth_ratio_noise_floor",
    "centre_rmse_pct_height",
    "track_s",
    "flexion_rmse_deg",
    "pronation_rmse_deg",
    "failure",
];

/// Writes the report as CSV, one row per case (floors included, `method` naming them); `segment_length_frames`
/// is `5` or `1..15` for random lengths; a failed case has empty numbers, `status` naming the
/// stage (`failed:track`) and the message in `failure`.
pub fn write_report_csv(report: &Report, path: &Path) -> Result<(), EvalError> {
    write_atomic(path, |w| {
        let mut out = csv::Writer::from_writer(w);
        out.write_record(REPORT_HEADER)?;
        for outcome in &report.outcomes {
            let case = &outcome.case;
            let mut row = vec![
                case.truth.character.clone(),
                case.truth.segments.to_string(),
                case.truth.noise_sigma_mm.to_string(),
                case.truth.variant(),
                case.method.clone(),
            ];
            let floor_mm = noise_growth_floor_mm(case.truth.noise_sigma_mm);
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
                            stats.growth_ratio_floored(floor_mm),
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
                    // Every number column is empty: the header less the five case columns, status and failure.
                    row.extend(std::iter::repeat_n(String::new(), REPORT_HEADER.len() - 7));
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
