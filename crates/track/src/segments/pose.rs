//! A segment's pose from its markers: a robust rigid fit, and its prediction
//! for the next frame.

use glam::{DQuat, DVec3, Vec3};

use crate::anchored::{add_outer, plane_row};
use crate::geometry::{RigidMotion, SymmetricEigen, fit_rigid_weighted, solve_symmetric};

/// A robust fit of a marker cluster's frame-0 layout onto its current positions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PoseFit {
    /// Frame 0 → now.
    pub motion: RigidMotion,
    /// Weighted RMS distance of the markers from the fitted layout, mesh units.
    pub residual: f32,
    /// Share of markers within three robust scales of the fit.
    pub inlier_share: f32,
    /// The robust scale of the residuals (1.4826 × their median, at least the floor).
    pub scale: f32,
}

/// The Cauchy weight's tuning constant, in robust scales.
const CAUCHY: f32 = 2.385;

/// The rigid motion that best maps `from` (frame-0 layout) onto `to`, with
/// markers that moved off the rigid layout (a marker that slid, or rode
/// another body part) weighed down by iterated Cauchy weights. `floor` is
/// the least robust scale, mesh units: without it a near-perfect fit would
/// treat the noise of a few markers as outliers. `None` with fewer than
/// three markers or a degenerate layout.
#[must_use]
pub fn fit_pose(from: &[Vec3], to: &[Vec3], floor: f32, iterations: usize) -> Option<PoseFit> {
    let n = from.len().min(to.len());
    let mut weights = vec![1.0f64; n];
    let mut motion = fit_rigid_weighted(from, to, |i| weights[i])?;
    let mut residuals = vec![0.0f32; n];
    let mut scale = floor;
    for round in 0..=iterations {
        for (r, (&a, &b)) in residuals.iter_mut().zip(from.iter().zip(to)) {
            *r = motion.apply(a).distance(b);
        }
        let mut sorted = residuals.clone();
        sorted.sort_by(f32::total_cmp);
        scale = (1.4826 * sorted[n / 2]).max(floor);
        if round == iterations {
            break;
        }
        for (w, &r) in weights.iter_mut().zip(&residuals) {
            let x = f64::from(r / (CAUCHY * scale));
            *w = 1.0 / (1.0 + x * x);
        }
        motion = fit_rigid_weighted(from, to, |i| weights[i]).unwrap_or(motion);
    }
    let total: f64 = weights.iter().sum();
    let squares: f64 = weights
        .iter()
        .zip(&residuals)
        .map(|(w, &r)| w * f64::from(r) * f64::from(r))
        .sum();
    let inliers = residuals.iter().filter(|&&r| r <= 3.0 * scale).count();
    Some(PoseFit {
        motion,
        residual: (squares / total.max(f64::MIN_POSITIVE)).sqrt() as f32,
        inlier_share: inliers as f32 / n.max(1) as f32,
        scale,
    })
}

/// Poses [`predict_pose`] looks back over.
pub const PREDICTION_FRAMES: usize = 4;

/// Weights `w` such that `Σ w[k] · y(−k)` is the least-squares quadratic
/// through `y(0), y(−1), …, y(1 − n)` evaluated at `+1` (a line for two
/// samples). Over four frames vertex noise reaches the prediction 1.6×
/// less than through the exact three-frame extrapolation (2.8 against 4.4
/// times a pose's noise), and a foot striking the floor lags it little.
fn prediction_weights(n: usize) -> Vec<f64> {
    let basis = |t: f64| [1.0, t, t * t];
    let degree = if n >= 3 { 3 } else { 2 };
    let mut normal = [[0.0f64; 3]; 3];
    for k in 0..n {
        let b = basis(-(k as f64));
        for r in 0..degree {
            for c in 0..degree {
                normal[r][c] += b[r] * b[c];
            }
        }
    }
    let mut at_one = basis(1.0);
    if degree == 2 {
        at_one[2] = 0.0;
        normal[2][2] = 1.0;
    }
    let (x, _) = solve_symmetric(&normal, &at_one, 1e-12);
    (0..n)
        .map(|k| {
            let b = basis(-(k as f64));
            (0..degree).map(|r| b[r] * x[r]).sum()
        })
        .collect()
}

