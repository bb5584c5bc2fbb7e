//! What no registration saw: how far a point may have drifted along the
//! motions its patch fits were blind to.
//!
//! A limb is nearly a cylinder: a patch on it cannot see sliding along it or
//! turning about it, and there each fit keeps its prediction, whose error
//! then stands. That error is not observed, but its size is: the fits
//! correct the prediction where they can see, and the prediction erred about
//! as much where they could not. Each transfer's step is the length of that
//! correction, scaled by the patch's [`unseen`](super::IcpFit::unseen) share.
//!
//! How steps add up depends on where the prediction came from. Predicted
//! from the patch's own per-vertex motion over the old segment, each
//! rebuild's error is its own, and the steps add as a random walk. Predicted
//! from the last transfer's motion (a rebuild every frame), the error where
//! the fit was blind is carried into the next prediction and repeats: those
//! steps add up as lengths. (Summed as a random walk there, the estimate
//! stayed at a few millimetres on a limb rebuilt every frame whose points had
//! slid 60 mm; summed as lengths everywhere, it flagged three quarters of
//! the frames of takes rebuilt every five frames whose points were within
//! 10 mm.)

/// A point's accumulated unseen steps since the calibration placed it.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct UnseenDrift {
    /// Summed lengths of the steps that repeat, mesh units.
    repeated: f32,
    /// Summed squared lengths of the independent ones.
    independent: f32,
}

impl UnseenDrift {
    /// One step of `length` mesh units; `repeats` when its error is carried
    /// into the next prediction.
    #[must_use]
    pub fn step(length: f32, repeats: bool) -> Self {
        let length = if length.is_finite() {
            length.max(0.0)
        } else {
            0.0
        };
        if repeats {
            Self {
                repeated: length,
                independent: 0.0,
            }
        } else {
            Self {
                repeated: 0.0,
                independent: length * length,
            }
        }
    }

    /// This drift, then `later`'s.
    #[must_use]
    pub fn then(self, later: Self) -> Self {
        Self {
            repeated: self.repeated + later.repeated,
            independent: self.independent + later.independent,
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
            repeated: self.repeated * (1.0 - seen) + reference.repeated * seen,
            independent: self.independent * (1.0 - seen) + reference.independent * seen,
        }
    }

    /// How far the point may have drifted, mesh units.
    #[must_use]
    pub fn spread(&self) -> f32 {
        self.repeated + self.independent.max(0.0).sqrt()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeated_steps_add_up_and_independent_ones_walk() {
        let (mut repeated, mut independent) = (UnseenDrift::default(), UnseenDrift::default());
        for _ in 0..100 {
            repeated = repeated.then(UnseenDrift::step(0.001, true));
            independent = independent.then(UnseenDrift::step(0.001, false));
        }
        assert!(
            (repeated.spread() - 0.1).abs() < 1e-5,
            "{}",
            repeated.spread()
        );
        assert!(
            (independent.spread() - 0.01).abs() < 1e-5,
            "{}",
            independent.spread()
        );
        // Nothing that is not a length counts.
        assert_eq!(UnseenDrift::step(f32::NAN, true).spread(), 0.0);
        assert_eq!(UnseenDrift::step(-1.0, false).spread(), 0.0);
    }

    #[test]
    fn a_fit_that_saw_everything_takes_the_point_back_to_its_reference() {
        let drifted = UnseenDrift::step(0.02, true);
        let reference = UnseenDrift::step(0.001, true);
        assert_eq!(drifted.towards(reference, 1.0), reference);
        assert_eq!(drifted.towards(reference, 0.0), drifted);
        let half = drifted.towards(reference, 0.5).spread();
        assert!((half - 0.0105).abs() < 1e-6, "{half}");
        assert_eq!(UnseenDrift::default().spread(), 0.0);
    }
}
