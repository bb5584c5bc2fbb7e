//! C3D: 3D point data in 512-byte blocks (header, parameters, data), written by
//! hand because the one Rust C3D crate is little used; ezc3d and py-c3d read it
//! in the tests.
//!
//! - Intel byte order (processor type 84), floating-point data (negative
//!   `POINT:SCALE`), one 3D frame per tracked frame, no analog channels.
//! - `POINT:LABELS` are the markers (the joint, `<joint>_a`, `<joint>_b`),
//!   `POINT:UNITS` is [`ExportOptions::units`], `POINT:RATE` the median frame
//!   rate; the vertical axis is [`ExportOptions::up`].
//! - Residuals follow C3D: ≥ 0 is a valid sample, −1 an invalid one. A valid
//!   sample's residual is `1 − confidence` (0 = fully trusted), in steps of
//!   0.01 (`|POINT:SCALE|`); flagged and filled frames are −1. Coordinates are
//!   written on every frame, invalid ones included.
//! - The fourth word of a point is, as the C3D documentation specifies, a
//!   float holding an integer whose low byte is the residual over
//!   `|POINT:SCALE|` and whose high byte is the camera mask (0 here: no
//!   cameras). py-c3d reads it so; ezc3d (1.7) takes the residual from the
//!   high byte, so it reads every valid residual as 0 and only the sign
//!   (valid or not) carries over.

use crate::formats::TrajectoryWriter;
use crate::markers::MarkerTable;
use crate::{ExportOptions, Trajectories};

/// Writes `.c3d`.
#[derive(Debug, Clone, Copy, Default)]
pub struct C3dWriter;

impl TrajectoryWriter for C3dWriter {
    fn name(&self) -> &'static str {
        "c3d"
    }

    fn extension(&self) -> &'static str {
        "c3d"
    }

    fn encode(&self, run: &Trajectories, options: &ExportOptions) -> Result<Vec<u8>, String> {
        c3d_bytes(run, options)
    }
}

const BLOCK: usize = 512;
/// `|POINT:SCALE|`: the residual step (and the integer resolution, were the file converted).
const SCALE: f32 = 0.01;
const INTEL: u8 = 84;

/// The C3D bytes of `run`.
pub fn c3d_bytes(run: &Trajectories, options: &ExportOptions) -> Result<Vec<u8>, String> {
    let table = MarkerTable::new(run);
    let frames = table.frame_count();
    let points = table.markers.len();
    if frames == 0 {
        return Err("no frames to write".into());
    }
    if frames > usize::from(u16::MAX) {
        return Err(format!("{frames} frames: a C3D header holds at most 65535"));
    }
    if points > 255 {
        return Err(format!("{points} markers: POINT:LABELS holds at most 255"));
    }
    let rate = table.rate_hz() as f32;
    let label_len = table
        .markers
        .iter()
        .map(|m| m.name.len())
        .max()
        .unwrap_or(1);
    if label_len > 255 {
        return Err("a marker name is longer than 255 bytes".into());
    }

    // Parameters first: their size gives the data's first block.
    let build = |data_start: u16| {
        let mut p = Parameters::default();
        p.group(1, "POINT", "3-D point parameters");
        p.int16(1, "USED", "markers per frame", &[], &[points as i16]);
        // FRAMES is read as unsigned by the readers above 32767.
        p.int16(1, "FRAMES", "frames", &[], &[frames as u16 as i16]);
        p.float(1, "SCALE", "negative: floating-point data", &[], &[-SCALE]);
        p.float(1, "RATE", "frames per second", &[], &[rate]);
        p.int16(
            1,
            "DATA_START",
            "first data block",
            &[],
            &[data_start as i16],
        );
        p.chars(1, "UNITS", "coordinate unit", &[options.units.symbol()]);
        let names: Vec<&str> = table.markers.iter().map(|m| m.name.as_str()).collect();
        p.chars_fixed(1, "LABELS", "marker names", &names, label_len);
        let descriptions: Vec<String> = table
            .markers
            .iter()
            .map(|m| {
                if m.name.ends_with("_a") || m.name.ends_with("_b") {
                    "tracked surface point".to_owned()
                } else {
                    "joint centre".to_owned()
                }
            })
            .collect();
        let descriptions: Vec<&str> = descriptions.iter().map(String::as_str).collect();
        p.chars_fixed(1, "DESCRIPTIONS", "marker kinds", &descriptions, 21);
        p.group(2, "ANALOG", "analog data");
        p.int16(2, "USED", "analog channels", &[], &[0]);
        // No analog data: readers check RATE / POINT:RATE against the header's 0 samples per frame.
        p.float(2, "RATE", "analog samples per second", &[], &[0.0]);
        p.group(3, "TRIAL", "trial");
        p.int16(3, "ACTUAL_START_FIELD", "first frame", &[2], &[1, 0]);
        let n = frames as u32;
        p.int16(
            3,
            "ACTUAL_END_FIELD",
            "last frame",
            &[2],
            &[(n & 0xFFFF) as u16 as i16, (n >> 16) as i16],
        );
        p.finish()
    };
    let param_blocks = build(0).len().div_ceil(BLOCK).max(1);
    let data_start = 2 + param_blocks;
    let params = build(data_start as u16);

    let mut out = vec![0u8; BLOCK];
    let word = |out: &mut Vec<u8>, w: usize, v: u16| {
        out[(w - 1) * 2..(w - 1) * 2 + 2].copy_from_slice(&v.to_le_bytes());
    };
    out[0] = 2; // parameters start at block 2
    out[1] = 0x50;
    word(&mut out, 2, points as u16);
    word(&mut out, 3, 0); // analog samples per frame, all channels
    word(&mut out, 4, 1); // first frame
    word(&mut out, 5, frames as u16); // last frame
    word(&mut out, 6, 10); // largest gap a reader may interpolate
    out[12..16].copy_from_slice(&(-SCALE).to_le_bytes());
    word(&mut out, 9, data_start as u16);
    word(&mut out, 10, 0); // analog samples per 3D frame
    out[20..24].copy_from_slice(&rate.to_le_bytes());

    let mut section = vec![1u8, 0x50, param_blocks as u8, INTEL];
    section.extend_from_slice(&params);
    section.resize(param_blocks * BLOCK, 0);
    out.extend_from_slice(&section);

    let scale = options.units.per_metre();
    for i in 0..frames {
        for m in &table.markers {
            let p = options.up.from_y_up(m.positions[i]) * scale;
            for c in [p.x, p.y, p.z] {
                out.extend_from_slice(&c.to_le_bytes());
            }
            let residual_word = if m.is_valid(i) {
                let steps = ((1.0 - m.confidences[i].clamp(0.0, 1.0)) / SCALE).round();
                steps.clamp(0.0, 255.0)
            } else {
                -1.0
            };
            out.extend_from_slice(&residual_word.to_le_bytes());
        }
    }
    out.resize(out.len().div_ceil(BLOCK) * BLOCK, 0);
    Ok(out)
}

