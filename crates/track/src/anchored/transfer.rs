//! Carrying one anchored point from the last mesh of a topology segment onto
//! the first mesh of the next: predict the old patch forward with its own
//! recent motion, register it rigidly onto the new mesh, carry the point
//! through both, and snap it with its normal; then register the patch the
//! point had on its reference frame, and take that when it fits as well.

use glam::Vec3;
use voltrack_core::SurfaceLocation;

use super::history::VertexAdjacency;
use super::icp::{IcpFit, IcpSettings, fit_patch};
use super::surface::{Surface, face_normal};
use super::unseen::UnseenDrift;
use crate::geometry::{RigidMotion, fit_rigid};
use voltrack_spatial::SurfaceQuery;

/// Tolerances of a transfer, mesh units (see [`TransferSettings::for_body`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransferSettings {
    /// Geodesic patch radius around the point: large enough to see the
    /// limb's curvature (smaller patches slide), small enough to be rigid.
    pub patch_radius: f32,
    /// Patch vertices used in the fit (an even subsample of the patch).
    pub patch_points: usize,
    /// The registration.
    pub icp: IcpSettings,
    /// Smallest cosine between expected and found normals when snapping.
    pub snap_min_cos: f32,
    /// How far along its normal a snap looks for a compatible surface.
    pub snap_search: f32,
    /// Frames of the old segment averaged (rigidly aligned) to take noise
    /// off the point's last position before carrying it.
    pub denoise_frames: usize,
    /// Radius of the coarse patch fitted first when the old segment has a
    /// single frame, as a multiple of `patch_radius` (1 or less: none).
    pub coarse_patch_factor: f32,
    /// Farthest a transfer's given start may be from where the point rides
    /// and still be taken (see [`transfer_with_references`]).
    pub start_gate: f32,
    /// Without per-vertex history, how much of the coarse patch's correction
    /// of the point is taken off as registration error (see [`deadband`]).
    /// The anchored Snap stage keeps both deadbands only in a run of meshes
    /// rebuilt every frame, and sets them to zero elsewhere.
    pub coarse_deadband: f32,
    /// The same for the small patch's correction of a blind fit, in full
    /// for a wholly blind one, none at or below [`VELOCITY_BLIND_FLOOR`].
    pub patch_deadband: f32,
}

impl TransferSettings {
    /// Settings for a body whose largest extent is `body_size` mesh units
    /// (about 1.75 for a standing adult in metres): a 10 cm patch, 5 mm
    /// final gate and 60° normal gate at that size.
    #[must_use]
    pub fn for_body(body_size: f32) -> Self {
        let s = body_size.max(1e-6);
        let patch_radius = 0.057 * s;
        Self {
            patch_radius,
            patch_points: 120,
            icp: IcpSettings {
                iterations: 8,
                initial_gate: 0.02 * s,
                final_gate: 0.003 * s,
                min_normal_cos: 0.5,
                damping: 0.02,
                lever: patch_radius,
            },
            snap_min_cos: 0.3,
            snap_search: 0.015 * s,
            denoise_frames: 3,
            coarse_patch_factor: 2.0,
            // 2.6 mm at 1.75 m: the anchoring jitter of 1–2 mm vertex noise
            // (1.3 and 2.4 mm at the median on the report's seg-5 takes);
            // twice that let skin that stretched under a neighbourhood carry
            // points off (`docs/accuracy-report.md`).
            start_gate: 0.0015 * s,
            // 1.75 mm and 0.9 mm at 1.75 m: above the few tenths of a
            // millimetre by which two rebuilds of a still limb register,
            // well below a walking limb's misprediction (5–90 mm a frame).
            // Of 1 and 2 ‰ for the coarse patch (0.5 ‰ on a few takes) and
            // 0, 0.25 and 0.5 ‰ for the small one, on takes rebuilt every
            // frame, these did best on the whole (`docs/accuracy-report.md`).
            coarse_deadband: 0.001 * s,
            patch_deadband: 0.0005 * s,
        }
    }

    /// These settings with both deadbands off: corrections taken whole.
    #[must_use]
    pub fn without_deadband(self) -> Self {
        Self {
            coarse_deadband: 0.0,
            patch_deadband: 0.0,
            ..self
        }
    }
}

/// The old segment a point is carried from.
#[derive(Debug, Clone, Copy)]
pub struct OldSegment<'a> {
    /// Vertex positions of the last frames of the old topology, newest first.
    pub frames: &'a [&'a [Vec3]],
    /// Its triangles.
    pub triangles: &'a [[u32; 3]],
    /// Its vertex adjacency.
    pub adjacency: &'a VertexAdjacency,
}

/// A carried point.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transferred {
    /// Its position on the new mesh.
    pub point: Vec3,
    /// Its new anchor.
    pub location: SurfaceLocation,
    /// Distance from the carried position to the new surface, mesh units.
    pub snap_distance: f32,
    /// Cosine between the carried normal and the new surface's normal there.
    pub normal_cos: f32,
    /// The patch's motion from the last old frame to the new one.
    pub motion: RigidMotion,
    /// The registration's own figures.
    pub fit: IcpFit,
    /// How much of its least-seen motion the registration could not see,
    /// 0..1: the smaller of the small patch's and (where it was fitted) the
    /// coarse patch's [`IcpFit::unseen`].
    pub unseen_share: f32,
    /// The point's (denoised) position on the last old frame.
    pub start: Vec3,
    /// Its surface normal there.
    pub start_normal: Vec3,
    /// How far the point may have drifted along motions its registrations
    /// could not see, since the calibration placed it.
    pub unseen: UnseenDrift,
}

