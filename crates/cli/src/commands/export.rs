//! The outputs of `voltrack track`: gap filling and filtering, the chosen
//! formats, `angles.csv` and a plot of each joint's angles.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result};
use voltrack::export::{
    AngleInput, AngleSeries, ExportOptions, Format, LengthUnit, PostProcess, Skeleton, SpilledRun,
    Trajectories, UpAxis, angles_csv, joint_angles, write_all, write_all_spilled, write_formats,
    write_json, write_json_spilled,
};
use voltrack::io::Calibration;
use voltrack_eval::plot::{Series, Spans, joint_file_name, write_line_chart_with_spans};

/// `--export` formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum FormatArg {
    /// joints.csv and points.csv.
    Csv,
    /// OpenSim marker file (trajectories.trc).
    Trc,
    /// C3D point data (trajectories.c3d).
    C3d,
    /// Biovision hierarchy from the calibration's parents (trajectories.bvh).
    Bvh,
    /// Binary glTF with a node per marker (trajectories.glb).
    Glb,
    /// Alembic locators (trajectories.abc).
    Abc,
}

impl From<FormatArg> for Format {
    fn from(f: FormatArg) -> Self {
        match f {
            FormatArg::Csv => Format::Csv,
            FormatArg::Trc => Format::Trc,
            FormatArg::C3d => Format::C3d,
            FormatArg::Bvh => Format::Bvh,
            FormatArg::Glb => Format::Glb,
            FormatArg::Abc => Format::Abc,
        }
    }
}

/// Unit of TRC and C3D coordinates.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum UnitArg {
    /// Millimetres.
    Mm,
    /// Metres.
    M,
}

/// Vertical axis of TRC, C3D and BVH.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum UpArg {
    /// Y up, as the meshes.
    Y,
    /// Z up.
    Z,
}

/// Output options of `voltrack track`.
#[derive(clap::Args, Debug, Clone)]
pub struct ExportArgs {
    /// Formats to write, comma-separated (trajectories.json is always written).
    #[arg(long, value_enum, value_delimiter = ',', default_values_t = [FormatArg::Csv])]
    pub export: Vec<FormatArg>,
    /// Unit of TRC and C3D coordinates (the meshes are taken to be in metres).
    #[arg(long, value_enum, default_value_t = UnitArg::Mm)]
    pub units: UnitArg,
    /// Vertical axis of TRC, C3D and BVH (glTF and Alembic stay Y-up).
    #[arg(long, value_enum, default_value_t = UpArg::Y)]
    pub up: UpArg,
    /// Low-pass every trajectory with a zero-lag 4th-order Butterworth at this cutoff (Hz).
    #[arg(long)]
    pub cutoff_hz: Option<f64>,
    /// Replace frames flagged unreliable by a cubic spline through the trusted ones.
    #[arg(long)]
    pub fill_gaps: bool,
}

impl Default for ExportArgs {
    fn default() -> Self {
        Self {
            export: vec![FormatArg::Csv],
            units: UnitArg::Mm,
            up: UpArg::Y,
            cutoff_hz: None,
            fill_gaps: false,
        }
    }
}

/// Each joint's parent among the run's joints, matched by name with the calibration.
#[must_use]
pub fn skeleton_of(run: &Trajectories, calibration: &Calibration) -> Skeleton {
    let names: Vec<&str> = run.joints.iter().map(|j| j.name.as_str()).collect();
    skeleton_of_names(&names, calibration)
}

/// Each of `names`' parent among `names`, from the calibration.
#[must_use]
pub fn skeleton_of_names(names: &[&str], calibration: &Calibration) -> Skeleton {
    let index_of = |name: &str| names.iter().position(|&j| j == name);
    Skeleton::new(
        names
            .iter()
            .map(|&joint| {
                calibration
                    .joints
                    .iter()
                    .find(|c| c.name == joint)
                    .and_then(|c| c.parent.as_deref())
                    .and_then(index_of)
            })
            .collect(),
    )
}

