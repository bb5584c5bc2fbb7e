//! Frames built in code.

use voltrack_core::MeshFrame;

use crate::{FrameSource, IoError, TopologyTracker, validate_frame};

/// A sequence held in memory: frames you built yourself, or another tool's.
///
/// Frame indices, times (`i / fps`) and topology keys are assigned here, so the
/// frames' own values for them are ignored.
#[derive(Debug)]
pub struct MemorySource {
    frames: std::vec::IntoIter<MeshFrame>,
    count: usize,
    next: usize,
    fps: f64,
    topology: TopologyTracker,
}

impl MemorySource {
    /// The frames, in order, at `fps` frames per second.
    #[must_use]
    pub fn new(frames: Vec<MeshFrame>, fps: f64) -> Self {
        Self {
            count: frames.len(),
            frames: frames.into_iter(),
            next: 0,
            fps,
            topology: TopologyTracker::default(),
        }
    }
}

impl FrameSource for MemorySource {
    fn next_frame(&mut self) -> Option<Result<MeshFrame, IoError>> {
        let mut frame = self.frames.next()?;
        frame.frame_index = self.next;
        frame.time_s = self.next as f64 / self.fps;
        frame.topology = self
            .topology
            .key_for(frame.positions.len(), &frame.triangles);
        if frame.origin.is_empty() {
            frame.origin = format!("frame {} in memory", self.next);
        }
        self.next += 1;
        Some(validate_frame(&frame).map(|()| frame))
    }

    fn frame_count_hint(&self) -> Option<usize> {
        Some(self.count)
    }

    fn describe(&self) -> String {
        format!("{} frames in memory", self.count)
    }
}
