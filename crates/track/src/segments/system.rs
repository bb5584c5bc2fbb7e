//! The segment tracking system and its state.

use std::collections::HashMap;

use bevy_ecs::prelude::*;
use glam::{DQuat, DVec3, Quat, Vec3};
use voltrack_core::{
    CalibratedCentre, JointLocator, JointPairs, Mesh, MeshFrame, ParentJoint, PointPair,
    SegmentPose, SequenceClock, SurfaceLocation, TopologyKey, TrackSettings,
};
use voltrack_spatial::{IndexState, SnapError, SurfaceIndex};

use super::cluster::{Bone, ClusterSettings, choose_markers, vertex_normals};
use super::pose::{
    PoseFit, RUN_POSE_DEADBAND, RUN_POSE_VELOCITY_SHARE, SEEN_STEP_DAMPING, fit_pose,
    pose_deadband, predict_pose, predict_seen_step,
};
use super::trunk::{build_trunks, gap_along_bone, pin_along_bone};
use crate::anchored::{BodySize, NormalSnap, Surface, VELOCITY_BLIND_FLOOR, falloff};
use crate::geometry::RigidMotion;

/// One virtual marker of a segment's cluster.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Marker {
    /// Where it rides the current mesh; `None` once lost, until the next rebuild.
    pub location: Option<SurfaceLocation>,
    /// Its position on frame 0: the cluster's rigid layout.
    pub layout0: Vec3,
    /// Its surface normal on frame 0.
    pub normal0: Vec3,
    /// Its position on the current frame.
    pub current: Vec3,
    /// Sum of its positions pulled back to frame 0 by the segment's pose over
    /// the current topology segment: its own shape, noise averaged out.
    local_sum: Vec3,
    local_count: u32,
}

impl Marker {
    /// A marker riding `location` of frame 0, at `position` with `normal`.
    #[must_use]
    pub fn at(location: SurfaceLocation, position: Vec3, normal: Vec3) -> Self {
        Self {
            location: Some(location),
            layout0: position,
            normal0: normal,
            current: position,
            local_sum: Vec3::ZERO,
            local_count: 0,
        }
    }

    /// Its position in frame 0's space as the current topology segment saw
    /// it, or its layout before any frame did.
    #[must_use]
    pub fn local(&self) -> Vec3 {
        if self.local_count == 0 {
            self.layout0
        } else {
            self.local_sum / self.local_count as f32
        }
    }
}

/// A body segment's cluster: the markers on the bone from a joint to its first child.
#[derive(Debug, Clone, PartialEq)]
pub struct Cluster {
    /// The joint the segment starts at (carries the [`SegmentPose`]).
    pub joint: Entity,
    /// The joint it ends at.
    pub child: Entity,
    /// The markers.
    pub markers: Vec<Marker>,
    /// The markers' frame-0 centroid.
    pub centroid0: Vec3,
    /// The bone's direction on frame 0 (unit; zero for a bone of no length).
    pub axis0: Vec3,
    /// The joint's and the child's centres on frame 0.
    pub centres0: [Vec3; 2],
    /// The last poses, newest first (at most [`super::pose::PREDICTION_FRAMES`]).
    pub history: Vec<RigidMotion>,
    /// The last robust fit.
    pub fit: Option<PoseFit>,
    /// How sure the poses were over the frames so far.
    pub record: PoseRecord,
    /// How far along the bone the parent's pose carried the segment's first
    /// joint from where its own put it, on the last frame outside a run of
    /// meshes rebuilt every frame (see [`super::trunk::pin_along_bone`]).
    pub held_gap: f32,
}

/// A segment's pose confidence over the frames tracked so far.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseRecord {
    /// Frames with a pose.
    pub frames: usize,
    /// Sum of the poses' confidences.
    pub confidence_sum: f64,
    /// The lowest confidence seen (1 before any frame).
    pub lowest: f32,
    /// Frames whose pose was below the confidence threshold.
    pub unsure_frames: usize,
}

impl Default for PoseRecord {
    fn default() -> Self {
        Self {
            frames: 0,
            confidence_sum: 0.0,
            lowest: 1.0,
            unsure_frames: 0,
        }
    }
}

impl PoseRecord {
    fn add(&mut self, confidence: f32, threshold: f32) {
        self.frames += 1;
        self.confidence_sum += f64::from(confidence);
        self.lowest = self.lowest.min(confidence);
        self.unsure_frames += usize::from(confidence < threshold);
    }

    /// The mean confidence, 1 before any frame.
    #[must_use]
    pub fn mean(&self) -> f64 {
        if self.frames == 0 {
            1.0
        } else {
            self.confidence_sum / self.frames as f64
        }
    }
}

/// Every segment's cluster, chosen on frame 0.
#[derive(Resource, Debug, Default, Clone)]
pub struct SegmentClusters {
    /// The clusters, in calibration order of their joints.
    pub clusters: Vec<Cluster>,
    /// How markers were chosen.
    pub settings: ClusterSettings,
    body_size: f32,
    topology: Option<TopologyKey>,
    /// Frames of the current topology segment so far.
    segment_frames: usize,
    /// Whether the last rebuild's old mesh lived a single frame (see
    /// [`crate::anchored::in_rebuilt_run`]).
    last_rebuild_single: bool,
    /// The trunk's parts (see [`super::trunk`]), each with the root joints it carries.
    trunks: Vec<(Cluster, Vec<Entity>)>,
    /// This frame's pose of the trunk part that carries each root joint.
    trunk_poses: HashMap<Entity, RigidMotion>,
}

impl SegmentClusters {
    /// This frame's pose (since frame 0) of the trunk part that carries the
    /// root joint `root` (a calibrated joint without a parent), if it has one.
    #[must_use]
    pub fn trunk_pose(&self, root: Entity) -> Option<RigidMotion> {
        self.trunk_poses.get(&root).copied()
    }
}

/// Registration rounds of a cluster onto a rebuilt mesh.
const REGISTRATION_ROUNDS: usize = 6;

