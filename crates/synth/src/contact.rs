//! The contact case: the arms posed against the body, as when a performer's arms hang at the sides or
//! the hands rest on the hips.
//!
//! Each arm is found by name (the topmost joint of a chain whose names hold `shoulder`, `clavicle` or
//! `arm`, and its first child joint, the elbow). Every frame, after the animation, the whole arm is
//! turned about its shoulder joint towards the skeleton's root (the hips): about the axis
//! `(elbow − shoulder) × (root − shoulder)`, by the largest angle that keeps the arm a small clearance
//! ([`CONTACT_CLEARANCE_SHARE`] of the body height) away from the rest of the body. The angle is found
//! by conservative advancement: no point of the arm moves farther than the current gap in one step,
//! so the surfaces come to touch without ever passing through each other, and the rebuilt mesh, whose
//! voxels are larger than the gap, merges them where they touch, as a voxel reconstruction does.
//!
//! Which surface belongs to the arm is found from the skinning: a vertex that follows a small test
//! turn of the arm fully is the arm's, one that does not follow it at all is the body's; the blend
//! around the shoulder, and the arm's first half of the upper arm (which always touches the body at
//! the armpit), take no part in the gap.

use glam::{Quat, Vec3};
use voltrack_io::gltf::{Character, Pose};
use voltrack_spatial::{SurfaceQuery, TriangleBvh};

use crate::SynthError;

/// The gap the arm is brought to, as a share of the body height (1.75 mm on a 1.75 m body): below any
/// capture's voxel size, so a reconstruction sees the surfaces as one.
pub const CONTACT_CLEARANCE_SHARE: f32 = 0.001;
/// Steps of conservative advancement per arm and frame; each closes at least the part of the gap the
/// farthest arm point allows, so a gap at the elbow halves per step.
const ADVANCE_STEPS: usize = 16;
/// A vertex following at least this share of a turn of the arm is the arm's.
const ARM_WEIGHT: f32 = 0.95;
/// A vertex following at most this share of it is the body's.
const BODY_WEIGHT: f32 = 0.05;
/// The body's vertices may still follow the arm by [`BODY_WEIGHT`]: the step allows for it.
const RELATIVE_MOTION: f32 = 1.0 + BODY_WEIGHT;
/// Arm points nearer the shoulder than this share of the upper arm take no part in the gap.
const NEAR_SHOULDER_SHARE: f32 = 0.5;
/// Angle of the test turn that tells arm from body, radians.
const TEST_TURN_RAD: f32 = 0.01;

/// An arm within this many clearances of the body counts as touching it.
const TOUCHING_SHARE: f32 = 2.0;

/// How one arm was posed on one frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmTurn {
    /// The turn towards the body, radians.
    pub angle_rad: f32,
    /// Whether the arm ends within two clearances of the body.
    pub touching: bool,
}

/// Words of arm joint names, matched case-insensitively.
const ARM_WORDS: [&str; 3] = ["shoulder", "clavicle", "arm"];

/// One arm: its shoulder and elbow joints, and which source vertices and triangles are arm and body.
#[derive(Debug, Clone)]
struct Arm {
    shoulder: usize,
    elbow: usize,
    arm_vertices: Vec<u32>,
    body_triangles: Vec<[u32; 3]>,
}

/// Poses the arms of a character against its body, frame by frame.
#[derive(Debug, Clone)]
pub struct ArmContact {
    arms: Vec<Arm>,
    root: usize,
    clearance: f32,
}

impl ArmContact {
    /// Finds the arms of `character` (see the module docs) and which of its vertices they carry, from
    /// `pose`; `scale` and `height` are the output's (the clearance is a share of the height).
    pub fn new(
        character: &Character,
        pose: &Pose,
        scale: f32,
        height: f32,
    ) -> Result<Self, SynthError> {
        let names = character.joint_names();
        let parents = character.joint_parents();
        let is_arm = |j: usize| {
            let lower = names[j].to_lowercase();
            ARM_WORDS.iter().any(|w| lower.contains(w))
        };
        let mut arms = Vec::new();
        let mut base = Vec::new();
        character.posed_positions(pose, &mut base);
        for shoulder in 0..names.len() {
            if !is_arm(shoulder) || parents[shoulder].is_some_and(is_arm) {
                continue;
            }
            let Some(elbow) = (0..names.len()).find(|&j| parents[j] == Some(shoulder)) else {
                continue;
            };
            let weights = follow_weights(character, pose, shoulder, &base);
            let arm_vertices = (0..base.len() as u32)
                .filter(|&v| weights[v as usize] >= ARM_WEIGHT)
                .collect();
            let body_triangles = character
                .triangles()
                .iter()
                .copied()
                .filter(|t| t.iter().all(|&v| weights[v as usize] <= BODY_WEIGHT))
                .collect();
            arms.push(Arm {
                shoulder,
                elbow,
                arm_vertices,
                body_triangles,
            });
        }
        if arms.is_empty() {
            return Err(SynthError::Invalid(format!(
                "the contact case needs arms, but no joint chain is named like {}: the joints are {}",
                ARM_WORDS.join(", "),
                names.join(", ")
            )));
        }
        Ok(Self {
            root: top(&parents, arms[0].shoulder),
            arms,
            clearance: CONTACT_CLEARANCE_SHARE * height / scale,
        })
    }

