//! Alembic (Ogawa) locators: an animated Xform per marker.
//!
//! The archive's top object holds one Xform per marker (each joint centre,
//! then its `_a` and `_b` points) with a single translate op whose values are
//! the marker's position at each tracked frame, on an acyclic time sampling
//! that stores the frame times exactly. This is what Maya's locators export
//! to; Maya, Houdini and Blender import them as animated empties. Alembic is
//! Y-up and unitless: positions are in the trajectories' units (metres).
//!
//! The layout follows the reference library (AbcCoreOgawa): root group of six
//! children, children before parents, compound property headers with 32-bit
//! sizes, `.ops` constant on the identity time sampling. Sample digests are
//! left zero: readers do not check them (they only key the writer's dedup).

use crate::formats::TrajectoryWriter;
use crate::markers::MarkerTable;
use crate::{ExportOptions, Trajectories};

/// Writes `.abc`.
#[derive(Debug, Clone, Copy, Default)]
pub struct AlembicWriter;

impl TrajectoryWriter for AlembicWriter {
    fn name(&self) -> &'static str {
        "abc"
    }

    fn extension(&self) -> &'static str {
        "abc"
    }

    fn encode(&self, run: &Trajectories, _options: &ExportOptions) -> Result<Vec<u8>, String> {
        alembic_bytes(run)
    }
}

const DATA_BIT: u64 = 1 << 63;
const POD_BOOL: u32 = 0;
const POD_U8: u32 = 1;
const POD_F64: u32 = 11;
const SCALAR: u32 = 1;
const COMPOUND: u32 = 0;
/// Op code of a translate op (type 1 in the high nibble, no hint).
const TRANSLATE_OP: u8 = 0x10;
/// `ACYCLIC_TIME_PER_CYCLE`: marks a time sampling whose times are all stored.
const ACYCLIC: f64 = f64::MAX / 32.0;
/// The library version the layout follows (1.8.12).
const LIBRARY_VERSION: i32 = 10812;
const XFORM_SCHEMA: &str = "schema=AbcGeom_Xform_v3";
const XFORM_METADATA: &str = "schema=AbcGeom_Xform_v3;schemaObjTitle=AbcGeom_Xform_v3:.xform";

/// The Alembic bytes of `run`.
pub fn alembic_bytes(run: &Trajectories) -> Result<Vec<u8>, String> {
    let table = MarkerTable::new(run);
    let n = table.frame_count();
    if n == 0 {
        return Err("no frames to write".into());
    }
    if table.times_s.windows(2).any(|w| w[1] <= w[0]) {
        return Err("frame times must increase".into());
    }
    let samples = u32::try_from(n).map_err(|_| "too many frames".to_owned())?;
    let mut o = Ogawa::new();
    let mut children = Vec::new();
    for marker in &table.markers {
        let ops = o.scalar_property(&[vec![TRANSLATE_OP]]);
        let vals: Vec<Vec<u8>> = marker
            .positions
            .iter()
            .map(|p| {
                p.to_array()
                    .iter()
                    .flat_map(|&c| f64::from(c).to_le_bytes())
                    .collect()
            })
            .collect();
        let vals = o.scalar_property(&vals);
        // Without it the reference reader takes the Xform to be the identity throughout.
        let not_identity = o.scalar_property(&[vec![1u8]]);
        // The reference reader takes the Xform's sample count and times from `.inherits`.
        let inherits = o.scalar_property(&[vec![1u8]]);
        let xform = o.compound(&[
            (
                property_header(SCALAR, POD_BOOL, 1, samples, Some(1), true, ".inherits"),
                inherits,
            ),
            (
                property_header(SCALAR, POD_U8, 1, samples, None, true, ".ops"),
                ops,
            ),
            (
                property_header(SCALAR, POD_F64, 3, samples, Some(1), false, ".vals"),
                vals,
            ),
            (
                property_header(SCALAR, POD_BOOL, 1, 1, None, false, "isNotConstantIdentity"),
                not_identity,
            ),
        ]);
        // The schema on the compound is what the reference reader's IXform checks.
        let mut header = property_header(COMPOUND, 0, 0, 0, None, false, ".xform");
        with_metadata(&mut header, XFORM_SCHEMA);
        let props = o.compound(&[(header, xform)]);
        let object = o.object(props, &[]);
        children.push((marker.name.clone(), XFORM_METADATA, object));
    }
    let top_props = o.compound(&[]);
    let top = o.object(top_props, &children);
    let root = o.root(top, &table.times_s);
    Ok(o.finish(root))
}

/// An Ogawa byte stream under construction.
struct Ogawa {
    buf: Vec<u8>,
}

impl Ogawa {
    fn new() -> Self {
        // Magic, "not yet frozen" (0x00 until finished), version 1, root offset placeholder.
        let mut buf = b"Ogawa\x00\x00\x01".to_vec();
        buf.extend_from_slice(&0u64.to_le_bytes());
        Self { buf }
    }

