//! Reading the per-frame position CSV files of the truth and result folders into frame-indexed tables.

use std::collections::{BTreeMap, HashMap};
use std::hash::Hash;
use std::path::{Path, PathBuf};

use crate::error::{EvalError, PointLabel};

/// Header of `joints.csv` in both the truth and the result folder.
pub const JOINTS_HEADER: &[&str] = &["frame", "time", "joint", "x", "y", "z"];
/// Header of the truth's `truth/points.csv`.
pub const TRUTH_POINTS_HEADER: &[&str] = &["frame", "time", "joint", "point", "x", "y", "z"];
/// Header of the result's `points.csv`.
pub const RESULT_POINTS_HEADER: &[&str] = &[
    "frame",
    "time",
    "joint",
    "point",
    "x",
    "y",
    "z",
    "snap_distance",
];

/// Rows of one frame must agree on its time to within this (they are copies of one value).
const SAME_FRAME_TIME_TOLERANCE_S: f64 = 1e-6;

/// Key of a row in a points file: joint name and point label.
pub type PointKey = (String, PointLabel);

/// One frame of a table: its time and the position of every row key.
#[derive(Debug, Clone)]
pub struct FrameRows<K> {
    /// Time of the frame in seconds.
    pub time_s: f64,
    /// Positions in metres, by row key.
    pub rows: HashMap<K, [f64; 3]>,
}

/// A whole position file, indexed by frame number then row key.
#[derive(Debug, Clone)]
pub struct PositionTable<K> {
    /// The file it came from (for error messages).
    pub path: PathBuf,
    /// Frames in ascending order of frame number.
    pub frames: BTreeMap<usize, FrameRows<K>>,
    /// Joint names in order of first appearance.
    pub joints: Vec<String>,
    /// First frame each joint appears in.
    pub first_frame: HashMap<String, usize>,
}

impl<K: Eq + Hash> PositionTable<K> {
    /// Position of `key` in `frame`, if the file has that row.
    pub fn get(&self, frame: usize, key: &K) -> Option<[f64; 3]> {
        self.frames.get(&frame)?.rows.get(key).copied()
    }
}

/// Reads a `frame,time,joint,x,y,z` file.
pub fn read_joints(path: &Path) -> Result<PositionTable<String>, EvalError> {
    read_table(path, JOINTS_HEADER, |_, _| Ok(None)).map(|t| t.map_keys(|(joint, _)| joint))
}

/// Reads a points file (`frame,time,joint,point,x,y,z[,snap_distance]`), with `header` the exact header expected.
pub fn read_points(
    path: &Path,
    header: &'static [&'static str],
) -> Result<PositionTable<PointKey>, EvalError> {
    read_table(path, header, |fields, line| {
        let text = fields.get(3).unwrap_or("");
        match text {
            "a" => Ok(Some('a')),
            "b" => Ok(Some('b')),
            _ => Err(EvalError::BadField {
                path: path.to_path_buf(),
                line,
                field: "point",
                value: text.to_string(),
                // The exporter names a joint's extra pairs `a1`, `b1`, ...; one pair per joint is scored.
                expected: "`a` or `b` (one point pair per joint is scored)",
            }),
        }
    })
    .map(|t| t.map_keys(|(joint, point)| (joint, point.unwrap_or('a'))))
}

type RawKey = (String, Option<PointLabel>);

impl PositionTable<RawKey> {
    fn map_keys<K: Eq + Hash>(self, f: impl Fn(RawKey) -> K) -> PositionTable<K> {
        PositionTable {
            path: self.path,
            frames: self
                .frames
                .into_iter()
                .map(|(frame, rows)| {
                    let mapped = rows.rows.into_iter().map(|(k, v)| (f(k), v)).collect();
                    (
                        frame,
                        FrameRows {
                            time_s: rows.time_s,
                            rows: mapped,
                        },
                    )
                })
                .collect(),
            joints: self.joints,
            first_frame: self.first_frame,
        }
    }
}

