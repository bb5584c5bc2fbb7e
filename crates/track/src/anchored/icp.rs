//! Point-to-plane ICP of a small rigid patch onto a surface, about a centre,
//! gated by distance and normal agreement, damped towards its start.
//!
//! Each pair (source s, closest target point q with normal n) gives one row
//! `[(s − c) × n, n] · (ω, τ) = (q − s) · n` of the small-angle linearisation;
//! the 6×6 normal equations get a Tikhonov term that pulls the solution
//! towards the initial guess, and are solved only in the directions the
//! patch can see (a cylinder cannot see sliding along or turning about its
//! axis: there the guess stands).

// Small fixed-size matrix algebra reads best with explicit indices.
#![allow(clippy::needless_range_loop)]

use glam::{DQuat, DVec3, Vec3};

use crate::geometry::{RigidMotion, SymmetricEigen, solve_symmetric};

/// The closest point of a target surface, with the surface normal there.
pub trait IcpTarget {
    /// The closest surface point within `max_distance` of `point` and the
    /// unit normal of the surface there, or `None`.
    fn closest_with_normal(&self, point: Vec3, max_distance: f32) -> Option<(Vec3, Vec3)>;

    /// [`closest_with_normal`](Self::closest_with_normal) for a query near
    /// the last one of the same source point: `hint` is the triangle (or
    /// whatever the target names its pieces by) found then, and is updated.
    /// A target may use it to bound its search; the answer must be the same.
    fn closest_with_normal_near(
        &self,
        point: Vec3,
        max_distance: f32,
        hint: &mut Option<u32>,
    ) -> Option<(Vec3, Vec3)> {
        let _ = hint;
        self.closest_with_normal(point, max_distance)
    }
}

/// How [`fit_patch`] runs; distances in mesh units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpSettings {
    /// Gauss-Newton iterations.
    pub iterations: usize,
    /// Largest pair distance accepted on the first iteration.
    pub initial_gate: f32,
    /// Largest pair distance accepted on the last iterations (the gate
    /// shrinks geometrically from `initial_gate` to this).
    pub final_gate: f32,
    /// Smallest cosine between source and target normals of a pair.
    pub min_normal_cos: f32,
    /// Tikhonov weight of the pull towards the initial guess, relative to
    /// the total pair weight (rotations measured as arcs at `lever`).
    pub damping: f64,
    /// Length that turns rotations into distances for the damping: about the patch radius.
    pub lever: f32,
}

/// What a fit found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IcpFit {
    /// The motion to apply on top of the initial guess.
    pub motion: RigidMotion,
    /// RMS point-to-plane distance of the inliers after the fit, mesh units.
    pub residual: f32,
    /// Share of source points that are inliers after the fit, 0..1.
    pub inlier_share: f32,
    /// Smallest over largest eigenvalue of the (lever-scaled) normal
    /// equations: 0 for a patch that cannot see some motion at all.
    pub condition: f64,
    /// How much of the patch's least-seen motion the damping decides, 0..1
    /// (see `patch_unseen`). Near 1, the patch cannot see that motion (a
    /// cylinder's slide along its axis) and the fit kept its guess there.
    pub unseen: f32,
}

impl IcpFit {
    /// No motion, no inliers: what a fit without data returns.
    #[must_use]
    pub fn none() -> Self {
        Self {
            motion: RigidMotion::IDENTITY,
            residual: f32::INFINITY,
            inlier_share: 0.0,
            condition: 0.0,
            unseen: 1.0,
        }
    }
}

