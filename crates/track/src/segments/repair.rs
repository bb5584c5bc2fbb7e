//! Points put back where their segments carry them when a rebuild throws
//! them far off.
//!
//! At a contact a rebuild can merge the hand with the hip, and a transfer
//! registers the point onto the wrong body part, several centimetres away,
//! with a fit that looks good. The segments beside the point's joint do
//! not make that jump: their poses come from dozens of markers each.
//!
//! Between rebuilds a point rides its triangle exactly, so those frames
//! say how the segments carry it: how its motion shares its joint's
//! segment motion and its parent's (a pair straddles the joint), and how
//! closely that blend follows it ([`FOLLOW_TOLERANCE`]). At a rebuild, a
//! point that was followed closely and landed further than
//! [`REPAIR_TOLERANCE`] of body size from where the blend carries its last
//! position is moved there, snapped with its normal turned the same way,
//! anchored again, and flagged: it is inferred, not tracked. A point
//! whose partner the same rebuild threw that far is put back at half the
//! tolerance ([`PARTNER_REPAIR_TOLERANCE`]): the rebuild that merged one
//! point's limb with something rarely left the other point alone.
//!
//! Between rebuilds, a point whose anchor triangle tore (it bridged two
//! body parts that now separate) is carried afresh by a transfer, which
//! registers a patch that straddles the bridge and drifts with it, a few
//! millimetres a frame. A point its segments followed closely is put where
//! they carry it instead, when the transfer left it further off than they
//! are trusted to follow ([`FOLLOW_TOLERANCE`]): over one frame the
//! segments' carry misses by under that, and on the same topology there is
//! no rebuild's jump for the wider gate to allow for.
//!
//! The tolerance is for gross failures only. Tried with smaller ones, the
//! segments' motion over one frame put points back worse than the
//! transfers had left them (see `docs/accuracy-report.md`): a transfer's
//! own error is a few millimetres, the blend's a few more.
//!
//! A mesh rebuilt every frame has no frame on which a point rides its
//! triangle, so nothing there is put back.

use std::collections::HashMap;

use bevy_ecs::prelude::*;
use glam::Vec3;
use voltrack_core::{
    JointPairs, Mesh, MeshFrame, PairSide, ParentJoint, PointPair, SegmentPose, SequenceClock,
    TopologyKey, TrackSettings, TrackedPoint,
};
use voltrack_spatial::SurfaceIndex;

use crate::anchored::hold::HELD_CONFIDENCE;
use crate::anchored::{
    AnchorState, BodySize, Surface, TransferSettings, face_normal, triangle_edges,
};
use crate::geometry::RigidMotion;

/// How far, as a share of body size, a rebuild may put a point from where
/// its segments carry it before it is put back (35 mm at 1.75 m; the
/// distance at which the Centroid stage halves a joint's confidence when
/// its pairs and its poses disagree).
pub const REPAIR_TOLERANCE: f32 = 0.02;

/// The tolerance, as a share of body size, for a point whose partner the
/// same rebuild threw beyond [`REPAIR_TOLERANCE`] (17.5 mm at 1.75 m): the
/// rebuild merged their limb with something, and a transfer that is off by
/// this much beside a thrown partner is more likely thrown too than off by
/// its own error of a few millimetres.
pub const PARTNER_REPAIR_TOLERANCE: f32 = 0.01;

/// How closely, as a share of body size, the segments must have carried a
/// point between rebuilds (a running mean of the distance a frame, 3.5 mm
/// at 1.75 m) for their motion to put it back.
pub const FOLLOW_TOLERANCE: f32 = 0.002;

/// Riding frames a point needs before its segments are trusted with it.
const FOLLOW_FRAMES: usize = 3;

/// How fast the blend forgets: the weight of a frame one frame older.
const BLEND_DECAY: f32 = 0.9;

/// What a point keeps between frames.
#[derive(Debug, Clone, Copy)]
struct Memory {
    /// Its surface normal on the last frame.
    normal: Vec3,
    /// Least-squares sums for the share of its joint's segment motion in
    /// its own (the rest its parent's), decaying by [`BLEND_DECAY`].
    blend: [f32; 2],
    /// Running mean of how far the blend missed it a frame, over the
    /// frames it rode its triangle.
    missed: f32,
    /// Frames that went into `missed`.
    seen: usize,
}

