//! Functional joint centres (SCoRE, Ehrig et al. 2006): the point fixed in
//! both the parent's and the child's segment frame over the take.
//!
//! With the segments' poses (R_p, t_p) and (R_c, t_c) on every frame, find
//! c_p (parent frame) and c_c (child frame) minimising
//! Σ |R_p c_p + t_p − R_c c_c − t_c|²: linear least squares in (c_p, c_c).
//! It needs rotation between the segments; the conditioning says how much
//! there was (a hinge leaves the centre free along its axis). Directions the
//! motion did not determine well (eigenvalues under [`MIN_CONDITION`] of the
//! largest) are left where the tracked centre is: the child pose's origin.

// Small fixed-size matrix algebra reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

use glam::{DVec3, Quat, Vec3};

use crate::geometry::solve_symmetric;

/// A functional centre and how well the take determined it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FunctionalCentre {
    /// The centre in the parent segment's frame.
    pub in_parent: Vec3,
    /// The centre in the child segment's frame.
    pub in_child: Vec3,
    /// Smallest over largest eigenvalue of the normal equations (0: undetermined).
    pub condition: f64,
    /// RMS distance between the two segments' versions of the centre, mesh units.
    pub residual: f32,
}

impl FunctionalCentre {
    /// The centre on a frame: the mean of the parent's and the child's version.
    #[must_use]
    pub fn at(&self, parent: (Quat, Vec3), child: (Quat, Vec3)) -> Vec3 {
        let p = parent.0 * self.in_parent + parent.1;
        let c = child.0 * self.in_child + child.1;
        (p + c) * 0.5
    }
}

/// Eigenvalues of the normal equations below this share of the largest are
/// directions the take did not determine: a knee flexing in a walk leaves
/// its axis at about 1e-5, a ball joint swung every way is above 1e-3.
pub const MIN_CONDITION: f64 = 1e-3;

