//! The Centroid stage of the anchored method: the frame-0 offset from the
//! pair's midpoint to the joint centre, carried in the segment's frame.
//!
//! Each joint's segment frame is built from its bone (the pair midpoints of
//! the joint and its first child, or of its parent and itself for an end
//! joint) and its pair's axis: e₁ along the bone, e₂ the pair axis made
//! perpendicular to it, e₃ = e₁ × e₂. With R(t) = F(t) F(0)ᵀ and the
//! calibration's centre C₀ (the midpoint when none is given),
//! centre(t) = M(t) + R(t) (C₀ − M₀). Without a bone (no `parent` in the
//! calibration) R(t) is the shortest arc turning the frame-0 pair axis onto
//! today's.
//!
//! Where the Snap stage tracks segment poses ([`SegmentPose`], see
//! [`crate::segments`]), they carry the centre too: the centre is a point of
//! both the segment that starts at the joint and the one that ends there,
//! so each pose moves the frame-0 centre. The pairs' estimate and the
//! poses' have independent errors (a pair's two points against a cluster of
//! dozens; soft skin near the joint against a rigid layout along the bone),
//! so the centre is their confidence-weighted mean; on the capture-like
//! walks the mean is a third more accurate than either alone. The pairs
//! weigh by their transfers' confidence, but in a run of meshes rebuilt
//! every frame by their reported confidence, drift included (at least
//! [`RUN_PAIR_WEIGHT_FLOOR`] of the other): there a point that slid far
//! along a limb still fits well (on CesiumMan's every-frame walk a knee's
//! points were 190 mm off at 0.98), and its drift confidence is what says
//! so. Elsewhere the reference patches pull a drifted point back, and the
//! drift confidence flags many sound points (half of CesiumMan's at seg 5),
//! whose pairs would then give way to the poses. The rotation
//! is then the joint's own segment's pose (its parent's for an end joint).
//! Joints without a pose on either side keep the pair model.
//!
//! A pose can be lost while its fit looks sound: on a mesh rebuilt every
//! frame each cluster is registered from the shape the last frame saw, so
//! its pose random-walks, and over a take it ends far from the limb (on
//! the capture-like every-frame takes the poses alone were 4–8× worse than
//! the pairs alone). Each pose carries two centres, its joint's and its
//! child's, and the pairs estimate both independently of it: a pose more
//! than 3 % of body size from the pairs at both joints weighs less
//! ([`POSE_DEPARTURE_TOLERANCE`] halves it), and hands the joint's rotation
//! to the pairs' frame. One joint alone disagreeing is more likely its
//! pair's error, and changes nothing.
//!
//! The joint's confidence is its points' worst (the better of that and its
//! poses' where poses carry it, lowered as the two estimates disagree: 2 %
//! of body size halves it), lowered when a bone's length leaves its frame-0
//! value (10 % halves it).

use std::collections::HashMap;

use bevy_ecs::prelude::*;
use glam::{Mat3, Quat, Vec3};
use voltrack_core::{
    CalibratedCentre, JointLocator, JointPairs, ParentJoint, Pipeline, PointPair, SegmentPose,
    SequenceClock, TrackPlugin, TrackSettings, TrackSystems,
};

use crate::anchored::{AnchorState, BodySize, falloff};

/// Relative bone-length change that halves a joint's confidence.
const BONE_LENGTH_TOLERANCE: f32 = 0.1;

/// Distance, as a share of body size, between a segment pose's centres and
/// the pairs' at both of its joints that halves its weight (52 mm at 1.75 m).
pub const POSE_DEPARTURE_TOLERANCE: f32 = 0.03;

/// Whether a pose `departure` (mesh units) from the pairs at the nearer of
/// its two joints leaves the joint's rotation wholly to the pairs (1.8
/// [`POSE_DEPARTURE_TOLERANCE`]s, where the pose's weight is a tenth): the
/// pose is lost.
#[must_use]
pub fn pose_lost(departure: f32, body_size: f32) -> bool {
    rotation_share(falloff(departure / (POSE_DEPARTURE_TOLERANCE * body_size))) <= 0.0
}

/// The least share of a pair's transfer confidence that weighs it in its
/// centre in a run of meshes rebuilt every frame, where it is otherwise
/// weighed by its reported confidence, drift included (see
/// [`offset_centroid`]).
pub const RUN_PAIR_WEIGHT_FLOOR: f32 = 0.25;

