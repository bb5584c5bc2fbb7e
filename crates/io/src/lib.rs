//! Mesh-sequence sources for voltrack, and the Load stage.
//!
//! Every format implements [`FrameSource`]; the Load stage only sees that trait.

mod alembic;
mod error;
mod source;
mod topology;
mod validate;

pub use alembic::{AlembicArchive, AlembicMesh, AlembicSource};
pub use error::IoError;
pub use source::FrameSource;
pub use topology::TopologyTracker;
pub use validate::validate_frame;
