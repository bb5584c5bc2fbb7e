//! Matching a result folder against a truth folder frame by frame and joint by joint, and scoring it.

use std::hash::Hash;
use std::path::{Path, PathBuf};

use serde::Serialize;

use crate::error::EvalError;
use crate::meta::TruthMeta;
use crate::read::{
    PositionTable, RESULT_POINTS_HEADER, TRUTH_POINTS_HEADER, read_joints, read_points,
};
use crate::stats::ErrorStats;

/// Where the files of a truth folder and a result folder live.
#[derive(Debug, Clone)]
pub struct FolderPaths {
    /// `<truth>/meta.json`.
    pub meta: PathBuf,
    /// `<truth>/truth/joints.csv`.
    pub truth_joints: PathBuf,
    /// `<truth>/truth/points.csv`.
    pub truth_points: PathBuf,
    /// `<result>/joints.csv`.
    pub result_joints: PathBuf,
    /// `<result>/points.csv`.
    pub result_points: PathBuf,
}

impl FolderPaths {
    /// The prescribed file layout under a truth root and a result folder.
    pub fn new(truth_dir: &Path, result_dir: &Path) -> Self {
        Self {
            meta: truth_dir.join("meta.json"),
            truth_joints: truth_dir.join("truth").join("joints.csv"),
            truth_points: truth_dir.join("truth").join("points.csv"),
            result_joints: result_dir.join("joints.csv"),
            result_points: result_dir.join("points.csv"),
        }
    }
}

/// A frame's number and time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FrameStamp {
    /// Frame number as written in the files.
    pub frame: usize,
    /// Time of the frame, seconds.
    pub time_s: f64,
}

/// The errors of one joint in one frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct JointFrameError {
    /// Frame number.
    pub frame: usize,
    /// Time of the frame, seconds.
    pub time_s: f64,
    /// Index of the joint in [`Evaluation::joints`].
    pub joint: usize,
    /// Distance from the tracked joint centre to the true one, mm.
    pub joint_error_mm: f64,
    /// Distance from tracked surface point `a` to its true position, mm.
    pub point_a_error_mm: f64,
    /// Distance from tracked surface point `b` to its true position, mm.
    pub point_b_error_mm: f64,
}

/// Summaries of one joint (or of all joints pooled).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct JointSummary {
    /// Joint name, or [`ALL_JOINTS`] for the pooled summary.
    pub joint: String,
    /// Joint-centre error.
    pub centre: ErrorStats,
    /// Surface-point error, points `a` and `b` pooled.
    pub surface: ErrorStats,
}

/// Name given to the summary over all joints.
pub const ALL_JOINTS: &str = "(all)";

/// The outcome of scoring one result against its truth.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Evaluation {
    /// The truth's `meta.json`.
    pub meta: TruthMeta,
    /// Frames scored, ascending.
    pub frames: Vec<FrameStamp>,
    /// Joints scored, in the order the result lists them.
    pub joints: Vec<String>,
    /// Per-frame per-joint errors, frame-major (`errors[f * joints.len() + j]`).
    pub errors: Vec<JointFrameError>,
    /// One summary per joint, in [`Evaluation::joints`] order.
    pub per_joint: Vec<JointSummary>,
    /// Summary over all joints.
    pub overall: JointSummary,
}

impl Evaluation {
    /// Errors of joint `joint` (index into [`Evaluation::joints`]), frame by frame.
    pub fn joint_errors(&self, joint: usize) -> impl Iterator<Item = &JointFrameError> {
        self.errors.iter().filter(move |e| e.joint == joint)
    }

    /// `error_mm` as a percentage of the body height.
    pub fn pct_of_height(&self, error_mm: f64) -> f64 {
        self.meta.pct_of_height(error_mm)
    }
}

