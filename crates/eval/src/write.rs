//! Writing the evaluation to disk: `errors.csv`, `summary.csv`, `summary.txt` and the plots, each written
//! to a temporary file in the target folder and renamed into place so no reader sees half a file.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::EvalError;
use crate::evaluate::{Evaluation, JointSummary};
use crate::stats::{ErrorStats, noise_growth_floor_mm};

/// Header of `errors.csv`.
pub const ERRORS_HEADER: &[&str] = &[
    "frame",
    "time",
    "joint",
    "joint_error_mm",
    "point_a_error_mm",
    "point_b_error_mm",
    "joint_error_pct_height",
    "point_a_error_pct_height",
    "point_b_error_pct_height",
];

/// Header of `summary.csv`; `kind` is `centre` (joint centre) or `surface` (points a and b pooled);
/// `growth_ratio_noise_floor` floors the first window at twice the noise, at least 1 mm.
pub const SUMMARY_HEADER: &[&str] = &[
    "joint",
    "kind",
    "count",
    "rmse_mm",
    "mean_mm",
    "median_mm",
    "p95_mm",
    "max_mm",
    "first10_mean_mm",
    "last10_mean_mm",
    "growth_ratio",
    "rmse_pct_height",
    "p95_pct_height",
    "max_pct_height",
    "growth_ratio_noise_floor",
];

/// File name of the per-frame errors.
pub const ERRORS_FILE: &str = "errors.csv";
/// File name of the summary table as CSV.
pub const SUMMARY_FILE: &str = "summary.csv";
/// File name of the fixed-width summary table.
pub const TABLE_FILE: &str = "summary.txt";
/// Folder (under the output folder) holding the PNG plots.
pub const PLOTS_DIR: &str = "plots";

/// Paths of everything [`write_outputs`] wrote.
#[derive(Debug, Clone, Default)]
pub struct WrittenFiles {
    /// `errors.csv`.
    pub errors_csv: PathBuf,
    /// `summary.csv`.
    pub summary_csv: PathBuf,
    /// `summary.txt`.
    pub table_txt: PathBuf,
    /// The PNG plots, empty if plots were not asked for.
    pub plots: Vec<PathBuf>,
}

/// Writes `errors.csv`, `summary.csv`, `summary.txt` and (if `plots`) the PNG charts into `out_dir`,
/// creating it if needed.
pub fn write_outputs(
    evaluation: &Evaluation,
    out_dir: &Path,
    plots: bool,
) -> Result<WrittenFiles, EvalError> {
    std::fs::create_dir_all(out_dir).map_err(|e| EvalError::io(out_dir, e))?;
    let written = WrittenFiles {
        errors_csv: out_dir.join(ERRORS_FILE),
        summary_csv: out_dir.join(SUMMARY_FILE),
        table_txt: out_dir.join(TABLE_FILE),
        plots: if plots {
            crate::plot::write_plots(evaluation, &out_dir.join(PLOTS_DIR))?
        } else {
            Vec::new()
        },
    };
    write_errors_csv(evaluation, &written.errors_csv)?;
    write_summary_csv(evaluation, &written.summary_csv)?;
    let table = crate::table::format_table(evaluation);
    write_atomic(&written.table_txt, |w| w.write_all(table.as_bytes()))?;
    Ok(written)
}

/// Writes the per-frame per-joint errors to `path`.
pub fn write_errors_csv(evaluation: &Evaluation, path: &Path) -> Result<(), EvalError> {
    write_csv(path, ERRORS_HEADER, |out| {
        for e in &evaluation.errors {
            let joint = evaluation.joints.get(e.joint).map_or("", String::as_str);
            let mm = [e.joint_error_mm, e.point_a_error_mm, e.point_b_error_mm];
            let mut row = vec![e.frame.to_string(), number(e.time_s), joint.to_string()];
            row.extend(mm.iter().map(|v| number(*v)));
            row.extend(mm.iter().map(|v| number(evaluation.pct_of_height(*v))));
            out.write_record(&row)?;
        }
        Ok(())
    })
}

/// Writes one `centre` and one `surface` row per joint, then the two rows of the pooled summary.
pub fn write_summary_csv(evaluation: &Evaluation, path: &Path) -> Result<(), EvalError> {
    write_csv(path, SUMMARY_HEADER, |out| {
        let summaries: Vec<&JointSummary> = evaluation
            .per_joint
            .iter()
            .chain(std::iter::once(&evaluation.overall))
            .collect();
        for summary in summaries {
            for (kind, stats) in [("centre", &summary.centre), ("surface", &summary.surface)] {
                out.write_record(summary_row(evaluation, &summary.joint, kind, stats))?;
            }
        }
        Ok(())
    })
}

fn summary_row(evaluation: &Evaluation, joint: &str, kind: &str, s: &ErrorStats) -> Vec<String> {
    let pct = |mm: f64| number(evaluation.pct_of_height(mm));
    vec![
        joint.to_string(),
        kind.to_string(),
        s.count.to_string(),
        number(s.rmse_mm),
        number(s.mean_mm),
        number(s.median_mm),
        number(s.p95_mm),
        number(s.max_mm),
        number(s.first_window_mean_mm),
        number(s.last_window_mean_mm),
        number(s.growth_ratio),
        pct(s.rmse_mm),
        pct(s.p95_mm),
        pct(s.max_mm),
        number(s.growth_ratio_floored(noise_growth_floor_mm(evaluation.meta.noise_sigma_mm))),
    ]
}

/// Plain decimal with six places: a nanometre in mm, a microsecond in s.
fn number(value: f64) -> String {
    format!("{value:.6}")
}

fn write_csv(
    path: &Path,
    header: &[&str],
    rows: impl FnOnce(&mut csv::Writer<&mut dyn Write>) -> csv::Result<()>,
) -> Result<(), EvalError> {
    write_atomic(path, |w| {
        let mut out = csv::Writer::from_writer(w);
        out.write_record(header)?;
        rows(&mut out)?;
        out.flush()
    })
}

/// Writes `path` through a temporary file in the same folder, renamed over `path` once complete. The
/// temporary file is an ordinary file (so the result gets the usual umask permissions) named after the
/// target and this process, and is removed if writing fails.
pub fn write_atomic(
    path: &Path,
    fill: impl FnOnce(&mut dyn Write) -> std::io::Result<()>,
) -> Result<(), EvalError> {
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let temp = path.with_file_name(format!(".{name}.{}.tmp", std::process::id()));
    let result = (|| {
        let file = std::fs::File::create(&temp)?;
        let mut buffered = std::io::BufWriter::new(file);
        fill(&mut buffered)?;
        let file = buffered.into_inner().map_err(|e| e.into_error())?;
        file.sync_all()?;
        std::fs::rename(&temp, path)
    })();
    if let Err(source) = result {
        // Best effort: the temporary may not exist if creating it was what failed.
        let _ = std::fs::remove_file(&temp);
        return Err(EvalError::io(path, source));
    }
    Ok(())
}
