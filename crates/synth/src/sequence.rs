//! The whole synthesis: pose, rescale, remesh per segment, carry, add noise,
//! and write the OBJ sequence with its truth.
//!
//! Output folder:
//! - `mesh/frame_00000.obj` ...: the capture-like sequence;
//! - `calibration.ron`: one pair per calibrated joint, `Vertex(i)` of frame 0;
//! - `truth/joints.csv` (`frame,time,joint,x,y,z`): every skin joint's world position;
//! - `truth/points.csv` (`frame,time,joint,point,x,y,z`): the true path of each
//!   calibrated point (anchored to the source surface at frame 0);
//! - `truth/snapped_points.csv` (same columns): each true point's closest point on
//!   that frame's written (rebuilt, smoothed, noisy) mesh, the best a surface
//!   tracker can do;
//! - `truth/rotations.csv` (`frame,time,joint,qw,qx,qy,qz`): each skin joint's
//!   segment rotation (its node's world rotation) relative to frame 0, the
//!   truth of the segment rotations a tracker reports;
//! - `meta.json`: the settings and per-segment figures.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use glam::Vec3;
use serde::Serialize;
use voltrack_core::SurfaceLocation;
use voltrack_io::gltf::Character;
use voltrack_io::{obj::obj_string, write_atomically};

use crate::SynthError;
use crate::calibrate::{FoundPair, JointCentre, PairSurface, to_calibration};
use crate::contact::ArmContact;
use crate::joints::select_joints;
use crate::random::SeededRng;
use crate::rebuild_variation::{offset_at, smoothing_offsets};
use crate::remesh::{Remeshed, remesh_to_target};
use crate::segments::Segmenting;
use voltrack_spatial::{SurfaceQuery, TriangleBvh};

/// Settings of one synthesis.
#[derive(Debug, Clone)]
pub struct SynthOptions {
    /// Frames to write.
    pub frames: usize,
    /// Frames per second.
    pub fps: f64,
    /// Rescale so the first frame is this tall (along y, glTF's up); `None` keeps the file's size.
    pub height_m: Option<f32>,
    /// How often the mesh is rebuilt.
    pub segmenting: Segmenting,
    /// Gaussian noise added to every output coordinate, millimetres (after rescaling).
    pub noise_sigma_mm: f32,
    /// Seed of segment lengths, vertex order and noise.
    pub seed: u64,
    /// Triangles per rebuilt mesh.
    pub triangle_target: usize,
    /// Joints to calibrate; `None` picks limb joints.
    pub joints: Option<Vec<String>>,
    /// Largest voxel grid allowed, bytes.
    pub max_grid_bytes: u64,
    /// Each rebuild smooths its surface by 0 to this many Laplacian passes, drawn from the seed, so
    /// rebuilds differ from each other systematically (see [`crate::rebuild_variation`]); 0: none.
    pub rebuild_smoothing_passes: usize,
    /// Pose the arms against the body every frame (see [`crate::contact`]).
    pub contact: bool,
}

impl Default for SynthOptions {
    fn default() -> Self {
        Self {
            frames: 270,
            fps: 30.0,
            height_m: Some(1.75),
            segmenting: Segmenting::Fixed(10),
            noise_sigma_mm: 0.0,
            seed: 0,
            triangle_target: 65_000,
            joints: None,
            max_grid_bytes: 4 << 30,
            rebuild_smoothing_passes: 0,
            contact: false,
        }
    }
}

/// What a synthesis produced.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthSummary {
    /// First frame of each segment.
    pub segment_starts: Vec<usize>,
    /// Triangles of each segment's mesh.
    pub triangle_counts: Vec<usize>,
    /// Vertices of each segment's mesh.
    pub vertex_counts: Vec<usize>,
    /// Calibrated pairs, with their midpoint distances from the true centres (output units).
    pub pairs: Vec<FoundPair>,
    /// Height of the first frame after rescaling, metres.
    pub height_m: f32,
    /// The uniform scale applied to the file's coordinates.
    pub scale: f32,
    /// Smoothing passes each segment's rebuild drew (all 0 without rebuild variation).
    pub smoothing_passes: Vec<usize>,
    /// RMS distance of the rebuilt vertices from the true surface, per segment (output units; 0
    /// without rebuild variation, before noise).
    pub rebuild_offset_rms: Vec<f32>,
    /// The shoulder joints the contact case turned (empty without it).
    pub contact_shoulders: Vec<String>,
    /// Per shoulder, the mean turn towards the body over the frames, degrees.
    pub contact_mean_angle_deg: Vec<f32>,
    /// Per shoulder, the share of frames on which the arm touches the body.
    pub contact_touching_share: Vec<f32>,
}

