//! Summary statistics of an error series: RMSE, median, 95th percentile, maximum and error growth.

use serde::Serialize;

/// The error-growth ratio divides by the first-window mean, but never by less than this: the tracker is
/// calibrated on the first frames, so their error can be near zero, and a ratio against a few micrometres
/// would be huge and say nothing. Errors below a millimetre are under the mesh resolution anyway.
pub const GROWTH_FLOOR_MM: f64 = 1.0;

/// The second growth floor: twice the noise level, at least [`GROWTH_FLOOR_MM`]. With noise σ the
/// first frames' error is of the order of σ whatever the tracker does, so a ratio against less than
/// that rewards noise, not tracking.
///
/// ```
/// assert_eq!(voltrack_eval::noise_growth_floor_mm(0.0), 1.0);
/// assert_eq!(voltrack_eval::noise_growth_floor_mm(2.0), 4.0);
/// ```
pub fn noise_growth_floor_mm(noise_sigma_mm: f64) -> f64 {
    (2.0 * noise_sigma_mm).max(GROWTH_FLOOR_MM)
}

/// Number of frames in each growth window: 10 % of `n_frames`, rounded up, at least one.
pub fn growth_window_frames(n_frames: usize) -> usize {
    n_frames.div_ceil(10).max(1)
}

/// Mean error of the last window divided by the mean of the first, the latter floored at
/// [`GROWTH_FLOOR_MM`]. 1 means no growth; a zero-error result scores 0.
pub fn growth_ratio(first_window_mean_mm: f64, last_window_mean_mm: f64) -> f64 {
    last_window_mean_mm / first_window_mean_mm.max(GROWTH_FLOOR_MM)
}

/// The `p`-th percentile (0..=100) of ascending `sorted` values, interpolating linearly between the two
/// closest ranks (the usual "type 7" definition: the 0th is the minimum, the 100th the maximum).
/// `None` for an empty slice or a `p` outside 0..=100.
pub fn percentile(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() || !(0.0..=100.0).contains(&p) {
        return None;
    }
    let rank = p / 100.0 * (sorted.len() - 1) as f64;
    let lower = rank.floor() as usize;
    let upper = rank.ceil() as usize;
    let low = *sorted.get(lower)?;
    let high = *sorted.get(upper)?;
    Some(low + (high - low) * (rank - lower as f64))
}

/// Summary of one error series (one joint or all joints, joint centres or surface points).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ErrorStats {
    /// Number of error values summarised.
    pub count: usize,
    /// Root mean square error, mm.
    pub rmse_mm: f64,
    /// Mean error, mm.
    pub mean_mm: f64,
    /// Median error, mm.
    pub median_mm: f64,
    /// 95th percentile of the error, mm.
    pub p95_mm: f64,
    /// Largest error, mm.
    pub max_mm: f64,
    /// Mean error over the first 10 % of frames, mm.
    pub first_window_mean_mm: f64,
    /// Mean error over the last 10 % of frames, mm.
    pub last_window_mean_mm: f64,
    /// [`growth_ratio`] of the two window means.
    pub growth_ratio: f64,
}

impl ErrorStats {
    /// The growth ratio with the first-window mean floored at `floor_mm` instead of
    /// [`GROWTH_FLOOR_MM`] (never below it); see [`noise_growth_floor_mm`].
    pub fn growth_ratio_floored(&self, floor_mm: f64) -> f64 {
        growth_ratio(
            self.first_window_mean_mm.max(floor_mm),
            self.last_window_mean_mm,
        )
    }

