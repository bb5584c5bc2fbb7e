//! The closest-point index the remesher builds on each posed source surface.

use glam::Vec3;
use voltrack_spatial::{BruteForceIndex, SpatialError, SurfaceQuery, TriangleBvh};

/// A [`SurfaceQuery`] that can be built from a triangle mesh.
pub trait BuildIndex: SurfaceQuery + Sized {
    /// An index over these triangles.
    fn build_index(positions: &[Vec3], triangles: &[[u32; 3]]) -> Result<Self, SpatialError>;
}

impl BuildIndex for TriangleBvh {
    fn build_index(positions: &[Vec3], triangles: &[[u32; 3]]) -> Result<Self, SpatialError> {
        TriangleBvh::build(positions, triangles)
    }
}

impl BuildIndex for BruteForceIndex {
    fn build_index(positions: &[Vec3], triangles: &[[u32; 3]]) -> Result<Self, SpatialError> {
        BruteForceIndex::new(positions, triangles)
    }
}
