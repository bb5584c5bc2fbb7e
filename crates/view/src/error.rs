//! What the viewer can fail at, each naming the file or request at fault.

use std::path::PathBuf;

/// A viewer error.
#[derive(Debug, thiserror::Error)]
pub enum ViewError {
    /// The sequence could not be opened or a frame not decoded.
    #[error(transparent)]
    Io(#[from] voltrack_io::IoError),
    /// A frame beyond the sequence was asked for.
    #[error("frame {frame} does not exist: the sequence has {frame_count} frames")]
    NoSuchFrame {
        /// The frame asked for.
        frame: usize,
        /// Frames in the sequence.
        frame_count: usize,
    },
    /// A results or truth file is missing or malformed.
    #[error("{path}: {message}", path = path.display())]
    Tracks {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// A command-line choice cannot be used.
    #[error("{0}")]
    Options(String),
    /// The server could not listen.
    #[error("cannot listen on {address}: {message}")]
    Bind {
        /// The address tried.
        address: String,
        /// Why not.
        message: String,
    },
    /// "Suggest" found no pair.
    #[error("no pair suggested: {0}")]
    Suggest(String),
}
