//! Pair points refined by a model of each one in its segments' pose space,
//! learned while the tracking is fresh.
//!
//! A pair point beside a joint moves with neither segment rigidly: the skin
//! there blends the two (and slides, and bulges). Each rebuild adds about a
//! millimetre of independent error to a tracked point, which random-walks
//! over hundreds of rebuilds (`docs/accuracy-report.md`, *What a rebuild adds
//! to a surface point*). The segment poses do not drift, but the frame-0
//! position they carry is centimetres off on blended skin.
//!
//! So over the take's first [`LEARN_SECONDS`], while the points are still
//! near where the calibration put them, each point learns where it lies in
//! its parent segment's frame as a quadratic function of the joint's
//! rotation (the child segment's pose relative to the parent's): a
//! pose-space model, which takes the poses' own consistent errors in with it.
//! After that, wherever the joint's rotation is within what the model saw,
//! the point written out is [`MODEL_SHARE`] of the way from the tracked point
//! to the model's. The two err independently (one drifts, the other carries
//! the poses' noise), and their blend is nearer the truth than either. The
//! tracker itself carries the tracked point on: pulling it to the model
//! would hand it the model's bias for good.
//!
//! A root joint's (a shoulder's, a hip's) parent frame is its trunk part's
//! ([`super::trunk`]). Nothing is refined where the model would extrapolate
//! (a rotation beyond the learnt range by more than [`RANGE_MARGIN_RAD`]),
//! where the model and the tracked point disagree by more than [`AGREEMENT`]
//! of body size (one of them is lost), or at joints without a pose and a
//! parent's pose.
//!
//! [`super::PointModelPlugin`] adds it to a pipeline.

use std::collections::HashMap;

use bevy_ecs::prelude::*;
use glam::Vec3;
use voltrack_core::{PairOf, PairSide, ParentJoint, PointPair, SegmentPose, SequenceClock};

use super::system::SegmentClusters;
use crate::anchored::BodySize;
use crate::geometry::solve_symmetric;

/// How long, from the take's start, the points teach their models (s): a
/// gait cycle and more, so that the joints go through their range.
pub const LEARN_SECONDS: f64 = 2.0;

/// The share of the way from the tracked point to the model's that the
/// written point takes.
pub const MODEL_SHARE: f32 = 0.3;

/// How far beyond the rotations it learnt from a model is still asked
/// (radians per component of the rotation vector, about 6°).
pub const RANGE_MARGIN_RAD: f32 = 0.1;

/// How far apart, as a share of body size, the model and the tracked point
/// may be for the blend to be written (35 mm at 1.75 m): further, one of
/// them is lost, and the tracked point with its flags says more.
pub const AGREEMENT: f32 = 0.02;

/// Learning frames a model needs before it is asked.
const MIN_FRAMES: usize = 20;

/// Quadratic features of a rotation vector: 1, r, and r's squares and products.
const FEATURES: usize = 10;

fn features(r: Vec3) -> [f64; FEATURES] {
    let [x, y, z] = r.as_dvec3().to_array();
    [1.0, x, y, z, x * x, y * y, z * z, x * y, x * z, y * z]
}

/// The joint's rotation: the child segment's pose relative to its parent's,
/// as a rotation vector (radians).
fn joint_rotation(own: &SegmentPose, parent: &SegmentPose) -> Vec3 {
    (parent.rotation.inverse() * own.rotation).to_scaled_axis()
}

/// One point's model: least-squares sums while it learns, then the fit.
#[derive(Debug, Clone)]
struct PointModel {
    normal: [[f64; FEATURES]; FEATURES],
    rhs: [[f64; FEATURES]; 3],
    frames: usize,
    low: Vec3,
    high: Vec3,
    fitted: Option<[[f64; FEATURES]; 3]>,
}

impl Default for PointModel {
    fn default() -> Self {
        Self {
            normal: [[0.0; FEATURES]; FEATURES],
            rhs: [[0.0; FEATURES]; 3],
            frames: 0,
            low: Vec3::INFINITY,
            high: Vec3::NEG_INFINITY,
            fitted: None,
        }
    }
}

