//! Where a point was anchored, so that its next transfer starts from there
//! and not from its triangle's noise.
//!
//! A point anchored on a new mesh keeps barycentric weights on one
//! triangle, computed against that frame's three vertices. A
//! reconstruction's vertices jitter from frame to frame, so on every later
//! frame of the segment the point sits off where it was put by the
//! anchoring frame's jitter of those three vertices: a constant offset along
//! the surface that averaging the segment's frames cannot take off. The
//! next transfer carries it onto the next mesh, which anchors it with an
//! offset of its own, and the offsets add up rebuild after rebuild, a random
//! walk of about the vertex noise a rebuild.
//!
//! So the anchoring frame's neighbourhood of the point is kept (a few dozen
//! vertices within [`NEIGHBOURHOOD_RADIUS`] of body size, and where the
//! point was among them), and the transfer starts from the point carried
//! by that neighbourhood's rigid motion to the segment's last frame. Dozens
//! of vertices average their jitter out, and a neighbourhood that small
//! moves rigidly over a segment's few frames.

use glam::Vec3;
use voltrack_core::TopologyKey;

use super::history::VertexAdjacency;
use crate::geometry::fit_rigid;

/// Radius of the neighbourhood, as a share of body size (17.5 mm at 1.75 m):
/// several rings of a capture mesh's triangles, small enough to move rigidly.
pub const NEIGHBOURHOOD_RADIUS: f32 = 0.01;

/// Most vertices kept in a neighbourhood.
pub const NEIGHBOURHOOD_POINTS: usize = 48;

/// How much more than vertex noise alone a neighbourhood's rigid fit may
/// miss by and still carry the point.
pub const RIGID_RESIDUAL: f32 = std::f32::consts::SQRT_2;

/// The most a neighbourhood's rigid fit may miss by (RMS), as a share of
/// body size, whatever the noise (3.5 mm at 1.75 m): beyond that its own
/// error outweighs the anchoring offset it takes off. Without it, at 2 mm
/// of noise, CesiumMan's joint centres at seg 5 went 10.6 → 11.2 mm.
pub const MAX_RIGID_MISS: f32 = 0.002;

/// Fewest vertices a neighbourhood needs for its motion to be trusted.
const MIN_NEIGHBOURS: usize = 8;

/// A point's anchoring: the topology and frame it was anchored on, where it
/// was, and its neighbourhood's vertices there.
#[derive(Debug, Clone, PartialEq)]
pub struct AnchorOrigin {
    /// The topology the point was anchored on.
    pub topology: TopologyKey,
    /// Where the point was on its anchoring frame.
    pub point: Vec3,
    /// Its neighbourhood's vertices.
    pub vertices: Vec<u32>,
    /// Their positions on the anchoring frame.
    pub positions: Vec<Vec3>,
}

impl AnchorOrigin {
    /// The neighbourhood of `point` on a frame of `topology` whose vertex
    /// positions are `frame`, gathered over `adjacency` from `seeds` (the
    /// point's triangle). `None` with too few vertices to carry it.
    #[must_use]
    pub fn gather(
        topology: TopologyKey,
        point: Vec3,
        seeds: &[u32],
        frame: &[Vec3],
        adjacency: &VertexAdjacency,
        body_size: f32,
    ) -> Option<Self> {
        let vertices = adjacency.patch(
            frame,
            seeds,
            point,
            NEIGHBOURHOOD_RADIUS * body_size,
            NEIGHBOURHOOD_POINTS,
        );
        let positions: Vec<Vec3> = vertices
            .iter()
            .map(|&v| frame.get(v as usize).copied())
            .collect::<Option<_>>()?;
        (vertices.len() >= MIN_NEIGHBOURS).then_some(Self {
            topology,
            point,
            vertices,
            positions,
        })
    }

    /// How far (RMS, mesh units) a neighbourhood's rigid fit may miss on a
    /// sequence whose vertex noise is `noise` (a standard deviation per
    /// coordinate; see [`EdgeJitter::noise_sigma`]) on a body of
    /// `body_size`: [`RIGID_RESIDUAL`] times what that noise gives on two
    /// frames, at most [`MAX_RIGID_MISS`] of body size.
    ///
    /// [`EdgeJitter::noise_sigma`]: super::EdgeJitter::noise_sigma
    #[must_use]
    pub fn allowed_miss(noise: f32, body_size: f32) -> f32 {
        // Noise on both frames: sqrt(2) σ a coordinate, sqrt(6) σ in all.
        (RIGID_RESIDUAL * 6f32.sqrt() * noise).min(MAX_RIGID_MISS * body_size)
    }

