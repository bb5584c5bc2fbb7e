//! Holding each pair to its shape: a point that rides off with the wrong
//! body part is put back beside its partner.
//!
//! At a contact a rebuilt mesh can merge the hand with the hip; a point
//! anchored there is carried away by the hip, smoothly, with no tear and
//! no bad fit to show for it. What does show is its pair: a limb's
//! cross-section keeps its width, so a pair whose width jumps (or leaves its
//! frame-0 value by over a tenth) holds a point that left its limb. Which one
//! is told by the skeleton: the lost point's distances to the points of the
//! neighbouring joints (parent and children) change from the pair's last
//! sound frame, its partner's do not. The lost
//! point is put at its partner plus the pair's last sound offset, snapped
//! with the outward normal the chord implies, re-anchored, and given a low
//! confidence: it is inferred, not tracked. Where no surface lies within
//! the width tolerance of that spot, the point stays where it is unless it
//! is ten times farther off than the surface ([`worth_holding`]).

use std::collections::HashMap;

use bevy_ecs::prelude::Entity;
use glam::Vec3;
use voltrack_core::PairSide;

/// Relative width change from frame 0 beyond which a pair is unsound: a
/// limb's cross-section under the pair changes by under a tenth as it moves
/// (skin bulges at flexion), and noise adds a few per cent.
pub const WIDTH_TOLERANCE: f32 = 0.15;

/// Relative width change since the pair's last sound frame beyond which it
/// is unsound: a limb's cross-section does not change by a tenth between
/// two frames, whatever the motion, while a point riding off does.
pub const WIDTH_JUMP: f32 = 0.1;

/// Confidence of a point placed from its partner.
pub const HELD_CONFIDENCE: f32 = 0.4;

/// What a pair keeps between frames.
#[derive(Debug, Clone, PartialEq)]
pub struct PairShape {
    /// |b − a| on frame 0.
    pub width0: f32,
    /// b − a on the last frame the pair was sound.
    pub offset: Vec3,
    /// Positions of a and b on the last sound frame.
    pub sound: [Vec3; 2],
    /// The neighbouring joints' points on that frame.
    pub sound_neighbours: Vec<Vec3>,
}

impl PairShape {
    /// The shape of a pair whose points are `a` and `b` on frame 0.
    #[must_use]
    pub fn new(a: Vec3, b: Vec3) -> Self {
        Self {
            width0: a.distance(b),
            offset: b - a,
            sound: [a, b],
            sound_neighbours: Vec::new(),
        }
    }

    /// The last sound offset from the kept point to `lost`.
    #[must_use]
    pub fn offset_towards(&self, lost: PairSide) -> Vec3 {
        match lost {
            PairSide::B => self.offset,
            PairSide::A => -self.offset,
        }
    }

    /// Sets the offset from the kept point to `lost` (the inverse of
    /// [`Self::offset_towards`]).
    pub fn set_offset_towards(&mut self, lost: PairSide, offset: Vec3) {
        self.offset = match lost {
            PairSide::B => offset,
            PairSide::A => -offset,
        };
    }

    /// Records `a` and `b` (and the neighbours' points) as the last sound frame.
    pub fn set_sound(&mut self, a: Vec3, b: Vec3, neighbours: &[Vec3]) {
        self.offset = b - a;
        self.sound = [a, b];
        self.sound_neighbours.clear();
        self.sound_neighbours.extend_from_slice(neighbours);
    }

    /// Whether points at `a` and `b` keep the pair's width.
    #[must_use]
    pub fn is_sound(&self, a: Vec3, b: Vec3) -> bool {
        let width = a.distance(b);
        let last = self.offset.length();
        self.width0 <= 0.0
            || ((width - self.width0).abs() <= WIDTH_TOLERANCE * self.width0
                && (width - last).abs() <= WIDTH_JUMP * self.width0)
    }
}

/// How far a point's distances to the neighbouring joints' points moved
/// since `then` (mesh units, summed): large for a point that left its limb.
/// `neighbours` and `neighbours_then` are the same points, now and then.
#[must_use]
pub fn skeleton_strain(
    point: Vec3,
    then: Vec3,
    neighbours: &[Vec3],
    neighbours_then: &[Vec3],
) -> f32 {
    neighbours
        .iter()
        .zip(neighbours_then)
        .map(|(&now, &before)| (point.distance(now) - then.distance(before)).abs())
        .sum()
}

