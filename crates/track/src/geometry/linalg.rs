//! Dense symmetric linear algebra for the 4×4 and 6×6 systems of rigid fits.
//!
//! Hand-written because the systems are tiny and fixed-size: a cyclic Jacobi
//! sweep is exact enough in f64 and allocates nothing.

// Small fixed-size matrix algebra reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

/// Eigen-decomposition of a symmetric `N`×`N` matrix.
#[derive(Debug, Clone, Copy)]
pub struct SymmetricEigen<const N: usize> {
    /// Eigenvalues, ascending.
    pub values: [f64; N],
    /// `vectors[k]` is the unit eigenvector of `values[k]`.
    pub vectors: [[f64; N]; N],
}

impl<const N: usize> SymmetricEigen<N> {
    /// Decomposes `m` (only its symmetric part is used) by cyclic Jacobi rotations.
    #[must_use]
    pub fn new(m: &[[f64; N]; N]) -> Self {
        let mut a = *m;
        for i in 0..N {
            for j in 0..i {
                let s = 0.5 * (a[i][j] + a[j][i]);
                a[i][j] = s;
                a[j][i] = s;
            }
        }
        let mut v = [[0.0; N]; N];
        for (i, row) in v.iter_mut().enumerate() {
            row[i] = 1.0;
        }
        for _sweep in 0..64 {
            let off: f64 = (0..N)
                .flat_map(|i| (0..N).filter(move |&j| j != i).map(move |j| (i, j)))
                .map(|(i, j)| a[i][j] * a[i][j])
                .sum();
            let scale: f64 = (0..N).map(|i| a[i][i] * a[i][i]).sum::<f64>() + off;
            if off <= 1e-30 * scale.max(f64::MIN_POSITIVE) {
                break;
            }
            for p in 0..N {
                for q in p + 1..N {
                    if a[p][q].abs() < 1e-300 {
                        continue;
                    }
                    let theta = (a[q][q] - a[p][p]) / (2.0 * a[p][q]);
                    let t = theta.signum() / (theta.abs() + (theta * theta + 1.0).sqrt());
                    let t = if theta == 0.0 { 1.0 } else { t };
                    let c = 1.0 / (t * t + 1.0).sqrt();
                    let s = t * c;
                    for k in 0..N {
                        let akp = a[k][p];
                        let akq = a[k][q];
                        a[k][p] = c * akp - s * akq;
                        a[k][q] = s * akp + c * akq;
                    }
                    for k in 0..N {
                        let apk = a[p][k];
                        let aqk = a[q][k];
                        a[p][k] = c * apk - s * aqk;
                        a[q][k] = s * apk + c * aqk;
                    }
                    for row in &mut v {
                        let vp = row[p];
                        let vq = row[q];
                        row[p] = c * vp - s * vq;
                        row[q] = s * vp + c * vq;
                    }
                }
            }
        }
        let mut order: [usize; N] = std::array::from_fn(|i| i);
        order.sort_by(|&i, &j| a[i][i].total_cmp(&a[j][j]));
        Self {
            values: order.map(|k| a[k][k]),
            vectors: order.map(|k| std::array::from_fn(|r| v[r][k])),
        }
    }
}

/// Solves `m x = b` for symmetric positive semi-definite `m` in the subspace
/// its eigenvalues above `relative_floor × largest` span; directions below
/// the floor get 0 (they are what the data cannot see). Returns `x` and the
/// ratio of the smallest to the largest eigenvalue (the conditioning).
#[must_use]
pub fn solve_symmetric<const N: usize>(
    m: &[[f64; N]; N],
    b: &[f64; N],
    relative_floor: f64,
) -> ([f64; N], f64) {
    let eig = SymmetricEigen::new(m);
    let largest = eig.values[N - 1];
    let mut x = [0.0; N];
    if !(largest.is_finite() && largest > 0.0) {
        return (x, 0.0);
    }
    for (value, vector) in eig.values.iter().zip(&eig.vectors) {
        if *value > relative_floor * largest {
            let projection: f64 = vector.iter().zip(b).map(|(v, b)| v * b).sum();
            let coefficient = projection / value;
            for (xi, vi) in x.iter_mut().zip(vector) {
                *xi += coefficient * vi;
            }
        }
    }
    let condition = (eig.values[0] / largest).max(0.0);
    (x, condition)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn eigen_reconstructs_the_matrix() {
        let m = [
            [4.0, 1.0, 0.5, 0.0],
            [1.0, 3.0, 0.2, 0.1],
            [0.5, 0.2, 2.0, 0.3],
            [0.0, 0.1, 0.3, 1.0],
        ];
        let e = SymmetricEigen::new(&m);
        for i in 0..4 {
            for j in 0..4 {
                let r: f64 = (0..4)
                    .map(|k| e.values[k] * e.vectors[k][i] * e.vectors[k][j])
                    .sum();
                assert!((r - m[i][j]).abs() < 1e-12, "{i} {j}: {r} vs {}", m[i][j]);
            }
        }
        assert!(e.values.windows(2).all(|w| w[0] <= w[1]));
    }

    #[test]
    fn singular_directions_are_left_at_zero() {
        // x and y observed, z not at all.
        let m = [[2.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 0.0]];
        let (x, condition) = solve_symmetric(&m, &[2.0, 3.0, 5.0], 1e-6);
        assert_eq!(condition, 0.0);
        assert!((x[0] - 1.0).abs() < 1e-12 && (x[1] - 3.0).abs() < 1e-12);
        assert_eq!(x[2], 0.0);
        let (zero, condition) = solve_symmetric(&[[0.0; 2]; 2], &[1.0, 1.0], 1e-6);
        assert_eq!((zero, condition), ([0.0; 2], 0.0));
    }
}