/// Carries a point from `start` (normal `start_normal`) with `motion` and
/// snaps it with its normal: how a point is moved by its partner's patch
/// motion when its own registration is not to be trusted.
#[must_use]
pub fn carry_with(
    motion: RigidMotion,
    start: Vec3,
    start_normal: Vec3,
    fit: IcpFit,
    surface: &Surface<'_>,
    settings: &TransferSettings,
) -> Option<Transferred> {
    let carried = motion.apply(start);
    let expected = motion.rotate(start_normal);
    let snap = surface.snap_with_normal(
        carried,
        expected,
        settings.snap_min_cos,
        settings.snap_search,
    )?;
    Some(Transferred {
        point: snap.point,
        location: snap.location,
        snap_distance: snap.distance,
        normal_cos: snap.normal_cos,
        motion,
        unseen_share: fit.unseen,
        fit,
        start,
        start_normal,
        unseen: UnseenDrift::default(),
    })
}

/// `fitted` with its correction of `point` from `raw` shrunk by `band`
/// (mesh units): none of a correction under it, and the rest of a larger one
/// less it (soft thresholding), rotation and translation alike.
///
/// Rebuilt every frame, a point has no history and no reference that holds:
/// each registration's error is added to it, frame after frame. Two rebuilds
/// of a still limb register a few tenths of a millimetre apart, and on a
/// limb, whose slide along itself a fit sees weakly, such errors do not
/// average out: a still leg slid 30 mm up itself over 270 frames, where the
/// published method's closest point (which never moves along the surface)
/// stayed put. A correction under the deadband is more likely that error
/// than a motion, so the point is only snapped; a real misprediction (mm to
/// cm on a walking limb) is taken but for the deadband.
#[must_use]
pub fn deadband(raw: &RigidMotion, fitted: &RigidMotion, point: Vec3, band: f32) -> RigidMotion {
    let correction = fitted.apply(point).distance(raw.apply(point));
    if correction <= band {
        return *raw;
    }
    raw.towards(fitted, f64::from(1.0 - band / correction), point.as_dvec3())
}

/// A blind share at or below which a transfer's motion is kept whole as the
/// next frame's prediction (see [`Transferred::velocity`]); from it to a
/// wholly blind fit the share kept falls to none. Of 0.5, 0.6, 0.8 and 0.9
/// on the report's takes rebuilt every frame, 0.6 gave the most
/// (`docs/accuracy-report.md`).
pub const VELOCITY_BLIND_FLOOR: f32 = 0.6;

impl Transferred {
    /// The motion that predicts the next frame where nothing else does (a
    /// mesh rebuilt every frame): this transfer's motion, as far as its
    /// registration saw it. Along a motion the fit was blind to (a limb's
    /// slide along itself) the motion is only the prediction it started
    /// from; repeated as the next prediction, an error made there once
    /// would repeat on every frame, since no later fit sees it either. So
    /// the motion is kept whole up to a blind share of
    /// [`VELOCITY_BLIND_FLOOR`] and shrunk towards standing still beyond,
    /// to nothing for a wholly blind fit.
    #[must_use]
    pub fn velocity(&self) -> RigidMotion {
        let seen = ((1.0 - self.unseen_share) / (1.0 - VELOCITY_BLIND_FLOOR)).clamp(0.0, 1.0);
        RigidMotion::IDENTITY.towards(&self.motion, f64::from(seen), self.start.as_dvec3())
    }
}

fn evaluate(positions: &[Vec3], triangles: &[[u32; 3]], at: SurfaceLocation) -> Option<Vec3> {
    let [i, j, k] = *triangles.get(at.triangle as usize)?;
    let p = |v: u32| positions.get(v as usize).copied();
    let w = at.barycentric;
    Some(p(i)? * w.x + p(j)? * w.y + p(k)? * w.z)
}

/// Area-weighted vertex normal from the adjacency (its neighbour list holds
/// each incident triangle's other two corners in winding order).
fn vertex_normal(positions: &[Vec3], adjacency: &VertexAdjacency, v: u32) -> Vec3 {
    let p = positions[v as usize];
    adjacency
        .neighbours(v)
        .chunks_exact(2)
        .map(|c| (positions[c[0] as usize] - p).cross(positions[c[1] as usize] - p))
        .sum::<Vec3>()
        .normalize_or_zero()
}

/// Carries the point at `location` of `old` onto `surface`. `last_motion`
/// is the prediction when the old segment has a single frame (a rebuild
/// every frame): the last transfer's [`Transferred::velocity`].
/// `None` if the location does not exist on the old mesh or the new surface
/// is empty.
#[must_use]
pub fn transfer_point(
    old: &OldSegment<'_>,
    location: SurfaceLocation,
    last_motion: Option<RigidMotion>,
    surface: &Surface<'_>,
    settings: &TransferSettings,
) -> Option<Transferred> {
    transfer_sampled(old, location, None, last_motion, surface, settings).map(|(t, _)| t)
}

/// The patch a transfer registered: its points and normals on the last old
/// frame, and the point's (denoised) position and normal there.
struct PatchSample {
    points: Vec<Vec3>,
    normals: Vec<Vec3>,
}

