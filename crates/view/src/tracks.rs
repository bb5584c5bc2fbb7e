//! Joint and point tracks read from `joints.csv` and `points.csv`, for the page.
//!
//! Columns are found by name, so the files of `voltrack track` (`frame,time,
//! joint,x,y,z` and `frame,time,joint,point,x,y,z,snap_distance`, with
//! `confidence,flag` at the end where present) and the truth files of
//! `voltrack synth` (no snap distance, no confidence) read alike.

use std::collections::BTreeMap;
use std::path::Path;

use serde::Serialize;

use crate::ViewError;

/// One track: a joint, or one point of a joint's pair.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Track {
    /// The joint's name.
    pub joint: String,
    /// `a` or `b` for a point, `None` for the joint centre.
    pub point: Option<String>,
    /// x, y, z per frame (flattened; `null` where the frame has no row).
    pub xyz: Vec<Option<f32>>,
    /// The prediction's distance to the surface per frame, when the file has it.
    pub snap_distance: Option<Vec<Option<f32>>>,
    /// Confidence per frame (0 to 1), when the file has it.
    pub confidence: Option<Vec<Option<f32>>>,
    /// Frames flagged as below the confidence threshold.
    pub flagged: Vec<usize>,
}

/// Every track of one file, all the same length.
#[derive(Debug, Clone, PartialEq, Serialize, Default)]
pub struct Tracks {
    /// Frames covered (the largest frame index plus one).
    pub frames: usize,
    /// The tracks, in the order they first appear in the file.
    pub tracks: Vec<Track>,
}

fn truthy(text: &str) -> bool {
    matches!(
        text.trim().to_ascii_lowercase().as_str(),
        "1" | "true" | "yes" | "flagged"
    )
}