    /// Names of the shoulder joints found, for the summary.
    pub fn shoulders<'a>(&self, character: &'a Character) -> Vec<&'a str> {
        let names = character.joint_names();
        self.arms.iter().map(|a| names[a.shoulder]).collect()
    }

    /// Turns each arm of `pose` towards the body until it touches (see the module docs); returns how
    /// far each arm was turned and how far it is from the body then. Works in the file's units
    /// (before the output's scaling).
    pub fn apply(&self, character: &Character, pose: &mut Pose) -> Vec<ArmTurn> {
        let mut turns = Vec::with_capacity(self.arms.len());
        let mut positions = Vec::new();
        for arm in &self.arms {
            let joints = character.joint_positions(pose);
            let (s, e, c) = (joints[arm.shoulder], joints[arm.elbow], joints[self.root]);
            let axis = (e - s).cross(c - s);
            if axis.length() <= f32::EPSILON * (e - s).length() * (c - s).length() {
                turns.push(ArmTurn {
                    angle_rad: 0.0,
                    touching: false,
                });
                continue;
            }
            let axis = axis.normalize();
            let max_angle = (e - s).angle_between(c - s);
            let near = NEAR_SHOULDER_SHARE * (e - s).length();
            let mut angle = 0.0f32;
            for _ in 0..ADVANCE_STEPS {
                let mut turned = pose.clone();
                character.rotate_joint_subtree(
                    &mut turned,
                    arm.shoulder,
                    Quat::from_axis_angle(axis, angle),
                );
                character.posed_positions(&turned, &mut positions);
                let Some((gap, reach)) = self.gap(arm, &positions, s, near) else {
                    break;
                };
                if gap - self.clearance <= 0.01 * self.clearance {
                    break;
                }
                let step = (gap - self.clearance) / (RELATIVE_MOTION * reach);
                let next = (angle + step).min(max_angle);
                if next <= angle {
                    break;
                }
                angle = next;
            }
            character.rotate_joint_subtree(pose, arm.shoulder, Quat::from_axis_angle(axis, angle));
            character.posed_positions(pose, &mut positions);
            let gap = self.gap(arm, &positions, s, near).map(|(gap, _)| gap);
            turns.push(ArmTurn {
                angle_rad: angle,
                touching: gap.is_some_and(|g| g <= TOUCHING_SHARE * self.clearance),
            });
        }
        turns
    }

    /// The smallest distance from the arm's points (beyond `near` of the shoulder `s`) to the body,
    /// and the farthest of those points from the shoulder; `None` if there are none.
    fn gap(&self, arm: &Arm, positions: &[Vec3], s: Vec3, near: f32) -> Option<(f32, f32)> {
        let body = TriangleBvh::build(positions, &arm.body_triangles).ok()?;
        let mut gap = f32::INFINITY;
        let mut reach = 0.0f32;
        for &v in &arm.arm_vertices {
            let p = positions[v as usize];
            let r = p.distance(s);
            if r < near {
                continue;
            }
            reach = reach.max(r);
            if let Some(hit) = body.project_point_with_max_dist(p, gap) {
                gap = gap.min(hit.distance);
            }
        }
        (reach > 0.0 && gap.is_finite()).then_some((gap, reach))
    }
}

/// The topmost ancestor of joint `j`.
fn top(parents: &[Option<usize>], mut j: usize) -> usize {
    while let Some(p) = parents.get(j).copied().flatten() {
        j = p;
    }
    j
}

/// How much of a small turn of joint `joint`'s subtree each vertex follows: 1 for a vertex skinned to
/// the subtree alone, 0 for one it does not carry (linear blend skinning moves a vertex by its weight
/// on the subtree). Each vertex uses the test axis it would move most about.
fn follow_weights(character: &Character, pose: &Pose, joint: usize, base: &[Vec3]) -> Vec<f32> {
    let pivot = character.joint_positions(pose)[joint];
    let mut weights = vec![0.0f32; base.len()];
    let mut best = vec![0.0f32; base.len()];
    let mut moved = Vec::new();
    for axis in [Vec3::X, Vec3::Y, Vec3::Z] {
        let turn = Quat::from_axis_angle(axis, TEST_TURN_RAD);
        let mut turned = pose.clone();
        character.rotate_joint_subtree(&mut turned, joint, turn);
        character.posed_positions(&turned, &mut moved);
        for (v, (&p, &q)) in base.iter().zip(&moved).enumerate() {
            let rigid = turn * (p - pivot) - (p - pivot);
            let size = rigid.length_squared();
            if size > best[v] {
                best[v] = size;
                weights[v] = ((q - p).dot(rigid) / size).clamp(0.0, 1.0);
            }
        }
    }
    weights
}