/// Registration rounds onto a mesh rebuilt after one frame (see
/// [`registration_rounds`]).
const SINGLE_FRAME_REGISTRATION_ROUNDS: usize = 10;

/// How many rounds a cluster's registration takes: more after a mesh that
/// lived one frame. There no marker rode a surface, the prediction is the
/// poses' own last steps, and it lags a fast limb (on CesiumMan's walk
/// rebuilt every frame the left knee moves 28–50 mm a frame at the start);
/// six rounds of shrinking gates stop before the fit has caught up. The
/// same gates (2.5 % of body size down to 1 %) spread over ten rounds
/// lowered most joints' errors on the every-frame takes; after a segment
/// with per-vertex history the prediction is close, and ten did a little
/// worse there (`docs/accuracy-report.md`).
#[must_use]
fn registration_rounds(from_last: bool) -> usize {
    if from_last {
        SINGLE_FRAME_REGISTRATION_ROUNDS
    } else {
        REGISTRATION_ROUNDS
    }
}

/// Robust reweighting rounds of a pose fit.
const FIT_ROUNDS: usize = 4;

pub(super) type JointQuery<'w, 's> = Query<
    'w,
    's,
    (
        Entity,
        &'static JointLocator,
        &'static JointPairs,
        Option<&'static ParentJoint>,
        Option<&'static CalibratedCentre>,
    ),
>;

/// Frame 0's joint centre (calibrated, or the pairs' midpoint) and pair width of each joint.
pub(super) fn frame0_joints(
    joints: &JointQuery<'_, '_>,
    pairs: &Query<&PointPair>,
) -> HashMap<Entity, (Vec3, f32)> {
    let mut out = HashMap::new();
    for (entity, _, members, _, centre) in joints {
        let found: Vec<&PointPair> = members
            .pairs()
            .iter()
            .filter_map(|&e| pairs.get(e).ok())
            .collect();
        if found.is_empty() {
            continue;
        }
        let n = found.len() as f32;
        let midpoint = found.iter().map(|p| p.midpoint()).sum::<Vec3>() / n;
        let width = found
            .iter()
            .map(|p| p.a.current.distance(p.b.current))
            .sum::<f32>()
            / n;
        out.insert(entity, (centre.map_or(midpoint, |c| c.0), width));
    }
    out
}

/// Each of `vertices` as a surface location: a corner of the first triangle
/// that has it (none for a vertex no triangle uses).
pub(super) fn corner_locations(
    triangles: &[[u32; 3]],
    vertices: impl IntoIterator<Item = u32>,
) -> HashMap<u32, SurfaceLocation> {
    let mut wanted: HashMap<u32, Option<SurfaceLocation>> =
        vertices.into_iter().map(|v| (v, None)).collect();
    for (t, tri) in triangles.iter().enumerate() {
        for (k, v) in tri.iter().enumerate() {
            if let Some(slot @ None) = wanted.get_mut(v) {
                let mut barycentric = Vec3::ZERO;
                barycentric[k] = 1.0;
                *slot = Some(SurfaceLocation {
                    triangle: t as u32,
                    barycentric,
                });
            }
        }
    }
    wanted
        .into_iter()
        .filter_map(|(v, at)| Some((v, at?)))
        .collect()
}

/// Chooses every segment's markers on frame 0.
fn build_clusters(
    mesh: &MeshFrame,
    normals: &[Vec3],
    joints: &JointQuery<'_, '_>,
    pairs: &Query<&PointPair>,
    settings: &ClusterSettings,
    body_size: f32,
) -> Vec<Cluster> {
    let frame0 = frame0_joints(joints, pairs);
    // Each joint's first child in calibration order.
    let mut child_of: HashMap<Entity, (usize, Entity)> = HashMap::new();
    for (entity, joint, _, parent, _) in joints {
        if let Some(ParentJoint(p)) = parent {
            let slot = child_of.entry(*p).or_insert((joint.order, entity));
            if joint.order < slot.0 {
                *slot = (joint.order, entity);
            }
        }
    }
    let mut segments: Vec<(usize, Entity, Entity, Bone)> = Vec::new();
    for (entity, joint, _, _, _) in joints {
        let Some(&(_, child)) = child_of.get(&entity) else {
            continue;
        };
        let (Some(&(start, w0)), Some(&(end, w1))) = (frame0.get(&entity), frame0.get(&child))
        else {
            continue;
        };
        let radius = (0.5 * w0.max(w1)).max(0.01 * body_size);
        segments.push((joint.order, entity, child, Bone { start, end, radius }));
    }
    segments.sort_by_key(|s| s.0);
    let bones: Vec<Bone> = segments.iter().map(|s| s.3).collect();
    let chosen = choose_markers(&mesh.positions, normals, &bones, settings);
    let corner = corner_locations(&mesh.triangles, chosen.iter().flatten().copied());
    let name = |e: Entity| joints.get(e).map_or("?", |j| j.1.name.as_str());
    for ((_, joint, child, _), vertices) in segments.iter().zip(&chosen) {
        if vertices.is_empty() {
            tracing::warn!(
                "segment `{}` → `{}`: fewer than {} vertices of frame {} qualify as markers, so it has no pose; the joints' centres come from their pairs alone",
                name(*joint),
                name(*child),
                settings.min_markers,
                mesh.frame_index
            );
        } else {
            tracing::debug!(
                "segment `{}` → `{}`: {} markers",
                name(*joint),
                name(*child),
                vertices.len()
            );
        }
    }
    segments
        .iter()
        .zip(chosen)
        .filter(|(_, vertices)| !vertices.is_empty())
        .map(|((_, joint, child, bone), vertices)| {
            let markers: Vec<Marker> = vertices
                .iter()
                .filter_map(|v| {
                    let location = *corner.get(v)?;
                    Some(Marker::at(
                        location,
                        mesh.positions[*v as usize],
                        normals[*v as usize],
                    ))
                })
                .collect();
            let centroid0 =
                markers.iter().map(|m| m.layout0).sum::<Vec3>() / markers.len().max(1) as f32;
            Cluster {
                joint: *joint,
                child: *child,
                markers,
                centroid0,
                axis0: (bone.end - bone.start).normalize_or_zero(),
                centres0: [bone.start, bone.end],
                history: Vec::new(),
                fit: None,
                record: PoseRecord::default(),
                held_gap: 0.0,
            }
        })
        .collect()
}

