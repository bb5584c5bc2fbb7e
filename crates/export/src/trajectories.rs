//! The recorded run, gathered from the world in calibration order.

use bevy_ecs::prelude::*;
use serde::Serialize;
use voltrack_core::{JointKeyframe, JointLocator, Keyframes, PairKeyframe, PairKeyframes, PairOf};

/// One joint's recorded trajectory and its pairs'.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct JointTrajectory {
    /// Joint name.
    pub name: String,
    /// The joint centre at every frame.
    pub keyframes: Vec<JointKeyframe>,
    /// The joint's pairs' points at every frame (one list per pair).
    pub pairs: Vec<Vec<PairKeyframe>>,
    /// Frames whose centre was filled in by gap filling (empty: none).
    pub filled: Vec<bool>,
    /// Per pair, per frame, whether points `a` and `b` were filled in (empty: none).
    pub pairs_filled: Vec<Vec<[bool; 2]>>,
}

impl JointTrajectory {
    /// Whether the centre at frame `i` was filled in.
    #[must_use]
    pub fn is_filled(&self, i: usize) -> bool {
        self.filled.get(i).copied().unwrap_or(false)
    }

    /// Whether point `side` (0 = `a`, 1 = `b`) of pair `pair` at frame `i` was filled in.
    #[must_use]
    pub fn is_pair_filled(&self, pair: usize, i: usize, side: usize) -> bool {
        self.pairs_filled
            .get(pair)
            .and_then(|p| p.get(i))
            .is_some_and(|f| f[side])
    }
}

/// Every joint's trajectory, in calibration order.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Trajectories {
    /// The joints.
    pub joints: Vec<JointTrajectory>,
}

impl Trajectories {
    /// Collects what the Keyframe stage recorded.
    pub fn from_world(world: &mut World) -> Self {
        let mut joints: Vec<(usize, Entity, JointTrajectory)> = world
            .query::<(Entity, &JointLocator, &Keyframes)>()
            .iter(world)
            .map(|(entity, joint, keys)| {
                (
                    joint.order,
                    entity,
                    JointTrajectory {
                        name: joint.name.clone(),
                        keyframes: keys.0.clone(),
                        ..JointTrajectory::default()
                    },
                )
            })
            .collect();
        joints.sort_by_key(|(order, entity, _)| (*order, *entity));
        let mut pairs: Vec<(Entity, Entity, Vec<PairKeyframe>)> = world
            .query::<(Entity, &PairOf, &PairKeyframes)>()
            .iter(world)
            .map(|(entity, of, keys)| (of.0, entity, keys.0.clone()))
            .collect();
        pairs.sort_by_key(|(_, entity, _)| *entity);
        for (joint_entity, _, keys) in pairs {
            if let Some((_, _, joint)) = joints.iter_mut().find(|(_, e, _)| *e == joint_entity) {
                joint.pairs.push(keys);
            }
        }
        Self {
            joints: joints.into_iter().map(|(_, _, j)| j).collect(),
        }
    }

    /// Number of frames recorded (the longest trajectory).
    #[must_use]
    pub fn frame_count(&self) -> usize {
        self.joints
            .iter()
            .map(|j| j.keyframes.len())
            .max()
            .unwrap_or(0)
    }

    /// Number of frames every joint has (the shortest trajectory).
    #[must_use]
    pub fn common_frame_count(&self) -> usize {
        self.joints
            .iter()
            .map(|j| j.keyframes.len())
            .min()
            .unwrap_or(0)
    }

    pub(crate) fn to_json(&self) -> JsonRun<'_> {
        JsonRun {
            frames: self.frame_count(),
            joints: self
                .joints
                .iter()
                .map(|j| JsonJoint {
                    name: &j.name,
                    samples: j
                        .keyframes
                        .iter()
                        .enumerate()
                        .map(|(i, k)| json_sample(k, j.pairs.iter().filter_map(|p| p.get(i))))
                        .collect(),
                })
                .collect(),
        }
    }
}

/// One sample of `trajectories.json`: a joint's centre and its pairs' points on one frame.
pub(crate) fn json_sample<'a>(
    k: &JointKeyframe,
    pairs: impl Iterator<Item = &'a PairKeyframe>,
) -> JsonSample {
    JsonSample {
        frame: k.frame,
        time: k.time_s,
        position: k.position.to_array(),
        confidence: k.confidence,
        flagged: k.flagged,
        pairs: pairs
            .map(|p| JsonPair {
                a: p.positions[0].to_array(),
                b: p.positions[1].to_array(),
                snap_distance: p.snap_distances,
                confidence: p.confidences,
                flagged: p.flagged,
            })
            .collect(),
    }
}

#[derive(Serialize)]
pub(crate) struct JsonRun<'a> {
    frames: usize,
    joints: Vec<JsonJoint<'a>>,
}

#[derive(Serialize)]
struct JsonJoint<'a> {
    name: &'a str,
    samples: Vec<JsonSample>,
}

#[derive(Serialize)]
pub(crate) struct JsonSample {
    frame: usize,
    time: f64,
    position: [f32; 3],
    confidence: f32,
    flagged: bool,
    pairs: Vec<JsonPair>,
}

#[derive(Serialize)]
struct JsonPair {
    a: [f32; 3],
    b: [f32; 3],
    snap_distance: [f32; 2],
    confidence: [f32; 2],
    flagged: [bool; 2],
}