    /// Summarises `values_mm`, laid out frame by frame with `per_frame` values in each frame (so the
    /// growth windows cover whole frames). `None` if there are no values or the length is not a whole
    /// number of frames.
    pub fn from_frames(values_mm: &[f64], per_frame: usize) -> Option<Self> {
        if values_mm.is_empty() || per_frame == 0 || !values_mm.len().is_multiple_of(per_frame) {
            return None;
        }
        let n_frames = values_mm.len() / per_frame;
        let count = values_mm.len();
        let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
        let mut sorted = values_mm.to_vec();
        sorted.sort_by(f64::total_cmp);
        let window = growth_window_frames(n_frames) * per_frame;
        let first_window_mean_mm = mean(values_mm.get(..window)?);
        let last_window_mean_mm = mean(values_mm.get(count - window..)?);
        Some(Self {
            count,
            rmse_mm: (values_mm.iter().map(|v| v * v).sum::<f64>() / count as f64).sqrt(),
            mean_mm: mean(values_mm),
            median_mm: percentile(&sorted, 50.0)?,
            p95_mm: percentile(&sorted, 95.0)?,
            max_mm: *sorted.last()?,
            first_window_mean_mm,
            last_window_mean_mm,
            growth_ratio: growth_ratio(first_window_mean_mm, last_window_mean_mm),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even_lists() {
        assert_eq!(percentile(&[1.0, 2.0, 3.0, 4.0, 5.0], 50.0), Some(3.0));
        assert_eq!(percentile(&[1.0, 2.0, 3.0, 4.0], 50.0), Some(2.5));
        assert_eq!(percentile(&[7.0], 50.0), Some(7.0));
    }

    #[test]
    fn percentile_interpolates_between_ranks() {
        let values: Vec<f64> = (1..=100).map(f64::from).collect();
        let p95 = percentile(&values, 95.0).unwrap();
        assert!((p95 - 95.05).abs() < 1e-12, "{p95}");
        assert_eq!(percentile(&values, 0.0), Some(1.0));
        assert_eq!(percentile(&values, 100.0), Some(100.0));
        // 11 values: the 95th percentile sits halfway between the 10th and 11th.
        let eleven: Vec<f64> = (0..=10).map(|v| f64::from(v) * 10.0).collect();
        assert!((percentile(&eleven, 95.0).unwrap() - 95.0).abs() < 1e-12);
    }

    #[test]
    fn percentile_rejects_empty_and_out_of_range() {
        assert_eq!(percentile(&[], 50.0), None);
        assert_eq!(percentile(&[1.0], 101.0), None);
        assert_eq!(percentile(&[1.0], -1.0), None);
    }

    #[test]
    fn stats_of_a_known_list() {
        // Frame-major, two values per frame, 5 frames; growth window is one frame.
        let values = [3.0, 4.0, 1.0, 2.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0];
        let s = ErrorStats::from_frames(&values, 2).unwrap();
        assert_eq!(s.count, 10);
        assert_eq!(s.max_mm, 10.0);
        assert_eq!(s.median_mm, 5.5);
        assert!((s.mean_mm - 5.5).abs() < 1e-12);
        assert!((s.rmse_mm - (385.0f64 / 10.0).sqrt()).abs() < 1e-12);
        assert!((s.p95_mm - 9.55).abs() < 1e-12);
        assert_eq!(s.first_window_mean_mm, 3.5);
        assert_eq!(s.last_window_mean_mm, 9.5);
        assert!((s.growth_ratio - 9.5 / 3.5).abs() < 1e-12);
    }

    #[test]
    fn growth_ratio_of_linear_growth() {
        // error = 1 + frame mm over 100 frames: first 10 frames mean 5.5, last 10 mean 95.5.
        let values: Vec<f64> = (0..100).map(|f| 1.0 + f64::from(f)).collect();
        let s = ErrorStats::from_frames(&values, 1).unwrap();
        assert_eq!(s.first_window_mean_mm, 5.5);
        assert_eq!(s.last_window_mean_mm, 95.5);
        assert!((s.growth_ratio - 95.5 / 5.5).abs() < 1e-12);
    }

    #[test]
    fn growth_ratio_floors_a_tiny_first_window() {
        assert_eq!(growth_ratio(0.0, 4.0), 4.0);
        assert_eq!(growth_ratio(0.25, 4.0), 4.0);
        assert_eq!(growth_ratio(2.0, 4.0), 2.0);
        assert_eq!(growth_ratio(0.0, 0.0), 0.0);
    }

    #[test]
    fn noise_floor_replaces_a_first_window_below_twice_the_noise() {
        let values: Vec<f64> = (0..10).map(|f| if f == 0 { 1.5 } else { 6.0 }).collect();
        let s = ErrorStats::from_frames(&values, 1).unwrap();
        assert_eq!(s.growth_ratio, 4.0);
        assert_eq!(s.growth_ratio_floored(noise_growth_floor_mm(0.0)), 4.0);
        assert_eq!(s.growth_ratio_floored(noise_growth_floor_mm(1.0)), 3.0);
        assert_eq!(s.growth_ratio_floored(noise_growth_floor_mm(0.5)), 4.0);
        assert_eq!(noise_growth_floor_mm(0.25), GROWTH_FLOOR_MM);
    }

    #[test]
    fn window_is_ten_percent_rounded_up() {
        assert_eq!(growth_window_frames(270), 27);
        assert_eq!(growth_window_frames(271), 28);
        assert_eq!(growth_window_frames(5), 1);
        assert_eq!(growth_window_frames(0), 1);
    }

    #[test]
    fn stats_reject_empty_or_ragged_input() {
        assert_eq!(ErrorStats::from_frames(&[], 1), None);
        assert_eq!(ErrorStats::from_frames(&[1.0, 2.0, 3.0], 2), None);
        assert_eq!(ErrorStats::from_frames(&[1.0], 0), None);
    }

    proptest::proptest! {
        #[test]
        fn order_of_statistics(values in proptest::collection::vec(0.0f64..1000.0, 1..200)) {
            let s = ErrorStats::from_frames(&values, 1).unwrap();
            let min = values.iter().copied().fold(f64::INFINITY, f64::min);
            proptest::prop_assert!(min <= s.median_mm + 1e-9);
            proptest::prop_assert!(s.median_mm <= s.p95_mm + 1e-9);
            proptest::prop_assert!(s.p95_mm <= s.max_mm + 1e-9);
            proptest::prop_assert!(s.mean_mm <= s.rmse_mm + 1e-9);
            proptest::prop_assert!(s.rmse_mm <= s.max_mm + 1e-9);
        }
    }
}