/// Distance between the pairs' and the segments' estimates of a centre, as
/// a share of body size, that halves the joint's confidence (35 mm at 1.75 m).
const DISAGREEMENT_TOLERANCE: f32 = 0.02;

/// What a joint keeps from frame 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointReference {
    /// Segment frame on frame 0 (columns e₁, e₂, e₃), if the joint has a bone.
    pub frame: Option<Mat3>,
    /// Pair axis (b − a) on frame 0, unit.
    pub axis: Vec3,
    /// Offset from the midpoint to the centre on frame 0.
    pub offset: Vec3,
    /// The centre on frame 0.
    pub centre: Vec3,
    /// Distance to the parent's centre on frame 0, if there is a parent.
    pub bone_length: Option<f32>,
}

/// An orthonormal frame from a bone direction and a pair axis, or `None`
/// when they are parallel or vanish.
fn segment_frame(bone: Vec3, axis: Vec3) -> Option<Mat3> {
    let e1 = bone.try_normalize()?;
    let e2 = (axis - e1 * axis.dot(e1)).try_normalize()?;
    Some(Mat3::from_cols(e1, e2, e1.cross(e2)))
}

struct Pose {
    midpoint: Vec3,
    axis: Vec3,
    /// What the pair's points are weighed by.
    confidence: f32,
    /// What they report (with their drift confidence).
    reported: f32,
}

