//! The pipeline: a world, the frame schedule, an error handler and the run loop.

use std::cell::RefCell;

use bevy_ecs::error::{BevyError, ErrorContext, FallbackErrorHandler};
use bevy_ecs::message::{MessageRegistry, message_update_system};
use bevy_ecs::prelude::*;
use bevy_ecs::schedule::{
    LogLevel, ScheduleBuildSettings, ScheduleCleanupPolicy, ScheduleLabel, SingleThreadedExecutor,
};
use bevy_ecs::system::ScheduleSystem;

use crate::messages::TopologyChanged;
use crate::resources::{SequenceClock, TrackSettings};
use crate::stages::TrackSystems;

/// The schedule that runs once per frame.
#[derive(ScheduleLabel, Debug, Clone, PartialEq, Eq, Hash)]
pub struct TrackFrame;

/// A stage implementation (or a bundle of them) that installs itself into a pipeline.
///
/// ```
/// use bevy_ecs::prelude::*;
/// use voltrack_core::{Pipeline, TrackPlugin, TrackSystems};
///
/// #[derive(Resource, Default)]
/// struct Frames(usize);
///
/// struct CountFrames;
/// impl TrackPlugin for CountFrames {
///     fn build(&self, pipeline: &mut Pipeline) {
///         pipeline.world_mut().init_resource::<Frames>();
///         pipeline.add_systems(
///             (|mut n: ResMut<Frames>| n.0 += 1).in_set(TrackSystems::Keyframe),
///         );
///     }
/// }
///
/// let mut pipeline = Pipeline::new();
/// pipeline.add_plugin(CountFrames);
/// ```
pub trait TrackPlugin {
    /// Adds resources and systems to the pipeline.
    fn build(&self, pipeline: &mut Pipeline);

    /// A name for logs and errors.
    fn name(&self) -> &str {
        std::any::type_name::<Self>()
    }
}

/// Why a run stopped early.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// A stage returned an error.
    #[error("frame {frame}: {stage} failed: {message}")]
    Stage {
        /// The frame being processed, if one was loaded.
        frame: FrameLabel,
        /// The failing system, run condition or command.
        stage: String,
        /// The stage's own message.
        message: String,
    },
    /// A stage set holds no system to replace.
    #[error("stage {0:?} has no systems to replace")]
    NothingToReplace(TrackSystems),
    /// The schedule could not be built (for example two stages with ambiguous order).
    #[error("the pipeline's schedule is invalid: {0}")]
    Schedule(String),
}

/// A frame number in messages, or "start" before the first frame.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FrameLabel(pub Option<usize>);

impl std::fmt::Display for FrameLabel {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self.0 {
            Some(i) => write!(f, "{i}"),
            None => f.write_str("start"),
        }
    }
}

/// Receives progress from [`Pipeline::run_with`]; the CLI implements it with a
/// progress bar. `()` ignores everything.
pub trait Reporter {
    /// A frame went through every stage.
    fn on_frame(&self, frame: usize, frame_count_hint: Option<usize>);
    /// The sequence ended.
    fn on_finish(&self, frames: usize) {
        let _ = frames;
    }
}

impl Reporter for () {
    fn on_frame(&self, _: usize, _: Option<usize>) {}
}

/// What one [`Pipeline::step`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// Frame `n` went through every stage.
    Frame(usize),
    /// The source has no more frames.
    Finished,
}

thread_local! {
    // bevy's error handler is a plain `fn`, so errors travel back to the
    // pipeline through this slot. The single-threaded executor runs every
    // system on the thread that called `Schedule::run`.
    static FIRST_ERROR: RefCell<Option<(String, String)>> = const { RefCell::new(None) };
}

fn record_error(error: BevyError, context: ErrorContext) {
    FIRST_ERROR.with(|slot| {
        let mut slot = slot.borrow_mut();
        if slot.is_none() {
            *slot = Some((context.name().to_string(), error.to_string()));
        }
    });
}

/// A world and the per-frame schedule with the stages chained in order.
///
/// Stage plugins add systems; [`run`](Self::run) steps frame by frame until
/// the Load stage reports the end of the sequence or a stage fails.
pub struct Pipeline {
    world: World,
    schedule: Schedule,
}

impl Default for Pipeline {
    fn default() -> Self {
        Self::new()
    }
}

fn frame_loaded(clock: Res<SequenceClock>) -> bool {
    clock.has_frame()
}

