//! voltrack's Project and Centroid stages.
//!
//! [`paper`] is the published method, implemented exactly so anyone can
//! reproduce it; better trackers sit beside it as other plugins.

pub mod paper;

pub use paper::{
    MidpointCentroidPlugin, PaperProjectionPlugin, centroid_of_midpoints, paper_kinematics,
    project_constant_acceleration,
};