/// Which point of an unsound pair left: the one that strained the skeleton
/// and jolted clearly more than its partner (over twice, and by `margin`).
/// Strain is how far its distances to the neighbouring joints' points moved
/// since the last sound frame; jolt (`jolts`, mesh units) is the change of
/// its velocity over the last frame, for a point that starts to ride with
/// another body part takes that part's velocity at once, while distances to
/// a hinge's axis miss motion about it. With neither neighbours nor a clear
/// jolt, the less confident one. `None` when they cannot be told apart.
#[must_use]
pub fn lost_side(
    shape: &PairShape,
    now: [Vec3; 2],
    confidence: [f32; 2],
    jolts: [f32; 2],
    neighbours: &[Vec3],
    margin: f32,
) -> Option<PairSide> {
    let known = !neighbours.is_empty() && neighbours.len() == shape.sound_neighbours.len();
    let score = |k: usize| {
        let strain = if known {
            skeleton_strain(now[k], shape.sound[k], neighbours, &shape.sound_neighbours)
        } else {
            0.0
        };
        strain + jolts[k]
    };
    let (score_a, score_b) = (score(0), score(1));
    if score_a > 2.0 * score_b + margin {
        Some(PairSide::A)
    } else if score_b > 2.0 * score_a + margin {
        Some(PairSide::B)
    } else if !known {
        Some(if confidence[0] < confidence[1] {
            PairSide::A
        } else {
            PairSide::B
        })
    } else {
        None
    }
}

/// Share of a lost point's distance from where its partner puts it that a
/// snap there may be off the surface and still be taken. Tried at a
/// quarter: a point 10 cm off was moved to a surface 2–3 cm off its spot
/// and stayed there, where waiting two frames would have put it back
/// properly (`docs/accuracy-report.md`).
pub const FAR_HOLD_SHARE: f32 = 0.1;

/// Whether a lost point `lost_distance` from where its partner puts it is
/// moved to the surface `snap_distance` from there. Within the width
/// tolerance, always. Beyond it the surface there is not quite the limb
/// (at a contact the merged mesh hides the limb's own side), but a point
/// that rode off with the hip, tens of centimetres away, is far worse off
/// than a snap a few centimetres from where it belongs.
#[must_use]
pub fn worth_holding(snap_distance: f32, lost_distance: f32, width0: f32) -> bool {
    snap_distance <= WIDTH_TOLERANCE * width0 || snap_distance <= FAR_HOLD_SHARE * lost_distance
}

/// Each joint's neighbours, from the parent map: its parent first (if
/// any), then its children.
#[must_use]
pub fn neighbours_of(parents: &HashMap<Entity, Entity>) -> HashMap<Entity, Vec<Entity>> {
    let mut children: HashMap<Entity, Vec<Entity>> = HashMap::new();
    for (&child, &parent) in parents {
        children.entry(parent).or_default().push(child);
    }
    let mut out: HashMap<Entity, Vec<Entity>> = HashMap::new();
    for (&joint, list) in &mut children {
        // Entity order keeps the strain sums independent of hash order.
        list.sort();
        out.insert(joint, list.clone());
    }
    for (&child, &parent) in parents {
        out.entry(child).or_default().insert(0, parent);
    }
    out
}

