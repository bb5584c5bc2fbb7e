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

mod alembic;
mod atomic;
pub mod calibration;
pub mod demo;
mod error;
mod file_sequence;
pub mod gltf;
mod load;
mod memory;
pub mod obj;
pub mod open;
pub mod ply;
mod prefetch;
pub mod sequence;
mod source;
mod topology;
mod validate;

pub use alembic::{AlembicArchive, AlembicMesh, AlembicSource};
pub use atomic::write_atomically;
pub use calibration::{AnchorSpec, Calibration, JointCalibration};
pub use error::IoError;
pub use load::{DecodeStats, FrameFeed, LoadPlugin, load_next_frame};
pub use memory::MemorySource;
pub use obj::{ObjSequence, read_obj, write_obj};
pub use open::{OpenOptions, SequenceFormat, detect_format, open_sequence};
pub use ply::{PlyEncoding, PlySequence, read_ply, write_ply};
pub use prefetch::{DecodeTime, Prefetch};
pub use source::FrameSource;
pub use topology::TopologyTracker;
pub use validate::validate_frame;
