//! Errors of sequence synthesis and pair finding.

use std::path::PathBuf;

use voltrack_io::IoError;

/// Something that stopped a synthesis or a calibration.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// Reading the character or writing an output failed.
    #[error(transparent)]
    Io(#[from] IoError),
    /// A spatial index could not be built on a mesh.
    #[error("{what}: {source}")]
    Spatial {
        /// Which mesh.
        what: String,
        /// What the index said.
        source: voltrack_spatial::SpatialError,
    },
    /// A file could not be written.
    #[error("{path}: {source}", path = path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// A joint name is not one of the skin's joints.
    #[error("no joint is called `{name}`; the joints are: {available}")]
    UnknownJoint {
        /// The name asked for.
        name: String,
        /// The names there are, comma-separated.
        available: String,
    },
    /// The voxel grid would not fit in the memory allowed.
    #[error(
        "a {voxel_mm:.2} mm voxel grid of {nx} x {ny} x {nz} points needs about {estimate_mib} MiB, over the {limit_mib} MiB allowed; ask for fewer triangles"
    )]
    GridTooLarge {
        /// The voxel edge, millimetres (in output units).
        voxel_mm: f64,
        /// Grid points along x.
        nx: usize,
        /// Grid points along y.
        ny: usize,
        /// Grid points along z.
        nz: usize,
        /// Estimated memory, MiB.
        estimate_mib: u64,
        /// The limit, MiB.
        limit_mib: u64,
    },
    /// The rebuilt surface came out empty.
    #[error("frame {frame}: remeshing at {voxel_mm:.2} mm produced no surface")]
    EmptySurface {
        /// The frame being remeshed.
        frame: usize,
        /// The voxel edge, millimetres.
        voxel_mm: f64,
    },
    /// An option is out of range.
    #[error("{0}")]
    Invalid(String),
    /// The joint-centre file is not valid.
    #[error("{path}: {message}", path = path.display())]
    Centres {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// No pair could be found for a joint.
    #[error("joint `{joint}`: {message}")]
    NoPair {
        /// The joint.
        joint: String,
        /// Why.
        message: String,
    },
}
