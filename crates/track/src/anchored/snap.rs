//! The anchored Snap stage system and its plugin.

use std::collections::HashMap;

use bevy_ecs::prelude::*;
use glam::Vec3;
use voltrack_core::{
    FramePreps, JointLocator, Mesh, MeshFrame, PairCalibration, PairOf, PairSide, ParentJoint,
    Pipeline, PointPair, PreparedFrame, SequenceClock, SurfaceLocation, TrackPlugin, TrackSettings,
    TrackSystems, TrackedPoint,
};
use voltrack_spatial::{
    IndexRefit, IndexState, SnapError, SurfaceIndex, SurfaceQuery, resolve_anchor,
};

use super::confidence::{ConfidenceScale, drift_confidence, transfer_confidence};
use super::history::{MeshHistory, PrepareAdjacency, VertexAdjacency};
use super::hold::{
    HELD_CONFIDENCE, PairShape, WIDTH_TOLERANCE, held_offset, lost_side, neighbours_of,
    worth_holding,
};
use super::origin::AnchorOrigin;
use super::surface::Surface;
use super::tear::{EdgeJitter, torn};
use super::transfer::{
    OldSegment, PatchReferences, TransferSettings, Transferred, carry_with,
    transfer_with_references,
};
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
    /// Each point's last transfer's [`Transferred::velocity`](super::Transferred::velocity):
    /// its prediction when the old mesh lived a single frame. Keyed by pair and side.
    pub last_motion: HashMap<(Entity, PairSide), RigidMotion>,
    /// Each pair's shape: its frame-0 width and layout, its last sound offset.
    pub shapes: HashMap<Entity, PairShape>,
    /// Each point's velocity over the previous frame (mesh units a frame).
    pub velocity: HashMap<(Entity, PairSide), Vec3>,
    /// Edge lengths of each point's anchor triangle when it was anchored.
    pub edges: HashMap<(Entity, PairSide), [f32; 3]>,
    /// Each point's reference patches (see [`PatchReferences`]).
    pub references: HashMap<(Entity, PairSide), PatchReferences>,
    /// The sequence's edge jitter, which sets how far an anchor triangle
    /// must stretch to count as torn.
    pub jitter: EdgeJitter,
    /// Where each point was anchored ([`AnchorOrigin`]), for its next transfer.
    pub origins: HashMap<(Entity, PairSide), AnchorOrigin>,
    /// The points whose anchor triangle tore on this frame, on the same
    /// topology as the last, and that a transfer carried afresh (their
    /// segments may carry them better: see [`crate::segments::repair`]).
    pub torn: Vec<(Entity, PairSide)>,
    /// Whether the last rebuild's old mesh lived a single frame. With this
    /// rebuild's, the points are in a run of meshes rebuilt every frame,
    /// where transfers take their corrections less a deadband (see
    /// [`deadband`](super::deadband)).
    pub last_rebuild_single: bool,
    /// Whether this frame's transfers were in a run of meshes rebuilt every
    /// frame (as the deadband's test); the Centroid stage weighs the pairs by it.
    pub in_run: bool,
}

/// Whether this frame's transfers are in a run of meshes rebuilt every
/// frame: it is a rebuild (`rebuilt`), its old mesh lived a single frame
/// (`old_frames`, the frames the old topology segment kept), and so did
/// the last rebuild's (`last_rebuild_single`, updated here). In such a
/// run nothing else holds a still part, and each registration's error
/// would add up, so transfers take their corrections less a deadband
/// (and the segment poses theirs: [`crate::segments::pose_deadband`]).
/// Where a single frame's mesh comes between longer ones the reference
/// patches hold it, and a deadband would only drop some of a moving
/// limb's correction (`docs/accuracy-report.md`). A torn triangle's
/// transfer within a segment is no rebuild, and leaves the record alone.
pub(crate) fn in_rebuilt_run(
    last_rebuild_single: &mut bool,
    rebuilt: bool,
    old_frames: usize,
) -> bool {
    if !rebuilt {
        return false;
    }
    let single = old_frames < 2;
    std::mem::replace(last_rebuild_single, single) && single
}

