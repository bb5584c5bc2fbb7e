//! `voltrack report`: the accuracy report. Every case of the standard matrix (character × segment
//! length × noise × method) is generated with `voltrack_synth`, tracked with [`TrackerBuilder`] and
//! scored by `voltrack_eval`, then tabulated.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, Result, bail};
use clap::ValueEnum as _;
use voltrack::io::gltf::Character;
use voltrack::io::{Calibration, ObjSequence};
use voltrack::{Method, TrackerBuilder};
use voltrack_eval::report::{
    CaseError, CaseOutcome, CaseRunner, CaseSpec, Matrix, STANDARD_FRAMES, TruthSpec,
    format_report, run_report, write_report_outputs,
};
use voltrack_synth::{Segmenting, SynthOptions, synthesize};

use super::track::MethodArg;
use crate::progress::BarReporter;

/// Triangles per rebuilt mesh when `--triangles` is not given: the size of a real capture's meshes.
/// The full matrix at this size (2,106 rebuilds, 4,860 tracked frames) fits in the ~20 minutes
/// the report may take on 2 cores in release (the run prints how long it took), so no smaller
/// mesh is needed.
pub const DEFAULT_TRIANGLES: usize = 65_000;
/// Why [`DEFAULT_TRIANGLES`] is the default, printed in the report header.
const DEFAULT_TRIANGLES_REASON: &str = "the default: capture-sized";
/// Frames per case with `--quick`.
pub const QUICK_FRAMES: usize = 8;
/// Triangles per rebuilt mesh with `--quick`.
pub const QUICK_TRIANGLES: usize = 3_000;
/// Frame rate of the generated sequences.
const FPS: f64 = 30.0;
/// Height the characters are rescaled to, metres, so errors read in real millimetres.
const HEIGHT_M: f32 = 1.75;
/// Largest voxel grid a rebuild may use (the `voltrack synth` default).
const MAX_GRID_BYTES: u64 = 4 << 30;
/// Where the characters are looked for by default, relative to the working folder.
const CHARACTERS_DIR: &str = "crates/io/tests/fixtures/gltf";

/// Arguments of `voltrack report`.
#[derive(clap::Args, Debug)]
pub struct ReportArgs {
    /// Work folder: truth/<case>/, results/<case>/, report.txt and report.csv.
    #[arg(long, short, default_value = "target/accuracy-report")]
    pub out: PathBuf,
    /// Frames per case [default: 270, or 8 with --quick].
    #[arg(long)]
    pub frames: Option<usize>,
    /// Triangles per rebuilt mesh [default: 65000, or 3000 with --quick].
    #[arg(long)]
    pub triangles: Option<usize>,
    /// Tracking methods to compare, comma-separated.
    #[arg(long, value_enum, value_delimiter = ',', default_value = "paper")]
    pub methods: Vec<MethodArg>,
    /// Characters to run, comma-separated [default: CesiumMan, RiggedFigure, RiggedSimple].
    #[arg(long, value_delimiter = ',')]
    pub characters: Option<Vec<String>>,
    /// Folder holding `<character>.glb` (or `.gltf`) [default: crates/io/tests/fixtures/gltf].
    #[arg(long, value_name = "DIR")]
    pub characters_dir: Option<PathBuf>,
    /// A smoke run: few frames and small meshes (unless --frames / --triangles say otherwise).
    #[arg(long)]
    pub quick: bool,
    /// Keep every case's generated OBJ frames (by default each is deleted once tracked, which
    /// bounds the disk use to one case's frames).
    #[arg(long)]
    pub keep_meshes: bool,
}

/// The settings a report runs with, defaults resolved.
#[derive(Debug, Clone, PartialEq)]
struct Settings {
    matrix: Matrix,
    triangles: usize,
    triangles_reason: &'static str,
    characters_dir: PathBuf,
}

impl Settings {
    fn from_args(args: &ReportArgs) -> Result<Self> {
        let names: Vec<&str> = args
            .methods
            .iter()
            .map(|&m| Method::from(m).name())
            .collect();
        if names.is_empty() {
            bail!("--methods needs at least one method");
        }
        let mut matrix = Matrix::standard(&names);
        matrix.methods.dedup();
        if let Some(characters) = &args.characters {
            if characters.is_empty() {
                bail!("--characters needs at least one character");
            }
            matrix.characters = characters.clone();
        }
        matrix.frames = args.frames.unwrap_or(if args.quick {
            QUICK_FRAMES
        } else {
            STANDARD_FRAMES
        });
        if matrix.frames < 2 {
            bail!("--frames must be at least 2: tracking needs two frames");
        }
        let (triangles, triangles_reason) = match (args.triangles, args.quick) {
            (Some(n), _) => (n, "--triangles"),
            (None, true) => (QUICK_TRIANGLES, "--quick"),
            (None, false) => (DEFAULT_TRIANGLES, DEFAULT_TRIANGLES_REASON),
        };
        if triangles == 0 {
            bail!("--triangles must be at least 1");
        }
        let characters_dir = match &args.characters_dir {
            Some(dir) => dir.clone(),
            None => default_characters_dir(),
        };
        Ok(Self {
            matrix,
            triangles,
            triangles_reason,
            characters_dir,
        })
    }

