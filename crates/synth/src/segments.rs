//! Splitting a sequence into remeshing segments.

use crate::random::SeededRng;

/// How often the mesh is rebuilt.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Segmenting {
    /// Never: the source mesh itself is output (its topology never changes).
    Off,
    /// Every `K` frames.
    Fixed(usize),
    /// After a random number of frames in `min..=max`, drawn from the seed.
    Random {
        /// Shortest segment, frames.
        min: usize,
        /// Longest segment, frames.
        max: usize,
    },
}

impl Segmenting {
    /// Checks the lengths are at least one frame and the range is ordered.
    pub fn check(&self) -> Result<(), String> {
        match *self {
            Self::Fixed(0) => Err("the segment length must be at least 1 frame".into()),
            Self::Random { min, max } if min == 0 || max < min => Err(format!(
                "the segment range {min}..{max} must be at least 1 and ordered"
            )),
            _ => Ok(()),
        }
    }

    /// First frame of each segment of a `frames`-long sequence (always starts with 0).
    #[must_use]
    pub fn starts(&self, frames: usize, rng: &mut SeededRng) -> Vec<usize> {
        let mut starts = vec![0];
        let mut next = 0usize;
        loop {
            let length = match *self {
                Self::Off => return starts,
                Self::Fixed(k) => k.max(1),
                Self::Random { min, max } => rng.range_inclusive(min.max(1), max.max(1)),
            };
            next += length;
            if next >= frames {
                return starts;
            }
            starts.push(next);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fixed_and_random_segments_cover_the_sequence() {
        let mut rng = SeededRng::new(1);
        assert_eq!(Segmenting::Fixed(4).starts(10, &mut rng), [0, 4, 8]);
        assert_eq!(Segmenting::Off.starts(10, &mut rng), [0]);
        let starts = Segmenting::Random { min: 3, max: 5 }.starts(100, &mut rng);
        assert!(starts.windows(2).all(|w| (3..=5).contains(&(w[1] - w[0]))));
        assert!(100 - starts.last().unwrap() <= 5);
        assert!(Segmenting::Random { min: 5, max: 3 }.check().is_err());
        assert!(Segmenting::Fixed(0).check().is_err());
    }
}
