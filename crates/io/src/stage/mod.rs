//! The Load stage: where decoded frames enter the tracking pipeline.

mod load;

pub use load::{DecodeStats, FrameFeed, LoadPlugin, load_next_frame};
