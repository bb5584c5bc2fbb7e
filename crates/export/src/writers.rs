//! Writers of the recorded trajectories. Each writes to a temporary file and
//! renames it, so a failed run leaves no half-written output.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use voltrack_core::PairSide;

use crate::Trajectories;

/// A writer could not write its file.
#[derive(Debug, thiserror::Error)]
pub enum ExportError {
    /// The file or its folder could not be written.
    #[error("cannot write {path}: {source}", path = path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The data could not be encoded.
    #[error("cannot encode {path}: {message}", path = path.display())]
    Encode {
        /// The file.
        path: PathBuf,
        /// What went wrong.
        message: String,
    },
}

pub(crate) fn write_file(path: &Path, bytes: &[u8]) -> Result<(), ExportError> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let io = |source| ExportError::Io {
        path: path.to_owned(),
        source,
    };
    let mut tmp = tempfile::NamedTempFile::new_in(dir).map_err(io)?;
    tmp.write_all(bytes).map_err(io)?;
    tmp.persist(path).map_err(|e| io(e.error))?;
    Ok(())
}

/// `joints.csv`: `frame,time,joint,x,y,z,confidence,flag,filled`, one row per frame
/// per joint, frame-major; `flag` is 1 where the confidence is under the
/// run's threshold (the row is kept: flagged, never hidden); `filled` is 1
/// where gap filling replaced the sample.
#[must_use]
pub fn joints_csv(run: &Trajectories) -> String {
    let mut out = String::from("frame,time,joint,x,y,z,confidence,flag,filled\n");
    for i in 0..run.frame_count() {
        for joint in &run.joints {
            if let Some(k) = joint.keyframes.get(i) {
                let p = k.position;
                let _ = writeln!(
                    out,
                    "{},{},{},{},{},{},{},{},{}",
                    k.frame,
                    k.time_s,
                    joint.name,
                    p.x,
                    p.y,
                    p.z,
                    k.confidence,
                    u8::from(k.flagged),
                    u8::from(joint.is_filled(i))
                );
            }
        }
    }
    out
}

/// `points.csv`: `frame,time,joint,point,x,y,z,snap_distance,confidence,flag,filled`;
/// `point` is `a` or `b` (with several pairs per joint, `a1`, `b1`, ... after the first).
#[must_use]
pub fn points_csv(run: &Trajectories) -> String {
    let mut out =
        String::from("frame,time,joint,point,x,y,z,snap_distance,confidence,flag,filled\n");
    for i in 0..run.frame_count() {
        for joint in &run.joints {
            for (pair_index, pair) in joint.pairs.iter().enumerate() {
                let Some(k) = pair.get(i) else { continue };
                for (s, side) in PairSide::BOTH.iter().enumerate() {
                    let p = k.positions[s];
                    let suffix = if pair_index == 0 {
                        String::new()
                    } else {
                        pair_index.to_string()
                    };
                    let _ = writeln!(
                        out,
                        "{},{},{},{}{suffix},{},{},{},{},{},{},{}",
                        k.frame,
                        k.time_s,
                        joint.name,
                        side.label(),
                        p.x,
                        p.y,
                        p.z,
                        k.snap_distances[s],
                        k.confidences[s],
                        u8::from(k.flagged[s]),
                        u8::from(joint.is_pair_filled(pair_index, i, s))
                    );
                }
            }
        }
    }
    out
}

/// `trajectories.json`: per joint, per frame, the centre and each pair's points.
pub fn trajectories_json(run: &Trajectories) -> Result<String, serde_json::Error> {
    serde_json::to_string_pretty(&run.to_json())
}

/// Writes `trajectories.json` into `dir` (created if missing).
pub fn write_json(run: &Trajectories, dir: &Path) -> Result<PathBuf, ExportError> {
    std::fs::create_dir_all(dir).map_err(|source| ExportError::Io {
        path: dir.to_owned(),
        source,
    })?;
    let path = dir.join("trajectories.json");
    let json = trajectories_json(run).map_err(|e| ExportError::Encode {
        path: path.clone(),
        message: e.to_string(),
    })?;
    write_file(&path, json.as_bytes())?;
    Ok(path)
}

/// Writes `joints.csv`, `points.csv` and `trajectories.json` into `dir` (created if missing).
pub fn write_all(run: &Trajectories, dir: &Path) -> Result<Vec<PathBuf>, ExportError> {
    std::fs::create_dir_all(dir).map_err(|source| ExportError::Io {
        path: dir.to_owned(),
        source,
    })?;
    let json_path = dir.join("trajectories.json");
    let json = trajectories_json(run).map_err(|e| ExportError::Encode {
        path: json_path.clone(),
        message: e.to_string(),
    })?;
    let files = [
        (dir.join("joints.csv"), joints_csv(run)),
        (dir.join("points.csv"), points_csv(run)),
        (json_path, json),
    ];
    let mut written = Vec::new();
    for (path, text) in files {
        write_file(&path, text.as_bytes())?;
        written.push(path);
    }
    Ok(written)
}