fn transfer_sampled(
    old: &OldSegment<'_>,
    location: SurfaceLocation,
    known_start: Option<Vec3>,
    last_motion: Option<RigidMotion>,
    surface: &Surface<'_>,
    settings: &TransferSettings,
) -> Option<(Transferred, PatchSample)> {
    let newest = *old.frames.first()?;
    let p1 = evaluate(newest, old.triangles, location)?;
    let n1 = face_normal(newest, old.triangles, location.triangle);
    let seeds = old.triangles[location.triangle as usize];
    let gathered = old.adjacency.patch(
        newest,
        &seeds,
        p1,
        settings.patch_radius,
        settings.patch_points * 12,
    );
    let stride = gathered.len().div_ceil(settings.patch_points.max(1)).max(1);
    let patch: Vec<u32> = gathered.iter().step_by(stride).copied().collect();
    let at = |frame: &[Vec3]| -> Vec<Vec3> { patch.iter().map(|&v| frame[v as usize]).collect() };
    let now = at(newest);

    // The patch's own motion predicts where it is on the new frame: quadratic
    // per vertex with three frames, linear with two, each made one rigid fit so
    // vertex noise averages out over the patch. A history with a jump in it
    // (a glitch, a looped animation) mispredicts, so the simpler predictions
    // are tried in turn when a registration from one finds little to match.
    let extrapolate = |order: usize| -> Option<RigidMotion> {
        let q: Vec<Vec3> = match (order, old.frames) {
            (2, [v1, v2, v3, ..]) => patch
                .iter()
                .map(|&v| {
                    let v = v as usize;
                    3.0 * v1[v] - 3.0 * v2[v] + v3[v]
                })
                .collect(),
            (1, [v1, v2, ..]) => patch
                .iter()
                .map(|&v| 2.0 * v1[v as usize] - v2[v as usize])
                .collect(),
            _ => return None,
        };
        fit_rigid(&now, &q)
    };
    let (quadratic, linear) = (extrapolate(2), extrapolate(1));
    // Quadratic and linear disagree by the acceleration over one frame; far
    // more than that means the older frame is not to be trusted.
    let quadratic = quadratic.filter(|q| {
        linear.is_none_or(|l| q.apply(p1).distance(l.apply(p1)) <= 0.5 * settings.icp.initial_gate)
    });
    let mut predictions: Vec<RigidMotion> = Vec::with_capacity(4);
    for candidate in [quadratic, linear, last_motion, Some(RigidMotion::IDENTITY)]
        .into_iter()
        .flatten()
    {
        if !predictions.contains(&candidate) {
            predictions.push(candidate);
        }
    }

    // Average the point's last positions in the patch's frame: per-frame
    // vertex noise would otherwise be carried into the new anchor each rebuild.
    let mut sum = p1.as_dvec3();
    let mut count = 1.0;
    for frame in old
        .frames
        .iter()
        .skip(1)
        .take(settings.denoise_frames.saturating_sub(1))
    {
        if let (Some(p), Some(align)) = (
            evaluate(frame, old.triangles, location),
            fit_rigid(&at(frame), &now),
        ) {
            sum += align.apply_f64(p.as_dvec3());
            count += 1.0;
        }
    }
    let denoised = (sum / count).as_vec3();
    // Where its anchoring put the point, carried by its neighbourhood
    // ([`super::origin`]), is free of the anchoring frame's jitter; farther
    // from where it rides than jitter puts it, the neighbourhood did not
    // move rigidly.
    let start = known_start
        .filter(|s| s.distance(denoised) <= settings.start_gate)
        .unwrap_or(denoised);

    let normals: Vec<Vec3> = patch
        .iter()
        .map(|&v| vertex_normal(newest, old.adjacency, v))
        .collect();
    let register = |points: &[Vec3],
                    normals: &[Vec3],
                    icp: &IcpSettings,
                    prediction: &RigidMotion|
     -> (RigidMotion, IcpFit) {
        let source: Vec<(Vec3, Vec3)> = points
            .iter()
            .zip(normals)
            .filter(|(_, n)| **n != Vec3::ZERO)
            .map(|(&p, &n)| (prediction.apply(p), prediction.rotate(n)))
            .collect();
        let centre = prediction.apply(start);
        let mut fit = fit_patch(&source, centre, surface, icp);
        // A fit that ran off (onto the other arm, the torso) is worse than the
        // prediction: keep the prediction and let the confidence say so.
        if fit.motion.apply(centre).distance(centre) > icp.initial_gate || fit.inlier_share < 0.25 {
            fit.motion = RigidMotion::IDENTITY;
            fit.inlier_share = fit.inlier_share.min(0.2);
        }
        (fit.motion.after(prediction), fit)
    };
    // A limb is nearly a cylinder: the small patch cannot see sliding along
    // it or turning about it, and there the prediction stands. A larger
    // patch reaches the limb's changes of shape (a joint, the hand) and sees
    // those motions, coarsely: fitted first, it is the small patch's prediction.
    // Only without per-vertex history (a rebuild every frame): with it, the
    // history predicts those motions better than a patch that is not rigid.
    let coarse = (linear.is_none() && settings.coarse_patch_factor > 1.0).then(|| {
        let coarse_factor = settings.coarse_patch_factor;
        let radius = settings.patch_radius * coarse_factor;
        let gathered = old.adjacency.patch(
            newest,
            &seeds,
            p1,
            radius,
            settings.patch_points * 12 * (coarse_factor * coarse_factor).ceil() as usize,
        );
        let stride = gathered
            .len()
            .div_ceil(settings.patch_points.max(1) * 2)
            .max(1);
        let vertices: Vec<u32> = gathered.iter().step_by(stride).copied().collect();
        let points: Vec<Vec3> = vertices.iter().map(|&v| newest[v as usize]).collect();
        let normals: Vec<Vec3> = vertices
            .iter()
            .map(|&v| vertex_normal(newest, old.adjacency, v))
            .collect();
        let icp = IcpSettings {
            lever: radius,
            ..settings.icp
        };
        (points, normals, icp)
    });
    // Each candidate: the motion, the small patch's fit, and the unseen step
    // (see `UnseenDrift`): how far the fits moved the point off the raw
    // prediction, times the share of the motion neither patch could see.
    let mut best: Option<(RigidMotion, IcpFit, f32, f32)> = None;
    for raw in &predictions {
        let (prediction, coarse_unseen) = match &coarse {
            Some((points, normals, icp)) => {
                let (motion, fit) = register(points, normals, icp, raw);
                if fit.inlier_share >= 0.5 {
                    let motion = deadband(raw, &motion, start, settings.coarse_deadband);
                    (motion, fit.unseen)
                } else {
                    (*raw, 1.0)
                }
            }
            None => (*raw, 1.0),
        };
        let (mut motion, fit) = register(&now, &normals, &settings.icp, &prediction);
        if linear.is_none() {
            // Only a blind fit's correction: where the patch sees, its fit
            // is sound and a deadband would only make it lag.
            let blind = ((fit.unseen.min(coarse_unseen) - VELOCITY_BLIND_FLOOR)
                / (1.0 - VELOCITY_BLIND_FLOOR))
                .clamp(0.0, 1.0);
            motion = deadband(&prediction, &motion, start, blind * settings.patch_deadband);
        }
        let correction = motion.apply(start).distance(raw.apply(start));
        let step = correction * fit.unseen.min(coarse_unseen);
        let good = fit.inlier_share >= 0.5;
        if best.is_none_or(|(_, b, _, _)| fit.inlier_share > b.inlier_share) {
            best = Some((motion, fit, step, fit.unseen.min(coarse_unseen)));
        }
        if good {
            break;
        }
    }
    let (motion, fit, step, unseen_share) =
        best.unwrap_or((RigidMotion::IDENTITY, IcpFit::none(), 0.0, 1.0));
    let mut carried = carry_with(motion, start, n1, fit, surface, settings)?;
    carried.unseen_share = unseen_share;
    // Without per-vertex history the prediction is the last transfer's
    // motion, and its error where the fit is blind repeats.
    carried.unseen = UnseenDrift::step(step, linear.is_none());
    let kept: Vec<usize> = (0..now.len())
        .filter(|&i| normals[i] != Vec3::ZERO)
        .collect();
    Some((
        carried,
        PatchSample {
            points: kept.iter().map(|&i| now[i]).collect(),
            normals: kept.iter().map(|&i| normals[i]).collect(),
        },
    ))
}

