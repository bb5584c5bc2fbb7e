//! The mesh entity's geometry: one frame of a sequence.

use bevy_ecs::prelude::*;
use glam::Vec3;

/// Identifies a connectivity: two frames with equal keys have the same vertex
/// count and identical triangles, so a spatial index can be refitted rather
/// than rebuilt and a surface location (triangle + barycentrics) stays valid.
///
/// Keys are assigned by the frame source; they carry no meaning beyond equality.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Default)]
pub struct TopologyKey(pub u64);

/// Marks the entity that stands for the performer's mesh.
#[derive(Component, Debug, Default, Clone, Copy)]
pub struct Mesh;

/// The current frame's geometry, replaced every frame by the Load stage.
///
/// Positions are in the sequence's own units (usually metres); triangles are
/// counter-clockwise seen from outside, indices into `positions`.
#[derive(Component, Debug, Clone, Default, PartialEq)]
pub struct MeshFrame {
    /// Vertex positions.
    pub positions: Vec<Vec3>,
    /// Triangles as indices into `positions`.
    pub triangles: Vec<[u32; 3]>,
    /// Connectivity identity, see [`TopologyKey`].
    pub topology: TopologyKey,
    /// 0-based index of the frame in the sequence.
    pub frame_index: usize,
    /// Time of the frame in seconds from the start of the sequence.
    pub time_s: f64,
    /// Where the frame came from (a file path, `archive.abc:/obj/mesh`, ...), for messages.
    pub origin: String,
}

impl MeshFrame {
    /// Number of triangles.
    #[must_use]
    pub fn triangle_count(&self) -> usize {
        self.triangles.len()
    }

    /// The three corners of triangle `t`.
    ///
    /// # Panics
    /// If `t` or one of its indices is out of range; frames built by voltrack's
    /// sources are validated, so this only fails on hand-made frames.
    #[must_use]
    pub fn triangle_corners(&self, t: u32) -> [Vec3; 3] {
        let [i, j, k] = self.triangles[t as usize];
        [
            self.positions[i as usize],
            self.positions[j as usize],
            self.positions[k as usize],
        ]
    }

    /// Evaluates a surface location on this frame's geometry.
    ///
    /// Returns `None` when the triangle does not exist here.
    #[must_use]
    pub fn evaluate(&self, location: SurfaceLocation) -> Option<Vec3> {
        let [i, j, k] = *self.triangles.get(location.triangle as usize)?;
        let p = |v: u32| self.positions.get(v as usize).copied();
        let w = location.barycentric;
        Some(p(i)? * w.x + p(j)? * w.y + p(k)? * w.z)
    }

    /// Length of the diagonal of the bounding box of the positions: the mesh's
    /// size, used to scale tolerances.
    #[must_use]
    pub fn bounding_diagonal(&self) -> f32 {
        if self.positions.is_empty() {
            return 0.0;
        }
        let (lo, hi) = self
            .positions
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
                (lo.min(p), hi.max(p))
            });
        (hi - lo).length()
    }
}

/// A point on a mesh surface: a triangle and barycentric weights on its corners.
///
/// `v0 * w.x + v1 * w.y + v2 * w.z` reproduces the point, so a location found on
/// one frame can be evaluated on any later frame of the same topology.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceLocation {
    /// Triangle index into [`MeshFrame::triangles`].
    pub triangle: u32,
    /// Weights of the triangle's three corners; they sum to one.
    pub barycentric: Vec3,
}
