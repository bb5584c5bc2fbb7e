//! A minimal Alembic-on-Ogawa writer for tests and benches: one PolyMesh, optionally
//! under one animated translate Xform, uniform time sampling. It lays the file out the
//! way the reference library does (children before parents, identical sample blocks
//! shared unless asked not to), so it can also build the malformed variants tests need.
#![allow(dead_code)]

use std::collections::HashMap;

const DATA_BIT: u64 = 1 << 63;

/// One mesh sample: positions, face indices (clockwise, as Alembic stores them), face counts.
#[derive(Debug, Clone, Default)]
pub struct Sample {
    pub positions: Vec<[f32; 3]>,
    pub face_indices: Vec<i32>,
    pub face_counts: Vec<i32>,
}

/// Ogawa byte stream under construction.
pub struct Ogawa {
    pub buf: Vec<u8>,
    /// Payload -> offset, so equal sample blocks are stored once.
    shared: Option<HashMap<Vec<u8>, u64>>,
}

impl Ogawa {
    pub fn new(share_blocks: bool) -> Self {
        let mut buf = b"Ogawa\x00\x00\x01".to_vec();
        buf.extend_from_slice(&0u64.to_le_bytes());
        Self {
            buf,
            shared: share_blocks.then(HashMap::new),
        }
    }

    /// Appends a data block; returns its child reference.
    pub fn data(&mut self, payload: &[u8]) -> u64 {
        if payload.is_empty() {
            return DATA_BIT;
        }
        if let Some(map) = &self.shared
            && let Some(&pos) = map.get(payload)
        {
            return pos | DATA_BIT;
        }
        let pos = self.buf.len() as u64;
        self.buf
            .extend_from_slice(&(payload.len() as u64).to_le_bytes());
        self.buf.extend_from_slice(payload);
        if let Some(map) = &mut self.shared {
            map.insert(payload.to_vec(), pos);
        }
        pos | DATA_BIT
    }

    /// Appends a group; returns its child reference.
    pub fn group(&mut self, children: &[u64]) -> u64 {
        if children.is_empty() {
            return 0;
        }
        let pos = self.buf.len() as u64;
        self.buf
            .extend_from_slice(&(children.len() as u64).to_le_bytes());
        for c in children {
            self.buf.extend_from_slice(&c.to_le_bytes());
        }
        pos
    }

    /// Points the header at `root` and marks the file as cleanly closed.
    pub fn finish(mut self, root: u64) -> Vec<u8> {
        self.buf[8..16].copy_from_slice(&root.to_le_bytes());
        self.buf[5] = 0xFF;
        self.buf
    }
}

/// POD codes used here.
pub const POD_BOOL: u32 = 0;
pub const POD_U8: u32 = 1;
pub const POD_I32: u32 = 6;
pub const POD_F32: u32 = 10;
pub const POD_F64: u32 = 11;

/// A property header record; sizes always as u32 (hint 2).
pub fn property_header(
    kind: u32,
    pod: u32,
    extent: u32,
    num_samples: u32,
    time_sampling: u32,
    name: &str,
) -> Vec<u8> {
    let mut info = kind | (2 << 2);
    let mut v = Vec::new();
    if kind != 0 {
        info |= (pod << 4) | 0x100 | (extent << 12);
    }
    v.extend_from_slice(&info.to_le_bytes());
    if kind != 0 {
        v.extend_from_slice(&num_samples.to_le_bytes());
        v.extend_from_slice(&time_sampling.to_le_bytes());
    }
    v.extend_from_slice(&(name.len() as u32).to_le_bytes());
    v.extend_from_slice(name.as_bytes());
    v
}

/// A sample block: zero digest, then the value bytes.
fn sample_block(o: &mut Ogawa, value: &[u8]) -> u64 {
    if value.is_empty() {
        return DATA_BIT;
    }
    let mut payload = vec![0u8; 16];
    payload.extend_from_slice(value);
    o.data(&payload)
}

/// An array property storing every sample: [data, dims] per sample.
pub fn array_property(o: &mut Ogawa, samples: &[Vec<u8>]) -> u64 {
    let mut children = Vec::new();
    for s in samples {
        children.push(sample_block(o, s));
        children.push(DATA_BIT);
    }
    o.group(&children)
}

/// A scalar property storing every sample.
pub fn scalar_property(o: &mut Ogawa, samples: &[Vec<u8>]) -> u64 {
    let children: Vec<u64> = samples.iter().map(|s| sample_block(o, s)).collect();
    o.group(&children)
}

/// A compound of (header record, storage) pairs.
pub fn compound(o: &mut Ogawa, props: &[(Vec<u8>, u64)]) -> u64 {
    let mut children: Vec<u64> = props.iter().map(|p| p.1).collect();
    let headers: Vec<u8> = props.iter().flat_map(|p| p.0.clone()).collect();
    children.push(o.data(&headers));
    o.group(&children)
}

/// An object group: properties, children (name, metadata, group).
pub fn object(o: &mut Ogawa, props: u64, children: &[(&str, &str, u64)]) -> u64 {
    let mut refs = vec![props];
    let mut headers = Vec::new();
    for (name, md, group) in children {
        refs.push(*group);
        headers.extend_from_slice(&(name.len() as u32).to_le_bytes());
        headers.extend_from_slice(name.as_bytes());
        headers.push(0xFF);
        headers.extend_from_slice(&(md.len() as u32).to_le_bytes());
        headers.extend_from_slice(md.as_bytes());
    }
    headers.extend_from_slice(&[0u8; 32]);
    refs.push(o.data(&headers));
    o.group(&refs)
}