impl PointModel {
    /// Adds a frame: the joint's rotation `r` and the point `in_parent`
    /// (its position in the parent segment's frame-0 coordinates).
    fn learn(&mut self, r: Vec3, in_parent: Vec3) {
        let f = features(r);
        let y = in_parent.as_dvec3().to_array();
        for i in 0..FEATURES {
            for j in 0..FEATURES {
                self.normal[i][j] += f[i] * f[j];
            }
            for (k, yk) in y.iter().enumerate() {
                self.rhs[k][i] += f[i] * yk;
            }
        }
        self.frames += 1;
        self.low = self.low.min(r);
        self.high = self.high.max(r);
    }

    /// The point in the parent's frame-0 coordinates at rotation `r`, or
    /// `None` when the model learnt too little or would extrapolate.
    fn predict(&mut self, r: Vec3) -> Option<Vec3> {
        if self.frames < MIN_FRAMES {
            return None;
        }
        let margin = Vec3::splat(RANGE_MARGIN_RAD);
        if r.cmplt(self.low - margin).any() || r.cmpgt(self.high + margin).any() {
            return None;
        }
        let normal = self.normal;
        let rhs = self.rhs;
        // Directions the learning frames did not vary in get no coefficient:
        // the range gate keeps the model where they stay unneeded.
        let coefficients = self
            .fitted
            .get_or_insert_with(|| rhs.map(|b| solve_symmetric(&normal, &b, 1e-10).0));
        let f = features(r);
        let axis = |k: usize| -> f64 { coefficients[k].iter().zip(&f).map(|(c, x)| c * x).sum() };
        let p = Vec3::new(axis(0) as f32, axis(1) as f32, axis(2) as f32);
        p.is_finite().then_some(p)
    }
}

/// Every pair point's model, keyed by pair and side.
#[derive(Resource, Debug, Default, Clone)]
pub struct PointModels {
    models: HashMap<(Entity, PairSide), PointModel>,
}

impl PointModels {
    /// How many learning frames the point `(pair, side)` has had.
    #[must_use]
    pub fn learnt_frames(&self, pair: Entity, side: PairSide) -> usize {
        self.models.get(&(pair, side)).map_or(0, |m| m.frames)
    }
}