impl Memory {
    fn new(normal: Vec3) -> Self {
        Self {
            normal,
            blend: [0.0; 2],
            missed: 0.0,
            seen: 0,
        }
    }

    /// The share of its joint's segment motion in its own, 0..1.
    fn share(&self) -> f32 {
        if self.blend[1] > 0.0 {
            (self.blend[0] / self.blend[1]).clamp(0.0, 1.0)
        } else {
            0.5
        }
    }
}

/// The two segments' motions since the last frame, as they move one point.
#[derive(Debug, Clone, Copy)]
struct Carry {
    own: Option<RigidMotion>,
    parent: Option<RigidMotion>,
    share: f32,
}

impl Carry {
    fn point(&self, p: Vec3) -> Vec3 {
        match (self.own, self.parent) {
            (Some(a), Some(b)) => {
                p + self.share * (a.apply(p) - p) + (1.0 - self.share) * (b.apply(p) - p)
            }
            (Some(a), None) | (None, Some(a)) => a.apply(p),
            (None, None) => p,
        }
    }

    fn normal(&self, n: Vec3) -> Vec3 {
        match (self.own, self.parent) {
            (Some(a), Some(b)) => {
                (self.share * a.rotate(n) + (1.0 - self.share) * b.rotate(n)).normalize_or_zero()
            }
            (Some(a), None) | (None, Some(a)) => a.rotate(n),
            (None, None) => n,
        }
    }
}

/// What [`repair_jumps`] keeps between frames.
#[derive(Debug, Default)]
pub struct RepairState {
    topology: Option<TopologyKey>,
    poses: HashMap<Entity, SegmentPose>,
    points: HashMap<(Entity, PairSide), Memory>,
}

/// A point put back by its segments.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Repair {
    /// The frame (0-based index in the sequence).
    pub frame: usize,
    /// The point's joint.
    pub joint: Entity,
    /// Which point of its pair.
    pub side: PairSide,
    /// How far it was moved, mesh units.
    pub moved: f32,
    /// Whether it was carried off by a torn anchor triangle between
    /// rebuilds, not thrown by a rebuild.
    pub torn: bool,
}

/// Every point [`repair_jumps`] put back over the take, in order, for the
/// run summary.
#[derive(Resource, Debug, Default, Clone)]
pub struct RepairedPoints(pub Vec<Repair>);

fn motion_of(pose: &SegmentPose) -> RigidMotion {
    RigidMotion {
        rotation: pose.rotation.as_dquat().normalize(),
        translation: pose.translation.as_dvec3(),
    }
}

/// One point to put where its segments carry it.
struct PutBack {
    joint: Entity,
    key: (Entity, PairSide),
    /// Carried off by a torn triangle between rebuilds, not by a rebuild.
    torn: bool,
    /// Where the segments carry it, and its normal turned with them.
    expected: Vec3,
    normal: Vec3,
    /// The farthest a surface may be from `expected` for the point to be put there.
    max_snap: f32,
}

/// What putting points back on this frame needs.
struct Putting<'a> {
    mesh: &'a MeshFrame,
    surface: &'a Surface<'a>,
    transfer: &'a TransferSettings,
    threshold: f32,
}

impl Putting<'_> {
    /// Moves `point` to the surface where `at` says its segments carry it,
    /// anchors it there, says it is inferred (no more confident than a held
    /// point), and logs it. `false`, and nothing moved, where no surface
    /// lies within `at.max_snap`: the body is not there either.
    fn put(
        &self,
        point: &mut TrackedPoint,
        at: &PutBack,
        anchor: Option<&mut AnchorState>,
        log: Option<&mut RepairedPoints>,
    ) -> bool {
        let Some(snap) = self
            .surface
            .snap_with_normal(
                at.expected,
                at.normal,
                self.transfer.snap_min_cos,
                self.transfer.snap_search,
            )
            .filter(|s| s.distance <= at.max_snap)
        else {
            return false;
        };
        if let Some(log) = log {
            log.0.push(Repair {
                frame: self.mesh.frame_index,
                joint: at.joint,
                side: at.key.1,
                moved: point.current.distance(snap.point),
                torn: at.torn,
            });
        }
        point.current = snap.point;
        point.location = Some(snap.location);
        point.snap_distance = snap.distance;
        point.confidence = point.confidence.min(HELD_CONFIDENCE);
        point.flagged = point.reported_confidence() < self.threshold;
        if let Some(anchor) = anchor {
            // Its latest reference put it there; its origin still says
            // where it belongs.
            if let Some(r) = anchor.references.get_mut(&at.key) {
                r.recent = None;
            }
            anchor
                .edges
                .insert(at.key, triangle_edges(self.mesh, snap.location));
            // Put here, not anchored here by a transfer: carried on as it
            // rides from now.
            anchor.origins.remove(&at.key);
        }
        true
    }
}

