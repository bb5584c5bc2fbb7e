//! `voltrack view`: the sequence, its results and calibration picking in the browser.

use std::io::Write as _;
use std::path::PathBuf;

use anyhow::{Result, bail};
use voltrack::io::OpenOptions;
use voltrack::io::demo::DemoLimb;
use voltrack_view::{FrameStore, Viewer, ViewerConfig};

/// Arguments of `voltrack view`.
#[derive(clap::Args, Debug)]
pub struct ViewArgs {
    /// The sequence (anything `voltrack track` reads); omit with `--demo`.
    #[arg(required_unless_present = "demo", conflicts_with = "demo")]
    pub input: Option<PathBuf>,
    /// Show the built-in demo arm (the sequence `voltrack demo` tracks) instead of a file.
    #[arg(long)]
    pub demo: bool,
    /// A `voltrack track --out` folder: tracked points, joints, confidence.
    #[arg(long)]
    pub result: Option<PathBuf>,
    /// The calibration file to edit: loaded if it exists, written on "save".
    #[arg(long)]
    pub calibration: Option<PathBuf>,
    /// A `voltrack synth` folder: the true joints, and the error per joint.
    #[arg(long)]
    pub truth: Option<PathBuf>,
    /// Port on 127.0.0.1 (0: any free port).
    #[arg(long, default_value_t = 7878)]
    pub port: u16,
    /// Print the address but do not open a browser.
    #[arg(long)]
    pub no_open: bool,
    /// Frames per second of a file sequence.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// The mesh to show in an archive that holds several.
    #[arg(long)]
    pub object: Option<String>,
    /// Frames to sample from an animated glTF character (default: one loop).
    #[arg(long)]
    pub frames: Option<usize>,
}

/// Runs `voltrack view` until interrupted.
pub fn run(args: &ViewArgs) -> Result<()> {
    let frames = match (&args.input, args.demo) {
        (_, true) => FrameStore::demo(DemoLimb::default())?,
        (Some(input), false) => {
            let options = OpenOptions {
                fps: args.fps,
                object: args.object.clone(),
                frames: args.frames,
                ..OpenOptions::new(args.fps)
            };
            FrameStore::open(input, &options)?
        }
        (None, false) => bail!("name a sequence to view, or use --demo"),
    };
    let config = ViewerConfig {
        result: args.result.clone(),
        truth: args.truth.clone(),
        calibration: args.calibration.clone(),
        ..ViewerConfig::new(frames)
    };
    let viewer = Viewer::bind(config, args.port)?;
    // The address is the first line, for people and for scripts that start the viewer.
    let mut stdout = std::io::stdout();
    writeln!(stdout, "{}", viewer.url())?;
    stdout.flush()?;
    eprintln!("serving until Ctrl-C");
    if !args.no_open
        && let Err(e) = opener::open_browser(viewer.url())
    {
        eprintln!(
            "could not open a browser ({e}); open {} yourself",
            viewer.url()
        );
    }
    viewer.serve();
    Ok(())
}
