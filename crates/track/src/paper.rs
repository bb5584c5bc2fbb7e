//! The published method: constant-acceleration prediction, midpoint joints.
//!
//! For every tracked point, with c(t) the snapped position at frame t:
//!
//! - frame 0: v = 0, a = 0, so p(1) = c(0);
//! - frame 1: v(1) = c(1) − c(0), a(1) = 0;
//! - frame t ≥ 2: v(t) = c(t) − c(t−1), a(t) = v(t) − v(t−1);
//! - every frame: p(t+1) = c(t) + v(t) + a(t)/2.
//!
//! The joint is the pair's midpoint (A + B)/2, component by component (the
//! paper's equation 4 repeats x for all three components: a typo).

use bevy_ecs::prelude::*;
use voltrack_core::{
    JointLocator, JointPairs, Pipeline, PointPair, SequenceClock, TrackPlugin, TrackSystems,
    TrackedPoint,
};

/// Frame number within the run: 0 for the first frame loaded.
fn run_frame(clock: &SequenceClock) -> usize {
    clock.frames_loaded.saturating_sub(1)
}

/// Updates one point's finite differences and its prediction, as the paper does.
/// `t` is the frame's position in the run (0 for the first frame).
pub fn paper_kinematics(point: &mut TrackedPoint, t: usize) {
    match t {
        0 => {
            point.velocity = glam::Vec3::ZERO;
            point.previous_velocity = glam::Vec3::ZERO;
        }
        1 => {
            point.velocity = point.current - point.previous;
            // a(1) = 0: the previous velocity is taken equal to v(1).
            point.previous_velocity = point.velocity;
        }
        _ => {
            point.previous_velocity = point.velocity;
            point.velocity = point.current - point.previous;
        }
    }
    point.projected = point.current + point.velocity + point.acceleration() * 0.5;
}

/// The paper's Project stage: [`paper_kinematics`] on both points of every pair.
pub fn project_constant_acceleration(clock: Res<SequenceClock>, mut pairs: Query<&mut PointPair>) {
    let t = run_frame(&clock);
    for mut pair in &mut pairs {
        paper_kinematics(&mut pair.a, t);
        paper_kinematics(&mut pair.b, t);
    }
}

/// The Centroid stage: each joint is the mean of its pairs' midpoints
/// (with one pair, exactly (A + B)/2).
pub fn centroid_of_midpoints(
    mut joints: Query<(&mut JointLocator, &JointPairs)>,
    pairs: Query<&PointPair>,
) {
    for (mut joint, members) in &mut joints {
        let mut sum = glam::Vec3::ZERO;
        let mut count = 0u32;
        for pair in members.pairs().iter().filter_map(|&e| pairs.get(e).ok()) {
            sum += pair.midpoint();
            count += 1;
        }
        if count > 0 {
            joint.position = sum / count as f32;
        }
    }
}

/// The published method's Project stage ([`project_constant_acceleration`]).
#[derive(Debug, Default, Clone, Copy)]
pub struct PaperProjectionPlugin;

impl TrackPlugin for PaperProjectionPlugin {
    fn build(&self, pipeline: &mut Pipeline) {
        pipeline.add_systems(project_constant_acceleration.in_set(TrackSystems::Project));
    }
}

/// The Centroid stage ([`centroid_of_midpoints`]).
#[derive(Debug, Default, Clone, Copy)]
pub struct MidpointCentroidPlugin;

impl TrackPlugin for MidpointCentroidPlugin {
    fn build(&self, pipeline: &mut Pipeline) {
        pipeline.add_systems(centroid_of_midpoints.in_set(TrackSystems::Centroid));
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    fn step(point: &mut TrackedPoint, c: Vec3, t: usize) {
        point.previous = if t == 0 { c } else { point.current };
        point.current = c;
        paper_kinematics(point, t);
    }

    #[test]
    fn follows_the_published_recurrence() {
        let mut p = TrackedPoint::default();
        step(&mut p, Vec3::new(0.0, 0.0, 0.0), 0);
        assert_eq!(p.projected, Vec3::ZERO);
        step(&mut p, Vec3::new(1.0, 0.0, 0.0), 1);
        // v1 = 1, a1 = 0: p2 = 1 + 1.
        assert_eq!(p.projected, Vec3::new(2.0, 0.0, 0.0));
        step(&mut p, Vec3::new(3.0, 0.0, 0.0), 2);
        // v2 = 2, a2 = 1: p3 = 3 + 2 + 0.5.
        assert_eq!(p.velocity, Vec3::new(2.0, 0.0, 0.0));
        assert_eq!(p.acceleration(), Vec3::new(1.0, 0.0, 0.0));
        assert_eq!(p.projected, Vec3::new(5.5, 0.0, 0.0));
        step(&mut p, Vec3::new(5.0, 1.0, 0.0), 3);
        // v3 = (2, 1), a3 = (0, 1): p4 = (5, 1) + (2, 1) + (0, 0.5).
        assert_eq!(p.projected, Vec3::new(7.0, 2.5, 0.0));
    }
}
