//! The readers, one folder per format, and [`open`] that picks one from an input's extensions.
//!
//! Every reader turns bytes into positions and triangles and, through
//! [`FrameSource`](crate::FrameSource), into validated frames; nothing here
//! knows about the pipeline.

pub mod alembic;
mod file_buffer;
pub mod gltf;
mod lines;
mod numbers;
pub mod obj;
pub mod open;
pub mod ply;
