//! Closest-point queries on triangle meshes and voltrack's RebuildIndex and Snap stages.

mod query;

pub use query::{SurfaceHit, SurfaceQuery};
