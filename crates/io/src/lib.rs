//! Mesh-sequence sources for voltrack, and the Load stage.
//!
//! Every format implements [`FrameSource`]; the Load stage ([`LoadPlugin`])
//! only sees that trait, so adding a format means implementing it.
//!
//! ```
//! use voltrack_io::{FrameSource, ObjSequence, write_obj};
//! use glam::Vec3;
//!
//! let dir = tempfile::tempdir()?;
//! let tri = [Vec3::ZERO, Vec3::X, Vec3::Y];
//! for i in 0..3 {
//!     write_obj(&dir.path().join(format!("frame_{i}.obj")), &tri, &[[0, 1, 2]])?;
//! }
//! let mut frames = ObjSequence::open(dir.path(), 30.0)?;
//! let first = frames.next_frame().unwrap()?;
//! assert_eq!(first.triangles, vec![[0, 1, 2]]);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

// The folders follow the pipeline: `formats` turn files into meshes,
// `source` is the trait they share and the checks every frame passes,
// `sequence` lists files and decodes ahead, `stage` feeds the pipeline.
// The calibration file and the demo generator stand beside it.
mod atomic;
pub mod calibration;
pub mod demo;
mod error;
pub mod formats;
pub mod sequence;
mod source;
pub mod stage;

// Paths that predate the `formats` folder.
pub use formats::{gltf, obj, open, ply};

pub use atomic::write_atomically;
pub use calibration::{AnchorSpec, Calibration, JointCalibration};
pub use error::IoError;
pub use formats::alembic::{AlembicArchive, AlembicMesh, AlembicSource};
pub use formats::obj::{ObjSequence, read_obj, write_obj};
pub use formats::open::{OpenOptions, SequenceFormat, detect_format, open_sequence};
pub use formats::ply::{PlyEncoding, PlySequence, read_ply, write_ply};
pub use sequence::{DecodeTime, Prefetch};
pub use source::{FrameSource, MemorySource, TopologyTracker, validate_frame};
pub use stage::{DecodeStats, FrameFeed, LoadPlugin, PREFETCH_FRAMES, load_next_frame};