/// The pose one frame on from `history` (newest first): the least-squares
/// quadratic over the last [`PREDICTION_FRAMES`] poses of the rotation
/// (as rotation vectors from the newest) and of the position of the
/// cluster's frame-0 centroid `centroid0`; constant velocity over two
/// poses, the last pose with one, identity with none.
#[must_use]
pub fn predict_pose(history: &[RigidMotion], centroid0: Vec3) -> RigidMotion {
    let history = &history[..history.len().min(PREDICTION_FRAMES)];
    let Some(newest) = history.first() else {
        return RigidMotion::IDENTITY;
    };
    if history.len() == 1 {
        return *newest;
    }
    let c0 = centroid0.as_dvec3();
    let weights = prediction_weights(history.len());
    let (mut turn, mut centre) = (DVec3::ZERO, DVec3::ZERO);
    for (w, pose) in weights.iter().zip(history) {
        let mut q = pose.rotation * newest.rotation.inverse();
        // The short way round.
        if q.w < 0.0 {
            q = -q;
        }
        turn += q.to_scaled_axis() * *w;
        centre += pose.apply_f64(c0) * *w;
    }
    let rotation = (DQuat::from_scaled_axis(turn) * newest.rotation).normalize();
    RigidMotion {
        rotation,
        translation: centre - rotation * c0,
    }
}

/// The damping [`predict_seen_step`] measures a direction's blindness by,
/// per marker: the patch registration's (`IcpSettings::damping` of
/// [`crate::anchored::TransferSettings::for_body`]), so that a cluster and a
/// tracked point call the same motion unseen.
pub const SEEN_STEP_DAMPING: f64 = 0.02;

/// The pose one frame on from `history` (newest first) when nothing rides
/// the surface (a mesh rebuilt every frame): the last step repeated, as far
/// as the cluster's shape could see it. `surface` holds the markers' last
/// positions and unit normals. A limb's middle is nearly a cylinder, and a
/// registration cannot see it slide along itself: there the fit keeps the
/// prediction it started from, and repeated (or extrapolated) as the next
/// prediction, that motion would run on unseen; on the capture-like
/// every-frame takes the upper arms' and thighs' poses slid 100 mm along
/// their bones within 15 frames. So the step is split along the
/// eigen-directions of the markers' point-to-plane normal equations and
/// each part kept by how well the shape sees it: whole up to a blind share
/// of `blind_floor`, none for a wholly blind one (as a tracked point's
/// velocity, [`crate::anchored::Transferred::velocity`]); the blind share of
/// a direction is `λ / (μ + λ)` for its eigenvalue `μ` and the damping's
/// `λ = damping × markers`.
#[must_use]
pub fn predict_seen_step(
    history: &[RigidMotion],
    centroid0: Vec3,
    surface: &[(Vec3, Vec3)],
    damping: f64,
    blind_floor: f64,
) -> RigidMotion {
    let [newest, previous, ..] = history else {
        return history.first().copied().unwrap_or_default();
    };
    if surface.is_empty() {
        return *newest;
    }
    let c = newest.apply_f64(centroid0.as_dvec3());
    let lever = (surface
        .iter()
        .map(|(p, _)| p.as_dvec3().distance_squared(c))
        .sum::<f64>()
        / surface.len() as f64)
        .sqrt()
        .max(1e-9);
    let mut h = [[0.0f64; 6]; 6];
    for &(p, n) in surface {
        add_outer(&mut h, &plane_row(p.as_dvec3(), n.as_dvec3(), c, lever));
    }
    let mut turn = newest.rotation * previous.rotation.inverse();
    if turn.w < 0.0 {
        turn = -turn;
    }
    let omega = turn.to_scaled_axis() * lever;
    let shift = c - previous.apply_f64(centroid0.as_dvec3());
    let step = [omega.x, omega.y, omega.z, shift.x, shift.y, shift.z];
    let lambda = damping * surface.len() as f64;
    let eigen = SymmetricEigen::new(&h);
    let mut kept = [0.0f64; 6];
    for (mu, e) in eigen.values.iter().zip(&eigen.vectors) {
        let blind = lambda / (mu.max(0.0) + lambda);
        let share = ((1.0 - blind) / (1.0 - blind_floor)).clamp(0.0, 1.0);
        let along: f64 = e.iter().zip(&step).map(|(a, b)| a * b).sum();
        for (k, ek) in kept.iter_mut().zip(e) {
            *k += share * along * ek;
        }
    }
    let rotation = DQuat::from_scaled_axis(DVec3::new(kept[0], kept[1], kept[2]) / lever);
    let motion =
        RigidMotion::about(c, rotation, DVec3::new(kept[3], kept[4], kept[5])).after(newest);
    if motion.is_finite() { motion } else { *newest }
}

