//! "Suggest": a calibration pair from one click, with the chord method of
//! `voltrack calibrate`.
//!
//! The click lands on the limb's surface; the camera ray carries on through
//! the limb and leaves it on the far side, and the middle of that chord is
//! taken as a point inside the limb, near its axis. The bone's direction
//! comes from the joint's parent or child when the page knows where it is,
//! and otherwise from the limb around the click (the main axis of the
//! vertices near it). [`PairSurface::find_pair`] then finds the shortest,
//! most balanced chord across that bone through the inner point.

use glam::{Mat3, Vec3};
use serde::{Deserialize, Serialize};
use voltrack_core::MeshFrame;
use voltrack_spatial::TriangleBvh;
use voltrack_synth::calibrate::{JointCentre, PairSurface};

use crate::ViewError;

/// What the page sends.
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SuggestRequest {
    /// The frame picked on (0 or 1).
    pub frame: usize,
    /// The clicked surface point.
    pub point: [f32; 3],
    /// The camera ray's direction at the click (into the surface).
    pub direction: [f32; 3],
    /// Where the joint's parent or child is, when known.
    #[serde(default)]
    pub neighbour: Option<[f32; 3]>,
}

/// The pair found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Suggestion {
    /// Vertex of point `a`.
    pub a: u32,
    /// Vertex of point `b`.
    pub b: u32,
    /// The inner point the chord was cast through.
    pub inner: [f32; 3],
}

fn suggest_error(message: impl Into<String>) -> ViewError {
    ViewError::Suggest(message.into())
}

/// The main axis (unit) of `points` about their mean, by power iteration.
fn main_axis(points: &[Vec3]) -> Option<Vec3> {
    if points.len() < 3 {
        return None;
    }
    let mean = points.iter().copied().sum::<Vec3>() / points.len() as f32;
    let mut cov = Mat3::ZERO;
    for p in points {
        let d = *p - mean;
        cov += Mat3::from_cols(d * d.x, d * d.y, d * d.z);
    }
    let mut axis = Vec3::new(0.577, 0.578, 0.576);
    for _ in 0..50 {
        axis = (cov * axis).try_normalize()?;
    }
    Some(axis)
}

/// Runs the chord method for one click on `mesh`.
pub fn suggest_pair(mesh: &MeshFrame, request: &SuggestRequest) -> Result<Suggestion, ViewError> {
    let point = Vec3::from(request.point);
    let direction = Vec3::from(request.direction)
        .try_normalize()
        .ok_or_else(|| suggest_error("the ray direction is zero or not finite"))?;
    if !point.is_finite() {
        return Err(suggest_error("the clicked point is not finite"));
    }
    let bvh = TriangleBvh::build(&mesh.positions, &mesh.triangles)
        .map_err(|e| suggest_error(format!("frame {}: {e}", mesh.frame_index)))?;
    let (lo, hi) = mesh.positions.iter().fold(
        (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY)),
        |(lo, hi), p| (lo.min(*p), hi.max(*p)),
    );
    let size = (hi - lo).length();
    // Start just past the clicked surface so the ray does not hit it again.
    let start = point + direction * (size * 1e-5);
    let exit = bvh.cast_ray(start, direction, size).ok_or_else(|| {
        suggest_error("the click's ray does not come out of the surface again; click on a limb")
    })?;
    let far = start + direction * exit.t;
    let inner = (point + far) * 0.5;
    let half_chord = point.distance(far) * 0.5;
    let axis = match request.neighbour.map(Vec3::from) {
        Some(n) if n.is_finite() && n.distance(inner) > half_chord * 0.5 => (inner - n).normalize(),
        _ => {
            let radius = 2.5 * half_chord;
            let near: Vec<Vec3> = mesh
                .positions
                .iter()
                .copied()
                .filter(|p| p.distance(inner) < radius)
                .collect();
            main_axis(&near).ok_or_else(|| {
                suggest_error("too few vertices around the click to find the limb's axis")
            })?
        }
    };
    // `find_pair` takes the bone from the parent's position and casts no
    // further than the bone's length: stand a parent well outside the limb.
    let reach = 4.0 * half_chord.max(size * 1e-3);
    let centres = [
        JointCentre {
            name: "joint".into(),
            position: inner.into(),
            parent: Some("along the bone".into()),
        },
        JointCentre {
            name: "along the bone".into(),
            position: (inner - axis * reach).into(),
            parent: None,
        },
    ];
    let surface = PairSurface::new(&mesh.positions, &mesh.triangles)
        .map_err(|e| suggest_error(e.to_string()))?;
    let pair = surface
        .find_pair(&centres, &centres[0])
        .map_err(|e| suggest_error(e.to_string()))?;
    Ok(Suggestion {
        a: pair.a,
        b: pair.b,
        inner: inner.into(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use voltrack_io::demo::DemoLimb;

    #[test]
    fn a_click_on_the_demo_elbow_gives_a_pair_around_the_elbow() {
        let demo = DemoLimb {
            triangles: 3_000,
            ..DemoLimb::default()
        };
        let mesh = demo.frame(0);
        let elbow = demo.joint_position("elbow", 0).unwrap();
        // Looking at the elbow from 1 m away along -z: the first surface hit is the click.
        let eye = elbow + Vec3::Z;
        let bvh = TriangleBvh::build(&mesh.positions, &mesh.triangles).unwrap();
        let hit = bvh.cast_ray(eye, -Vec3::Z, 2.0).unwrap();
        let request = SuggestRequest {
            frame: 0,
            point: (eye - Vec3::Z * hit.t).into(),
            direction: [0.0, 0.0, -1.0],
            neighbour: None,
        };
        let s = suggest_pair(&mesh, &request).unwrap();
        assert_ne!(s.a, s.b);
        let mid = (mesh.positions[s.a as usize] + mesh.positions[s.b as usize]) * 0.5;
        assert!(
            mid.distance(elbow) < 0.03,
            "midpoint {} m from the elbow",
            mid.distance(elbow)
        );
        // With the shoulder given, the same.
        let shoulder = demo.joint_position("shoulder", 0).unwrap();
        let with_parent = SuggestRequest {
            neighbour: Some(shoulder.into()),
            ..request.clone()
        };
        let s = suggest_pair(&mesh, &with_parent).unwrap();
        let mid = (mesh.positions[s.a as usize] + mesh.positions[s.b as usize]) * 0.5;
        assert!(mid.distance(elbow) < 0.03, "{}", mid.distance(elbow));
        // A ray that misses the limb is refused with a reason.
        let miss = SuggestRequest {
            direction: [0.0, 0.0, 1.0],
            ..request
        };
        let e = suggest_pair(&mesh, &miss).unwrap_err().to_string();
        assert!(e.contains("click on a limb"), "{e}");
    }
}
