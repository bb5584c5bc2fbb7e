//! Writers of the recorded trajectories. Each writes to a temporary file and
//! renames it, so a failed run leaves no half-written output.

use std::fmt::Write as _;
use std::io::Write as _;
use std::path::{Path, PathBuf};

use voltrack_core::{JointKeyframe, PairKeyframe, PairSide};

use crate::trajectories::json_sample;
use crate::{SpillError, SpilledRun, Trajectories};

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
    /// The spilled keyframes could not be read back.
    #[error(transparent)]
    Spill(#[from] SpillError),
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

const JOINTS_CSV_HEADER: &str = "frame,time,joint,x,y,z,confidence,flag,filled\n";
const POINTS_CSV_HEADER: &str =
    "frame,time,joint,point,x,y,z,snap_distance,confidence,flag,filled\n";

fn joint_row(out: &mut String, k: &JointKeyframe, name: &str, filled: bool) {
    let p = k.position;
    let _ = writeln!(
        out,
        "{},{},{},{},{},{},{},{},{}",
        k.frame,
        k.time_s,
        name,
        p.x,
        p.y,
        p.z,
        k.confidence,
        u8::from(k.flagged),
        u8::from(filled)
    );
}

fn point_rows(
    out: &mut String,
    k: &PairKeyframe,
    name: &str,
    pair_index: usize,
    filled: [bool; 2],
) {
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
            name,
            side.label(),
            p.x,
            p.y,
            p.z,
            k.snap_distances[s],
            k.confidences[s],
            u8::from(k.flagged[s]),
            u8::from(filled[s])
        );
    }
}

/// `joints.csv`: `frame,time,joint,x,y,z,confidence,flag,filled`, one row per frame
/// per joint, frame-major; `flag` is 1 where the confidence is under the
/// run's threshold (the row is kept: flagged, never hidden); `filled` is 1
/// where gap filling replaced the sample.
#[must_use]
pub fn joints_csv(run: &Trajectories) -> String {
    let mut out = String::from(JOINTS_CSV_HEADER);
    for i in 0..run.frame_count() {
        for joint in &run.joints {
            if let Some(k) = joint.keyframes.get(i) {
                joint_row(&mut out, k, &joint.name, joint.is_filled(i));
            }
        }
    }
    out
}