/// Scores the result folder `result_dir` (`joints.csv`, `points.csv`) against the truth root `truth_dir`
/// (`meta.json`, `truth/joints.csv`, `truth/points.csv`).
///
/// Every result joint must exist in the truth, every calibrated joint of `meta.json` must be in the
/// result, and both must cover the same frames with a row for every joint (and points `a` and `b`) in
/// every frame; anything else is an [`EvalError`] naming the file, frame and joint.
pub fn evaluate(truth_dir: &Path, result_dir: &Path) -> Result<Evaluation, EvalError> {
    let paths = FolderPaths::new(truth_dir, result_dir);
    let meta = TruthMeta::read(&paths.meta)?;
    let truth_joints = read_joints(&paths.truth_joints)?;
    let truth_points = read_points(&paths.truth_points, TRUTH_POINTS_HEADER)?;
    let result_joints = read_joints(&paths.result_joints)?;
    let result_points = read_points(&paths.result_points, RESULT_POINTS_HEADER)?;

    if meta.frames != truth_joints.frames.len() {
        return Err(EvalError::MetaInvalid {
            path: paths.meta.clone(),
            what: format!(
                "frames is {} but {} has {} frames",
                meta.frames,
                paths.truth_joints.display(),
                truth_joints.frames.len()
            ),
        });
    }
    same_frames(&truth_joints, &result_joints)?;
    same_frames(&truth_joints, &truth_points)?;
    same_frames(&truth_joints, &result_points)?;
    same_times(&truth_joints, &result_joints, &result_points, meta.fps)?;

    let joints = result_joints.joints.clone();
    for joint in &joints {
        if !truth_joints.first_frame.contains_key(joint) {
            return Err(EvalError::UnknownJoint {
                result_path: paths.result_joints.clone(),
                truth_path: paths.truth_joints.clone(),
                frame: result_joints.first_frame.get(joint).copied().unwrap_or(0),
                joint: joint.clone(),
            });
        }
    }
    for joint in &meta.joints {
        if !result_joints.first_frame.contains_key(joint) {
            return Err(EvalError::CalibratedJointMissing {
                result_path: paths.result_joints.clone(),
                meta_path: paths.meta.clone(),
                joint: joint.clone(),
            });
        }
    }
    // A pair without its joint would otherwise go unscored.
    for joint in &result_points.joints {
        if !result_joints.first_frame.contains_key(joint) {
            return Err(EvalError::MissingRow {
                path: paths.result_joints.clone(),
                frame: result_points.first_frame.get(joint).copied().unwrap_or(0),
                joint: joint.clone(),
                point: None,
            });
        }
    }

    let mut frames = Vec::with_capacity(truth_joints.frames.len());
    let mut errors = Vec::with_capacity(truth_joints.frames.len() * joints.len());
    for (&frame, rows) in &truth_joints.frames {
        frames.push(FrameStamp {
            frame,
            time_s: rows.time_s,
        });
        for (index, joint) in joints.iter().enumerate() {
            let key = joint.clone();
            let tracked = require(&result_joints, frame, &key, joint, None)?;
            let truth = require(&truth_joints, frame, &key, joint, None)?;
            let mut point_error_mm = [0.0; 2];
            for (slot, label) in point_error_mm.iter_mut().zip(['a', 'b']) {
                let key = (joint.clone(), label);
                let tracked = require(&result_points, frame, &key, joint, Some(label))?;
                let truth = require(&truth_points, frame, &key, joint, Some(label))?;
                *slot = distance_mm(tracked, truth);
            }
            errors.push(JointFrameError {
                frame,
                time_s: rows.time_s,
                joint: index,
                joint_error_mm: distance_mm(tracked, truth),
                point_a_error_mm: point_error_mm[0],
                point_b_error_mm: point_error_mm[1],
            });
        }
    }
    summarise(meta, frames, joints, errors).ok_or_else(|| EvalError::Empty {
        path: paths.result_joints.clone(),
    })
}

