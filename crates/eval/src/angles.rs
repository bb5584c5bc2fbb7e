//! Joint-angle scoring: a result's `angles.csv` against the truth's `truth/angles.csv`
//! (both as `voltrack track` and `voltrack synth` write them:
//! `frame,time,joint,angle,anatomy,degrees,...`).
//!
//! Per joint and angle, the RMSE and maximum of the difference over the frames
//! both files have; differences are wrapped to ±180° (a plane of elevation
//! near ±180° is one direction).

use std::collections::BTreeMap;
use std::fmt::Write as _;
use std::path::Path;

use crate::EvalError;
use crate::write::write_atomic;

/// File name of the angles in a result folder and under `truth/`.
pub const ANGLES_FILE: &str = "angles.csv";
/// File name of the angle scores.
pub const ANGLE_SCORES_FILE: &str = "angles_summary.csv";

/// The score of one angle at one joint.
#[derive(Debug, Clone, PartialEq)]
pub struct AngleScore {
    /// Joint name.
    pub joint: String,
    /// Angle (`flexion`, `elevation`, `plane_of_elevation`, `axial_rotation`).
    pub angle: String,
    /// Anatomical name, empty when the names do not tell.
    pub anatomy: String,
    /// Root mean square of the difference, degrees.
    pub rmse_deg: f64,
    /// Largest absolute difference, degrees.
    pub max_deg: f64,
    /// Frames scored.
    pub frames: usize,
}

type AngleKey = (String, String);

/// `(joint, angle) -> (anatomy, frame -> degrees)`.
fn read_angles(
    path: &Path,
) -> Result<BTreeMap<AngleKey, (String, BTreeMap<usize, f64>)>, EvalError> {
    let file = std::fs::File::open(path).map_err(|e| EvalError::io(path, e))?;
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .trim(csv::Trim::All)
        .from_reader(std::io::BufReader::new(file));
    let csv_error = |source: csv::Error| EvalError::Csv {
        path: path.to_path_buf(),
        line: source.position().map_or(0, |p| p.line()),
        source,
    };
    let header = reader.headers().map_err(csv_error)?.clone();
    let column = |name: &str| {
        header
            .iter()
            .position(|h| h == name)
            .ok_or_else(|| EvalError::Angles {
                path: path.to_path_buf(),
                line: 1,
                what: format!("no `{name}` column"),
            })
    };
    let (frame, joint, angle, anatomy, degrees) = (
        column("frame")?,
        column("joint")?,
        column("angle")?,
        column("anatomy")?,
        column("degrees")?,
    );
    let mut out: BTreeMap<AngleKey, (String, BTreeMap<usize, f64>)> = BTreeMap::new();
    for record in reader.records() {
        let record = record.map_err(csv_error)?;
        let line = record.position().map_or(0, |p| p.line());
        let bad = |what: String| EvalError::Angles {
            path: path.to_path_buf(),
            line,
            what,
        };
        let field = |i: usize| record.get(i).unwrap_or("");
        let f: usize = field(frame)
            .parse()
            .map_err(|_| bad(format!("frame `{}` is not a whole number", field(frame))))?;
        // NaN is written where an angle is undefined (a zero-length bone): not scored.
        let d: f64 = field(degrees)
            .parse()
            .map_err(|_| bad(format!("degrees `{}` is not a number", field(degrees))))?;
        out.entry((field(joint).to_owned(), field(angle).to_owned()))
            .or_insert_with(|| (field(anatomy).to_owned(), BTreeMap::new()))
            .1
            .insert(f, d);
    }
    Ok(out)
}

/// Scores every angle both files have.
pub fn score_angles(truth: &Path, result: &Path) -> Result<Vec<AngleScore>, EvalError> {
    let truth_angles = read_angles(truth)?;
    let result_angles = read_angles(result)?;
    let mut scores = Vec::new();
    for ((joint, angle), (anatomy, true_values)) in &truth_angles {
        let Some((_, values)) = result_angles.get(&(joint.clone(), angle.clone())) else {
            continue;
        };
        let diffs: Vec<f64> = true_values
            .iter()
            .filter_map(|(f, t)| values.get(f).map(|v| wrap_deg(v - t)))
            .filter(|d| d.is_finite())
            .collect();
        if diffs.is_empty() {
            continue;
        }
        let n = diffs.len() as f64;
        scores.push(AngleScore {
            joint: joint.clone(),
            angle: angle.clone(),
            anatomy: anatomy.clone(),
            rmse_deg: (diffs.iter().map(|d| d * d).sum::<f64>() / n).sqrt(),
            max_deg: diffs.iter().fold(0.0, |m, d| m.max(d.abs())),
            frames: diffs.len(),
        });
    }
    Ok(scores)
}

fn wrap_deg(d: f64) -> f64 {
    (d + 180.0).rem_euclid(360.0) - 180.0
}

