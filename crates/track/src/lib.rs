//! voltrack's tracking methods: the Snap, Project and Centroid stages.
//!
//! - [`paper`] is the published method, implemented exactly so anyone can
//!   reproduce it.
//! - [`anchored`] is the default Snap stage: points anchored to the surface
//!   within a topology segment and carried across rebuilds by local
//!   registration, with normal-aware snapping and a confidence per point.
//! - [`centre`] holds Centroid stages beyond the midpoint.
//! - [`segments`] tracks body-segment poses from clusters of virtual
//!   markers, the reference that keeps joint centres from drifting.
//! - [`geometry`] has the rigid-motion tools they share.

pub mod anchored;
pub mod centre;
pub mod geometry;
pub mod paper;
pub mod segments;
#[cfg(test)]
mod test_meshes;

pub use anchored::{AnchoredSnapPlugin, anchored_snap};
pub use centre::{OffsetCentroidPlugin, offset_centroid};
pub use paper::{
    MidpointCentroidPlugin, PaperProjectionPlugin, centroid_of_midpoints, paper_kinematics,
    project_constant_acceleration,
};
pub use segments::{PointModelPlugin, SegmentPosePlugin, SegmentRepairPlugin};
