//! Meshes for unit tests: open tubes along y, as rings × sectors quads.

use glam::Vec3;
use voltrack_core::{MeshFrame, TopologyKey};

/// A tube from y = `y0` to `y1`: ring `r` at height y, sector `s` at angle
/// `phase + 2π s / sectors`, placed by `at(y, angle)`.
pub fn tube(
    rings: usize,
    sectors: usize,
    phase: f32,
    (y0, y1): (f32, f32),
    at: impl Fn(f32, f32) -> Vec3,
    origin: &str,
) -> MeshFrame {
    let mut positions = Vec::new();
    for r in 0..=rings {
        let y = y0 + (y1 - y0) * r as f32 / rings as f32;
        for s in 0..sectors {
            positions.push(at(
                y,
                phase + std::f32::consts::TAU * s as f32 / sectors as f32,
            ));
        }
    }
    let index = |r: usize, s: usize| (r * sectors + s % sectors) as u32;
    let mut triangles = Vec::new();
    for r in 0..rings {
        for s in 0..sectors {
            triangles.push([index(r, s), index(r + 1, s + 1), index(r, s + 1)]);
            triangles.push([index(r, s), index(r + 1, s), index(r + 1, s + 1)]);
        }
    }
    MeshFrame {
        positions,
        triangles,
        topology: TopologyKey(rings as u64),
        frame_index: 0,
        time_s: 0.0,
        origin: origin.into(),
    }
}