#[derive(Serialize)]
#[serde(untagged)]
enum SegmentLength {
    Fixed(usize),
    Range([usize; 2]),
}

#[derive(Serialize)]
struct Meta<'a> {
    character: String,
    height_m: f32,
    fps: f64,
    frames: usize,
    joints: Vec<&'a str>,
    segment_length: Option<SegmentLength>,
    segment_starts: &'a [usize],
    noise_sigma_mm: f32,
    seed: u64,
    triangle_target: usize,
    triangle_counts: &'a [usize],
    rebuild_smoothing_passes: usize,
    segment_smoothing_passes: &'a [usize],
    segment_offset_rms_mm: Vec<f32>,
    contact: bool,
    contact_shoulders: &'a [String],
    contact_mean_angle_deg: &'a [f32],
    contact_touching_share: &'a [f32],
}

/// The current segment's mesh: connectivity and where each vertex rides on the source.
struct Segment {
    triangles: Vec<[u32; 3]>,
    locations: Vec<SurfaceLocation>,
    /// Each vertex's move off the source surface, in its source triangle's frame; empty for none.
    offsets: Vec<Vec3>,
}

fn evaluate(source: &[Vec3], triangles: &[[u32; 3]], l: SurfaceLocation) -> Vec3 {
    let [i, j, k] = triangles[l.triangle as usize];
    let w = l.barycentric;
    source[i as usize] * w.x + source[j as usize] * w.y + source[k as usize] * w.z
}

/// Each source vertex as a location on one of its triangles (for the no-remesh
/// case); a vertex no triangle uses gets triangle `u32::MAX`.
fn vertex_locations(vertex_count: usize, triangles: &[[u32; 3]]) -> Vec<SurfaceLocation> {
    let mut out = vec![
        SurfaceLocation {
            triangle: u32::MAX,
            barycentric: Vec3::ZERO
        };
        vertex_count
    ];
    for (t, tri) in triangles.iter().enumerate() {
        for (k, &v) in tri.iter().enumerate() {
            let slot = &mut out[v as usize];
            if slot.triangle == u32::MAX {
                let mut w = Vec3::ZERO;
                w[k] = 1.0;
                *slot = SurfaceLocation {
                    triangle: t as u32,
                    barycentric: w,
                };
            }
        }
    }
    out
}

fn write_file(path: &Path, text: &str) -> Result<(), SynthError> {
    Ok(write_atomically(path, text.as_bytes())?)
}

fn create_dir(path: &Path) -> Result<(), SynthError> {
    std::fs::create_dir_all(path).map_err(|source| SynthError::Write {
        path: path.to_owned(),
        source,
    })
}

