//! Decoding frames ahead on a background thread.

use std::thread::JoinHandle;

use crossbeam_channel::{Receiver, bounded};
use voltrack_core::MeshFrame;

use crate::{FrameSource, IoError};

/// Wraps a source so that its frames are decoded on another thread, at most
/// `depth` frames ahead (a bounded channel gives back-pressure, so memory
/// stays flat however long the sequence).
///
/// Dropping the `Prefetch` stops the thread after the frame it is decoding.
pub struct Prefetch {
    frames: Receiver<Result<MeshFrame, IoError>>,
    hint: Option<usize>,
    description: String,
    worker: Option<JoinHandle<()>>,
}

impl Prefetch {
    /// Starts decoding `source` on a new thread.
    pub fn new(mut source: impl FrameSource + 'static, depth: usize) -> Self {
        let (tx, frames) = bounded(depth.max(1));
        let hint = source.frame_count_hint();
        let description = source.describe();
        let worker = std::thread::Builder::new()
            .name("voltrack-decode".into())
            .spawn(move || {
                while let Some(frame) = source.next_frame() {
                    let failed = frame.is_err();
                    // The receiver is gone: the pipeline stopped early.
                    if tx.send(frame).is_err() || failed {
                        break;
                    }
                }
            })
            .ok();
        Self {
            frames,
            hint,
            description,
            worker,
        }
    }
}

impl FrameSource for Prefetch {
    fn next_frame(&mut self) -> Option<Result<MeshFrame, IoError>> {
        match self.frames.recv() {
            Ok(frame) => Some(frame),
            Err(_) => {
                if let Some(worker) = self.worker.take()
                    && worker.join().is_err()
                {
                    return Some(Err(IoError::NoFrames {
                        input: self.description.clone(),
                        message: "the decoding thread stopped unexpectedly".into(),
                    }));
                }
                None
            }
        }
    }

    fn frame_count_hint(&self) -> Option<usize> {
        self.hint
    }

    fn describe(&self) -> String {
        self.description.clone()
    }
}
