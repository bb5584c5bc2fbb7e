//! voltrack's Keyframe stage, the writers of its trajectories, joint angles
//! and filtering.
//!
//! [`KeyframePlugin`] records every joint and every tracked point at every
//! frame on their entities; [`Trajectories::from_world`] gathers them and the
//! writers turn them into files. With a [`KeyframeSpill`] the frames go to a
//! file instead, and [`write_all_spilled`] streams the CSV and JSON outputs
//! from it, so memory stays flat however long the take:
//!
//! - `joints.csv` (`frame,time,joint,x,y,z,...`), `points.csv` and
//!   `trajectories.json` ([`write_all`]), in the mesh's units at full `f32`
//!   precision (they read back bit for bit);
//! - TRC, C3D, BVH, GLB and Alembic ([`formats`]), each a [`TrajectoryWriter`];
//! - joint angles for `angles.csv` ([`angles`]).
//!
//! [`PostProcess`] fills flagged frames with a cubic spline ([`gap_fill`]) and
//! low-passes with a zero-lag Butterworth ([`butterworth`]) before writing.

pub mod angles;
pub mod butterworth;
pub mod formats;
pub mod gap_fill;
mod keyframe;
pub mod markers;
mod options;
mod postprocess;
pub mod spill;
mod trajectories;
mod writers;

pub use angles::{AngleInput, AngleKind, AngleSeries, angles_csv, joint_angles};
pub use formats::{Format, TrajectoryWriter, write_formats};
pub use keyframe::{KeyframePlugin, record_keyframes, spill_keyframes};
pub use options::{ExportOptions, LengthUnit, Skeleton, UpAxis};
pub use postprocess::{PostProcess, PostProcessError};
pub use spill::{JointSample, KeyframeSpill, Series, SpillError, SpilledRun};
pub use trajectories::{JointTrajectory, Trajectories};
pub use writers::{
    ExportError, joints_csv, points_csv, trajectories_json, write_all, write_all_spilled,
    write_json, write_json_spilled,
};
