//! Telling a torn anchor triangle from a noisy one.
//!
//! Within a topology segment a point rides its triangle, unless the
//! triangle tears: one that bridged two body parts at a contact stretches
//! as they separate, and a point on it rides neither, so it is carried
//! afresh. But a reconstruction's vertices also jitter from frame to frame,
//! and a point carried afresh for nothing takes a registration's error
//! instead of riding exactly. With 2 mm of vertex noise an edge's length
//! changes by about 4 mm (one standard deviation), so a fixed 9 mm test
//! took one anchor in twelve for torn on every frame.
//!
//! So the test's least change follows the sequence's own jitter: the
//! median frame-to-frame change of the anchor triangles' edges
//! ([`EdgeJitter`]), times [`TEAR_JITTERS`] (about four standard
//! deviations of noise), and never below [`TEAR_MIN_CHANGE`] of body size.
//! Skin moving under a triangle changes its edges smoothly, by a fraction
//! of that in a frame; a tear is a change that stays.

use std::collections::HashMap;

use bevy_ecs::prelude::Entity;
use voltrack_core::{PairSide, SurfaceLocation};

/// How far an anchor triangle may stretch (an edge's length over its
/// length when anchored, either way) before the point is carried afresh:
/// a triangle that bridges two body parts at a contact tears apart as they
/// separate, and a point on it would ride neither.
pub const MAX_STRETCH: f32 = 1.35;

/// The least change of an edge that can be a tear, as a share of the body
/// size (about 9 mm on an adult), whatever the jitter.
pub const TEAR_MIN_CHANGE: f32 = 0.005;

/// The least change of an edge that can be a tear, in multiples of the
/// median frame-to-frame change of the anchor triangles' edges. For
/// Gaussian vertex noise the median is 0.67 of a standard deviation, so
/// this is four of them: one edge in 16,000 passes for torn a frame.
pub const TEAR_JITTERS: f32 = 6.0;

/// How fast the jitter estimate follows each frame's median.
const JITTER_RATE: f32 = 0.1;

/// Whether an anchor triangle tore: some edge changed by more than
/// [`MAX_STRETCH`] times its anchored length, either way, and by more than
/// `min_change` (mesh units). The absolute part keeps vertex noise on small
/// triangles from passing for a tear.
#[must_use]
pub fn torn(now: &[f32; 3], then: &[f32; 3], min_change: f32) -> bool {
    now.iter().zip(then).any(|(&a, &b)| {
        let change = (a - b).abs();
        change > min_change && (a.min(b) <= 0.0 || a.max(b) > MAX_STRETCH * a.min(b))
    })
}

/// The sequence's frame-to-frame edge jitter, from the anchor triangles'
/// edges on frames that keep the topology.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct EdgeJitter {
    /// Each point's anchor triangle and its edge lengths on the last frame.
    last: HashMap<(Entity, PairSide), (u32, [f32; 3])>,
    /// Running estimate of the median change of an edge in a frame, mesh
    /// units; `None` before any frame has shown one.
    level: Option<f32>,
    /// This frame's changes, gathered by [`Self::observe`].
    changes: Vec<f32>,
}

impl EdgeJitter {
    /// The least edge change that counts as a tear on a body of
    /// `body_size`: [`TEAR_MIN_CHANGE`] of it, or [`TEAR_JITTERS`] times the
    /// jitter when that is larger.
    #[must_use]
    pub fn tear_change(&self, body_size: f32) -> f32 {
        let floor = TEAR_MIN_CHANGE * body_size;
        self.level.map_or(floor, |j| floor.max(TEAR_JITTERS * j))
    }

    /// The running estimate of the median edge change a frame, if any.
    #[must_use]
    pub fn level(&self) -> Option<f32> {
        self.level
    }

    /// The vertex noise this jitter implies: a standard deviation per
    /// coordinate, mesh units, for independent Gaussian noise on every
    /// frame (an edge's length then changes by 2σ a frame, whose median
    /// size is 1.35σ). `None` before any frame has shown a change.
    #[must_use]
    pub fn noise_sigma(&self) -> Option<f32> {
        self.level.map(|j| j / 1.349)
    }

    /// Notes a point's anchor triangle and its edges on this frame; where
    /// it had the same triangle on the last frame, how much they changed.
    pub fn observe(&mut self, key: (Entity, PairSide), at: SurfaceLocation, edges: [f32; 3]) {
        if let Some((triangle, before)) = self.last.insert(key, (at.triangle, edges))
            && triangle == at.triangle
        {
            self.changes
                .extend(edges.iter().zip(&before).map(|(a, b)| (a - b).abs()));
        }
    }

    /// Forgets every point's last triangle (the mesh was rebuilt).
    pub fn forget_all(&mut self) {
        self.last.clear();
    }

    /// Folds this frame's changes into the estimate.
    pub fn end_frame(&mut self) {
        let mut changes = std::mem::take(&mut self.changes);
        if !changes.is_empty() {
            let mid = changes.len() / 2;
            let (_, &mut median, _) = changes.select_nth_unstable_by(mid, f32::total_cmp);
            if median.is_finite() {
                self.level = Some(match self.level {
                    Some(level) => level + JITTER_RATE * (median - level),
                    None => median,
                });
            }
        }
        changes.clear();
        self.changes = changes;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn key(n: u32) -> (Entity, PairSide) {
        (Entity::from_raw_u32(n).unwrap(), PairSide::A)
    }

    fn at(triangle: u32) -> SurfaceLocation {
        SurfaceLocation {
            triangle,
            barycentric: glam::Vec3::splat(1.0 / 3.0),
        }
    }

    /// Frames of `points` anchors whose edges (5 mm) jitter by `noise`
    /// (a deterministic ± pattern) on a 1.75 m body: the tear change found.
    fn settle(noise: f32, points: u32) -> f32 {
        let mut jitter = EdgeJitter::default();
        for frame in 0..40u32 {
            for p in 0..points {
                let sign = if (frame + p) % 2 == 0 { 1.0 } else { -1.0 };
                let e = 0.005 + sign * noise;
                jitter.observe(key(p), at(p), [e, e, e]);
            }
            jitter.end_frame();
        }
        jitter.tear_change(1.75)
    }

    #[test]
    fn without_jitter_the_least_tear_is_the_body_share() {
        assert_eq!(EdgeJitter::default().tear_change(1.75), 0.005 * 1.75);
        assert_eq!(settle(0.0, 10), 0.005 * 1.75);
    }

    #[test]
    fn a_noisy_sequence_needs_a_larger_change_to_tear() {
        // Edges swinging ±1.5 mm change by 3 mm a frame: 18 mm to tear.
        let change = settle(0.0015, 10);
        assert!((change - TEAR_JITTERS * 0.003).abs() < 1e-5, "{change}");
        // And a change that noisy edges make often is no tear...
        assert!(!torn(&[0.005 + 0.012; 3], &[0.005; 3], change));
        // ...while one that a contact letting go makes is.
        assert!(torn(&[0.005 + 0.03; 3], &[0.005; 3], change));
    }

    #[test]
    fn a_point_carried_to_another_triangle_is_not_compared_across() {
        let mut jitter = EdgeJitter::default();
        jitter.observe(key(0), at(1), [0.005; 3]);
        // A different triangle with much longer edges: not a change.
        jitter.observe(key(0), at(2), [0.05; 3]);
        jitter.end_frame();
        assert_eq!(jitter.level(), None);
        jitter.forget_all();
        jitter.observe(key(0), at(2), [0.05; 3]);
        jitter.end_frame();
        assert_eq!(jitter.level(), None);
    }
}
