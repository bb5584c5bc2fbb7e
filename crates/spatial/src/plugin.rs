//! The RebuildIndex and Snap stages on the BVH.

use std::any::Any;

use bevy_ecs::prelude::*;
use crossbeam_channel::{Receiver, Sender, bounded};
use voltrack_core::{
    Anchor, ForFrame, FramePrep, FramePreps, JointLocator, Mesh, MeshFrame, PairCalibration,
    PairOf, PairSide, Pipeline, PointPair, PreparedFrame, SequenceClock, SurfaceLocation,
    TopologyChanged, TopologyKey, TrackPlugin, TrackSettings, TrackSystems,
};

use crate::{BvhPreset, SurfaceQuery, TriangleBvh};

/// The mesh entity's spatial index, kept in step with its [`MeshFrame`]
/// (under [`IndexRefit::OnDemand`], see [`IndexState`]).
#[derive(Component)]
pub struct SurfaceIndex(pub TriangleBvh);

/// When the RebuildIndex stage refits the index to a frame whose vertices
/// moved but whose connectivity did not.
#[derive(Resource, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum IndexRefit {
    /// On every frame: the index is always in step (the published method
    /// queries it for every point on every frame).
    #[default]
    EveryFrame,
    /// Only when a Snap system asks ([`IndexState::refresh`]): a tracker
    /// whose points ride their triangles within a topology segment needs the
    /// index only at rebuilds and rare repairs, and a refit of every frame
    /// would be most of its time.
    OnDemand,
}

/// Whether the mesh entity's [`SurfaceIndex`] lags its [`MeshFrame`].
#[derive(Component, Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct IndexState {
    /// The vertices moved since the index was last built or refitted.
    pub stale: bool,
}

impl IndexState {
    /// Refits `index` to `frame` if it lags; a system that queries the index
    /// under [`IndexRefit::OnDemand`] calls this first.
    ///
    /// # Errors
    /// When the frame's positions do not fit the index (another topology).
    pub fn refresh(
        &mut self,
        index: &mut SurfaceIndex,
        frame: &MeshFrame,
    ) -> Result<(), crate::SpatialError> {
        if self.stale {
            index.0.refit(&frame.positions)?;
            self.stale = false;
        }
        Ok(())
    }
}

/// Errors of the Snap stage, naming the joint, the point and the frame.
#[derive(Debug, thiserror::Error)]
pub enum SnapError {
    /// A calibration vertex does not exist on the frame's mesh.
    #[error(
        "joint `{joint}` point {side}: Vertex({vertex}) is out of range: frame {frame} has {count} vertices"
    )]
    VertexOutOfRange {
        /// Joint name.
        joint: String,
        /// `a` or `b`.
        side: &'static str,
        /// The vertex index given.
        vertex: u32,
        /// The frame.
        frame: usize,
        /// Vertices on that frame.
        count: usize,
    },
    /// The surface is empty, so nothing can be snapped.
    #[error("frame {frame}: the mesh has no triangles to snap to")]
    EmptySurface {
        /// The frame.
        frame: usize,
    },
    /// No mesh entity with an index exists (the RebuildIndex stage is missing).
    #[error("no mesh with a SurfaceIndex: add the RebuildIndex stage before Snap")]
    NoIndex,
}

/// The preset the RebuildIndex stage builds with. A tracker makes a few
/// dozen queries a frame, so build time matters more than query time: the
/// fastest build wins (see the spatial crate's benchmarks).
const STAGE_PRESET: BvhPreset = BvhPreset::FastestBuild;

/// The index of a frame with new connectivity, built where it was decoded
/// by [`PrepareIndex`].
pub type PreparedIndex = ForFrame<TriangleBvh>;

/// The [`FramePrep`] of [`BvhIndexPlugin`]: builds the index of each new
/// connectivity as soon as its first frame is decoded, into the buffers of
/// an index the stage has handed back, so the pipeline finds it built. The
/// same preset and input give the same tree wherever it is built.
pub struct PrepareIndex {
    last: Option<TopologyKey>,
    spare: Receiver<TriangleBvh>,
}

impl FramePrep for PrepareIndex {
    fn prepare(&mut self, frame: &MeshFrame) -> Option<Box<dyn Any + Send + Sync>> {
        if self.last == Some(frame.topology) {
            return None;
        }
        self.last = Some(frame.topology);
        // A bad mesh is left to the stage, whose error names the frame.
        let bvh = match self.spare.try_recv() {
            Ok(mut bvh) => bvh
                .rebuild(&frame.positions, &frame.triangles)
                .ok()
                .map(|()| bvh),
            Err(_) => {
                TriangleBvh::build_with_preset(&frame.positions, &frame.triangles, STAGE_PRESET)
                    .ok()
            }
        }?;
        Some(Box::new(PreparedIndex::new(frame, bvh)))
    }
}

