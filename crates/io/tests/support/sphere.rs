//! The decoding benches' frame: a rippling UV sphere of about 32,500
//! vertices and 65,000 triangles, the size of one volumetric-capture frame.

use glam::Vec3;

/// Rings from pole to pole.
pub const STACKS: u32 = 128;
/// Vertices around each ring (the benches alternate this and one more).
pub const SLICES: u32 = 256;

/// A UV sphere with pole fans: `(STACKS - 1) * slices + 2` vertices and
/// `2 * slices * (STACKS - 1)` triangles.
pub fn sphere_triangles(slices: u32) -> Vec<[u32; 3]> {
    let ring = |s: u32, j: u32| 1 + (s - 1) * slices + j % slices;
    let south = 1 + (STACKS - 1) * slices;
    let mut tris = Vec::new();
    for j in 0..slices {
        tris.push([0, ring(1, j), ring(1, j + 1)]);
        tris.push([south, ring(STACKS - 1, j + 1), ring(STACKS - 1, j)]);
    }
    for s in 1..STACKS - 1 {
        for j in 0..slices {
            let (a, b, c, d) = (
                ring(s, j),
                ring(s, j + 1),
                ring(s + 1, j),
                ring(s + 1, j + 1),
            );
            tris.push([a, c, b]);
            tris.push([b, c, d]);
        }
    }
    tris
}

/// The sphere at frame `f`: its radius ripples with latitude, longitude and time.
pub fn sphere_positions(f: usize, slices: u32) -> Vec<Vec3> {
    let t = f as f32 * 0.1;
    let point = |theta: f32, phi: f32| {
        let r = 1.0 + 0.05 * (3.0 * theta + t).sin() * (2.0 * phi - t).cos();
        r * Vec3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        )
    };
    let mut p = vec![point(0.0, 0.0)];
    for s in 1..STACKS {
        let theta = std::f32::consts::PI * s as f32 / STACKS as f32;
        for j in 0..slices {
            p.push(point(
                theta,
                std::f32::consts::TAU * j as f32 / slices as f32,
            ));
        }
    }
    p.push(point(std::f32::consts::PI, 0.0));
    p
}
