//! What no registration saw: how far a point may have drifted along the
//! motions its patch fits were blind to.
//!
//! A limb is nearly a cylinder: a patch on it cannot see sliding along it or
//! turning about it, and there each fit keeps its prediction, whose error
//! then stands. That error is not observed, but its size is: the fit
//! corrects the prediction where it can see, and the prediction erred about
//! as much where it could not. Each transfer's step is the length of that
//! correction, scaled by the fit's [`unseen`](super::IcpFit::unseen) share.
//!
//! The steps add up as lengths, not as a random walk: a prediction that lags
//! a moving limb errs the same way at every rebuild, and the corrections,
//! which lie in the directions the fit saw, say nothing of the sign of the
//! error where it was blind. (Summed as vectors, or as a random walk, the
//! estimate stayed at a few millimetres on a limb rebuilt every frame whose
//! points had slid 60 mm.)

/// A point's accumulated unseen steps since the calibration placed it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct UnseenDrift {
    /// The steps' summed lengths, mesh units.
    length: f32,
}

impl UnseenDrift {
    /// One step of `length` mesh units.
    #[must_use]
    pub fn step(length: f32) -> Self {
        Self {
            length: if length.is_finite() {
                length.max(0.0)
            } else {
                0.0
            },
        }
    }

    /// This drift, then `later`'s.
    #[must_use]
    pub fn then(self, later: Self) -> Self {
        Self {
            length: self.length + later.length,
        }
    }

    /// Where a fit that saw the share `seen` of the motion (0..1) took the
    /// point back to `reference`'s drift, and kept this one in the rest.
    #[must_use]
    pub fn towards(self, reference: Self, seen: f32) -> Self {
        let seen = if seen.is_finite() {
            seen.clamp(0.0, 1.0)
        } else {
            0.0
        };
        Self {
            length: self.length * (1.0 - seen) + reference.length * seen,
        }
    }

    /// How far the point may have drifted, mesh units.
    #[must_use]
    pub fn spread(&self) -> f32 {
        self.length
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn steps_add_up() {
        let mut drift = UnseenDrift::default();
        for _ in 0..100 {
            drift = drift.then(UnseenDrift::step(0.001));
        }
        assert!((drift.spread() - 0.1).abs() < 1e-5, "{}", drift.spread());
        // Nothing that is not a length counts.
        assert_eq!(UnseenDrift::step(f32::NAN).spread(), 0.0);
        assert_eq!(UnseenDrift::step(-1.0).spread(), 0.0);
    }

    #[test]
    fn a_fit_that_saw_everything_takes_the_point_back_to_its_reference() {
        let drifted = UnseenDrift::step(0.02);
        let reference = UnseenDrift::step(0.001);
        assert_eq!(drifted.towards(reference, 1.0), reference);
        assert_eq!(drifted.towards(reference, 0.0), drifted);
        let half = drifted.towards(reference, 0.5).spread();
        assert!((half - 0.0105).abs() < 1e-6, "{half}");
        assert_eq!(UnseenDrift::default().spread(), 0.0);
    }
}
