//! The outputs of `voltrack track`: gap filling and filtering, the chosen
//! formats, `angles.csv` and a plot of each joint's angles.

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result};
use voltrack::export::{
    AngleInput, AngleSeries, ExportOptions, Format, LengthUnit, PostProcess, Skeleton,
    Trajectories, UpAxis, angles_csv, joint_angles, write_all, write_formats, write_json,
};
use voltrack::io::Calibration;
use voltrack_eval::plot::{Series, joint_file_name, write_line_chart};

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
    let index_of = |name: &str| run.joints.iter().position(|j| j.name == name);
    Skeleton::new(
        run.joints
            .iter()
            .map(|joint| {
                calibration
                    .joints
                    .iter()
                    .find(|c| c.name == joint.name)
                    .and_then(|c| c.parent.as_deref())
                    .and_then(index_of)
            })
            .collect(),
    )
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
        write_line_chart(
            &path,
            &format!("{joint}: joint angles"),
            ("time (s)", "angle (°)"),
            &lines,
        )?;
        written.push(path);
    }
    Ok(written)
}

fn plotters_colour(r: u8, g: u8, b: u8) -> voltrack_eval::plot::Colour {
    voltrack_eval::plot::Colour(r, g, b)
}
