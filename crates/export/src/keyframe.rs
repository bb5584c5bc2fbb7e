//! The Keyframe stage: every joint and every tracked point, every frame.

use bevy_ecs::prelude::*;
use voltrack_core::{
    JointKeyframe, JointLocator, Keyframes, PairKeyframe, PairKeyframes, Pipeline, PointPair,
    SequenceClock, TrackPlugin, TrackSystems,
};

/// Appends the current frame to every joint's [`Keyframes`] and every pair's [`PairKeyframes`].
pub fn record_keyframes(
    clock: Res<SequenceClock>,
    mut joints: Query<(&JointLocator, &mut Keyframes)>,
    mut pairs: Query<(&PointPair, &mut PairKeyframes)>,
) {
    let Some(frame) = clock.frame else { return };
    for (joint, mut keys) in &mut joints {
        keys.0.push(JointKeyframe {
            frame,
            time_s: clock.time_s,
            position: joint.position,
            confidence: joint.confidence,
            flagged: joint.flagged,
            rotation: joint.rotation,
        });
    }
    for (pair, mut keys) in &mut pairs {
        keys.0.push(PairKeyframe {
            frame,
            time_s: clock.time_s,
            positions: [pair.a.current, pair.b.current],
            snap_distances: [pair.a.snap_distance, pair.b.snap_distance],
            confidences: [pair.a.confidence, pair.b.confidence],
            flagged: [pair.a.flagged, pair.b.flagged],
        });
    }
}

/// Adds [`record_keyframes`] to [`TrackSystems::Keyframe`].
#[derive(Debug, Default, Clone, Copy)]
pub struct KeyframePlugin;

impl TrackPlugin for KeyframePlugin {
    fn build(&self, pipeline: &mut Pipeline) {
        pipeline.add_systems(record_keyframes.in_set(TrackSystems::Keyframe));
    }
}
