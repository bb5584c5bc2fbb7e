//! The anchored Snap stage system and its plugin.

use std::collections::HashMap;

use bevy_ecs::prelude::*;
use glam::Vec3;
use voltrack_core::{
    JointLocator, Mesh, MeshFrame, PairCalibration, PairOf, PairSide, Pipeline, PointPair,
    SequenceClock, SurfaceLocation, TrackPlugin, TrackSettings, TrackSystems, TrackedPoint,
};
use voltrack_spatial::{SnapError, SurfaceIndex, SurfaceQuery, resolve_anchor};

use super::confidence::{ConfidenceScale, transfer_confidence};
use super::history::MeshHistory;
use super::surface::Surface;
use super::transfer::{OldSegment, TransferSettings, Transferred, carry_with, transfer_point};
use crate::geometry::RigidMotion;

/// The body's size: the largest extent of frame 0's bounding box, mesh
/// units. Every tolerance of the anchored method is relative to it.
#[derive(Resource, Debug, Clone, Copy, PartialEq, Default)]
pub struct BodySize(pub f32);

impl BodySize {
    /// The largest extent of `mesh`'s bounding box.
    #[must_use]
    pub fn of(mesh: &MeshFrame) -> Self {
        let (lo, hi) = mesh
            .positions
            .iter()
            .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
                (lo.min(p), hi.max(p))
            });
        Self((hi - lo).max_element().max(0.0))
    }
}

/// Per-point state the anchored snap keeps between frames.
#[derive(Resource, Debug, Default, Clone)]
pub struct AnchorState {
    /// Each point's patch motion over its last transfer, keyed by pair and side.
    pub last_motion: HashMap<(Entity, PairSide), RigidMotion>,
    /// Each pair's width |b − a| on frame 0.
    pub width: HashMap<Entity, f32>,
    /// Edge lengths of each point's anchor triangle when it was anchored.
    pub edges: HashMap<(Entity, PairSide), [f32; 3]>,
}

/// How far an anchor triangle may stretch (an edge's length over its
/// length when anchored, either way) before the point is carried afresh:
/// a triangle that bridges two body parts at a contact tears apart as they
/// separate, and a point on it would ride neither.
const MAX_STRETCH: f32 = 1.35;

fn triangle_edges(mesh: &MeshFrame, at: SurfaceLocation) -> [f32; 3] {
    let Some(&[i, j, k]) = mesh.triangles.get(at.triangle as usize) else {
        return [0.0; 3];
    };
    let p = |v: u32| {
        mesh.positions
            .get(v as usize)
            .copied()
            .unwrap_or(Vec3::ZERO)
    };
    [
        p(i).distance(p(j)),
        p(j).distance(p(k)),
        p(k).distance(p(i)),
    ]
}

/// The largest ratio between matching edges, either way (1 when unchanged).
fn stretch(now: &[f32; 3], then: &[f32; 3]) -> f32 {
    now.iter()
        .zip(then)
        .map(|(&a, &b)| {
            if a > 0.0 && b > 0.0 {
                (a / b).max(b / a)
            } else if a == b {
                1.0
            } else {
                f32::INFINITY
            }
        })
        .fold(1.0, f32::max)
}

/// Relative change of a pair's width beyond which one of its points is
/// taken to have jumped (a limb's cross-section does not change by a quarter).
const WIDTH_TOLERANCE: f32 = 0.25;

/// Of two carried points whose distance left the pair's frame-0 width,
/// re-carries the less confident one with its partner's motion.
fn keep_width(
    pair: [&mut Transferred; 2],
    width: f32,
    surface: &Surface<'_>,
    settings: &TransferSettings,
    scale: &ConfidenceScale,
) {
    let [a, b] = pair;
    let change = |a: &Transferred, b: &Transferred| (a.point.distance(b.point) - width).abs();
    if width.is_nan() || width <= 0.0 || change(a, b) <= WIDTH_TOLERANCE * width {
        return;
    }
    let (good, bad) = if transfer_confidence(a, scale) >= transfer_confidence(b, scale) {
        (a, b)
    } else {
        (b, a)
    };
    if let Some(mut moved) = carry_with(
        good.motion,
        bad.start,
        bad.start_normal,
        good.fit,
        surface,
        settings,
    ) && change(good, &moved) < change(good, bad)
    {
        // Say that it was rescued: no better than half confident.
        moved.fit.inlier_share = moved.fit.inlier_share.min(0.35);
        *bad = moved;
    }
}