/// Edge lengths of the triangle under `at` (what the tear test compares).
pub(crate) fn triangle_edges(mesh: &MeshFrame, at: SurfaceLocation) -> [f32; 3] {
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
        // Carried by its partner's motion, it shares its partner's blind spots.
        moved.unseen = if good.unseen.spread() >= bad.unseen.spread() {
            good.unseen
        } else {
            bad.unseen
        };
        *bad = moved;
    }
}

struct Job {
    pair: Entity,
    side: PairSide,
    location: Option<SurfaceLocation>,
    start: Option<Vec3>,
    current: Vec3,
    last_motion: Option<RigidMotion>,
    references: PatchReferences,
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
/// there; every other new topology is crossed by [`transfer_point`](super::transfer_point).
pub fn anchored_snap(
    clock: Res<SequenceClock>,
    settings: Res<TrackSettings>,
    mut body: ResMut<BodySize>,
    mut history: ResMut<MeshHistory>,
    mut state: ResMut<AnchorState>,
    mut meshes: Query<
        (
            &MeshFrame,
            &mut SurfaceIndex,
            Option<&mut IndexState>,
            Option<&mut PreparedFrame>,
        ),
        With<Mesh>,
    >,
    mut pairs: PairQuery<'_, '_>,
    joints: Query<(&JointLocator, Option<&ParentJoint>)>,
) -> Result {
    let (mesh, mut surface_index, index_state, prepared) =
        meshes.single_mut().map_err(|_| SnapError::NoIndex)?;
    let t = clock.frames_loaded.saturating_sub(1);
    let same_topology = t > 0 && history.topology() == Some(mesh.topology);
    if t == 0 {
        *body = BodySize::of(mesh);
        state.last_rebuild_single = false;
    }
    let threshold = settings.confidence_threshold;
    let use_frame1 = t == 1 && !same_topology;
    if t == 0 || !same_topology {
        // A new triangulation: last frame's triangles say nothing of this one's.
        state.jitter.forget_all();
    }
    if same_topology {
        // This frame's jitter first: a noisy frame must not pass for a torn one.
        for (entity, pair, _, _) in &pairs {
            for side in PairSide::BOTH {
                if let Some(location) = pair.get(side).location {
                    state
                        .jitter
                        .observe((entity, side), location, triangle_edges(mesh, location));
                }
            }
        }
    }
    state.jitter.end_frame();
    let tear_change = state.jitter.tear_change(body.0);
    let mut jobs = Vec::new();
    state.torn.clear();
    for (entity, mut pair, calibration, of) in &mut pairs {
        let joint = joints
            .get(of.0)
            .map(|(j, _)| j.name.as_str())
            .unwrap_or("?");
        for side in PairSide::BOTH {
            let point = pair.get_mut(side);
            let anchor = match (t, use_frame1.then_some(calibration.frame1).flatten()) {
                (0, _) => Some(calibration.frame0[side as usize]),
                (_, Some(frame1)) => Some(frame1[side as usize]),
                _ => None,
            };
            if let Some(anchor) = anchor {
                // A new topology (frame 0, or frame 1's anchors): just built, so fresh.
                let snapped = resolve_anchor(anchor, mesh, &surface_index.0, joint, side)?;
                if t == 0 && snapped.distance > settings.calibration_warn_distance {
                    tracing::warn!(
                        "joint `{joint}` point {}: the calibration point is {} from frame {}'s surface",
                        side.label(),
                        snapped.distance,
                        mesh.frame_index
                    );
                }
                set(point, snapped.point, snapped.location, t);
                state.references.remove(&(entity, side));
                point.snap_distance = snapped.distance;
                point.confidence = 1.0;
                point.drift_confidence = 1.0;
                point.flagged = false;
                continue;
            }
            let stretched = point.location.is_some_and(|l| {
                state
                    .edges
                    .get(&(entity, side))
                    .is_some_and(|&e0| torn(&triangle_edges(mesh, l), &e0, tear_change))
            });
            if same_topology && stretched {
                state.torn.push((entity, side));
            }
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
                    start: state.origins.get(&(entity, side)).and_then(|o| {
                        let miss = AnchorOrigin::allowed_miss(state.jitter.noise_sigma()?, body.0);
                        o.carried(history.topology(), history.frames().front()?, miss)
                    }),
                    current: point.current,
                    last_motion: state.last_motion.get(&(entity, side)).copied(),
                    // Taken, not copied: the transfer hands them back.
                    references: state.references.remove(&(entity, side)).unwrap_or_default(),
                }),
            }
        }
    }

    let in_run = t > 0
        && in_rebuilt_run(
            &mut state.last_rebuild_single,
            !same_topology,
            history.frames().len(),
        );
    state.in_run = in_run;
    let transfer = TransferSettings::for_body(body.0);
    let scale = ConfidenceScale::for_body(body.0);
    // Within a segment the index is needed only to carry a point or to put
    // one back (see `IndexRefit::OnDemand`).
    let unsound = pairs.iter().any(|(entity, pair, _, _)| {
        state
            .shapes
            .get(&entity)
            .is_some_and(|s| !s.is_sound(pair.a.current, pair.b.current))
    });
    if (!jobs.is_empty() || unsound)
        && let Some(mut index_state) = index_state
    {
        index_state.refresh(&mut surface_index, mesh)?;
    }
    let index = &surface_index.0;
    let surface = Surface { mesh, index };
    if !jobs.is_empty() {
        history.adjacency();
        let transfer = if in_run {
            transfer
        } else {
            transfer.without_deadband()
        };
        let results: Vec<Option<(Transferred, PatchReferences)>> = {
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
                job.location.and_then(|l| {
                    transfer_with_references(
                        &old,
                        l,
                        job.start,
                        job.last_motion,
                        &job.references,
                        &surface,
                        &transfer,
                    )
                })
            })
        };
        let (mut results, mut references): (
            Vec<Option<Transferred>>,
            Vec<Option<PatchReferences>>,
        ) = results
            .into_iter()
            .map(|r| match r {
                Some((t, r)) => (Some(t), Some(r)),
                None => (None, None),
            })
            .unzip();
        for k in 1..jobs.len() {
            if jobs[k].pair == jobs[k - 1].pair
                && let Some(width) = state.shapes.get(&jobs[k].pair).map(|s| s.width0)
                && let [Some(a), Some(b)] = &mut results[k - 1..=k]
            {
                let before = [a.point, b.point];
                keep_width([a, b], width, &surface, &transfer, &scale);
                // A point re-carried by its partner left its latest
                // reference; its origin still says where it belongs.
                for (slot, moved, unseen) in [
                    (k - 1, a.point != before[0], a.unseen),
                    (k, b.point != before[1], b.unseen),
                ] {
                    if moved && let Some(r) = &mut references[slot] {
                        r.recent = None;
                        r.unseen = unseen;
                    }
                }
            }
        }
        for ((job, result), reference) in jobs.iter().zip(results).zip(references) {
            match reference {
                Some(r) => state.references.insert((job.pair, job.side), r),
                None => state.references.remove(&(job.pair, job.side)),
            };
            let Ok((_, mut pair, _, _)) = pairs.get_mut(job.pair) else {
                continue;
            };
            let point = pair.get_mut(job.side);
            match result {
                Some(moved) => {
                    set(point, moved.point, Some(moved.location), t);
                    point.snap_distance = moved.snap_distance;
                    point.confidence = transfer_confidence(&moved, &scale);
                    point.drift_confidence = drift_confidence(&moved, &scale);
                    state
                        .last_motion
                        .insert((job.pair, job.side), moved.velocity());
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
    let mut carried: std::collections::HashSet<(Entity, PairSide)> =
        jobs.iter().map(|j| (j.pair, j.side)).collect();
    if t == 0 {
        for (entity, pair, _, _) in &pairs {
            state
                .shapes
                .insert(entity, PairShape::new(pair.a.current, pair.b.current));
        }
    }
    carried.extend(hold_pairs(
        &mut pairs, &joints, &mut state, &surface, &transfer, body.0,
    ));
    let mut anchored = Vec::new();
    for (entity, mut pair, _, _) in &mut pairs {
        for side in PairSide::BOTH {
            let point = pair.get_mut(side);
            if (t == 0 || use_frame1 || carried.contains(&(entity, side)))
                && let Some(location) = point.location
            {
                let edges = triangle_edges(mesh, location);
                state.edges.insert((entity, side), edges);
                state.jitter.observe((entity, side), location, edges);
                anchored.push(((entity, side), point.current, location));
            }
            point.flagged = point.reported_confidence() < threshold;
            let velocity = if t == 0 {
                Vec3::ZERO
            } else {
                point.current - point.previous
            };
            state.velocity.insert((entity, side), velocity);
        }
    }
    let adjacency = prepared.and_then(|mut p| p.take_for::<VertexAdjacency>(mesh));
    history.push_prepared(mesh, adjacency);
    if !anchored.is_empty() {
        let adjacency = history.adjacency();
        for (key, point, location) in anchored {
            let origin = mesh
                .triangles
                .get(location.triangle as usize)
                .and_then(|seeds| {
                    AnchorOrigin::gather(
                        mesh.topology,
                        point,
                        seeds,
                        &mesh.positions,
                        adjacency,
                        body.0,
                    )
                });
            match origin {
                Some(o) => state.origins.insert(key, o),
                None => state.origins.remove(&key),
            };
        }
    }
    Ok(())
}

type PairQuery<'w, 's> = Query<
    'w,
    's,
    (
        Entity,
        &'static mut PointPair,
        &'static PairCalibration,
        &'static PairOf,
    ),
>;

/// Each joint's points (a and b of each of its pairs), in query order.
fn joint_points(pairs: &PairQuery<'_, '_>) -> HashMap<Entity, Vec<Vec3>> {
    let mut out: HashMap<Entity, Vec<Vec3>> = HashMap::new();
    for (_, pair, _, of) in pairs {
        out.entry(of.0)
            .or_default()
            .extend([pair.a.current, pair.b.current]);
    }
    out
}

/// Caps both points' confidence: the pair is unsound and nothing was moved.
fn flag_both(pair: &mut PointPair) {
    for side in PairSide::BOTH {
        let point = pair.get_mut(side);
        point.confidence = point.confidence.min(HELD_CONFIDENCE);
    }
}

/// Checks every pair's shape (see [`super::hold`]): records each sound pair
/// as the reference for later frames, and puts back the point of each
/// unsound pair that left its limb; returns the points it moved.
fn hold_pairs(
    pairs: &mut PairQuery<'_, '_>,
    joints: &Query<(&JointLocator, Option<&ParentJoint>)>,
    state: &mut AnchorState,
    surface: &Surface<'_>,
    transfer: &TransferSettings,
    body_size: f32,
) -> Vec<(Entity, PairSide)> {
    let points = joint_points(pairs);
    let parents: HashMap<Entity, Entity> = points
        .keys()
        .filter_map(|&j| Some((j, joints.get(j).ok()?.1?.0)))
        .collect();
    let neighbours = neighbours_of(&parents);
    // Strains closer than this cannot say which point left.
    let margin = 0.003 * body_size;
    let mut held = Vec::new();
    for (entity, mut pair, _, of) in pairs.iter_mut() {
        let Some(shape) = state.shapes.get_mut(&entity) else {
            continue;
        };
        let (a, b) = (pair.a.current, pair.b.current);
        let around: Vec<Vec3> = neighbours
            .get(&of.0)
            .into_iter()
            .flatten()
            .filter_map(|n| points.get(n))
            .flatten()
            .copied()
            .collect();
        if shape.is_sound(a, b) {
            shape.set_sound(a, b, &around);
            continue;
        }
        let jolt = |side: PairSide| {
            let point = pair.get(side);
            state
                .velocity
                .get(&(entity, side))
                .map_or(0.0, |&v| (point.current - point.previous - v).length())
        };
        let Some(lost) = lost_side(
            shape,
            [a, b],
            [pair.a.confidence, pair.b.confidence],
            [jolt(PairSide::A), jolt(PairSide::B)],
            &around,
            margin,
        ) else {
            // Unsound, but which point left cannot be told: say so on both.
            flag_both(&mut pair);
            continue;
        };
        let kept = lost.other();
        let anchor = pair.get(kept).current;
        let parent_points = parents
            .get(&of.0)
            .and_then(|p| points.get(p))
            .map_or(&[][..], Vec::as_slice);
        let offset = held_offset(shape, lost, anchor, parent_points);
        let expected = anchor + offset;
        // The pair is a chord across the limb: the lost point faces away from its partner.
        let normal = offset.normalize_or_zero();
        let snap = surface
            .snap_with_normal(
                expected,
                normal,
                transfer.snap_min_cos,
                transfer.snap_search,
            )
            // No surface where the partner says the point is: the limb is
            // not there either, and moving the point would only make it
            // worse, unless it has ridden much farther off than that.
            .filter(|snap| {
                worth_holding(
                    snap.distance,
                    pair.get(lost).current.distance(expected),
                    shape.width0,
                )
            });
        let Some(snap) = snap else {
            flag_both(&mut pair);
            continue;
        };
        let confidence = pair.get(kept).confidence.min(HELD_CONFIDENCE);
        let drift_confidence = pair.get(kept).drift_confidence;
        let point = pair.get_mut(lost);
        point.current = snap.point;
        point.location = Some(snap.location);
        point.snap_distance = snap.distance;
        point.confidence = confidence;
        point.drift_confidence = drift_confidence;
        // The offset as turned, not as snapped: a snap's error must not feed
        // the next frame's offset.
        shape.set_offset_towards(lost, offset);
        if let Some(motion) = state.last_motion.get(&(entity, kept)).copied() {
            state.last_motion.insert((entity, lost), motion);
        }
        // Put back from its partner: its latest reference is no longer its
        // own, and it shares its partner's blind spots.
        let unseen = state.references.get(&(entity, kept)).map(|r| r.unseen);
        if let Some(r) = state.references.get_mut(&(entity, lost)) {
            r.recent = None;
            if let Some(unseen) = unseen {
                r.unseen = unseen;
            }
        }
        held.push((entity, lost));
    }
    held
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

/// The anchored Snap stage: [`anchored_snap`], with its resources and the
/// [`PrepareAdjacency`] prep.
#[derive(Debug, Default, Clone, Copy)]
pub struct AnchoredSnapPlugin;

impl TrackPlugin for AnchoredSnapPlugin {
    fn build(&self, pipeline: &mut Pipeline) {
        let world = pipeline.world_mut();
        world.init_resource::<BodySize>();
        world.init_resource::<MeshHistory>();
        world.init_resource::<AnchorState>();
        // Points ride their triangles within a segment: refit only when asked.
        world.insert_resource(IndexRefit::OnDemand);
        world
            .resource_mut::<FramePreps>()
            .add(PrepareAdjacency::default());
        pipeline.add_systems(anchored_snap.in_set(TrackSystems::Snap));
    }
}

#[cfg(test)]
mod tests {
    use super::in_rebuilt_run;

    /// The frames after frame 0 of a take whose meshes live `lengths`
    /// frames each, with a torn triangle's transfer on every frame within a
    /// segment: for each rebuild, whether it is in a run of meshes rebuilt
    /// every frame.
    fn runs(lengths: &[usize]) -> Vec<bool> {
        let mut last_single = false;
        let mut out = Vec::new();
        for (k, &length) in lengths.iter().enumerate() {
            if k > 0 {
                // The rebuild that starts this segment; the old one kept its frames.
                out.push(in_rebuilt_run(&mut last_single, true, lengths[k - 1]));
            }
            for kept in 1..length {
                // Within the segment (a tear), on its `kept + 1`th frame.
                assert!(!in_rebuilt_run(&mut last_single, false, kept));
            }
        }
        out
    }

    #[test]
    fn only_a_rebuild_after_two_single_frame_meshes_is_in_a_run() {
        // Rebuilt every frame: from the second rebuild on.
        assert_eq!(runs(&[1, 1, 1, 1]), [false, true, true]);
        // A single frame's mesh between longer ones is no run, and the
        // tears within the long ones do not make one.
        assert_eq!(runs(&[5, 1, 5, 1, 5]), [false, false, false, false]);
        assert_eq!(
            runs(&[2, 1, 1, 3, 1, 1, 1]),
            [false, false, true, false, false, true]
        );
    }
}
