//! The ordered stages of a frame.

use bevy_ecs::prelude::*;

/// The stages every frame runs through, in this order.
///
/// These sets are the public API for stage implementations: a plugin adds its
/// systems to one of them, and a user swaps a stage by leaving its plugin out
/// or by [`Pipeline::replace_stage`](crate::Pipeline::replace_stage).
#[derive(SystemSet, Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum TrackSystems {
    /// Take the next decoded frame and put it on the mesh entity.
    Load,
    /// Rebuild the spatial index when the topology changed, refit it otherwise.
    RebuildIndex,
    /// Put each tracked point on the current surface.
    Snap,
    /// Update each point's kinematics and predict the next frame's position.
    Project,
    /// Compute each joint centre from its pairs.
    Centroid,
    /// Record joints and points for the writers.
    Keyframe,
}

impl TrackSystems {
    /// All stages, in run order.
    pub const ALL: [TrackSystems; 6] = [
        TrackSystems::Load,
        TrackSystems::RebuildIndex,
        TrackSystems::Snap,
        TrackSystems::Project,
        TrackSystems::Centroid,
        TrackSystems::Keyframe,
    ];
}
