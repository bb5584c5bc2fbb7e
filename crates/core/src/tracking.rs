//! Vertex pairs, their tracked points, and the joint locators they drive.

use bevy_ecs::prelude::*;
use glam::{Quat, Vec3};

use crate::mesh::SurfaceLocation;

/// Where a calibrated point starts on a given frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Anchor {
    /// Vertex `i` (0-based, file order) of that frame's mesh.
    Vertex(u32),
    /// A position, snapped to the closest surface point of that frame's mesh.
    Point(Vec3),
}

/// Which of a pair's two points.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum PairSide {
    /// The first point of the pair.
    A,
    /// The second point of the pair.
    B,
}

impl PairSide {
    /// Both sides, in output order.
    pub const BOTH: [PairSide; 2] = [PairSide::A, PairSide::B];

    /// The pair's other point.
    #[must_use]
    pub fn other(self) -> PairSide {
        match self {
            PairSide::A => PairSide::B,
            PairSide::B => PairSide::A,
        }
    }

    /// `"a"` or `"b"`, as written in the outputs.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            PairSide::A => "a",
            PairSide::B => "b",
        }
    }
}

/// One tracked surface point and its kinematic state.
///
/// The Snap stage writes `current` (and `location`, `snap_distance`); the
/// Project stage updates the finite differences and writes `projected`, the
/// prediction the next frame snaps from.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackedPoint {
    /// Position on the current frame's surface, c(t).
    pub current: Vec3,
    /// Position on the previous frame's surface, c(t−1).
    pub previous: Vec3,
    /// Prediction for the next frame, p(t+1).
    pub projected: Vec3,
    /// v(t) = c(t) − c(t−1).
    pub velocity: Vec3,
    /// v(t−1).
    pub previous_velocity: Vec3,
    /// Distance from the snap's query point to the surface point, in mesh units.
    pub snap_distance: f32,
    /// Where `current` lies on the current frame's mesh, once snapped.
    pub location: Option<SurfaceLocation>,
    /// How sure the tracker is of `current`, 0 (lost) to 1 (certain), from
    /// what this frame's snap or registration saw; what the tracker weighs
    /// the point by.
    pub confidence: f32,
    /// How sure the tracker is that `current` has not drifted along motions
    /// no registration could see (a limb's slide along its axis), 0..1: 1
    /// where nothing was blind, or where the method does not estimate it.
    pub drift_confidence: f32,
    /// How sure the tracker is that `current` has not jumped to another
    /// surface against its joint (a registration landing on a fold), 0..1:
    /// 1 where nothing jumped, or where the method does not estimate it.
    pub jump_confidence: f32,
    /// Whether [`reported_confidence`](Self::reported_confidence) is below
    /// the confidence threshold on this frame.
    pub flagged: bool,
    /// Where the outputs put the point on this frame when a later stage
    /// refines `current` without moving what the tracker carries on (see
    /// [`reported_position`](Self::reported_position)); `None`: at `current`.
    pub refined: Option<Vec3>,
}

impl Default for TrackedPoint {
    fn default() -> Self {
        Self {
            current: Vec3::ZERO,
            previous: Vec3::ZERO,
            projected: Vec3::ZERO,
            velocity: Vec3::ZERO,
            previous_velocity: Vec3::ZERO,
            snap_distance: 0.0,
            location: None,
            confidence: 1.0,
            drift_confidence: 1.0,
            jump_confidence: 1.0,
            flagged: false,
            refined: None,
        }
    }
}

impl TrackedPoint {
    /// The confidence written out: the worst of [`confidence`](Self::confidence),
    /// [`drift_confidence`](Self::drift_confidence) and
    /// [`jump_confidence`](Self::jump_confidence).
    #[must_use]
    pub fn reported_confidence(&self) -> f32 {
        self.confidence
            .min(self.drift_confidence)
            .min(self.jump_confidence)
    }

    /// The position written out: [`refined`](Self::refined) where a stage
    /// set it on this frame, else [`current`](Self::current).
    #[must_use]
    pub fn reported_position(&self) -> Vec3 {
        self.refined.unwrap_or(self.current)
    }

    /// a(t) = v(t) − v(t−1).
    #[must_use]
    pub fn acceleration(&self) -> Vec3 {
        self.velocity - self.previous_velocity
    }
}

/// The two points picked on either side of a joint.
#[derive(Component, Debug, Clone, Copy, PartialEq, Default)]
pub struct PointPair {
    /// Point `a`.
    pub a: TrackedPoint,
    /// Point `b`.
    pub b: TrackedPoint,
}

impl PointPair {
    /// One side of the pair.
    #[must_use]
    pub fn get(&self, side: PairSide) -> &TrackedPoint {
        match side {
            PairSide::A => &self.a,
            PairSide::B => &self.b,
        }
    }

    /// One side of the pair, mutably.
    pub fn get_mut(&mut self, side: PairSide) -> &mut TrackedPoint {
        match side {
            PairSide::A => &mut self.a,
            PairSide::B => &mut self.b,
        }
    }

    /// The midpoint of the two current positions, component by component.
    #[must_use]
    pub fn midpoint(&self) -> Vec3 {
        (self.a.current + self.b.current) * 0.5
    }
}