/// [`write_outputs`] from a spilled run, post-processed in place one joint
/// at a time. The CSV and JSON files are streamed from the file; the other
/// formats and the angles need every joint's whole series, so the run is
/// read into memory for them only when they are asked for or defined.
pub fn write_outputs_spilled(
    run: &mut SpilledRun,
    calibration: &Calibration,
    args: &ExportArgs,
    out: &Path,
) -> Result<Vec<PathBuf>> {
    let post = PostProcess {
        cutoff_hz: args.cutoff_hz,
        fill_gaps: args.fill_gaps,
    };
    let filled = post
        .apply_spilled(run)
        .context("cannot filter the trajectories (--cutoff-hz)")?;
    if args.fill_gaps {
        println!("gap filling replaced {filled} flagged joint-centre samples");
    }
    let names: Vec<&str> = run.joint_names().collect();
    let options = ExportOptions {
        units: match args.units {
            UnitArg::Mm => LengthUnit::Millimetre,
            UnitArg::M => LengthUnit::Metre,
        },
        up: match args.up {
            UpArg::Y => UpAxis::Y,
            UpArg::Z => UpAxis::Z,
        },
        skeleton: skeleton_of_names(&names, calibration),
    };
    let formats: Vec<Format> = args.export.iter().map(|&f| f.into()).collect();
    let mut written = if formats.contains(&Format::Csv) {
        write_all_spilled(run, out)?
    } else {
        vec![write_json_spilled(run, out)?]
    };
    let has_angles = (0..names.len()).any(|j| options.skeleton.first_child(j).is_some());
    if has_angles || formats.iter().any(|&f| f != Format::Csv) {
        let whole = run.load()?;
        written.extend(write_formats(&whole, &options, &formats, out)?);
        written.extend(write_angles(&whole, &options.skeleton, out)?);
    }
    Ok(written)
}

/// Post-processes a copy of `run` and writes every output into `out`; returns the files.
pub fn write_outputs(
    run: &Trajectories,
    calibration: &Calibration,
    args: &ExportArgs,
    out: &Path,
) -> Result<Vec<PathBuf>> {
    let mut run = run.clone();
    let post = PostProcess {
        cutoff_hz: args.cutoff_hz,
        fill_gaps: args.fill_gaps,
    };
    let filled = post
        .apply(&mut run)
        .context("cannot filter the trajectories (--cutoff-hz)")?;
    if args.fill_gaps {
        println!("gap filling replaced {filled} flagged joint-centre samples");
    }
    let options = ExportOptions {
        units: match args.units {
            UnitArg::Mm => LengthUnit::Millimetre,
            UnitArg::M => LengthUnit::Metre,
        },
        up: match args.up {
            UpArg::Y => UpAxis::Y,
            UpArg::Z => UpAxis::Z,
        },
        skeleton: skeleton_of(&run, calibration),
    };
    let formats: Vec<Format> = args.export.iter().map(|&f| f.into()).collect();
    let mut written = if formats.contains(&Format::Csv) {
        write_all(&run, out)?
    } else {
        vec![write_json(&run, out)?]
    };
    written.extend(write_formats(&run, &options, &formats, out)?);
    written.extend(write_angles(&run, &options.skeleton, out)?);
    Ok(written)
}

/// `angles.csv` and `angles/joint_<i>_<name>.png`, when the skeleton defines any angle.
pub fn write_angles(run: &Trajectories, skeleton: &Skeleton, out: &Path) -> Result<Vec<PathBuf>> {
    let input = AngleInput::from_trajectories(run, skeleton);
    let series = joint_angles(&input);
    if series.is_empty() {
        return Ok(Vec::new());
    }
    let frames: Vec<usize> = run
        .joints
        .first()
        .map(|j| {
            j.keyframes[..input.times_s.len()]
                .iter()
                .map(|k| k.frame)
                .collect()
        })
        .unwrap_or_default();
    let path = out.join("angles.csv");
    voltrack::io::write_atomically(
        &path,
        angles_csv(&series, &frames, &input.times_s).as_bytes(),
    )?;
    let mut written = vec![path];
    written.extend(plot_angles(&series, &input.times_s, &out.join("angles"))?);
    Ok(written)
}

const COLOURS: [(u8, u8, u8); 4] = [
    (31, 119, 180),
    (214, 39, 40),
    (44, 160, 44),
    (148, 103, 189),
];