/// Synthesises a capture-like sequence of `character` into `out_dir`.
pub fn synthesize(
    character: &Character,
    options: &SynthOptions,
    out_dir: &Path,
) -> Result<SynthSummary, SynthError> {
    character.require_skin()?;
    if options.frames == 0 {
        return Err(SynthError::Invalid("at least one frame is needed".into()));
    }
    if !(options.fps.is_finite() && options.fps > 0.0) {
        return Err(SynthError::Invalid(format!(
            "the frame rate must be positive, not {}",
            options.fps
        )));
    }
    if !(options.noise_sigma_mm.is_finite() && options.noise_sigma_mm >= 0.0) {
        return Err(SynthError::Invalid(format!(
            "the noise sigma must be zero or positive, not {} mm",
            options.noise_sigma_mm
        )));
    }
    options.segmenting.check().map_err(SynthError::Invalid)?;
    let names = character.joint_names();
    let parents = character.joint_parents();
    let mut calibrated = select_joints(&names, &parents, options.joints.as_deref())?;

    // Scale from the first frame's height.
    let source_triangles = character.triangles();
    let mut source = Vec::new();
    character.posed_positions(&character.pose_at(0.0), &mut source);
    let (lo, hi) = source
        .iter()
        .fold((Vec3::INFINITY, Vec3::NEG_INFINITY), |(lo, hi), &p| {
            (lo.min(p), hi.max(p))
        });
    let file_height = hi.y - lo.y;
    let scale = match options.height_m {
        Some(h) if h.is_finite() && h > 0.0 && file_height > 0.0 => h / file_height,
        Some(h) => {
            return Err(SynthError::Invalid(format!(
                "cannot rescale a character {file_height} tall to {h} m"
            )));
        }
        None => 1.0,
    };

    let contact = if options.contact {
        Some(ArmContact::new(
            character,
            &character.pose_at(0.0),
            scale,
            file_height * scale,
        )?)
    } else {
        None
    };
    let contact_shoulders: Vec<String> = contact
        .as_ref()
        .map(|c| {
            c.shoulders(character)
                .into_iter()
                .map(str::to_owned)
                .collect()
        })
        .unwrap_or_default();

    let mut contact_angle_sum_deg: Vec<f32> = Vec::new();
    let mut contact_touching: Vec<usize> = Vec::new();
    let mut rng = SeededRng::new(options.seed);
    let starts = options.segmenting.starts(options.frames, &mut rng);
    let mesh_dir = out_dir.join("mesh");
    let truth_dir = out_dir.join("truth");
    create_dir(&mesh_dir)?;
    create_dir(&truth_dir)?;

    let mut joints_csv = String::from("frame,time,joint,x,y,z\n");
    let mut points_csv = String::from("frame,time,joint,point,x,y,z\n");
    let mut rotations_csv = String::from("frame,time,joint,qw,qx,qy,qz\n");
    let mut transforms0: Vec<glam::Mat4> = Vec::new();
    let mut snapped_csv = points_csv.clone();
    let mut smoothing_passes = Vec::new();
    let mut rebuild_offset_rms = Vec::new();
    let mut segment: Option<Segment> = None;
    let mut voxel: Option<f32> = None;
    let mut triangle_counts = Vec::new();
    let mut vertex_counts = Vec::new();
    let mut truth_points: Vec<(usize, [SurfaceLocation; 2])> = Vec::new();
    let mut pairs = Vec::new();
    let sigma_m = f64::from(options.noise_sigma_mm) / 1000.0;
    let mut output = Vec::new();

    // A clip whose last pose is not its first would make every joint jump
    // when it loops, which no capture does: such clips play back and forth.
    let clip_time = seamless_clip_time(character, scale, file_height * scale);
    for frame in 0..options.frames {
        let time_s = frame as f64 / options.fps;
        let mut pose = character.pose_at_clip_time(clip_time(time_s));
        if let Some(contact) = &contact {
            let turns = contact.apply(character, &mut pose);
            contact_angle_sum_deg.resize(turns.len(), 0.0);
            contact_touching.resize(turns.len(), 0);
            for (k, turn) in turns.iter().enumerate() {
                contact_angle_sum_deg[k] += turn.angle_rad.to_degrees();
                contact_touching[k] += usize::from(turn.touching);
            }
        }
        character.posed_positions(&pose, &mut source);
        for p in &mut source {
            *p *= scale;
        }
        let joints: Vec<Vec3> = character
            .joint_positions(&pose)
            .into_iter()
            .map(|p| p * scale)
            .collect();

        if starts.contains(&frame) {
            let next = match options.segmenting {
                Segmenting::Off => Segment {
                    triangles: source_triangles.to_vec(),
                    locations: vertex_locations(source.len(), source_triangles),
                    offsets: Vec::new(),
                },
                _ => {
                    let mut mesh: Remeshed = remesh_to_target::<TriangleBvh>(
                        &source,
                        source_triangles,
                        options.triangle_target,
                        voxel,
                        options.max_grid_bytes,
                    )?;
                    if mesh.triangles.is_empty() {
                        return Err(SynthError::EmptySurface {
                            frame,
                            voxel_mm: f64::from(mesh.voxel) * 1000.0,
                        });
                    }
                    voxel = Some(mesh.voxel);
                    let mut order: Vec<u32> = (0..mesh.positions.len() as u32).collect();
                    rng.shuffle(&mut order);
                    mesh.reorder(&order);
                    tracing::info!(
                        frame,
                        triangles = mesh.triangles.len(),
                        voxel_mm = mesh.voxel * 1000.0,
                        "rebuilt the mesh"
                    );
                    // Drawn only with variation on, so the other sequences stay as they were.
                    let passes = if options.rebuild_smoothing_passes > 0 {
                        rng.range_inclusive(0, options.rebuild_smoothing_passes)
                    } else {
                        0
                    };
                    let offsets = if passes > 0 {
                        smoothing_offsets(
                            &mesh.positions,
                            &mesh.triangles,
                            &mesh.locations,
                            &source,
                            source_triangles,
                            passes,
                        )
                    } else {
                        Vec::new()
                    };
                    smoothing_passes.push(passes);
                    let squares = offsets
                        .iter()
                        .fold(0.0f32, |sum, o| sum + o.length_squared());
                    rebuild_offset_rms.push((squares / mesh.positions.len().max(1) as f32).sqrt());
                    Segment {
                        triangles: mesh.triangles,
                        locations: mesh.locations,
                        offsets,
                    }
                }
            };
            triangle_counts.push(next.triangles.len());
            vertex_counts.push(next.locations.len());
            segment = Some(next);
        }
        let Some(seg) = segment.as_ref() else {
            return Err(SynthError::Invalid(
                "the first segment does not start at frame 0".into(),
            ));
        };
        output.clear();
        if options.segmenting == Segmenting::Off {
            output.extend_from_slice(&source);
        } else if !seg.offsets.is_empty() {
            output.extend(seg.locations.iter().zip(&seg.offsets).map(|(l, o)| {
                evaluate(&source, source_triangles, *l)
                    + offset_at(&source, source_triangles, *l, *o)
            }));
        } else {
            output.extend(
                seg.locations
                    .iter()
                    .map(|l| evaluate(&source, source_triangles, *l)),
            );
        }
        if sigma_m > 0.0 {
            for p in &mut output {
                let n = Vec3::new(
                    rng.normal() as f32,
                    rng.normal() as f32,
                    rng.normal() as f32,
                );
                *p += n * sigma_m as f32;
            }
        }
        write_file(
            &mesh_dir.join(format!("frame_{frame:05}.obj")),
            &obj_string(&output, &seg.triangles),
        )?;

        if frame == 0 {
            // Every skin joint is listed so that each calibrated one finds its parent.
            let centres: Vec<JointCentre> = (0..names.len())
                .map(|j| JointCentre {
                    name: names[j].to_owned(),
                    position: (joints[j].x, joints[j].y, joints[j].z),
                    parent: parents[j].map(|p| names[p].to_owned()),
                })
                .collect();
            let mut kept = Vec::new();
            let surface = PairSurface::new(&output, &seg.triangles)?;
            for &j in &calibrated {
                match surface.find_pair(&centres, &centres[j]) {
                    Ok(pair) => {
                        kept.push(j);
                        pairs.push(pair);
                    }
                    // A default joint without a pair (a toe tip outside the
                    // surface, say) is left out; a requested one is an error.
                    Err(e) if options.joints.is_none() => tracing::warn!("{e}; not calibrated"),
                    Err(e) => return Err(e),
                }
            }
            calibrated = kept;
            if pairs.is_empty() {
                return Err(SynthError::Invalid("no joint could be calibrated".into()));
            }
            for (k, p) in pairs.iter().enumerate() {
                // Pair vertices are corners of hit triangles, so each has a location.
                let location = |v: u32| {
                    seg.locations
                        .get(v as usize)
                        .filter(|l| l.triangle != u32::MAX)
                };
                let (Some(la), Some(lb)) = (location(p.a), location(p.b)) else {
                    return Err(SynthError::Invalid(format!(
                        "joint `{}`: pair vertex has no surface location",
                        p.name
                    )));
                };
                truth_points.push((calibrated[k], [*la, *lb]));
            }
            to_calibration(&pairs, &centres).save(&out_dir.join("calibration.ron"))?;
        }

        for (j, p) in joints.iter().enumerate() {
            let _ = writeln!(
                joints_csv,
                "{frame},{time_s},{},{},{},{}",
                names[j], p.x, p.y, p.z
            );
        }
        let transforms = character.joint_transforms(&pose);
        if frame == 0 {
            transforms0.clone_from(&transforms);
        }
        for (j, (m, m0)) in transforms.iter().zip(&transforms0).enumerate() {
            // Relative to frame 0, so that the rig's bind axes do not matter.
            let (_, q, _) = (*m * m0.inverse()).to_scale_rotation_translation();
            let q = q.normalize();
            let _ = writeln!(
                rotations_csv,
                "{frame},{time_s},{},{},{},{},{}",
                names[j], q.w, q.x, q.y, q.z
            );
        }
        // The snapped floor: each true point's closest point on the mesh this frame shows.
        let mesh_index =
            TriangleBvh::build(&output, &seg.triangles).map_err(|source| SynthError::Spatial {
                what: format!("the mesh of frame {frame}"),
                source,
            })?;
        for (j, locations) in &truth_points {
            for (side, l) in ["a", "b"].iter().zip(locations) {
                let p = evaluate(&source, source_triangles, *l);
                let _ = writeln!(
                    points_csv,
                    "{frame},{time_s},{},{side},{},{},{}",
                    names[*j], p.x, p.y, p.z
                );
                let q = mesh_index.project_point(p).map_or(p, |hit| hit.point);
                let _ = writeln!(
                    snapped_csv,
                    "{frame},{time_s},{},{side},{},{},{}",
                    names[*j], q.x, q.y, q.z
                );
            }
        }
    }

    write_file(&truth_dir.join("joints.csv"), &joints_csv)?;
    write_file(&truth_dir.join("points.csv"), &points_csv)?;
    write_file(&truth_dir.join("rotations.csv"), &rotations_csv)?;
    write_file(&truth_dir.join("snapped_points.csv"), &snapped_csv)?;
    let character_name = character
        .path()
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let height_m = file_height * scale;
    let frames_f = options.frames as f32;
    let contact_mean_angle_deg: Vec<f32> =
        contact_angle_sum_deg.iter().map(|a| a / frames_f).collect();
    let contact_touching_share: Vec<f32> = contact_touching
        .iter()
        .map(|&n| n as f32 / frames_f)
        .collect();
    let meta = Meta {
        character: character_name,
        height_m,
        fps: options.fps,
        frames: options.frames,
        joints: calibrated.iter().map(|&j| names[j]).collect(),
        segment_length: match options.segmenting {
            Segmenting::Off => None,
            Segmenting::Fixed(k) => Some(SegmentLength::Fixed(k)),
            Segmenting::Random { min, max } => Some(SegmentLength::Range([min, max])),
        },
        segment_starts: &starts,
        noise_sigma_mm: options.noise_sigma_mm,
        seed: options.seed,
        triangle_target: options.triangle_target,
        triangle_counts: &triangle_counts,
        rebuild_smoothing_passes: options.rebuild_smoothing_passes,
        segment_smoothing_passes: &smoothing_passes,
        segment_offset_rms_mm: rebuild_offset_rms.iter().map(|r| r * 1000.0).collect(),
        contact: options.contact,
        contact_shoulders: &contact_shoulders,
        contact_mean_angle_deg: &contact_mean_angle_deg,
        contact_touching_share: &contact_touching_share,
    };
    let json =
        serde_json::to_string_pretty(&meta).map_err(|e| SynthError::Invalid(e.to_string()))?;
    write_file(&out_dir.join("meta.json"), &json)?;
    Ok(SynthSummary {
        segment_starts: starts,
        triangle_counts,
        vertex_counts,
        pairs,
        height_m,
        scale,
        smoothing_passes,
        rebuild_offset_rms,
        contact_shoulders,
        contact_mean_angle_deg,
        contact_touching_share,
    })
}

