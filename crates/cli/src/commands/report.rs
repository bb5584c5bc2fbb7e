//! `voltrack report`: the accuracy report. Every case of the matrix (the full one by default:
//! character × segment length × noise, plus random segment lengths, rebuilds that differ and a
//! contact case; × every tracking method) is generated with `voltrack_synth`, tracked with
//! [`TrackerBuilder`] and scored by `voltrack_eval`, then tabulated beside its two floors.

use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::{Context as _, Result, bail};
use clap::ValueEnum as _;
use voltrack::io::gltf::Character;
use voltrack::io::{Calibration, ObjSequence};
use voltrack::{Method, TrackerBuilder};
use voltrack_eval::report::{
    CaseError, CaseOutcome, CaseRunner, CaseSpec, Matrix, STANDARD_FRAMES, Segments, TruthSpec,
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
    /// Tracking methods to compare, comma-separated [default: every method].
    #[arg(long, value_enum, value_delimiter = ',')]
    pub methods: Option<Vec<MethodArg>>,
    /// Which matrix: `full` (the standard grid with 2 mm noise added, random segment lengths,
    /// rebuilds that differ, the contact case) or `standard` (the grid of 18 cases).
    #[arg(long, value_enum, default_value_t = MatrixArg::Full)]
    pub matrix: MatrixArg,
    /// Only these characters, comma-separated [default: CesiumMan, RiggedFigure, RiggedSimple].
    #[arg(long, value_delimiter = ',')]
    pub characters: Option<Vec<String>>,
    /// Only these segment lengths, comma-separated: `5`, or `1..15` for random lengths.
    #[arg(long, value_delimiter = ',', value_parser = parse_segments, value_name = "K|MIN..MAX")]
    pub segment_lengths: Option<Vec<Segments>>,
    /// Only these noise levels, mm, comma-separated.
    #[arg(long, value_delimiter = ',', value_name = "MM")]
    pub noise_mm: Option<Vec<f64>>,
    /// Only the cases whose folder name holds one of these, comma-separated (`contact`, `smooth`,
    /// `CesiumMan_seg5_noise1mm`).
    #[arg(long, value_delimiter = ',', value_name = "TEXT")]
    pub cases: Option<Vec<String>>,
    /// Leave out the two floors (true points snapped to the mesh; pair midpoint of true points).
    #[arg(long)]
    pub no_floors: bool,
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

/// The matrices `voltrack report` can run.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum MatrixArg {
    /// The standard grid plus 2 mm noise, random segment lengths, rebuilds that differ, contact.
    Full,
    /// The standard grid: 3 characters × segment lengths 1, 5, 10 × noise 0 and 1 mm.
    Standard,
}

/// The methods a report compares when `--methods` is not given: every method the tracker offers.
fn default_methods() -> Vec<MethodArg> {
    MethodArg::value_variants().to_vec()
}