/// Fits the patch `source` (points and unit normals, already at their
/// predicted place) rigidly onto `target`, rotating about `centre`.
/// Never returns NaN: degenerate or empty patches give the identity.
pub fn fit_patch(
    source: &[(Vec3, Vec3)],
    centre: Vec3,
    target: &impl IcpTarget,
    settings: &IcpSettings,
) -> IcpFit {
    if source.is_empty() || settings.iterations == 0 {
        return IcpFit::none();
    }
    let lever = f64::from(settings.lever.max(1e-9));
    let mut motion = RigidMotion::IDENTITY;
    // Accumulated deviation from the guess, (ω · lever, τ): what damping pulls back.
    let mut total = [0.0f64; 6];
    let iterations = settings.iterations;
    let shrink = if iterations > 1 {
        (settings.final_gate / settings.initial_gate.max(1e-12))
            .max(1e-6)
            .powf(1.0 / (iterations.saturating_sub(2).max(1)) as f32)
    } else {
        1.0
    };
    let mut gate = settings.initial_gate.max(settings.final_gate);
    let mut last_normal_equations: Option<[[f64; 6]; 6]> = None;
    // Each source point moves little from one iteration to the next: the
    // surface piece it matched last bounds the search for its next match.
    let mut hints: Vec<Option<u32>> = vec![None; source.len()];
    for _ in 0..iterations {
        let c = motion.apply_f64(centre.as_dvec3());
        let mut h = [[0.0f64; 6]; 6];
        let mut g = [0.0f64; 6];
        let mut weight_sum = 0.0;
        for (&(s, n_s), hint) in source.iter().zip(&mut hints) {
            let s = motion.apply_f64(s.as_dvec3());
            let n_s = motion.rotation * n_s.as_dvec3();
            let Some((q, n_q)) = target.closest_with_normal_near(s.as_vec3(), gate, hint) else {
                continue;
            };
            let n_q = n_q.as_dvec3();
            if n_s.dot(n_q) < f64::from(settings.min_normal_cos) {
                continue;
            }
            let r = (q.as_dvec3() - s).dot(n_q);
            // Tukey's biweight within the gate.
            let u = r / f64::from(gate);
            if u.abs() >= 1.0 {
                continue;
            }
            let w = (1.0 - u * u).powi(2);
            let row = plane_row(s, n_q, c, lever);
            for i in 0..6 {
                g[i] += w * row[i] * r;
                for j in 0..6 {
                    h[i][j] += w * row[i] * row[j];
                }
            }
            weight_sum += w;
        }
        if weight_sum <= 0.0 {
            break;
        }
        // The condition reported is the last iteration's: decomposed once, after the loop.
        last_normal_equations = Some(h);
        let lambda = settings.damping * weight_sum;
        for i in 0..6 {
            h[i][i] += lambda;
            g[i] -= lambda * total[i];
        }
        let (x, _) = solve_symmetric(&h, &g, 1e-9);
        if !x.iter().all(|v| v.is_finite()) {
            break;
        }
        for i in 0..6 {
            total[i] += x[i];
        }
        let omega = DVec3::new(x[0], x[1], x[2]) / lever;
        let step = RigidMotion::about(
            c,
            if omega.length_squared() > 0.0 {
                DQuat::from_scaled_axis(omega)
            } else {
                DQuat::IDENTITY
            },
            DVec3::new(x[3], x[4], x[5]),
        );
        motion = step.after(&motion);
        gate = (gate * shrink).max(settings.final_gate);
    }
    if !motion.is_finite() {
        return IcpFit::none();
    }
    let condition = last_normal_equations.map_or(0.0, |h| {
        let e = SymmetricEigen::new(&h);
        if e.values[5] > 0.0 {
            (e.values[0] / e.values[5]).max(0.0)
        } else {
            0.0
        }
    });
    let unseen = patch_unseen(source, centre, settings.lever, settings.damping);
    // Score the final pose with the final gate.
    let (mut inliers, mut sum) = (0usize, 0.0f64);
    for (&(s, n_s), hint) in source.iter().zip(&mut hints) {
        let s = motion.apply(s);
        let n_s = motion.rotate(n_s);
        if let Some((q, n_q)) = target.closest_with_normal_near(s, settings.final_gate, hint)
            && n_s.dot(n_q) >= settings.min_normal_cos
        {
            let r = f64::from((q - s).dot(n_q));
            inliers += 1;
            sum += r * r;
        }
    }
    IcpFit {
        motion,
        residual: if inliers > 0 {
            (sum / inliers as f64).sqrt() as f32
        } else {
            f32::INFINITY
        },
        inlier_share: inliers as f32 / source.len() as f32,
        condition,
        unseen,
    }
}