/// Carries a cluster onto a rebuilt mesh: from the predicted pose, each
/// marker's frame-0 layout is snapped with its normal and the pose refitted
/// to the snaps, a few rounds with a gate that shrinks (a point-to-plane
/// registration of the whole segment, which a single patch's cylinder
/// cannot pin). The layout is frame 0's, not the shape the last segment
/// saw: registering that shape would carry any turn of the pose about the
/// limb's axis on to every later rebuild, where frame 0's shape (a forearm's
/// flat cross-section, a calf) pulls it back. Only when `from_last` (the
/// last segment was a single frame: a mesh rebuilt every frame) does each
/// marker start from where the last frame saw it: nothing rides the surface
/// then, and frame 0's shape is the whole deformation since frame 0 away
/// (on the every-frame takes it did worse on the whole). A foot that
/// strikes the floor stops at once and the prediction overshoots: when the
/// registration from the prediction loses a fifth of the markers, the last
/// pose is tried as a start too, and wins if it keeps a quarter more. In a
/// run of meshes rebuilt every frame (`run`) the prediction is the seen
/// step ([`predict_seen_step`]).
fn register(
    cluster: &mut Cluster,
    surface: &Surface<'_>,
    body_size: f32,
    from_last: bool,
    run: bool,
) {
    // A marker that was an outlier of the last fit starts again from its layout.
    let outlier = |m: &Marker, fit: Option<PoseFit>, last: &RigidMotion| {
        fit.is_some_and(|f| last.apply(m.layout0).distance(m.current) > 3.0 * f.scale)
    };
    let last = cluster.history.first().copied().unwrap_or_default();
    let starts: Vec<Vec3> = cluster
        .markers
        .iter()
        .map(|m| {
            if !from_last || m.location.is_none() || outlier(m, cluster.fit, &last) {
                m.layout0
            } else {
                m.local()
            }
        })
        .collect();
    let predicted = cluster_prediction(cluster, run);
    let rounds = registration_rounds(from_last);
    let mut best = registration(
        predicted,
        &starts,
        &cluster.markers,
        surface,
        body_size,
        rounds,
    );
    // The prediction is trusted unless its registration lost markers that
    // the last pose's keeps: along a limb both keep most markers, and the
    // prediction knows better where the limb went.
    let kept = |snaps: &[Option<NormalSnap>]| snaps.iter().flatten().count();
    if cluster.history.len() > 1 && kept(&best) < cluster.markers.len() * 4 / 5 {
        let still = registration(last, &starts, &cluster.markers, surface, body_size, rounds);
        if kept(&still) * 4 > kept(&best) * 5 {
            best = still;
        }
    }
    if !from_last {
        best = restart_about_axis(cluster, &starts, predicted, best, surface, body_size);
    }
    for (marker, hit) in cluster.markers.iter_mut().zip(best) {
        marker.location = hit.map(|h| h.location);
        if let Some(h) = hit {
            marker.current = h.point;
        }
        marker.local_sum = Vec3::ZERO;
        marker.local_count = 0;
    }
}

/// Where the pairs put a lost segment: when the last pose is so far from
/// the joints' last centres at both ends that the Centroid stage took
/// neither its centres nor its rotation ([`crate::centre::pose_lost`]), the
/// pose that carries the frame-0 bone onto the last centres, turned about
/// it as the joint's last rotation (the pairs' frame, then). A pose
/// registered from the last frame's shape random-walks when every frame is
/// rebuilt, and left alone a lost one never comes back; the registration
/// then starts from this, with frame 0's layout. `None` while the pose
/// holds, or without both centres.
fn reseat(cluster: &Cluster, joints: &JointQuery<'_, '_>, body_size: f32) -> Option<RigidMotion> {
    let (_, here, ..) = joints.get(cluster.joint).ok()?;
    let (_, there, ..) = joints.get(cluster.child).ok()?;
    reseat_between(cluster, here, there, body_size)
}

/// [`reseat`] with the segment's joint (`here`) and child (`there`) at hand.
fn reseat_between(
    cluster: &Cluster,
    here: &JointLocator,
    there: &JointLocator,
    body_size: f32,
) -> Option<RigidMotion> {
    let last = cluster.history.first()?;
    let [c0, c1] = cluster.centres0;
    let departure = last
        .apply(c0)
        .distance(here.position)
        .min(last.apply(c1).distance(there.position));
    if !crate::centre::pose_lost(departure, body_size) {
        return None;
    }
    let turn = here.rotation.unwrap_or_else(|| last.rotation_f32());
    // The centres' bone, exactly: the pairs' frame follows their midpoints.
    let bone = turn * (c1 - c0);
    let rotation = (Quat::from_rotation_arc(
        bone.try_normalize()?,
        (there.position - here.position).try_normalize()?,
    ) * turn)
        .normalize();
    let mid0 = 0.5 * (c0 + c1);
    let mid = 0.5 * (here.position + there.position);
    let motion = RigidMotion {
        rotation: rotation.as_dquat(),
        translation: (mid - rotation * mid0).as_dvec3(),
    };
    motion.is_finite().then_some(motion)
}

/// How far, in degrees, a registration may end from its prediction before
/// it is started again turned about the bone.
pub const RESTART_DEPARTURE_DEG: f64 = 8.0;

/// The turns about the bone, in degrees, a registration is started again
/// from.
const RESTART_TURNS_DEG: [f64; 6] = [-30.0, -20.0, -10.0, 10.0, 20.0, 30.0];

