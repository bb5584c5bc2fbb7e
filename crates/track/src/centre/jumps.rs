//! A point that jumps against its joint: the jump confidence.
//!
//! A tracked point's offset from its joint's centre turns with the joint's
//! segment and changes by a few millimetres a frame as the skin moves. A
//! registration that lands on the wrong surface at a rebuild (across a
//! fold, inside an elbow) moves the point against its joint in one frame,
//! and the fit that put it there can be excellent. So on each frame whose
//! mesh was rebuilt (only a transfer can jump: in between, points ride
//! their triangles), the offset is predicted from the frame before, turned
//! by the joint's rotation since, and also by its parent's (a pair straddles
//! the joint: a point on the parent's side turns with the parent, and on a
//! fast flexion the two differ by far more than the tolerance); what it moved
//! beyond [`JUMP_TOLERANCE`] of body size under the better of the two is
//! summed as a vector (turning with the joint): a jump away and the
//! correction back cancel. The sum's length lowers the point's jump
//! confidence, by the drift confidence's scale (0.6 % of body size halves
//! it, [`ConfidenceScale::unseen_drift`]). Positions are not changed.
//!
//! This runs after [`offset_centroid`](super::offset_centroid), whose centre it
//! measures against, so a joint's confidence takes its points' jump
//! confidence of the frame before.

use std::collections::HashMap;

use bevy_ecs::prelude::*;
use glam::{Quat, Vec3};
use voltrack_core::{
    JointLocator, JointPairs, PairSide, ParentJoint, PointPair, SequenceClock, TopologyChanged,
    TrackSettings,
};

use crate::anchored::{BodySize, ConfidenceScale, falloff};

/// A frame's change of a point's offset from its joint, as a share of body
/// size, that counts as a jump (7 mm at 1.75 m).
pub const JUMP_TOLERANCE: f32 = 0.004;

/// What a point keeps between frames.
#[derive(Debug, Clone, Copy)]
pub struct JumpState {
    /// Its offset from its joint's centre on the last frame.
    offset: Vec3,
    /// Its joint's rotation on the last frame, and its parent's.
    rotation: Quat,
    parent_rotation: Quat,
    /// The jumps so far, summed and turned with the joint.
    jumped: Vec3,
}