/// Puts back the pair points a rebuild threw far off their segments (see
/// the [module docs](self)). Runs after [`super::track_segments`], whose
/// poses of this frame it reads.
#[allow(clippy::too_many_arguments)]
pub fn repair_jumps(
    clock: Res<SequenceClock>,
    settings: Res<TrackSettings>,
    body: Option<Res<BodySize>>,
    mut anchor: Option<ResMut<AnchorState>>,
    mut kept: Local<RepairState>,
    mut log: Option<ResMut<RepairedPoints>>,
    meshes: Query<(&MeshFrame, &SurfaceIndex), With<Mesh>>,
    joints: Query<(Entity, &JointPairs, Option<&ParentJoint>)>,
    poses: Query<&SegmentPose>,
    mut pairs: Query<&mut PointPair>,
) {
    let Some(body) = body.as_deref().copied().filter(|b| b.0 > 0.0) else {
        return;
    };
    let Ok((mesh, index)) = meshes.single() else {
        return;
    };
    let t = clock.frames_loaded.saturating_sub(1);
    if t == 0 {
        *kept = RepairState::default();
        if let Some(log) = log.as_deref_mut() {
            log.0.clear();
        }
    }
    // Frame 1 may start from the calibration's own anchors: not a transfer.
    let rebuilt = t > 1 && kept.topology != Some(mesh.topology);
    let gate = REPAIR_TOLERANCE * body.0;
    let partner_gate = PARTNER_REPAIR_TOLERANCE * body.0;
    let follow = FOLLOW_TOLERANCE * body.0;
    let transfer = TransferSettings::for_body(body.0);
    // Index fresh on a rebuilt mesh: the anchored snap refreshed it.
    let surface = Surface {
        mesh,
        index: &index.0,
    };
    let putting = Putting {
        mesh,
        surface: &surface,
        transfer: &transfer,
        threshold: settings.confidence_threshold,
    };
    let last_poses = std::mem::take(&mut kept.poses);
    // A segment's motion since the last frame, where both poses are sure.
    let step = |entity: Option<Entity>| -> Option<RigidMotion> {
        let entity = entity?;
        let now = poses.get(entity).ok()?;
        let then = last_poses.get(&entity)?;
        (now.confidence.min(then.confidence) >= settings.confidence_threshold)
            .then(|| motion_of(now).after(&motion_of(then).inverse()))
    };
    let mut repaired = 0;
    for (joint, members, parent) in &joints {
        let (own, parent) = (step(Some(joint)), step(parent.map(|p| p.0)));
        if own.is_none() && parent.is_none() {
            continue;
        }
        for &entity in members.pairs() {
            let Ok(mut pair) = pairs.get_mut(entity) else {
                continue;
            };
            // Where the segments carry each point, and whether they may.
            let carried = PairSide::BOTH.map(|side| {
                let memory = kept.points.get(&(entity, side))?;
                let carry = Carry {
                    own,
                    parent,
                    share: memory.share(),
                };
                let point = pair.get(side);
                let trusted = memory.seen >= FOLLOW_FRAMES && memory.missed <= follow;
                Some((carry, carry.point(point.previous), trusted))
            });
            let torn = PairSide::BOTH.map(|side| {
                anchor
                    .as_deref()
                    .is_some_and(|a| a.torn.contains(&(entity, side)))
            });
            if !rebuilt {
                for side in PairSide::BOTH {
                    let Some((carry, expected, true)) = carried[side as usize] else {
                        continue;
                    };
                    if !torn[side as usize] || expected.distance(pair.get(side).current) <= follow {
                        continue;
                    }
                    let Some(normal) = kept.points.get(&(entity, side)).map(|m| m.normal) else {
                        continue;
                    };
                    let at = PutBack {
                        joint,
                        key: (entity, side),
                        torn: true,
                        expected,
                        normal: carry.normal(normal),
                        max_snap: gate,
                    };
                    if putting.put(
                        pair.get_mut(side),
                        &at,
                        anchor.as_deref_mut(),
                        log.as_deref_mut(),
                    ) {
                        repaired += 1;
                    }
                }
                for side in PairSide::BOTH {
                    // Carried afresh, not riding: says nothing of how the
                    // segments carry it.
                    if torn[side as usize] {
                        continue;
                    }
                    let (Some((carry, expected, _)), Some(memory)) =
                        (carried[side as usize], kept.points.get_mut(&(entity, side)))
                    else {
                        continue;
                    };
                    let point = pair.get(side);
                    // Riding its triangle: how well the segments carry it,
                    // and how it shares their two motions.
                    let miss = expected.distance(point.current);
                    memory.missed = if memory.seen == 0 {
                        miss
                    } else {
                        0.7 * memory.missed + 0.3 * miss
                    };
                    memory.seen += 1;
                    if let (Some(a), Some(b)) = (carry.own, carry.parent) {
                        let moved = point.current - point.previous;
                        let with_own = a.apply(point.previous) - point.previous;
                        let with_parent = b.apply(point.previous) - point.previous;
                        let d = with_own - with_parent;
                        memory.blend[0] =
                            BLEND_DECAY * memory.blend[0] + (moved - with_parent).dot(d);
                        memory.blend[1] = BLEND_DECAY * memory.blend[1] + d.length_squared();
                    }
                }
                continue;
            }
            let off = PairSide::BOTH.map(|side| {
                carried[side as usize]
                    .filter(|c| c.2)
                    .map(|(_, expected, _)| expected.distance(pair.get(side).current))
            });
            for side in PairSide::BOTH {
                let (Some((carry, expected, true)), Some(off_by)) =
                    (carried[side as usize], off[side as usize])
                else {
                    continue;
                };
                // A rebuild that threw one point of a pair far off merged
                // its limb with something: its partner is suspect too.
                let partner_thrown = off[side.other() as usize].is_some_and(|d| d > gate);
                let gate = if partner_thrown { partner_gate } else { gate };
                if off_by <= gate {
                    continue;
                }
                let Some(normal) = kept.points.get(&(entity, side)).map(|m| m.normal) else {
                    continue;
                };
                let at = PutBack {
                    joint,
                    key: (entity, side),
                    torn: false,
                    expected,
                    normal: carry.normal(normal),
                    max_snap: gate,
                };
                if putting.put(
                    pair.get_mut(side),
                    &at,
                    anchor.as_deref_mut(),
                    log.as_deref_mut(),
                ) {
                    repaired += 1;
                }
            }
        }
    }
    if repaired > 0 {
        tracing::debug!(
            "frame {}: {repaired} points put back by their segments",
            mesh.frame_index
        );
    }
    // What the next frame compares with.
    for (_, members, _) in &joints {
        for &entity in members.pairs() {
            let Ok(pair) = pairs.get(entity) else {
                continue;
            };
            for side in PairSide::BOTH {
                let normal = pair.get(side).location.map_or(Vec3::ZERO, |l| {
                    face_normal(&mesh.positions, &mesh.triangles, l.triangle)
                });
                kept.points
                    .entry((entity, side))
                    .and_modify(|m| m.normal = normal)
                    .or_insert_with(|| Memory::new(normal));
            }
        }
    }
    kept.poses = joints
        .iter()
        .filter_map(|(j, _, _)| Some((j, *poses.get(j).ok()?)))
        .collect();
    kept.topology = Some(mesh.topology);
}