    /// Where the neighbourhood's rigid motion carries the point on a later
    /// frame of the same topology (`frame`'s vertex positions), when it moved
    /// rigidly within `max_miss` (RMS, mesh units; see
    /// [`Self::allowed_miss`]): `None` on another topology, without a fit,
    /// or when the fit misses by more (skin that stretched or folded under
    /// it, at a bending joint).
    #[must_use]
    pub fn carried(
        &self,
        topology: Option<TopologyKey>,
        frame: &[Vec3],
        max_miss: f32,
    ) -> Option<Vec3> {
        if topology != Some(self.topology) {
            return None;
        }
        let now: Vec<Vec3> = self
            .vertices
            .iter()
            .map(|&v| frame.get(v as usize).copied())
            .collect::<Option<_>>()?;
        let motion = fit_rigid(&self.positions, &now)?;
        let squares: f32 = self
            .positions
            .iter()
            .zip(&now)
            .map(|(&a, &b)| motion.apply(a).distance_squared(b))
            .sum();
        let rms = (squares / now.len() as f32).sqrt();
        if rms.is_nan() || rms > max_miss {
            return None;
        }
        let carried = motion.apply(self.point);
        carried.is_finite().then_some(carried)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 9 × 9 grid of 1 cm squares in the xy plane, triangulated.
    fn grid() -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let n = 9u32;
        let positions = (0..n * n)
            .map(|k| Vec3::new((k % n) as f32 * 0.01, (k / n) as f32 * 0.01, 0.0))
            .collect();
        let mut triangles = Vec::new();
        for y in 0..n - 1 {
            for x in 0..n - 1 {
                let v = y * n + x;
                triangles.push([v, v + 1, v + n + 1]);
                triangles.push([v, v + n + 1, v + n]);
            }
        }
        (positions, triangles)
    }

    fn jitter(k: usize, frame: usize) -> Vec3 {
        let s = |m: usize| (((k * 31 + frame * 17 + m * 7) % 11) as f32 / 5.0 - 1.0) * 0.001;
        Vec3::new(s(0), s(1), s(2))
    }

    #[test]
    fn a_point_is_carried_by_its_neighbourhood_not_its_triangle() {
        let (rest, triangles) = grid();
        let adjacency = VertexAdjacency::new(rest.len(), &triangles);
        let noisy = |frame: usize, shift: Vec3| -> Vec<Vec3> {
            rest.iter()
                .enumerate()
                .map(|(k, &p)| p + shift + jitter(k, frame))
                .collect()
        };
        // Anchored on a jittered frame at the centre of the grid's middle triangle.
        let tri = triangles[triangles.len() / 2];
        let anchoring = noisy(0, Vec3::ZERO);
        let point = tri.iter().map(|&v| anchoring[v as usize]).sum::<Vec3>() / 3.0;
        let origin =
            AnchorOrigin::gather(TopologyKey(3), point, &tri, &anchoring, &adjacency, 1.75)
                .unwrap();
        assert!(origin.vertices.len() >= MIN_NEIGHBOURS);
        // Four frames later the grid moved 5 cm, with fresh jitter.
        let shift = Vec3::new(0.05, 0.0, 0.0);
        let later = noisy(4, shift);
        // The jitter is up to 1 mm a coordinate.
        let miss = AnchorOrigin::allowed_miss(0.001, 1.75);
        let carried = origin.carried(Some(TopologyKey(3)), &later, miss).unwrap();
        let riding = tri.iter().map(|&v| later[v as usize]).sum::<Vec3>() / 3.0;
        // Where the point was put, moved with the surface: riding its
        // triangle trades the anchoring frame's jitter of three vertices for
        // this frame's; the neighbourhood averages both out.
        let (carried_off, riding_off) = (
            carried.distance(point + shift),
            riding.distance(point + shift),
        );
        assert!(
            carried_off < 0.5 * riding_off,
            "carried {carried_off} riding {riding_off}"
        );
        // Another topology: nothing to say.
        assert_eq!(origin.carried(Some(TopologyKey(4)), &later, miss), None);
        // The same grid stretched by half about the point (skin over a
        // bending joint): its rigid motion would carry the point off.
        let stretched: Vec<Vec3> = later
            .iter()
            .map(|&p| carried + (p - carried) * Vec3::new(1.5, 1.0, 1.0))
            .collect();
        assert_eq!(origin.carried(Some(TopologyKey(3)), &stretched, miss), None);
    }

    #[test]
    fn the_allowed_miss_follows_the_noise_up_to_a_share_of_the_body() {
        let noise_only = 6f32.sqrt() * 0.0005;
        let miss = AnchorOrigin::allowed_miss(0.0005, 1.75);
        assert!((miss - RIGID_RESIDUAL * noise_only).abs() < 1e-7, "{miss}");
        assert_eq!(
            AnchorOrigin::allowed_miss(0.01, 1.75),
            MAX_RIGID_MISS * 1.75
        );
        assert_eq!(AnchorOrigin::allowed_miss(0.0, 1.75), 0.0);
    }
}
