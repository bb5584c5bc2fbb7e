//! The closest-point index the remesher builds on each posed source surface.

use glam::Vec3;
use voltrack_spatial::{SurfaceHit, SurfaceQuery};

use crate::geometry::closest_point_on_triangle;

/// A [`SurfaceQuery`] that can be built from a triangle mesh.
pub trait SurfaceIndex: SurfaceQuery + Sized {
    /// An index over these triangles (indices are below `positions.len()`).
    fn build(positions: &[Vec3], triangles: &[[u32; 3]]) -> Self;
}

/// Every triangle tested for every query: exact, and fast enough for small meshes.
#[derive(Debug, Clone)]
pub struct BruteForceSurface {
    corners: Vec<[Vec3; 3]>,
    /// Per triangle: bounding-box centre and half extent, to skip far triangles.
    boxes: Vec<(Vec3, Vec3)>,
}

impl SurfaceIndex for BruteForceSurface {
    fn build(positions: &[Vec3], triangles: &[[u32; 3]]) -> Self {
        let corners: Vec<[Vec3; 3]> = triangles.iter().map(|t| t.map(|i| positions[i as usize])).collect();
        let boxes = corners
            .iter()
            .map(|[a, b, c]| {
                let lo = a.min(*b).min(*c);
                let hi = a.max(*b).max(*c);
                ((lo + hi) * 0.5, (hi - lo) * 0.5)
            })
            .collect();
        Self { corners, boxes }
    }
}

impl SurfaceQuery for BruteForceSurface {
    fn project_point_with_max_dist(&self, point: Vec3, max_dist: f32) -> Option<SurfaceHit> {
        let mut best: Option<SurfaceHit> = None;
        let mut best_d2 = max_dist * max_dist;
        for (t, ([a, b, c], (centre, half))) in self.corners.iter().zip(&self.boxes).enumerate() {
            let outside = ((point - *centre).abs() - *half).max(Vec3::ZERO);
            if outside.length_squared() > best_d2 {
                continue;
            }
            let (p, w) = closest_point_on_triangle(point, *a, *b, *c);
            let d2 = (p - point).length_squared();
            if d2 <= best_d2 {
                best_d2 = d2;
                best = Some(SurfaceHit {
                    point: p,
                    triangle: t as u32,
                    barycentric: w,
                    distance: d2.sqrt(),
                });
            }
        }
        best
    }
}
