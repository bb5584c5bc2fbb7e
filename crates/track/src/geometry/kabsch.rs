//! Least-squares rigid fit of one point set onto another (Horn's quaternion method).

// Small fixed-size matrix algebra reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

use glam::{DQuat, DVec3, Vec3};

use super::linalg::SymmetricEigen;
use super::rigid::RigidMotion;

/// The rigid motion that best maps `from[i]` onto `to[i]` in least squares.
/// `None` with fewer than three points or a degenerate (collinear) set.
#[must_use]
pub fn fit_rigid(from: &[Vec3], to: &[Vec3]) -> Option<RigidMotion> {
    fit_rigid_weighted(from, to, |_| 1.0)
}

/// Like [`fit_rigid`], with a weight per pair (`weight(i)` ≥ 0).
#[must_use]
pub fn fit_rigid_weighted(
    from: &[Vec3],
    to: &[Vec3],
    weight: impl Fn(usize) -> f64,
) -> Option<RigidMotion> {
    let n = from.len().min(to.len());
    if n < 3 {
        return None;
    }
    let (mut total, mut cf, mut ct) = (0.0, DVec3::ZERO, DVec3::ZERO);
    for i in 0..n {
        let w = weight(i);
        total += w;
        cf += from[i].as_dvec3() * w;
        ct += to[i].as_dvec3() * w;
    }
    if total.is_nan() || total <= 0.0 {
        return None;
    }
    cf /= total;
    ct /= total;
    // Cross-covariance S = Σ w (a − ā)(b − b̄)ᵀ.
    let mut s = [[0.0f64; 3]; 3];
    let mut spread = 0.0;
    for i in 0..n {
        let w = weight(i);
        let a = from[i].as_dvec3() - cf;
        let b = to[i].as_dvec3() - ct;
        spread += w * a.length_squared();
        let (a, b) = (a.to_array(), b.to_array());
        for r in 0..3 {
            for c in 0..3 {
                s[r][c] += w * a[r] * b[c];
            }
        }
    }
    if spread.is_nan() || spread <= 0.0 {
        return None;
    }
    let [[sxx, sxy, sxz], [syx, syy, syz], [szx, szy, szz]] = s;
    let n_matrix = [
        [sxx + syy + szz, syz - szy, szx - sxz, sxy - syx],
        [syz - szy, sxx - syy - szz, sxy + syx, szx + sxz],
        [szx - sxz, sxy + syx, -sxx + syy - szz, syz + szy],
        [sxy - syx, szx + sxz, syz + szy, -sxx - syy + szz],
    ];
    let eig = SymmetricEigen::new(&n_matrix);
    // A set on a line leaves the rotation about it free: two top eigenvalues tie.
    let gap = eig.values[3] - eig.values[2];
    if gap.is_nan() || gap <= 1e-12 * spread {
        return None;
    }
    let [w, x, y, z] = eig.vectors[3];
    let rotation = DQuat::from_xyzw(x, y, z, w).normalize();
    if !rotation.is_finite() {
        return None;
    }
    Some(RigidMotion {
        rotation,
        translation: ct - rotation * cf,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_known_motion() {
        let truth = RigidMotion {
            rotation: DQuat::from_euler(glam::EulerRot::XYZ, 0.4, -1.1, 2.5),
            translation: DVec3::new(0.3, -2.0, 5.0),
        };
        let from: Vec<Vec3> = (0..20)
            .map(|i| {
                let f = i as f32;
                Vec3::new((f * 0.7).sin(), (f * 1.3).cos(), f * 0.05)
            })
            .collect();
        let to: Vec<Vec3> = from.iter().map(|&p| truth.apply(p)).collect();
        let fit = fit_rigid(&from, &to).unwrap();
        for (a, b) in from.iter().zip(&to) {
            assert!((fit.apply(*a) - *b).length() < 1e-5);
        }
    }

    #[test]
    fn recovers_small_motions_of_a_flat_patch() {
        for (angle, shift) in [(0.0, 0.0), (0.004, 0.002), (0.02, -0.01)] {
            let truth = RigidMotion::about(
                DVec3::new(0.2, 1.0, 0.1),
                DQuat::from_rotation_z(angle),
                DVec3::new(shift, 0.5 * shift, 0.0),
            );
            let from: Vec<Vec3> = (0..100)
                .map(|i| {
                    let f = i as f32;
                    Vec3::new(
                        0.2 + 0.03 * (f * 0.37).sin(),
                        1.0 + 0.03 * (f * 0.71).cos(),
                        0.1,
                    )
                })
                .collect();
            let to: Vec<Vec3> = from.iter().map(|&p| truth.apply(p)).collect();
            let fit = fit_rigid(&from, &to).unwrap();
            assert!(fit.angle_rad() < angle + 1e-3, "{angle}: {fit:?}");
            for (a, b) in from.iter().zip(&to) {
                assert!((fit.apply(*a) - *b).length() < 1e-5, "{angle}: {fit:?}");
            }
        }
    }

    #[test]
    fn degenerate_sets_give_none() {
        let line: Vec<Vec3> = (0..5).map(|i| Vec3::X * i as f32).collect();
        assert!(fit_rigid(&line, &line).is_none());
        assert!(fit_rigid(&line[..2], &line[..2]).is_none());
        let same = vec![Vec3::ONE; 4];
        assert!(fit_rigid(&same, &same).is_none());
    }
}
