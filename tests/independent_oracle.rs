//! An independent implementation of the published rules, with parry3d (f64)
//! as the closest-point oracle, agrees with voltrack's `joints.csv`.
//!
//! Both keep points in f32, the meshes' precision. The predictor's tangential
//! error recurrence has a double root at 1, so it amplifies any rounding
//! difference from frame to frame: closest points are computed in f64 on both
//! sides, so the two implementations agree to far below the 1e-5 tolerance.

use glam::Vec3;
use parry3d_f64::math::Vector;
use parry3d_f64::query::PointQuery as _;
use parry3d_f64::shape::TriMesh;
use voltrack::export::joints_csv;
use voltrack::io::demo::DemoLimb;
use voltrack::io::{AnchorSpec, FrameSource as _};
use voltrack::prelude::*;

fn to_parry(p: Vec3) -> Vector {
    Vector::new(f64::from(p.x), f64::from(p.y), f64::from(p.z))
}

fn closest(mesh: &TriMesh, p: Vec3) -> Vec3 {
    let q = mesh.project_local_point(to_parry(p), false).point;
    Vec3::new(q.x as f32, q.y as f32, q.z as f32)
}

/// The rules of the paper, written from its description: c0 = calibration
/// vertices; c1 = the same vertices (frame 1 keeps frame 0's topology here);
/// then p(t+1) = c + v + a/2 and c(t) = closest point of mesh t to p(t).
fn reference_joints(demo: &DemoLimb) -> Vec<Vec<Vec3>> {
    let calibration = demo.calibration();
    let mut source = demo.source();
    let frames: Vec<MeshFrame> = std::iter::from_fn(|| source.next_frame())
        .map(Result::unwrap)
        .collect();
    assert_eq!(frames[0].topology, frames[1].topology);
    let mut joints = vec![Vec::new(); frames.len()];
    for joint in &calibration.joints {
        let mut sides = Vec::new();
        for spec in [joint.a, joint.b] {
            let AnchorSpec::Vertex(v) = spec else {
                panic!("the demo calibrates with vertices")
            };
            let mut c = vec![
                frames[0].positions[v as usize],
                frames[1].positions[v as usize],
            ];
            let mut v_prev = c[1] - c[0];
            let mut a_prev = Vec3::ZERO;
            for frame in &frames[2..] {
                let last = *c.last().unwrap();
                let p = last + v_prev + a_prev * 0.5;
                let mesh = TriMesh::new(
                    frame.positions.iter().map(|&q| to_parry(q)).collect(),
                    frame.triangles.clone(),
                )
                .unwrap();
                let now = closest(&mesh, p);
                let v = now - last;
                a_prev = v - v_prev;
                v_prev = v;
                c.push(now);
            }
            sides.push(c);
        }
        for (t, slot) in joints.iter_mut().enumerate() {
            slot.push((sides[0][t] + sides[1][t]) * 0.5);
        }
    }
    joints
}

#[test]
fn joints_csv_matches_an_independent_implementation() {
    let demo = DemoLimb {
        frames: 150,
        triangles: 3_000,
        remesh_every: 4,
        ..DemoLimb::default()
    };
    let run = TrackerBuilder::new(demo.source(), demo.calibration())
        .method(Method::Paper)
        .build()
        .unwrap()
        .run()
        .unwrap();
    let csv = joints_csv(&run);
    let reference = reference_joints(&demo);
    let size = demo.frame(0).bounding_diagonal();
    let names: Vec<String> = demo
        .calibration()
        .joints
        .into_iter()
        .map(|j| j.name)
        .collect();
    let mut rows = 0;
    let mut worst = 0.0f32;
    for line in csv.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        let frame: usize = f[0].parse().unwrap();
        let joint = names.iter().position(|n| n == f[2]).unwrap();
        let p = Vec3::new(
            f[3].parse().unwrap(),
            f[4].parse().unwrap(),
            f[5].parse().unwrap(),
        );
        let d = p.distance(reference[frame][joint]) / size;
        worst = worst.max(d);
        rows += 1;
    }
    assert_eq!(rows, demo.frames * names.len());
    assert!(worst < 1e-5, "largest difference {worst} of the mesh size");
}
