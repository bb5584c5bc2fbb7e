//! `voltrack track`: joint trajectories from a mesh sequence and a calibration.

use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, Result, bail};
use voltrack::core::{StageTimings, TrackSystems};
use voltrack::export::{KeyframeSpill, Trajectories};
use voltrack::io::{Calibration, DecodeStats, FrameSource, OpenOptions, open_sequence};
use voltrack::{Method, TrackerBuilder};

use crate::progress::BarReporter;

/// The tracking methods on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MethodArg {
    /// The default: points anchored to the surface, carried across rebuilds by local
    /// registration; joint centres from the calibration offset in segment frames; confidence.
    Anchored,
    /// The published method: closest point to p = c + v + a/2, joint = pair midpoint.
    Paper,
}

impl From<MethodArg> for Method {
    fn from(m: MethodArg) -> Self {
        match m {
            MethodArg::Anchored => Method::Anchored,
            MethodArg::Paper => Method::Paper,
        }
    }
}

/// Arguments of `voltrack track`.
#[derive(clap::Args, Debug, Clone)]
pub struct TrackArgs {
    /// The sequence: a folder of OBJ or PLY frames, a glob (`take/f_*.obj`),
    /// an Alembic archive (`take.abc`) or an animated glTF (`.glb`, `.gltf`).
    pub input: PathBuf,
    /// Further takes, tracked one after another: `--out` is then a parent
    /// folder with one result folder per take, named after the take.
    #[arg(value_name = "MORE_INPUTS")]
    pub more_inputs: Vec<PathBuf>,
    /// The calibration file (RON): the vertex pair around each joint
    /// (default: `calibration.ron` in the take's folder).
    #[arg(long, short)]
    pub calibration: Option<PathBuf>,
    /// Where to write joints.csv, points.csv and trajectories.json
    /// (with several inputs: the folder that holds one result folder per take).
    #[arg(long, short)]
    pub out: PathBuf,
    /// Frames per second of a file sequence (frame i is at i / fps seconds);
    /// Alembic archives carry their own sample times.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// The mesh to track in an archive that holds several (`/performer/body`).
    #[arg(long)]
    pub object: Option<String>,
    /// Frames to sample from an animated glTF character (default: one loop).
    #[arg(long)]
    pub frames: Option<usize>,
    /// The tracking method.
    #[arg(long, value_enum, default_value_t = MethodArg::Anchored)]
    pub method: MethodArg,
    /// Threads that decode OBJ and PLY frames (default: one per core); results do not depend on it.
    #[arg(long, value_parser = clap::value_parser!(u32).range(1..))]
    pub threads: Option<u32>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
    /// Output formats, units, filtering and gap filling.
    #[command(flatten)]
    pub export: super::export::ExportArgs,
    /// The progress bar's label (a batch names the take).
    #[arg(skip)]
    pub progress_label: Option<String>,
}

impl TrackArgs {
    /// `--calibration`, or else `calibration.ron` in the take's folder (the
    /// input folder itself, or the folder that holds the input file or glob).
    pub fn calibration_path(&self) -> Result<PathBuf> {
        if let Some(path) = &self.calibration {
            return Ok(path.clone());
        }
        let path = super::batch::take_folder(&self.input).join("calibration.ron");
        if !path.is_file() {
            bail!(
                "{}: no --calibration given and there is no {}",
                self.input.display(),
                path.display()
            );
        }
        Ok(path)
    }
}

/// Fails early, before any tracking, if `dir` cannot be written.
pub fn ensure_writable(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("cannot create the output folder {}", dir.display()))?;
    tempfile::tempfile_in(dir)
        .with_context(|| format!("the output folder {} is not writable", dir.display()))?;
    Ok(())
}

/// Opens the sequence at `input` in whichever format it is, decoding on
/// `threads` threads (`None`: one per core).
pub fn open_input(
    input: &Path,
    fps: f64,
    object: Option<&str>,
    frames: Option<usize>,
    threads: Option<u32>,
) -> Result<Box<dyn FrameSource>> {
    let options = OpenOptions {
        fps,
        object: object.map(str::to_owned),
        frames,
        threads: threads.map(|n| n as usize),
    };
    let source = open_sequence(input, &options);
    if let Err(error @ voltrack::io::IoError::ChooseObject { .. }) = &source {
        bail!("{error} (with --object PATH)");
    }
    Ok(source?)
}