/// `points.csv`: `frame,time,joint,point,x,y,z,snap_distance,confidence,flag,filled`;
/// `point` is `a` or `b` (with several pairs per joint, `a1`, `b1`, ... after the first).
#[must_use]
pub fn points_csv(run: &Trajectories) -> String {
    let mut out = String::from(POINTS_CSV_HEADER);
    for i in 0..run.frame_count() {
        for joint in &run.joints {
            for (pair_index, pair) in joint.pairs.iter().enumerate() {
                let Some(k) = pair.get(i) else { continue };
                let filled = [
                    joint.is_pair_filled(pair_index, i, 0),
                    joint.is_pair_filled(pair_index, i, 1),
                ];
                point_rows(&mut out, k, &joint.name, pair_index, filled);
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

/// A file written through a buffer into a temporary beside `path`, renamed by [`Staged::persist`].
struct Staged {
    path: PathBuf,
    out: std::io::BufWriter<tempfile::NamedTempFile>,
}

impl Staged {
    fn new(path: PathBuf) -> Result<Self, ExportError> {
        let dir = path
            .parent()
            .filter(|d| !d.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        let tmp = tempfile::NamedTempFile::new_in(dir).map_err(|source| ExportError::Io {
            path: path.clone(),
            source,
        })?;
        Ok(Self {
            path,
            out: std::io::BufWriter::with_capacity(1 << 16, tmp),
        })
    }

    fn write(&mut self, text: &str) -> Result<(), ExportError> {
        self.out
            .write_all(text.as_bytes())
            .map_err(|source| ExportError::Io {
                path: self.path.clone(),
                source,
            })
    }

    fn persist(self) -> Result<PathBuf, ExportError> {
        let Self { path, out } = self;
        let io = |source| ExportError::Io {
            path: path.clone(),
            source,
        };
        let tmp = out.into_inner().map_err(|e| io(e.into_error()))?;
        tmp.persist(&path).map_err(|e| io(e.error))?;
        Ok(path)
    }
}

/// [`write_all`] streamed from a spilled run: `joints.csv` and `points.csv`
/// in one pass over the file, `trajectories.json` one joint at a time, byte
/// for byte what [`write_all`] writes for the same run. Nothing is renamed
/// into place until all three are complete.
pub fn write_all_spilled(run: &SpilledRun, dir: &Path) -> Result<Vec<PathBuf>, ExportError> {
    std::fs::create_dir_all(dir).map_err(|source| ExportError::Io {
        path: dir.to_owned(),
        source,
    })?;
    let names: Vec<String> = run.joint_names().map(str::to_owned).collect();
    let mut joints = Staged::new(dir.join("joints.csv"))?;
    let mut points = Staged::new(dir.join("points.csv"))?;
    joints.write(JOINTS_CSV_HEADER)?;
    points.write(POINTS_CSV_HEADER)?;
    let mut failed = None;
    let (mut joint_text, mut point_text) = (String::new(), String::new());
    run.for_each_frame(|_, samples| {
        if failed.is_some() {
            return;
        }
        joint_text.clear();
        point_text.clear();
        for (sample, name) in samples.iter().zip(&names) {
            joint_row(&mut joint_text, &sample.keyframe, name, sample.filled);
            for (p, (k, filled)) in sample.pairs.iter().enumerate() {
                point_rows(&mut point_text, k, name, p, *filled);
            }
        }
        if let Err(e) = joints.write(&joint_text).and(points.write(&point_text)) {
            failed = Some(e);
        }
    })?;
    if let Some(e) = failed {
        return Err(e);
    }
    let json_path = dir.join("trajectories.json");
    let mut json = Staged::new(json_path.clone())?;
    write_json_streamed(run, &names, &mut json)?;
    let mut written = vec![joints.persist()?, points.persist()?];
    written.push(json.persist()?);
    Ok(written)
}

/// [`write_json`] streamed from a spilled run.
pub fn write_json_spilled(run: &SpilledRun, dir: &Path) -> Result<PathBuf, ExportError> {
    std::fs::create_dir_all(dir).map_err(|source| ExportError::Io {
        path: dir.to_owned(),
        source,
    })?;
    let names: Vec<String> = run.joint_names().map(str::to_owned).collect();
    let mut json = Staged::new(dir.join("trajectories.json"))?;
    write_json_streamed(run, &names, &mut json)?;
    json.persist()
}

/// `serde_json::to_string_pretty` of the whole run, written a sample at a time:
/// each sample is pretty-printed on its own and indented to its depth.
fn write_json_streamed(
    run: &SpilledRun,
    names: &[String],
    out: &mut Staged,
) -> Result<(), ExportError> {
    let path = out.path.clone();
    let encode = |e: serde_json::Error| ExportError::Encode {
        path: path.clone(),
        message: e.to_string(),
    };
    let mut head = format!("{{\n  \"frames\": {},\n  \"joints\": [", run.frame_count());
    if names.is_empty() {
        head.push(']');
    }
    out.write(&head)?;
    for (j, name) in names.iter().enumerate() {
        let name = serde_json::to_string(name).map_err(encode)?;
        let comma = if j == 0 { "" } else { "," };
        let open = if run.frame_count() == 0 { "]" } else { "" };
        out.write(&format!(
            "{comma}\n    {{\n      \"name\": {name},\n      \"samples\": [{open}"
        ))?;
        let mut failed = None;
        let mut text = String::new();
        run.for_each_frame(|i, samples| {
            if failed.is_some() {
                return;
            }
            let sample = &samples[j];
            let value = json_sample(&sample.keyframe, sample.pairs.iter().map(|(k, _)| k));
            match serde_json::to_string_pretty(&value) {
                Ok(pretty) => {
                    text.clear();
                    text.push_str(if i == 0 { "\n" } else { ",\n" });
                    for (l, line) in pretty.lines().enumerate() {
                        if l > 0 {
                            text.push('\n');
                        }
                        text.push_str("        ");
                        text.push_str(line);
                    }
                    if let Err(e) = out.write(&text) {
                        failed = Some(e);
                    }
                }
                Err(e) => failed = Some(encode(e)),
            }
        })?;
        if let Some(e) = failed {
            return Err(e);
        }
        let close = if run.frame_count() == 0 {
            ""
        } else {
            "\n      ]"
        };
        out.write(&format!("{close}\n    }}"))?;
    }
    out.write(if names.is_empty() { "\n}" } else { "\n  ]\n}" })
}
