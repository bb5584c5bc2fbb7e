//! The Load stage: the next decoded frame onto the mesh entity.

use std::sync::Mutex;

use bevy_ecs::prelude::*;
use voltrack_core::{
    Mesh, MeshFrame, Pipeline, SequenceClock, TopologyChanged, TrackPlugin, TrackSystems,
};

use crate::{DecodeTime, FrameSource, IoError, Prefetch};

/// Where the Load stage takes its frames from.
#[derive(Resource)]
pub struct FrameFeed(Mutex<Box<dyn FrameSource>>);

impl FrameFeed {
    /// A feed reading `source`.
    pub fn new(source: impl FrameSource + 'static) -> Self {
        Self(Mutex::new(Box::new(source)))
    }
}

/// Time the Load stage's background thread spent decoding frames (zero without prefetching).
#[derive(Resource, Debug, Clone, Default)]
pub struct DecodeStats(pub DecodeTime);

/// Adds the mesh entity, the [`FrameFeed`] and [`load_next_frame`] in [`TrackSystems::Load`].
pub struct LoadPlugin {
    feed: Mutex<Option<FrameFeed>>,
    decode_time: DecodeTime,
}

impl LoadPlugin {
    /// Loads from `source`, decoding two frames ahead on a background thread.
    pub fn new(source: impl FrameSource + 'static) -> Self {
        let prefetch = Prefetch::new(source, 2);
        let decode_time = prefetch.decode_time();
        Self {
            decode_time,
            ..Self::with_feed(FrameFeed::new(prefetch))
        }
    }

    /// Loads from `source` on the pipeline's own thread.
    pub fn without_prefetch(source: impl FrameSource + 'static) -> Self {
        Self::with_feed(FrameFeed::new(source))
    }

    fn with_feed(feed: FrameFeed) -> Self {
        Self {
            feed: Mutex::new(Some(feed)),
            decode_time: DecodeTime::default(),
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
        world.insert_resource(DecodeStats(self.decode_time.clone()));
        world.spawn((Mesh, MeshFrame::default()));
        pipeline.add_systems(load_next_frame.in_set(TrackSystems::Load));
    }
}

/// Takes the next frame from the [`FrameFeed`] and puts it on the mesh entity,
/// writing [`TopologyChanged`] on the first frame and whenever the key changes.
/// At the end of the sequence it sets [`SequenceClock::finished`].
pub fn load_next_frame(
    feed: Res<FrameFeed>,
    mut clock: ResMut<SequenceClock>,
    mut meshes: Query<(Entity, &mut MeshFrame), With<Mesh>>,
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
        source.next_frame()
    };
    let Some(frame) = next else {
        clock.finished = true;
        return Ok(());
    };
    let expected = clock.frames_loaded;
    clock.frame = Some(expected);
    let frame = frame?;
    let (entity, mut mesh) = meshes.single_mut()?;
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