/// SCoRE over paired poses `(rotation, translation)` of a parent and a
/// child segment. `None` with fewer than three frames. Directions the
/// motion did not exercise stay at the child's origin (in both frames).
#[must_use]
pub fn functional_centre(
    parent: &[(Quat, Vec3)],
    child: &[(Quat, Vec3)],
) -> Option<FunctionalCentre> {
    let n = parent.len().min(child.len());
    if n < 3 {
        return None;
    }
    // Rows [R_p, −R_c] x = t_c − t_p; normal equations AᵀA x = Aᵀb.
    let mut h = [[0.0f64; 6]; 6];
    let mut g = [0.0f64; 6];
    for k in 0..n {
        let rp = glam::DMat3::from_quat(parent[k].0.as_dquat());
        let rc = glam::DMat3::from_quat(child[k].0.as_dquat());
        let b = child[k].1.as_dvec3() - parent[k].1.as_dvec3();
        for row in 0..3 {
            let a: [f64; 6] = [
                rp.col(0)[row],
                rp.col(1)[row],
                rp.col(2)[row],
                -rc.col(0)[row],
                -rc.col(1)[row],
                -rc.col(2)[row],
            ];
            for i in 0..6 {
                g[i] += a[i] * b[row];
                for j in 0..6 {
                    h[i][j] += a[i] * a[j];
                }
            }
        }
    }
    // Relative to the child's origin seen from the parent, x0: the solve
    // moves only along the directions the motion determined.
    let mut origin_in_parent = DVec3::ZERO;
    for k in 0..n {
        let b = child[k].1.as_dvec3() - parent[k].1.as_dvec3();
        origin_in_parent += parent[k].0.as_dquat().inverse() * b;
    }
    origin_in_parent /= n as f64;
    let x0 = [
        origin_in_parent.x,
        origin_in_parent.y,
        origin_in_parent.z,
        0.0,
        0.0,
        0.0,
    ];
    let mut rhs = g;
    for i in 0..6 {
        for j in 0..6 {
            rhs[i] -= h[i][j] * x0[j];
        }
    }
    let (dx, condition) = solve_symmetric(&h, &rhs, MIN_CONDITION);
    let x: Vec<f64> = (0..6).map(|i| x0[i] + dx[i]).collect();
    let in_parent = DVec3::new(x[0], x[1], x[2]).as_vec3();
    let in_child = DVec3::new(x[3], x[4], x[5]).as_vec3();
    let mut sum = 0.0f64;
    for k in 0..n {
        let p = parent[k].0 * in_parent + parent[k].1;
        let c = child[k].0 * in_child + child[k].1;
        sum += f64::from(p.distance_squared(c));
    }
    Some(FunctionalCentre {
        in_parent,
        in_child,
        condition,
        residual: (sum / n as f64).sqrt() as f32,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recovers_a_ball_joint_from_two_moving_segments() {
        // The parent moves and turns; the child swings about a ball joint at
        // `joint` (parent frame), whose place in the child frame is `j_child`.
        let joint = Vec3::new(0.0, -0.3, 0.02);
        let j_child = Vec3::new(0.01, 0.25, 0.0);
        let (mut parent, mut child) = (Vec::new(), Vec::new());
        for k in 0..60 {
            let t = k as f32 * 0.1;
            let rp = Quat::from_rotation_y(0.3 * t) * Quat::from_rotation_x(0.1 * t.sin());
            let tp = Vec3::new(0.02 * t, 1.0, 0.1 * t.cos());
            let rc = rp
                * Quat::from_euler(
                    glam::EulerRot::XYZ,
                    0.8 * t.sin(),
                    0.5 * (1.3 * t).cos(),
                    0.3 * t.sin(),
                );
            let centre = rp * joint + tp;
            let tc = centre - rc * j_child;
            parent.push((rp, tp));
            child.push((rc, tc));
        }
        let fit = functional_centre(&parent, &child).unwrap();
        assert!(fit.in_parent.distance(joint) < 1e-4, "{fit:?}");
        assert!(fit.in_child.distance(j_child) < 1e-4, "{fit:?}");
        assert!(fit.residual < 1e-4 && fit.condition > 1e-3, "{fit:?}");
    }

    #[test]
    fn no_relative_rotation_leaves_it_undetermined_but_finite() {
        let poses: Vec<(Quat, Vec3)> = (0..10)
            .map(|k| (Quat::IDENTITY, Vec3::X * k as f32 * 0.01))
            .collect();
        let fit = functional_centre(&poses, &poses).unwrap();
        assert!(fit.in_parent.is_finite() && fit.in_child.is_finite());
        assert!(fit.condition < 1e-6);
        // Nothing was determined: the centre stays at the child's origin.
        assert!(fit.in_child.length() < 1e-6, "{fit:?}");
        assert!(functional_centre(&poses[..2], &poses[..2]).is_none());
    }

    #[test]
    fn a_hinge_leaves_its_axis_at_the_tracked_centre() {
        // The child turns about the parent's z axis only, about `joint`; the
        // child's origin (the tracked centre) is 3 cm off along that axis.
        let joint = Vec3::new(0.0, -0.4, 0.0);
        let tracked_offset = Vec3::new(0.0, 0.0, 0.03);
        let (mut parent, mut child) = (Vec::new(), Vec::new());
        for k in 0..60 {
            let t = k as f32 * 0.1;
            let rp = Quat::from_rotation_y(0.2 * t);
            let tp = Vec3::new(0.05 * t, 1.0, 0.0);
            let rc = rp * Quat::from_rotation_z(0.9 * t.sin());
            let centre = rp * joint + tp;
            // The child's origin sits at the centre plus the offset, in the child frame.
            let tc = centre + rc * tracked_offset;
            parent.push((rp, tp));
            child.push((rc, tc));
        }
        let fit = functional_centre(&parent, &child).unwrap();
        assert!(fit.condition < MIN_CONDITION, "{fit:?}");
        // Off the axis the centre is found; along it, it stays at the child's origin.
        let found = fit.in_parent;
        assert!(
            (found.x - joint.x).abs() < 1e-4 && (found.y - joint.y).abs() < 1e-4,
            "{fit:?}"
        );
        assert!((found.z - tracked_offset.z).abs() < 1e-4, "{fit:?}");
    }
}