/// Reads a joints or points file; `points` says whether it has a `point` column.
pub fn read_tracks(path: &Path, points: bool) -> Result<Tracks, ViewError> {
    let error = |message: String| ViewError::Tracks {
        path: path.to_owned(),
        message,
    };
    let mut reader = csv::Reader::from_path(path).map_err(|e| error(e.to_string()))?;
    let headers = reader.headers().map_err(|e| error(e.to_string()))?.clone();
    let column = |name: &str| headers.iter().position(|h| h.trim() == name);
    let required = |name: &str| {
        column(name).ok_or_else(|| error(format!("has no `{name}` column (header: {headers:?})")))
    };
    let frame_col = required("frame")?;
    let joint_col = required("joint")?;
    let point_col = if points {
        Some(required("point")?)
    } else {
        None
    };
    let xyz_cols = [required("x")?, required("y")?, required("z")?];
    let snap_col = column("snap_distance");
    let confidence_col = column("confidence");
    let flag_col = column("flag");

    struct Row {
        frame: usize,
        xyz: [f32; 3],
        snap: Option<f32>,
        confidence: Option<f32>,
        flagged: bool,
    }
    let mut order: Vec<(String, Option<String>)> = Vec::new();
    let mut rows: BTreeMap<usize, Vec<Row>> = BTreeMap::new();
    let mut frames = 0;
    for (line, record) in reader.records().enumerate() {
        // Line 1 is the header.
        let at = |message: String| error(format!("line {}: {message}", line + 2));
        let record = record.map_err(|e| at(e.to_string()))?;
        let field = |col: usize| record.get(col).unwrap_or("").trim();
        let number = |col: usize, name: &str| -> Result<f32, ViewError> {
            field(col)
                .parse::<f32>()
                .map_err(|_| at(format!("`{name}` is `{}`, not a number", field(col))))
        };
        let optional = |col: Option<usize>, name: &str| -> Result<Option<f32>, ViewError> {
            match col.map(field) {
                None | Some("") => Ok(None),
                Some(_) => number(col.unwrap_or_default(), name).map(Some),
            }
        };
        let frame: usize = field(frame_col).parse().map_err(|_| {
            at(format!(
                "`frame` is `{}`, not a frame index",
                field(frame_col)
            ))
        })?;
        let key = (
            field(joint_col).to_owned(),
            point_col.map(|c| field(c).to_owned()),
        );
        let track = match order.iter().position(|k| *k == key) {
            Some(i) => i,
            None => {
                order.push(key);
                order.len() - 1
            }
        };
        rows.entry(track).or_default().push(Row {
            frame,
            xyz: [
                number(xyz_cols[0], "x")?,
                number(xyz_cols[1], "y")?,
                number(xyz_cols[2], "z")?,
            ],
            snap: optional(snap_col, "snap_distance")?,
            confidence: optional(confidence_col, "confidence")?,
            flagged: flag_col.is_some_and(|c| truthy(field(c))),
        });
        frames = frames.max(frame + 1);
    }
    let tracks = order
        .into_iter()
        .enumerate()
        .map(|(i, (joint, point))| {
            let mut track = Track {
                joint,
                point,
                xyz: vec![None; 3 * frames],
                snap_distance: snap_col.map(|_| vec![None; frames]),
                confidence: confidence_col.map(|_| vec![None; frames]),
                flagged: Vec::new(),
            };
            for row in rows.remove(&i).unwrap_or_default() {
                for (k, c) in row.xyz.into_iter().enumerate() {
                    track.xyz[3 * row.frame + k] = Some(c).filter(|c| c.is_finite());
                }
                if let Some(s) = &mut track.snap_distance {
                    s[row.frame] = row.snap;
                }
                if let Some(c) = &mut track.confidence {
                    c[row.frame] = row.confidence;
                }
                if row.flagged {
                    track.flagged.push(row.frame);
                }
            }
            track.flagged.sort_unstable();
            track.flagged.dedup();
            track
        })
        .collect();
    Ok(Tracks { frames, tracks })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reads_today_s_columns_and_the_confidence_ones() {
        let dir = tempfile::tempdir().unwrap();
        let plain = dir.path().join("points.csv");
        std::fs::write(
            &plain,
            "frame,time,joint,point,x,y,z,snap_distance\n0,0,elbow,a,1,2,3,0\n1,0.03,elbow,a,1,2,4,0.01\n0,0,elbow,b,0,0,0,0\n",
        )
        .unwrap();
        let t = read_tracks(&plain, true).unwrap();
        assert_eq!(t.frames, 2);
        assert_eq!(t.tracks.len(), 2);
        assert_eq!(t.tracks[0].point.as_deref(), Some("a"));
        assert_eq!(t.tracks[0].xyz[3..6], [Some(1.0), Some(2.0), Some(4.0)]);
        assert_eq!(t.tracks[1].xyz[3], None);
        assert_eq!(t.tracks[0].confidence, None);
        assert_eq!(t.tracks[0].snap_distance.as_ref().unwrap()[1], Some(0.01));

        let flagged = dir.path().join("joints.csv");
        std::fs::write(
            &flagged,
            "frame,time,joint,x,y,z,confidence,flag\n0,0,elbow,1,2,3,0.9,false\n1,0.03,elbow,1,2,3,0.2,true\n",
        )
        .unwrap();
        let t = read_tracks(&flagged, false).unwrap();
        assert_eq!(t.tracks[0].confidence.as_ref().unwrap()[1], Some(0.2));
        assert_eq!(t.tracks[0].flagged, [1]);
    }

    #[test]
    fn bad_rows_name_the_file_line_and_column() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("joints.csv");
        std::fs::write(&path, "frame,time,joint,x,y,z\n0,0,elbow,1,oops,3\n").unwrap();
        let e = read_tracks(&path, false).unwrap_err().to_string();
        assert!(
            e.contains("joints.csv") && e.contains("line 2") && e.contains("`y` is `oops`"),
            "{e}"
        );
        std::fs::write(&path, "frame,joint,x,y\n").unwrap();
        let e = read_tracks(&path, false).unwrap_err().to_string();
        assert!(e.contains("no `z` column"), "{e}");
    }
}