/// Prints one line per joint: frames and the largest snap distance of its
/// points, and warns about joints whose predictions left the surface.
pub fn print_summary(run: &Trajectories, seconds: f64) {
    let frames = run.frame_count();
    println!(
        "tracked {} joints over {frames} frames in {seconds:.2} s ({:.1} frames/s)",
        run.joints.len(),
        frames as f64 / seconds.max(1e-9)
    );
    // The spread of the tracked points stands in for the body's size, so the
    // doubt threshold follows the sequence's units.
    let (lo, hi) = run
        .joints
        .iter()
        .flat_map(|j| j.pairs.iter().flatten())
        .flat_map(|k| k.positions)
        .fold(
            (glam::Vec3::INFINITY, glam::Vec3::NEG_INFINITY),
            |(lo, hi), p| (lo.min(p), hi.max(p)),
        );
    let doubt = DOUBT_SHARE_OF_SPREAD * (hi - lo).length();
    for joint in &run.joints {
        let snaps = || joint.pairs.iter().flatten().flat_map(|k| k.snap_distances);
        let worst = snaps().fold(0.0f32, f32::max);
        println!("  {:<16} largest snap distance {worst:.6}", joint.name);
        let doubtful = joint
            .pairs
            .iter()
            .flatten()
            .filter(|k| k.snap_distances.iter().any(|&d| d > doubt))
            .count();
        if doubtful > 0 {
            tracing::warn!(
                "joint `{}`: on {doubtful} of {frames} frames a prediction was more than {doubt:.4} from the surface (see snap_distance in points.csv); the trajectory is unreliable there",
                joint.name
            );
        }
        let flagged: Vec<usize> = joint
            .keyframes
            .iter()
            .filter(|k| k.flagged)
            .map(|k| k.frame)
            .collect();
        if !flagged.is_empty() {
            tracing::warn!(
                "joint `{}`: {} of {frames} frames flagged as unsure (flag = 1 in joints.csv): {}",
                joint.name,
                flagged.len(),
                frame_ranges(&flagged)
            );
        }
    }
}

/// `3-7, 12, 40-41`: sorted frame numbers as ranges, at most a few dozen shown.
fn frame_ranges(frames: &[usize]) -> String {
    let mut ranges: Vec<(usize, usize)> = Vec::new();
    for &f in frames {
        match ranges.last_mut() {
            Some((_, end)) if *end + 1 == f => *end = f,
            _ => ranges.push((f, f)),
        }
    }
    let shown: Vec<String> = ranges
        .iter()
        .take(24)
        .map(|&(a, b)| {
            if a == b {
                a.to_string()
            } else {
                format!("{a}-{b}")
            }
        })
        .collect();
    let more = if ranges.len() > 24 { ", ..." } else { "" };
    format!("{}{more}", shown.join(", "))
}

/// A snap farther than this share of the tracked points' spread marks a frame as doubtful.
const DOUBT_SHARE_OF_SPREAD: f32 = 0.02;

/// Prints where the time went: decoding (on its own thread) and each stage.
pub fn print_timings(world: &bevy_ecs::world::World) {
    let Some(stages) = world.get_resource::<StageTimings>() else {
        return;
    };
    let decode = world
        .get_resource::<DecodeStats>()
        .map(|d| d.0.get().as_secs_f64())
        .unwrap_or(0.0);
    let parts: Vec<String> = TrackSystems::ALL
        .iter()
        .map(|&s| format!("{s:?} {:.3} s", stages.stage(s).as_secs_f64()))
        .collect();
    println!(
        "time: decoding {decode:.3} s on the background thread; stages: {}",
        parts.join(", ")
    );
}

/// One line per tracked body segment: its markers, and how sure its pose
/// was over the take (the joint centres it carries say so frame by frame).
pub fn segment_lines(world: &bevy_ecs::world::World) -> Vec<String> {
    use voltrack::core::JointLocator;
    use voltrack::track::segments::SegmentClusters;
    let Some(state) = world.get_resource::<SegmentClusters>() else {
        return Vec::new();
    };
    let name = |e| {
        world
            .get::<JointLocator>(e)
            .map_or("?".to_owned(), |j| j.name.clone())
    };
    let mut lines = Vec::new();
    for cluster in &state.clusters {
        let located = cluster
            .markers
            .iter()
            .filter(|m| m.location.is_some())
            .count();
        let record = &cluster.record;
        let unsure = if record.unsure_frames > 0 {
            format!(", below the threshold on {} frames", record.unsure_frames)
        } else {
            String::new()
        };
        lines.push(format!(
            "  {} → {}: {} markers ({} on the last frame), pose confidence mean {:.2}, lowest {:.2}{unsure}",
            name(cluster.joint),
            name(cluster.child),
            cluster.markers.len(),
            located,
            record.mean(),
            record.lowest
        ));
    }
    if !lines.is_empty() {
        lines.insert(0, "segment poses (marker clusters):".to_owned());
    }
    lines.extend(repair_lines(world, &name));
    lines
}

