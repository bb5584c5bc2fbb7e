//! Cubic-spline gap filling: frames flagged unreliable are replaced by a
//! natural cubic spline through the trusted frames (over time, per coordinate).
//!
//! Only gaps with trusted frames on both sides are filled; a run of flagged
//! frames at the start or the end stays as tracked (a spline there would be an
//! extrapolation), and so does everything when fewer than two frames are trusted.
//!
//! ```
//! use voltrack_export::gap_fill::fill_gaps;
//! let t = [0.0, 1.0, 2.0, 3.0, 4.0];
//! let mut y = [0.0, 1.0, 99.0, 9.0, 16.0]; // y = t² with frame 2 lost
//! let filled = fill_gaps(&t, &mut y, &[false, false, true, false, false]);
//! assert_eq!(filled, [false, false, true, false, false]);
//! assert!((y[2] - 4.0).abs() < 0.5);
//! ```

/// Replaces the `bad` samples of `y` (at `t`) between trusted ones; returns which were filled.
pub fn fill_gaps(t: &[f64], y: &mut [f64], bad: &[bool]) -> Vec<bool> {
    let n = y.len();
    let mut filled = vec![false; n];
    let good: Vec<usize> = (0..n).filter(|&i| !bad[i]).collect();
    if good.len() < 2 || good.len() == n {
        return filled;
    }
    let xs: Vec<f64> = good.iter().map(|&i| t[i]).collect();
    let ys: Vec<f64> = good.iter().map(|&i| y[i]).collect();
    let second = natural_second_derivatives(&xs, &ys);
    let (first, last) = (good[0], good[good.len() - 1]);
    let mut segment = 0;
    for i in first..=last {
        if !bad[i] {
            continue;
        }
        while xs[segment + 1] < t[i] {
            segment += 1;
        }
        y[i] = evaluate(&xs, &ys, &second, segment, t[i]);
        filled[i] = true;
    }
    filled
}

/// Second derivatives of the natural cubic spline through (xs, ys) (Thomas algorithm).
fn natural_second_derivatives(xs: &[f64], ys: &[f64]) -> Vec<f64> {
    let n = xs.len();
    let mut m = vec![0.0; n];
    if n < 3 {
        return m;
    }
    let mut c_prime = vec![0.0; n];
    let mut d_prime = vec![0.0; n];
    for i in 1..n - 1 {
        let h0 = xs[i] - xs[i - 1];
        let h1 = xs[i + 1] - xs[i];
        let a = h0;
        let b = 2.0 * (h0 + h1);
        let c = h1;
        let d = 6.0 * ((ys[i + 1] - ys[i]) / h1 - (ys[i] - ys[i - 1]) / h0);
        let denom = b - a * c_prime[i - 1];
        c_prime[i] = c / denom;
        d_prime[i] = (d - a * d_prime[i - 1]) / denom;
    }
    for i in (1..n - 1).rev() {
        m[i] = d_prime[i] - c_prime[i] * m[i + 1];
    }
    m
}

fn evaluate(xs: &[f64], ys: &[f64], m: &[f64], i: usize, x: f64) -> f64 {
    let h = xs[i + 1] - xs[i];
    let a = (xs[i + 1] - x) / h;
    let b = (x - xs[i]) / h;
    a * ys[i] + b * ys[i + 1] + ((a * a * a - a) * m[i] + (b * b * b - b) * m[i + 1]) * h * h / 6.0
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_smooth_curve_is_restored_and_edges_are_left_alone() {
        let t: Vec<f64> = (0..60).map(|i| i as f64 / 30.0).collect();
        let truth: Vec<f64> = t.iter().map(|&x| (2.0 * x).sin()).collect();
        let mut y = truth.clone();
        let mut bad = vec![false; 60];
        for i in (20..26).chain([0, 1, 59]) {
            bad[i] = true;
            y[i] = 10.0;
        }
        let filled = fill_gaps(&t, &mut y, &bad);
        for i in 20..26 {
            assert!(filled[i]);
            assert!(
                (y[i] - truth[i]).abs() < 1e-3,
                "frame {i}: {} vs {}",
                y[i],
                truth[i]
            );
        }
        for i in [0, 1, 59] {
            assert!(!filled[i]);
            assert_eq!(y[i], 10.0);
        }
        assert_eq!(filled.iter().filter(|&&f| f).count(), 6);
    }

    #[test]
    fn too_few_trusted_frames_fill_nothing() {
        let mut y = [1.0, 2.0, 3.0];
        assert_eq!(
            fill_gaps(&[0.0, 1.0, 2.0], &mut y, &[true, false, true]),
            [false; 3]
        );
        assert_eq!(y, [1.0, 2.0, 3.0]);
    }
}
