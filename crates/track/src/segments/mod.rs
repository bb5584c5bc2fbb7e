//! Segment poses that do not drift: a cluster of virtual markers per body
//! segment, fitted as biomechanics fits marker clusters.
//!
//! A limb is nearly a cylinder, so a point carried across hundreds of
//! rebuilds by patch registration random-walks along it and about it. A
//! whole segment is not a cylinder (it tapers, bends, has ends), and many
//! markers spread over it have independent errors:
//!
//! - On frame 0, each bone of the calibration's skeleton (a joint to its
//!   first child) gets about 40 markers on its middle part ([`cluster`]).
//! - Within a topology segment each marker rides its triangle exactly.
//! - On a rebuilt mesh the whole cluster is registered at once: its pose is
//!   predicted from the last four, each marker's frame-0 layout is snapped
//!   with its normal, and the pose is refitted to the snaps. Frame 0's shape,
//!   not the last segment's, so that an error about the limb's axis is
//!   pulled back by the segment's own shape instead of carried on (a mesh
//!   rebuilt every frame, where nothing rides the surface, registers the
//!   shape the last frame saw). A registration that ends more than 8° from
//!   its prediction started far off and may have settled turned about the
//!   limb: it is started again turned about the bone, and the best fit kept
//!   (one that ends far beyond where the registration did must fit clearly
//!   better).
//!   A pose that ended far from its joints' centres at both ends (the
//!   Centroid stage took neither its centres nor its rotation: see
//!   [`crate::centre::pose_lost`]) is registered again from where the pairs
//!   put those centres, with frame 0's layout: on a mesh rebuilt every
//!   frame a pose random-walks, and a lost one would not come back.
//!   In a run of meshes rebuilt every frame a fit within
//!   [`RUN_POSE_DEADBAND`] of where the cluster was expected leaves the
//!   expected pose, and a larger one is taken but for the band
//!   ([`pose_deadband`]): there each fit's small error would otherwise stay
//!   in the pose, and a still limb's pose walk away. The fit's turn about
//!   the bone is taken whole (a centre on the bone hardly moves with it,
//!   and a twisting forearm would lag). In such a run the registration
//!   starts from the last step as far as the markers see it
//!   ([`predict_seen_step`]: a cluster on a limb's middle cannot see the
//!   limb slide along itself, and a prediction that repeats the slide runs
//!   on unseen), and each pose is held along its bone to its parent's, the
//!   roots to the trunk's parts ([`trunk`]).
//! - Every frame, the pose is a robust (Cauchy-weighted) rigid fit of the
//!   markers' frame-0 layout onto their positions ([`pose`]): markers that
//!   slide or ride another body part weigh little, and start again from
//!   their layout at the next rebuild.
//!
//! - At a rebuild, a pair point that the transfer threw far from where the
//!   segments beside its joint carry it is put back there ([`repair`]).
//! - After the take's first seconds, each pair point is written out blended
//!   with a model of it in its joint's pose space, learnt over those seconds
//!   ([`point_model`]).
//!
//! The pose is written to the segment's proximal joint as a
//! [`voltrack_core::SegmentPose`]; the anchored Centroid stage carries each
//! joint centre with it and reports its rotation.
//!
//! ```
//! use voltrack_core::{Pipeline, TrackPlugin};
//! use voltrack_track::segments::{SegmentClusters, SegmentPosePlugin};
//!
//! let mut pipeline = Pipeline::new();
//! SegmentPosePlugin.build(&mut pipeline);
//! assert!(pipeline.world_mut().contains_resource::<SegmentClusters>());
//! ```

pub mod cluster;
pub mod point_model;
pub mod pose;
pub mod repair;
mod system;
pub mod trunk;

use bevy_ecs::prelude::*;
use voltrack_core::{Pipeline, TrackPlugin, TrackSystems};

pub use cluster::{Bone, ClusterSettings, choose_markers, vertex_normals};
pub use pose::{
    PoseFit, RUN_POSE_DEADBAND, RUN_POSE_VELOCITY_SHARE, SEEN_STEP_DAMPING, fit_pose,
    pose_deadband, predict_pose, predict_seen_step,
};
pub use system::{Cluster, Marker, PoseRecord, SegmentClusters, track_segments};

/// Segment poses from marker clusters: [`track_segments`] in the Snap stage,
/// after the anchored snap (which places frame 0's pairs it reads).
#[derive(Debug, Default, Clone, Copy)]
pub struct SegmentPosePlugin;

impl TrackPlugin for SegmentPosePlugin {
    fn build(&self, pipeline: &mut Pipeline) {
        pipeline.world_mut().init_resource::<SegmentClusters>();
        pipeline.add_systems(
            track_segments
                .in_set(TrackSystems::Snap)
                .after(crate::anchored::anchored_snap),
        );
    }
}

/// Pair points put back where the segments carry them when a rebuild
/// throws them far off: [`repair::repair_jumps`] in the Snap stage, after
/// [`track_segments`], whose poses it reads (add [`SegmentPosePlugin`] too).
///
/// ```
/// use voltrack_core::{Pipeline, TrackPlugin};
/// use voltrack_track::segments::{SegmentPosePlugin, SegmentRepairPlugin};
/// use voltrack_track::segments::repair::RepairedPoints;
///
/// let mut pipeline = Pipeline::new();
/// SegmentPosePlugin.build(&mut pipeline);
/// SegmentRepairPlugin.build(&mut pipeline);
/// assert!(pipeline.world_mut().contains_resource::<RepairedPoints>());
/// ```
#[derive(Debug, Default, Clone, Copy)]
pub struct SegmentRepairPlugin;

impl TrackPlugin for SegmentRepairPlugin {
    fn build(&self, pipeline: &mut Pipeline) {
        pipeline
            .world_mut()
            .init_resource::<repair::RepairedPoints>();
        pipeline.add_systems(
            repair::repair_jumps
                .in_set(TrackSystems::Snap)
                .after(track_segments),
        );
    }
}

/// Pair points written out blended with a pose-space model of each, learnt
/// over the take's first seconds: [`point_model::refine_points`] in the Snap
/// stage, after [`track_segments`] and [`repair::repair_jumps`] (add
/// [`SegmentPosePlugin`] too).
///
/// ```
/// use voltrack_core::{Pipeline, TrackPlugin};
/// use voltrack_track::segments::{PointModelPlugin, SegmentPosePlugin};
/// use voltrack_track::segments::point_model::PointModels;
///
/// let mut pipeline = Pipeline::new();
/// SegmentPosePlugin.build(&mut pipeline);
/// PointModelPlugin.build(&mut pipeline);
/// assert!(pipeline.world_mut().contains_resource::<PointModels>());
/// ```
#[derive(Debug, Default, Clone, Copy)]
pub struct PointModelPlugin;

impl TrackPlugin for PointModelPlugin {
    fn build(&self, pipeline: &mut Pipeline) {
        pipeline
            .world_mut()
            .init_resource::<point_model::PointModels>();
        pipeline.add_systems(
            point_model::refine_points
                .in_set(TrackSystems::Snap)
                .after(track_segments)
                .after(repair::repair_jumps),
        );
    }
}