/// The output folder's files, for callers that read them back.
#[must_use]
pub fn output_paths(out_dir: &Path) -> [PathBuf; 5] {
    [
        out_dir.join("mesh"),
        out_dir.join("calibration.ron"),
        out_dir.join("truth/joints.csv"),
        out_dir.join("truth/points.csv"),
        out_dir.join("meta.json"),
    ]
}

/// Largest jump of a joint, as a share of the character's height, that a
/// loop of the clip may make and still count as seamless.
const SEAMLESS_LOOP_SHARE: f32 = 0.005;

/// How sequence time maps to clip time: looping when the clip's last pose
/// matches its first (within [`SEAMLESS_LOOP_SHARE`] of the height), else
/// back and forth.
fn seamless_clip_time(
    character: &Character,
    scale: f32,
    height: f32,
) -> impl Fn(f64) -> f32 + use<> {
    let clip = character.clip().cloned();
    let seamless = clip.as_ref().is_none_or(|c| {
        let first = character.joint_positions(&character.pose_at_clip_time(c.start_s));
        let last = character.joint_positions(&character.pose_at_clip_time(c.end_s));
        let jump = first
            .iter()
            .zip(&last)
            .map(|(a, b)| a.distance(*b) * scale)
            .fold(0.0f32, f32::max);
        jump <= SEAMLESS_LOOP_SHARE * height.max(1e-6)
    });
    if !seamless {
        tracing::info!("the clip's last pose differs from its first: it plays back and forth");
    }
    move |time_s| match &clip {
        None => 0.0,
        Some(c) if seamless => c.looped_time(time_s),
        Some(c) => c.ping_pong_time(time_s),
    }
}
