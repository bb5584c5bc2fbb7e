//! What every one-file-per-frame format shares: listing, timing, topology keys.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};

use crossbeam_channel::{Receiver, Sender, bounded, unbounded};
use glam::Vec3;
use voltrack_core::MeshFrame;

use crate::sequence::list_frames;
use crate::{FrameSource, IoError, TopologyTracker, validate_frame};

/// Reads one file's vertices (in file order) and triangles.
pub(crate) type ReadMesh = fn(&Path) -> Result<(Vec<Vec3>, Vec<[u32; 3]>), IoError>;

type Parsed = Result<(Vec<Vec3>, Vec<[u32; 3]>), IoError>;
type Job = (PathBuf, ReadMesh, Sender<Parsed>);

/// Parses the next few files on worker threads while the current one is used:
/// text formats cost far more to parse than to track, and files parse
/// independently. Frames still come out in order, and topology keys and checks
/// stay sequential.
struct ReadAhead {
    jobs: Sender<Job>,
    in_flight: VecDeque<Receiver<Parsed>>,
    depth: usize,
}

impl ReadAhead {
    fn new(threads: Option<usize>) -> Self {
        let workers = threads
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
            .max(1);
        let (jobs, queue) = unbounded::<Job>();
        for i in 0..workers {
            let queue = queue.clone();
            // Workers end when the sequence (and with it `jobs`) is dropped.
            let _ = std::thread::Builder::new()
                .name(format!("voltrack-parse-{i}"))
                .spawn(move || {
                    while let Ok((path, read, reply)) = queue.recv() {
                        let _ = reply.send(read(&path));
                    }
                });
        }
        Self {
            jobs,
            in_flight: VecDeque::new(),
            depth: workers + 1,
        }
    }
}

impl std::fmt::Debug for ReadAhead {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ReadAhead")
            .field("in_flight", &self.in_flight.len())
            .finish()
    }
}

/// A folder or glob of mesh files, one frame each, in natural order.
#[derive(Debug)]
pub(crate) struct FileSequence {
    files: Vec<PathBuf>,
    next: usize,
    issued: usize,
    fps: f64,
    topology: TopologyTracker,
    failed: bool,
    format: &'static str,
    read: ReadMesh,
    read_ahead: Option<ReadAhead>,
    threads: Option<usize>,
}

impl FileSequence {
    /// Lists the `extension` files of `input`; frame `i` is at `i / fps` seconds.
    pub(crate) fn open(
        input: &Path,
        fps: f64,
        extension: &str,
        format: &'static str,
        read: ReadMesh,
    ) -> Result<Self, IoError> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(IoError::NoFrames {
                input: input.display().to_string(),
                message: format!("the frame rate must be positive, not {fps}"),
            });
        }
        let files = list_frames(input, &[extension])?;
        let missing = crate::sequence::missing_frames(&files);
        if let Some(first) = missing.first() {
            tracing::warn!(
                "{}: {} frame file{} missing from the numbering ({}{}); the frames after a gap are timed as if it were not there",
                input.display(),
                missing.len(),
                if missing.len() == 1 { " is" } else { "s are" },
                if missing.len() == 1 {
                    first.clone()
                } else {
                    missing[..missing.len().min(5)].join(", ")
                },
                if missing.len() > 5 { ", ..." } else { "" },
            );
        }
        Ok(Self {
            files,
            next: 0,
            issued: 0,
            fps,
            topology: TopologyTracker::default(),
            failed: false,
            format,
            read,
            read_ahead: None,
            threads: None,
        })
    }

    /// Parses on `threads` worker threads (`None`: one per core). Frames do not depend on it.
    pub(crate) fn set_threads(&mut self, threads: Option<usize>) {
        self.threads = threads;
        self.read_ahead = None;
    }

    pub(crate) fn files(&self) -> &[PathBuf] {
        &self.files
    }

    /// The parsed geometry of frame `index` (the next in order), parsing a few
    /// files ahead on the worker threads.
    fn parse(&mut self, index: usize) -> Parsed {
        let threads = self.threads;
        let ahead = self
            .read_ahead
            .get_or_insert_with(|| ReadAhead::new(threads));
        while self.issued < self.files.len() && self.issued < index + ahead.depth {
            let (reply, result) = bounded(1);
            let job = (self.files[self.issued].clone(), self.read, reply);
            if ahead.jobs.send(job).is_err() {
                break;
            }
            ahead.in_flight.push_back(result);
            self.issued += 1;
        }
        match ahead.in_flight.pop_front().map(|r| r.recv()) {
            Some(Ok(parsed)) => parsed,
            // No worker could be started, or one stopped: parse here instead.
            _ => {
                self.read_ahead = None;
                self.issued = index + 1;
                (self.read)(&self.files[index])
            }
        }
    }

    fn read(&mut self, index: usize) -> Result<MeshFrame, IoError> {
        let (positions, triangles) = self.parse(index)?;
        let path = &self.files[index];
        let frame = MeshFrame {
            topology: self.topology.key_for(positions.len(), &triangles),
            positions,
            triangles,
            frame_index: index,
            time_s: index as f64 / self.fps,
            origin: path.display().to_string(),
        };
        validate_frame(&frame)?;
        Ok(frame)
    }
}

impl FrameSource for FileSequence {
    fn next_frame(&mut self) -> Option<Result<MeshFrame, IoError>> {
        if self.failed || self.next >= self.files.len() {
            return None;
        }
        let index = self.next;
        self.next += 1;
        let frame = self.read(index);
        self.failed = frame.is_err();
        Some(frame)
    }

    fn frame_count_hint(&self) -> Option<usize> {
        Some(self.files.len())
    }

    fn describe(&self) -> String {
        let dir = self
            .files
            .first()
            .and_then(|f| f.parent())
            .map(|d| d.display().to_string())
            .unwrap_or_default();
        format!("{} {} files in {dir}", self.files.len(), self.format)
    }
}

/// Declares a public per-format sequence type over [`FileSequence`].
macro_rules! file_sequence_type {
    ($(#[$doc:meta])* $name:ident, $extension:literal, $format:literal, $read:expr) => {
        $(#[$doc])*
        #[derive(Debug)]
        pub struct $name(crate::sequence::files::FileSequence);

        impl $name {
            #[doc = concat!("Lists the frames of `input` (a folder, a glob such as `take/f_*.", $extension, "`, or one file).")]
            /// Frame `i` is at time `i / fps` seconds.
            pub fn open(input: &std::path::Path, fps: f64) -> Result<Self, crate::IoError> {
                crate::sequence::files::FileSequence::open(input, fps, $extension, $format, $read).map(Self)
            }

            /// Parses on `threads` worker threads (`None`: one per core); the frames do not depend on it.
            #[must_use]
            pub fn with_threads(mut self, threads: Option<usize>) -> Self {
                self.0.set_threads(threads);
                self
            }

            /// The files, in frame order.
            #[must_use]
            pub fn files(&self) -> &[std::path::PathBuf] {
                self.0.files()
            }
        }

        impl crate::FrameSource for $name {
            fn next_frame(&mut self) -> Option<Result<voltrack_core::MeshFrame, crate::IoError>> {
                self.0.next_frame()
            }
            fn frame_count_hint(&self) -> Option<usize> {
                self.0.frame_count_hint()
            }
            fn describe(&self) -> String {
                self.0.describe()
            }
        }
    };
}
pub(crate) use file_sequence_type;