/// How much better than the best so far a restart's residual must be: a
/// restart that ends more than [`RESTART_DEPARTURE_DEG`] further from the
/// prediction than the registration it questions (`departure`, radians)
/// is another fit of a near-cylinder, a turn the prediction did not see,
/// and must fit clearly better ([`FAR_RESTART_RESIDUAL`]); one nearer
/// merely better. (At a contact, a forearm's restart 53° from a sound
/// prediction fitted 10 % better than the registration 11° from it, and
/// held the pose 50° off for the rest of the take.)
fn residual_share(fit: &PoseFit, predicted: &RigidMotion, departure: f64) -> f32 {
    let angle = fit.motion.after(&predicted.inverse()).angle_rad();
    if angle > departure + RESTART_DEPARTURE_DEG.to_radians() {
        FAR_RESTART_RESIDUAL
    } else {
        1.0
    }
}

/// The share of the best residual a restart far beyond the registration
/// it questions must fit under: two standard deviations of an RMS residual
/// over 40 markers.
const FAR_RESTART_RESIDUAL: f32 = 0.8;

/// The markers a registration kept, and the robust fit of their layout
/// (at `starts`) onto them.
fn snapped_fit(
    starts: &[Vec3],
    snaps: &[Option<NormalSnap>],
    body_size: f32,
) -> Option<(usize, PoseFit)> {
    let (from, to): (Vec<Vec3>, Vec<Vec3>) = starts
        .iter()
        .zip(snaps)
        .filter_map(|(&s, hit)| Some((s, hit.as_ref()?.point)))
        .unzip();
    let fit = fit_pose(&from, &to, 0.001 * body_size, FIT_ROUNDS)?;
    Some((from.len(), fit))
}

/// A limb is nearly a cylinder, and a registration that starts far from
/// its pose can settle turned about it: the surface fits there too, a
/// little worse. So when the registration (`best`) ends more than
/// [`RESTART_DEPARTURE_DEG`] from the prediction (which it started from,
/// and which was then far off), it is started again from the prediction
/// turned about the bone by each of [`RESTART_TURNS_DEG`], and the one
/// whose markers fit their layout best is kept, among those that keep
/// nearly as many markers (19 in 20); one that ends much further from the
/// prediction than the registration did must fit clearly better
/// ([`residual_share`]).
fn restart_about_axis(
    cluster: &Cluster,
    starts: &[Vec3],
    predicted: RigidMotion,
    best: Vec<Option<NormalSnap>>,
    surface: &Surface<'_>,
    body_size: f32,
) -> Vec<Option<NormalSnap>> {
    let Some((kept, fit)) = snapped_fit(starts, &best, body_size) else {
        return best;
    };
    let departure = fit.motion.after(&predicted.inverse()).angle_rad();
    if departure.to_degrees() <= RESTART_DEPARTURE_DEG || cluster.axis0 == Vec3::ZERO {
        return best;
    }
    let centre = predicted.apply(cluster.centroid0).as_dvec3();
    let axis = predicted.rotate(cluster.axis0).as_dvec3();
    let (mut kept_best, mut residual_best, mut chosen) = (kept, fit.residual, best);
    for turn in RESTART_TURNS_DEG {
        let turn = RigidMotion::about(
            centre,
            DQuat::from_axis_angle(axis, turn.to_radians()),
            DVec3::ZERO,
        );
        let snaps = registration(
            turn.after(&predicted),
            starts,
            &cluster.markers,
            surface,
            body_size,
            REGISTRATION_ROUNDS,
        );
        if let Some((kept, fit)) = snapped_fit(starts, &snaps, body_size)
            && kept * 20 >= kept_best * 19
            && fit.residual < residual_best * residual_share(&fit, &predicted, departure)
        {
            (kept_best, residual_best, chosen) = (kept, fit.residual, snaps);
        }
    }
    chosen
}

/// Registers the markers (at `starts`, frame-0 space) from `pose` in
/// `rounds` rounds; see [`register`]. Each marker's last snap, `None` where
/// none passed the gate.
fn registration(
    mut pose: RigidMotion,
    starts: &[Vec3],
    markers: &[Marker],
    surface: &Surface<'_>,
    body_size: f32,
    rounds: usize,
) -> Vec<Option<NormalSnap>> {
    let search = 0.015 * body_size;
    let mut snaps = vec![None; starts.len()];
    for round in 0..rounds {
        // From 2.5 % of body size down to 1 %, geometrically.
        let share = round as f32 / (rounds.max(2) - 1) as f32;
        let gate = body_size * 0.025 * (0.01f32 / 0.025).powf(share);
        for ((slot, &start), marker) in snaps.iter_mut().zip(starts).zip(markers) {
            *slot = surface
                .snap_with_normal(
                    pose.apply(start),
                    pose.rotate(marker.normal0),
                    0.5,
                    search.max(gate),
                )
                .filter(|s| s.distance <= gate && s.normal_cos >= 0.5);
        }
        if round + 1 == rounds {
            break;
        }
        let (from, to): (Vec<Vec3>, Vec<Vec3>) = starts
            .iter()
            .zip(&snaps)
            .filter_map(|(&s, hit)| Some((s, hit.as_ref()?.point)))
            .unzip();
        match fit_pose(&from, &to, 0.001 * body_size, FIT_ROUNDS) {
            Some(fit) if fit.motion.is_finite() => pose = fit.motion,
            _ => break,
        }
    }
    snaps
}

/// The pose a registration starts from: in a run of meshes rebuilt every
/// frame (`run`), the last step as far as the cluster's shape sees it
/// ([`predict_seen_step`]); otherwise the quadratic prediction.
fn cluster_prediction(cluster: &Cluster, run: bool) -> RigidMotion {
    if !run {
        return predict_pose(&cluster.history, cluster.centroid0);
    }
    let last = cluster.history.first().copied().unwrap_or_default();
    let surface: Vec<(Vec3, Vec3)> = cluster
        .markers
        .iter()
        .filter(|m| m.location.is_some())
        .map(|m| (m.current, last.rotate(m.normal0)))
        .collect();
    predict_seen_step(
        &cluster.history,
        cluster.centroid0,
        &surface,
        SEEN_STEP_DAMPING,
        f64::from(VELOCITY_BLIND_FLOOR),
    )
}