/// `5` or `1..15` (inclusive; `1..=15` too).
fn parse_segments(text: &str) -> Result<Segments, String> {
    let frames = |t: &str| -> Result<usize, String> {
        let n: usize = t
            .trim()
            .trim_start_matches('=')
            .parse()
            .map_err(|_| format!("`{t}` is not a frame count"))?;
        if n == 0 {
            return Err("a segment must be at least 1 frame".into());
        }
        Ok(n)
    };
    match text.split_once("..") {
        None => frames(text).map(Segments::Fixed),
        Some((lo, hi)) => {
            let (min, max) = (frames(lo)?, frames(hi)?);
            if max < min {
                return Err(format!("the range {min}..{max} runs backwards"));
            }
            Ok(Segments::Random { min, max })
        }
    }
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
        let methods = args.methods.clone().unwrap_or_else(default_methods);
        let mut names: Vec<&str> = Vec::with_capacity(methods.len());
        for name in methods.iter().map(|&m| Method::from(m).name()) {
            if !names.contains(&name) {
                names.push(name);
            }
        }
        if names.is_empty() {
            bail!("--methods needs at least one method");
        }
        let mut matrix = match args.matrix {
            MatrixArg::Full => Matrix::full(&names),
            MatrixArg::Standard => Matrix::standard(&names),
        };
        matrix.floors = !args.no_floors;
        if let Some(characters) = &args.characters {
            if characters.is_empty() {
                bail!("--characters needs at least one character");
            }
            // A character outside the standard three gets the same cases as the first of them.
            let template: Vec<TruthSpec> = matrix
                .truths
                .iter()
                .filter(|t| t.character == matrix.truths[0].character)
                .cloned()
                .collect();
            let mut truths = Vec::new();
            for character in characters {
                let own: Vec<TruthSpec> = matrix
                    .truths
                    .iter()
                    .filter(|t| &t.character == character)
                    .cloned()
                    .collect();
                if own.is_empty() {
                    truths.extend(template.iter().map(|t| TruthSpec {
                        character: character.clone(),
                        ..t.clone()
                    }));
                } else {
                    truths.extend(own);
                }
            }
            matrix.truths = truths;
        }
        if let Some(segments) = &args.segment_lengths {
            matrix.retain(|t| segments.contains(&t.segments));
        }
        if let Some(noise) = &args.noise_mm {
            matrix.retain(|t| noise.iter().any(|n| (n - t.noise_sigma_mm).abs() < 1e-9));
        }
        if let Some(cases) = &args.cases {
            matrix.retain(|t| {
                let slug = t.slug();
                cases.iter().any(|c| slug.contains(c.as_str()))
            });
        }
        if matrix.truths.is_empty() {
            bail!(
                "no case of the {:?} matrix is left after --characters, --segment-lengths, --noise-mm and --cases",
                args.matrix
            );
        }
        let frames = args.frames.unwrap_or(if args.quick {
            QUICK_FRAMES
        } else {
            STANDARD_FRAMES
        });
        if frames < 2 {
            bail!("--frames must be at least 2: tracking needs two frames");
        }
        matrix.set_frames(frames);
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
        let mut characters: Vec<&str> = Vec::new();
        for t in &m.truths {
            if !characters.contains(&t.character.as_str()) {
                characters.push(&t.character);
            }
        }
        let first = &m.truths[0];
        format!(
            "voltrack report: {} sequences ({}); methods {}{}\n\
             {} frames at {FPS} fps, {HEIGHT_M} m tall, seed {}; {} triangles per rebuilt mesh ({})\n",
            m.truths.len(),
            characters.join(", "),
            m.methods.join(", "),
            if m.floors {
                "; floors: snapped, midpoint"
            } else {
                ""
            },
            first.frames,
            first.seed,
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
            segmenting: match truth.segments {
                Segments::Fixed(k) => Segmenting::Fixed(k),
                Segments::Random { min, max } => Segmenting::Random { min, max },
            },
            noise_sigma_mm: truth.noise_sigma_mm as f32,
            seed: truth.seed,
            triangle_target: self.triangles,
            joints: None,
            max_grid_bytes: MAX_GRID_BYTES,
            rebuild_smoothing_passes: truth.rebuild_smoothing_passes,
            contact: truth.contact,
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
            Ok(s) if outcome.case.floor().is_some() => format!(
                "centre rmse {:.2} mm, surface median {:.2} mm",
                s.centre.rmse_mm, s.surface.median_mm
            ),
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
    fn defaults_are_the_full_matrix_with_every_method() {
        let s = settings(&[]);
        let every: Vec<&str> = MethodArg::value_variants()
            .iter()
            .map(|&m| Method::from(m).name())
            .collect();
        assert_eq!(s.matrix, Matrix::full(&every));
        let s = settings(&["--matrix", "standard", "--methods", "paper,paper"]);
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
        assert!(s.matrix.truths.iter().all(|t| t.frames == QUICK_FRAMES));
        assert_eq!(s.triangles, QUICK_TRIANGLES);
        assert!(
            s.matrix
                .truths
                .iter()
                .all(|t| t.character == "RiggedSimple")
        );
        let s = settings(&["--quick", "--frames", "20", "--triangles", "500"]);
        assert_eq!((s.matrix.truths[0].frames, s.triangles), (20, 500));
    }

    #[test]
    fn filters_pick_a_subset() {
        let s = settings(&[
            "--segment-lengths",
            "5",
            "--noise-mm",
            "1",
            "--characters",
            "CesiumMan",
        ]);
        let slugs: Vec<String> = s.matrix.truths.iter().map(TruthSpec::slug).collect();
        assert_eq!(
            slugs,
            [
                "CesiumMan_seg5_noise1mm",
                "CesiumMan_seg5_noise1mm_smooth6",
                "CesiumMan_seg5_noise1mm_contact"
            ]
        );
        let s = settings(&["--segment-lengths", "1..15", "--no-floors"]);
        assert_eq!(s.matrix.truths.len(), 3);
        assert!(!s.matrix.floors);
        let s = settings(&["--cases", "contact"]);
        assert_eq!(s.matrix.truths.len(), 2);
        // A character outside the matrix gets the first character's cases.
        let s = settings(&["--characters", "Fox", "--matrix", "standard"]);
        assert_eq!(s.matrix.truths.len(), 6);
        let cli = Cli::try_parse_from(["report", "--cases", "nothing-like-this"]).unwrap();
        let error = Settings::from_args(&cli.report).unwrap_err();
        assert!(error.to_string().contains("no case"), "{error}");
    }

    #[test]
    fn segment_lengths_parse() {
        assert_eq!(parse_segments("5"), Ok(Segments::Fixed(5)));
        assert_eq!(
            parse_segments("1..15"),
            Ok(Segments::Random { min: 1, max: 15 })
        );
        assert_eq!(
            parse_segments("1..=15"),
            Ok(Segments::Random { min: 1, max: 15 })
        );
        assert!(parse_segments("15..1").unwrap_err().contains("backwards"));
        assert!(parse_segments("0").is_err());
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
