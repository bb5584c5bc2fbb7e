//! Errors of the spatial crate.

use thiserror::Error;

/// What is wrong with a mesh handed to a spatial index.
#[derive(Debug, Clone, PartialEq, Eq, Error)]
pub enum SpatialError {
    /// A triangle names a vertex the position array does not have.
    #[error(
        "triangle {triangle}: corner {corner} refers to vertex {vertex}, but the mesh has only {vertex_count} vertices"
    )]
    VertexIndexOutOfRange {
        /// Index of the offending triangle.
        triangle: usize,
        /// Which corner of it (0, 1 or 2).
        corner: usize,
        /// The vertex index it names.
        vertex: u32,
        /// How many vertices the mesh has.
        vertex_count: usize,
    },
    /// A vertex position is NaN or infinite.
    #[error("vertex {vertex}: position has a non-finite coordinate")]
    NonFiniteVertex {
        /// Index of the offending vertex.
        vertex: usize,
    },
    /// A refit was given a position array of a different length than the indexed mesh.
    #[error(
        "refit: the index was built over {expected} vertices, but {actual} positions were given"
    )]
    VertexCountMismatch {
        /// Vertex count of the indexed mesh.
        expected: usize,
        /// Length of the position array given.
        actual: usize,
    },
    /// The mesh has more triangles than a `u32` triangle index can name.
    #[error("the mesh has {triangle_count} triangles, more than a u32 index can address")]
    TooManyTriangles {
        /// How many triangles were given.
        triangle_count: usize,
    },
}