/// Lowers each pair point's jump confidence as it jumps against its joint.
pub fn jump_confidence(
    clock: Res<SequenceClock>,
    settings: Res<TrackSettings>,
    body: Option<Res<BodySize>>,
    mut kept: Local<HashMap<(Entity, PairSide), JumpState>>,
    mut rebuilt: MessageReader<TopologyChanged>,
    joints: Query<(&JointLocator, &JointPairs, Option<&ParentJoint>)>,
    locators: Query<&JointLocator>,
    mut pairs: Query<&mut PointPair>,
) {
    let Some(body) = body.as_deref().copied().filter(|b| b.0 > 0.0) else {
        return;
    };
    if clock.frames_loaded <= 1 {
        kept.clear();
    }
    let halving = ConfidenceScale::for_body(body.0).unseen_drift;
    let rebuilt = rebuilt.read().count() > 0;
    for (joint, members, parent) in &joints {
        let rotation = joint.rotation.unwrap_or(Quat::IDENTITY);
        let parent_rotation = parent
            .and_then(|p| locators.get(p.0).ok())
            .and_then(|p| p.rotation)
            .unwrap_or(rotation);
        for &entity in members.pairs() {
            let Ok(mut pair) = pairs.get_mut(entity) else {
                continue;
            };
            for side in [PairSide::A, PairSide::B] {
                let point = pair.get_mut(side);
                let offset = point.current - joint.position;
                let entry = kept.entry((entity, side)).or_insert(JumpState {
                    offset,
                    rotation,
                    parent_rotation,
                    jumped: Vec3::ZERO,
                });
                let turn = rotation * entry.rotation.inverse();
                let parent_turn = parent_rotation * entry.parent_rotation.inverse();
                let moved = offset - turn * entry.offset;
                let moved_with_parent = offset - parent_turn * entry.offset;
                let moved = if moved_with_parent.length() < moved.length() {
                    moved_with_parent
                } else {
                    moved
                };
                let mut jumped = turn * entry.jumped;
                if rebuilt && moved.length() > JUMP_TOLERANCE * body.0 {
                    jumped += moved;
                }
                *entry = JumpState {
                    offset,
                    rotation,
                    parent_rotation,
                    jumped,
                };
                point.jump_confidence = falloff(jumped.length() / halving);
                point.flagged = point.reported_confidence() < settings.confidence_threshold;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use bevy_ecs::message::Messages;
    use bevy_ecs::schedule::Schedule;
    use voltrack_core::{PairOf, TopologyKey, TrackedPoint};

    use super::*;

    struct Joint {
        world: World,
        schedule: Schedule,
        joint: Entity,
        pair: Entity,
        frame: usize,
    }

    impl Joint {
        /// A joint at the origin with a pair 5 cm either side, on a 1.75 m body.
        fn new() -> Self {
            let mut world = World::new();
            world.init_resource::<Messages<TopologyChanged>>();
            world.insert_resource(TrackSettings::default());
            world.insert_resource(SequenceClock::default());
            world.insert_resource(BodySize(1.75));
            let mut locator = JointLocator::new("elbow", 0);
            locator.rotation = Some(Quat::IDENTITY);
            let joint = world.spawn(locator).id();
            let at = |x: f32| TrackedPoint {
                current: Vec3::new(x, 0.0, 0.0),
                ..TrackedPoint::default()
            };
            let pair = world
                .spawn((
                    PointPair {
                        a: at(0.05),
                        b: at(-0.05),
                    },
                    PairOf(joint),
                ))
                .id();
            let mut schedule = Schedule::default();
            schedule.add_systems(jump_confidence);
            Self {
                world,
                schedule,
                joint,
                pair,
                frame: 0,
            }
        }

        /// One frame: the joint turned by `turn` and the points moved to
        /// `a` and `b`; `rebuilt` when the mesh is new. The confidences of a and b.
        fn step(&mut self, turn: Quat, a: Vec3, b: Vec3, rebuilt: bool) -> [f32; 2] {
            self.frame += 1;
            self.world.resource_mut::<SequenceClock>().frames_loaded = self.frame;
            self.world
                .get_mut::<JointLocator>(self.joint)
                .unwrap()
                .rotation = Some(turn);
            {
                let mut pair = self.world.get_mut::<PointPair>(self.pair).unwrap();
                pair.a.current = a;
                pair.b.current = b;
            }
            if rebuilt {
                let mesh = self.joint;
                self.world.write_message(TopologyChanged {
                    mesh,
                    frame: self.frame,
                    topology: TopologyKey(self.frame as u64),
                });
            }
            self.schedule.run(&mut self.world);
            let pair = self.world.get::<PointPair>(self.pair).unwrap();
            [pair.a.jump_confidence, pair.b.jump_confidence]
        }
    }

    #[test]
    fn a_jump_at_a_rebuild_lowers_the_point_until_it_jumps_back() {
        let mut joint = Joint::new();
        let (a, b) = (Vec3::new(0.05, 0.0, 0.0), Vec3::new(-0.05, 0.0, 0.0));
        assert_eq!(joint.step(Quat::IDENTITY, a, b, true), [1.0, 1.0]);
        // The limb turns a third of a right angle and the points with it: no jump.
        let turn = Quat::from_rotation_z(0.5);
        assert_eq!(joint.step(turn, turn * a, turn * b, true), [1.0, 1.0]);
        // A rebuild puts `a` 2 cm off, along the limb.
        let off = turn * Vec3::new(0.0, 0.02, 0.0);
        let [ja, jb] = joint.step(turn, turn * a + off, turn * b, true);
        assert!(ja < 0.2 && jb == 1.0, "{ja} {jb}");
        let flagged = joint.world.get::<PointPair>(joint.pair).unwrap().a.flagged;
        assert!(flagged);
        // Moving between rebuilds is the surface's motion, not a jump.
        for there in [turn * a + 2.0 * off, turn * a + off] {
            let [held, _] = joint.step(turn, there, turn * b, false);
            assert!((held - ja).abs() < 1e-6, "{held} against {ja}");
        }
        // The next rebuild takes it back where it was before the jump.
        let [back, _] = joint.step(turn, turn * a, turn * b, true);
        assert!(back > 0.99, "{back}");
    }

    #[test]
    fn a_point_that_turns_with_the_parent_segment_does_not_jump() {
        let mut joint = Joint::new();
        let mut shoulder = JointLocator::new("shoulder", 0);
        shoulder.rotation = Some(Quat::IDENTITY);
        let shoulder = joint.world.spawn(shoulder).id();
        joint
            .world
            .entity_mut(joint.joint)
            .insert(ParentJoint(shoulder));
        let (a, b) = (Vec3::new(0.05, 0.0, 0.0), Vec3::new(-0.05, 0.0, 0.0));
        joint.step(Quat::IDENTITY, a, b, true);
        // The forearm flexes fast; `a` rides the upper arm, which turns a little.
        let (fore, upper) = (Quat::from_rotation_z(0.6), Quat::from_rotation_z(0.05));
        joint
            .world
            .get_mut::<JointLocator>(shoulder)
            .unwrap()
            .rotation = Some(upper);
        assert_eq!(joint.step(fore, upper * a, fore * b, true), [1.0, 1.0]);
    }

    #[test]
    fn small_moves_at_rebuilds_do_not_add_up() {
        let mut joint = Joint::new();
        let (a, b) = (Vec3::new(0.05, 0.0, 0.0), Vec3::new(-0.05, 0.0, 0.0));
        joint.step(Quat::IDENTITY, a, b, true);
        // 5 mm a rebuild, under 0.4 % of 1.75 m, fifty times over.
        for k in 1..=50 {
            let drift = Vec3::new(0.0, 0.005 * k as f32, 0.0);
            assert_eq!(joint.step(Quat::IDENTITY, a + drift, b, true), [1.0, 1.0]);
        }
    }
}
