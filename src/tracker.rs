//! A ready-made pipeline: a source, a calibration, a method, and the stages
//! you choose to replace.

use bevy_ecs::prelude::*;
use bevy_ecs::system::ScheduleSystem;
use voltrack_core::{Pipeline, PipelineError, Reporter, TrackPlugin, TrackSettings, TrackSystems};
use voltrack_export::{KeyframePlugin, KeyframeSpill, SpillError, SpilledRun, Trajectories};
use voltrack_io::{Calibration, FrameSource, LoadPlugin};
use voltrack_spatial::{BvhIndexPlugin, ClosestPointSnapPlugin};
use voltrack_track::{
    AnchoredSnapPlugin, MidpointCentroidPlugin, OffsetCentroidPlugin, PaperProjectionPlugin,
    PointModelPlugin, SegmentPosePlugin, SegmentRepairPlugin,
};

/// A tracking method: which plugins fill the Snap, Project and Centroid stages.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Method {
    /// The default: points anchored to the surface within a topology
    /// segment, carried across rebuilds by local registration with
    /// normal-aware snapping; body-segment poses from clusters of virtual
    /// markers; joint centres carried by those poses (by the pairs' offset
    /// where a joint has no segment); a confidence per point and joint.
    #[default]
    Anchored,
    /// The published method, exactly: closest point to p = c + v + a/2, joint = midpoint.
    Paper,
}

impl Method {
    /// Every method, the default first.
    pub const ALL: [Method; 2] = [Method::Anchored, Method::Paper];

    /// The method's name on the command line.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Method::Anchored => "anchored",
            Method::Paper => "paper",
        }
    }
}

type StageEdit = Box<dyn FnOnce(&mut Pipeline)>;

/// Builds a [`Tracker`]: the default plugins for each stage, or yours.
///
/// ```
/// use voltrack::prelude::*;
/// use voltrack::io::demo::DemoLimb;
///
/// let demo = DemoLimb { frames: 12, triangles: 1_500, ..DemoLimb::default() };
/// let mut tracker = TrackerBuilder::new(demo.source(), demo.calibration())
///     .method(Method::Paper)
///     .build()?;
/// let run = tracker.run()?;
/// assert_eq!(run.frame_count(), 12);
/// assert_eq!(run.joints[1].name, "elbow");
/// # Ok::<(), Box<dyn std::error::Error>>(())
/// ```
pub struct TrackerBuilder {
    source: Box<dyn FrameSource>,
    calibration: Calibration,
    method: Method,
    prefetch: bool,
    settings: TrackSettings,
    snap: Option<StageEdit>,
    projection: Option<StageEdit>,
    centroid: Option<StageEdit>,
    extra: Vec<StageEdit>,
}

impl TrackerBuilder {
    /// A tracker of `source` from `calibration`, with the paper method.
    pub fn new(source: impl FrameSource + 'static, calibration: Calibration) -> Self {
        Self {
            source: Box::new(source),
            calibration,
            method: Method::default(),
            prefetch: true,
            settings: TrackSettings::default(),
            snap: None,
            projection: None,
            centroid: None,
            extra: Vec::new(),
        }
    }

    /// The method whose plugins fill the stages you do not replace.
    #[must_use]
    pub fn method(mut self, method: Method) -> Self {
        self.method = method;
        self
    }

    /// Decode frames ahead on a background thread (the default) or not.
    #[must_use]
    pub fn prefetch(mut self, prefetch: bool) -> Self {
        self.prefetch = prefetch;
        self
    }

    /// Tolerances of the tracking stages.
    #[must_use]
    pub fn settings(mut self, settings: TrackSettings) -> Self {
        self.settings = settings;
        self
    }

    /// Replaces the Snap stage with your systems.
    #[must_use]
    pub fn with_snap<M>(
        mut self,
        systems: impl IntoScheduleConfigs<ScheduleSystem, M> + 'static,
    ) -> Self {
        self.snap = Some(Box::new(move |p: &mut Pipeline| {
            p.add_systems(systems.in_set(TrackSystems::Snap));
        }));
        self
    }

    /// Replaces the Project stage with your systems.
    #[must_use]
    pub fn with_projection<M>(
        mut self,
        systems: impl IntoScheduleConfigs<ScheduleSystem, M> + 'static,
    ) -> Self {
        self.projection = Some(Box::new(move |p: &mut Pipeline| {
            p.add_systems(systems.in_set(TrackSystems::Project));
        }));
        self
    }

    /// Replaces the Centroid stage with your systems.
    #[must_use]
    pub fn with_centroid<M>(
        mut self,
        systems: impl IntoScheduleConfigs<ScheduleSystem, M> + 'static,
    ) -> Self {
        self.centroid = Some(Box::new(move |p: &mut Pipeline| {
            p.add_systems(systems.in_set(TrackSystems::Centroid));
        }));
        self
    }