/// Where the RebuildIndex stage hands replaced indices back to [`PrepareIndex`].
#[derive(Resource, Debug, Clone)]
pub struct IndexRecycler(Sender<TriangleBvh>);

impl IndexRecycler {
    /// A recycler and the prep that reuses what it is given.
    #[must_use]
    pub fn new() -> (Self, PrepareIndex) {
        // Two spares cover an index in use and one being built.
        let (tx, rx) = bounded(2);
        (
            Self(tx),
            PrepareIndex {
                last: None,
                spare: rx,
            },
        )
    }
}

/// The index prepared for `frame`, if the frame brought one.
fn prepared_for(prepared: Option<Mut<PreparedFrame>>, frame: &MeshFrame) -> Option<TriangleBvh> {
    prepared?.take_for::<TriangleBvh>(frame)
}

/// Builds the index on a new topology (or takes the one [`PrepareIndex`]
/// built) and refits it when only the vertices moved.
pub fn rebuild_or_refit_index(
    mut commands: Commands,
    refit: Option<Res<IndexRefit>>,
    recycler: Option<Res<IndexRecycler>>,
    mut topology_changed: MessageReader<TopologyChanged>,
    mut meshes: Query<
        (
            Entity,
            Ref<MeshFrame>,
            Option<&mut SurfaceIndex>,
            Option<&mut IndexState>,
            Option<&mut PreparedFrame>,
        ),
        With<Mesh>,
    >,
) -> Result {
    let on_demand = refit.is_some_and(|r| *r == IndexRefit::OnDemand);
    let changed: Vec<Entity> = topology_changed.read().map(|m| m.mesh).collect();
    for (entity, frame, index, state, prepared) in &mut meshes {
        match index {
            Some(mut index) if !changed.contains(&entity) => {
                if frame.is_changed() {
                    match state {
                        Some(mut state) if on_demand => state.stale = true,
                        _ => index.0.refit(&frame.positions)?,
                    }
                }
            }
            Some(mut index) => {
                match prepared_for(prepared, &frame) {
                    Some(bvh) => {
                        let old = std::mem::replace(&mut index.0, bvh);
                        if let Some(recycler) = &recycler {
                            // Full: the prep builds afresh instead.
                            let _ = recycler.0.try_send(old);
                        }
                    }
                    None => index.0.rebuild(&frame.positions, &frame.triangles)?,
                }
                if let Some(mut state) = state {
                    state.stale = false;
                }
            }
            None => {
                let bvh = match prepared_for(prepared, &frame) {
                    Some(bvh) => bvh,
                    None => TriangleBvh::build_with_preset(
                        &frame.positions,
                        &frame.triangles,
                        STAGE_PRESET,
                    )?,
                };
                commands
                    .entity(entity)
                    .insert((SurfaceIndex(bvh), IndexState::default()));
            }
        }
    }
    Ok(())
}

/// Where a point landed on the surface.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Snapped {
    /// The surface point.
    pub point: glam::Vec3,
    /// Its triangle and barycentric weights.
    pub location: Option<SurfaceLocation>,
    /// Distance from the query (0 for a vertex anchor), mesh units.
    pub distance: f32,
}

fn closest(
    index: &impl SurfaceQuery,
    query: glam::Vec3,
    frame: usize,
) -> Result<Snapped, SnapError> {
    let hit = index
        .project_point(query)
        .ok_or(SnapError::EmptySurface { frame })?;
    Ok(Snapped {
        point: hit.point,
        location: Some(hit.location()),
        distance: hit.distance,
    })
}

/// Where vertex `v` lies on the surface: the corner of a triangle that uses it.
fn vertex_location(mesh: &MeshFrame, v: u32) -> Option<SurfaceLocation> {
    mesh.triangles.iter().enumerate().find_map(|(t, tri)| {
        let corner = tri.iter().position(|&c| c == v)?;
        let mut barycentric = glam::Vec3::ZERO;
        barycentric[corner] = 1.0;
        Some(SurfaceLocation {
            triangle: t as u32,
            barycentric,
        })
    })
}

