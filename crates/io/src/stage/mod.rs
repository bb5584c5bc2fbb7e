//! The Load stage: where decoded frames enter the tracking pipeline.

mod load;

pub use load::{DecodeStats, FrameFeed, LoadPlugin, PREFETCH_FRAMES, load_next_frame};