/// A point's patch as it was on its reference frame (its keyframe), with
/// where each patch point lies on the current mesh.
///
/// Registering each new mesh against the last one adds every registration's
/// error to the point: over hundreds of rebuilds the points random-walk, even
/// on a part that does not move. Registering against the reference instead
/// bounds the error by one registration's, as long as the patch keeps the
/// reference's shape; when it stops fitting (the patch deforms: a joint
/// bends), the last mesh becomes the new reference.
#[derive(Debug, Clone, PartialEq)]
pub struct PatchReference {
    /// The patch's points on the reference frame.
    points: Vec<Vec3>,
    /// Their unit normals there.
    normals: Vec<Vec3>,
    /// The tracked point on the reference frame, and its normal.
    point: Vec3,
    normal: Vec3,
    /// Each patch point's place on the current topology (moved by the
    /// registration that placed the point), so the patch rides the surface
    /// within a topology segment as the point does.
    anchors: Vec<Option<SurfaceLocation>>,
    /// The point's unseen drift on the reference frame.
    unseen: UnseenDrift,
}

impl PatchReference {
    /// The reference's points and normals moved by `motion`, anchored on `surface`.
    fn anchored(
        points: Vec<Vec3>,
        normals: Vec<Vec3>,
        point: Vec3,
        normal: Vec3,
        unseen: UnseenDrift,
        motion: &RigidMotion,
        surface: &Surface<'_>,
        settings: &TransferSettings,
    ) -> Self {
        let anchors = points
            .iter()
            .map(|&p| {
                surface
                    .index
                    .project_point_with_max_dist(motion.apply(p), settings.icp.initial_gate)
                    .map(|hit| hit.location())
            })
            .collect();
        Self {
            points,
            normals,
            point,
            normal,
            anchors,
            unseen,
        }
    }

    /// The same reference, anchored where `motion` puts it on `surface`.
    fn reanchored(
        &self,
        motion: &RigidMotion,
        surface: &Surface<'_>,
        settings: &TransferSettings,
    ) -> Self {
        Self::anchored(
            self.points.clone(),
            self.normals.clone(),
            self.point,
            self.normal,
            self.unseen,
            motion,
            surface,
            settings,
        )
    }

    /// The rigid motion from the reference frame to `frame` (the last old
    /// frame), through the anchors; `None` with too few of them.
    fn motion_to(&self, frame: &[Vec3], triangles: &[[u32; 3]]) -> Option<RigidMotion> {
        let (from, to): (Vec<Vec3>, Vec<Vec3>) = self
            .points
            .iter()
            .zip(&self.anchors)
            .filter_map(|(&p, a)| Some((p, evaluate(frame, triangles, (*a)?)?)))
            .unzip();
        (from.len() * 2 >= self.points.len().max(6)).then(|| fit_rigid(&from, &to))?
    }
}

/// A point's reference patches: its origin, the patch it had on the first
/// mesh it was carried from (where its error is the calibration's), and the
/// latest one, which stands in while the origin does not fit.
///
/// A single reference, replaced by the last mesh's patch whenever it stops
/// fitting, is replaced at many rebuilds on blended skin, and each
/// replacement adds one registration's error. The origin is kept instead, and
/// registered whenever the latest reference stops fitting: it fits again
/// when the body comes back to a shape like its first (a gait cycle, a part
/// at rest), and then takes the point back to within one registration of
/// where it started.
///
/// They also keep the point's [`UnseenDrift`]: each transfer adds its step,
/// and a reference that fits takes the point back to the drift it had on
/// the reference's frame, in the share of the motion its own fit saw.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PatchReferences {
    /// The first reference, kept for the whole take.
    pub origin: Option<PatchReference>,
    /// The latest reference, while the origin does not fit; `None` while it does.
    pub recent: Option<PatchReference>,
    /// The point's unseen drift now: none where the calibration placed it.
    pub unseen: UnseenDrift,
}

