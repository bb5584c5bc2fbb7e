//! Alembic archives in the Ogawa backend, read from scratch.
//!
//! Layers, bottom up: the Ogawa container (`ogawa`), objects and properties
//! (`archive`), time samplings (`time_sampling`), the PolyMesh and Xform schemas
//! (`polymesh`, `xform`) and the frame source (`source`). Every offset, size and
//! count read from the file is checked against the file length before use.

mod archive;
mod ogawa;
mod polymesh;
mod source;
mod time_sampling;
mod xform;

pub use archive::AlembicArchive;
pub use polymesh::AlembicMesh;
pub use source::AlembicSource;