/// Fits the cluster's pose to its located markers, records it, and returns it.
/// In a run of meshes rebuilt every frame (`run`), the pose is the fit
/// less [`RUN_POSE_DEADBAND`] from the cluster's expected pose (see
/// [`pose_deadband`]).
fn refit(cluster: &mut Cluster, body_size: f32, run: bool) -> Option<PoseFit> {
    let expected = run.then(|| {
        let last = cluster.history.first().copied().unwrap_or_default();
        let predicted = cluster_prediction(cluster, true);
        last.towards(
            &predicted,
            RUN_POSE_VELOCITY_SHARE,
            cluster.centroid0.as_dvec3(),
        )
    });
    let (from, to): (Vec<Vec3>, Vec<Vec3>) = cluster
        .markers
        .iter()
        .filter(|m| m.location.is_some())
        .map(|m| (m.layout0, m.current))
        .unzip();
    let fit = fit_pose(&from, &to, 0.001 * body_size, FIT_ROUNDS).filter(|f| f.motion.is_finite());
    cluster.fit = fit;
    let mut fit = fit?;
    if let Some(mut expected) = expected {
        // The fit's turn about the bone is taken whole: a centre on the bone
        // hardly moves with it, and held back it would lag a twisting
        // forearm by degrees (the pronation).
        let axis = expected.rotation * cluster.axis0.as_dvec3();
        let twist = twist_about(fit.motion.rotation * expected.rotation.inverse(), axis);
        let centre = expected.apply_f64(cluster.centroid0.as_dvec3());
        expected = RigidMotion::about(centre, twist, DVec3::ZERO).after(&expected);
        fit.motion = pose_deadband(&expected, &fit.motion, &from, RUN_POSE_DEADBAND * body_size);
    }
    cluster.history.insert(0, fit.motion);
    cluster.history.truncate(super::pose::PREDICTION_FRAMES);
    let back = fit.motion.inverse();
    for marker in cluster.markers.iter_mut().filter(|m| m.location.is_some()) {
        marker.local_sum += back.apply(marker.current);
        marker.local_count += 1;
    }
    Some(fit)
}

/// The part of `turn` about the unit `axis` (swing-twist decomposition);
/// none about a zero axis or for a half turn across it.
fn twist_about(turn: DQuat, axis: DVec3) -> DQuat {
    let turn = if turn.w < 0.0 { -turn } else { turn };
    let along = DVec3::new(turn.x, turn.y, turn.z).dot(axis);
    let twist = DQuat::from_xyzw(axis.x * along, axis.y * along, axis.z * along, turn.w);
    if twist.length() > 1e-12 {
        twist.normalize()
    } else {
        DQuat::IDENTITY
    }
}

/// A pose's confidence: its residual against 0.4 % of body size, and the
/// share of markers that agree with it (half or fewer: none).
fn pose_confidence(fit: &PoseFit, located: usize, total: usize, body_size: f32) -> f32 {
    let residual = falloff(fit.residual / (0.004 * body_size));
    let agree = fit.inlier_share * located as f32 / total.max(1) as f32;
    residual.min(((agree - 0.5) / 0.3).clamp(0.0, 1.0))
}

/// Each cluster's parent (the cluster that ends at its joint), and the
/// clusters in an order that visits every parent before its children.
fn parents_first(clusters: &[Cluster]) -> (Vec<Option<usize>>, Vec<usize>) {
    let parent_of: Vec<Option<usize>> = clusters
        .iter()
        .map(|c| clusters.iter().position(|p| p.child == c.joint))
        .collect();
    let depth = |mut k: usize| {
        let mut d = 0;
        // A calibration's parents cannot loop, but a bound costs nothing.
        while let Some(p) = parent_of[k].filter(|_| d <= parent_of.len()) {
            k = p;
            d += 1;
        }
        d
    };
    let mut order: Vec<usize> = (0..clusters.len()).collect();
    order.sort_by_key(|&k| depth(k));
    (parent_of, order)
}