/// Learns each pair point's model over the first [`LEARN_SECONDS`] and,
/// after them, writes the refined point into
/// [`TrackedPoint::refined`](voltrack_core::TrackedPoint::refined) (see the
/// [module docs](self)).
pub fn refine_points(
    clock: Res<SequenceClock>,
    body: Option<Res<BodySize>>,
    clusters: Option<Res<SegmentClusters>>,
    mut models: ResMut<PointModels>,
    mut pairs: Query<(Entity, &mut PointPair, &PairOf)>,
    joints: Query<(Option<&SegmentPose>, Option<&ParentJoint>)>,
    poses: Query<&SegmentPose>,
) {
    let learning = clock.time_s <= LEARN_SECONDS;
    let agreement = body.map_or(0.0, |b| AGREEMENT * b.0);
    for (entity, mut pair, of) in &mut pairs {
        let carried = joints.get(of.0).ok().and_then(|(own, parent)| {
            let parent = match parent {
                Some(parent) => *poses.get(parent.0).ok()?,
                None => {
                    let trunk = clusters.as_ref()?.trunk_pose(of.0)?;
                    SegmentPose {
                        rotation: trunk.rotation_f32(),
                        translation: trunk.translation.as_vec3(),
                        ..SegmentPose::IDENTITY
                    }
                }
            };
            Some((*own?, parent))
        });
        for side in PairSide::BOTH {
            let point = pair.get_mut(side);
            point.refined = None;
            let Some((own, parent)) = carried else {
                continue;
            };
            let r = joint_rotation(&own, &parent);
            let in_parent = parent.rotation.inverse() * (point.current - parent.translation);
            if !(r.is_finite() && in_parent.is_finite()) {
                continue;
            }
            let model = models.models.entry((entity, side)).or_default();
            if learning {
                if !point.flagged {
                    model.learn(r, in_parent);
                }
                continue;
            }
            let Some(at) = model.predict(r) else {
                continue;
            };
            let modelled = parent.rotation * at + parent.translation;
            if modelled.distance(point.current) <= agreement {
                point.refined = Some(point.current.lerp(modelled, MODEL_SHARE));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Quat;
    use voltrack_core::{JointLocator, TrackedPoint};

    /// A model learnt on a point that follows a known function of the joint's
    /// rotation gives that function back inside the range it learnt, and
    /// nothing outside it.
    #[test]
    fn a_model_learns_a_quadratic_blend_and_does_not_extrapolate() {
        let truth =
            |r: Vec3| Vec3::new(0.1 + 0.02 * r.x - 0.01 * r.y * r.y, 0.3 * r.x * r.z, -0.05);
        let mut model = PointModel::default();
        for k in 0..60 {
            let t = k as f32 / 59.0;
            let r = Vec3::new(0.8 * t, 0.3 * (6.0 * t).sin(), 0.4 * (4.0 * t).cos());
            model.learn(r, truth(r));
        }
        let inside = Vec3::new(0.5, 0.1, 0.2);
        let got = model.predict(inside).unwrap();
        assert!(
            got.distance(truth(inside)) < 1e-4,
            "{got} against {}",
            truth(inside)
        );
        assert!(model.predict(Vec3::new(1.2, 0.0, 0.0)).is_none());
        assert!(PointModel::default().predict(inside).is_none());
    }

    /// Runs the system over a joint bending about z, the parent still, with
    /// the pair point at `tracked(t, bend)`; returns what was written on the
    /// last frame, against the model's truth `truth(bend)`.
    fn run(frames: usize, tracked: impl Fn(usize, f32) -> Vec3) -> (Option<Vec3>, Vec3) {
        let mut world = World::new();
        world.insert_resource(BodySize(1.75));
        world.init_resource::<PointModels>();
        let parent = world
            .spawn((JointLocator::new("shoulder", 0), SegmentPose::IDENTITY))
            .id();
        let joint = world
            .spawn((
                JointLocator::new("elbow", 1),
                SegmentPose::IDENTITY,
                ParentJoint(parent),
            ))
            .id();
        let pair = world.spawn((PointPair::default(), PairOf(joint))).id();
        let mut schedule = Schedule::default();
        schedule.add_systems(refine_points);
        let bend = |t: usize| 0.6 * (t as f32 * 0.15).sin().abs();
        for t in 0..frames {
            world.insert_resource(SequenceClock {
                frame: Some(t),
                time_s: t as f64 / 30.0,
                frames_loaded: t + 1,
                finished: false,
                frame_count_hint: None,
            });
            world.get_mut::<SegmentPose>(joint).unwrap().rotation = Quat::from_rotation_z(bend(t));
            world.get_mut::<PointPair>(pair).unwrap().a = TrackedPoint {
                current: tracked(t, bend(t)),
                ..TrackedPoint::default()
            };
            schedule.run(&mut world);
        }
        let refined = world.get::<PointPair>(pair).unwrap().a.refined;
        (refined, tracked(0, bend(frames - 1)))
    }

    #[test]
    fn after_learning_a_drifted_point_is_written_nearer_its_model() {
        // Skin beside the elbow: it follows the bend, and after the learning
        // seconds the tracked point drifts 10 mm along the limb.
        let skin = |bend: f32| Vec3::new(0.05 + 0.02 * bend, 0.01 * bend * bend, 0.03);
        let drift = |t: usize| {
            if t as f64 / 30.0 > LEARN_SECONDS {
                Vec3::new(0.01, 0.0, 0.0)
            } else {
                Vec3::ZERO
            }
        };
        let (refined, truth) = run(120, |t, bend| skin(bend) + drift(t));
        let written = refined.expect("a refined point after the learning seconds");
        let tracked = truth + Vec3::new(0.01, 0.0, 0.0);
        assert!(
            (written.distance(truth) - (1.0 - MODEL_SHARE) * tracked.distance(truth)).abs() < 1e-4,
            "{written} against the truth {truth}"
        );
    }

    #[test]
    fn while_learning_or_far_from_its_model_a_point_is_written_as_tracked() {
        let skin = |bend: f32| Vec3::new(0.05 + 0.02 * bend, 0.0, 0.03);
        assert_eq!(run(40, |_, bend| skin(bend)).0, None);
        // Thrown 50 mm off after learning: the model and the point disagree.
        let thrown = |t: usize, bend: f32| {
            skin(bend)
                + if t > 90 {
                    Vec3::new(0.05, 0.0, 0.0)
                } else {
                    Vec3::ZERO
                }
        };
        assert_eq!(run(120, thrown).0, None);
    }
}