/// Shared reader: checks the header, parses frame/time/joint and the x,y,z columns (located by name), and
/// lets `point_of` pull the point label out of points files.
fn read_table(
    path: &Path,
    header: &'static [&'static str],
    point_of: impl Fn(&csv::StringRecord, u64) -> Result<Option<PointLabel>, EvalError>,
) -> Result<PositionTable<RawKey>, EvalError> {
    let file = std::fs::File::open(path).map_err(|e| EvalError::io(path, e))?;
    let mut reader = csv::ReaderBuilder::new()
        .has_headers(true)
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(std::io::BufReader::new(file));
    let csv_error = |source: csv::Error| EvalError::Csv {
        path: path.to_path_buf(),
        line: source.position().map_or(0, |p| p.line()),
        source,
    };
    let found = reader.headers().map_err(csv_error)?;
    // Later columns (a tracker's `confidence,flag`) are allowed and ignored.
    if found.len() < header.len() || found.iter().zip(header).any(|(f, h)| f != *h) {
        return Err(EvalError::Header {
            path: path.to_path_buf(),
            expected: header.join(","),
            found: found.iter().collect::<Vec<_>>().join(","),
        });
    }
    let column = |name: &str| header.iter().position(|h| *h == name).unwrap_or(0);
    let xyz = [column("x"), column("y"), column("z")];
    let snap = header.iter().position(|h| *h == "snap_distance");

    let mut table = PositionTable {
        path: path.to_path_buf(),
        frames: BTreeMap::new(),
        joints: Vec::new(),
        first_frame: HashMap::new(),
    };
    let columns = found.len();
    let mut record = csv::StringRecord::new();
    loop {
        let more = reader.read_record(&mut record).map_err(csv_error)?;
        if !more {
            break;
        }
        let line = record.position().map_or(0, |p| p.line());
        if record.len() != columns {
            return Err(EvalError::FieldCount {
                path: path.to_path_buf(),
                line,
                expected: columns,
                found: record.len(),
            });
        }
        let field = |i: usize| record.get(i).unwrap_or("");
        let bad = |name: &'static str, i: usize, expected: &'static str| EvalError::BadField {
            path: path.to_path_buf(),
            line,
            field: name,
            value: field(i).to_string(),
            expected,
        };
        let frame: usize = field(0)
            .parse()
            .map_err(|_| bad("frame", 0, "a non-negative integer"))?;
        let joint = field(2).to_string();
        if joint.is_empty() {
            return Err(bad("joint", 2, "a joint name"));
        }
        let number = |name: &'static str, i: usize| -> Result<f64, EvalError> {
            let value: f64 = field(i).parse().map_err(|_| bad(name, i, "a number"))?;
            if !value.is_finite() {
                return Err(EvalError::NonFinite {
                    path: path.to_path_buf(),
                    line,
                    frame,
                    joint: joint.clone(),
                    field: name,
                    value,
                });
            }
            Ok(value)
        };
        let time_s = number("time", 1)?;
        let pos_m = [
            number("x", xyz[0])?,
            number("y", xyz[1])?,
            number("z", xyz[2])?,
        ];
        // The snap distance is informative only (a tracker may write NaN for "not snapped"), but it must be a number.
        if let Some(i) = snap {
            field(i)
                .parse::<f64>()
                .map_err(|_| bad("snap_distance", i, "a number"))?;
        }
        let point = point_of(&record, line)?;

        let entry = table.frames.entry(frame).or_insert_with(|| FrameRows {
            time_s,
            rows: HashMap::new(),
        });
        if (entry.time_s - time_s).abs() > SAME_FRAME_TIME_TOLERANCE_S {
            return Err(EvalError::InconsistentTime {
                path: path.to_path_buf(),
                line,
                frame,
                joint,
                time_s,
                first_time_s: entry.time_s,
            });
        }
        match table.first_frame.get_mut(&joint) {
            Some(first) => *first = (*first).min(frame),
            None => {
                table.first_frame.insert(joint.clone(), frame);
                table.joints.push(joint.clone());
            }
        }
        if entry.rows.insert((joint.clone(), point), pos_m).is_some() {
            return Err(EvalError::DuplicateRow {
                path: path.to_path_buf(),
                line,
                frame,
                joint,
                point,
            });
        }
    }
    if table.frames.is_empty() {
        return Err(EvalError::Empty {
            path: path.to_path_buf(),
        });
    }
    Ok(table)
}
