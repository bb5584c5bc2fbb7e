//! Zero-lag low-pass Butterworth filter, as biomechanics uses it.
//!
//! A second-order Butterworth section runs forward, then backward over the
//! result: the phase shifts cancel (zero lag) and the magnitudes multiply, so
//! the pair is a fourth-order zero-lag filter. Passing twice would put the
//! −3 dB point below the requested cutoff; the section's cutoff is raised by
//! Winter's correction `1 / (√2 − 1)^(1/4)` so the *combined* response is
//! −3 dB (gain 1/√2) exactly at `cutoff_hz`:
//!
//! `|H(f)| = 1 / (1 + (tan(π f / fs) / tan(π fc' / fs))⁴)`, with `fc'` the corrected cutoff.
//!
//! The ends are padded with the signal's odd reflection (`2·x₀ − x[k]`) and the
//! section starts in its steady state for the first padded value, so a ramp or
//! an offset passes through without start-up transients.
//!
//! ```
//! use voltrack_export::butterworth::low_pass;
//! let fs = 100.0;
//! let x: Vec<f64> = (0..400).map(|i| (i as f64 * 0.01 * std::f64::consts::TAU).sin()).collect();
//! let y = low_pass(&x, fs, 10.0).unwrap();
//! // 1 Hz passes (gain ≈ 1, no lag):
//! assert!((y[200] - x[200]).abs() < 1e-3);
//! ```

/// The cutoff cannot be used at this sampling rate.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("cutoff {cutoff_hz} Hz must be above 0 and below half the sampling rate ({rate_hz} Hz)")]
pub struct CutoffError {
    /// The requested cutoff.
    pub cutoff_hz: f64,
    /// The sampling rate.
    pub rate_hz: f64,
}

/// Coefficients of one second-order low-pass section.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Section {
    b: [f64; 3],
    a: [f64; 2],
}

/// Winter's correction for two passes of a second-order section: `(√2 − 1)^(1/4)`.
fn pass_correction() -> f64 {
    (2f64.sqrt() - 1.0).powf(0.25)
}

impl Section {
    fn new(rate_hz: f64, cutoff_hz: f64) -> Result<Self, CutoffError> {
        if !(cutoff_hz > 0.0 && cutoff_hz < rate_hz / 2.0 && rate_hz.is_finite()) {
            return Err(CutoffError { cutoff_hz, rate_hz });
        }
        // Prewarped, corrected analog cutoff (bilinear transform).
        let k = (std::f64::consts::PI * cutoff_hz / rate_hz).tan() / pass_correction();
        let sqrt2 = 2f64.sqrt();
        let norm = 1.0 / (1.0 + sqrt2 * k + k * k);
        let b0 = k * k * norm;
        Ok(Self {
            b: [b0, 2.0 * b0, b0],
            a: [2.0 * (k * k - 1.0) * norm, (1.0 - sqrt2 * k + k * k) * norm],
        })
    }

    /// One causal pass over `x`, in place (no copy of a long take's series),
    /// starting as if the input had always been `x[0]`.
    fn run_in_place(&self, x: &mut [f64]) {
        let Some(&first) = x.first() else {
            return;
        };
        let (mut x1, mut x2, mut y1, mut y2) = (first, first, first, first);
        for v in x.iter_mut() {
            let x0 = *v;
            let y0 =
                self.b[0] * x0 + self.b[1] * x1 + self.b[2] * x2 - self.a[0] * y1 - self.a[1] * y2;
            (x2, x1, y2, y1) = (x1, x0, y1, y0);
            *v = y0;
        }
    }
}

/// Gain of the whole forward-backward filter at `frequency_hz`.
#[must_use]
pub fn gain(frequency_hz: f64, rate_hz: f64, cutoff_hz: f64) -> f64 {
    let pi = std::f64::consts::PI;
    let k = (pi * cutoff_hz / rate_hz).tan() / pass_correction();
    let r = (pi * frequency_hz / rate_hz).tan() / k;
    1.0 / (1.0 + r.powi(4))
}

