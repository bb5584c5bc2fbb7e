//! Errors of the sources, each naming the file (and frame or line) that failed.

use std::path::PathBuf;

/// Something a source could not read.
#[derive(Debug, thiserror::Error)]
pub enum IoError {
    /// The file could not be opened or read.
    #[error("{path}: {source}", path = path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The input names no frames.
    #[error("{input}: {message}")]
    NoFrames {
        /// The folder, glob or archive given.
        input: String,
        /// What was looked for.
        message: String,
    },
    /// The file is not valid in its format.
    #[error("{path}{line}: {message}", path = path.display(), line = line.map(|l| format!(":{l}")).unwrap_or_default())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line, for text formats, when known.
        line: Option<usize>,
        /// What is wrong.
        message: String,
    },
    /// The file parsed but its mesh cannot be tracked on.
    #[error("frame {frame} ({origin}): {message}")]
    InvalidFrame {
        /// Frame index.
        frame: usize,
        /// Where the frame came from.
        origin: String,
        /// What is wrong.
        message: String,
    },
    /// The file is of a kind or variant this reader does not handle.
    #[error("{path}: {message}", path = path.display())]
    Unsupported {
        /// The file.
        path: PathBuf,
        /// What is not supported and what to do instead.
        message: String,
    },
    /// The calibration file is invalid.
    #[error("{path}: {message}", path = path.display())]
    Calibration {
        /// The calibration file.
        path: PathBuf,
        /// What is wrong.
        message: String,
    },
    /// An Alembic archive is malformed, or lacks what the reader needs.
    #[error("{path}: {at}: {message}", path = path.display())]
    Alembic {
        /// The archive.
        path: PathBuf,
        /// Where in the archive: an object path, a property (`/xf/mesh .geom/P`), or `archive`.
        at: String,
        /// What is wrong.
        message: String,
    },
    /// A container holds several meshes and none was chosen.
    #[error("{path}: archive: {reason}; choose one of: {candidates}", path = path.display(), candidates = candidates.join(", "))]
    ChooseObject {
        /// The archive.
        path: PathBuf,
        /// Why no mesh could be picked on its own.
        reason: String,
        /// The object paths to choose from.
        candidates: Vec<String>,
    },
}
