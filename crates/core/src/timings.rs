//! Wall-clock time spent in each stage, for profiling a run.

use std::time::{Duration, Instant};

use bevy_ecs::prelude::*;

use crate::stages::TrackSystems;

/// Time spent in each stage over the run so far, in [`TrackSystems::ALL`] order.
///
/// The Load stage's share is the time the pipeline waited for a frame; with
/// prefetching, the decoding itself happens on another thread (see the io
/// crate's `DecodeTime`).
#[derive(Resource, Debug, Clone, Default)]
pub struct StageTimings {
    /// Accumulated time per stage.
    pub per_stage: [Duration; 6],
    lap_started: Option<Instant>,
}

impl StageTimings {
    /// The accumulated time of one stage.
    #[must_use]
    pub fn stage(&self, stage: TrackSystems) -> Duration {
        self.per_stage[stage as usize]
    }

    /// Time in all stages.
    #[must_use]
    pub fn total(&self) -> Duration {
        self.per_stage.iter().sum()
    }

    pub(crate) fn start(&mut self) {
        self.lap_started = Some(Instant::now());
    }

    pub(crate) fn lap(&mut self, stage: usize) {
        let now = Instant::now();
        if let Some(start) = self.lap_started {
            self.per_stage[stage] += now - start;
        }
        self.lap_started = Some(now);
    }
}

pub(crate) fn start_frame_timer(mut timings: ResMut<StageTimings>) {
    timings.start();
}

pub(crate) fn lap_system(stage: usize) -> impl FnMut(ResMut<StageTimings>) {
    move |mut timings: ResMut<StageTimings>| timings.lap(stage)
}