/// `x` sampled at `rate_hz`, low-passed at `cutoff_hz` with zero lag.
pub fn low_pass(x: &[f64], rate_hz: f64, cutoff_hz: f64) -> Result<Vec<f64>, CutoffError> {
    let section = Section::new(rate_hz, cutoff_hz)?;
    let n = x.len();
    if n < 2 {
        return Ok(x.to_vec());
    }
    // About three periods of the cutoff, as far as the signal allows.
    let pad = ((3.0 * rate_hz / cutoff_hz).ceil() as usize).clamp(1, n - 1);
    let mut padded = Vec::with_capacity(n + 2 * pad);
    padded.extend((1..=pad).rev().map(|k| 2.0 * x[0] - x[k]));
    padded.extend_from_slice(x);
    padded.extend((1..=pad).map(|k| 2.0 * x[n - 1] - x[n - 1 - k]));
    section.run_in_place(&mut padded);
    padded.reverse();
    section.run_in_place(&mut padded);
    padded.reverse();
    padded.truncate(pad + n);
    padded.drain(..pad);
    Ok(padded)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::TAU;

    /// Amplitude and phase (radians) of `y` at `f` by least squares on sin and cos.
    fn fit(y: &[f64], f: f64, fs: f64, range: std::ops::Range<usize>) -> (f64, f64) {
        let (mut ss, mut sc, mut cc, mut ys, mut yc) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for i in range {
            let (s, c) = (TAU * f * i as f64 / fs).sin_cos();
            ss += s * s;
            sc += s * c;
            cc += c * c;
            ys += y[i] * s;
            yc += y[i] * c;
        }
        let det = ss * cc - sc * sc;
        let a = (ys * cc - yc * sc) / det;
        let b = (yc * ss - ys * sc) / det;
        (a.hypot(b), b.atan2(a))
    }

    #[test]
    fn a_sine_at_the_cutoff_is_halved_in_power_with_zero_phase() {
        let (fs, fc) = (100.0, 6.0);
        let x: Vec<f64> = (0..2000)
            .map(|i| (TAU * fc * i as f64 / fs).sin())
            .collect();
        let y = low_pass(&x, fs, fc).unwrap();
        let (amplitude, phase) = fit(&y, fc, fs, 200..1800);
        assert!((amplitude - 0.5f64.sqrt()).abs() < 1e-3, "gain {amplitude}");
        assert!(phase.abs() < 1e-3, "phase {phase} rad");
        assert!((gain(fc, fs, fc) - 0.5f64.sqrt()).abs() < 1e-12);
    }

    #[test]
    fn the_response_follows_the_analytic_gain_without_lag() {
        let fs = 100.0;
        let fc = 8.0;
        for f in [1.0, 4.0, 8.0, 12.0, 20.0] {
            let x: Vec<f64> = (0..3000)
                .map(|i| (TAU * f * i as f64 / fs + 0.3).sin())
                .collect();
            let y = low_pass(&x, fs, fc).unwrap();
            let (ax, px) = fit(&x, f, fs, 300..2700);
            let (ay, py) = fit(&y, f, fs, 300..2700);
            let expected = gain(f, fs, fc);
            assert!(
                (ay / ax - expected).abs() < 2e-3,
                "{f} Hz: {} vs {expected}",
                ay / ax
            );
            if expected > 0.05 {
                assert!((py - px).abs() < 2e-3, "{f} Hz lags {} rad", py - px);
            }
        }
        // The fourth-order roll-off: an octave above the cutoff, gain ≈ 1/17.
        assert!(gain(20.0, fs, fc) < 0.05);
    }

    #[test]
    fn offsets_and_ramps_pass_unchanged_and_bad_cutoffs_are_refused() {
        let x: Vec<f64> = (0..50).map(|i| 3.0 + 0.1 * i as f64).collect();
        let y = low_pass(&x, 30.0, 5.0).unwrap();
        for (a, b) in x.iter().zip(&y) {
            assert!((a - b).abs() < 1e-6, "{a} vs {b}");
        }
        assert!(low_pass(&x, 30.0, 15.0).is_err());
        assert!(low_pass(&x, 30.0, 0.0).is_err());
        assert_eq!(low_pass(&[1.0], 30.0, 5.0).unwrap(), [1.0]);
    }
}