/// How a pair's points start: anchors on frame 0 and, optionally, on frame 1
/// (used when frame 1 has another topology than frame 0).
#[derive(Component, Debug, Clone, Copy, PartialEq)]
pub struct PairCalibration {
    /// Anchors `[a, b]` on frame 0.
    pub frame0: [Anchor; 2],
    /// Anchors `[a, b]` on frame 1, if given.
    pub frame1: Option<[Anchor; 2]>,
}

/// A joint centre estimated from one or more pairs.
#[derive(Component, Debug, Clone, PartialEq)]
pub struct JointLocator {
    /// The joint's name, unique in a pipeline.
    pub name: String,
    /// Position of the joint in the calibration, which orders the outputs.
    pub order: usize,
    /// The current estimate of the joint centre.
    pub position: Vec3,
    /// How sure the tracker is of `position`, 0 (lost) to 1 (certain).
    pub confidence: f32,
    /// Whether `position` is below the confidence threshold on this frame.
    pub flagged: bool,
    /// Rotation of the body segment that starts at this joint (from this
    /// joint towards its child), relative to frame 0, where the method
    /// tracks segment frames; `None` otherwise.
    pub rotation: Option<Quat>,
}

impl JointLocator {
    /// A joint at the origin, fully confident, without a segment rotation.
    #[must_use]
    pub fn new(name: impl Into<String>, order: usize) -> Self {
        Self {
            name: name.into(),
            order,
            position: Vec3::ZERO,
            confidence: 1.0,
            flagged: false,
            rotation: None,
        }
    }
}

/// The pose of the body segment that starts at a joint (from the joint
/// towards its first child), relative to frame 0, where a Snap stage tracks
/// segments: a point `x0` of the segment on frame 0 is at
/// `rotation * x0 + translation` now.
#[derive(Component, Debug, Clone, Copy, PartialEq)]
pub struct SegmentPose {
    /// Rotation since frame 0.
    pub rotation: Quat,
    /// Translation after the rotation, mesh units.
    pub translation: Vec3,
    /// RMS distance of the segment's tracked points from the pose, mesh units.
    pub residual: f32,
    /// How sure the tracker is of the pose, 0 (lost) to 1 (certain).
    pub confidence: f32,
}

impl Default for SegmentPose {
    fn default() -> Self {
        Self::IDENTITY
    }
}

impl SegmentPose {
    /// Frame 0's pose: no motion, fully confident.
    pub const IDENTITY: Self = Self {
        rotation: Quat::IDENTITY,
        translation: Vec3::ZERO,
        residual: 0.0,
        confidence: 1.0,
    };

    /// Where a point of the segment on frame 0 is now.
    #[must_use]
    pub fn apply(&self, frame0: Vec3) -> Vec3 {
        self.rotation * frame0 + self.translation
    }
}

/// The calibrated joint one step nearer the body's root: parent → this joint is a bone.
#[derive(Component, Debug, Clone, Copy, PartialEq, Eq)]
pub struct ParentJoint(pub Entity);

/// The joint centre on frame 0, when the calibration knows it better than the pair's midpoint.
#[derive(Component, Debug, Clone, Copy, PartialEq)]
pub struct CalibratedCentre(pub Vec3);

/// Relates a pair to the joint it locates.
#[derive(Component, Debug, Clone, Copy, PartialEq, Eq)]
#[relationship(relationship_target = JointPairs)]
pub struct PairOf(pub Entity);

/// The pairs that locate a joint, kept up to date by bevy.
#[derive(Component, Debug, Default, PartialEq, Eq)]
#[relationship_target(relationship = PairOf)]
pub struct JointPairs(Vec<Entity>);

impl JointPairs {
    /// The pair entities.
    #[must_use]
    pub fn pairs(&self) -> &[Entity] {
        &self.0
    }
}

/// One recorded joint position.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointKeyframe {
    /// Frame index.
    pub frame: usize,
    /// Frame time in seconds.
    pub time_s: f64,
    /// Joint centre.
    pub position: Vec3,
    /// The tracker's confidence in `position`, 0..1.
    pub confidence: f32,
    /// Whether the frame is below the confidence threshold (flagged, never hidden).
    pub flagged: bool,
    /// Rotation of the segment that starts at this joint, relative to frame 0, if tracked.
    pub rotation: Option<Quat>,
}

/// A joint's trajectory, one keyframe per tracked frame.
#[derive(Component, Debug, Clone, Default, PartialEq)]
pub struct Keyframes(pub Vec<JointKeyframe>);

/// One recorded state of a pair's two points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PairKeyframe {
    /// Frame index.
    pub frame: usize,
    /// Frame time in seconds.
    pub time_s: f64,
    /// Positions of points `a` and `b`.
    pub positions: [Vec3; 2],
    /// Snap distances of points `a` and `b`, in mesh units.
    pub snap_distances: [f32; 2],
    /// Confidence of points `a` and `b`, 0..1.
    pub confidences: [f32; 2],
    /// Whether points `a` and `b` are flagged on this frame.
    pub flagged: [bool; 2],
}

/// A pair's trajectory, one keyframe per tracked frame.
#[derive(Component, Debug, Clone, Default, PartialEq)]
pub struct PairKeyframes(pub Vec<PairKeyframe>);