/// The root group around the top object, with identity sampling 0 and `fps` sampling 1.
pub fn root(o: &mut Ogawa, top: u64, fps: f64) -> u64 {
    let version = o.data(&0i32.to_le_bytes());
    let library = o.data(&10812i32.to_le_bytes());
    let md = o.data(b"_ai_Application=voltrack tests");
    let mut ts = Vec::new();
    for (tpc, start) in [(1.0f64, 0.0f64), (1.0 / fps, 0.0)] {
        ts.extend_from_slice(&1u32.to_le_bytes());
        ts.extend_from_slice(&tpc.to_le_bytes());
        ts.extend_from_slice(&1u32.to_le_bytes());
        ts.extend_from_slice(&start.to_le_bytes());
    }
    let ts = o.data(&ts);
    o.group(&[version, library, top, md, ts, DATA_BIT])
}

fn bytes_of<T: Copy, const N: usize>(v: &[T], f: impl Fn(T) -> [u8; N]) -> Vec<u8> {
    v.iter().flat_map(|&x| f(x)).collect()
}

/// The `.geom` compound of a PolyMesh with these samples.
pub fn polymesh_props(o: &mut Ogawa, samples: &[Sample]) -> u64 {
    let n = samples.len() as u32;
    let p: Vec<Vec<u8>> = samples
        .iter()
        .map(|s| {
            s.positions
                .iter()
                .flat_map(|q| bytes_of(q, f32::to_le_bytes))
                .collect()
        })
        .collect();
    let fi: Vec<Vec<u8>> = samples
        .iter()
        .map(|s| bytes_of(&s.face_indices, i32::to_le_bytes))
        .collect();
    let fc: Vec<Vec<u8>> = samples
        .iter()
        .map(|s| bytes_of(&s.face_counts, i32::to_le_bytes))
        .collect();
    let p = array_property(o, &p);
    let fi = array_property(o, &fi);
    let fc = array_property(o, &fc);
    let geom = compound(
        o,
        &[
            (property_header(2, POD_F32, 3, n, 1, "P"), p),
            (property_header(2, POD_I32, 1, n, 1, ".faceIndices"), fi),
            (property_header(2, POD_I32, 1, n, 1, ".faceCounts"), fc),
        ],
    );
    compound(o, &[(property_header(0, 0, 0, 0, 0, ".geom"), geom)])
}

pub const POLYMESH_MD: &str = "schema=AbcGeom_PolyMesh_v1;schemaBaseType=AbcGeom_GeomBase_v1;schemaObjTitle=AbcGeom_PolyMesh_v1:.geom";
pub const XFORM_MD: &str = "schema=AbcGeom_Xform_v3;schemaObjTitle=AbcGeom_Xform_v3:.xform";

/// An archive with PolyMesh `/mesh`, or `/xf/mesh` when `translations` (one per sample)
/// are given for a parent Xform.
pub fn mesh_archive(
    samples: &[Sample],
    translations: Option<&[[f64; 3]]>,
    share_blocks: bool,
) -> Vec<u8> {
    let mut o = Ogawa::new(share_blocks);
    let props = polymesh_props(&mut o, samples);
    let leaf = object(&mut o, props, &[]);
    let top_child = match translations {
        None => ("mesh", POLYMESH_MD, leaf),
        Some(t) => {
            let n = t.len() as u32;
            let ops = scalar_property(&mut o, &vec![vec![0x10u8]; t.len()]);
            let vals: Vec<Vec<u8>> = t.iter().map(|v| bytes_of(v, f64::to_le_bytes)).collect();
            let vals = scalar_property(&mut o, &vals);
            let xform = compound(
                &mut o,
                &[
                    (property_header(1, POD_U8, 1, n, 0, ".ops"), ops),
                    (property_header(1, POD_F64, 3, n, 1, ".vals"), vals),
                ],
            );
            let xprops = compound(&mut o, &[(property_header(0, 0, 0, 0, 0, ".xform"), xform)]);
            let xf = object(&mut o, xprops, &[("mesh", POLYMESH_MD, leaf)]);
            ("xf", XFORM_MD, xf)
        }
    };
    let top = object(&mut o, 0, &[top_child]);
    let root = root(&mut o, top, 24.0);
    o.finish(root)
}

/// A grid of `nx * ny` quads (2 triangles each), wound clockwise as Alembic stores them.
pub fn grid(nx: usize, ny: usize, phase: f32) -> Sample {
    let mut s = Sample::default();
    for j in 0..=ny {
        for i in 0..=nx {
            let (x, y) = (i as f32 / nx as f32, j as f32 / ny as f32);
            s.positions
                .push([x, y, 0.05 * (6.0 * x + phase).sin() * (4.0 * y).cos()]);
        }
    }
    for j in 0..ny {
        for i in 0..nx {
            let a = (j * (nx + 1) + i) as i32;
            let w = nx as i32;
            s.face_indices
                .extend_from_slice(&[a, a + w + 1, a + w + 2, a + 1]);
            s.face_counts.push(4);
        }
    }
    s
}
