//! Sequences of frames: listing one-file-per-frame inputs in natural order,
//! parsing a few files ahead on worker threads, and decoding any source ahead
//! on a background thread ([`Prefetch`]).

pub(crate) mod files;
mod list;
mod prefetch;

pub use list::{list_frames, missing_frames, natural_cmp};
pub use prefetch::{DecodeTime, Prefetch};