/// How far, as a share of body size (RMS over the cluster's markers), a
/// pose fitted on a mesh rebuilt every frame may differ from its
/// reference before the difference counts as motion (1.75 mm at 1.75 m).
/// In a run of such meshes every registration starts from the shape the
/// last frame saw, nothing rides the surface, and each fit's small error
/// would be carried on: over 270 frames a still shin's pose carried its
/// knee up to 100 mm off (`docs/accuracy-report.md`). Of 0.05 %, 0.07 %
/// and 0.1 % on the report's every-frame takes, 0.1 % did about as well as
/// 0.07 % and is the points' deadband too.
pub const RUN_POSE_DEADBAND: f32 = 0.001;

/// The share of the predicted motion since the last pose that the
/// deadband's reference takes: the prediction extrapolates the poses'
/// own steps, and on a still segment a step the deadband let through
/// would be repeated. Half did better than none or all of it on the
/// report's every-frame takes.
pub const RUN_POSE_VELOCITY_SHARE: f64 = 0.5;

/// The pose a fit leaves in a run of meshes rebuilt every frame: the
/// `reference` (where the cluster is expected to be) while `fitted` is
/// within `band` of it, RMS over the frame-0 `layout` of the markers the
/// fit used; beyond, the fit less the band (moved `1 − band / rms` of the
/// way, about the layout's centroid), so that a moving segment is never
/// more than the band behind its registrations. The reference without a
/// layout.
#[must_use]
pub fn pose_deadband(
    reference: &RigidMotion,
    fitted: &RigidMotion,
    layout: &[Vec3],
    band: f32,
) -> RigidMotion {
    if layout.is_empty() {
        return *reference;
    }
    let n = layout.len() as f64;
    let rms = (layout
        .iter()
        .map(|&l| {
            fitted
                .apply_f64(l.as_dvec3())
                .distance_squared(reference.apply_f64(l.as_dvec3()))
        })
        .sum::<f64>()
        / n)
        .sqrt();
    if rms <= f64::from(band) {
        return *reference;
    }
    let centroid = layout.iter().map(|l| l.as_dvec3()).sum::<DVec3>() / n;
    reference.towards(fitted, 1.0 - f64::from(band) / rms, centroid)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn layout() -> Vec<Vec3> {
        (0..30)
            .map(|i| {
                let f = i as f32;
                Vec3::new(
                    0.3 * (f * 0.37).sin(),
                    0.05 * (f * 1.7).cos(),
                    0.05 * f.sin(),
                )
            })
            .collect()
    }

    /// Markers on a cylinder of radius 4 cm along y (a limb's middle), with
    /// outward normals; or, `capped`, with a ring on a cap that faces +y.
    fn limb_surface(capped: bool) -> Vec<(Vec3, Vec3)> {
        let mut out = Vec::new();
        for ring in 0..5 {
            for k in 0..8 {
                let a = k as f32 / 8.0 * std::f32::consts::TAU;
                let radial = Vec3::new(a.cos(), 0.0, a.sin());
                out.push((radial * 0.04 + Vec3::Y * (0.05 * ring as f32 - 0.1), radial));
            }
        }
        if capped {
            for k in 0..8 {
                let a = k as f32 / 8.0 * std::f32::consts::TAU;
                out.push((Vec3::new(0.02 * a.cos(), 0.12, 0.02 * a.sin()), Vec3::Y));
            }
        }
        out
    }

    /// The seen step after `history` on the limb's markers.
    fn seen_step(history: &[RigidMotion], capped: bool) -> RigidMotion {
        predict_seen_step(
            history,
            Vec3::ZERO,
            &limb_surface(capped),
            SEEN_STEP_DAMPING,
            0.6,
        )
    }

    #[test]
    fn a_step_along_a_limb_it_cannot_see_is_not_repeated() {
        // The last step: 6 mm across the limb (x) and 10 mm along it (y).
        let step = DVec3::new(0.006, 0.010, 0.0);
        let newest = RigidMotion::about(DVec3::ZERO, DQuat::IDENTITY, step);
        let history = [newest, RigidMotion::IDENTITY];
        let next = seen_step(&history, false);
        let moved = next.translation - newest.translation;
        // Across is seen and repeated whole; along the cylinder nothing is.
        assert!((moved.x - step.x).abs() < 1e-4, "{moved:?}");
        assert!(moved.y.abs() < 1e-4, "{moved:?}");
        assert!(next.rotation.angle_between(DQuat::IDENTITY) < 1e-6);
        // The plain prediction repeats the slide the markers never saw.
        let plain = predict_pose(&history, Vec3::ZERO);
        assert!((plain.translation.y - 2.0 * step.y).abs() < 1e-9);
        // With the limb's end in view the slide is seen, and repeated.
        let capped = seen_step(&history, true);
        let moved = capped.translation - newest.translation;
        assert!((moved - step).length() < 1e-4, "{moved:?}");
    }

    #[test]
    fn a_seen_step_keeps_its_turn_and_needs_two_poses() {
        let turn = DQuat::from_axis_angle(DVec3::Z, 0.05);
        let newest = RigidMotion::about(DVec3::ZERO, turn, DVec3::ZERO);
        let history = [newest, RigidMotion::IDENTITY];
        // A turn about z swings the cylinder's axis: seen, and repeated.
        let next = seen_step(&history, false);
        assert!((next.rotation.angle_between(DQuat::IDENTITY) - 0.1).abs() < 1e-4);
        // One pose, or no surface: the last pose stands.
        assert_eq!(
            predict_seen_step(&history[..1], Vec3::ZERO, &limb_surface(false), 0.02, 0.6),
            newest
        );
        assert_eq!(
            predict_seen_step(&history, Vec3::ZERO, &[], 0.02, 0.6),
            newest
        );
    }

    #[test]
    fn a_few_markers_off_the_layout_do_not_move_the_pose() {
        let truth = RigidMotion::about(
            DVec3::new(0.1, 0.2, 0.0),
            DQuat::from_euler(glam::EulerRot::XYZ, 0.3, -0.2, 0.6),
            DVec3::new(0.05, -0.1, 0.02),
        );
        let from = layout();
        let mut to: Vec<Vec3> = from.iter().map(|&p| truth.apply(p)).collect();
        // Three markers rode off with another body part, 5 cm away.
        for k in [3, 11, 20] {
            to[k] += Vec3::new(0.05, 0.0, 0.0);
        }
        let fit = fit_pose(&from, &to, 1e-4, 6).unwrap();
        for (k, &p) in from.iter().enumerate() {
            if ![3, 11, 20].contains(&k) {
                assert!(fit.motion.apply(p).distance(truth.apply(p)) < 2e-4);
            }
        }
        assert!((fit.inlier_share - 27.0 / 30.0).abs() < 1e-6);
        // A plain least-squares fit is pulled centimetres off.
        let plain = fit_pose(&from, &to, 1e-4, 0).unwrap();
        let worst = from
            .iter()
            .map(|&p| plain.motion.apply(p).distance(truth.apply(p)))
            .fold(0.0, f32::max);
        assert!(worst > 2e-3, "plain fit error {worst}");
    }

    #[test]
    fn a_steadily_turning_and_accelerating_segment_is_predicted() {
        let centroid0 = Vec3::new(0.2, 1.0, 0.1);
        let at = |t: f64| {
            RigidMotion::about(
                centroid0.as_dvec3(),
                DQuat::from_rotation_z(0.05 * t),
                DVec3::new(0.01 * t + 0.002 * t * t, 0.0, -0.003 * t),
            )
        };
        let history: Vec<RigidMotion> = (0..8).map(|k| at(7.0 - k as f64)).collect();
        let truth = at(8.0);
        for n in 3..=8 {
            let predicted = predict_pose(&history[..n], centroid0);
            for p in layout() {
                // Exact for the translation; the rotation's small cross terms remain.
                assert!(
                    predicted.apply(p).distance(truth.apply(p)) < 1e-5,
                    "n = {n}"
                );
            }
        }
        let line = predict_pose(&history[..2], centroid0);
        assert!(line.apply(centroid0).distance(truth.apply(centroid0)) < 0.01);
        assert_eq!(predict_pose(&[], centroid0), RigidMotion::IDENTITY);
        assert_eq!(predict_pose(&history[..1], centroid0), history[0]);
    }

    #[test]
    fn prediction_weights_extrapolate_polynomials() {
        for n in 2..=6 {
            let w = prediction_weights(n);
            let at = |f: &dyn Fn(f64) -> f64| -> f64 {
                w.iter().enumerate().map(|(k, w)| w * f(-(k as f64))).sum()
            };
            assert!((at(&|_| 1.0) - 1.0).abs() < 1e-9);
            assert!((at(&|t| t) - 1.0).abs() < 1e-9);
            if n >= 3 {
                assert!((at(&|t| t * t) - 1.0).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn a_fit_within_the_deadband_leaves_the_reference_and_a_larger_one_is_shortened() {
        let layout = layout();
        let reference = RigidMotion::about(
            DVec3::ZERO,
            DQuat::from_rotation_z(0.1),
            DVec3::new(0.01, 0.0, 0.0),
        );
        let rms = |a: &RigidMotion, b: &RigidMotion| {
            (layout
                .iter()
                .map(|&l| f64::from(a.apply(l).distance_squared(b.apply(l))))
                .sum::<f64>()
                / layout.len() as f64)
                .sqrt()
        };
        // A 1 mm slide under a 2 mm band: nothing of it is taken.
        let slid = RigidMotion {
            translation: reference.translation + DVec3::new(0.0, 0.001, 0.0),
            ..reference
        };
        assert_eq!(pose_deadband(&reference, &slid, &layout, 0.002), reference);
        // A 10 mm slide and a 3° turn: taken but for the band.
        let moved = RigidMotion::about(
            DVec3::ZERO,
            DQuat::from_rotation_x(3f64.to_radians()) * reference.rotation,
            reference.translation + DVec3::new(0.0, 0.01, 0.0),
        );
        let held = pose_deadband(&reference, &moved, &layout, 0.002);
        let behind = rms(&held, &moved);
        assert!((behind - 0.002).abs() < 2e-4, "{behind}");
        assert!(rms(&held, &reference) > 0.008);
        // No markers: the reference.
        assert_eq!(pose_deadband(&reference, &moved, &[], 0.002), reference);
    }
}
