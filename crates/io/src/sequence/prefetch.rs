//! Decoding frames ahead on a background thread.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use crossbeam_channel::{Receiver, Sender, bounded};
use voltrack_core::{FramePrep, MeshFrame, PreparedFrame, run_preps};

use crate::{FrameSource, IoError};

/// Wraps a source so that its frames are decoded on another thread, at most
/// `depth` frames ahead (a bounded channel gives back-pressure, so memory
/// stays flat however long the sequence).
///
/// Each frame can also be handed to [`FramePrep`]s ([`Prefetch::with_preps`])
/// on a thread of their own after the decoding one, so that a slow decoder
/// (text formats) and the preps share the cores with the pipeline instead of
/// queueing on one; [`Prefetch::next_prepared`] gives their results with the
/// frame.
///
/// Dropping the `Prefetch` stops the threads after the frame each is on.
pub struct Prefetch {
    frames: Receiver<Result<(MeshFrame, PreparedFrame), IoError>>,
    hint: Option<usize>,
    description: String,
    workers: Vec<JoinHandle<()>>,
    /// A thread could not be started: said on the first read.
    spawn_error: Option<String>,
    decode_nanos: Arc<AtomicU64>,
}

/// Time a [`Prefetch`]'s threads spent decoding and preparing, shared with whoever watches it.
#[derive(Debug, Clone, Default)]
pub struct DecodeTime(Arc<AtomicU64>);

impl DecodeTime {
    /// Time spent so far.
    #[must_use]
    pub fn get(&self) -> Duration {
        Duration::from_nanos(self.0.load(Ordering::Relaxed))
    }
}

/// Runs `work`, timing it, and sends what it gives on: `false` at the end
/// of the frames, after a failure, or once the receiver is gone.
fn timed<T, E>(
    busy: &AtomicU64,
    tx: &Sender<Result<T, E>>,
    work: impl FnOnce() -> Option<Result<T, E>>,
) -> bool {
    let started = Instant::now();
    let Some(item) = work() else {
        return false;
    };
    busy.fetch_add(started.elapsed().as_nanos() as u64, Ordering::Relaxed);
    let failed = item.is_err();
    // The receiver is gone: the pipeline stopped early.
    tx.send(item).is_ok() && !failed
}

impl Prefetch {
    /// Starts decoding `source` on a new thread.
    pub fn new(source: impl FrameSource + 'static, depth: usize) -> Self {
        Self::with_preps(source, depth, Vec::new())
    }

    /// Starts decoding `source` on a new thread, and running `preps` on each
    /// decoded frame on another when there are any (their time counts as
    /// decoding time).
    pub fn with_preps(
        mut source: impl FrameSource + 'static,
        depth: usize,
        mut preps: Vec<Box<dyn FramePrep>>,
    ) -> Self {
        let depth = depth.max(1);
        let hint = source.frame_count_hint();
        let description = source.describe();
        let decode_nanos = Arc::new(AtomicU64::new(0));
        let (tx, frames) = bounded(depth);
        let mut workers = Vec::new();
        let mut spawn_error = None;
        let mut spawn =
            |name: &str, work: Box<dyn FnOnce() + Send>| match std::thread::Builder::new()
                .name(name.into())
                .spawn(work)
            {
                Ok(handle) => workers.push(handle),
                Err(e) => spawn_error = Some(format!("could not start the {name} thread: {e}")),
            };
        let busy = Arc::clone(&decode_nanos);
        if preps.is_empty() {
            spawn(
                "voltrack-decode",
                Box::new(move || {
                    while timed(&busy, &tx, || {
                        let frame = source.next_frame()?;
                        Some(frame.map(|f| (f, PreparedFrame::default())))
                    }) {}
                }),
            );
        } else {
            let (decoded_tx, decoded) = bounded::<Result<MeshFrame, IoError>>(depth);
            let prep_busy = Arc::clone(&decode_nanos);
            spawn(
                "voltrack-decode",
                Box::new(
                    move || {
                        while timed(&busy, &decoded_tx, || source.next_frame()) {}
                    },
                ),
            );
            spawn(
                "voltrack-prepare",
                Box::new(move || {
                    for frame in decoded {
                        let keep_on = timed(&prep_busy, &tx, || {
                            Some(frame.map(|frame| {
                                let prepared = run_preps(&mut preps, &frame);
                                (frame, prepared)
                            }))
                        });
                        if !keep_on {
                            break;
                        }
                    }
                }),
            );
        }
        Self {
            frames,
            hint,
            description,
            workers,
            spawn_error,
            decode_nanos,
        }
    }

    /// A handle on the time the background threads spend decoding and preparing.
    #[must_use]
    pub fn decode_time(&self) -> DecodeTime {
        DecodeTime(Arc::clone(&self.decode_nanos))
    }

    /// The next frame with what the preps made of it.
    pub fn next_prepared(&mut self) -> Option<Result<(MeshFrame, PreparedFrame), IoError>> {
        match self.frames.recv() {
            Ok(frame) => Some(frame),
            Err(_) => {
                let message = self.spawn_error.take().or_else(|| {
                    // Join every thread, not just up to the first that panicked.
                    let mut panicked = None;
                    for worker in self.workers.drain(..) {
                        let name = worker.thread().name().unwrap_or("background").to_owned();
                        if worker.join().is_err() {
                            panicked.get_or_insert(name);
                        }
                    }
                    panicked.map(|name| format!("the {name} thread stopped unexpectedly"))
                })?;
                Some(Err(IoError::NoFrames {
                    input: self.description.clone(),
                    message,
                }))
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

    /// Panics on the third frame.
    struct Breaks;
    impl FramePrep for Breaks {
        fn prepare(&mut self, frame: &MeshFrame) -> Option<Box<dyn Any + Send + Sync>> {
            assert!(frame.frame_index < 2, "a prep that breaks");
            None
        }
    }

    #[test]
    fn a_prep_that_panics_ends_the_frames_with_an_error_not_silently() {
        let mut prefetch =
            Prefetch::with_preps(MemorySource::new(frames(5), 1.0), 2, vec![Box::new(Breaks)]);
        assert!(prefetch.next_prepared().unwrap().is_ok());
        assert!(prefetch.next_prepared().unwrap().is_ok());
        let err = prefetch.next_prepared().unwrap().unwrap_err();
        assert!(err.to_string().contains("stopped unexpectedly"), "{err}");
        assert!(prefetch.next_prepared().is_none());
    }

    #[test]
    fn a_decoding_error_passes_the_preps_and_ends_the_frames() {
        let mut bad = frames(4);
        bad[2].positions[0].x = f32::NAN;
        let mut prefetch =
            Prefetch::with_preps(MemorySource::new(bad, 1.0), 2, vec![Box::new(Counts(0))]);
        assert!(prefetch.next_prepared().unwrap().is_ok());
        assert!(prefetch.next_prepared().unwrap().is_ok());
        assert!(prefetch.next_prepared().unwrap().is_err());
        assert!(prefetch.next_prepared().is_none());
    }
}