#[cfg(test)]
mod tests {
    use bevy_ecs::schedule::Schedule;
    use voltrack_core::{JointLocator, PairOf};
    use voltrack_spatial::TriangleBvh;

    use super::*;
    use crate::test_meshes::tube;

    const RADIUS: f32 = 0.05;

    /// A limb (a tube along y) moving 5 mm a frame along x, its segment's
    /// pose with it, and one pair riding it, on a 1.75 m body.
    struct Limb {
        world: World,
        schedule: Schedule,
        joint: Entity,
        pair: Entity,
        frame: usize,
    }

    fn step_x(frame: usize) -> Vec3 {
        Vec3::new(0.005 * frame as f32, 0.0, 0.0)
    }

    fn on_limb(angle: f32, y: f32) -> Vec3 {
        Vec3::new(RADIUS * angle.cos(), y, RADIUS * angle.sin())
    }

    impl Limb {
        fn new() -> Self {
            let mut world = World::new();
            world.insert_resource(TrackSettings::default());
            world.insert_resource(SequenceClock::default());
            world.insert_resource(BodySize(1.75));
            let joint = world
                .spawn((JointLocator::new("elbow", 0), SegmentPose::IDENTITY))
                .id();
            let point = |p: Vec3| TrackedPoint {
                current: p,
                previous: p,
                ..TrackedPoint::default()
            };
            let pair = world
                .spawn((
                    PointPair {
                        a: point(on_limb(0.0, 0.3)),
                        b: point(on_limb(std::f32::consts::PI, 0.3)),
                    },
                    PairOf(joint),
                ))
                .id();
            world.spawn((Mesh, Self::mesh(0, 0)));
            let mut schedule = Schedule::default();
            schedule.add_systems(repair_jumps);
            let mut limb = Self {
                world,
                schedule,
                joint,
                pair,
                frame: 0,
            };
            limb.run(0);
            limb
        }