/// Radius over which [`patch_unseen`] averages normals, as a share of the
/// lever (about the patch radius): a few triangles across, so that the
/// vertex noise of a reconstruction averages out and the limb's shape stays.
const SMOOTHING_SHARE: f32 = 0.35;

/// One row of the point-to-plane linearisation, `[(p − c) × n / lever, n]`:
/// a small turn (as an arc at `lever`) and shift about `centre` move `point`
/// along its unit `normal` by the row's dot product with them.
pub(crate) fn plane_row(point: DVec3, normal: DVec3, centre: DVec3, lever: f64) -> [f64; 6] {
    let arm = (point - centre).cross(normal) / lever;
    [arm.x, arm.y, arm.z, normal.x, normal.y, normal.z]
}

/// Adds `row`'s outer product to the normal equations `h`.
pub(crate) fn add_outer(h: &mut [[f64; 6]; 6], row: &[f64; 6]) {
    for i in 0..6 {
        for j in 0..6 {
            h[i][j] += row[i] * row[j];
        }
    }
}

/// How much of a patch's least-seen rigid motion (about `centre`) damping of
/// weight `damping` per point decides, 0..1: `λ / (μ + λ)` for the smallest
/// eigenvalue `μ` of the point-to-plane normal equations and the damping's
/// `λ`. A plane, a cylinder or a sphere give 1 (they cannot see sliding
/// over themselves); a corner gives about 0.
///
/// The normals are first averaged over [`SMOOTHING_SHARE`] of `lever`:
/// vertex noise scatters a cylinder's normals, which then seem to see along
/// its axis. (With the fit's own normals, 2 mm of noise took a limb's
/// share from 0.95 to 0.3, and a point that slid 300 mm stayed confident.)
#[must_use]
pub fn patch_unseen(source: &[(Vec3, Vec3)], centre: Vec3, lever: f32, damping: f64) -> f32 {
    let lever_f64 = f64::from(lever.max(1e-9));
    let radius2 = (SMOOTHING_SHARE * lever).powi(2);
    let c = centre.as_dvec3();
    let mut h = [[0.0f64; 6]; 6];
    let mut count = 0.0;
    for &(p, _) in source {
        let n = source
            .iter()
            .filter(|(q, _)| q.distance_squared(p) <= radius2)
            .map(|&(_, n)| n)
            .sum::<Vec3>()
            .normalize_or_zero()
            .as_dvec3();
        if n == DVec3::ZERO {
            continue;
        }
        add_outer(&mut h, &plane_row(p.as_dvec3(), n, c, lever_f64));
        count += 1.0;
    }
    let lambda = damping * count;
    if count == 0.0 || lambda <= 0.0 {
        return if count == 0.0 { 1.0 } else { 0.0 };
    }
    let weakest = SymmetricEigen::new(&h).values[0].max(0.0);
    (lambda / (weakest + lambda)) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    /// An analytic target: the plane z = 0, the cylinder x² + y² = r², the
    /// sphere |p| = r, or the corner of the positive octant (its three faces).
    enum Shape {
        Plane,
        Cylinder(f32),
        Sphere(f32),
        Corner,
    }

    impl IcpTarget for Shape {
        fn closest_with_normal(&self, p: Vec3, max: f32) -> Option<(Vec3, Vec3)> {
            let (q, n) = match self {
                Shape::Plane => (Vec3::new(p.x, p.y, 0.0), Vec3::Z),
                Shape::Cylinder(r) => {
                    let radial = Vec3::new(p.x, p.y, 0.0).normalize_or_zero();
                    (radial * *r + Vec3::Z * p.z, radial)
                }
                Shape::Sphere(r) => {
                    let n = p.normalize_or_zero();
                    (n * *r, n)
                }
                Shape::Corner => {
                    let on_face = |axis: usize| {
                        let mut q = p.max(Vec3::ZERO);
                        q[axis] = 0.0;
                        let mut n = Vec3::ZERO;
                        n[axis] = 1.0;
                        (q, n)
                    };
                    [0, 1, 2]
                        .map(on_face)
                        .into_iter()
                        .min_by(|a, b| a.0.distance(p).total_cmp(&b.0.distance(p)))?
                }
            };
            (q.distance(p) <= max).then_some((q, n))
        }
    }

    fn settings() -> IcpSettings {
        IcpSettings {
            iterations: 12,
            initial_gate: 0.05,
            final_gate: 0.01,
            min_normal_cos: 0.5,
            damping: 1e-4,
            lever: 0.1,
        }
    }

    /// A patch of the shape around `centre`, displaced by `offset`.
    fn patch(shape: &Shape, centre: Vec3, offset: RigidMotion) -> Vec<(Vec3, Vec3)> {
        let mut out = Vec::new();
        for i in -5i32..=5 {
            for j in -5..=5 {
                let (u, v) = (i as f32 * 0.01, j as f32 * 0.01);
                let (p, n) = match shape {
                    Shape::Plane => (centre + Vec3::new(u, v, 0.0), Vec3::Z),
                    Shape::Cylinder(r) => {
                        let a = u / r;
                        let n = Vec3::new(a.cos(), a.sin(), 0.0);
                        (n * *r + Vec3::Z * (centre.z + v), n)
                    }
                    Shape::Sphere(r) => {
                        let n = Vec3::new(u, v, 1.0).normalize();
                        (n * *r, n)
                    }
                    Shape::Corner => {
                        // The grid folded onto the three faces, a third each.
                        let (u, v) = (u.abs() + 0.005, v.abs() + 0.005);
                        match (i + j).rem_euclid(3) {
                            0 => (Vec3::new(0.0, u, v), Vec3::X),
                            1 => (Vec3::new(u, 0.0, v), Vec3::Y),
                            _ => (Vec3::new(u, v, 0.0), Vec3::Z),
                        }
                    }
                };
                out.push((offset.apply(p), offset.rotate(n)));
            }
        }
        out
    }

    #[test]
    fn recovers_a_small_motion_on_a_well_conditioned_patch() {
        let shape = Shape::Sphere(0.1);
        let offset = RigidMotion::about(
            DVec3::new(0.0, 0.0, 0.1),
            DQuat::from_rotation_x(0.05),
            DVec3::new(0.004, -0.003, 0.006),
        );
        let source = patch(&shape, Vec3::ZERO, offset);
        let fit = fit_patch(&source, offset.apply(Vec3::Z * 0.1), &shape, &settings());
        // The sphere sees translation, not rotation about its centre: check what it sees.
        for &(s, _) in &source {
            let back = fit.motion.apply(s);
            assert!((back.length() - 0.1).abs() < 2e-4, "{back}");
        }
        assert!(fit.inlier_share > 0.99 && fit.residual < 1e-4, "{fit:?}");
    }

    #[test]
    fn a_plane_cannot_slide_and_keeps_its_guess() {
        let shape = Shape::Plane;
        let lifted = RigidMotion {
            rotation: DQuat::IDENTITY,
            translation: DVec3::new(0.0, 0.0, 0.005),
        };
        let source = patch(&shape, Vec3::ZERO, lifted);
        let fit = fit_patch(&source, Vec3::Z * 0.005, &shape, &settings());
        let moved = fit.motion.apply(Vec3::Z * 0.005);
        assert!(moved.z.abs() < 1e-4, "{moved}");
        // No in-plane slide: the data cannot see it and the damping holds the guess.
        assert!(moved.truncate().length() < 1e-6, "{moved}");
        assert!(fit.condition < 1e-6, "{}", fit.condition);
        assert!(fit.unseen > 0.99, "{}", fit.unseen);
        assert!(fit.motion.is_finite());
    }

    #[test]
    fn a_cylinder_keeps_its_axial_position() {
        let shape = Shape::Cylinder(0.04);
        let off = RigidMotion {
            rotation: DQuat::IDENTITY,
            translation: DVec3::new(0.003, 0.0, 0.0),
        };
        let source = patch(&shape, Vec3::ZERO, off);
        let start = off.apply(Vec3::new(0.04, 0.0, 0.0));
        let fit = fit_patch(&source, start, &shape, &settings());
        let end = fit.motion.apply(start);
        assert!((end.x - 0.04).abs() < 2e-4, "{end}");
        assert!(end.z.abs() < 1e-6, "axial slide {end}");
        assert!(fit.condition < 1e-3);
        assert!(fit.unseen > 0.99, "{}", fit.unseen);
    }

    #[test]
    fn a_corner_sees_every_motion_and_says_so() {
        let shape = Shape::Corner;
        let offset = RigidMotion::about(
            DVec3::ZERO,
            DQuat::from_rotation_z(0.02),
            DVec3::new(0.002, -0.003, 0.001),
        );
        let source = patch(&shape, Vec3::ZERO, offset);
        let centre = offset.apply(Vec3::ZERO);
        let fit = fit_patch(&source, centre, &shape, &settings());
        assert!(fit.motion.apply(centre).length() < 2e-4, "{fit:?}");
        assert!(fit.unseen < 0.1, "{fit:?}");
        // The same patch on a sphere cannot see it slide over it.
        let sphere = Shape::Sphere(0.1);
        let on_sphere = patch(&sphere, Vec3::ZERO, RigidMotion::IDENTITY);
        let fit = fit_patch(&on_sphere, Vec3::Z * 0.1, &sphere, &settings());
        assert!(fit.unseen > 0.99, "{fit:?}");
    }

    #[test]
    fn noise_on_a_cylinder_does_not_make_it_seem_to_see_along_its_axis() {
        let shape = Shape::Cylinder(0.04);
        let start = Vec3::new(0.04, 0.0, 0.0);
        let clean = patch(&shape, Vec3::ZERO, RigidMotion::IDENTITY);
        // Normals tilted at random by about 0.2 rad: 2 mm of vertex noise on 1 cm facets.
        let mut state = 7u32;
        let mut jitter = || {
            state = state.wrapping_mul(1_664_525).wrapping_add(1_013_904_223);
            (state >> 8) as f32 / (1u32 << 24) as f32 - 0.5
        };
        let noisy: Vec<(Vec3, Vec3)> = clean
            .iter()
            .map(|&(p, n)| {
                (
                    p,
                    (n + Vec3::new(jitter(), jitter(), jitter()) * 0.4).normalize(),
                )
            })
            .collect();
        let damping = 0.02;
        // What the unsmoothed normals claim: a smoothing radius too small to reach a neighbour.
        let raw_share = patch_unseen(&noisy, start, 1e-4, damping);
        let smoothed = patch_unseen(&noisy, start, 0.05, damping);
        assert!(smoothed > 0.8, "smoothed {smoothed}, raw {raw_share}");
        assert!(raw_share < smoothed, "smoothed {smoothed}, raw {raw_share}");
        // A corner stays seen after smoothing.
        let corner = patch(&Shape::Corner, Vec3::ZERO, RigidMotion::IDENTITY);
        let seen = patch_unseen(&corner, Vec3::ZERO, 0.05, damping);
        assert!(seen < 0.6, "corner {seen}, cylinder {smoothed}");
    }

    #[test]
    fn degenerate_inputs_never_give_nan() {
        let fit = fit_patch(&[], Vec3::ZERO, &Shape::Plane, &settings());
        assert_eq!(fit.motion, RigidMotion::IDENTITY);
        let few = [(Vec3::new(0.0, 0.0, 0.002), Vec3::Z); 2];
        let fit = fit_patch(&few, Vec3::ZERO, &Shape::Plane, &settings());
        assert!(fit.motion.is_finite() && fit.residual.is_finite());
        // Normals that all disagree: no inliers, no motion.
        let flipped = [(Vec3::new(0.0, 0.0, 0.002), -Vec3::Z); 8];
        let fit = fit_patch(&flipped, Vec3::ZERO, &Shape::Plane, &settings());
        assert_eq!(fit.motion, RigidMotion::IDENTITY);
        assert_eq!(fit.inlier_share, 0.0);
        assert_eq!(fit.unseen, 1.0);
    }
}