/// The figures the accuracy report shows: RMS over the angles of each group, degrees.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct AngleSummary {
    /// Elbow and knee flexion (every `flexion` when no joint is named so).
    pub flexion_rmse_deg: Option<f64>,
    /// Forearm pronation/supination (every `axial_rotation` when no elbow is named).
    pub pronation_rmse_deg: Option<f64>,
}

impl AngleSummary {
    /// Pools the scores' squared errors per group.
    #[must_use]
    pub fn of(scores: &[AngleScore]) -> Self {
        let pooled = |pick: &dyn Fn(&AngleScore) -> bool| {
            let chosen: Vec<&AngleScore> = scores.iter().filter(|s| pick(s)).collect();
            let n: usize = chosen.iter().map(|s| s.frames).sum();
            (n > 0).then(|| {
                (chosen
                    .iter()
                    .map(|s| s.rmse_deg.powi(2) * s.frames as f64)
                    .sum::<f64>()
                    / n as f64)
                    .sqrt()
            })
        };
        let named = |a: &str| scores.iter().any(|s| s.anatomy == a);
        let flexion = if named("elbow_flexion") || named("knee_flexion") {
            pooled(&|s| s.anatomy == "elbow_flexion" || s.anatomy == "knee_flexion")
        } else {
            pooled(&|s| s.angle == "flexion")
        };
        let pronation = if named("forearm_pronation_supination") {
            pooled(&|s| s.anatomy == "forearm_pronation_supination")
        } else {
            pooled(&|s| s.angle == "axial_rotation")
        };
        Self {
            flexion_rmse_deg: flexion,
            pronation_rmse_deg: pronation,
        }
    }
}

/// A text table of the scores.
#[must_use]
pub fn format_angle_table(scores: &[AngleScore]) -> String {
    let joint_w = scores
        .iter()
        .map(|s| s.joint.len())
        .max()
        .unwrap_or(5)
        .max(5);
    let mut out = format!(
        "{:<joint_w$}  {:<18}  {:<30}  {:>9}  {:>9}\n",
        "joint", "angle", "anatomy", "rmse (°)", "max (°)"
    );
    for s in scores {
        let _ = writeln!(
            out,
            "{:<joint_w$}  {:<18}  {:<30}  {:>9.2}  {:>9.2}",
            s.joint, s.angle, s.anatomy, s.rmse_deg, s.max_deg
        );
    }
    out
}

/// Writes `joint,angle,anatomy,rmse_deg,max_deg,frames`.
pub fn write_angle_scores(scores: &[AngleScore], path: &Path) -> Result<(), EvalError> {
    write_atomic(path, |w| {
        let mut out = csv::Writer::from_writer(w);
        out.write_record(["joint", "angle", "anatomy", "rmse_deg", "max_deg", "frames"])?;
        for s in scores {
            out.write_record([
                s.joint.clone(),
                s.angle.clone(),
                s.anatomy.clone(),
                format!("{:.6}", s.rmse_deg),
                format!("{:.6}", s.max_deg),
                s.frames.to_string(),
            ])?;
        }
        out.flush()
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rmse_per_angle_wraps_and_pools() {
        let dir = tempfile::tempdir().unwrap();
        let truth = dir.path().join("t.csv");
        let result = dir.path().join("r.csv");
        let head = "frame,time,joint,angle,anatomy,degrees,velocity_deg_s,filled\n";
        std::fs::write(
            &truth,
            format!("{head}0,0,e,flexion,elbow_flexion,10,0,0\n1,0.1,e,flexion,elbow_flexion,20,0,0\n0,0,e,axial_rotation,forearm_pronation_supination,179,0,0\n"),
        )
        .unwrap();
        std::fs::write(
            &result,
            format!("{head}0,0,e,flexion,elbow_flexion,13,0,0\n1,0.1,e,flexion,elbow_flexion,16,0,0\n0,0,e,axial_rotation,forearm_pronation_supination,-179,0,0\n"),
        )
        .unwrap();
        let scores = score_angles(&truth, &result).unwrap();
        let flexion = scores.iter().find(|s| s.angle == "flexion").unwrap();
        assert!((flexion.rmse_deg - 12.5f64.sqrt()).abs() < 1e-12);
        assert_eq!(flexion.max_deg, 4.0);
        let axial = scores.iter().find(|s| s.angle == "axial_rotation").unwrap();
        assert!((axial.rmse_deg - 2.0).abs() < 1e-9, "{}", axial.rmse_deg);
        let summary = AngleSummary::of(&scores);
        assert!((summary.flexion_rmse_deg.unwrap() - 12.5f64.sqrt()).abs() < 1e-12);
        assert!((summary.pronation_rmse_deg.unwrap() - 2.0).abs() < 1e-9);
        std::fs::write(&result, format!("{head}x,0,e,flexion,,1,0,0\n")).unwrap();
        let e = score_angles(&truth, &result).unwrap_err().to_string();
        assert!(e.contains("r.csv:2") && e.contains("`x`"), "{e}");
    }
}