/// Builds the per-joint and overall summaries; `None` if there is nothing to summarise.
fn summarise(
    meta: TruthMeta,
    frames: Vec<FrameStamp>,
    joints: Vec<String>,
    errors: Vec<JointFrameError>,
) -> Option<Evaluation> {
    let summary = |name: &str, selected: &[&JointFrameError], per_frame: usize| {
        let centre: Vec<f64> = selected.iter().map(|e| e.joint_error_mm).collect();
        let surface: Vec<f64> = selected
            .iter()
            .flat_map(|e| [e.point_a_error_mm, e.point_b_error_mm])
            .collect();
        Some(JointSummary {
            joint: name.to_string(),
            centre: ErrorStats::from_frames(&centre, per_frame)?,
            surface: ErrorStats::from_frames(&surface, per_frame * 2)?,
        })
    };
    let mut per_joint = Vec::with_capacity(joints.len());
    for (index, name) in joints.iter().enumerate() {
        let selected: Vec<&JointFrameError> = errors.iter().filter(|e| e.joint == index).collect();
        per_joint.push(summary(name, &selected, 1)?);
    }
    let all: Vec<&JointFrameError> = errors.iter().collect();
    let overall = summary(ALL_JOINTS, &all, joints.len())?;
    Some(Evaluation {
        meta,
        frames,
        joints,
        errors,
        per_joint,
        overall,
    })
}

fn distance_mm(a_m: [f64; 3], b_m: [f64; 3]) -> f64 {
    let d = [a_m[0] - b_m[0], a_m[1] - b_m[1], a_m[2] - b_m[2]];
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() * 1000.0
}

fn require<K: Eq + Hash>(
    table: &PositionTable<K>,
    frame: usize,
    key: &K,
    joint: &str,
    point: Option<char>,
) -> Result<[f64; 3], EvalError> {
    table.get(frame, key).ok_or_else(|| EvalError::MissingRow {
        path: table.path.clone(),
        frame,
        joint: joint.to_string(),
        point,
    })
}

/// `other` must hold exactly the frames of `reference`.
fn same_frames<A, B>(
    reference: &PositionTable<A>,
    other: &PositionTable<B>,
) -> Result<(), EvalError> {
    if reference.frames.len() != other.frames.len() {
        return Err(EvalError::FrameCountMismatch {
            truth_path: reference.path.clone(),
            truth_frames: reference.frames.len(),
            result_path: other.path.clone(),
            result_frames: other.frames.len(),
        });
    }
    // Equal counts, so a frame missing on one side means one missing on the other; report the first.
    for frame in reference.frames.keys() {
        if !other.frames.contains_key(frame) {
            return Err(EvalError::FrameMissing {
                path: other.path.clone(),
                frame: *frame,
                other_path: reference.path.clone(),
            });
        }
    }
    Ok(())
}

/// The result's frame times must match the truth's to within half a frame period, which catches a
/// result written at the wrong rate or shifted by a frame while tolerating rounding in the CSV.
fn same_times(
    truth: &PositionTable<String>,
    result_joints: &PositionTable<String>,
    result_points: &PositionTable<(String, char)>,
    fps: f64,
) -> Result<(), EvalError> {
    let tolerance_s = 0.5 / fps;
    for (frame, truth_rows) in &truth.frames {
        let checks = [
            (
                &result_joints.path,
                result_joints.frames.get(frame).map(|r| r.time_s),
            ),
            (
                &result_points.path,
                result_points.frames.get(frame).map(|r| r.time_s),
            ),
        ];
        for (path, time_s) in checks {
            let Some(result_time_s) = time_s else {
                continue;
            };
            if (result_time_s - truth_rows.time_s).abs() > tolerance_s {
                return Err(EvalError::TimeMismatch {
                    result_path: path.clone(),
                    frame: *frame,
                    joint: result_joints.joints.first().cloned().unwrap_or_default(),
                    truth_time_s: truth_rows.time_s,
                    result_time_s,
                });
            }
        }
    }
    Ok(())
}