/// The Centroid stage of the anchored method: the frame-0 offset carried in the segment frame.
pub fn offset_centroid(
    clock: Res<SequenceClock>,
    settings: Res<TrackSettings>,
    mut references: Local<HashMap<Entity, JointReference>>,
    mut joints: Query<(
        Entity,
        &mut JointLocator,
        &JointPairs,
        Option<&ParentJoint>,
        Option<&CalibratedCentre>,
    )>,
    pairs: Query<&PointPair>,
    segment_poses: Query<&SegmentPose>,
    body: Option<Res<BodySize>>,
    anchors: Option<Res<AnchorState>>,
) {
    let body = body.as_deref().copied().filter(|b| b.0 > 0.0);
    let in_run = anchors.is_some_and(|a| a.in_run);
    let first = clock.frames_loaded <= 1;
    let mut poses: HashMap<Entity, Pose> = HashMap::new();
    let mut parent_of: HashMap<Entity, Entity> = HashMap::new();
    let mut child_of: HashMap<Entity, (usize, Entity)> = HashMap::new();
    for (entity, joint, members, parent, _) in &joints {
        let (mut sum, mut axis, mut count) = (Vec3::ZERO, Vec3::ZERO, 0.0);
        let (mut confidence, mut reported) = (1.0f32, 1.0f32);
        for pair in members.pairs().iter().filter_map(|&e| pairs.get(e).ok()) {
            sum += pair.midpoint();
            axis += pair.b.current - pair.a.current;
            count += 1.0;
            confidence = confidence.min(pair.a.confidence).min(pair.b.confidence);
            reported = reported
                .min(pair.a.reported_confidence())
                .min(pair.b.reported_confidence());
        }
        if count == 0.0 {
            continue;
        }
        poses.insert(
            entity,
            Pose {
                midpoint: sum / count,
                axis,
                confidence,
                reported,
            },
        );
        if let Some(ParentJoint(p)) = parent {
            parent_of.insert(entity, *p);
            let slot = child_of.entry(*p).or_insert((joint.order, entity));
            if joint.order < slot.0 {
                *slot = (joint.order, entity);
            }
        }
    }
    let bone = |entity: Entity| -> Option<Vec3> {
        let here = poses.get(&entity)?.midpoint;
        if let Some((_, child)) = child_of.get(&entity) {
            return Some(poses.get(child)?.midpoint - here);
        }
        let parent = parent_of.get(&entity)?;
        Some(here - poses.get(parent)?.midpoint)
    };
    if first {
        references.clear();
        for (entity, _, _, _, centre) in &joints {
            let Some(pose) = poses.get(&entity) else {
                continue;
            };
            let centre = centre.map_or(pose.midpoint, |c| c.0);
            references.insert(
                entity,
                JointReference {
                    frame: bone(entity).and_then(|b| segment_frame(b, pose.axis)),
                    axis: pose.axis.normalize_or_zero(),
                    offset: centre - pose.midpoint,
                    centre,
                    bone_length: None,
                },
            );
        }
    }
    // The pairs' estimate of every centre: the midpoint with the frame-0
    // offset turned by the segment frame.
    let mut by_pairs: HashMap<Entity, (Vec3, Option<Quat>)> = HashMap::new();
    for (entity, _, _, _, _) in &joints {
        let (Some(pose), Some(reference)) = (poses.get(&entity), references.get(&entity)) else {
            continue;
        };
        let rotation = match (
            reference.frame,
            bone(entity).and_then(|b| segment_frame(b, pose.axis)),
        ) {
            (Some(f0), Some(f)) => Some(Quat::from_mat3(&(f * f0.transpose())).normalize()),
            _ => pose
                .axis
                .try_normalize()
                .filter(|_| reference.axis != Vec3::ZERO)
                .map(|a| Quat::from_rotation_arc(reference.axis, a)),
        };
        let position = pose.midpoint + rotation.unwrap_or(Quat::IDENTITY) * reference.offset;
        by_pairs.insert(entity, (position, rotation));
    }
    let agreement = pose_agreement(
        &segment_poses,
        &references,
        &by_pairs,
        &child_of,
        body.map(|b| POSE_DEPARTURE_TOLERANCE * b.0),
    );
    let mut positions: HashMap<Entity, (Vec3, Option<Quat>)> = HashMap::new();
    let mut pose_confidence: HashMap<Entity, f32> = HashMap::new();
    for (entity, _, _, _, _) in &joints {
        let (Some(pose), Some(reference), Some(&(position, rotation))) = (
            poses.get(&entity),
            references.get(&entity),
            by_pairs.get(&entity),
        ) else {
            continue;
        };
        let carried = carried_by_poses(
            entity,
            reference.centre,
            &segment_poses,
            &agreement,
            &parent_of,
            &child_of,
        );
        match carried {
            Some((carried_position, pose_rotation, confidence)) => {
                // A pose that left the pairs hands the rotation to their frame.
                let pose_rotation = match (
                    pose_rotation,
                    rotation.filter(|_| reference.frame.is_some()),
                ) {
                    (Some((q, agrees)), Some(pairs)) => {
                        Some(pairs.slerp(q, rotation_share(agrees)).normalize())
                    }
                    (q, _) => q.map(|(q, _)| q),
                };
                let w_pair = if in_run {
                    pose.reported.max(RUN_PAIR_WEIGHT_FLOOR * pose.confidence)
                } else {
                    pose.confidence
                };
                let (w_pair, w_pose) = (w_pair.max(1e-3), confidence.max(1e-3));
                let mean = (position * w_pair + carried_position * w_pose) / (w_pair + w_pose);
                let disagreement = position.distance(carried_position);
                let agreement = body.map_or(1.0, |b| {
                    falloff(disagreement / (DISAGREEMENT_TOLERANCE * b.0))
                });
                positions.insert(entity, (mean, pose_rotation));
                pose_confidence.insert(entity, pose.reported.max(confidence).min(agreement));
            }
            None => {
                positions.insert(
                    entity,
                    (position, rotation.filter(|_| reference.frame.is_some())),
                );
            }
        }
    }
    if first {
        for (entity, reference) in references.iter_mut() {
            if let (Some(parent), Some(here)) = (parent_of.get(entity), positions.get(entity))
                && let Some(there) = positions.get(parent)
            {
                reference.bone_length = Some(here.0.distance(there.0));
            }
        }
    }
    for (entity, mut joint, _, _, _) in &mut joints {
        let (Some(&(position, rotation)), Some(pose)) =
            (positions.get(&entity), poses.get(&entity))
        else {
            continue;
        };
        let mut confidence = pose_confidence
            .get(&entity)
            .copied()
            .unwrap_or(pose.reported);
        if let (Some(length0), Some(parent)) = (
            references.get(&entity).and_then(|r| r.bone_length),
            parent_of.get(&entity),
        ) && let Some(&(there, _)) = positions.get(parent)
            && length0 > 0.0
        {
            let change = (position.distance(there) - length0).abs() / length0;
            confidence = confidence.min(falloff(change / BONE_LENGTH_TOLERANCE));
        }
        joint.position = position;
        joint.rotation = rotation;
        joint.confidence = confidence;
        joint.flagged = confidence < settings.confidence_threshold;
    }
}

