//! Checks a mesh before an index is built over it.

use glam::Vec3;

use crate::SpatialError;

/// Every position finite, every triangle corner in range, triangle count addressable by `u32`.
pub(crate) fn validate_mesh(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
) -> Result<(), SpatialError> {
    if u32::try_from(triangles.len()).is_err() {
        return Err(SpatialError::TooManyTriangles {
            triangle_count: triangles.len(),
        });
    }
    validate_positions(positions)?;
    let vertex_count = positions.len();
    for (triangle, corners) in triangles.iter().enumerate() {
        for (corner, &vertex) in corners.iter().enumerate() {
            if vertex as usize >= vertex_count {
                return Err(SpatialError::VertexIndexOutOfRange {
                    triangle,
                    corner,
                    vertex,
                    vertex_count,
                });
            }
        }
    }
    Ok(())
}

/// Every position finite.
pub(crate) fn validate_positions(positions: &[Vec3]) -> Result<(), SpatialError> {
    match positions.iter().position(|p| !p.is_finite()) {
        Some(vertex) => Err(SpatialError::NonFiniteVertex { vertex }),
        None => Ok(()),
    }
}