        /// Frame `frame` of the limb, triangulated as `topology` says.
        fn mesh(frame: usize, topology: u64) -> (MeshFrame, SurfaceIndex) {
            let rings = 12 + topology as usize;
            let mut mesh = tube(
                rings,
                24,
                0.1 * topology as f32,
                (0.0, 0.6),
                |y, angle| on_limb(angle, y) + step_x(frame),
                "limb",
            );
            mesh.frame_index = frame;
            let index = SurfaceIndex(TriangleBvh::build(&mesh.positions, &mesh.triangles).unwrap());
            (mesh, index)
        }

        fn run(&mut self, topology: u64) {
            self.world.resource_mut::<SequenceClock>().frames_loaded = self.frame + 1;
            let (mesh, index) = Self::mesh(self.frame, topology);
            let mut meshes = self.world.query_filtered::<Entity, With<Mesh>>();
            let entity = meshes.single(&self.world).unwrap();
            self.world.entity_mut(entity).insert((mesh, index));
            self.schedule.run(&mut self.world);
        }

        /// The next frame: the pose moved on, point `a` at `a` (where the
        /// tracker put it), `b` riding the limb; a new triangulation when
        /// `rebuilt`. Where `a` ends up, and whether it is flagged.
        fn step(&mut self, a: Vec3, rebuilt: bool) -> (Vec3, bool) {
            let b = on_limb(std::f32::consts::PI, 0.3) + step_x(self.frame + 1);
            self.step_pair([a, b], rebuilt)[0]
        }

        /// [`Self::step`] with both points where the tracker put them.
        fn step_pair(&mut self, at: [Vec3; 2], rebuilt: bool) -> [(Vec3, bool); 2] {
            self.frame += 1;
            let topology = if rebuilt { self.frame as u64 } else { 0 };
            self.world
                .get_mut::<SegmentPose>(self.joint)
                .unwrap()
                .translation = step_x(self.frame);
            {
                let mut pair = self.world.get_mut::<PointPair>(self.pair).unwrap();
                let PointPair { a: pa, b: pb } = &mut *pair;
                for (point, at) in [(pa, at[0]), (pb, at[1])] {
                    point.previous = point.current;
                    point.current = at;
                    point.confidence = 1.0;
                }
            }
            self.run(topology);
            let pair = self.world.get::<PointPair>(self.pair).unwrap();
            [pair.a, pair.b].map(|p| (p.current, p.flagged))
        }

        /// [`Self::step`] on the same triangulation, with `a` carried afresh
        /// because its anchor triangle tore (`torn`) or riding it.
        fn step_torn(&mut self, a: Vec3, torn: bool) -> (Vec3, bool) {
            let mut anchor = AnchorState::default();
            if torn {
                anchor.torn.push((self.pair, PairSide::A));
            }
            self.world.insert_resource(anchor);
            let out = self.step(a, false);
            self.world.remove_resource::<AnchorState>();
            out
        }

        /// Four frames riding the limb with it.
        fn ride(&mut self) {
            for _ in 0..4 {
                let at = on_limb(0.0, 0.3) + step_x(self.frame + 1);
                self.step(at, false);
            }
        }
    }