/// The share of a pose's rotation in its joint's, from its
/// [`pose_agreement`]: all of it while the pose is within the tolerance at
/// one of its joints (agreement ½ or more), none once it is 1.8 tolerances
/// off at both (0.1), in between linearly. The pose's rotation pins the turn
/// about the bone that a pair's axis sees poorly, so it is kept as long as
/// the pose itself is; a soft share would mix the pairs' error in on every
/// frame.
fn rotation_share(agreement: f32) -> f32 {
    ((agreement - 0.1) / 0.4).clamp(0.0, 1.0)
}

/// How far each segment pose agrees with the pairs (0..1, by [`falloff`]
/// of the nearer of its two joints' disagreements over `tolerance`): the
/// pose carries the centres of the joint it starts at and of its child, and
/// one that lost both has left the limb its pairs see (registered from the
/// last frame's shape on a mesh rebuilt every frame, a pose random-walks).
/// Each end alone may be a pair's error; both at once is the pose's. All 1
/// without a body size.
fn pose_agreement(
    poses: &Query<&SegmentPose>,
    references: &HashMap<Entity, JointReference>,
    by_pairs: &HashMap<Entity, (Vec3, Option<Quat>)>,
    child_of: &HashMap<Entity, (usize, Entity)>,
    tolerance: Option<f32>,
) -> HashMap<Entity, f32> {
    let mut out = HashMap::new();
    let Some(tolerance) = tolerance.filter(|t| *t > 0.0) else {
        return out;
    };
    for (&joint, reference) in references {
        let Ok(pose) = poses.get(joint) else {
            continue;
        };
        let departure = |entity: Entity, centre0: Vec3| {
            by_pairs
                .get(&entity)
                .map(|(p, _)| pose.apply(centre0).distance(*p))
        };
        let here = departure(joint, reference.centre);
        let there = child_of
            .get(&joint)
            .and_then(|(_, c)| departure(*c, references.get(c)?.centre));
        let nearer = match (here, there) {
            (Some(a), Some(b)) => a.min(b),
            (Some(a), None) | (None, Some(a)) => a,
            (None, None) => continue,
        };
        out.insert(joint, falloff(nearer / tolerance));
    }
    out
}

/// The centre as the segment poses on either side of the joint carry it
/// (its own segment's, and its parent's when the joint is the parent's
/// first child), weighted by their confidence and their [`pose_agreement`];
/// with the joint's own segment's rotation (its parent's for an end joint)
/// and that pose's agreement, and the best weight. `None` when no pose
/// touches the joint.
fn carried_by_poses(
    joint: Entity,
    centre0: Vec3,
    poses: &Query<&SegmentPose>,
    agreement: &HashMap<Entity, f32>,
    parent_of: &HashMap<Entity, Entity>,
    child_of: &HashMap<Entity, (usize, Entity)>,
) -> Option<(Vec3, Option<(Quat, f32)>, f32)> {
    let agrees = |e: Entity| agreement.get(&e).copied().unwrap_or(1.0);
    let own = poses.get(joint).ok().map(|p| (p, agrees(joint)));
    let parent = parent_of
        .get(&joint)
        .filter(|p| child_of.get(p).is_some_and(|&(_, c)| c == joint))
        .and_then(|p| Some((poses.get(*p).ok()?, agrees(*p))));
    let (mut sum, mut weight, mut best) = (Vec3::ZERO, 0.0f32, 0.0f32);
    for (pose, agrees) in own.iter().chain(parent.iter()) {
        // A lost pose still counts a little, so that a joint is never left without a centre.
        let w = (pose.confidence * agrees).max(1e-3);
        sum += pose.apply(centre0) * w;
        weight += w;
        best = best.max(pose.confidence * agrees);
    }
    if weight <= 0.0 {
        return None;
    }
    let rotation = own.or(parent).map(|(p, a)| (p.rotation, a));
    Some((sum / weight, rotation, best))
}

/// The anchored method's Centroid stage: [`offset_centroid`], then the
/// points' [`jump_confidence`](super::jump_confidence) against its centres.
#[derive(Debug, Default, Clone, Copy)]
pub struct OffsetCentroidPlugin;

impl TrackPlugin for OffsetCentroidPlugin {
    fn build(&self, pipeline: &mut Pipeline) {
        pipeline.add_systems(
            (offset_centroid, super::jumps::jump_confidence)
                .chain()
                .in_set(TrackSystems::Centroid),
        );
    }
}

