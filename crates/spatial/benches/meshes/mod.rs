//! The benchmark meshes (generated, the size of one capture frame) and query points.

use glam::{Vec3, vec3};
use parry3d::math::Vector;

pub struct Mesh {
    pub name: &'static str,
    pub positions: Vec<Vec3>,
    pub triangles: Vec<[u32; 3]>,
}

/// SplitMix64: deterministic points without a dependency.
pub struct Rng(pub u64);

impl Rng {
    pub fn next_f32(&mut self) -> f32 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// A UV sphere of 128 rings × 256 segments (32,514 vertices, 65,024
/// triangles) with each point moved by `shape(theta, phi)`.
pub fn uv_mesh(name: &'static str, shape: impl Fn(f32, f32) -> Vec3) -> Mesh {
    let (rings, segments) = (128u32, 256u32);
    let mut positions = vec![shape(0.0, 0.0), shape(std::f32::consts::PI, 0.0)];
    for ring in 1..rings {
        let theta = std::f32::consts::PI * ring as f32 / rings as f32;
        for seg in 0..segments {
            let phi = std::f32::consts::TAU * seg as f32 / segments as f32;
            positions.push(shape(theta, phi));
        }
    }
    let v = |ring: u32, seg: u32| 2 + (ring - 1) * segments + seg % segments;
    let mut triangles = Vec::new();
    for seg in 0..segments {
        triangles.push([0, v(1, seg), v(1, seg + 1)]);
        triangles.push([1, v(rings - 1, seg + 1), v(rings - 1, seg)]);
    }
    for ring in 1..rings - 1 {
        for seg in 0..segments {
            let (a, b, c, d) = (
                v(ring, seg),
                v(ring, seg + 1),
                v(ring + 1, seg),
                v(ring + 1, seg + 1),
            );
            triangles.push([a, c, d]);
            triangles.push([a, d, b]);
        }
    }
    Mesh {
        name,
        positions,
        triangles,
    }
}

pub fn meshes() -> Vec<Mesh> {
    let sphere = uv_mesh("deformed_sphere", |theta, phi| {
        let r = 0.9
            * (1.0 + 0.12 * (5.0 * phi).sin() * (3.0 * theta).sin() + 0.05 * (9.0 * theta).cos());
        r * vec3(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        )
    });
    // A limb: two lobes (upper and lower segment) joined by a waist, 0.5 m long.
    let limb = uv_mesh("two_lobe_limb", |theta, phi| {
        let lobes = 0.35 + 0.65 * (2.0 * theta).sin().powi(2);
        let r = 0.06 * lobes * (1.0 + 0.08 * (3.0 * phi).cos());
        vec3(
            r * theta.sin() * phi.cos(),
            r * theta.sin() * phi.sin(),
            0.25 * theta.cos(),
        )
    });
    vec![sphere, limb]
}

pub fn bounds(positions: &[Vec3]) -> (Vec3, Vec3) {
    positions
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        })
}

/// Points 1 % of the bounding-box diagonal off random surface points (either side).
pub fn near_points(mesh: &Mesh, rng: &mut Rng, count: usize) -> Vec<Vec3> {
    let (lo, hi) = bounds(&mesh.positions);
    let offset = 0.01 * (hi - lo).length();
    (0..count)
        .map(|_| {
            let t = ((rng.next_f32() * mesh.triangles.len() as f32) as usize)
                .min(mesh.triangles.len() - 1);
            let [a, b, c] = mesh.triangles[t].map(|v| mesh.positions[v as usize]);
            let (mut u, mut v) = (rng.next_f32(), rng.next_f32());
            if u + v > 1.0 {
                (u, v) = (1.0 - u, 1.0 - v);
            }
            let normal = (b - a).cross(c - a).normalize_or_zero();
            let side = if rng.next_f32() < 0.5 { -1.0 } else { 1.0 };
            a + (b - a) * u + (c - a) * v + normal * offset * side
        })
        .collect()
}

/// Points uniform in the bounding box (a joint centre deep inside the body).
pub fn bbox_points(mesh: &Mesh, rng: &mut Rng, count: usize) -> Vec<Vec3> {
    let (lo, hi) = bounds(&mesh.positions);
    (0..count)
        .map(|_| lo + (hi - lo) * vec3(rng.next_f32(), rng.next_f32(), rng.next_f32()))
        .collect()
}

/// The same triangles after a smooth non-rigid motion of about 1.5 % of the diagonal.
pub fn deformed(mesh: &Mesh) -> Vec<Vec3> {
    let (lo, hi) = bounds(&mesh.positions);
    let amplitude = 0.015 * (hi - lo).length();
    let k = 6.0 / (hi - lo).max_element();
    mesh.positions
        .iter()
        .map(|&p| p + amplitude * vec3((k * p.y).sin(), (k * p.z).cos(), (k * p.x).sin()))
        .collect()
}

pub fn to_parry(positions: &[Vec3]) -> Vec<Vector> {
    positions
        .iter()
        .map(|p| Vector::new(p.x, p.y, p.z))
        .collect()
}
