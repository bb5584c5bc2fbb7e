//! The custom-stages example changes the output the way it says it does.

#[path = "../examples/custom_stages.rs"]
mod custom_stages;

use voltrack::io::FrameSource as _;
use voltrack::prelude::*;

#[test]
fn nearest_vertex_snap_puts_every_point_on_a_vertex() {
    let demo = custom_stages::demo();
    let custom = custom_stages::custom_tracker(&demo).unwrap().run().unwrap();
    let paper = custom_stages::paper_tracker(&demo).unwrap().run().unwrap();
    let mut source = demo.source();
    let mut off_vertex_in_paper = 0;
    let mut frame = 0;
    while let Some(mesh) = source.next_frame() {
        let mesh = mesh.unwrap();
        for (c, p) in custom.joints.iter().zip(&paper.joints) {
            for point in c.pairs[0][frame].positions {
                assert!(
                    mesh.positions.contains(&point),
                    "{} frame {frame}: {point} is not a vertex",
                    c.name
                );
            }
            for point in p.pairs[0][frame].positions {
                if !mesh.positions.contains(&point) {
                    off_vertex_in_paper += 1;
                }
            }
        }
        frame += 1;
    }
    assert_eq!(frame, demo.frames);
    // The published method's closest points lie inside triangles, not on vertices.
    assert!(off_vertex_in_paper > demo.frames, "{off_vertex_in_paper}");
}

#[test]
fn constant_velocity_projection_replaces_the_default() {
    let demo = custom_stages::demo();
    let mut tracker = custom_stages::custom_tracker(&demo).unwrap();
    tracker.run().unwrap();
    let world = tracker.pipeline_mut().world_mut();
    let pairs: Vec<PointPair> = world.query::<&PointPair>().iter(world).copied().collect();
    assert_eq!(pairs.len(), 3);
    for pair in pairs {
        for side in PairSide::BOTH {
            let p = pair.get(side);
            // Constant velocity: no acceleration term in the prediction.
            assert_eq!(p.projected, p.current + (p.current - p.previous));
            assert_ne!(p.acceleration(), glam::Vec3::ZERO);
        }
    }
}