/// Puts a calibration anchor on `mesh`: a vertex (with the location of a
/// triangle corner that uses it), or the surface point closest to a position.
pub fn resolve_anchor(
    anchor: Anchor,
    mesh: &MeshFrame,
    index: &impl SurfaceQuery,
    joint: &str,
    side: PairSide,
) -> Result<Snapped, SnapError> {
    match anchor {
        Anchor::Vertex(v) => {
            let point =
                *mesh
                    .positions
                    .get(v as usize)
                    .ok_or_else(|| SnapError::VertexOutOfRange {
                        joint: joint.to_owned(),
                        side: side.label(),
                        vertex: v,
                        frame: mesh.frame_index,
                        count: mesh.positions.len(),
                    })?;
            match vertex_location(mesh, v) {
                Some(location) => Ok(Snapped {
                    point,
                    location: Some(location),
                    distance: 0.0,
                }),
                // A vertex no triangle uses: start from the surface point nearest to it.
                None => closest(index, point, mesh.frame_index),
            }
        }
        Anchor::Point(p) => closest(index, p, mesh.frame_index),
    }
}

/// The Snap stage of the published method, and the default.
///
/// - First frame: each point starts at its calibration anchor (a vertex, or
///   the surface point closest to a given position; a warning names any
///   position farther than [`TrackSettings::calibration_warn_distance`]).
/// - Second frame: with the first frame's topology, the same surface point
///   (same triangle and barycentrics); else the calibration's `frame1` anchor;
///   else the closest point to the first frame's position, with a warning.
/// - Later frames: the closest surface point to the point's prediction.
pub fn snap_to_closest_point(
    clock: Res<SequenceClock>,
    settings: Res<TrackSettings>,
    mut topology_changed: MessageReader<TopologyChanged>,
    meshes: Query<(&MeshFrame, &SurfaceIndex), With<Mesh>>,
    mut pairs: Query<(&mut PointPair, &PairCalibration, &PairOf)>,
    joints: Query<&JointLocator>,
) -> Result {
    let new_topology = topology_changed.read().count() > 0;
    let (mesh, SurfaceIndex(index)) = meshes.single().map_err(|_| SnapError::NoIndex)?;
    let t = clock.frames_loaded.saturating_sub(1);
    for (mut pair, calibration, of) in &mut pairs {
        let joint = joints.get(of.0).map(|j| j.name.as_str()).unwrap_or("?");
        for side in PairSide::BOTH {
            let s = side as usize;
            let point = pair.get_mut(side);
            let snapped = match t {
                0 => {
                    let snapped = resolve_anchor(calibration.frame0[s], mesh, index, joint, side)?;
                    if snapped.distance > settings.calibration_warn_distance {
                        tracing::warn!(
                            "joint `{joint}` point {}: the calibration point is {} from frame {}'s surface",
                            side.label(),
                            snapped.distance,
                            mesh.frame_index
                        );
                    }
                    snapped
                }
                1 => match (new_topology, point.location, calibration.frame1) {
                    (false, Some(location), _) => Snapped {
                        point: mesh.evaluate(location).ok_or(SnapError::EmptySurface {
                            frame: mesh.frame_index,
                        })?,
                        location: Some(location),
                        distance: 0.0,
                    },
                    (_, _, Some(anchors)) => resolve_anchor(anchors[s], mesh, index, joint, side)?,
                    _ => {
                        tracing::warn!(
                            "joint `{joint}` point {}: frame {} has a new topology and the calibration has no `frame1` entry; using the closest point to frame 0's position",
                            side.label(),
                            mesh.frame_index
                        );
                        closest(index, point.current, mesh.frame_index)?
                    }
                },
                _ => closest(index, point.projected, mesh.frame_index)?,
            };
            point.previous = if t == 0 { snapped.point } else { point.current };
            point.current = snapped.point;
            point.location = snapped.location;
            point.snap_distance = snapped.distance;
        }
    }
    Ok(())
}

/// The RebuildIndex stage: [`rebuild_or_refit_index`], with the index of
/// each new connectivity built where frames are decoded ([`PrepareIndex`]).
#[derive(Debug, Default, Clone, Copy)]
pub struct BvhIndexPlugin;

impl TrackPlugin for BvhIndexPlugin {
    fn build(&self, pipeline: &mut Pipeline) {
        let (recycler, prep) = IndexRecycler::new();
        let world = pipeline.world_mut();
        world.insert_resource(recycler);
        world.resource_mut::<FramePreps>().add(prep);
        pipeline.add_systems(rebuild_or_refit_index.in_set(TrackSystems::RebuildIndex));
    }
}

/// The Snap stage: [`snap_to_closest_point`].
#[derive(Debug, Default, Clone, Copy)]
pub struct ClosestPointSnapPlugin;

