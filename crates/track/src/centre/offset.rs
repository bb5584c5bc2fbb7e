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
//! The joint's confidence is its points' worst, lowered when a bone's
//! length leaves its frame-0 value (10 % halves it).

use std::collections::HashMap;

use bevy_ecs::prelude::*;
use glam::{Mat3, Quat, Vec3};
use voltrack_core::{
    CalibratedCentre, JointLocator, JointPairs, ParentJoint, Pipeline, PointPair, SequenceClock,
    TrackPlugin, TrackSettings, TrackSystems,
};

use crate::anchored::falloff;

/// Relative bone-length change that halves a joint's confidence.
const BONE_LENGTH_TOLERANCE: f32 = 0.1;

/// What a joint keeps from frame 0.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointReference {
    /// Segment frame on frame 0 (columns e₁, e₂, e₃), if the joint has a bone.
    pub frame: Option<Mat3>,
    /// Pair axis (b − a) on frame 0, unit.
    pub axis: Vec3,
    /// Offset from the midpoint to the centre on frame 0.
    pub offset: Vec3,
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
    confidence: f32,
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
) {
    let first = clock.frames_loaded <= 1;
    let mut poses: HashMap<Entity, Pose> = HashMap::new();
    let mut parent_of: HashMap<Entity, Entity> = HashMap::new();
    let mut child_of: HashMap<Entity, (usize, Entity)> = HashMap::new();
    for (entity, joint, members, parent, _) in &joints {
        let (mut sum, mut axis, mut count, mut confidence) = (Vec3::ZERO, Vec3::ZERO, 0.0, 1.0f32);
        for pair in members.pairs().iter().filter_map(|&e| pairs.get(e).ok()) {
            sum += pair.midpoint();
            axis += pair.b.current - pair.a.current;
            count += 1.0;
            confidence = confidence.min(pair.a.confidence).min(pair.b.confidence);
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
                    bone_length: None,
                },
            );
        }
    }
    let mut positions: HashMap<Entity, (Vec3, Option<Quat>)> = HashMap::new();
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
        positions.insert(
            entity,
            (position, rotation.filter(|_| reference.frame.is_some())),
        );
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
        let mut confidence = pose.confidence;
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

/// The anchored method's Centroid stage: [`offset_centroid`].
#[derive(Debug, Default, Clone, Copy)]
pub struct OffsetCentroidPlugin;

impl TrackPlugin for OffsetCentroidPlugin {
    fn build(&self, pipeline: &mut Pipeline) {
        pipeline.add_systems(offset_centroid.in_set(TrackSystems::Centroid));
    }
}
