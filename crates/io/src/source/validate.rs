//! Checks every source applies before a frame enters the pipeline.

use voltrack_core::MeshFrame;

use crate::IoError;

/// Rejects frames that cannot be tracked on: no triangles, non-finite
/// coordinates, or a triangle index beyond the vertex count.
pub fn validate_frame(frame: &MeshFrame) -> Result<(), IoError> {
    let invalid = |message: String| IoError::InvalidFrame {
        frame: frame.frame_index,
        origin: frame.origin.clone(),
        message,
    };
    if frame.triangles.is_empty() {
        return Err(invalid("the mesh has no triangles".into()));
    }
    if let Some((i, p)) = frame
        .positions
        .iter()
        .enumerate()
        .find(|(_, p)| !p.is_finite())
    {
        return Err(invalid(format!(
            "vertex {i} has a non-finite coordinate ({}, {}, {})",
            p.x, p.y, p.z
        )));
    }
    let n = frame.positions.len();
    if let Some((t, tri)) = frame
        .triangles
        .iter()
        .enumerate()
        .find(|(_, tri)| tri.iter().any(|&v| v as usize >= n))
    {
        return Err(invalid(format!(
            "triangle {t} uses vertex {} but the mesh has {n} vertices",
            tri.iter().max().copied().unwrap_or_default()
        )));
    }
    Ok(())
}
