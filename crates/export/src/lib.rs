//! voltrack's Keyframe stage and the writers of its trajectories.
//!
//! [`KeyframePlugin`] records every joint and every tracked point at every
//! frame on their entities; [`Trajectories::from_world`] gathers them and the
//! writers turn them into files: `joints.csv` (`frame,time,joint,x,y,z`),
//! `points.csv` (`frame,time,joint,point,x,y,z,snap_distance`) and
//! `trajectories.json`. Coordinates are in the mesh's units, at full `f32`
//! precision (they read back bit for bit).

mod keyframe;
mod trajectories;
mod writers;

pub use keyframe::{KeyframePlugin, record_keyframes};
pub use trajectories::{JointTrajectory, Trajectories};
pub use writers::{ExportError, joints_csv, points_csv, trajectories_json, write_all};
