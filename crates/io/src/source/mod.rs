//! The one trait every format implements, and what every source shares:
//! frame checks, topology keys, and frames held in memory.

use voltrack_core::MeshFrame;

use crate::IoError;

mod memory;
mod topology;
mod validate;

pub use memory::MemorySource;
pub use topology::TopologyTracker;
pub use validate::validate_frame;

/// A sequence of mesh frames, decoded one at a time.
///
/// Each frame comes with its index, time, origin and [`TopologyKey`](voltrack_core::TopologyKey)
/// filled in; two consecutive frames share a key exactly when they have the
/// same vertex count and identical triangles. Frames are validated
/// ([`validate_frame`](crate::validate_frame)) before they are returned.
///
/// `Send` so that [`Prefetch`](crate::Prefetch) can decode ahead on another thread.
pub trait FrameSource: Send {
    /// The next frame, or `None` after the last one. After an error the source
    /// may return `None`.
    fn next_frame(&mut self) -> Option<Result<MeshFrame, IoError>>;

    /// How many frames the sequence has, if known up front.
    fn frame_count_hint(&self) -> Option<usize> {
        None
    }

    /// A short description for logs (`"270 OBJ files in captures/"`).
    fn describe(&self) -> String;
}

impl<S: FrameSource + ?Sized> FrameSource for Box<S> {
    fn next_frame(&mut self) -> Option<Result<MeshFrame, IoError>> {
        (**self).next_frame()
    }
    fn frame_count_hint(&self) -> Option<usize> {
        (**self).frame_count_hint()
    }
    fn describe(&self) -> String {
        (**self).describe()
    }
}