/// Tracks each body segment's pose from its cluster of virtual markers (see
/// the [module docs](super)): markers ride the surface within a topology
/// segment, the cluster is registered onto each rebuilt mesh, and the pose
/// is a robust fit of the frame-0 layout onto the markers, written to the
/// segment's joint as a [`SegmentPose`].
#[allow(clippy::too_many_arguments)]
pub fn track_segments(
    mut commands: Commands,
    clock: Res<SequenceClock>,
    settings: Res<TrackSettings>,
    mut state: ResMut<SegmentClusters>,
    mut meshes: Query<(&MeshFrame, &mut SurfaceIndex, Option<&mut IndexState>), With<Mesh>>,
    joints: JointQuery<'_, '_>,
    pairs: Query<&PointPair>,
    mut poses: Query<&mut SegmentPose>,
) -> Result {
    let (mesh, mut index, index_state) = meshes.single_mut().map_err(|_| SnapError::NoIndex)?;
    let t = clock.frames_loaded.saturating_sub(1);
    if t == 0 {
        let body_size = BodySize::of(mesh).0;
        let cluster_settings = state.settings;
        let normals = vertex_normals(&mesh.positions, &mesh.triangles);
        state.clusters = build_clusters(
            mesh,
            &normals,
            &joints,
            &pairs,
            &cluster_settings,
            body_size,
        );
        state.trunks = build_trunks(
            mesh,
            &normals,
            &joints,
            &pairs,
            &state.clusters,
            &cluster_settings,
            body_size,
        );
        state.body_size = body_size;
        state.topology = Some(mesh.topology);
        state.segment_frames = 1;
        state.last_rebuild_single = false;
        for (trunk, _) in &mut state.trunks {
            refit(trunk, body_size, false);
        }
        for cluster in &mut state.clusters {
            refit(cluster, body_size, false);
            commands.entity(cluster.joint).insert(SegmentPose::IDENTITY);
        }
        return Ok(());
    }
    let body_size = state.body_size;
    let rebuilt = state.topology != Some(mesh.topology);
    state.topology = Some(mesh.topology);
    // Rebuilt every frame, no frame rides the surface: from frame 0's
    // layout the registration then meets the whole deformation since frame
    // 0 at every frame, and the last frame's shape registers better.
    let from_last = rebuilt && state.segment_frames == 1;
    // Rebuilt every frame, each fit's small error would be carried on.
    let old_frames = state.segment_frames;
    let run = crate::anchored::in_rebuilt_run(&mut state.last_rebuild_single, rebuilt, old_frames);
    state.segment_frames = if rebuilt { 1 } else { state.segment_frames + 1 };
    if rebuilt {
        if let Some(mut index_state) = index_state {
            index_state.refresh(&mut index, mesh)?;
        }
        let surface = Surface {
            mesh,
            index: &index.0,
        };
        for cluster in &mut state.clusters {
            if let Some(pose) = reseat(cluster, &joints, body_size) {
                tracing::debug!(
                    "frame {}: segment `{}` left its joints' pairs; registered again from them",
                    mesh.frame_index,
                    joints.get(cluster.joint).map_or("?", |j| j.1.name.as_str())
                );
                cluster.history = vec![pose];
                for marker in &mut cluster.markers {
                    marker.local_sum = Vec3::ZERO;
                    marker.local_count = 0;
                }
            }
            register(cluster, &surface, body_size, from_last, run);
        }
        for (trunk, _) in &mut state.trunks {
            register(trunk, &surface, body_size, from_last, run);
        }
    } else {
        let state = &mut *state;
        for cluster in state
            .clusters
            .iter_mut()
            .chain(state.trunks.iter_mut().map(|t| &mut t.0))
        {
            for marker in &mut cluster.markers {
                if let Some(p) = marker.location.and_then(|l| mesh.evaluate(l)) {
                    marker.current = p;
                } else {
                    marker.location = None;
                }
            }
        }
    }
    let mut trunk_pose: HashMap<Entity, RigidMotion> = HashMap::new();
    for (trunk, roots) in &mut state.trunks {
        if let Some(fit) = refit(trunk, body_size, run) {
            for &r in roots.iter() {
                trunk_pose.insert(r, fit.motion);
            }
        }
    }
    state.trunk_poses.clone_from(&trunk_pose);
    // Parents first: a cluster's pin reads its parent's pose of this frame.
    let (parent_of, order) = parents_first(&state.clusters);
    for k in order {
        let parent_pose = match parent_of[k] {
            Some(p) => state.clusters[p].history.first().copied(),
            None => trunk_pose.get(&state.clusters[k].joint).copied(),
        };
        let cluster = &mut state.clusters[k];
        let total = cluster.markers.len();
        let located = cluster
            .markers
            .iter()
            .filter(|m| m.location.is_some())
            .count();
        let Ok(mut pose) = poses.get_mut(cluster.joint) else {
            continue;
        };
        match refit(cluster, body_size, run) {
            Some(fit) => {
                // In a run of meshes rebuilt every frame nothing else sees a
                // limb slide along itself: it keeps the offset along its bone
                // from its parent that the last frame outside the run had.
                if let Some(parent) = parent_pose {
                    if run {
                        let held = cluster.held_gap;
                        pin_along_bone(cluster, &parent, held);
                    } else {
                        cluster.held_gap = gap_along_bone(cluster, &parent);
                    }
                }
                let motion = cluster.history[0];
                *pose = SegmentPose {
                    rotation: motion.rotation_f32(),
                    translation: motion.translation.as_vec3(),
                    residual: fit.residual,
                    confidence: pose_confidence(&fit, located, total, body_size),
                };
            }
            // Too few markers left to fit: the last pose stands, and says so.
            None => pose.confidence = 0.0,
        }
        cluster
            .record
            .add(pose.confidence, settings.confidence_threshold);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DQuat;
    use voltrack_spatial::TriangleBvh;

    /// A tube along y with a flat (elliptic) cross-section, 8 by 5 cm
    /// across, from y = −0.2 to 0.2, as `rings` × `sectors` quads.
    fn flat_limb(rings: usize, sectors: usize, phase: f32) -> MeshFrame {
        let at = |y: f32, phi: f32| Vec3::new(0.04 * phi.cos(), y, 0.025 * phi.sin());
        crate::test_meshes::tube(rings, sectors, phase, (-0.2, 0.2), at, "flat limb")
    }

    /// Markers on frame 0 of a 60 × 48 flat limb: every fifth vertex of
    /// every sixth ring along its middle.
    fn flat_limb_markers() -> Vec<Marker> {
        let frame0 = flat_limb(60, 48, 0.0);
        let normals = vertex_normals(&frame0.positions, &frame0.triangles);
        (0..frame0.positions.len())
            .filter(|v| (v / 48) % 6 == 3 && v % 5 == 0 && (10..50).contains(&(v / 48)))
            .map(|v| Marker {
                location: None,
                layout0: frame0.positions[v],
                normal0: normals[v],
                current: frame0.positions[v],
                local_sum: Vec3::ZERO,
                local_count: 0,
            })
            .collect()
    }

    /// [`flat_limb_markers`] and their frame-0 layout, where a registration starts.
    fn flat_limb_markers_and_starts() -> (Vec<Marker>, Vec<Vec3>) {
        let markers = flat_limb_markers();
        let starts = markers.iter().map(|m| m.layout0).collect();
        (markers, starts)
    }

    /// The flat limb rebuilt with other rings and sectors (it has not
    /// moved), and its index.
    fn rebuilt_flat_limb() -> (MeshFrame, TriangleBvh) {
        let rebuilt = flat_limb(53, 41, 0.05);
        let index = TriangleBvh::build(&rebuilt.positions, &rebuilt.triangles).unwrap();
        (rebuilt, index)
    }

    /// A turn of `deg` about the limb's axis (y).
    fn turn_about_limb(deg: f64) -> RigidMotion {
        RigidMotion {
            rotation: DQuat::from_rotation_y(deg.to_radians()),
            translation: DVec3::ZERO,
        }
    }

    /// A cluster along the limb (y) from the origin, whose last pose is `last`.
    fn limb_cluster(markers: Vec<Marker>, last: RigidMotion) -> Cluster {
        Cluster {
            joint: Entity::PLACEHOLDER,
            child: Entity::PLACEHOLDER,
            markers,
            centroid0: Vec3::ZERO,
            axis0: Vec3::Y,
            centres0: [Vec3::ZERO, Vec3::Y],
            history: vec![last],
            fit: None,
            record: PoseRecord::default(),
            held_gap: 0.0,
        }
    }

    fn twist_deg(motion: &RigidMotion) -> f64 {
        let q = motion.rotation;
        let q = if q.w < 0.0 { -q } else { q };
        (2.0 * q.y.atan2(q.w)).to_degrees()
    }

    #[test]
    fn registering_frame_0s_layout_undoes_a_turn_about_the_limb() {
        let markers = flat_limb_markers();
        assert!(markers.len() >= 30);
        // The limb has not moved, but is rebuilt; the last pose is 8° off
        // about it (what rebuilds of a near-cylinder let accumulate).
        let (rebuilt, index) = rebuilt_flat_limb();
        let surface = Surface {
            mesh: &rebuilt,
            index: &index,
        };
        let turned = turn_about_limb(8.0);
        let body_size = 1.75;
        // The shape the last segment saw: frame 0's surface under the turned
        // pose, pulled back by it, as each marker's running mean holds it.
        let seen: Vec<Vec3> = markers
            .iter()
            .map(|m| {
                let on = surface
                    .snap_with_normal(turned.apply(m.layout0), Vec3::Y, -1.0, 0.05)
                    .unwrap();
                turned.inverse().apply(on.point)
            })
            .collect();
        // One rebuild of a cluster whose last pose is `turned`, as the
        // tracker registers it; the twist of the pose refitted after it.
        let twist_after_rebuild = |from_last: bool| {
            let riding = markers
                .iter()
                .zip(&seen)
                .map(|(m, &p)| Marker {
                    location: Some(SurfaceLocation {
                        triangle: 0,
                        barycentric: Vec3::X,
                    }),
                    local_sum: p,
                    local_count: 1,
                    ..*m
                })
                .collect();
            let mut cluster = limb_cluster(riding, turned);
            register(&mut cluster, &surface, body_size, from_last, false);
            twist_deg(&refit(&mut cluster, body_size, false).unwrap().motion)
        };
        let from_layout = twist_after_rebuild(false);
        // One registration takes back about half of it (each rebuild then
        // takes half of the rest).
        assert!(from_layout.abs() < 5.0, "twist left {from_layout}°");
        // The seen shape fits the rebuilt limb as well as the turn does, so
        // registering it (what a mesh rebuilt every frame does) keeps the
        // turn: the drift the layout undoes.
        let from_seen = twist_after_rebuild(true);
        assert!(from_seen > 7.0, "twist kept {from_seen}°");
    }

    #[test]
    fn the_twist_about_an_axis_is_what_is_left_of_a_turn_after_its_swing() {
        let axis = DVec3::new(1.0, 2.0, 2.0) / 3.0;
        let twist = DQuat::from_axis_angle(axis, 0.7);
        let swing = DQuat::from_axis_angle(axis.any_orthonormal_vector(), 0.4);
        let found = twist_about(swing * twist, axis);
        assert!(found.angle_between(twist) < 1e-9, "{found:?}");
        // A turn across the axis has no twist; nor has anything about no axis.
        assert!(twist_about(swing, axis).angle_between(DQuat::IDENTITY) < 1e-9);
        assert_eq!(twist_about(swing * twist, DVec3::ZERO), DQuat::IDENTITY);
    }

    #[test]
    fn in_a_run_a_twist_about_the_bone_is_taken_whole() {
        // The markers turned 3° about the limb: 1–2 mm each, under the
        // deadband, which would hold the pose still.
        let turned = turn_about_limb(3.0);
        let markers = flat_limb_markers()
            .into_iter()
            .map(|m| Marker {
                location: Some(SurfaceLocation {
                    triangle: 0,
                    barycentric: Vec3::X,
                }),
                current: turned.apply(m.layout0),
                ..m
            })
            .collect();
        let mut cluster = limb_cluster(markers, RigidMotion::IDENTITY);
        let pose = refit(&mut cluster, 1.75, true).unwrap().motion;
        assert!(
            (twist_deg(&pose) - 3.0).abs() < 0.01,
            "{}°",
            twist_deg(&pose)
        );
    }

    #[test]
    fn a_still_limb_rebuilt_every_frame_keeps_its_pose_in_a_run() {
        // The flat limb has not moved, but every frame is a new
        // triangulation with its own 0.3 mm ripple: each registration
        // (from the shape the last frame saw) is a little off.
        let rebuild = |frame: usize| {
            let k = frame as f32;
            let at = |y: f32, phi: f32| {
                let ripple = 1.0 + 0.01 * (37.0 * y + 5.0 * phi + 1.3 * k).sin();
                Vec3::new(0.04 * phi.cos() * ripple, y, 0.025 * phi.sin() * ripple)
            };
            let mesh = crate::test_meshes::tube(
                50 + frame % 7,
                40 + frame % 5,
                0.1 * k,
                (-0.2, 0.2),
                at,
                "rippled flat limb",
            );
            let index = TriangleBvh::build(&mesh.positions, &mesh.triangles).unwrap();
            (mesh, index)
        };
        let body_size = 1.75;
        let track = |run: bool| {
            let mut cluster = limb_cluster(flat_limb_markers(), RigidMotion::IDENTITY);
            let mut walk = 0.0f32;
            for frame in 1..40 {
                let (mesh, index) = rebuild(frame);
                let surface = Surface {
                    mesh: &mesh,
                    index: &index,
                };
                register(&mut cluster, &surface, body_size, true, run);
                let pose = refit(&mut cluster, body_size, run).unwrap().motion;
                walk = walk.max(pose.apply(Vec3::new(0.0, 0.2, 0.0)).length() - 0.2);
                walk = walk.max(pose.translation.length() as f32);
            }
            walk
        };
        let plain = track(false);
        let held = track(true);
        // Each fit is well within the deadband of the still pose: none is taken.
        assert!(held < 1e-6, "held pose moved {held}");
        assert!(
            plain > 1e-3,
            "the plain fits walked under 1 mm: the test shows nothing ({plain})"
        );
    }

    #[test]
    fn a_registration_after_a_single_frame_mesh_catches_up_with_a_swing() {
        let (markers, starts) = flat_limb_markers_and_starts();
        // The limb has not moved; the prediction lags a swing about its
        // upper end by 8° (28 mm at its lower end), as a pose's last step
        // lags a fast limb on a mesh rebuilt every frame.
        let (rebuilt, index) = rebuilt_flat_limb();
        let surface = Surface {
            mesh: &rebuilt,
            index: &index,
        };
        let predicted = RigidMotion::about(
            DVec3::new(0.0, 0.2, 0.0),
            DQuat::from_rotation_z(8f64.to_radians()),
            DVec3::ZERO,
        );
        let body_size = 1.75;
        let off = |rounds: usize| {
            let snaps = registration(predicted, &starts, &markers, &surface, body_size, rounds);
            let (_, fit) = snapped_fit(&starts, &snaps, body_size).unwrap();
            starts
                .iter()
                .map(|&p| fit.motion.apply(p).distance(p))
                .fold(0.0f32, f32::max)
        };
        let (after_segment, after_single) = (
            off(registration_rounds(false)),
            off(registration_rounds(true)),
        );
        // Six rounds stop 4 mm short at the worst marker; ten come within 2.
        assert!(after_segment > 0.003, "six rounds: {after_segment}");
        assert!(
            after_single < 0.6 * after_segment,
            "ten rounds: {after_single}, six: {after_segment}"
        );
    }

    #[test]
    fn a_registration_far_off_about_the_limb_is_started_again_about_the_bone() {
        let (markers, starts) = flat_limb_markers_and_starts();
        // The limb has not moved, but the prediction is 30° off about it.
        let (rebuilt, index) = rebuilt_flat_limb();
        let surface = Surface {
            mesh: &rebuilt,
            index: &index,
        };
        let predicted = turn_about_limb(30.0);
        let body_size = 1.75;
        let angle = |snaps: &[Option<NormalSnap>]| {
            let (_, fit) = snapped_fit(&starts, snaps, body_size).unwrap();
            fit.motion.angle_rad().to_degrees()
        };
        // From there the registration settles turned: the flat limb fits
        // there too, a little worse.
        let plain = registration(
            predicted,
            &starts,
            &markers,
            &surface,
            body_size,
            REGISTRATION_ROUNDS,
        );
        assert!(angle(&plain) > 10.0, "{}", angle(&plain));
        let cluster = limb_cluster(markers.clone(), predicted);
        let again = restart_about_axis(&cluster, &starts, predicted, plain, &surface, body_size);
        assert!(angle(&again) < 1.0, "{}", angle(&again));
    }

    #[test]
    fn a_pose_lost_at_both_joints_is_reseated_where_the_pairs_put_them() {
        let body_size = 1.75;
        let (c0, c1) = (Vec3::new(0.0, 1.4, 0.0), Vec3::new(0.3, 1.4, 0.0));
        let joint_at = |position: Vec3, rotation: Quat| JointLocator {
            position,
            rotation: Some(rotation),
            ..JointLocator::new("joint", 0)
        };
        // The arm moved 5 cm and swung 30° down about the shoulder; its
        // twist is the pairs' frame's.
        let swing = Quat::from_rotation_z(-30f32.to_radians());
        let here = joint_at(c0 + Vec3::new(0.05, 0.0, 0.0), swing);
        let there = joint_at(here.position + swing * (c1 - c0), swing);
        let cluster_after = |last: RigidMotion| Cluster {
            centroid0: 0.5 * (c0 + c1),
            axis0: Vec3::X,
            centres0: [c0, c1],
            ..limb_cluster(Vec::new(), last)
        };
        // The last pose random-walked 20 cm away (11 % of body size).
        let lost = RigidMotion {
            rotation: DQuat::IDENTITY,
            translation: DVec3::new(0.0, -0.2, 0.1),
        };
        let pose = reseat_between(&cluster_after(lost), &here, &there, body_size)
            .expect("lost at both joints");
        assert!(pose.apply(c0).distance(here.position) < 1e-4);
        assert!(pose.apply(c1).distance(there.position) < 1e-4);
        assert!(pose.rotation_f32().angle_between(swing) < 1e-3);
        // A pose that agrees at the shoulder, though 20 cm off at the
        // elbow (the elbow's pair may be what is off), is kept.
        let about_shoulder = RigidMotion::about(
            c0.as_dvec3(),
            DQuat::from_rotation_z(-70f64.to_radians()),
            DVec3::new(0.05, 0.0, 0.0),
        );
        assert!(about_shoulder.apply(c1).distance(there.position) > 0.15);
        assert!(reseat_between(&cluster_after(about_shoulder), &here, &there, body_size).is_none());
    }

    #[test]
    fn a_restart_far_beyond_the_registration_it_questions_must_fit_clearly_better() {
        let predicted = RigidMotion::IDENTITY;
        let fit_at = |deg: f64| PoseFit {
            motion: turn_about_limb(deg),
            residual: 0.003,
            inlier_share: 1.0,
            scale: 0.003,
        };
        // The registration ended 11° from its prediction.
        let departure = 11f64.to_radians();
        // A restart that ends about as far (or nearer) wins on any better fit.
        assert_eq!(residual_share(&fit_at(12.0), &predicted, departure), 1.0);
        assert_eq!(residual_share(&fit_at(-3.0), &predicted, departure), 1.0);
        // One 53° from the prediction is another fit of the cylinder.
        assert_eq!(
            residual_share(&fit_at(53.0), &predicted, departure),
            FAR_RESTART_RESIDUAL
        );
    }
}
