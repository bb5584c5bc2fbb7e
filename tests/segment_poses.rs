//! Segment poses from marker clusters, end to end on the demo arm: the
//! rotations the default method reports are the segments' true rotations,
//! through rebuilds and vertex noise that make a single pair's axis wobble;
//! and the pair points it writes out are blended with the pose-space models
//! the points learnt over the first seconds.

use glam::{Quat, Vec3};
use voltrack::io::MemorySource;
use voltrack::io::demo::DemoLimb;
use voltrack::prelude::*;

fn angle_deg(a: Quat, b: Quat) -> f32 {
    (a * b.inverse())
        .normalize()
        .angle_between(Quat::IDENTITY)
        .to_degrees()
}

/// A reproducible jitter of up to ±`amplitude` per axis, vertex and frame (SplitMix64).
fn jitter(frame: usize, vertex: usize, amplitude: f32) -> Vec3 {
    let h = |k: u64| {
        let mut z =
            ((frame as u64) << 40 ^ (vertex as u64) << 2 ^ k).wrapping_add(0x9E37_79B9_7F4A_7C15);
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^= z >> 31;
        (z >> 40) as f32 / (1u64 << 23) as f32 - 1.0
    };
    Vec3::new(h(0), h(1), h(2)) * amplitude
}

#[test]
fn the_default_method_reports_each_segments_true_rotation_across_rebuilds() {
    let demo = DemoLimb {
        frames: 40,
        triangles: 6_000,
        remesh_every: 5,
        ..DemoLimb::default()
    };
    let frames: Vec<MeshFrame> = (0..demo.frames)
        .map(|f| {
            let mut frame = demo.frame(f);
            for (v, p) in frame.positions.iter_mut().enumerate() {
                *p += jitter(f, v, 0.0015);
            }
            frame
        })
        .collect();
    let mut tracker = TrackerBuilder::new(MemorySource::new(frames, demo.fps), demo.calibration())
        .build()
        .unwrap();
    let run = tracker.run().unwrap();
    for joint in ["shoulder", "elbow"] {
        let trajectory = run.joints.iter().find(|j| j.name == joint).unwrap();
        let mut worst = 0.0f32;
        for k in &trajectory.keyframes {
            let tracked = k
                .rotation
                .expect("the default method tracks segment rotations");
            let truth = demo.segment_rotation(joint, k.frame).unwrap();
            worst = worst.max(angle_deg(tracked, truth));
        }
        // The arm swings through tens of degrees and is rebuilt 7 times; a
        // pair's axis alone is several times further off.
        assert!(worst < 2.0, "{joint}: worst rotation error {worst}°");
    }
}

#[test]
fn the_default_method_writes_pair_points_blended_with_their_pose_space_models() {
    use bevy_ecs::entity::Entity;
    use voltrack::track::segments::point_model::{LEARN_SECONDS, PointModels};
    let demo = DemoLimb {
        frames: 90,
        triangles: 6_000,
        remesh_every: 5,
        ..DemoLimb::default()
    };
    let frames: Vec<MeshFrame> = (0..demo.frames).map(|f| demo.frame(f)).collect();
    let mut tracker = TrackerBuilder::new(MemorySource::new(frames, demo.fps), demo.calibration())
        .build()
        .unwrap();
    let run = tracker.run().unwrap();
    let world = tracker.pipeline_mut().world_mut();
    let names: Vec<(Entity, String)> = world
        .query::<(Entity, &JointLocator)>()
        .iter(world)
        .map(|(e, j)| (e, j.name.clone()))
        .collect();
    let pairs: Vec<(Entity, PointPair, String)> = world
        .query::<(Entity, &PointPair, &PairOf)>()
        .iter(world)
        .map(|(e, p, of)| {
            let name = names.iter().find(|(j, _)| *j == of.0).unwrap().1.clone();
            (e, *p, name)
        })
        .collect();
    let models = world.resource::<PointModels>();
    let learning_frames = (LEARN_SECONDS * demo.fps) as usize + 1;
    let mut refined = 0;
    for (entity, pair, name) in &pairs {
        let trajectory = run.joints.iter().find(|j| &j.name == name).unwrap();
        let written = trajectory.pairs[0].last().unwrap().positions;
        assert_eq!(
            written,
            [pair.a.reported_position(), pair.b.reported_position()],
            "{name}: the outputs write the refined points"
        );
        if name == "elbow" {
            // A parent and poses on both sides: each point learnt on the
            // frames of the first two seconds (none is flagged on this clean
            // arm, and frame 0 has no trunk or parent motion to learn from).
            for side in PairSide::BOTH {
                let learnt = models.learnt_frames(*entity, side);
                assert!(
                    learnt + 2 >= learning_frames && learnt <= learning_frames,
                    "{name} {side:?}: {learnt} learning frames of {learning_frames}"
                );
            }
        }
        refined += [pair.a, pair.b]
            .iter()
            .filter(|p| p.refined.is_some_and(|r| r != p.current))
            .count();
    }
    assert!(
        refined > 0,
        "no pair point was written refined on the last frame"
    );
}