struct Job {
    pair: Entity,
    side: PairSide,
    location: Option<SurfaceLocation>,
    current: Vec3,
    last_motion: Option<RigidMotion>,
}

fn set(point: &mut TrackedPoint, position: Vec3, location: Option<SurfaceLocation>, t: usize) {
    point.previous = if t == 0 { position } else { point.current };
    point.current = position;
    point.location = location;
}

/// The anchored Snap stage (see the [module docs](super)).
///
/// Frame 0 starts every point at its calibration anchor; frame 1, when it
/// has a new topology and the calibration gives `frame1` anchors, starts
/// there; every other new topology is crossed by [`transfer_point`].
pub fn anchored_snap(
    clock: Res<SequenceClock>,
    settings: Res<TrackSettings>,
    mut body: ResMut<BodySize>,
    mut history: ResMut<MeshHistory>,
    mut state: ResMut<AnchorState>,
    meshes: Query<(&MeshFrame, &SurfaceIndex), With<Mesh>>,
    mut pairs: Query<(Entity, &mut PointPair, &PairCalibration, &PairOf)>,
    joints: Query<&JointLocator>,
) -> Result {
    let (mesh, SurfaceIndex(index)) = meshes.single().map_err(|_| SnapError::NoIndex)?;
    let t = clock.frames_loaded.saturating_sub(1);
    let same_topology = t > 0 && history.topology() == Some(mesh.topology);
    if t == 0 {
        *body = BodySize::of(mesh);
    }
    let threshold = settings.confidence_threshold;
    let use_frame1 = t == 1 && !same_topology;
    let mut jobs = Vec::new();
    for (entity, mut pair, calibration, of) in &mut pairs {
        let joint = joints.get(of.0).map(|j| j.name.as_str()).unwrap_or("?");
        for side in PairSide::BOTH {
            let point = pair.get_mut(side);
            let anchor = match (t, use_frame1.then_some(calibration.frame1).flatten()) {
                (0, _) => Some(calibration.frame0[side as usize]),
                (_, Some(frame1)) => Some(frame1[side as usize]),
                _ => None,
            };
            if let Some(anchor) = anchor {
                let snapped = resolve_anchor(anchor, mesh, index, joint, side)?;
                if t == 0 && snapped.distance > settings.calibration_warn_distance {
                    tracing::warn!(
                        "joint `{joint}` point {}: the calibration point is {} from frame {}'s surface",
                        side.label(),
                        snapped.distance,
                        mesh.frame_index
                    );
                }
                set(point, snapped.point, snapped.location, t);
                point.snap_distance = snapped.distance;
                point.confidence = 1.0;
                point.flagged = false;
                continue;
            }
            let stretched = point.location.is_some_and(|l| {
                state
                    .edges
                    .get(&(entity, side))
                    .is_some_and(|&e0| stretch(&triangle_edges(mesh, l), &e0) > MAX_STRETCH)
            });
            match (same_topology && !stretched, point.location) {
                (true, Some(location)) => {
                    let position = mesh.evaluate(location).ok_or(SnapError::EmptySurface {
                        frame: mesh.frame_index,
                    })?;
                    set(point, position, Some(location), t);
                    point.snap_distance = 0.0;
                }
                _ => jobs.push(Job {
                    pair: entity,
                    side,
                    location: point.location,
                    current: point.current,
                    last_motion: state.last_motion.get(&(entity, side)).copied(),
                }),
            }
        }
    }

    if !jobs.is_empty() {
        let transfer = TransferSettings::for_body(body.0);
        let scale = ConfidenceScale::for_body(body.0);
        let surface = Surface { mesh, index };
        history.adjacency();
        let results: Vec<Option<Transferred>> = {
            let history = &*history;
            let frames: Vec<&[Vec3]> = history.frames().iter().map(Vec::as_slice).collect();
            let Some(adjacency) = history.built_adjacency() else {
                return Err(SnapError::NoIndex.into());
            };
            let old = OldSegment {
                frames: &frames,
                triangles: history.triangles(),
                adjacency,
            };
            run_parallel(&jobs, |job| {
                job.location
                    .and_then(|l| transfer_point(&old, l, job.last_motion, &surface, &transfer))
            })
        };
        let mut results = results;
        for k in 1..jobs.len() {
            if jobs[k].pair == jobs[k - 1].pair
                && let Some(&width) = state.width.get(&jobs[k].pair)
                && let [Some(a), Some(b)] = &mut results[k - 1..=k]
            {
                keep_width([a, b], width, &surface, &transfer, &scale);
            }
        }
        for (job, result) in jobs.iter().zip(results) {
            let Ok((_, mut pair, _, _)) = pairs.get_mut(job.pair) else {
                continue;
            };
            let point = pair.get_mut(job.side);
            match result {
                Some(moved) => {
                    set(point, moved.point, Some(moved.location), t);
                    point.snap_distance = moved.snap_distance;
                    point.confidence = transfer_confidence(&moved, &scale);
                    state.last_motion.insert((job.pair, job.side), moved.motion);
                }
                None => {
                    // Nothing to register against: the plain closest point, and say so.
                    let hit = index
                        .project_point(job.current)
                        .ok_or(SnapError::EmptySurface {
                            frame: mesh.frame_index,
                        })?;
                    set(point, hit.point, Some(hit.location()), t);
                    point.snap_distance = hit.distance;
                    point.confidence = 0.0;
                    state.last_motion.remove(&(job.pair, job.side));
                }
            }
        }
    }
    let carried: std::collections::HashSet<(Entity, PairSide)> =
        jobs.iter().map(|j| (j.pair, j.side)).collect();
    for (entity, mut pair, _, _) in &mut pairs {
        if t == 0 {
            state
                .width
                .insert(entity, pair.a.current.distance(pair.b.current));
        }
        for side in PairSide::BOTH {
            let point = pair.get_mut(side);
            if (t == 0 || use_frame1 || carried.contains(&(entity, side)))
                && let Some(location) = point.location
            {
                state
                    .edges
                    .insert((entity, side), triangle_edges(mesh, location));
            }
            point.flagged = point.confidence < threshold;
        }
    }
    history.push(mesh);
    Ok(())
}

