//! `voltrack demo`: track the built-in arm sequence and show the drift.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context as _, Result};
use voltrack::io::demo::{DemoLimb, JOINTS};
use voltrack::io::{FrameSource as _, write_obj};
use voltrack::{Method, TrackerBuilder};

use crate::commands::track::{MethodArg, ensure_writable, print_summary};
use crate::progress::BarReporter;

/// Arguments of `voltrack demo`.
#[derive(clap::Args, Debug)]
pub struct DemoArgs {
    /// Frames to generate.
    #[arg(long, default_value_t = 90)]
    pub frames: usize,
    /// Triangles per frame, roughly.
    #[arg(long, default_value_t = 8_000)]
    pub triangles: usize,
    /// Frames between mesh rebuilds (new vertices and connectivity); 0 never.
    #[arg(long, default_value_t = 5)]
    pub remesh_every: usize,
    /// Frame rate.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Seed of the rebuilds' variations.
    #[arg(long, default_value_t = 7)]
    pub seed: u64,
    /// The tracking method.
    #[arg(long, value_enum, default_value_t = MethodArg::Anchored)]
    pub method: MethodArg,
    /// Also write the tracking outputs here.
    #[arg(long)]
    pub out: Option<PathBuf>,
    /// Write the sequence as OBJ files (`frame_00000.obj`, ...), its
    /// `calibration.ron` and `truth_joints.csv` into this folder, and stop.
    #[arg(long)]
    pub write_sequence: Option<PathBuf>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Runs `voltrack demo`.
pub fn run(args: &DemoArgs) -> Result<()> {
    let demo = DemoLimb {
        frames: args.frames.max(2),
        fps: args.fps,
        triangles: args.triangles,
        remesh_every: args.remesh_every,
        seed: args.seed,
    };
    if let Some(dir) = &args.write_sequence {
        return write_sequence(&demo, dir, args.quiet);
    }
    if let Some(out) = &args.out {
        ensure_writable(out)?;
    }
    let mut source = demo.source();
    println!("{}", source.describe());
    let first = source.next_frame().context("the demo has no frames")??;
    println!(
        "frame 0: {} vertices, {} triangles",
        first.positions.len(),
        first.triangles.len()
    );
    let started = Instant::now();
    let mut tracker = TrackerBuilder::new(demo.source(), demo.calibration())
        .method(Method::from(args.method))
        .build()?;
    let run = tracker.run_with(&BarReporter::new(args.quiet, "demo"))?;
    let seconds = started.elapsed().as_secs_f64();
    print_summary(&run, seconds);
    crate::commands::track::print_timings(tracker.pipeline_mut().world());
    println!("joint-centre error against the true centre (mm):");
    println!(
        "  {:<16} {:>8} {:>8} {:>8}",
        "joint", "frame 0", "mean", "last"
    );
    for joint in &run.joints {
        let errors: Vec<f32> = joint
            .keyframes
            .iter()
            .filter_map(|k| {
                demo.joint_position(&joint.name, k.frame)
                    .map(|truth| 1000.0 * truth.distance(k.position))
            })
            .collect();
        let mean = errors.iter().sum::<f32>() / errors.len().max(1) as f32;
        println!(
            "  {:<16} {:>8.1} {:>8.1} {:>8.1}",
            joint.name,
            errors.first().copied().unwrap_or(f32::NAN),
            mean,
            errors.last().copied().unwrap_or(f32::NAN)
        );
    }
    if let Some(out) = &args.out {
        for path in voltrack::export::write_all(&run, out)? {
            println!("wrote {}", path.display());
        }
    }
    Ok(())
}

fn write_sequence(demo: &DemoLimb, dir: &std::path::Path, quiet: bool) -> Result<()> {
    ensure_writable(dir)?;
    let bar = BarReporter::new(quiet, "writing");
    let mut truth = String::from("frame,time,joint,x,y,z\n");
    let mut source = demo.source();
    use voltrack::core::Reporter as _;
    while let Some(frame) = source.next_frame() {
        let frame = frame?;
        let path = dir.join(format!("frame_{:05}.obj", frame.frame_index));
        write_obj(&path, &frame.positions, &frame.triangles)?;
        for joint in JOINTS {
            if let Some(p) = demo.joint_position(joint, frame.frame_index) {
                truth.push_str(&format!(
                    "{},{},{joint},{},{},{}\n",
                    frame.frame_index, frame.time_s, p.x, p.y, p.z
                ));
            }
        }
        bar.on_frame(frame.frame_index, Some(demo.frames));
    }
    bar.on_finish(demo.frames);
    demo.calibration().save(&dir.join("calibration.ron"))?;
    voltrack::io::write_atomically(&dir.join("truth_joints.csv"), truth.as_bytes())?;
    println!(
        "wrote {} frames, calibration.ron and truth_joints.csv to {}",
        demo.frames,
        dir.display()
    );
    Ok(())
}