impl Pipeline {
    /// An empty pipeline: the stage sets in order, the messages registered,
    /// an error handler that stops the run instead of panicking.
    #[must_use]
    pub fn new() -> Self {
        let mut world = World::new();
        world.init_resource::<SequenceClock>();
        world.init_resource::<TrackSettings>();
        world.insert_resource(FallbackErrorHandler(record_error));
        MessageRegistry::register_message::<TopologyChanged>(&mut world);

        let mut schedule = Schedule::new(TrackFrame);
        schedule.set_executor(SingleThreadedExecutor::new());
        schedule.set_build_settings(ScheduleBuildSettings {
            ambiguity_detection: LogLevel::Warn,
            ..Default::default()
        });
        schedule.configure_sets(
            (
                TrackSystems::Load,
                TrackSystems::RebuildIndex,
                TrackSystems::Snap,
                TrackSystems::Project,
                TrackSystems::Centroid,
                TrackSystems::Keyframe,
            )
                .chain(),
        );
        for stage in &TrackSystems::ALL[1..] {
            schedule.configure_sets(stage.run_if(frame_loaded));
        }
        schedule.add_systems(message_update_system.before(TrackSystems::Load));
        Self { world, schedule }
    }

    /// Installs a plugin.
    pub fn add_plugin(&mut self, plugin: impl TrackPlugin) -> &mut Self {
        tracing::debug!(plugin = plugin.name(), "adding plugin");
        plugin.build(self);
        self
    }

    /// Adds systems to the frame schedule; put them in a stage with `.in_set(..)`.
    pub fn add_systems<M>(
        &mut self,
        systems: impl IntoScheduleConfigs<ScheduleSystem, M>,
    ) -> &mut Self {
        self.schedule.add_systems(systems);
        self
    }

    /// Removes every system in `stage` and adds `systems` to it instead.
    ///
    /// Returns how many systems were removed; it is an error if there were none,
    /// because that usually means the default plugin was never added.
    pub fn replace_stage<M>(
        &mut self,
        stage: TrackSystems,
        systems: impl IntoScheduleConfigs<ScheduleSystem, M>,
    ) -> Result<usize, PipelineError> {
        let removed = self
            .schedule
            .remove_systems_in_set(
                stage,
                &mut self.world,
                ScheduleCleanupPolicy::RemoveSystemsOnly,
            )
            .map_err(|e| PipelineError::Schedule(e.to_string()))?;
        if removed == 0 {
            return Err(PipelineError::NothingToReplace(stage));
        }
        self.schedule.add_systems(systems.in_set(stage));
        Ok(removed)
    }

    /// The world, to read results.
    #[must_use]
    pub fn world(&self) -> &World {
        &self.world
    }

    /// The world, to spawn entities and insert resources.
    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }

    /// The frame schedule, for edits the pipeline has no method for.
    pub fn schedule_mut(&mut self) -> &mut Schedule {
        &mut self.schedule
    }

    /// Builds the schedule now, so an invalid one is an error rather than a panic
    /// on the first step.
    pub fn initialize(&mut self) -> Result<(), PipelineError> {
        match self.schedule.initialize(&mut self.world) {
            Ok(_) => Ok(()),
            Err(e) => Err(PipelineError::Schedule(
                e.to_string(self.schedule.graph(), &self.world),
            )),
        }
    }

    /// Runs the stages once: one frame, or the discovery that there are none left.
    pub fn step(&mut self) -> Result<Step, PipelineError> {
        self.initialize()?;
        FIRST_ERROR.with(|slot| slot.borrow_mut().take());
        self.schedule.run(&mut self.world);
        self.world.clear_trackers();
        let clock = self.world.resource::<SequenceClock>();
        if let Some((stage, message)) = FIRST_ERROR.with(|slot| slot.borrow_mut().take()) {
            return Err(PipelineError::Stage {
                frame: FrameLabel(if clock.finished { None } else { clock.frame }),
                stage,
                message,
            });
        }
        Ok(match (clock.finished, clock.frame) {
            (false, Some(frame)) => Step::Frame(frame),
            _ => Step::Finished,
        })
    }

    /// Steps until the sequence ends; returns the number of frames processed.
    pub fn run(&mut self) -> Result<usize, PipelineError> {
        self.run_with(&())
    }

    /// Like [`run`](Self::run), telling `reporter` about every frame.
    pub fn run_with(&mut self, reporter: &dyn Reporter) -> Result<usize, PipelineError> {
        let mut frames = 0;
        loop {
            match self.step()? {
                Step::Frame(frame) => {
                    frames += 1;
                    let hint = self.world.resource::<SequenceClock>().frame_count_hint;
                    reporter.on_frame(frame, hint);
                }
                Step::Finished => break,
            }
        }
        reporter.on_finish(frames);
        Ok(frames)
    }
}