/// One chart per joint with each of its angles over time.
pub fn plot_angles(series: &[AngleSeries], times_s: &[f64], dir: &Path) -> Result<Vec<PathBuf>> {
    std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
    let mut joints: Vec<&str> = Vec::new();
    for s in series {
        if !joints.contains(&s.joint.as_str()) {
            joints.push(&s.joint);
        }
    }
    let mut written = Vec::new();
    for (index, joint) in joints.iter().enumerate() {
        let lines: Vec<Series> = series
            .iter()
            .filter(|s| s.joint == *joint)
            .enumerate()
            .map(|(k, s)| {
                let (r, g, b) = COLOURS[k % COLOURS.len()];
                Series {
                    label: s
                        .anatomy
                        .clone()
                        .unwrap_or_else(|| s.kind.label().to_owned()),
                    colour: plotters_colour(r, g, b),
                    points: times_s
                        .iter()
                        .zip(&s.degrees)
                        .filter(|(_, d)| d.is_finite())
                        .map(|(&t, &d)| (t, d))
                        .collect(),
                }
            })
            .collect();
        let path = dir.join(joint_file_name(index, joint));
        let flagged: Vec<bool> = (0..times_s.len())
            .map(|i| {
                series
                    .iter()
                    .filter(|s| s.joint == *joint)
                    .any(|s| s.flagged.get(i) == Some(&true))
            })
            .collect();
        write_line_chart_with_spans(
            &path,
            &format!("{joint}: joint angles"),
            ("time (s)", "angle (°)"),
            &lines,
            &Spans {
                label: "flagged: a joint it uses is unsure".to_owned(),
                ranges: flagged_spans(&flagged, times_s),
            },
        )?;
        written.push(path);
    }
    Ok(written)
}

/// The time spans of runs of flagged frames, each frame reaching halfway to
/// its neighbours (so a lone frame is a visible band), within the take.
fn flagged_spans(flagged: &[bool], times_s: &[f64]) -> Vec<(f64, f64)> {
    let n = flagged.len().min(times_s.len());
    let half = |i: usize, j: usize| 0.5 * (times_s[i] + times_s[j]);
    let mut spans = Vec::new();
    let mut i = 0;
    while i < n {
        if !flagged[i] {
            i += 1;
            continue;
        }
        let start = i;
        while i < n && flagged[i] {
            i += 1;
        }
        let (first, last) = (start, i - 1);
        let before = if first > 0 {
            half(first - 1, first)
        } else {
            times_s[first]
        };
        let after = if last + 1 < n {
            half(last, last + 1)
        } else {
            times_s[last]
        };
        spans.push((before, after));
    }
    spans
}

fn plotters_colour(r: u8, g: u8, b: u8) -> voltrack_eval::plot::Colour {
    voltrack_eval::plot::Colour(r, g, b)
}

/// Writes `truth/angles.csv` of a `voltrack synth` folder: the same angles,
/// from the true joint centres (`truth/joints.csv`) and the true paths of the
/// calibrated points (`truth/points.csv`), with the calibration's bones.
pub fn write_truth_angles(synth_dir: &Path) -> Result<Option<PathBuf>> {
    let calibration = Calibration::load(&synth_dir.join("calibration.ron"))?;
    let run = read_truth(synth_dir, &calibration)?;
    let skeleton = skeleton_of(&run, &calibration);
    let input = AngleInput::from_trajectories(&run, &skeleton);
    let series = joint_angles(&input);
    if series.is_empty() {
        return Ok(None);
    }
    let frames: Vec<usize> = run.joints[0].keyframes.iter().map(|k| k.frame).collect();
    let path = synth_dir.join("truth/angles.csv");
    voltrack::io::write_atomically(
        &path,
        angles_csv(&series, &frames, &input.times_s).as_bytes(),
    )?;
    Ok(Some(path))
}

