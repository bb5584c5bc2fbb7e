//! The two floors of a generated case: what no tracker can beat, computed from the truth alone.
//!
//! - [`Floor::Snapped`]: each true surface point moved to its closest point on that frame's generated
//!   mesh (the generator writes these to `truth/snapped_points.csv`, [`SNAPPED_POINTS_FILE`]), the joint
//!   centre their midpoint. A tracker that keeps its points on the mesh cannot do better than this: it
//!   measures how far the rebuilt, noisy surface is from the true one.
//! - [`Floor::Midpoint`]: the true surface points themselves, the joint centre their midpoint. Its
//!   joint-centre error is the bias of the pair-midpoint model with perfectly tracked points; its
//!   surface-point error is zero.
//!
//! Each floor is written as an ordinary result folder (`joints.csv`, `points.csv`), so it is scored by
//! [`crate::evaluate`] like any method.
//!
//! ```
//! use voltrack_eval::floors::{Floor, write_floor_result};
//!
//! let truth = tempfile::tempdir()?;
//! std::fs::create_dir_all(truth.path().join("truth"))?;
//! std::fs::write(
//!     truth.path().join("truth/points.csv"),
//!     "frame,time,joint,point,x,y,z\n0,0,knee,a,0,0,0.05\n0,0,knee,b,0,0,-0.05\n",
//! )?;
//! let result = tempfile::tempdir()?;
//! write_floor_result(Floor::Midpoint, truth.path(), result.path())?;
//! let joints = std::fs::read_to_string(result.path().join("joints.csv"))?;
//! assert_eq!(joints, "frame,time,joint,x,y,z\n0,0,knee,0,0,0\n");
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use crate::error::EvalError;
use crate::read::{TRUTH_POINTS_HEADER, read_points};
use crate::write::write_atomic;

/// File (under the truth root's `truth/` folder) holding the true points snapped to each frame's mesh,
/// `frame,time,joint,point,x,y,z` like `truth/points.csv`.
pub const SNAPPED_POINTS_FILE: &str = "snapped_points.csv";

/// A floor: a result made from the truth, not by a tracker.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Floor {
    /// The true points snapped to each frame's mesh; joint = their midpoint.
    Snapped,
    /// The true points; joint = their midpoint.
    Midpoint,
}

impl Floor {
    /// Both floors, in report order.
    pub const ALL: [Floor; 2] = [Floor::Snapped, Floor::Midpoint];

    /// The name the report gives the floor in its method column.
    pub fn name(self) -> &'static str {
        match self {
            Self::Snapped => "floor:snapped",
            Self::Midpoint => "floor:midpoint",
        }
    }

    /// The floor called `name` ([`Floor::name`]), if any.
    pub fn from_name(name: &str) -> Option<Self> {
        Self::ALL.into_iter().find(|f| f.name() == name)
    }

    /// The points file under `truth_dir` this floor is made of.
    pub fn points_path(self, truth_dir: &Path) -> PathBuf {
        let file = match self {
            Self::Snapped => SNAPPED_POINTS_FILE,
            Self::Midpoint => "points.csv",
        };
        truth_dir.join("truth").join(file)
    }
}

/// Writes `joints.csv` (pair midpoints) and `points.csv` (the floor's points, `snap_distance` their
/// distance from the true points) of `floor` into `result_dir`, from the truth root `truth_dir`.
pub fn write_floor_result(
    floor: Floor,
    truth_dir: &Path,
    result_dir: &Path,
) -> Result<(), EvalError> {
    let source = floor.points_path(truth_dir);
    let points = read_points(&source, TRUTH_POINTS_HEADER)?;
    let truth = match floor {
        Floor::Snapped => Some(read_points(
            &Floor::Midpoint.points_path(truth_dir),
            TRUTH_POINTS_HEADER,
        )?),
        Floor::Midpoint => None,
    };
    let mut joints_csv = String::from("frame,time,joint,x,y,z\n");
    let mut points_csv = String::from("frame,time,joint,point,x,y,z,snap_distance\n");
    for (&frame, rows) in &points.frames {
        let time = rows.time_s;
        for joint in &points.joints {
            let mut pair = [[0.0; 3]; 2];
            for (slot, label) in pair.iter_mut().zip(['a', 'b']) {
                let key = (joint.clone(), label);
                let p = points
                    .get(frame, &key)
                    .ok_or_else(|| EvalError::MissingRow {
                        path: source.clone(),
                        frame,
                        joint: joint.clone(),
                        point: Some(label),
                    })?;
                let moved_m = match &truth {
                    Some(truth) => {
                        let t = truth
                            .get(frame, &key)
                            .ok_or_else(|| EvalError::MissingRow {
                                path: truth.path.clone(),
                                frame,
                                joint: joint.clone(),
                                point: Some(label),
                            })?;
                        ((p[0] - t[0]).powi(2) + (p[1] - t[1]).powi(2) + (p[2] - t[2]).powi(2))
                            .sqrt()
                    }
                    None => 0.0,
                };
                let _ = writeln!(
                    points_csv,
                    "{frame},{time},{joint},{label},{},{},{},{moved_m}",
                    p[0], p[1], p[2]
                );
                *slot = p;
            }
            let [a, b] = pair;
            let _ = writeln!(
                joints_csv,
                "{frame},{time},{joint},{},{},{}",
                (a[0] + b[0]) / 2.0,
                (a[1] + b[1]) / 2.0,
                (a[2] + b[2]) / 2.0
            );
        }
    }
    std::fs::create_dir_all(result_dir).map_err(|e| EvalError::io(result_dir, e))?;
    write_atomic(&result_dir.join("joints.csv"), |w| {
        w.write_all(joints_csv.as_bytes())
    })?;
    write_atomic(&result_dir.join("points.csv"), |w| {
        w.write_all(points_csv.as_bytes())
    })
}