    /// The lines printed above the table: what was run and why at this size.
    fn header(&self) -> String {
        let m = &self.matrix;
        format!(
            "voltrack report: characters {}; segment lengths {:?} frames; noise {:?} mm; methods {}\n\
             {} frames at {FPS} fps, {HEIGHT_M} m tall, seed {}; {} triangles per rebuilt mesh ({})\n",
            m.characters.join(", "),
            m.segment_lengths_frames,
            m.noise_sigmas_mm,
            m.methods.join(", "),
            m.frames,
            m.seed,
            self.triangles,
            self.triangles_reason,
        )
    }
}

/// The fixtures folder relative to the working folder, or else where it was in the source tree this
/// binary was built from (so the command also works from another folder of the checkout).
fn default_characters_dir() -> PathBuf {
    let relative = PathBuf::from(CHARACTERS_DIR);
    if relative.is_dir() {
        return relative;
    }
    let built = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(CHARACTERS_DIR);
    if built.is_dir() { built } else { relative }
}

/// Generates cases with the synthesiser and tracks them with the library's tracker.
struct Runner {
    characters_dir: PathBuf,
    triangles: usize,
    keep_meshes: bool,
    /// Methods per truth, to know when a truth's last case has been tracked.
    methods: usize,
    tracked_of_truth: usize,
    loaded: HashMap<String, Character>,
    started: Instant,
}

impl Runner {
    fn character(&mut self, name: &str) -> Result<&Character> {
        if !self.loaded.contains_key(name) {
            let glb = self.characters_dir.join(format!("{name}.glb"));
            let gltf = self.characters_dir.join(format!("{name}.gltf"));
            let path = if !glb.exists() && gltf.exists() {
                gltf
            } else {
                glb
            };
            let character = Character::load(&path)
                .with_context(|| format!("loading the character `{name}`"))?;
            self.loaded.insert(name.to_owned(), character);
        }
        self.loaded
            .get(name)
            .context("the character was just loaded")
    }
}

fn method_named(name: &str) -> Result<Method> {
    MethodArg::from_str(name, false)
        .map(Method::from)
        .map_err(|_| anyhow::anyhow!("unknown tracking method `{name}`"))
}

impl CaseRunner for Runner {
    fn generate(&mut self, truth: &TruthSpec, truth_dir: &Path) -> Result<(), CaseError> {
        eprintln!("generating {} ...", truth.slug());
        self.tracked_of_truth = 0;
        let options = SynthOptions {
            frames: truth.frames,
            fps: FPS,
            height_m: Some(HEIGHT_M),
            segmenting: Segmenting::Fixed(truth.segment_length_frames),
            noise_sigma_mm: truth.noise_sigma_mm as f32,
            seed: truth.seed,
            triangle_target: self.triangles,
            joints: None,
            max_grid_bytes: MAX_GRID_BYTES,
        };
        // A stale mesh folder from an earlier run could hold more frames than this one writes.
        let mesh_dir = truth_dir.join("mesh");
        if mesh_dir.exists() {
            std::fs::remove_dir_all(&mesh_dir)
                .with_context(|| format!("clearing {}", mesh_dir.display()))?;
        }
        let started = Instant::now();
        let keep_meshes = self.keep_meshes;
        let character = self.character(&truth.character)?;
        if let Err(error) = synthesize(character, &options, truth_dir) {
            // A half-written sequence is never tracked, so its frames only take space.
            if !keep_meshes && mesh_dir.exists() {
                let _ = std::fs::remove_dir_all(&mesh_dir);
            }
            return Err(anyhow::Error::new(error)
                .context(format!("generating {}", truth.slug()))
                .into());
        }
        super::export::write_truth_angles(truth_dir)
            .map_err(|e| e.context(format!("true joint angles of {}", truth.slug())))?;
        eprintln!("  generated in {:.1} s", started.elapsed().as_secs_f64());
        Ok(())
    }

