//! voltrack: joint centres from volumetric motion-capture mesh sequences.
pub use voltrack_core as core;