/// The parameter records after the section's 4-byte header.
#[derive(Default)]
struct Parameters {
    bytes: Vec<u8>,
    /// Where the last record's "offset to next" word is, to zero it at the end.
    last_offset_at: Option<usize>,
}

impl Parameters {
    fn record(&mut self, id: i8, name: &str, body: &[u8], description: &str) {
        self.bytes.push(name.len() as u8);
        self.bytes.push(id as u8);
        self.bytes.extend_from_slice(name.as_bytes());
        let offset = 2 + body.len() + 1 + description.len();
        self.last_offset_at = Some(self.bytes.len());
        self.bytes.extend_from_slice(&(offset as u16).to_le_bytes());
        self.bytes.extend_from_slice(body);
        self.bytes.push(description.len() as u8);
        self.bytes.extend_from_slice(description.as_bytes());
    }

    fn group(&mut self, id: i8, name: &str, description: &str) {
        self.record(-id, name, &[], description);
    }

    fn parameter(
        &mut self,
        id: i8,
        name: &str,
        description: &str,
        kind: i8,
        dims: &[u8],
        data: &[u8],
    ) {
        let mut body = vec![kind as u8, dims.len() as u8];
        body.extend_from_slice(dims);
        body.extend_from_slice(data);
        self.record(id, name, &body, description);
    }

    fn int16(&mut self, id: i8, name: &str, description: &str, dims: &[u8], values: &[i16]) {
        let data: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.parameter(id, name, description, 2, dims, &data);
    }

    fn float(&mut self, id: i8, name: &str, description: &str, dims: &[u8], values: &[f32]) {
        let data: Vec<u8> = values.iter().flat_map(|v| v.to_le_bytes()).collect();
        self.parameter(id, name, description, 4, dims, &data);
    }

    fn chars(&mut self, id: i8, name: &str, description: &str, values: &[&str]) {
        let len = values.iter().map(|v| v.len()).max().unwrap_or(0);
        if values.len() == 1 {
            self.parameter(
                id,
                name,
                description,
                -1,
                &[len as u8],
                values[0].as_bytes(),
            );
        } else {
            self.chars_fixed(id, name, description, values, len);
        }
    }

    /// A 2-D character array: `values.len()` strings padded with spaces to `len`.
    fn chars_fixed(&mut self, id: i8, name: &str, description: &str, values: &[&str], len: usize) {
        let mut data = Vec::with_capacity(len * values.len());
        for v in values {
            data.extend_from_slice(v.as_bytes());
            data.resize(data.len() + len - v.len(), b' ');
        }
        self.parameter(
            id,
            name,
            description,
            -1,
            &[len as u8, values.len() as u8],
            &data,
        );
    }

    fn finish(mut self) -> Vec<u8> {
        if let Some(at) = self.last_offset_at {
            self.bytes[at..at + 2].copy_from_slice(&0u16.to_le_bytes());
        }
        self.bytes
    }
}
