//! The closest-point query every spatial index answers.

use glam::Vec3;
use voltrack_core::SurfaceLocation;

/// The closest point of a surface to a query point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceHit {
    /// The closest surface point.
    pub point: Vec3,
    /// The triangle it lies on, as an index into the mesh's triangles.
    pub triangle: u32,
    /// Its barycentric weights on that triangle's corners (they sum to one).
    pub barycentric: Vec3,
    /// Distance from the query point, in mesh units.
    pub distance: f32,
}

impl SurfaceHit {
    /// The hit as a location that can be evaluated on later frames of the same topology.
    #[must_use]
    pub fn location(&self) -> SurfaceLocation {
        SurfaceLocation {
            triangle: self.triangle,
            barycentric: self.barycentric,
        }
    }
}

/// Closest-point queries on a triangle surface.
///
/// One required method; the rest have default implementations, so another
/// index (a grid, a GPU query, parry) can stand in for the BVH.
pub trait SurfaceQuery {
    /// The closest surface point to `point` no farther than `max_dist`,
    /// or `None` if the surface is empty or everything is farther.
    fn project_point_with_max_dist(&self, point: Vec3, max_dist: f32) -> Option<SurfaceHit>;

    /// The closest surface point to `point`, or `None` if the surface is empty.
    fn project_point(&self, point: Vec3) -> Option<SurfaceHit> {
        self.project_point_with_max_dist(point, f32::INFINITY)
    }

    /// Distance from `point` to the surface (infinite for an empty surface).
    fn distance_to_point(&self, point: Vec3) -> f32 {
        self.project_point(point)
            .map_or(f32::INFINITY, |h| h.distance)
    }
}
