//! TRC, OpenSim's marker file: tab-separated text with a five-line header.
//!
//! Line 1 names the file type, lines 2-3 give `DataRate`, `CameraRate`,
//! `NumFrames`, `NumMarkers`, `Units`, `OrigDataRate`, `OrigDataStartFrame`,
//! `OrigNumFrames`; line 4 the marker names (each followed by two empty cells),
//! line 5 `X1 Y1 Z1 X2 ...`, then a blank line and one row per frame:
//! `Frame#` (from 1), `Time` (s), then x, y, z of every marker in
//! [`ExportOptions::units`] with [`ExportOptions::up`] as the vertical axis.
//! TRC has no residuals: flagged and filled frames are written as they are
//! (the CSV's `flag` and `filled` columns say which they are).

use std::fmt::Write as _;

use crate::formats::TrajectoryWriter;
use crate::markers::MarkerTable;
use crate::{ExportOptions, Trajectories};

/// Writes `.trc`.
#[derive(Debug, Clone, Copy, Default)]
pub struct TrcWriter;

impl TrajectoryWriter for TrcWriter {
    fn name(&self) -> &'static str {
        "trc"
    }

    fn extension(&self) -> &'static str {
        "trc"
    }

    fn encode(&self, run: &Trajectories, options: &ExportOptions) -> Result<Vec<u8>, String> {
        Ok(trc_text(run, options).into_bytes())
    }
}

/// The TRC text of `run`.
#[must_use]
pub fn trc_text(run: &Trajectories, options: &ExportOptions) -> String {
    let table = MarkerTable::new(run);
    let rate = table.rate_hz();
    let frames = table.frame_count();
    let markers = table.markers.len();
    let units = options.units.symbol();
    let scale = options.units.per_metre();
    let mut out = String::new();
    let _ = writeln!(out, "PathFileType\t4\t(X/Y/Z)\ttrajectories.trc");
    let _ = writeln!(
        out,
        "DataRate\tCameraRate\tNumFrames\tNumMarkers\tUnits\tOrigDataRate\tOrigDataStartFrame\tOrigNumFrames"
    );
    let _ = writeln!(
        out,
        "{rate}\t{rate}\t{frames}\t{markers}\t{units}\t{rate}\t1\t{frames}"
    );
    out.push_str("Frame#\tTime");
    for m in &table.markers {
        let _ = write!(out, "\t{}\t\t", m.name);
    }
    out.push_str("\n\t");
    for k in 1..=markers {
        let _ = write!(out, "\tX{k}\tY{k}\tZ{k}");
    }
    out.push_str("\n\n");
    for i in 0..frames {
        let _ = write!(out, "{}\t{}", i + 1, table.times_s[i]);
        for m in &table.markers {
            let p = options.up.from_y_up(m.positions[i]) * scale;
            let _ = write!(out, "\t{}\t{}\t{}", p.x, p.y, p.z);
        }
        out.push('\n');
    }
    out
}
