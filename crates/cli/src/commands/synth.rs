//! `voltrack synth`: a capture-like sequence with ground truth from a rigged glTF character.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::{Context as _, Result, bail};
use voltrack::io::gltf::Character;
use voltrack_synth::{Segmenting, SynthOptions, synthesize};

/// Arguments of `voltrack synth`.
#[derive(clap::Args, Debug)]
pub struct SynthArgs {
    /// A skinned, animated glTF character (.glb or .gltf).
    pub input: PathBuf,
    /// Output folder: mesh/frame_00000.obj ..., calibration.ron, truth/, meta.json.
    #[arg(long, short)]
    pub out: PathBuf,
    /// Frames to write (the animation loops).
    #[arg(long, default_value_t = 270)]
    pub frames: usize,
    /// Frames per second.
    #[arg(long, default_value_t = 30.0)]
    pub fps: f64,
    /// Rescale the character so its first frame is this tall, metres.
    #[arg(long, default_value_t = 1.75, conflicts_with = "keep_size")]
    pub height: f32,
    /// Keep the file's own size instead of rescaling.
    #[arg(long)]
    pub keep_size: bool,
    /// Rebuild the mesh every K frames.
    #[arg(long, value_name = "K", default_value_t = 10, conflicts_with_all = ["segment_range", "no_remesh"])]
    pub segment_length: usize,
    /// Rebuild the mesh after a random number of frames in MIN..MAX (inclusive, seeded).
    #[arg(long, value_name = "MIN..MAX", value_parser = parse_range, conflicts_with = "no_remesh")]
    pub segment_range: Option<(usize, usize)>,
    /// Output the source mesh itself (no rebuilds): truth checks without remeshing.
    #[arg(long)]
    pub no_remesh: bool,
    /// Gaussian noise on every output coordinate, millimetres.
    #[arg(long, default_value_t = 0.0)]
    pub noise_mm: f32,
    /// Seed of segment lengths, vertex order and noise.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Triangles per rebuilt mesh (the voxel size is searched for it).
    #[arg(long, default_value_t = 65_000)]
    pub triangles: usize,
    /// Skin joints to calibrate, comma-separated (default: the limb joints).
    #[arg(long, value_delimiter = ',')]
    pub joints: Option<Vec<String>>,
    /// Animation to play, by name (default: the first).
    #[arg(long)]
    pub animation: Option<String>,
    /// Largest voxel grid allowed, MiB.
    #[arg(long, default_value_t = 4096)]
    pub max_grid_mib: u64,
    /// Rebuilds that differ: each rebuild smooths its surface by 0 to N Laplacian passes (seeded), so
    /// one keeps the detail and the next rounds it off and shrinks the limbs a little.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 0,
        conflicts_with = "no_remesh"
    )]
    pub rebuild_smoothing: usize,
    /// A contact case: every frame each arm is turned about its shoulder towards the hips until it
    /// touches the body (the rebuilt mesh merges the surfaces there).
    #[arg(long)]
    pub contact: bool,
}

fn parse_range(text: &str) -> Result<(usize, usize), String> {
    let (lo, hi) = text
        .split_once("..")
        .ok_or_else(|| format!("`{text}` is not MIN..MAX"))?;
    let lo: usize = lo
        .trim()
        .parse()
        .map_err(|_| format!("`{lo}` is not a frame count"))?;
    let hi: usize = hi
        .trim()
        .trim_start_matches('=')
        .parse()
        .map_err(|_| format!("`{hi}` is not a frame count"))?;
    if lo == 0 || hi < lo {
        return Err(format!(
            "the range {lo}..{hi} must start at 1 or more and not run backwards"
        ));
    }
    Ok((lo, hi))
}

/// Runs `voltrack synth`.
pub fn run(args: &SynthArgs) -> Result<()> {
    let mut character = Character::load(&args.input)?;
    if let Some(name) = &args.animation {
        character.select_clip(name)?;
    }
    if args.frames == 0 {
        bail!("--frames must be at least 1");
    }
    let segmenting = match (args.no_remesh, args.segment_range) {
        (true, _) => Segmenting::Off,
        (false, Some((min, max))) => Segmenting::Random { min, max },
        (false, None) => Segmenting::Fixed(args.segment_length),
    };
    let options = SynthOptions {
        frames: args.frames,
        fps: args.fps,
        height_m: (!args.keep_size).then_some(args.height),
        segmenting,
        noise_sigma_mm: args.noise_mm,
        seed: args.seed,
        triangle_target: args.triangles,
        joints: args.joints.clone(),
        max_grid_bytes: args.max_grid_mib.saturating_mul(1024 * 1024),
        rebuild_smoothing_passes: args.rebuild_smoothing,
        contact: args.contact,
    };
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("cannot create the output folder {}", args.out.display()))?;
    let started = Instant::now();
    let summary = synthesize(&character, &options, &args.out)?;
    let (lo, hi) = summary
        .triangle_counts
        .iter()
        .fold((usize::MAX, 0), |(lo, hi), &n| (lo.min(n), hi.max(n)));
    println!(
        "wrote {} frames of {} ({:.3} m tall) to {} in {:.1} s: {} segments, {lo}..{hi} triangles",
        args.frames,
        args.input.display(),
        summary.height_m,
        args.out.display(),
        started.elapsed().as_secs_f64(),
        summary.segment_starts.len(),
    );
    // Without rescaling the units are the file's own, not necessarily metres.
    let (factor, unit) = if args.keep_size {
        (1.0, "")
    } else {
        (1000.0, " mm")
    };
    if !summary.contact_shoulders.is_empty() {
        for ((shoulder, angle), share) in summary
            .contact_shoulders
            .iter()
            .zip(&summary.contact_mean_angle_deg)
            .zip(&summary.contact_touching_share)
        {
            println!(
                "  contact: {shoulder} turned {angle:.1}° towards the body on average, touching it on {:.0} % of the frames",
                share * 100.0
            );
        }
    }
    if args.rebuild_smoothing > 0 {
        let rms_max = summary
            .rebuild_offset_rms
            .iter()
            .fold(0.0f32, |a, &b| a.max(b));
        println!(
            "  rebuild variation: smoothing passes per segment {:?}; rebuilt surface up to {:.2}{} RMS off the true one",
            summary.smoothing_passes,
            rms_max * if args.keep_size { 1.0 } else { 1000.0 },
            if args.keep_size { "" } else { " mm" }
        );
    }
    if let Some(path) = super::export::write_truth_angles(&args.out)? {
        println!("wrote the true joint angles to {}", path.display());
    }
    for pair in &summary.pairs {
        println!(
            "  {:<28} vertices {:>7} {:>7}  midpoint {:.1}{unit} from the joint",
            pair.name,
            pair.a,
            pair.b,
            pair.midpoint_distance * factor
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_parse_and_bad_ones_say_why() {
        assert_eq!(parse_range("5..15"), Ok((5, 15)));
        assert_eq!(parse_range("5..=15"), Ok((5, 15)));
        assert!(parse_range("15..5").unwrap_err().contains("backwards"));
        assert!(parse_range("5-15").unwrap_err().contains("MIN..MAX"));
    }
}
