//! The Keyframe stage: every joint and every tracked point, every frame,
//! in memory or, with a [`KeyframeSpill`] in the world, to a file.

use bevy_ecs::prelude::*;
use voltrack_core::{
    JointKeyframe, JointLocator, Keyframes, PairKeyframe, PairKeyframes, PairOf, Pipeline,
    PointPair, SequenceClock, TrackPlugin, TrackSystems,
};

use crate::KeyframeSpill;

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
            positions: [pair.a.reported_position(), pair.b.reported_position()],
            snap_distances: [pair.a.snap_distance, pair.b.snap_distance],
            confidences: [pair.a.reported_confidence(), pair.b.reported_confidence()],
            flagged: [pair.a.flagged, pair.b.flagged],
        });
    }
}

/// Appends the current frame to the [`KeyframeSpill`] file.
pub fn spill_keyframes(
    clock: Res<SequenceClock>,
    mut spill: ResMut<KeyframeSpill>,
    joints: Query<(Entity, &JointLocator)>,
    pairs: Query<(Entity, &PointPair, &PairOf)>,
) -> Result {
    let Some(frame) = clock.frame else {
        return Ok(());
    };
    spill.record(frame, clock.time_s, &joints, &pairs)?;
    Ok(())
}

/// Adds [`record_keyframes`] to [`TrackSystems::Keyframe`], or
/// [`spill_keyframes`] when the world holds a [`KeyframeSpill`].
#[derive(Debug, Default, Clone, Copy)]
pub struct KeyframePlugin;

impl TrackPlugin for KeyframePlugin {
    fn build(&self, pipeline: &mut Pipeline) {
        pipeline.add_systems(
            (
                record_keyframes.run_if(not(resource_exists::<KeyframeSpill>)),
                spill_keyframes.run_if(resource_exists::<KeyframeSpill>),
            )
                .in_set(TrackSystems::Keyframe),
        );
    }
}
