//! Scores voltrack results against synthetic ground truth.
//!
//! [`evaluate`] reads a truth folder (`meta.json`, `truth/joints.csv`, `truth/points.csv`) and a result
//! folder (`joints.csv`, `points.csv`), matches them frame by frame and joint by joint and returns the
//! joint-centre and surface-point errors with their summaries. The [`write`] module writes `errors.csv`,
//! `summary.csv` and the text table, [`plot`] draws the PNG charts, and [`report`] runs a matrix of
//! generated cases through a tracker and tabulates the scores.

mod error;
mod evaluate;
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
pub use stats::{ErrorStats, GROWTH_FLOOR_MM, growth_ratio, growth_window_frames, percentile};