/// One line per joint whose points a rebuild threw far off (or a torn
/// anchor triangle carried off between rebuilds) and its segments put back
/// (flagged in `points.csv` on those frames).
fn repair_lines(
    world: &bevy_ecs::world::World,
    name: &dyn Fn(bevy_ecs::entity::Entity) -> String,
) -> Vec<String> {
    use voltrack::track::segments::repair::RepairedPoints;
    let Some(RepairedPoints(repairs)) = world.get_resource::<RepairedPoints>() else {
        return Vec::new();
    };
    // In the order they were first put back.
    let mut joints = Vec::new();
    for r in repairs {
        if !joints.contains(&r.joint) {
            joints.push(r.joint);
        }
    }
    let mut lines = Vec::new();
    for joint in joints {
        let mine: Vec<_> = repairs.iter().filter(|r| r.joint == joint).collect();
        let mut frames: Vec<usize> = mine.iter().map(|r| r.frame).collect();
        frames.dedup();
        let farthest = mine.iter().map(|r| r.moved).fold(0.0f32, f32::max);
        lines.push(format!(
            "  {}: {} put back by their segments (moved up to {farthest:.4}) on frames {}",
            name(joint),
            match mine.len() {
                1 => "1 point".to_owned(),
                n => format!("{n} points"),
            },
            frame_ranges(&frames)
        ));
    }
    if !lines.is_empty() {
        lines.insert(
            0,
            "points a rebuild or a torn triangle carried off their segments, put back and flagged:"
                .to_owned(),
        );
    }
    lines
}

/// Runs `voltrack track`.
pub fn run(args: &TrackArgs) -> Result<()> {
    let calibration_path = args.calibration_path()?;
    let calibration = Calibration::load(&calibration_path)?;
    if args.method == MethodArg::Anchored && !calibration.has_parents() {
        tracing::warn!(
            "{}: no joint names a `parent`, so the joints have no bones: no segment poses are tracked, joint centres turn with their pair's axis only and bone lengths are not checked",
            calibration_path.display()
        );
    }
    let source = open_input(
        &args.input,
        args.fps,
        args.object.as_deref(),
        args.frames,
        args.threads,
    )?;
    if source.frame_count_hint().is_some_and(|n| n < 2) {
        bail!(
            "{}: the sequence has fewer than two frames; tracking needs at least two",
            args.input.display()
        );
    }
    ensure_writable(&args.out)?;
    tracing::info!("tracking {}", source.describe());
    let started = Instant::now();
    let mut tracker = TrackerBuilder::new(source, calibration.clone())
        .method(args.method.into())
        .build()?;
    // The keyframes go to a file in the output folder as they are recorded
    // (unnamed: it disappears when closed), so long takes track in the same memory.
    let spill = tempfile::tempfile_in(&args.out)
        .with_context(|| format!("the output folder {} is not writable", args.out.display()))?;
    let spill = KeyframeSpill::new(spill, format!("in {}", args.out.display()));
    let reporter = BarReporter::new(
        args.quiet,
        args.progress_label.as_deref().unwrap_or("tracking"),
    );
    let mut run = tracker.run_spilled_with(&reporter, spill)?;
    let seconds = started.elapsed().as_secs_f64();
    // The summary describes the run as tracked, before gap filling and filtering.
    let mut summary = super::spilled::summary(&run, seconds)?;
    summary.extend(super::spilled::functional_centres(&run, &calibration)?);
    let written =
        super::export::write_outputs_spilled(&mut run, &calibration, &args.export, &args.out)?;
    summary.extend(segment_lines(tracker.pipeline_mut().world()));
    for line in summary {
        println!("{line}");
    }
    print_timings(tracker.pipeline_mut().world());
    for path in written {
        println!("wrote {}", path.display());
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    #[test]
    fn frames_are_shown_as_ranges() {
        assert_eq!(super::frame_ranges(&[3, 4, 5, 9, 11, 12]), "3-5, 9, 11-12");
    }
}