/// How much worse than the registration from the last mesh a registration
/// of the reference may fit and still be taken: its inlier share may be this
/// much lower (about five of a hundred patch points)...
const REFERENCE_INLIER_SLACK: f32 = 0.05;
/// ...and its residual this many times higher. Two equally good fits of
/// about a hundred points differ in squared residual by about 14 % (one
/// standard deviation, sqrt(2/n)): 1.2 (1.44 squared) is three of them.
const REFERENCE_RESIDUAL_RATIO: f32 = 1.2;

/// What registering one reference gave, with the motion from its frame to
/// the new mesh that its anchors are to be moved by (so that only the
/// references kept are anchored again).
enum Registered {
    /// It fits and agrees: the point carried through it, and its registered motion.
    Taken(Box<Transferred>, RigidMotion),
    /// It does not: where the last mesh's registration puts it.
    Kept(RigidMotion),
}

/// Registers `reference` from where `chained` put the point; `None` when
/// its anchors on the last old frame are too few to place it.
fn register_reference(
    reference: &PatchReference,
    chained: &Transferred,
    old: &OldSegment<'_>,
    surface: &Surface<'_>,
    settings: &TransferSettings,
) -> Option<Registered> {
    let newest = *old.frames.first()?;
    let to_old = reference.motion_to(newest, old.triangles)?;
    let guess = chained.motion.after(&to_old);
    let source: Vec<(Vec3, Vec3)> = reference
        .points
        .iter()
        .zip(&reference.normals)
        .map(|(&p, &n)| (guess.apply(p), guess.rotate(n)))
        .collect();
    let centre = guess.apply(reference.point);
    let fit = fit_patch(&source, centre, surface, &settings.icp);
    let ran_off = fit.motion.apply(centre).distance(centre) > settings.icp.initial_gate;
    let fits = !ran_off
        && fit.inlier_share >= 0.5
        && fit.inlier_share >= chained.fit.inlier_share - REFERENCE_INLIER_SLACK
        && fit.residual <= REFERENCE_RESIDUAL_RATIO * chained.fit.residual;
    if fits {
        let total = fit.motion.after(&guess);
        let step = total.after(&to_old.inverse());
        // Both start from the same place and see the same surface: further
        // apart than the registration's own precision, one of them slid,
        // and a reference that no longer fits is the likelier one.
        let agree = total
            .apply(reference.point)
            .distance(chained.motion.apply(chained.start))
            <= settings.icp.final_gate;
        if agree
            && let Some(carried) = carry_with(
                step,
                to_old.apply(reference.point),
                to_old.rotate(reference.normal),
                fit,
                surface,
                settings,
            )
        {
            return Some(Registered::Taken(Box::new(carried), total));
        }
    }
    Some(Registered::Kept(guess))
}

