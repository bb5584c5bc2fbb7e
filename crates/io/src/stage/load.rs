//! The Load stage: the next decoded frame onto the mesh entity.

use std::sync::Mutex;

use bevy_ecs::prelude::*;
use voltrack_core::{
    FramePrep, FramePreps, Mesh, MeshFrame, Pipeline, PreparedFrame, SequenceClock,
    TopologyChanged, TrackPlugin, TrackSystems, run_preps,
};

use crate::{DecodeTime, FrameSource, IoError, Prefetch};

/// Where the Load stage takes its frames from.
///
/// The source starts on the first frame, when every stage has registered
/// its [`FramePrep`]s: they then run where the frames are decoded.
#[derive(Resource)]
pub struct FrameFeed(Mutex<Feed>);

enum Feed {
    /// Not started: the source, and how many frames to decode ahead on a
    /// background thread (`None`: on the pipeline's thread).
    Waiting {
        source: Box<dyn FrameSource>,
        ahead: Option<usize>,
    },
    /// Decoding and preparing on background threads.
    Background(Prefetch),
    /// Decoding and preparing on the pipeline's thread.
    Inline {
        source: Box<dyn FrameSource>,
        preps: Vec<Box<dyn FramePrep>>,
    },
    /// Between states (only while the lock is held).
    Gone,
}

impl FrameFeed {
    /// A feed reading `source` on the pipeline's thread.
    pub fn new(source: impl FrameSource + 'static) -> Self {
        Self::waiting(Box::new(source), None)
    }

    fn waiting(source: Box<dyn FrameSource>, ahead: Option<usize>) -> Self {
        Self(Mutex::new(Feed::Waiting { source, ahead }))
    }
}

impl Feed {
    fn frame_count_hint(&self) -> Option<usize> {
        match self {
            Feed::Waiting { source, .. } | Feed::Inline { source, .. } => source.frame_count_hint(),
            Feed::Background(prefetch) => prefetch.frame_count_hint(),
            Feed::Gone => None,
        }
    }

    /// Starts the source with `preps`; returns the background threads' busy time.
    fn start(&mut self, preps: Vec<Box<dyn FramePrep>>) -> Option<DecodeTime> {
        match std::mem::replace(self, Feed::Gone) {
            Feed::Waiting {
                source,
                ahead: Some(depth),
            } => {
                let prefetch = Prefetch::with_preps(source, depth, preps);
                let time = prefetch.decode_time();
                *self = Feed::Background(prefetch);
                Some(time)
            }
            Feed::Waiting {
                source,
                ahead: None,
            } => {
                *self = Feed::Inline { source, preps };
                None
            }
            started => {
                *self = started;
                None
            }
        }
    }

    fn next(&mut self) -> Option<Result<(MeshFrame, PreparedFrame), IoError>> {
        match self {
            Feed::Background(prefetch) => prefetch.next_prepared(),
            Feed::Inline { source, preps } => source.next_frame().map(|frame| {
                frame.map(|frame| {
                    let prepared = run_preps(preps, &frame);
                    (frame, prepared)
                })
            }),
            Feed::Waiting { .. } | Feed::Gone => None,
        }
    }
}

/// Frames the Load stage decodes ahead (and as many prepared ahead of the
/// pipeline, see [`Prefetch::with_preps`]). Tracking costs little on most
/// frames and much on a rebuilt one, whose index the preps build: four
/// frames ahead, the next rebuild's index is built while the cheap frames
/// before it are tracked (with two, the background threads mostly waited
/// for room, and tracking then waited for the index). Memory stays bounded:
/// the eight frames in flight, at 65,000 triangles, are about 10 MB.
pub const PREFETCH_FRAMES: usize = 4;

/// Time the Load stage's background threads spent decoding frames and
/// running the preps (zero without prefetching).
#[derive(Resource, Debug, Clone, Default)]
pub struct DecodeStats(pub DecodeTime);

/// Adds the mesh entity, the [`FrameFeed`] and [`load_next_frame`] in [`TrackSystems::Load`].
pub struct LoadPlugin {
    feed: Mutex<Option<FrameFeed>>,
}

impl LoadPlugin {
    /// Loads from `source`, decoding [`PREFETCH_FRAMES`] frames ahead on a
    /// background thread; the stages' [`FramePrep`]s run on a second one.
    pub fn new(source: impl FrameSource + 'static) -> Self {
        Self::with_feed(FrameFeed::waiting(Box::new(source), Some(PREFETCH_FRAMES)))
    }

    /// Loads from `source` on the pipeline's own thread.
    pub fn without_prefetch(source: impl FrameSource + 'static) -> Self {
        Self::with_feed(FrameFeed::new(source))
    }

    fn with_feed(feed: FrameFeed) -> Self {
        Self {
            feed: Mutex::new(Some(feed)),
        }
    }
}

impl TrackPlugin for LoadPlugin {
    fn build(&self, pipeline: &mut Pipeline) {
        let world = pipeline.world_mut();
        if let Some(feed) = self.feed.lock().ok().and_then(|mut f| f.take()) {
            let hint = feed.0.lock().ok().and_then(|s| s.frame_count_hint());
            world.resource_mut::<SequenceClock>().frame_count_hint = hint;
            world.insert_resource(feed);
        }
        world.init_resource::<DecodeStats>();
        world.spawn((Mesh, MeshFrame::default(), PreparedFrame::default()));
        pipeline.add_systems(load_next_frame.in_set(TrackSystems::Load));
    }
}

/// Takes the next frame from the [`FrameFeed`] and puts it on the mesh entity
/// with what the [`FramePreps`] made of it, writing [`TopologyChanged`] on
/// the first frame and whenever the key changes. At the end of the
/// sequence it sets [`SequenceClock::finished`].
pub fn load_next_frame(
    feed: Res<FrameFeed>,
    mut preps: ResMut<FramePreps>,
    mut stats: ResMut<DecodeStats>,
    mut clock: ResMut<SequenceClock>,
    mut meshes: Query<(Entity, &mut MeshFrame, Option<&mut PreparedFrame>), With<Mesh>>,
    mut topology_changed: MessageWriter<TopologyChanged>,
) -> Result {
    if clock.finished {
        return Ok(());
    }
    let next = {
        let mut source = feed.0.lock().map_err(|_| IoError::NoFrames {
            input: "frame feed".into(),
            message: "a previous read panicked".into(),
        })?;
        if let Some(time) = source.start(preps.take()) {
            stats.0 = time;
        }
        source.next()
    };
    let Some(frame) = next else {
        clock.finished = true;
        return Ok(());
    };
    let expected = clock.frames_loaded;
    clock.frame = Some(expected);
    let (frame, prepared) = frame?;
    let (entity, mut mesh, slot) = meshes.single_mut()?;
    if let Some(mut slot) = slot {
        *slot = prepared;
    }
    let first = clock.frames_loaded == 0;
    let changed = first || mesh.topology != frame.topology;
    clock.time_s = frame.time_s;
    clock.frame = Some(frame.frame_index);
    clock.frames_loaded += 1;
    let topology = frame.topology;
    let frame_index = frame.frame_index;
    *mesh = frame;
    if changed {
        topology_changed.write(TopologyChanged {
            mesh: entity,
            frame: frame_index,
            topology,
        });
    }
    Ok(())
}
