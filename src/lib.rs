#![doc = include_str!("../README.md")]

pub mod tracker;

pub use tracker::{Method, RunError, Tracker, TrackerBuilder};
pub use voltrack_core as core;
pub use voltrack_export as export;
pub use voltrack_io as io;
pub use voltrack_spatial as spatial;
pub use voltrack_track as track;

/// The names a pipeline built in code usually needs.
pub mod prelude {
    pub use crate::{Method, Tracker, TrackerBuilder};
    pub use voltrack_core::prelude::*;
    pub use voltrack_export::{KeyframePlugin, Trajectories};
    pub use voltrack_io::{Calibration, FrameSource, LoadPlugin, ObjSequence};
    pub use voltrack_spatial::{
        BvhIndexPlugin, ClosestPointSnapPlugin, SurfaceHit, SurfaceIndex, SurfaceQuery, TriangleBvh,
    };
    pub use voltrack_track::{MidpointCentroidPlugin, PaperProjectionPlugin};
}
