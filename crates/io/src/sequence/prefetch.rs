//! Decoding frames ahead on a background thread.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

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
    decode_nanos: Arc<AtomicU64>,
}

/// Time a [`Prefetch`] thread spent decoding, shared with whoever watches it.
#[derive(Debug, Clone, Default)]
pub struct DecodeTime(Arc<AtomicU64>);

impl DecodeTime {
    /// Time spent decoding so far.
    #[must_use]
    pub fn get(&self) -> Duration {
        Duration::from_nanos(self.0.load(Ordering::Relaxed))
    }
}

impl Prefetch {
    /// Starts decoding `source` on a new thread.
    pub fn new(mut source: impl FrameSource + 'static, depth: usize) -> Self {
        let (tx, frames) = bounded(depth.max(1));
        let hint = source.frame_count_hint();
        let description = source.describe();
        let decode_nanos = Arc::new(AtomicU64::new(0));
        let busy = Arc::clone(&decode_nanos);
        let worker = std::thread::Builder::new()
            .name("voltrack-decode".into())
            .spawn(move || {
                loop {
                    let started = Instant::now();
                    let Some(frame) = source.next_frame() else {
                        break;
                    };
                    busy.fetch_add(started.elapsed().as_nanos() as u64, Ordering::Relaxed);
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
            decode_nanos,
        }
    }

    /// A handle on the time the background thread spends decoding.
    #[must_use]
    pub fn decode_time(&self) -> DecodeTime {
        DecodeTime(Arc::clone(&self.decode_nanos))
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