#[cfg(test)]
mod tests {
    use bevy_ecs::schedule::Schedule;
    use voltrack_core::{PairCalibration, PairOf, TrackedPoint};

    use super::*;

    fn point(p: Vec3) -> TrackedPoint {
        TrackedPoint {
            current: p,
            ..TrackedPoint::default()
        }
    }

    /// A shoulder (root, with a pose) and an elbow below it (no pose of its
    /// own), each with a pair across the limb.
    struct Arm {
        world: World,
        schedule: Schedule,
        shoulder: Entity,
        elbow: Entity,
        pairs: [Entity; 2],
    }

    const SHOULDER: Vec3 = Vec3::new(0.0, 1.4, 0.0);
    const ELBOW: Vec3 = Vec3::new(0.3, 1.4, 0.0);
    const HALF_WIDTH: Vec3 = Vec3::new(0.0, 0.0, 0.04);

    impl Arm {
        fn new() -> Self {
            let mut world = World::new();
            world.insert_resource(SequenceClock {
                frames_loaded: 1,
                ..SequenceClock::default()
            });
            world.insert_resource(TrackSettings::default());
            let shoulder = world
                .spawn((JointLocator::new("shoulder", 0), CalibratedCentre(SHOULDER)))
                .id();
            let elbow = world
                .spawn((
                    JointLocator::new("elbow", 1),
                    ParentJoint(shoulder),
                    CalibratedCentre(ELBOW),
                ))
                .id();
            let pairs = [(shoulder, SHOULDER), (elbow, ELBOW)].map(|(joint, at)| {
                world
                    .spawn((
                        PointPair {
                            a: point(at - HALF_WIDTH),
                            b: point(at + HALF_WIDTH),
                        },
                        PairCalibration {
                            frame0: [voltrack_core::Anchor::Vertex(0); 2],
                            frame1: None,
                        },
                        PairOf(joint),
                    ))
                    .id()
            });
            let mut schedule = Schedule::default();
            schedule.add_systems(offset_centroid);
            Self {
                world,
                schedule,
                shoulder,
                elbow,
                pairs,
            }
        }

        /// Moves both pairs by `shift` and runs a later frame.
        fn frame(&mut self, shift: Vec3) {
            self.world.resource_mut::<SequenceClock>().frames_loaded += 1;
            for (pair, at) in self.pairs.iter().zip([SHOULDER, ELBOW]) {
                let mut pair = self.world.get_mut::<PointPair>(*pair).unwrap();
                pair.a.current = at - HALF_WIDTH + shift;
                pair.b.current = at + HALF_WIDTH + shift;
            }
            self.schedule.run(&mut self.world);
        }

        fn joint(&self, e: Entity) -> &JointLocator {
            self.world.get::<JointLocator>(e).unwrap()
        }
    }

    /// A fully confident pose that turns by `turn` about `centre`, then moves by `shift`.
    fn pose_about(centre: Vec3, turn: Quat, shift: Vec3) -> SegmentPose {
        SegmentPose {
            rotation: turn,
            translation: shift + centre - turn * centre,
            residual: 0.0,
            confidence: 1.0,
        }
    }

    #[test]
    fn a_centre_is_the_confidence_weighted_mean_of_the_pairs_and_the_poses() {
        let mut arm = Arm::new();
        arm.schedule.run(&mut arm.world);
        assert!(arm.joint(arm.shoulder).position.distance(SHOULDER) < 1e-6);
        // The pairs say the arm moved 2 cm along x; the upper arm's pose says
        // 4 cm and a small turn. Both are fully confident.
        let turn = Quat::from_rotation_y(0.05);
        let pose = pose_about(SHOULDER, turn, Vec3::new(0.04, 0.0, 0.0));
        arm.world.entity_mut(arm.shoulder).insert(pose);
        let shift = Vec3::new(0.02, 0.0, 0.0);
        arm.frame(shift);
        let shoulder = arm.joint(arm.shoulder);
        let expected = (SHOULDER + shift + pose.apply(SHOULDER)) / 2.0;
        assert!(
            shoulder.position.distance(expected) < 1e-5,
            "{}",
            shoulder.position
        );
        assert_eq!(shoulder.rotation, Some(turn));
        // The elbow has no pose: the upper arm's carries it, beside its pair.
        let elbow = arm.joint(arm.elbow).position;
        let expected = (ELBOW + shift + pose.apply(ELBOW)) / 2.0;
        assert!(elbow.distance(expected) < 1e-5, "{elbow}");

        // A lost pose hands the centre back to the pairs.
        arm.world
            .get_mut::<SegmentPose>(arm.shoulder)
            .unwrap()
            .confidence = 0.0;
        arm.frame(shift);
        let shoulder = arm.joint(arm.shoulder).position;
        assert!(shoulder.distance(SHOULDER + shift) < 1e-4, "{shoulder}");
    }

