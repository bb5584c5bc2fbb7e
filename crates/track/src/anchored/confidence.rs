//! Turning a transfer's figures into a confidence in 0..1.
//!
//! Each signal is divided by a tolerance relative to body size and mapped by
//! 0.5^(x²): 1 when the signal is nil, 0.5 at the tolerance, near 0 beyond
//! twice it. The confidence is the worst signal's: one bad sign is enough.
//!
//! The drift confidence ([`drift_confidence`]) is kept apart from it: it is
//! written out and flags (the worse of the two is reported), but the
//! tracker does not weigh the point by it. Weighed by it, a point's pair
//! gave way to the segment poses, which drift along limbs too, and
//! CesiumMan's joints (rebuilt every 5 frames, 1 mm noise) went from 7.95 to
//! 10.36 mm.

use super::transfer::Transferred;

/// Tolerances of the confidence signals, mesh units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConfidenceScale {
    /// Distance from a carried point to the new surface that halves confidence.
    pub snap_distance: f32,
    /// RMS registration residual that halves confidence.
    pub residual: f32,
    /// Unseen drift (see [`Transferred::unseen`]) that halves confidence.
    pub unseen_drift: f32,
}

impl ConfidenceScale {
    /// For a body whose largest extent is `body_size` (7 mm, 3.5 mm and
    /// 10.5 mm at 1.75 m).
    #[must_use]
    pub fn for_body(body_size: f32) -> Self {
        Self {
            snap_distance: 0.004 * body_size,
            residual: 0.002 * body_size,
            unseen_drift: UNSEEN_TOLERANCE * body_size,
        }
    }
}

/// Unseen drift that halves a point's drift confidence, relative to body
/// size: about a centimetre on an adult, where a point's place along its
/// limb starts to matter to its joint.
const UNSEEN_TOLERANCE: f32 = 0.006;

/// Confidence that a carried point has not drifted where its registrations
/// were blind: its [`UnseenDrift`](super::UnseenDrift) spread against its tolerance.
#[must_use]
pub fn drift_confidence(t: &Transferred, scale: &ConfidenceScale) -> f32 {
    falloff(t.unseen.spread() / scale.unseen_drift)
}

/// 0.5^(x²), for x a signal over its tolerance.
#[must_use]
pub fn falloff(ratio: f32) -> f32 {
    if ratio.is_finite() {
        0.5f32.powf(ratio * ratio)
    } else {
        0.0
    }
}

/// Confidence of a carried point: snap distance, registration residual,
/// inlier share and normal agreement, the worst of them.
#[must_use]
pub fn transfer_confidence(t: &Transferred, scale: &ConfidenceScale) -> f32 {
    let snap = falloff(t.snap_distance / scale.snap_distance);
    let residual = falloff(t.fit.residual / scale.residual);
    // Half the patch matching is normal; under a fifth, the fit saw little.
    let inliers = ((t.fit.inlier_share - 0.2) / 0.3).clamp(0.0, 1.0);
    let normal = ((t.normal_cos - 0.2) / 0.5).clamp(0.0, 1.0);
    snap.min(residual).min(inliers).min(normal)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn falloff_is_one_half_at_the_tolerance() {
        assert_eq!(falloff(0.0), 1.0);
        assert!((falloff(1.0) - 0.5).abs() < 1e-6);
        assert!(falloff(3.0) < 0.01);
        assert_eq!(falloff(f32::INFINITY), 0.0);
        assert_eq!(falloff(f32::NAN), 0.0);
    }
}
