//! Decoding frames ahead on a background thread.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, bounded};
use voltrack_core::{FramePrep, MeshFrame, PreparedFrame, run_preps};

use crate::{FrameSource, IoError};

/// Wraps a source so that its frames are decoded on another thread, at most
/// `depth` frames ahead (a bounded channel gives back-pressure, so memory
/// stays flat however long the sequence).
///
/// Each frame can also be handed to [`FramePrep`]s on that thread
/// ([`Prefetch::with_preps`]); [`Prefetch::next_prepared`] gives their results
/// with the frame.
///
/// Dropping the `Prefetch` stops the thread after the frame it is decoding.
pub struct Prefetch {
    frames: Receiver<Result<(MeshFrame, PreparedFrame), IoError>>,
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
    pub fn new(source: impl FrameSource + 'static, depth: usize) -> Self {
        Self::with_preps(source, depth, Vec::new())
    }

    /// Starts decoding `source` on a new thread, which also runs `preps` on
    /// each frame (their time counts as decoding time).
    pub fn with_preps(
        mut source: impl FrameSource + 'static,
        depth: usize,
        mut preps: Vec<Box<dyn FramePrep>>,
    ) -> Self {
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
                    let frame = frame.map(|frame| {
                        let prepared = run_preps(&mut preps, &frame);
                        (frame, prepared)
                    });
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

    /// The next frame with what the preps made of it.
    pub fn next_prepared(&mut self) -> Option<Result<(MeshFrame, PreparedFrame), IoError>> {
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
}

impl FrameSource for Prefetch {
    fn next_frame(&mut self) -> Option<Result<MeshFrame, IoError>> {
        self.next_prepared()
            .map(|frame| frame.map(|(frame, _)| frame))
    }

    fn frame_count_hint(&self) -> Option<usize> {
        self.hint
    }

    fn describe(&self) -> String {
        self.description.clone()
    }
}

#[cfg(test)]
mod tests {
    use std::any::Any;

    use voltrack_core::{FramePrep, MeshFrame, TopologyKey};

    use super::*;
    use crate::MemorySource;

    /// Hands over the index of each frame and how many frames it saw before.
    struct Counts(usize);
    impl FramePrep for Counts {
        fn prepare(&mut self, frame: &MeshFrame) -> Option<Box<dyn Any + Send + Sync>> {
            self.0 += 1;
            Some(Box::new((frame.frame_index, self.0)))
        }
    }

    fn frames(n: usize) -> Vec<MeshFrame> {
        (0..n)
            .map(|i| MeshFrame {
                positions: vec![glam::Vec3::ZERO, glam::Vec3::X, glam::Vec3::Y],
                triangles: vec![[0, 1, 2]],
                topology: TopologyKey(0),
                frame_index: i,
                time_s: i as f64,
                origin: format!("frame {i}"),
            })
            .collect()
    }

    #[test]
    fn preps_run_in_order_and_their_results_come_with_their_frame() {
        let mut prefetch = Prefetch::with_preps(
            MemorySource::new(frames(7), 1.0),
            2,
            vec![Box::new(Counts(0))],
        );
        let mut seen = 0;
        while let Some(next) = prefetch.next_prepared() {
            let (frame, mut prepared) = next.unwrap();
            assert_eq!(
                prepared.take::<(usize, usize)>(),
                Some((frame.frame_index, frame.frame_index + 1))
            );
            seen += 1;
        }
        assert_eq!(seen, 7);
    }
}