    /// Appends a data record; returns its child reference.
    fn data(&mut self, payload: &[u8]) -> u64 {
        if payload.is_empty() {
            return DATA_BIT;
        }
        let at = self.buf.len() as u64;
        self.buf
            .extend_from_slice(&(payload.len() as u64).to_le_bytes());
        self.buf.extend_from_slice(payload);
        at | DATA_BIT
    }

    /// Appends a group record; returns its child reference (0 is the empty group).
    fn group(&mut self, children: &[u64]) -> u64 {
        if children.is_empty() {
            return 0;
        }
        let at = self.buf.len() as u64;
        self.buf
            .extend_from_slice(&(children.len() as u64).to_le_bytes());
        for c in children {
            self.buf.extend_from_slice(&c.to_le_bytes());
        }
        at
    }

    /// A scalar property group: one sample block (16-byte digest, then the value) per sample.
    fn scalar_property(&mut self, samples: &[Vec<u8>]) -> u64 {
        let children: Vec<u64> = samples
            .iter()
            .map(|s| {
                let mut payload = vec![0u8; 16];
                payload.extend_from_slice(s);
                self.data(&payload)
            })
            .collect();
        self.group(&children)
    }

    /// A compound property: its properties' groups, then their header records.
    fn compound(&mut self, props: &[(Vec<u8>, u64)]) -> u64 {
        let mut children: Vec<u64> = props.iter().map(|p| p.1).collect();
        let headers: Vec<u8> = props.iter().flat_map(|p| p.0.iter().copied()).collect();
        children.push(self.data(&headers));
        self.group(&children)
    }

    /// An object: its property compound, its children's groups, then their headers.
    fn object(&mut self, props: u64, children: &[(String, &str, u64)]) -> u64 {
        let mut refs = vec![props];
        let mut headers = Vec::new();
        for (name, metadata, group) in children {
            refs.push(*group);
            headers.extend_from_slice(&(name.len() as u32).to_le_bytes());
            headers.extend_from_slice(name.as_bytes());
            headers.push(0xFF); // metadata inline
            headers.extend_from_slice(&(metadata.len() as u32).to_le_bytes());
            headers.extend_from_slice(metadata.as_bytes());
        }
        headers.extend_from_slice(&[0u8; 32]); // properties and children hashes (informational)
        refs.push(self.data(&headers));
        self.group(&refs)
    }

    /// The archive root: versions, top object, metadata, time samplings, indexed metadata.
    fn root(&mut self, top: u64, times_s: &[f64]) -> u64 {
        let version = self.data(&0i32.to_le_bytes());
        let library = self.data(&LIBRARY_VERSION.to_le_bytes());
        let metadata =
            self.data(concat!("_ai_Application=voltrack ", env!("CARGO_PKG_VERSION")).as_bytes());
        let mut ts = Vec::new();
        // 0: identity sampling; 1: the frame times.
        ts.extend_from_slice(&1u32.to_le_bytes());
        ts.extend_from_slice(&1.0f64.to_le_bytes());
        ts.extend_from_slice(&1u32.to_le_bytes());
        ts.extend_from_slice(&0.0f64.to_le_bytes());
        ts.extend_from_slice(&(times_s.len() as u32).to_le_bytes());
        ts.extend_from_slice(&ACYCLIC.to_le_bytes());
        ts.extend_from_slice(&(times_s.len() as u32).to_le_bytes());
        for t in times_s {
            ts.extend_from_slice(&t.to_le_bytes());
        }
        let ts = self.data(&ts);
        self.group(&[version, library, top, metadata, ts, DATA_BIT])
    }

    /// Points the header at `root` and marks the file as cleanly closed.
    fn finish(mut self, root: u64) -> Vec<u8> {
        self.buf[8..16].copy_from_slice(&root.to_le_bytes());
        self.buf[5] = 0xFF;
        self.buf
    }
}

/// A property header record, sizes as u32 (hint 2), metadata empty.
fn property_header(
    kind: u32,
    pod: u32,
    extent: u32,
    num_samples: u32,
    time_sampling: Option<u32>,
    constant: bool,
    name: &str,
) -> Vec<u8> {
    let mut info = kind | (2 << 2);
    if kind != COMPOUND {
        info |= (pod << 4) | (extent << 12);
        if time_sampling.is_some() {
            info |= 0x100;
        }
        if constant {
            info |= 0x800;
        }
    }
    let mut v = info.to_le_bytes().to_vec();
    if kind != COMPOUND {
        v.extend_from_slice(&num_samples.to_le_bytes());
        if let Some(ts) = time_sampling {
            v.extend_from_slice(&ts.to_le_bytes());
        }
    }
    v.extend_from_slice(&(name.len() as u32).to_le_bytes());
    v.extend_from_slice(name.as_bytes());
    v
}

/// Gives a header record from [`property_header`] an inline metadata string.
fn with_metadata(header: &mut Vec<u8>, metadata: &str) {
    let info = u32::from_le_bytes([header[0], header[1], header[2], header[3]]) | (0xFF << 20);
    header[..4].copy_from_slice(&info.to_le_bytes());
    header.extend_from_slice(&(metadata.len() as u32).to_le_bytes());
    header.extend_from_slice(metadata.as_bytes());
}
