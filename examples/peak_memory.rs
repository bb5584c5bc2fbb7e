//! Peak memory of `voltrack`'s pipeline on a short and a long take.
//!
//! Each take is tracked in a child process of its own (this example run with
//! `--child FRAMES MODE`), which generates a capture-like limb (`DemoLimb`,
//! 600 triangles, rebuilt every 5 frames) one frame at a time, tracks its
//! three joints with the default method and prints its peak resident set
//! (`VmHWM` from `/proc/self/status`). Frames are decoded a bounded number
//! ahead and dropped once tracked, so what is left to grow is the record of
//! the trajectories:
//!
//! - `spill` (`voltrack track`'s default outputs): the Keyframe stage writes
//!   every frame to a temporary file ([`KeyframeSpill`]), and `joints.csv`,
//!   `points.csv` and `trajectories.json` are streamed from it;
//! - `spill-post`: the same with gap filling and a Butterworth filter run on
//!   the file first, one marker at a time (each needs its whole series);
//! - `memory`: the keyframes kept in memory and gathered with
//!   `Tracker::run`, for comparison.
//!
//! The parent prints both figures of each mode and their ratio.
//!
//! ```text
//! cargo run --release --example peak_memory [SHORT_FRAMES LONG_FRAMES]   # default 100 10000
//! ```

use std::process::Command;

use voltrack::export::{KeyframeSpill, PostProcess, write_all_spilled};
use voltrack::io::demo::DemoLimb;
use voltrack::prelude::*;

/// The peak resident set of this process, in KiB (Linux only).
fn peak_kib() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn child(frames: usize, mode: &str) -> Result<(), Box<dyn std::error::Error>> {
    let limb = DemoLimb {
        frames,
        triangles: 600,
        remesh_every: 5,
        ..DemoLimb::default()
    };
    let mut tracker = TrackerBuilder::new(limb.source(), limb.calibration()).build()?;
    match mode {
        "memory" => {
            let run = tracker.run()?;
            assert_eq!(run.frame_count(), frames);
        }
        "spill" | "spill-post" => {
            let out = tempfile::tempdir()?;
            let spill = KeyframeSpill::new(tempfile::tempfile_in(out.path())?, "the output folder");
            let mut run = tracker.run_spilled_with(&(), spill)?;
            assert_eq!(run.frame_count(), frames);
            if mode == "spill-post" {
                let post = PostProcess {
                    cutoff_hz: Some(6.0),
                    fill_gaps: true,
                };
                post.apply_spilled(&mut run)?;
            }
            let written = write_all_spilled(&run, out.path())?;
            // Counted a line at a time: reading the file whole would be growth of our own.
            let rows =
                std::io::BufRead::lines(std::io::BufReader::new(std::fs::File::open(&written[0])?))
                    .count();
            assert_eq!(
                rows,
                1 + 3 * frames,
                "joints.csv: a row per joint per frame"
            );
        }
        other => return Err(format!("unknown mode `{other}`").into()),
    }
    println!("{}", peak_kib().ok_or("no VmHWM in /proc/self/status")?);
    Ok(())
}

fn measure(frames: usize, mode: &str) -> Result<u64, Box<dyn std::error::Error>> {
    let out = Command::new(std::env::current_exe()?)
        .args(["--child", &frames.to_string(), mode])
        .output()?;
    if !out.status.success() {
        return Err(format!(
            "the {frames}-frame {mode} run failed: {}",
            String::from_utf8_lossy(&out.stderr)
        )
        .into());
    }
    Ok(String::from_utf8(out.stdout)?.trim().parse()?)
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let [flag, frames, mode] = args.as_slice()
        && flag == "--child"
    {
        return child(frames.parse()?, mode);
    }
    let short = args.first().map_or(Ok(100), |a| a.parse())?;
    let long = args.get(1).map_or(Ok(10_000), |a| a.parse())?;
    for (mode, label) in [
        (
            "spill",
            "keyframes spilled to a file, joints.csv, points.csv and trajectories.json streamed from it",
        ),
        (
            "spill-post",
            "the same, with gap filling and a Butterworth filter first (one series in memory at a time)",
        ),
        ("memory", "keyframes in memory (Tracker::run)"),
    ] {
        let a = measure(short, mode)?;
        let b = measure(long, mode)?;
        println!("{label}:");
        println!(
            "  peak memory, {short} frames: {:.1} MiB",
            a as f64 / 1024.0
        );
        println!("  peak memory, {long} frames: {:.1} MiB", b as f64 / 1024.0);
        println!(
            "  ratio: {:.3} ({:+.1} %)",
            b as f64 / a as f64,
            100.0 * (b as f64 / a as f64 - 1.0)
        );
    }
    Ok(())
}