/// [`transfer_point`] with reference patches: the point is carried from the
/// last mesh as there, then its latest reference and, failing that, its
/// origin are registered from where that put it, and the first that fits
/// about as well is taken. Returns the carried point and the references for
/// the next rebuild: the origin re-anchored (the last mesh's patch on the
/// first transfer), and the latest one: re-anchored when it was taken, none
/// when the origin was, the last mesh's patch when neither fits. `start` is
/// the point's last position where the caller knows it better than its
/// anchor's evaluation (an [`AnchorOrigin`](super::AnchorOrigin) carried
/// to the last frame); it is taken when within
/// [`TransferSettings::start_gate`] of it.
#[must_use]
pub fn transfer_with_references(
    old: &OldSegment<'_>,
    location: SurfaceLocation,
    start: Option<Vec3>,
    last_motion: Option<RigidMotion>,
    references: &PatchReferences,
    surface: &Surface<'_>,
    settings: &TransferSettings,
) -> Option<(Transferred, PatchReferences)> {
    let (mut chained, sample) =
        transfer_sampled(old, location, start, last_motion, surface, settings)?;
    let before = references.unseen;
    let chained_drift = before.then(chained.unseen);
    chained.unseen = chained_drift;
    let last_patch = || {
        PatchReference::anchored(
            sample.points.clone(),
            sample.normals.clone(),
            chained.start,
            chained.start_normal,
            before,
            &chained.motion,
            surface,
            settings,
        )
    };
    // A reference's fit takes the point back to where the reference had it
    // in what it saw; where it was blind, the chained guess it started from stands.
    let through = |mut carried: Transferred, reference: &PatchReference| {
        let drift = chained_drift.towards(reference.unseen, 1.0 - carried.fit.unseen);
        carried.unseen = drift;
        // It started where the chained transfer put the point: what that
        // (with its coarse patch) could not see, the reference did not either.
        carried.unseen_share = chained.unseen_share;
        (carried, drift)
    };
    let Some(origin) = &references.origin else {
        // No origin yet: the first transfer, where the last mesh's patch is
        // where the point's error is the calibration's (or one whose anchors
        // were lost, and the last mesh's patch is the best there is).
        let next = PatchReferences {
            origin: Some(last_patch()),
            recent: None,
            unseen: chained_drift,
        };
        return Some((chained, next));
    };
    // The latest reference first: while it fits, the origin only rides along.
    if let Some(recent) = &references.recent
        && let Some(Registered::Taken(carried, motion)) =
            register_reference(recent, &chained, old, surface, settings)
    {
        let (carried, unseen) = through(*carried, recent);
        let recent = recent.reanchored(&motion, surface, settings);
        let origin = origin
            .motion_to(old.frames[0], old.triangles)
            .map(|to_old| origin.reanchored(&chained.motion.after(&to_old), surface, settings));
        let next = PatchReferences {
            origin,
            recent: Some(recent),
            unseen,
        };
        return Some((carried, next));
    }
    let ((carried, unseen), origin, recent) =
        match register_reference(origin, &chained, old, surface, settings) {
            Some(Registered::Taken(carried, motion)) => (
                through(*carried, origin),
                Some(origin.reanchored(&motion, surface, settings)),
                None,
            ),
            Some(Registered::Kept(motion)) => (
                (chained, chained_drift),
                Some(origin.reanchored(&motion, surface, settings)),
                Some(last_patch()),
            ),
            // Too few of its anchors left on the last mesh to place it: lost.
            None => ((chained, chained_drift), None, Some(last_patch())),
        };
    Some((
        carried,
        PatchReferences {
            origin,
            recent,
            unseen,
        },
    ))
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::{DQuat, DVec3};
    use voltrack_core::MeshFrame;
    use voltrack_spatial::TriangleBvh;

    /// An open tube along y of radius 5 cm with a bulge (a joint) at
    /// y = 16 cm, from y = −0.3 to 0.3, as `rings` × `sectors` quads.
    fn limb(rings: usize, sectors: usize, phase: f32, shift_y: f32) -> MeshFrame {
        let radius = |y: f32| 0.05 + 0.03 * (-((y - 0.16) / 0.025).powi(2)).exp();
        let at =
            |y: f32, phi: f32| Vec3::new(radius(y) * phi.cos(), y + shift_y, radius(y) * phi.sin());
        crate::test_meshes::tube(rings, sectors, phase, (-0.3, 0.3), at, "limb")
    }

    #[test]
    fn a_given_start_near_where_the_point_rides_is_where_it_is_carried_from() {
        // A still limb, rebuilt: the point's anchor rides 2 mm along the
        // limb from where it was put (its anchoring frame's jitter), and
        // the neighbourhood knows where that was.
        across_rebuild(2, 0.0, |segment, surface, location, riding| {
            let put = riding + Vec3::new(0.0, 0.002, 0.0);
            let settings = TransferSettings::for_body(1.75);
            let carried = |start: Option<Vec3>| {
                let (moved, _) = transfer_with_references(
                    segment,
                    location,
                    start,
                    None,
                    &PatchReferences::default(),
                    surface,
                    &settings,
                )
                .unwrap();
                moved.point
            };
            let plain = carried(None);
            assert!(plain.distance(put) > 0.0015, "{plain} against {put}");
            let given = carried(Some(put));
            assert!(given.distance(put) < 0.0005, "{given} against {put}");
            // A start farther off than jitter: the neighbourhood did not move
            // rigidly, and the point rides on from its anchor.
            assert_eq!(carried(Some(riding + Vec3::new(0.0, 0.01, 0.0))), plain);
        });
    }

    /// Runs `f` on one rebuild of the limb: the old segment (`old_frames`
    /// copies of one triangulation), the new mesh (another triangulation,
    /// moved `shift_y` along the limb), a point on the plain tube away from
    /// the bulge, and where it rides on the old mesh.
    fn across_rebuild<R>(
        old_frames: usize,
        shift_y: f32,
        f: impl FnOnce(&OldSegment<'_>, &Surface<'_>, SurfaceLocation, Vec3) -> R,
    ) -> R {
        let old = limb(120, 64, 0.0, 0.0);
        let new = limb(113, 61, 0.031, shift_y);
        let adjacency = VertexAdjacency::new(old.positions.len(), &old.triangles);
        let frames = vec![old.positions.as_slice(); old_frames];
        let segment = OldSegment {
            frames: &frames,
            triangles: &old.triangles,
            adjacency: &adjacency,
        };
        let index = TriangleBvh::build(&new.positions, &new.triangles).unwrap();
        let surface = Surface {
            mesh: &new,
            index: &index,
        };
        let location = SurfaceLocation {
            triangle: (60 * 64 * 2) as u32,
            barycentric: Vec3::new(1.0, 0.0, 0.0),
        };
        let riding = evaluate(&old.positions, &old.triangles, location).unwrap();
        f(&segment, &surface, location, riding)
    }

    #[test]
    fn a_coarse_patch_sees_a_slide_along_the_limb_the_small_one_cannot() {
        // A rebuild every frame: one old frame, so no per-vertex history.
        let (small, coarse) = across_rebuild(1, 0.012, |segment, surface, location, start| {
            let truth = start + Vec3::new(0.0, 0.012, 0.0);
            let error = |coarse_patch_factor: f32, coarse_deadband: f32| {
                let settings = TransferSettings {
                    coarse_patch_factor,
                    coarse_deadband,
                    ..TransferSettings::for_body(1.75)
                };
                let moved = transfer_point(segment, location, None, surface, &settings).unwrap();
                moved.point.distance(truth)
            };
            let banded = TransferSettings::for_body(1.75).coarse_deadband;
            (
                error(1.0, 0.0),
                [error(2.0, 0.0), error(2.0, banded) - banded],
            )
        });
        // The small patch sees a cylinder and keeps its prediction (no
        // motion); the coarse one reaches the bulge and recovers at least
        // half of the 12 mm slide in one rebuild (the rest is damped towards
        // the prediction, as a weakly seen direction is), less its deadband.
        assert!(small > 0.011, "small patch error {small}");
        for coarse in coarse {
            assert!(
                coarse < 0.55 * small,
                "coarse patch error {coarse}, small {small}"
            );
        }
    }

    #[test]
    fn a_motion_the_registration_could_not_see_is_not_repeated_as_the_next_prediction() {
        // Rebuilt every frame, the limb still, but the last transfer's motion
        // (the prediction) slides 12 mm along it: the small patch sees a
        // cylinder and cannot tell, so it keeps the slide.
        let slide = RigidMotion {
            rotation: DQuat::IDENTITY,
            translation: DVec3::new(0.0, 0.012, 0.0),
        };
        across_rebuild(1, 0.0, |segment, surface, location, start| {
            let settings = TransferSettings {
                coarse_patch_factor: 1.0,
                ..TransferSettings::for_body(1.75)
            };
            let moved = transfer_point(segment, location, Some(slide), surface, &settings).unwrap();
            assert!(
                moved.unseen_share > 0.95,
                "unseen share {}",
                moved.unseen_share
            );
            let kept = moved.motion.apply(start) - start;
            assert!(kept.y > 0.011, "the fit kept {} m of the slide", kept.y);
            // What it could not see it does not predict again.
            let next = moved.velocity().apply(moved.start) - moved.start;
            assert!(next.length() < 1e-4, "next prediction {next:?}");
        });
    }

    #[test]
    fn a_correction_under_the_deadband_is_dropped_and_a_larger_one_shortened() {
        let point = Vec3::new(0.0, 0.5, 0.0);
        let raw = RigidMotion::about(
            point.as_dvec3(),
            DQuat::from_rotation_z(0.1),
            DVec3::new(0.01, 0.0, 0.0),
        );
        let corrected = |by: DVec3| {
            RigidMotion {
                rotation: DQuat::IDENTITY,
                translation: by,
            }
            .after(&raw)
        };
        let small = corrected(DVec3::new(0.0, 0.0005, 0.0));
        assert_eq!(deadband(&raw, &small, point, 0.001), raw);
        let large = corrected(DVec3::new(0.0, 0.004, 0.0));
        let kept = deadband(&raw, &large, point, 0.001);
        let moved = kept.apply(point) - raw.apply(point);
        assert!(
            (moved - Vec3::new(0.0, 0.003, 0.0)).length() < 1e-6,
            "{moved:?}"
        );
        assert!((kept.angle_rad() - 0.1).abs() < 1e-9);
        let whole = deadband(&raw, &large, point, 0.0);
        assert!(whole.apply(point).distance(large.apply(point)) < 1e-9);
    }

    #[test]
    fn a_still_limb_rebuilt_every_frame_is_only_snapped() {
        // One old frame: no per-vertex history, so the last transfer's
        // motion (here none) predicts, and the patches register the new
        // triangulation of the same surface a little off.
        across_rebuild(1, 0.0, |segment, surface, location, start| {
            let slid = |settings: &TransferSettings| {
                let moved = transfer_point(segment, location, None, surface, settings).unwrap();
                let normal = face_normal(
                    &surface.mesh.positions,
                    &surface.mesh.triangles,
                    moved.location.triangle,
                );
                let d = moved.point - start;
                (d - normal * d.dot(normal)).length()
            };
            let settings = TransferSettings::for_body(1.75);
            let plain = slid(&settings.without_deadband());
            let banded = slid(&settings);
            // Plain, the patches slide it some 0.05 mm, and every rebuild
            // would add as much again.
            assert!(plain > 2e-5, "the plain registration slid it {plain} m");
            assert!(banded < 1e-6, "slid {banded} m along the surface");
        });
    }

    #[test]
    fn a_velocity_shrinks_from_the_blind_floor_to_standing_still() {
        let start = Vec3::new(0.0, 0.5, 0.0);
        let motion = RigidMotion::about(
            start.as_dvec3(),
            DQuat::from_rotation_x(0.2),
            DVec3::new(0.0, 0.01, 0.0),
        );
        let moved = |unseen_share: f32| {
            let transferred = Transferred {
                point: start,
                location: SurfaceLocation {
                    triangle: 0,
                    barycentric: Vec3::X,
                },
                snap_distance: 0.0,
                normal_cos: 1.0,
                motion,
                fit: IcpFit::none(),
                unseen_share,
                start,
                start_normal: Vec3::Z,
                unseen: UnseenDrift::default(),
            };
            let v = transferred.velocity();
            (v.apply(start).y - start.y, v.angle_rad())
        };
        let whole = moved(VELOCITY_BLIND_FLOOR);
        assert!((whole.0 - 0.01).abs() < 1e-6 && (whole.1 - 0.2).abs() < 1e-6);
        let half = moved(0.5 * (1.0 + VELOCITY_BLIND_FLOOR));
        assert!((half.0 - 0.005).abs() < 1e-6 && (half.1 - 0.1).abs() < 1e-6);
        let none = moved(1.0);
        assert!(none.0.abs() < 1e-9 && none.1.abs() < 1e-9);
    }

    /// A still limb, rebuilt `k`: a flattened tube (a forearm's section) with a
    /// joint's bulge, its own triangulation each time and 1 mm of radial
    /// noise on every vertex (as a reconstruction gives).
    fn still_limb_rebuilt(k: usize) -> MeshFrame {
        still_limb_dented(k, 0.0)
    }

    /// [`still_limb_rebuilt`] with a dent `depth` deep (a muscle bulging and
    /// relaxing under the skin), 2 cm wide, a little below the bulge on the
    /// side the reference tests track.
    fn still_limb_dented(k: usize, depth: f32) -> MeshFrame {
        let mut state = 0x9E37_79B9_7F4A_7C15u64 ^ (k as u64).wrapping_mul(0xD1B5_4A32_D192_ED03);
        let radius = |y: f32| 0.05 + 0.03 * (-((y - 0.16) / 0.025).powi(2)).exp();
        let at = |y: f32, phi: f32| {
            Vec3::new(1.3 * radius(y) * phi.cos(), y, 0.8 * radius(y) * phi.sin())
        };
        let mut mesh = crate::test_meshes::tube(
            70 + (k * 7) % 11,
            40 + (k * 5) % 7,
            0.37 * k as f32,
            (-0.3, 0.3),
            at,
            "still limb",
        );
        for p in &mut mesh.positions {
            state = state
                .wrapping_mul(6_364_136_223_846_793_005)
                .wrapping_add(1_442_695_040_888_963_407);
            let u = (state >> 40) as f32 / (1u64 << 24) as f32 - 0.5;
            let radial = Vec3::new(p.x, 0.0, p.z).normalize_or_zero();
            let near = (*p - Vec3::new(0.035, 0.11, 0.04)).length_squared() / (0.02f32 * 0.02);
            *p += radial * (0.002 * u - depth * (-near).exp());
        }
        mesh
    }

    /// Runs `step(k, old, new)` for each rebuild k = 1..=`rebuilds` of the
    /// meshes `mesh(k)`, the old segment a single frame (the mesh before).
    fn for_each_rebuild(
        first: MeshFrame,
        rebuilds: usize,
        mesh: impl Fn(usize) -> MeshFrame,
        mut step: impl FnMut(usize, &OldSegment<'_>, &Surface<'_>),
    ) {
        let mut old = first;
        for k in 1..=rebuilds {
            let new = mesh(k);
            let adjacency = VertexAdjacency::new(old.positions.len(), &old.triangles);
            let frames = [old.positions.as_slice()];
            let segment = OldSegment {
                frames: &frames,
                triangles: &old.triangles,
                adjacency: &adjacency,
            };
            let index = TriangleBvh::build(&new.positions, &new.triangles).unwrap();
            let surface = Surface {
                mesh: &new,
                index: &index,
            };
            step(k, &segment, &surface);
            old = new;
        }
    }

    #[test]
    fn a_reference_patch_keeps_a_still_point_where_chained_registrations_let_it_walk() {
        let settings = TransferSettings::for_body(1.75);
        let first = still_limb_rebuilt(0);
        // A point on the side of the bulge, where the patch sees the limb's shape.
        let start = Vec3::new(0.03, 0.13, 0.04);
        let locate = |mesh: &MeshFrame, p: Vec3| {
            let index = TriangleBvh::build(&mesh.positions, &mesh.triangles).unwrap();
            index.project_point(p).unwrap().location()
        };
        let truth = evaluate(&first.positions, &first.triangles, locate(&first, start)).unwrap();
        let (mut chained, mut referenced) = (
            (locate(&first, start), None),
            (locate(&first, start), None, PatchReferences::default()),
        );
        let (mut chained_error, mut referenced_error) = (0.0f32, 0.0f32);
        for_each_rebuild(first, 40, still_limb_rebuilt, |k, segment, surface| {
            let moved = transfer_point(segment, chained.0, chained.1, surface, &settings).unwrap();
            chained = (moved.location, Some(moved.motion));
            if k > 30 {
                chained_error += moved.point.distance(truth) / 10.0;
            }
            let (moved, references) = transfer_with_references(
                segment,
                referenced.0,
                None,
                referenced.1,
                &referenced.2,
                surface,
                &settings,
            )
            .unwrap();
            referenced = (moved.location, Some(moved.motion), references);
            if k > 30 {
                referenced_error += moved.point.distance(truth) / 10.0;
            }
        });
        // Over the last ten rebuilds: the reference's error is one
        // registration's, the chain's the sum of forty.
        assert!(
            referenced_error < 0.0015,
            "with a reference {referenced_error}"
        );
        assert!(
            chained_error > 2.0 * referenced_error,
            "chained {chained_error}, with a reference {referenced_error}"
        );
    }

    #[test]
    fn the_origin_takes_a_point_back_once_the_body_returns_to_its_first_shape() {
        // The skin near the point dents by up to DEPTH and relaxes, every ten
        // rebuilds (a muscle under it working through a cycle): the first
        // shape stops fitting and fits again. A reference replaced whenever
        // it stops fitting carries on each replacement's error; the origin
        // takes the point back each time the dent is gone.
        const DEPTH: f32 = 0.012;
        let settings = TransferSettings::for_body(1.75);
        let depth = |k: usize| DEPTH * (std::f32::consts::PI * k as f32 / 10.0).sin().powi(2);
        let mesh = |k: usize| still_limb_dented(k, depth(k));
        let first = mesh(0);
        let start = Vec3::new(0.03, 0.13, 0.04);
        let index = TriangleBvh::build(&first.positions, &first.triangles).unwrap();
        let location = index.project_point(start).unwrap().location();
        let truth = evaluate(&first.positions, &first.triangles, location).unwrap();
        // Main's references, and a single one replaced whenever it stops
        // fitting (the origin slot holding the latest reference).
        let mut kept = (location, None, PatchReferences::default());
        let mut single = kept.clone();
        let (mut kept_error, mut single_error) = (0.0f32, 0.0f32);
        for_each_rebuild(first, 40, mesh, |k, segment, surface| {
            for (state, error, replace) in [
                (&mut kept, &mut kept_error, false),
                (&mut single, &mut single_error, true),
            ] {
                let (moved, mut references) = transfer_with_references(
                    segment, state.0, None, state.1, &state.2, surface, &settings,
                )
                .unwrap();
                if replace && references.recent.is_some() {
                    references.origin = references.recent.take();
                }
                if k > 20 && depth(k) < 0.1 * DEPTH {
                    *error += moved.point.distance(truth) / 6.0;
                }
                *state = (moved.location, Some(moved.motion), references);
            }
        });
        // Over the last six rebuilds without a dent (k = 21, 29, 30, 31, 39, 40).
        assert!(kept_error < 0.001, "with the origin {kept_error}");
        assert!(
            single_error > 2.0 * kept_error,
            "a single reference {single_error}, with the origin {kept_error}"
        );
    }
}