/// The calibrated joints' true trajectories, as if tracked perfectly.
fn read_truth(dir: &Path, calibration: &Calibration) -> Result<Trajectories> {
    use voltrack::core::{JointKeyframe, PairKeyframe};
    use voltrack::export::JointTrajectory;
    let rows = |name: &str| -> Result<Vec<Vec<String>>> {
        let path = dir.join("truth").join(name);
        let text = std::fs::read_to_string(&path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        Ok(text
            .lines()
            .skip(1)
            .filter(|l| !l.is_empty())
            .map(|l| l.split(',').map(str::to_owned).collect())
            .collect())
    };
    let number = |s: &str, file: &str| -> Result<f64> {
        s.parse::<f64>()
            .with_context(|| format!("truth/{file}: `{s}` is not a number"))
    };
    let mut joints: Vec<JointTrajectory> = calibration
        .joints
        .iter()
        .map(|c| JointTrajectory {
            name: c.name.clone(),
            pairs: vec![Vec::new()],
            ..JointTrajectory::default()
        })
        .collect();
    for r in rows("joints.csv")? {
        anyhow::ensure!(
            r.len() >= 6,
            "truth/joints.csv: a row has {} fields, not 6",
            r.len()
        );
        if let Some(j) = joints.iter_mut().find(|j| j.name == r[2]) {
            let p = [
                number(&r[3], "joints.csv")?,
                number(&r[4], "joints.csv")?,
                number(&r[5], "joints.csv")?,
            ];
            j.keyframes.push(JointKeyframe {
                frame: number(&r[0], "joints.csv")? as usize,
                time_s: number(&r[1], "joints.csv")?,
                position: glam::DVec3::from_array(p).as_vec3(),
                confidence: 1.0,
                flagged: false,
                rotation: None,
            });
        }
    }
    for r in rows("points.csv")? {
        anyhow::ensure!(
            r.len() >= 7,
            "truth/points.csv: a row has {} fields, not 7",
            r.len()
        );
        let Some(j) = joints.iter_mut().find(|j| j.name == r[2]) else {
            continue;
        };
        let side = usize::from(r[3] == "b");
        let p = glam::DVec3::new(
            number(&r[4], "points.csv")?,
            number(&r[5], "points.csv")?,
            number(&r[6], "points.csv")?,
        )
        .as_vec3();
        let frame = number(&r[0], "points.csv")? as usize;
        let pair = &mut j.pairs[0];
        if pair.last().is_none_or(|k| k.frame != frame) {
            pair.push(PairKeyframe {
                frame,
                time_s: number(&r[1], "points.csv")?,
                positions: [p; 2],
                snap_distances: [0.0; 2],
                confidences: [1.0; 2],
                flagged: [false; 2],
            });
        }
        if let Some(k) = pair.last_mut() {
            k.positions[side] = p;
        }
    }
    anyhow::ensure!(
        joints.iter().all(|j| !j.keyframes.is_empty()),
        "{}: a calibrated joint has no row in truth/joints.csv",
        dir.display()
    );
    // Older synth folders have no segment rotations: their angles use the pairs.
    if dir.join("truth/rotations.csv").is_file() {
        for r in rows("rotations.csv")? {
            anyhow::ensure!(
                r.len() >= 7,
                "truth/rotations.csv: a row has {} fields, not 7",
                r.len()
            );
            let Some(j) = joints.iter_mut().find(|j| j.name == r[2]) else {
                continue;
            };
            let frame = number(&r[0], "rotations.csv")? as usize;
            let q = glam::DQuat::from_xyzw(
                number(&r[4], "rotations.csv")?,
                number(&r[5], "rotations.csv")?,
                number(&r[6], "rotations.csv")?,
                number(&r[3], "rotations.csv")?,
            );
            anyhow::ensure!(
                q.is_finite() && (q.length() - 1.0).abs() < 1e-3,
                "truth/rotations.csv: frame {frame}, joint `{}`: not a unit quaternion",
                r[2]
            );
            if let Some(k) = j.keyframes.iter_mut().find(|k| k.frame == frame) {
                k.rotation = Some(q.as_quat().normalize());
            }
        }
    }
    Ok(Trajectories { joints })
}

#[cfg(test)]
mod tests {
    use super::flagged_spans;

    #[test]
    fn flagged_runs_become_time_spans_halfway_to_their_neighbours() {
        let times = [0.0, 0.1, 0.2, 0.3, 0.4, 0.5];
        let flagged = [true, false, false, true, true, false];
        let spans = flagged_spans(&flagged, &times);
        assert_eq!(spans.len(), 2);
        let close = |a: f64, b: f64| (a - b).abs() < 1e-9;
        // The first frame: from the take's start to halfway to the next.
        assert!(
            close(spans[0].0, 0.0) && close(spans[0].1, 0.05),
            "{spans:?}"
        );
        assert!(
            close(spans[1].0, 0.25) && close(spans[1].1, 0.45),
            "{spans:?}"
        );
        assert!(flagged_spans(&[false; 6], &times).is_empty());
    }
}
