//! The vocabulary every voltrack stage shares.
//!
//! A voltrack run is a [`Pipeline`]: a bevy_ecs world and one schedule that runs
//! once per frame through the stages of [`TrackSystems`], in order:
//!
//! ```text
//! Load ─► RebuildIndex ─► Snap ─► Project ─► Centroid ─► Keyframe
//! ```
//!
//! This crate holds only the contract between stages: the components
//! ([`MeshFrame`], [`PointPair`], [`JointLocator`], [`Keyframes`], ...), the
//! resources ([`SequenceClock`], [`TrackSettings`]), the messages
//! ([`TopologyChanged`]), the stage sets, the [`TrackPlugin`] glue and the
//! hook for work done as frames are decoded ([`FramePrep`]). The
//! stages themselves live in their own crates and depend on this one only, so
//! any of them can be replaced by a plugin of your own.
//!
//! ```
//! use bevy_ecs::prelude::*;
//! use voltrack_core::prelude::*;
//!
//! // A stand-in Load stage that "loads" three frames, then ends the sequence.
//! fn load(mut clock: ResMut<SequenceClock>) {
//!     let next = clock.frame.map_or(0, |f| f + 1);
//!     if next == 3 {
//!         clock.finished = true;
//!     } else {
//!         clock.frame = Some(next);
//!     }
//! }
//!
//! let mut pipeline = Pipeline::new();
//! pipeline.add_systems(load.in_set(TrackSystems::Load));
//! assert_eq!(pipeline.run().unwrap(), 3);
//! ```
#![doc(html_no_source)]

pub mod mesh;
pub mod messages;
pub mod pipeline;
pub mod prepare;
pub mod resources;
pub mod stages;
pub mod timings;
pub mod tracking;

pub use mesh::{Mesh, MeshFrame, SurfaceLocation, TopologyKey};
pub use messages::TopologyChanged;
pub use pipeline::{FrameLabel, Pipeline, PipelineError, Reporter, Step, TrackFrame, TrackPlugin};
pub use prepare::{ForFrame, FramePrep, FramePreps, PreparedFrame, run_preps};
pub use resources::{SequenceClock, TrackSettings};
pub use stages::TrackSystems;
pub use timings::StageTimings;
pub use tracking::{
    Anchor, CalibratedCentre, JointKeyframe, JointLocator, JointPairs, Keyframes, PairCalibration,
    PairKeyframe, PairKeyframes, PairOf, PairSide, ParentJoint, PointPair, SegmentPose,
    TrackedPoint,
};

/// The names most pipelines and stage plugins need.
pub mod prelude {
    pub use crate::{
        Anchor, CalibratedCentre, JointKeyframe, JointLocator, JointPairs, Keyframes, Mesh,
        MeshFrame, PairCalibration, PairKeyframe, PairKeyframes, PairOf, PairSide, ParentJoint,
        Pipeline, PipelineError, PointPair, Reporter, SegmentPose, SequenceClock, StageTimings,
        Step, SurfaceLocation, TopologyChanged, TopologyKey, TrackPlugin, TrackSettings,
        TrackSystems, TrackedPoint,
    };
}
