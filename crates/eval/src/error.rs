//! The scorer's error type: every variant names the file and, where there is one, the line, frame and joint.

use std::path::PathBuf;

/// Which surface point of a pair a row describes (`a` or `b` in the CSV files).
pub type PointLabel = char;

/// Everything that can go wrong while reading, matching or writing evaluation files.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A file or folder could not be read, created or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
    /// The CSV reader could not split the file into records (bad UTF-8, I/O failure mid-file).
    #[error("{}:{line}: cannot read CSV record: {source}", path.display())]
    Csv {
        /// The CSV file.
        path: PathBuf,
        /// 1-based line of the record that failed (0 if unknown).
        line: u64,
        /// The underlying error.
        #[source]
        source: csv::Error,
    },
    /// The header line is not the one the format prescribes.
    #[error("{}: header is `{found}`, expected `{expected}`", path.display())]
    Header {
        /// The CSV file.
        path: PathBuf,
        /// The prescribed header.
        expected: String,
        /// The header found in the file.
        found: String,
    },
    /// The file has a header but no data rows.
    #[error("{}: no data rows", path.display())]
    Empty {
        /// The CSV file.
        path: PathBuf,
    },
    /// A row has the wrong number of fields.
    #[error("{}:{line}: {found} fields, expected {expected}", path.display())]
    FieldCount {
        /// The CSV file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// Fields the header prescribes.
        expected: usize,
        /// Fields found on the line.
        found: usize,
    },
    /// A field that must be a number (or a frame index, or a point label) is not.
    #[error("{}:{line}: field `{field}` is `{value}`, expected {expected}", path.display())]
    BadField {
        /// The CSV file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// Column name.
        field: &'static str,
        /// The text found.
        value: String,
        /// What the field should hold.
        expected: &'static str,
    },
    /// A coordinate or time is NaN or infinite.
    #[error("{}:{line}: frame {frame}, joint `{joint}`: field `{field}` is not finite ({value})", path.display())]
    NonFinite {
        /// The CSV file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// Frame of the row.
        frame: usize,
        /// Joint of the row.
        joint: String,
        /// Column name.
        field: &'static str,
        /// The value read.
        value: f64,
    },
    /// The same frame/joint(/point) appears twice.
    #[error("{}:{line}: frame {frame}, joint `{joint}`{}: duplicate row", path.display(), point_suffix(*point))]
    DuplicateRow {
        /// The CSV file.
        path: PathBuf,
        /// 1-based line number of the second occurrence.
        line: u64,
        /// Frame of the row.
        frame: usize,
        /// Joint of the row.
        joint: String,
        /// Point label for points files.
        point: Option<PointLabel>,
    },
    /// Rows of one frame disagree on the frame's time.
    #[error("{}:{line}: frame {frame}, joint `{joint}`: time {time_s} s differs from the frame's first row ({first_time_s} s)", path.display())]
    InconsistentTime {
        /// The CSV file.
        path: PathBuf,
        /// 1-based line number.
        line: u64,
        /// Frame of the row.
        frame: usize,
        /// Joint of the row.
        joint: String,
        /// Time on this row.
        time_s: f64,
        /// Time on the frame's first row.
        first_time_s: f64,
    },
    /// `meta.json` could not be parsed.
    #[error("{}: {source}", path.display())]
    Meta {
        /// The meta file.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: serde_json::Error,
    },
    /// `meta.json` parsed but holds an unusable value or disagrees with the truth files.
    #[error("{}: {what}", path.display())]
    MetaInvalid {
        /// The meta file.
        path: PathBuf,
        /// What is wrong.
        what: String,
    },
    /// Truth and result cover a different number of frames.
    #[error("{} has {truth_frames} frames but {} has {result_frames}", truth_path.display(), result_path.display())]
    FrameCountMismatch {
        /// The truth file.
        truth_path: PathBuf,
        /// Frames in the truth file.
        truth_frames: usize,
        /// The result file.
        result_path: PathBuf,
        /// Frames in the result file.
        result_frames: usize,
    },
    /// A frame present in one file is absent from the other.
    #[error("{}: frame {frame} is missing (it is in {})", path.display(), other_path.display())]
    FrameMissing {
        /// The file lacking the frame.
        path: PathBuf,
        /// The frame number.
        frame: usize,
        /// The file that has it.
        other_path: PathBuf,
    },
    /// Truth and result give different times for the same frame number.
    #[error("{}: frame {frame}, joint `{joint}`: time {result_time_s} s but the truth says {truth_time_s} s", result_path.display())]
    TimeMismatch {
        /// The result file.
        result_path: PathBuf,
        /// The frame number.
        frame: usize,
        /// First joint of the frame (for locating the row).
        joint: String,
        /// The truth's time.
        truth_time_s: f64,
        /// The result's time.
        result_time_s: f64,
    },
    /// The result tracks a joint the truth has never heard of.
    #[error("{}: frame {frame}, joint `{joint}` is not a joint of the truth ({})", result_path.display(), truth_path.display())]
    UnknownJoint {
        /// The result file.
        result_path: PathBuf,
        /// The truth file searched.
        truth_path: PathBuf,
        /// First frame the joint appears in.
        frame: usize,
        /// The joint name.
        joint: String,
    },
    /// A calibrated joint of the truth is absent from the result.
    #[error("{}: calibrated joint `{joint}` (listed in {}) has no rows", result_path.display(), meta_path.display())]
    CalibratedJointMissing {
        /// The result file.
        result_path: PathBuf,
        /// The meta file listing the joint.
        meta_path: PathBuf,
        /// The joint name.
        joint: String,
    },
    /// A row that must exist for the frame/joint(/point) is missing.
    #[error("{}: frame {frame}, joint `{joint}`{}: row missing", path.display(), point_suffix(*point))]
    MissingRow {
        /// The file lacking the row.
        path: PathBuf,
        /// The frame number.
        frame: usize,
        /// The joint name.
        joint: String,
        /// Point label for points files.
        point: Option<PointLabel>,
    },
    /// An `angles.csv` row cannot be used.
    #[error("{}:{line}: {what}", path.display())]
    Angles {
        /// The angles file.
        path: PathBuf,
        /// 1-based line.
        line: u64,
        /// What is wrong.
        what: String,
    },
    /// A PNG plot could not be drawn or encoded.
    #[error("{}: cannot draw plot: {what}", path.display())]
    Plot {
        /// The PNG file.
        path: PathBuf,
        /// What went wrong.
        what: String,
    },
}

fn point_suffix(point: Option<PointLabel>) -> String {
    point.map(|p| format!(", point {p}")).unwrap_or_default()
}

impl EvalError {
    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Self::Io {
            path: path.into(),
            source,
        }
    }
}