    fn track(
        &mut self,
        case: &CaseSpec,
        truth_dir: &Path,
        result_dir: &Path,
    ) -> Result<(), CaseError> {
        self.tracked_of_truth += 1;
        let tracked = track_case(case, truth_dir, result_dir);
        if !self.keep_meshes && self.tracked_of_truth >= self.methods {
            // The frames are only needed for tracking; failing to delete them costs disk, not the case.
            let mesh_dir = truth_dir.join("mesh");
            if let Err(error) = std::fs::remove_dir_all(&mesh_dir) {
                tracing::warn!(
                    "cannot delete the tracked frames in {}: {error}",
                    mesh_dir.display()
                );
            }
        }
        Ok(tracked?)
    }

    fn finished(&mut self, outcome: &CaseOutcome, done: usize, total: usize) {
        let elapsed_min = self.started.elapsed().as_secs_f64() / 60.0;
        let what = match &outcome.score {
            Ok(s) => format!(
                "centre rmse {:.2} mm, growth {:.2}; tracked in {:.1} s",
                s.centre.rmse_mm, s.centre.growth_ratio, s.track_s
            ),
            Err(f) => format!("FAILED: {}", f.message),
        };
        eprintln!(
            "[{done}/{total}, {elapsed_min:.1} min] {}: {what}",
            outcome.case.slug()
        );
    }
}

fn track_case(case: &CaseSpec, truth_dir: &Path, result_dir: &Path) -> Result<()> {
    let method = method_named(&case.method)?;
    let calibration = Calibration::load(&truth_dir.join("calibration.ron"))?;
    let source = ObjSequence::open(&truth_dir.join("mesh"), FPS)?;
    let mut tracker = TrackerBuilder::new(source, calibration)
        .method(method)
        .build()?;
    let run = tracker.run_with(&BarReporter::new(false, &case.slug()))?;
    let calibration = Calibration::load(&truth_dir.join("calibration.ron"))?;
    super::export::write_outputs(
        &run,
        &calibration,
        &super::export::ExportArgs::default(),
        result_dir,
    )?;
    Ok(())
}

/// Runs `voltrack report`.
pub fn run(args: &ReportArgs) -> Result<()> {
    let settings = Settings::from_args(args)?;
    let header = settings.header();
    eprint!("{header}");
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create the work folder {}", args.out.display()))?;
    let mut runner = Runner {
        characters_dir: settings.characters_dir.clone(),
        triangles: settings.triangles,
        keep_meshes: args.keep_meshes,
        methods: settings.matrix.methods.len(),
        tracked_of_truth: 0,
        loaded: HashMap::new(),
        started: Instant::now(),
    };
    let report = run_report(&settings.matrix, &args.out, &mut runner)
        .with_context(|| format!("running the report in {}", args.out.display()))?;
    let written = write_report_outputs(&report, &args.out)
        .with_context(|| format!("writing the report into {}", args.out.display()))?;
    println!("{header}");
    print!("{}", format_report(&report));
    println!(
        "the report took {:.1} min",
        runner.started.elapsed().as_secs_f64() / 60.0
    );
    for path in written {
        eprintln!("wrote {}", path.display());
    }
    if report.outcomes.iter().all(|o| o.score.is_err()) {
        bail!("no case could be scored");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use clap::Parser;

    #[derive(Parser, Debug)]
    struct Cli {
        #[command(flatten)]
        report: ReportArgs,
    }

    fn settings(args: &[&str]) -> Settings {
        let cli =
            Cli::try_parse_from(std::iter::once("report").chain(args.iter().copied())).unwrap();
        Settings::from_args(&cli.report).unwrap()
    }

    #[test]
    fn defaults_are_the_standard_matrix() {
        let s = settings(&[]);
        assert_eq!(s.matrix, Matrix::standard(&["paper"]));
        assert_eq!(s.triangles, DEFAULT_TRIANGLES);
        assert!(
            s.header()
                .contains("65000 triangles per rebuilt mesh (the default")
        );
    }

    #[test]
    fn quick_shrinks_and_explicit_values_win() {
        let s = settings(&["--quick", "--characters", "RiggedSimple"]);
        assert_eq!(s.matrix.frames, QUICK_FRAMES);
        assert_eq!(s.triangles, QUICK_TRIANGLES);
        assert_eq!(s.matrix.characters, ["RiggedSimple"]);
        let s = settings(&["--quick", "--frames", "20", "--triangles", "500"]);
        assert_eq!((s.matrix.frames, s.triangles), (20, 500));
    }

    #[test]
    fn too_few_frames_is_refused() {
        let cli = Cli::try_parse_from(["report", "--frames", "1"]).unwrap();
        let error = Settings::from_args(&cli.report).unwrap_err();
        assert!(error.to_string().contains("at least 2"), "{error}");
    }

    #[test]
    fn method_names_round_trip() {
        assert_eq!(method_named(Method::Paper.name()).unwrap(), Method::Paper);
        assert!(method_named("guess").is_err());
    }
}