/// Runs `f` over `jobs` on the machine's cores, results in job order (so
/// the output does not depend on the number of threads).
fn run_parallel<J: Sync, R: Send>(jobs: &[J], f: impl Fn(&J) -> R + Sync) -> Vec<R> {
    let threads = std::thread::available_parallelism()
        .map_or(1, usize::from)
        .min(jobs.len().max(1));
    if threads <= 1 {
        return jobs.iter().map(f).collect();
    }
    let chunk = jobs.len().div_ceil(threads);
    std::thread::scope(|scope| {
        let handles: Vec<_> = jobs
            .chunks(chunk)
            .map(|part| scope.spawn(|| part.iter().map(&f).collect::<Vec<R>>()))
            .collect();
        handles
            .into_iter()
            .flat_map(|h| h.join().unwrap_or_else(|e| std::panic::resume_unwind(e)))
            .collect()
    })
}

/// The anchored Snap stage: [`anchored_snap`], with its resources.
#[derive(Debug, Default, Clone, Copy)]
pub struct AnchoredSnapPlugin;

impl TrackPlugin for AnchoredSnapPlugin {
    fn build(&self, pipeline: &mut Pipeline) {
        let world = pipeline.world_mut();
        world.init_resource::<BodySize>();
        world.init_resource::<MeshHistory>();
        world.init_resource::<AnchorState>();
        pipeline.add_systems(anchored_snap.in_set(TrackSystems::Snap));
    }
}