    #[test]
    fn in_a_run_of_single_frame_meshes_a_pair_that_may_have_drifted_weighs_less() {
        let mut arm = Arm::new();
        arm.schedule.run(&mut arm.world);
        // The pairs say the arm moved 2 cm along x, the upper arm's pose 4
        // cm; the pairs' fits look sound, but their points may have drifted
        // where their registrations were blind (drift confidence 0.1).
        let pose = pose_about(SHOULDER, Quat::IDENTITY, Vec3::new(0.04, 0.0, 0.0));
        arm.world.entity_mut(arm.shoulder).insert(pose);
        let shift = Vec3::new(0.02, 0.0, 0.0);
        let centre = |arm: &mut Arm, in_run: bool| {
            arm.world.insert_resource(AnchorState {
                in_run,
                ..AnchorState::default()
            });
            for pair in arm.pairs {
                let mut pair = arm.world.get_mut::<PointPair>(pair).unwrap();
                pair.a.drift_confidence = 0.1;
                pair.b.drift_confidence = 0.1;
            }
            arm.frame(shift);
            arm.joint(arm.shoulder).position
        };
        // Outside a run the drift weighs nothing: the plain mean.
        let outside = centre(&mut arm, false);
        let mean = (SHOULDER + shift + pose.apply(SHOULDER)) / 2.0;
        assert!(outside.distance(mean) < 1e-5, "{outside}");
        // In a run the pairs weigh a quarter of their fits' confidence
        // (the floor over their drift of a tenth): 0.25 against the pose's 1.
        let inside = centre(&mut arm, true);
        let weighted = (0.25 * (SHOULDER + shift) + pose.apply(SHOULDER)) / 1.25;
        assert!(inside.distance(weighted) < 1e-5, "{inside}");
    }

    #[test]
    fn a_pose_that_left_the_pairs_at_both_joints_hands_them_the_centre() {
        let mut arm = Arm::new();
        arm.world.insert_resource(BodySize(1.75));
        arm.schedule.run(&mut arm.world);
        // The pairs stay; the upper arm's pose says the whole arm moved
        // 20 cm (11 tolerances) and turned: it is off at both of its joints.
        let lost = pose_about(
            SHOULDER,
            Quat::from_rotation_x(0.4),
            Vec3::new(0.0, 0.2, 0.0),
        );
        arm.world.entity_mut(arm.shoulder).insert(lost);
        arm.frame(Vec3::ZERO);
        let shoulder = arm.joint(arm.shoulder);
        // (It still counts a thousandth: a lost pose's floor.)
        assert!(
            shoulder.position.distance(SHOULDER) < 1e-3,
            "{}",
            shoulder.position
        );
        let elbow = arm.joint(arm.elbow).position;
        assert!(elbow.distance(ELBOW) < 1e-3, "{elbow}");
        // The rotation is the pairs' frame's (they did not turn), not the pose's.
        let rotation = shoulder.rotation.expect("the shoulder has a bone");
        assert!(rotation.angle_between(Quat::IDENTITY) < 1e-3, "{rotation}");
        assert!(shoulder.flagged, "the two estimates disagree");

        // Turned about the elbow instead, the pose is off at the shoulder
        // only (14 cm): the pair there may be what is wrong, so the centre
        // stays the mean of the two, and the rotation the pose's.
        let turn = Quat::from_rotation_y(0.5);
        let about_elbow = pose_about(ELBOW, turn, Vec3::ZERO);
        arm.world.entity_mut(arm.shoulder).insert(about_elbow);
        arm.frame(Vec3::ZERO);
        let shoulder = arm.joint(arm.shoulder);
        let expected = (SHOULDER + about_elbow.apply(SHOULDER)) / 2.0;
        assert!(
            shoulder.position.distance(expected) < 1e-4,
            "{}",
            shoulder.position
        );
        assert_eq!(shoulder.rotation, Some(turn));
    }
}
