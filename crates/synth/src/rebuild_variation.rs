//! Rebuilds that differ from each other systematically, as a reconstruction's do: each rebuild's
//! surface gets its own number of smoothing passes (drawn from the seed), so one rebuild keeps the
//! detail of the surface-nets surface and the next rounds it off (fingers, nose, the folds at the
//! joints) and shrinks the limbs a little.
//!
//! Smoothing moves each vertex off the true surface. The move's part along the normal of the source
//! triangle the vertex rides on is kept (the tangential part only re-samples the surface), so within
//! the segment the vertex follows the skinned surface at the same height above or below it, and the
//! truth stays on the true surface.

use glam::Vec3;
use voltrack_core::SurfaceLocation;

/// Weight of each uniform Laplacian pass: each vertex moves halfway to its neighbours' mean.
const SMOOTHING_WEIGHT: f32 = 0.5;

/// The orthonormal frame of source triangle `triangle` (`x` along its first edge, `z` its normal), or
/// `None` for a degenerate triangle.
fn triangle_frame(positions: &[Vec3], triangles: &[[u32; 3]], triangle: u32) -> Option<[Vec3; 3]> {
    let [i, j, k] = triangles[triangle as usize].map(|v| positions[v as usize]);
    let x = (j - i).try_normalize()?;
    let z = (j - i).cross(k - i).try_normalize()?;
    Some([x, z.cross(x), z])
}

/// `passes` uniform Laplacian passes over the mesh `positions`/`triangles`; returns each vertex's move
/// along its source triangle's normal, in that triangle's frame (`(0, 0, h)`, see [`offset_at`]), zero
/// where that triangle is degenerate.
pub fn smoothing_offsets(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    locations: &[SurfaceLocation],
    source: &[Vec3],
    source_triangles: &[[u32; 3]],
    passes: usize,
) -> Vec<Vec3> {
    let mut neighbours: Vec<Vec<u32>> = vec![Vec::new(); positions.len()];
    for t in triangles {
        for k in 0..3 {
            let (a, b) = (t[k], t[(k + 1) % 3]);
            neighbours[a as usize].push(b);
            neighbours[b as usize].push(a);
        }
    }
    for list in &mut neighbours {
        list.sort_unstable();
        list.dedup();
    }
    let mut smoothed = positions.to_vec();
    let mut next = smoothed.clone();
    for _ in 0..passes {
        for (v, list) in neighbours.iter().enumerate() {
            if list.is_empty() {
                continue;
            }
            let mean = list.iter().map(|&n| smoothed[n as usize]).sum::<Vec3>() / list.len() as f32;
            next[v] = smoothed[v] + (mean - smoothed[v]) * SMOOTHING_WEIGHT;
        }
        std::mem::swap(&mut smoothed, &mut next);
    }
    positions
        .iter()
        .zip(&smoothed)
        .zip(locations)
        .map(|((p, q), l)| {
            let d = *q - *p;
            match triangle_frame(source, source_triangles, l.triangle) {
                Some([_, _, z]) => Vec3::new(0.0, 0.0, d.dot(z)),
                None => Vec3::ZERO,
            }
        })
        .collect()
}

/// The world move of a vertex at `location` whose move in its source triangle's frame is `offset`,
/// on the source surface `source` of this frame.
pub fn offset_at(
    source: &[Vec3],
    source_triangles: &[[u32; 3]],
    location: SurfaceLocation,
    offset: Vec3,
) -> Vec3 {
    match triangle_frame(source, source_triangles, location.triangle) {
        Some([x, y, z]) => x * offset.x + y * offset.y + z * offset.z,
        None => Vec3::ZERO,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_follow_the_triangle_normal() {
        let source = vec![Vec3::ZERO, Vec3::X, Vec3::Y];
        let triangles = [[0u32, 1, 2]];
        let location = SurfaceLocation {
            triangle: 0,
            barycentric: Vec3::splat(1.0 / 3.0),
        };
        // A square with one corner raised: one pass pulls it halfway down to its neighbours' mean,
        // and moves it sideways too, which is dropped.
        let positions = vec![
            Vec3::ZERO,
            Vec3::new(1.0, 0.0, 1.0),
            Vec3::new(1.0, 1.0, 0.0),
            Vec3::Y,
        ];
        let quad = [[0u32, 1, 2], [0, 2, 3]];
        let offsets = smoothing_offsets(&positions, &quad, &[location; 4], &source, &triangles, 1);
        assert!(
            (offsets[1] - Vec3::new(0.0, 0.0, -0.5)).length() < 1e-6,
            "{}",
            offsets[1]
        );
        // Turned a quarter about x, the move turns with the triangle's normal.
        let turned: Vec<Vec3> = source.iter().map(|p| Vec3::new(p.x, -p.z, p.y)).collect();
        let moved = offset_at(&turned, &triangles, location, offsets[1]);
        assert!(
            (moved - Vec3::new(0.0, 0.5, 0.0)).length() < 1e-6,
            "{moved}"
        );
        assert!(
            smoothing_offsets(&positions, &quad, &[location; 4], &source, &triangles, 0)
                .iter()
                .all(|o| *o == Vec3::ZERO)
        );
    }
}
