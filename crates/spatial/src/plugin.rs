//! The RebuildIndex and Snap stages on the BVH.

use bevy_ecs::prelude::*;
use voltrack_core::{
    Anchor, JointLocator, Mesh, MeshFrame, PairCalibration, PairOf, PairSide, Pipeline, PointPair,
    SequenceClock, SurfaceLocation, TopologyChanged, TrackPlugin, TrackSettings, TrackSystems,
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

/// Builds the index on a new topology and refits it when only the vertices moved.
pub fn rebuild_or_refit_index(
    mut commands: Commands,
    refit: Option<Res<IndexRefit>>,
    mut topology_changed: MessageReader<TopologyChanged>,
    mut meshes: Query<
        (
            Entity,
            Ref<MeshFrame>,
            Option<&mut SurfaceIndex>,
            Option<&mut IndexState>,
        ),
        With<Mesh>,
    >,
) -> Result {
    let on_demand = refit.is_some_and(|r| *r == IndexRefit::OnDemand);
    let changed: Vec<Entity> = topology_changed.read().map(|m| m.mesh).collect();
    for (entity, frame, index, state) in &mut meshes {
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
                index.0.rebuild(&frame.positions, &frame.triangles)?;
                if let Some(mut state) = state {
                    state.stale = false;
                }
            }
            None => {
                // A tracker makes a few dozen queries a frame, so build time
                // matters more than query time: the fastest build wins
                // (see the spatial crate's benchmarks).
                let bvh = TriangleBvh::build_with_preset(
                    &frame.positions,
                    &frame.triangles,
                    BvhPreset::FastestBuild,
                )?;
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

/// The RebuildIndex stage: [`rebuild_or_refit_index`].
#[derive(Debug, Default, Clone, Copy)]
pub struct BvhIndexPlugin;

impl TrackPlugin for BvhIndexPlugin {
    fn build(&self, pipeline: &mut Pipeline) {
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