    #[test]
    fn a_point_thrown_to_the_far_side_is_put_back() {
        let mut limb = Limb::new();
        limb.ride();
        // The rebuild registers `a` onto the far side of the limb, 10 cm off.
        let right = on_limb(0.0, 0.3) + step_x(limb.frame + 1);
        let thrown = on_limb(std::f32::consts::PI, 0.32) + step_x(limb.frame + 1);
        let (at, flagged) = limb.step(thrown, true);
        assert!(at.distance(right) < 0.002, "{at} against {right}");
        assert!(flagged, "put back, not tracked: flagged");
    }

    #[test]
    fn a_small_jump_is_the_transfers_to_make() {
        let mut limb = Limb::new();
        limb.ride();
        // 2 cm along the limb, under the 35 mm tolerance: left as it is.
        let moved = on_limb(0.0, 0.32) + step_x(limb.frame + 1);
        let (at, flagged) = limb.step(moved, true);
        assert_eq!(at, moved);
        assert!(!flagged);
    }

    #[test]
    fn beside_a_thrown_partner_a_smaller_jump_is_put_back_too() {
        let mut limb = Limb::new();
        limb.ride();
        let next = step_x(limb.frame + 1);
        let right = [
            on_limb(0.0, 0.3) + next,
            on_limb(std::f32::consts::PI, 0.3) + next,
        ];
        // The rebuild throws `b` 10 cm onto the far side and moves `a` 2.5 cm
        // along the limb: under the tolerance alone, not beside `b`.
        let thrown = [on_limb(0.0, 0.325) + next, on_limb(0.0, 0.32) + next];
        let [(a, a_flagged), (b, b_flagged)] = limb.step_pair(thrown, true);
        assert!(b.distance(right[1]) < 0.002, "{b} against {}", right[1]);
        assert!(a.distance(right[0]) < 0.002, "{a} against {}", right[0]);
        assert!(a_flagged && b_flagged, "put back, not tracked: flagged");
    }

    #[test]
    fn a_point_a_torn_triangle_carried_off_is_put_where_its_segment_carries_it() {
        let mut limb = Limb::new();
        limb.ride();
        // Between rebuilds, a transfer across a torn triangle left `a` 6 mm
        // along the limb: over the 3.5 mm the segment is trusted to carry it.
        let right = on_limb(0.0, 0.3) + step_x(limb.frame + 1);
        let drifted = on_limb(0.0, 0.306) + step_x(limb.frame + 1);
        let (at, flagged) = limb.step_torn(drifted, true);
        assert!(at.distance(right) < 0.002, "{at} against {right}");
        assert!(flagged, "put back, not tracked: flagged");
    }

    #[test]
    fn a_torn_triangles_transfer_within_the_follow_tolerance_stands() {
        let mut limb = Limb::new();
        limb.ride();
        let near = on_limb(0.0, 0.302) + step_x(limb.frame + 1);
        assert_eq!(limb.step_torn(near, true), (near, false));
        // Off by as much, but riding its triangle: the surface's own motion.
        let mut limb = Limb::new();
        limb.ride();
        let drifted = on_limb(0.0, 0.306) + step_x(limb.frame + 1);
        assert_eq!(limb.step_torn(drifted, false), (drifted, false));
    }

    #[test]
    fn a_point_its_segment_does_not_carry_is_left_alone() {
        let mut limb = Limb::new();
        // `a` slides along the limb 1 cm a frame as it rides: the segment
        // does not explain its motion, so it cannot say where it belongs.
        for k in 1..=4 {
            let at = on_limb(0.0, 0.3 + 0.01 * k as f32) + step_x(limb.frame + 1);
            limb.step(at, false);
        }
        let thrown = on_limb(std::f32::consts::PI, 0.35) + step_x(limb.frame + 1);
        let (at, _) = limb.step(thrown, true);
        assert_eq!(at, thrown);
    }

    #[test]
    fn nothing_is_put_back_before_the_point_has_ridden() {
        let mut limb = Limb::new();
        // Rebuilt every frame: the point rides with the limb, but no frame
        // says how the segment carries it.
        for _ in 0..4 {
            let at = on_limb(0.0, 0.3) + step_x(limb.frame + 1);
            limb.step(at, true);
        }
        let thrown = on_limb(std::f32::consts::PI, 0.3) + step_x(limb.frame + 1);
        let (at, _) = limb.step(thrown, true);
        assert_eq!(at, thrown);
    }
}
