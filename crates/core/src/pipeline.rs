//! The pipeline: a world, the frame schedule, an error handler and the run loop.

use std::cell::RefCell;
#[cfg(test)]
use std::time::Duration;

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
use crate::timings::{StageTimings, lap_system, start_frame_timer};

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
            let name = context.name().to_string();
            // `voltrack_spatial::plugin::snap_to_closest_point` reads better as its last segment.
            let short = name
                .rsplit("::")
                .find(|part| !part.starts_with("{{"))
                .unwrap_or(&name)
                .to_owned();
            *slot = Some((short, error.to_string().trim_end().to_owned()));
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
        world.init_resource::<crate::prepare::FramePreps>();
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
        world.init_resource::<StageTimings>();
        schedule.add_systems(
            start_frame_timer
                .after(message_update_system)
                .before(TrackSystems::Load),
        );
        for (i, stage) in TrackSystems::ALL.iter().enumerate() {
            let lap = lap_system(i).after(*stage);
            match TrackSystems::ALL.get(i + 1) {
                Some(next) => schedule.add_systems(lap.before(*next)),
                None => schedule.add_systems(lap),
            };
        }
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
        while let Step::Frame(frame) = self.step()? {
            frames += 1;
            let hint = self.world.resource::<SequenceClock>().frame_count_hint;
            reporter.on_frame(frame, hint);
        }
        reporter.on_finish(frames);
        Ok(frames)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Resource, Default)]
    struct Log(Vec<&'static str>);

    fn load_three(mut clock: ResMut<SequenceClock>) {
        let next = clock.frame.map_or(0, |f| f + 1);
        if next == 3 {
            clock.finished = true;
        } else {
            clock.frame = Some(next);
            clock.frames_loaded += 1;
        }
    }

    fn logger(name: &'static str) -> impl FnMut(ResMut<Log>) {
        move |mut log: ResMut<Log>| log.0.push(name)
    }

    fn pipeline() -> Pipeline {
        let mut p = Pipeline::new();
        p.world_mut().init_resource::<Log>();
        p.add_systems(load_three.in_set(TrackSystems::Load));
        p
    }

    #[test]
    fn stages_run_in_order_once_per_frame() {
        let mut p = pipeline();
        // Added in reverse to show the sets, not insertion, decide the order.
        p.add_systems(logger("keyframe").in_set(TrackSystems::Keyframe));
        p.add_systems(logger("centroid").in_set(TrackSystems::Centroid));
        p.add_systems(logger("project").in_set(TrackSystems::Project));
        p.add_systems(logger("snap").in_set(TrackSystems::Snap));
        p.add_systems(logger("index").in_set(TrackSystems::RebuildIndex));
        assert_eq!(p.run().unwrap(), 3);
        let log = &p.world().resource::<Log>().0;
        assert_eq!(log.len(), 15, "{log:?}");
        assert_eq!(
            &log[..5],
            ["index", "snap", "project", "centroid", "keyframe"]
        );
        assert!(p.world().resource::<StageTimings>().total() > Duration::ZERO);
    }

    #[test]
    fn a_failing_stage_stops_the_run_with_the_frame() {
        let mut p = pipeline();
        p.add_systems(
            (|clock: Res<SequenceClock>| -> Result {
                if clock.frame == Some(1) {
                    Err("the surface is gone".into())
                } else {
                    Ok(())
                }
            })
            .in_set(TrackSystems::Snap),
        );
        let err = p.run().unwrap_err().to_string();
        assert!(err.starts_with("frame 1: "), "{err}");
        assert!(err.ends_with("failed: the surface is gone"), "{err}");
    }

    #[test]
    fn replace_stage_swaps_the_systems_and_refuses_an_empty_stage() {
        let mut p = pipeline();
        p.add_systems(logger("default snap").in_set(TrackSystems::Snap));
        assert_eq!(
            p.replace_stage(TrackSystems::Snap, logger("my snap"))
                .unwrap(),
            1
        );
        p.run().unwrap();
        assert_eq!(p.world().resource::<Log>().0, ["my snap"; 3]);
        assert!(matches!(
            p.replace_stage(TrackSystems::Project, logger("x")),
            Err(PipelineError::NothingToReplace(TrackSystems::Project))
        ));
    }
}
