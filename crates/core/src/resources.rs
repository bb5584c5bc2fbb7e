//! World-wide state shared by the stages.

use bevy_ecs::prelude::*;

/// Where the run is in the sequence. Load writes it; every other stage reads it.
#[derive(Resource, Debug, Clone, Default, PartialEq)]
pub struct SequenceClock {
    /// Index of the frame being processed, once one is loaded.
    pub frame: Option<usize>,
    /// Time of that frame in seconds.
    pub time_s: f64,
    /// Frames loaded so far.
    pub frames_loaded: usize,
    /// The source has no more frames: the stages after Load do not run.
    pub finished: bool,
    /// Frames in the sequence, if the source knows.
    pub frame_count_hint: Option<usize>,
}

impl SequenceClock {
    /// Whether a frame is loaded and the later stages should run.
    #[must_use]
    pub fn has_frame(&self) -> bool {
        !self.finished && self.frame.is_some()
    }
}

/// Tolerances of the tracking stages, in mesh units.
#[derive(Resource, Debug, Clone, Copy, PartialEq)]
pub struct TrackSettings {
    /// A calibration point farther than this from frame 0's surface is
    /// reported with a warning.
    pub calibration_warn_distance: f32,
    /// Points and joints whose confidence (0..1) falls below this are
    /// flagged on that frame (flagged, never hidden).
    pub confidence_threshold: f32,
}

impl Default for TrackSettings {
    fn default() -> Self {
        Self {
            calibration_warn_distance: 0.01,
            confidence_threshold: 0.5,
        }
    }
}