    /// Adds a plugin of your own beside the stages (for example extra systems
    /// in a stage, or a resource).
    #[must_use]
    pub fn with_plugin(mut self, plugin: impl TrackPlugin + 'static) -> Self {
        self.extra.push(Box::new(move |p: &mut Pipeline| {
            p.add_plugin(plugin);
        }));
        self
    }

    /// Assembles the pipeline and checks its schedule.
    pub fn build(self) -> Result<Tracker, PipelineError> {
        let mut pipeline = Pipeline::new();
        pipeline.world_mut().insert_resource(self.settings);
        if self.prefetch {
            pipeline.add_plugin(LoadPlugin::new(self.source));
        } else {
            pipeline.add_plugin(LoadPlugin::without_prefetch(self.source));
        }
        pipeline.add_plugin(BvhIndexPlugin);
        match self.snap {
            Some(edit) => edit(&mut pipeline),
            None => match self.method {
                Method::Anchored => {
                    pipeline.add_plugin(AnchoredSnapPlugin);
                    pipeline.add_plugin(SegmentPosePlugin);
                    pipeline.add_plugin(SegmentRepairPlugin);
                    pipeline.add_plugin(PointModelPlugin);
                }
                Method::Paper => {
                    pipeline.add_plugin(ClosestPointSnapPlugin);
                }
            },
        }
        match self.projection {
            Some(edit) => edit(&mut pipeline),
            None => match self.method {
                // Anchored points need no prediction: the surface carries them.
                Method::Anchored => {}
                Method::Paper => {
                    pipeline.add_plugin(PaperProjectionPlugin);
                }
            },
        }
        match self.centroid {
            Some(edit) => edit(&mut pipeline),
            None => match self.method {
                Method::Anchored => {
                    pipeline.add_plugin(OffsetCentroidPlugin);
                }
                Method::Paper => {
                    pipeline.add_plugin(MidpointCentroidPlugin);
                }
            },
        }
        pipeline.add_plugin(KeyframePlugin);
        for edit in self.extra {
            edit(&mut pipeline);
        }
        self.calibration.spawn(pipeline.world_mut());
        pipeline.initialize()?;
        Ok(Tracker { pipeline })
    }
}

/// A spilled run failed.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// A stage failed.
    #[error(transparent)]
    Pipeline(#[from] PipelineError),
    /// The keyframe file could not be written or read.
    #[error(transparent)]
    Spill(#[from] SpillError),
    /// A stage removed the [`KeyframeSpill`] resource during the run.
    #[error("the KeyframeSpill resource was removed during the run")]
    SpillRemoved,
}

/// A pipeline ready to run over its whole sequence.
pub struct Tracker {
    pipeline: Pipeline,
}

impl Tracker {
    /// Runs every frame and returns what the Keyframe stage recorded.
    pub fn run(&mut self) -> Result<Trajectories, PipelineError> {
        self.run_with(&())
    }

    /// Like [`run`](Self::run), reporting progress.
    pub fn run_with(&mut self, reporter: &dyn Reporter) -> Result<Trajectories, PipelineError> {
        self.pipeline.run_with(reporter)?;
        Ok(Trajectories::from_world(self.pipeline.world_mut()))
    }

    /// Runs every frame with the Keyframe stage writing to `spill` instead of
    /// memory, so a take of any length runs in the same memory; returns the
    /// file to stream the outputs from (see [`voltrack_export::spill`]).
    ///
    /// ```
    /// use voltrack::io::demo::DemoLimb;
    /// use voltrack::export::KeyframeSpill;
    /// use voltrack::TrackerBuilder;
    ///
    /// let limb = DemoLimb { frames: 4, triangles: 300, ..DemoLimb::default() };
    /// let mut tracker = TrackerBuilder::new(limb.source(), limb.calibration()).build()?;
    /// let spill = KeyframeSpill::new(tempfile::tempfile()?, "a temporary file");
    /// let run = tracker.run_spilled_with(&(), spill)?;
    /// assert_eq!(run.frame_count(), 4);
    /// assert_eq!(run.joint(1)?.name, "elbow");
    /// # Ok::<(), Box<dyn std::error::Error>>(())
    /// ```
    pub fn run_spilled_with(
        &mut self,
        reporter: &dyn Reporter,
        spill: KeyframeSpill,
    ) -> Result<SpilledRun, RunError> {
        self.pipeline.world_mut().insert_resource(spill);
        let ran = self.pipeline.run_with(reporter);
        let spill = self.pipeline.world_mut().remove_resource::<KeyframeSpill>();
        ran?;
        let spill = spill.ok_or(RunError::SpillRemoved)?;
        Ok(spill.finish()?)
    }

    /// The pipeline, to step it yourself or inspect the world.
    pub fn pipeline_mut(&mut self) -> &mut Pipeline {
        &mut self.pipeline
    }
}
