//! The published method against values computed by hand, on a plane that
//! rises and slides, with and without topology changes.

use glam::Vec3;
use voltrack::io::{AnchorSpec, Calibration, JointCalibration, MemorySource};
use voltrack::prelude::*;

/// A 20 × 20 square at height `z`, shifted by `dx`; `split` picks one of two
/// connectivities (two triangles, or four around a centre vertex).
fn plane(z: f32, dx: f32, split: bool) -> MeshFrame {
    let corners = [(-10.0, -10.0), (10.0, -10.0), (10.0, 10.0), (-10.0, 10.0)];
    let mut positions: Vec<Vec3> = corners
        .iter()
        .map(|&(x, y)| Vec3::new(x + dx, y, z))
        .collect();
    let triangles = if split {
        positions.push(Vec3::new(dx, 0.0, z));
        vec![[0, 1, 4], [1, 2, 4], [2, 3, 4], [3, 0, 4]]
    } else {
        vec![[0, 1, 2], [0, 2, 3]]
    };
    MeshFrame {
        positions,
        triangles,
        ..MeshFrame::default()
    }
}

fn calibration(frame1: Vec<JointCalibration>) -> Calibration {
    Calibration {
        joints: vec![JointCalibration::new(
            "knee",
            AnchorSpec::Point(1.0, 2.0, 5.0),
            AnchorSpec::Point(-3.0, -1.0, -2.0),
        )],
        frame1,
    }
}

fn track(frames: Vec<MeshFrame>, calibration: Calibration) -> Trajectories {
    TrackerBuilder::new(MemorySource::new(frames, 10.0), calibration)
        .method(Method::Paper)
        .prefetch(false)
        .build()
        .unwrap()
        .run()
        .unwrap()
}

fn points(run: &Trajectories) -> Vec<[Vec3; 2]> {
    run.joints[0].pairs[0].iter().map(|k| k.positions).collect()
}

#[test]
fn same_topology_on_frame_one_carries_the_surface_point() {
    // Frames 0 and 1 share a topology, frame 2 is rebuilt, frame 3 keeps it.
    let frames = vec![
        plane(0.0, 0.0, false),
        plane(1.0, 0.5, false),
        plane(3.0, 1.5, true),
        plane(6.0, 2.0, true),
    ];
    let run = track(frames, calibration(vec![]));
    let p = points(&run);
    // a: c0 = (1,2,0); frame 1 moves the surface by (0.5,0,1), so c1 = (1.5,2,1);
    // v1 = (0.5,0,1), a1 = 0, p2 = (2,2,2) -> c2 = (2,2,3); v2 = (0.5,0,2),
    // a2 = (0,0,1), p3 = (2,2,3) + (0.5,0,2) + (0,0,0.5) = (2.5,2,5.5) -> c3 = (2.5,2,6).
    let a = [
        Vec3::new(1.0, 2.0, 0.0),
        Vec3::new(1.5, 2.0, 1.0),
        Vec3::new(2.0, 2.0, 3.0),
        Vec3::new(2.5, 2.0, 6.0),
    ];
    let b = [
        Vec3::new(-3.0, -1.0, 0.0),
        Vec3::new(-2.5, -1.0, 1.0),
        Vec3::new(-2.0, -1.0, 3.0),
        Vec3::new(-1.5, -1.0, 6.0),
    ];
    for t in 0..4 {
        assert!(p[t][0].abs_diff_eq(a[t], 1e-5), "a at {t}: {}", p[t][0]);
        assert!(p[t][1].abs_diff_eq(b[t], 1e-5), "b at {t}: {}", p[t][1]);
        let joint = run.joints[0].keyframes[t].position;
        assert!(joint.abs_diff_eq((a[t] + b[t]) * 0.5, 1e-5), "joint at {t}");
    }
    let snaps: Vec<[f32; 2]> = run.joints[0].pairs[0]
        .iter()
        .map(|k| k.snap_distances)
        .collect();
    // Frame 0 snaps (1,2,5) down 5 and (-3,-1,-2) up 2; frame 2 misses by 1, frame 3 by 0.5.
    assert_eq!(snaps, vec![[5.0, 2.0], [0.0, 0.0], [1.0, 1.0], [0.5, 0.5]]);
    assert_eq!(run.joints[0].keyframes[3].time_s, 0.3);
}

#[test]
fn new_topology_on_frame_one_uses_the_frame1_entries() {
    let frames = vec![
        plane(0.0, 0.0, false),
        plane(1.0, 0.5, true),
        plane(3.0, 1.0, true),
    ];
    let frame1 = vec![JointCalibration::new(
        "knee",
        AnchorSpec::Point(2.0, 2.0, 0.0),
        AnchorSpec::Vertex(4),
    )];
    let p = points(&track(frames, calibration(frame1)));
    // a: c0 = (1,2,0), c1 = (2,2,1) from frame1; v1 = (1,0,1), p2 = (3,2,2) -> (3,2,3).
    assert!(p[1][0].abs_diff_eq(Vec3::new(2.0, 2.0, 1.0), 1e-6));
    assert!(p[2][0].abs_diff_eq(Vec3::new(3.0, 2.0, 3.0), 1e-6));
    // b: c0 = (-3,-1,0), c1 = vertex 4 = (0.5,0,1); v1 = (3.5,1,1), p2 = (4,1,2) -> (4,1,3).
    assert!(p[1][1].abs_diff_eq(Vec3::new(0.5, 0.0, 1.0), 1e-6));
    assert!(p[2][1].abs_diff_eq(Vec3::new(4.0, 1.0, 3.0), 1e-6));
}

#[test]
fn new_topology_on_frame_one_without_entries_snaps_from_frame_zero() {
    let frames = vec![
        plane(0.0, 0.0, false),
        plane(1.0, 0.5, true),
        plane(3.0, 1.0, true),
    ];
    let p = points(&track(frames, calibration(vec![])));
    // a: c1 = closest to c0 = (1,2,1); v1 = (0,0,1), p2 = (1,2,2) -> (1,2,3).
    assert!(p[1][0].abs_diff_eq(Vec3::new(1.0, 2.0, 1.0), 1e-6));
    assert!(p[2][0].abs_diff_eq(Vec3::new(1.0, 2.0, 3.0), 1e-6));
}

#[test]
fn a_vertex_anchor_out_of_range_names_the_joint_and_frame() {
    let frames = vec![plane(0.0, 0.0, false), plane(1.0, 0.0, false)];
    let mut c = calibration(vec![]);
    c.joints[0].b = AnchorSpec::Vertex(99);
    let err = TrackerBuilder::new(MemorySource::new(frames, 10.0), c)
        .method(Method::Paper)
        .build()
        .unwrap()
        .run()
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("joint `knee` point b: Vertex(99) is out of range: frame 0 has 4 vertices"),
        "{err}"
    );
}
