//! Scores voltrack results against synthetic ground truth.
//!
//! [`evaluate`] reads a truth root and a result folder, matches them frame by frame and joint by joint
//! and returns the joint-centre and surface-point errors with their summaries:
//!
//! - truth root: `meta.json` ([`TruthMeta`]), `truth/joints.csv` (`frame,time,joint,x,y,z`, every skin
//!   joint, every frame) and `truth/points.csv` (`frame,time,joint,point,x,y,z`, the true position of each
//!   calibrated surface point);
//! - result folder (as `voltrack track` writes it): `joints.csv` (`frame,time,joint,x,y,z`) and
//!   `points.csv` (`frame,time,joint,point,x,y,z,snap_distance`), `point` being `a` or `b`; further
//!   columns after these (`filled`, confidences) are read past.
//!
//! Coordinates are metres; errors are reported in millimetres and as a percentage of `height_m`. Each
//! summary ([`ErrorStats`]) holds RMSE, mean, median, 95th percentile (linear between ranks), maximum and
//! the error-growth ratio: the mean over the last 10 % of frames divided by the mean over the first
//! 10 %, the latter floored at [`GROWTH_FLOOR_MM`] because the first frames sit next to the calibration
//! and can have almost no error. A second ratio, `growthN`, floors it at twice the noise level (at least
//! 1 mm, [`noise_growth_floor_mm`]), below which the first frames' error says nothing about tracking.
//!
//! The [`mod@write`] module writes `errors.csv`, `summary.csv` and `summary.txt` (the [`table`]), [`plot`]
//! draws the PNG charts with a bundled font, [`floors`] makes the two no-tracking floors of a generated
//! case, and [`report`] runs a matrix of generated cases through a tracker and tabulates their scores.
//! [`angles`] scores a result's `angles.csv` against the truth's `truth/angles.csv` (RMSE per joint and
//! angle).

pub mod angles;
mod error;
mod evaluate;
pub mod floors;
mod meta;
pub mod plot;
mod read;
pub mod report;
mod stats;
pub mod table;
pub mod write;

pub use error::{EvalError, PointLabel};
pub use evaluate::{
    ALL_JOINTS, Evaluation, FolderPaths, FrameStamp, JointFrameError, JointSummary, evaluate,
};
pub use meta::TruthMeta;
pub use read::{JOINTS_HEADER, RESULT_POINTS_HEADER, TRUTH_POINTS_HEADER};
pub use stats::{
    ErrorStats, GROWTH_FLOOR_MM, growth_ratio, growth_window_frames, noise_growth_floor_mm,
    percentile,
};
