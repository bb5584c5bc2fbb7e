//! The fixed-width summary table printed to the terminal and pasted into the README.

use std::fmt::Write;

use crate::evaluate::{Evaluation, JointSummary};
use crate::stats::{ErrorStats, GROWTH_FLOOR_MM, noise_growth_floor_mm};

/// Width of one numeric column.
const COLUMN: usize = 8;
/// Statistic columns per error kind: rmse, median, p95, max, growth, growthN.
const STATS_PER_KIND: usize = 6;

/// Formats the per-joint and overall summaries of `evaluation` as a fixed-width text table.
pub fn format_table(evaluation: &Evaluation) -> String {
    let meta = &evaluation.meta;
    let name_width = evaluation
        .per_joint
        .iter()
        .chain(std::iter::once(&evaluation.overall))
        .map(|s| s.joint.chars().count())
        .max()
        .unwrap_or(0)
        .max("joint".len());
    let block = COLUMN * STATS_PER_KIND;
    let noise_floor_mm = noise_growth_floor_mm(meta.noise_sigma_mm);

    let mut out = String::new();
    // Writing to a String cannot fail, so the results of writeln! are ignored.
    let _ = writeln!(
        out,
        "{}: height {:.3} m, {} frames at {} fps, {} joints, noise {} mm, seed {}",
        meta.character,
        meta.height_m,
        evaluation.frames.len(),
        meta.fps,
        evaluation.joints.len(),
        meta.noise_sigma_mm,
        meta.seed,
    );
    let _ = writeln!(
        out,
        "errors in mm; growth = mean of last 10 % of frames / mean of first 10 % (floored at {GROWTH_FLOOR_MM} mm)"
    );
    let _ = writeln!(
        out,
        "growthN = the same, the first 10 % floored at {noise_floor_mm} mm (twice the noise, at least {GROWTH_FLOOR_MM} mm)"
    );
    let _ = writeln!(out);
    let groups = format!(
        "{:name_width$}  {:^block$}  {:^block$}",
        "", "joint centre", "surface point"
    );
    let _ = writeln!(out, "{}", groups.trim_end());
    let heads = ["rmse", "median", "p95", "max", "growth", "growthN"];
    let mut header = format!("{:name_width$}", "joint");
    for _ in 0..2 {
        header.push_str("  ");
        for h in heads {
            let _ = write!(header, "{h:>COLUMN$}");
        }
    }
    let _ = writeln!(out, "{header}");
    let _ = writeln!(out, "{}", "-".repeat(header.chars().count()));
    for summary in &evaluation.per_joint {
        let _ = writeln!(out, "{}", row(summary, name_width, noise_floor_mm));
    }
    let _ = writeln!(out, "{}", "-".repeat(header.chars().count()));
    let _ = writeln!(
        out,
        "{}",
        row(&evaluation.overall, name_width, noise_floor_mm)
    );
    let _ = writeln!(
        out,
        "overall rmse as share of height: joint centre {:.2} %, surface point {:.2} %",
        evaluation.pct_of_height(evaluation.overall.centre.rmse_mm),
        evaluation.pct_of_height(evaluation.overall.surface.rmse_mm),
    );
    out
}

fn row(summary: &JointSummary, name_width: usize, noise_floor_mm: f64) -> String {
    let mut line = format!("{:name_width$}", summary.joint);
    for stats in [&summary.centre, &summary.surface] {
        line.push_str("  ");
        line.push_str(&stat_cells(stats, noise_floor_mm));
    }
    line
}

/// The six numeric cells of one error kind; `noise_floor_mm` floors the second growth ratio.
pub(crate) fn stat_cells(s: &ErrorStats, noise_floor_mm: f64) -> String {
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