/// The pair's last sound offset (b − a, or a − b for `lost == A`) turned
/// with its segment since then. A pair lies on the segment that runs from
/// its parent joint (a wrist pair on the forearm, from the elbow), so the
/// turn is the shortest arc that takes the kept point's direction to the
/// parent's points (`parent_now`, whose sound-frame positions lead
/// `shape.sound_neighbours`) on the sound frame to today's: the segment's
/// swing, not its twist about itself, which is small over the few frames a
/// contact lasts. Without a parent the offset is not turned.
#[must_use]
pub fn held_offset(shape: &PairShape, lost: PairSide, kept_now: Vec3, parent_now: &[Vec3]) -> Vec3 {
    let offset = shape.offset_towards(lost);
    let Some(parent_then) = shape.sound_neighbours.get(..parent_now.len()) else {
        return offset;
    };
    if parent_now.is_empty() {
        return offset;
    }
    let centroid = |points: &[Vec3]| points.iter().sum::<Vec3>() / points.len() as f32;
    let kept_then = shape.sound[lost.other() as usize];
    match (
        (centroid(parent_then) - kept_then).try_normalize(),
        (centroid(parent_now) - kept_now).try_normalize(),
    ) {
        (Some(then), Some(now)) => glam::Quat::from_rotation_arc(then, now) * offset,
        _ => offset,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pair_that_keeps_its_width_is_sound() {
        let shape = PairShape::new(Vec3::ZERO, Vec3::X * 0.07);
        assert!(shape.is_sound(Vec3::Y, Vec3::Y + Vec3::Z * 0.072));
        // Wider by a third: a point left.
        assert!(!shape.is_sound(Vec3::ZERO, Vec3::X * 0.094));
    }

    #[test]
    fn a_sudden_change_of_width_is_unsound_even_within_the_tolerance() {
        let mut shape = PairShape::new(Vec3::ZERO, Vec3::X * 0.1);
        shape.offset = Vec3::X * 0.08;
        // 0.1 away from frame 0 is allowed, but 0.02 more in one frame is not.
        assert!(!shape.is_sound(Vec3::ZERO, Vec3::X * 0.1));
        assert!(shape.is_sound(Vec3::ZERO, Vec3::X * 0.085));
    }

    #[test]
    fn the_point_that_strains_the_skeleton_is_the_lost_one() {
        // A wrist pair below an elbow pair; point a rides off sideways.
        let elbow = [Vec3::new(-0.04, 0.0, 0.0), Vec3::new(0.04, 0.0, 0.0)];
        let mut shape = PairShape::new(Vec3::new(-0.03, -0.25, 0.0), Vec3::new(0.03, -0.25, 0.0));
        shape.set_sound(shape.sound[0], shape.sound[1], &elbow);
        let now = [Vec3::new(-0.2, -0.1, 0.0), Vec3::new(0.03, -0.25, 0.0)];
        assert_eq!(
            lost_side(&shape, now, [1.0, 1.0], [0.0, 0.0], &elbow, 0.005),
            Some(PairSide::A)
        );
        let now = [Vec3::new(-0.03, -0.25, 0.0), Vec3::new(0.2, -0.1, 0.0)];
        assert_eq!(
            lost_side(&shape, now, [1.0, 1.0], [0.0, 0.0], &elbow, 0.005),
            Some(PairSide::B)
        );
        // Both equally strained: undecided.
        let now = [Vec3::new(-0.03, -0.3, 0.0), Vec3::new(0.03, -0.3, 0.0)];
        assert_eq!(
            lost_side(&shape, now, [1.0, 1.0], [0.0, 0.0], &elbow, 0.005),
            None
        );
    }

    #[test]
    fn the_held_offset_turns_with_the_limb() {
        // A wrist pair across x below an elbow; the forearm swings 90° about z.
        let elbow = [Vec3::new(0.0, 0.25, 0.0)];
        let mut shape = PairShape::new(Vec3::new(-0.03, 0.0, 0.0), Vec3::new(0.03, 0.0, 0.0));
        shape.set_sound(shape.sound[0], shape.sound[1], &elbow);
        // b is kept and a was lost: a − b, turned by 90° about z.
        let kept_now = Vec3::new(0.25, 0.25 + 0.03, 0.0);
        let offset = held_offset(&shape, PairSide::A, kept_now, &elbow);
        assert!(
            offset.distance(Vec3::new(0.0, -0.06, 0.0)) < 1e-5,
            "{offset}"
        );
        // Without a parent, not turned.
        let offset = held_offset(&shape, PairSide::A, kept_now, &[]);
        assert_eq!(offset, Vec3::new(-0.06, 0.0, 0.0));
    }

    #[test]
    fn a_point_that_jolts_is_the_lost_one_when_distances_cannot_tell() {
        // Point a swung about the elbow pair's axis (x): distances to the
        // elbow points are kept, but it took another body part's velocity.
        let elbow = [Vec3::new(-0.04, 0.0, 0.0), Vec3::new(0.04, 0.0, 0.0)];
        let mut shape = PairShape::new(Vec3::new(-0.03, -0.25, 0.0), Vec3::new(0.03, -0.25, 0.0));
        shape.set_sound(shape.sound[0], shape.sound[1], &elbow);
        let turned = glam::Quat::from_rotation_x(0.1) * shape.sound[0];
        let now = [turned, shape.sound[1]];
        assert_eq!(
            lost_side(&shape, now, [1.0, 1.0], [0.0, 0.0], &elbow, 0.005),
            None
        );
        assert_eq!(
            lost_side(&shape, now, [1.0, 1.0], [0.025, 0.004], &elbow, 0.005),
            Some(PairSide::A)
        );
    }

    #[test]
    fn a_point_far_gone_is_held_to_a_surface_beyond_the_tolerance() {
        // A 7 cm pair: 10.5 mm of tolerance.
        let width0 = 0.07;
        assert!(worth_holding(0.01, 0.02, width0));
        // 24 mm off the surface: not for a point 10 cm off, but for one 40 cm off.
        assert!(!worth_holding(0.024, 0.1, width0));
        assert!(worth_holding(0.024, 0.4, width0));
    }

    #[test]
    fn without_neighbours_the_less_confident_point_is_the_lost_one() {
        let shape = PairShape::new(Vec3::ZERO, Vec3::X);
        assert_eq!(
            lost_side(
                &shape,
                [Vec3::ZERO, Vec3::X * 3.0],
                [0.9, 0.2],
                [0.0, 0.0],
                &[],
                0.0
            ),
            Some(PairSide::B)
        );
    }
}