impl TrackPlugin for ClosestPointSnapPlugin {
    fn build(&self, pipeline: &mut Pipeline) {
        pipeline.add_systems(snap_to_closest_point.in_set(TrackSystems::Snap));
    }
}

#[cfg(test)]
mod tests {
    use bevy_ecs::system::RunSystemOnce;
    use glam::Vec3;

    use super::*;

    fn frame(z: f32, index: usize, topology: u64) -> MeshFrame {
        MeshFrame {
            positions: vec![
                Vec3::new(-1.0, -1.0, z),
                Vec3::new(1.0, -1.0, z),
                Vec3::new(0.0, 1.0, z),
            ],
            triangles: vec![[0, 1, 2]],
            topology: TopologyKey(topology),
            frame_index: index,
            time_s: index as f64,
            origin: format!("frame {index}"),
        }
    }

    /// An index built for `(index, topology)` on a triangle at height `z`.
    fn prepared(z: f32, index: usize, topology: u64) -> PreparedFrame {
        let f = frame(z, index, topology);
        let bvh = TriangleBvh::build_with_preset(&f.positions, &f.triangles, STAGE_PRESET).unwrap();
        PreparedFrame(vec![Box::new(PreparedIndex::new(&f, bvh))])
    }

    /// Runs the stage on `mesh` as the Load stage would put it, returning the
    /// height the index puts the surface at.
    fn run_stage(pipeline: &mut Pipeline, mesh: Entity, f: MeshFrame, prep: PreparedFrame) -> f32 {
        let world = pipeline.world_mut();
        let topology = f.topology;
        let frame = f.frame_index;
        world.entity_mut(mesh).insert((f, prep));
        world.write_message(TopologyChanged {
            mesh,
            frame,
            topology,
        });
        let stage: Result = world.run_system_once(rebuild_or_refit_index).unwrap();
        stage.unwrap();
        world
            .get::<SurfaceIndex>(mesh)
            .unwrap()
            .0
            .project_point(Vec3::ZERO)
            .unwrap()
            .point
            .z
    }

    #[test]
    fn the_stage_adopts_an_index_prepared_for_its_frame_and_ignores_others() {
        let mut pipeline = Pipeline::new();
        BvhIndexPlugin.build(&mut pipeline);
        let mesh = pipeline.world_mut().spawn(Mesh).id();
        // Prepared indices of a triangle lifted to z = 5 or 9: where the
        // index answers from shows which one the stage kept.
        assert_eq!(
            run_stage(&mut pipeline, mesh, frame(0.0, 0, 1), prepared(5.0, 0, 1)),
            5.0
        );
        assert_eq!(
            run_stage(&mut pipeline, mesh, frame(0.0, 1, 2), prepared(9.0, 1, 2)),
            9.0
        );
        // Built for another frame, or another connectivity: built anew.
        assert_eq!(
            run_stage(&mut pipeline, mesh, frame(0.0, 2, 3), prepared(5.0, 7, 3)),
            0.0
        );
        assert_eq!(
            run_stage(&mut pipeline, mesh, frame(0.0, 3, 4), prepared(5.0, 3, 9)),
            0.0
        );
        // Nothing prepared: built anew.
        assert_eq!(
            run_stage(
                &mut pipeline,
                mesh,
                frame(2.0, 4, 5),
                PreparedFrame::default()
            ),
            2.0
        );
    }

    #[test]
    fn the_prep_builds_once_per_connectivity_and_reuses_what_the_stage_hands_back() {
        let (recycler, mut prep) = IndexRecycler::new();
        let built = |prep: &mut PrepareIndex, f: &MeshFrame| {
            prep.prepare(f)
                .map(|b| b.downcast::<PreparedIndex>().unwrap())
        };
        let first = built(&mut prep, &frame(0.0, 0, 1)).unwrap();
        assert_eq!((first.frame, first.topology), (0, TopologyKey(1)));
        assert!(
            built(&mut prep, &frame(1.0, 1, 1)).is_none(),
            "same connectivity"
        );
        recycler.0.try_send(first.value).unwrap();
        let second = built(&mut prep, &frame(3.0, 2, 2)).unwrap();
        assert!(prep.spare.is_empty(), "the spare was rebuilt");
        assert_eq!(second.value.project_point(Vec3::ZERO).unwrap().point.z, 3.0);
        // A mesh the index cannot take is left to the stage to report.
        let mut bad = frame(0.0, 3, 3);
        bad.positions[0].x = f32::NAN;
        assert!(built(&mut prep, &bad).is_none());
    }
}
