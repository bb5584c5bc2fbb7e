//! `voltrack calibrate`: a calibration file from frame 0's mesh and approximate joint centres.

use std::path::PathBuf;

use anyhow::Result;
use voltrack::io::read_obj;
use voltrack_synth::calibrate::{JointCentres, find_pairs, to_calibration};

/// Arguments of `voltrack calibrate`.
#[derive(clap::Args, Debug)]
pub struct CalibrateArgs {
    /// Frame 0's mesh (OBJ).
    #[arg(long)]
    pub mesh: PathBuf,
    /// Approximate joint centres (RON):
    /// `(joints: [(name: "right_elbow", position: (0.31, 1.05, 0.06), parent: Some("right_shoulder")), ...])`.
    #[arg(long)]
    pub joints: PathBuf,
    /// The calibration file to write.
    #[arg(long, short)]
    pub out: PathBuf,
}

/// Runs `voltrack calibrate`.
pub fn run(args: &CalibrateArgs) -> Result<()> {
    let mesh = read_obj(&args.mesh)?;
    let centres = JointCentres::load(&args.joints)?;
    let pairs = find_pairs(&mesh.positions, &mesh.triangles, &centres.joints)?;
    to_calibration(&pairs, &centres.joints).save(&args.out)?;
    println!("wrote {} ({} joints)", args.out.display(), pairs.len());
    for pair in &pairs {
        println!(
            "  {:<28} vertices {:>7} {:>7}  midpoint {:.4} from the given centre",
            pair.name, pair.a, pair.b, pair.midpoint_distance
        );
    }
    Ok(())
}
