//! The Alembic layer on Ogawa: archive root, object hierarchy, properties and samples.

use std::collections::HashSet;
use std::fs::File;
use std::path::{Path, PathBuf};

use super::ogawa::{Bytes, Container, Data, Group, Node};
use super::time_sampling::TimeSampling;
use crate::IoError;

/// Deepest object hierarchy accepted; deeper files are treated as malformed (and
/// the bound keeps the walk finite on crafted inputs).
const MAX_OBJECT_DEPTH: usize = 256;
/// The reference reader refuses larger indexed-metadata tables.
const MAX_INDEXED_METADATA_BYTES: usize = 65536;
/// Size of the two hashes closing an object's child-header block.
const OBJECT_HASH_TRAILER: usize = 32;
/// Size of the digest leading every sample's data block.
const SAMPLE_DIGEST: usize = 16;

/// The message given for archives in the older HDF5 backend.
pub(crate) const HDF5_MESSAGE: &str = "HDF5 Alembic archives are not supported; re-export as Ogawa";

/// An opened Alembic (Ogawa) archive: its object hierarchy, ready to read samples from.
///
/// The file is memory-mapped; samples are decoded only when asked for.
pub struct AlembicArchive {
    path: PathBuf,
    container: Container,
    time_samplings: Vec<TimeSampling>,
    objects: Vec<Object>,
    indexed_metadata: Vec<String>,
    application: Option<String>,
}

/// One object of the hierarchy.
#[derive(Debug, Clone)]
pub(crate) struct Object {
    /// Full path, `/parent/child`; the top object is `/`.
    pub(crate) path: String,
    /// The object's metadata string (`schema=...;...`).
    pub(crate) metadata: String,
    /// Index of the parent in [`AlembicArchive::objects`]; `None` for the top object.
    pub(crate) parent: Option<usize>,
    /// The object's top compound property.
    pub(crate) properties: Node,
}

/// What a property holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Kind {
    /// Named sub-properties.
    Compound,
    /// One value of `extent` PODs per sample.
    Scalar,
    /// A variable-length array of `extent`-tuples per sample.
    Array,
}

/// Plain-old-data element types.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Pod {
    Bool,
    U8,
    I8,
    U16,
    I16,
    U32,
    I32,
    U64,
    I64,
    F16,
    F32,
    F64,
    String,
    WString,
}

impl Pod {
    fn from_code(code: u32) -> Option<Self> {
        Some(match code {
            0 => Self::Bool,
            1 => Self::U8,
            2 => Self::I8,
            3 => Self::U16,
            4 => Self::I16,
            5 => Self::U32,
            6 => Self::I32,
            7 => Self::U64,
            8 => Self::I64,
            9 => Self::F16,
            10 => Self::F32,
            11 => Self::F64,
            12 => Self::String,
            13 => Self::WString,
            _ => return None,
        })
    }

    /// Bytes of one POD; `None` for strings, which have no fixed size.
    pub(crate) fn size(self) -> Option<usize> {
        Some(match self {
            Self::Bool | Self::U8 | Self::I8 => 1,
            Self::U16 | Self::I16 | Self::F16 => 2,
            Self::U32 | Self::I32 | Self::F32 => 4,
            Self::U64 | Self::I64 | Self::F64 => 8,
            Self::String | Self::WString => return None,
        })
    }
}

/// A property header with where its samples are stored.
#[derive(Debug, Clone)]
pub(crate) struct Property {
    pub(crate) name: String,
    pub(crate) kind: Kind,
    pub(crate) pod: Pod,
    pub(crate) extent: usize,
    pub(crate) num_samples: u64,
    first_changed: u64,
    last_changed: u64,
    pub(crate) time_sampling: usize,
    pub(crate) metadata: String,
    node: Node,
}

impl Property {
    /// Number of distinct samples stored (1 for a constant property).
    pub(crate) fn stored_samples(&self) -> u64 {
        if self.num_samples == 0 {
            0
        } else if self.first_changed == 0 && self.last_changed == 0 {
            1
        } else {
            // Checked on reading: first_changed <= last_changed + 1.
            self.last_changed + 2 - self.first_changed
        }
    }

    /// The stored sample that stands for logical sample `i`.
    fn physical_index(&self, i: u64) -> u64 {
        let (fc, lc) = (self.first_changed, self.last_changed);
        if fc == 0 && lc == 0 || i < fc {
            0
        } else if i >= lc {
            lc + 1 - fc
        } else {
            i - fc + 1
        }
    }
}

/// Reads the value of `key` in a metadata string (`k=v;k=v`), first occurrence wins.
pub(crate) fn metadata_value<'a>(metadata: &'a str, key: &str) -> Option<&'a str> {
    metadata
        .split(';')
        .filter_map(|kv| kv.split_once('='))
        .find(|(k, _)| *k == key)
        .map(|(_, v)| v)
}

/// Little-endian reader over a header block.
struct Cursor<'a> {
    bytes: &'a [u8],
}

impl<'a> Cursor<'a> {
    fn take(&mut self, n: usize, what: &str) -> Result<&'a [u8], String> {
        if n > self.bytes.len() {
            return Err(format!(
                "{what} needs {n} bytes but the header block has {} left",
                self.bytes.len()
            ));
        }
        let (head, rest) = self.bytes.split_at(n);
        self.bytes = rest;
        Ok(head)
    }
    fn u8(&mut self, what: &str) -> Result<u8, String> {
        Ok(self.take(1, what)?[0])
    }
    fn u32(&mut self, what: &str) -> Result<u32, String> {
        let b = self.take(4, what)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    /// An unsigned integer of width given by the size hint (0: u8, 1: u16, 2: u32).
    fn sized(&mut self, hint: u32, what: &str) -> Result<u64, String> {
        Ok(match hint {
            0 => u64::from(self.u8(what)?),
            1 => {
                let b = self.take(2, what)?;
                u64::from(u16::from_le_bytes([b[0], b[1]]))
            }
            _ => u64::from(self.u32(what)?),
        })
    }
    fn string(&mut self, n: u64, what: &str) -> Result<String, String> {
        let n = usize::try_from(n).map_err(|_| format!("{what} is too long"))?;
        let b = self.take(n, what)?;
        String::from_utf8(b.to_vec()).map_err(|_| format!("{what} is not UTF-8"))
    }
}

impl AlembicArchive {
    /// Opens and maps `path`, and reads its object hierarchy.
    pub fn open(path: &Path) -> Result<Self, IoError> {
        let io = |source| IoError::Io {
            path: path.to_path_buf(),
            source,
        };
        let file = File::open(path).map_err(io)?;
        let bytes = Bytes::map(&file).map_err(io)?;
        Self::from_backing(path.to_path_buf(), bytes)
    }

    /// Reads an archive held in memory; `name` stands for the file in messages.
    pub fn from_bytes(bytes: Vec<u8>, name: impl Into<PathBuf>) -> Result<Self, IoError> {
        Self::from_backing(name.into(), Bytes::Owned(bytes))
    }

    fn from_backing(path: PathBuf, bytes: Bytes) -> Result<Self, IoError> {
        if bytes.starts_with(b"\x89HDF") {
            return Err(IoError::Unsupported {
                path,
                message: HDF5_MESSAGE.into(),
            });
        }
        let container = match Container::new(bytes) {
            Ok(c) => c,
            Err(message) => {
                return Err(IoError::Alembic {
                    path,
                    at: "archive".into(),
                    message,
                });
            }
        };
        if !container.frozen() {
            tracing::warn!(
                "{}: the archive was not closed cleanly by its writer; reading it anyway",
                path.display()
            );
        }
        let mut archive = Self {
            path,
            container,
            time_samplings: Vec::new(),
            objects: Vec::new(),
            indexed_metadata: Vec::new(),
            application: None,
        };
        archive.read_root()?;
        Ok(archive)
    }

    /// The file the archive was read from.
    pub fn path(&self) -> &Path {
        &self.path
    }

    /// The writing application recorded in the archive, if any.
    pub fn application(&self) -> Option<&str> {
        self.application.as_deref()
    }

    pub(crate) fn objects(&self) -> &[Object] {
        &self.objects
    }

    pub(crate) fn time_sampling(&self, index: usize) -> &TimeSampling {
        // Indices are checked when property headers are read.
        &self.time_samplings[index]
    }

    /// An [`IoError::Alembic`] at `at`.
    pub(crate) fn fail(&self, at: &str, message: impl Into<String>) -> IoError {
        IoError::Alembic {
            path: self.path.clone(),
            at: at.into(),
            message: message.into(),
        }
    }

    fn read_root(&mut self) -> Result<(), IoError> {
        let at = "archive";
        let c = &self.container;
        let f = |m: String| IoError::Alembic {
            path: self.path.clone(),
            at: at.into(),
            message: m,
        };
        let root = c.root().map_err(f)?;
        if root.len < 6 {
            return Err(f(format!(
                "the root group has {} children, fewer than the 6 of an Alembic archive",
                root.len
            )));
        }
        let child = |i: u64, group: bool, what: &str| -> Result<Node, IoError> {
            let node = c.child(root, i).map_err(f)?;
            if node.is_group() != group {
                return Err(f(format!("root child {i} ({what}) has the wrong kind")));
            }
            Ok(node)
        };
        let version = self.root_i32(child(0, false, "file version")?, "file version")?;
        if version > 0 {
            return Err(f(format!(
                "AbcCoreOgawa file version {version} is newer than supported (0)"
            )));
        }
        let library = self.root_i32(child(1, false, "library version")?, "library version")?;
        if library < 9999 {
            return Err(f(format!("Alembic library version {library} is invalid")));
        }
        let top = child(2, true, "top object")?;
        let archive_md = c.data(child(3, false, "archive metadata")?).map_err(f)?;
        let archive_md = String::from_utf8_lossy(archive_md.bytes).into_owned();
        let ts = c.data(child(4, false, "time samplings")?).map_err(f)?;
        let time_samplings = TimeSampling::parse_table(ts.bytes).map_err(f)?;
        let indexed = c.data(child(5, false, "indexed metadata")?).map_err(f)?;
        let indexed = parse_indexed_metadata(indexed.bytes).map_err(f)?;
        self.application = metadata_value(&archive_md, "_ai_Application").map(str::to_owned);
        self.time_samplings = time_samplings;
        self.indexed_metadata = indexed;
        self.objects = self.read_objects(top, archive_md)?;
        Ok(())
    }

    fn root_i32(&self, node: Node, what: &str) -> Result<i32, IoError> {
        let d = self
            .container
            .data(node)
            .map_err(|m| self.fail("archive", m))?;
        let b: [u8; 4] = d
            .bytes
            .try_into()
            .map_err(|_| self.fail("archive", format!("the {what} is not 4 bytes")))?;
        Ok(i32::from_le_bytes(b))
    }

    /// Walks the object groups depth first; each group may be visited once, so shared
    /// or cyclic references are errors rather than loops.
    fn read_objects(&self, top: Node, top_metadata: String) -> Result<Vec<Object>, IoError> {
        let c = &self.container;
        let mut objects = Vec::new();
        let mut seen = HashSet::new();
        // (group, path, metadata, parent, depth)
        let mut stack = vec![(top, "/".to_owned(), top_metadata, None::<usize>, 0usize)];
        while let Some((node, path, metadata, parent, depth)) = stack.pop() {
            let f = |m: String| self.fail(&path, m);
            if depth > MAX_OBJECT_DEPTH {
                return Err(f(format!(
                    "the hierarchy is deeper than {MAX_OBJECT_DEPTH} objects"
                )));
            }
            if let Node::Group(pos) = node
                && !seen.insert(pos)
            {
                return Err(f(format!(
                    "the object group at offset {pos} is referenced twice"
                )));
            }
            let group = c.group(node).map_err(f)?;
            if group.len < 2 {
                return Err(f(format!(
                    "the object group has {} children; it needs properties and headers",
                    group.len
                )));
            }
            let properties = c.child(group, 0).map_err(f)?;
            if !properties.is_group() {
                return Err(f("the object's properties are not a group".into()));
            }
            let headers = c
                .data(c.child(group, group.len - 1).map_err(f)?)
                .map_err(f)?;
            let children =
                parse_object_headers(headers.bytes, &self.indexed_metadata).map_err(f)?;
            let groups = group.len - 2;
            if children.len() as u64 != groups {
                return Err(f(format!(
                    "the object has {groups} child groups but {} child headers",
                    children.len()
                )));
            }
            let index = objects.len();
            // Push in reverse so children come out in stored order.
            for (i, (name, md)) in children.into_iter().enumerate().rev() {
                let child = c.child(group, i as u64 + 1).map_err(f)?;
                if !child.is_group() {
                    return Err(f(format!("child object {name} is not a group")));
                }
                let child_path = if path == "/" {
                    format!("/{name}")
                } else {
                    format!("{path}/{name}")
                };
                stack.push((child, child_path, md, Some(index), depth + 1));
            }
            objects.push(Object {
                path,
                metadata,
                parent,
                properties,
            });
        }
        Ok(objects)
    }

    /// The sub-properties of the compound stored at `node`; `at` names it in errors.
    pub(crate) fn compound(&self, node: Node, at: &str) -> Result<Vec<Property>, IoError> {
        let f = |m: String| self.fail(at, m);
        let group = self.container.group(node).map_err(f)?;
        if group.len == 0 {
            return Ok(Vec::new());
        }
        let last = self.container.child(group, group.len - 1).map_err(f)?;
        if last.is_group() {
            return Ok(Vec::new());
        }
        let headers = self.container.data(last).map_err(f)?;
        let mut cur = Cursor {
            bytes: headers.bytes,
        };
        let mut props = Vec::new();
        for i in 0..group.len - 1 {
            let mut p = self
                .property_header(&mut cur)
                .map_err(|m| self.fail(at, format!("property header {i}: {m}")))?;
            p.node = self.container.child(group, i).map_err(f)?;
            if !p.node.is_group() {
                return Err(f(format!("property {} is not stored as a group", p.name)));
            }
            props.push(p);
        }
        Ok(props)
    }

    /// The sub-properties of compound property `p`.
    pub(crate) fn compound_of(&self, p: &Property, at: &str) -> Result<Vec<Property>, IoError> {
        if p.kind != Kind::Compound {
            return Err(self.fail(at, "expected a compound property"));
        }
        self.compound(p.node, at)
    }

    fn property_header(&self, cur: &mut Cursor<'_>) -> Result<Property, String> {
        let info = cur.u32("the info word")?;
        let kind = match info & 3 {
            0 => Kind::Compound,
            1 => Kind::Scalar,
            _ => Kind::Array,
        };
        let hint = (info >> 2) & 3;
        if hint == 3 {
            return Err("size hint 3 is invalid".into());
        }
        let md_index = ((info >> 20) & 0xFF) as usize;
        let mut p = Property {
            name: String::new(),
            kind,
            pod: Pod::U8,
            extent: 0,
            num_samples: 0,
            first_changed: 0,
            last_changed: 0,
            time_sampling: 0,
            metadata: String::new(),
            node: Node::EmptyGroup,
        };
        if kind != Kind::Compound {
            let code = (info >> 4) & 0xF;
            p.pod = Pod::from_code(code).ok_or_else(|| format!("POD code {code} is invalid"))?;
            p.extent = ((info >> 12) & 0xFF) as usize;
            p.num_samples = cur.sized(hint, "the sample count")?;
            if info & 0x200 != 0 {
                p.first_changed = cur.sized(hint, "the first changed index")?;
                p.last_changed = cur.sized(hint, "the last changed index")?;
            } else if info & 0x800 != 0 {
                (p.first_changed, p.last_changed) = (0, 0);
            } else {
                p.first_changed = 1;
                p.last_changed = p.num_samples.saturating_sub(1);
            }
            if p.num_samples > 0
                && !(p.first_changed == 0 && p.last_changed == 0)
                // A single non-constant sample gives first = 1, last = 0.
                && (p.first_changed > p.last_changed.saturating_add(1)
                    || p.last_changed >= p.num_samples)
            {
                return Err(format!(
                    "changed indices {}..{} do not fit {} samples",
                    p.first_changed, p.last_changed, p.num_samples
                ));
            }
            if info & 0x100 != 0 {
                let ts = cur.sized(hint, "the time sampling index")?;
                if ts >= self.time_samplings.len() as u64 {
                    return Err(format!(
                        "time sampling {ts} does not exist (the archive has {})",
                        self.time_samplings.len()
                    ));
                }
                p.time_sampling = ts as usize;
            }
        }
        let name_len = cur.sized(hint, "the name length")?;
        if name_len == 0 {
            return Err("the name is empty".into());
        }
        p.name = cur.string(name_len, "the name")?;
        if md_index == 0xFF {
            let n = cur.sized(hint, "the metadata length")?;
            p.metadata = cur.string(n, "the metadata")?;
        } else {
            p.metadata = self
                .indexed_metadata
                .get(md_index)
                .cloned()
                .ok_or_else(|| format!("metadata index {md_index} is beyond the table"))?;
        }
        Ok(p)
    }

    /// Stored data block of logical sample `i` of `p`, after its digest. For an array
    /// the payload is the elements; for a scalar, the value.
    pub(crate) fn sample(&self, p: &Property, i: u64, at: &str) -> Result<Data<'_>, IoError> {
        let f = |m: String| self.fail(at, m);
        if i >= p.num_samples {
            return Err(f(format!(
                "sample {i} was asked of a property with {} samples",
                p.num_samples
            )));
        }
        let phys = p.physical_index(i);
        let child = match p.kind {
            Kind::Scalar => phys,
            Kind::Array => phys * 2,
            Kind::Compound => return Err(f("a compound property has no samples".into())),
        };
        let group: Group = self.container.group(p.node).map_err(f)?;
        let node = self.container.child(group, child).map_err(f)?;
        let data = self.container.data(node).map_err(f)?;
        let bytes = data.bytes.get(SAMPLE_DIGEST..).unwrap_or(&[]);
        if p.kind == Kind::Scalar
            && let Some(size) = p.pod.size()
            && bytes.len() != size * p.extent
        {
            return Err(f(format!(
                "sample {i} has {} value bytes, expected {}",
                bytes.len(),
                size * p.extent
            )));
        }
        Ok(Data {
            pos: data.pos,
            bytes,
        })
    }
}

impl AlembicArchive {
    /// The payload (after the digest) of the data block at `pos`; `None` for empty data.
    pub(crate) fn block_payload(&self, pos: Option<u64>) -> Option<&[u8]> {
        match pos {
            None => Some(&[]),
            Some(p) => self
                .container
                .data(Node::Data(p))
                .ok()
                .map(|d| d.bytes.get(SAMPLE_DIGEST..).unwrap_or(&[])),
        }
    }
}

/// Parses root child 5; entry 0 is the implicit empty metadata.
fn parse_indexed_metadata(bytes: &[u8]) -> Result<Vec<String>, String> {
    if bytes.len() > MAX_INDEXED_METADATA_BYTES {
        return Err(format!(
            "the indexed metadata table has {} bytes, more than {MAX_INDEXED_METADATA_BYTES}",
            bytes.len()
        ));
    }
    let mut table = vec![String::new()];
    let mut cur = Cursor { bytes };
    while !cur.bytes.is_empty() {
        let n = cur.u8("an indexed metadata length")?;
        table.push(cur.string(u64::from(n), "indexed metadata")?);
    }
    Ok(table)
}

/// Parses an object's child-header block into (name, metadata) pairs.
fn parse_object_headers(bytes: &[u8], indexed: &[String]) -> Result<Vec<(String, String)>, String> {
    let body = bytes.len().saturating_sub(OBJECT_HASH_TRAILER);
    let mut cur = Cursor {
        bytes: &bytes[..body],
    };
    let mut out = Vec::new();
    while !cur.bytes.is_empty() {
        let n = cur.u32("a child name length")?;
        if n == 0 {
            return Err("a child object has an empty name".into());
        }
        let name = cur.string(u64::from(n), "a child name")?;
        let index = cur.u8("a child metadata index")?;
        let md = if index == 0xFF {
            let n = cur.u32("a child metadata length")?;
            cur.string(u64::from(n), "child metadata")?
        } else {
            indexed.get(usize::from(index)).cloned().ok_or_else(|| {
                format!("child {name}: metadata index {index} is beyond the table")
            })?
        };
        out.push((name, md));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn metadata_lookup_keeps_first() {
        let md = "a=1;schema=AbcGeom_PolyMesh_v1;a=2;broken";
        assert_eq!(metadata_value(md, "a"), Some("1"));
        assert_eq!(metadata_value(md, "schema"), Some("AbcGeom_PolyMesh_v1"));
        assert_eq!(metadata_value(md, "broken"), None);
    }

    #[test]
    fn physical_index_follows_changed_range() {
        let mut p = Property {
            name: "x".into(),
            kind: Kind::Array,
            pod: Pod::I32,
            extent: 1,
            num_samples: 6,
            first_changed: 2,
            last_changed: 4,
            time_sampling: 0,
            metadata: String::new(),
            node: Node::EmptyGroup,
        };
        let phys: Vec<u64> = (0..6).map(|i| p.physical_index(i)).collect();
        assert_eq!(phys, [0, 0, 1, 2, 3, 3]);
        assert_eq!(p.stored_samples(), 4);
        (p.first_changed, p.last_changed) = (0, 0);
        assert_eq!(p.physical_index(5), 0);
        assert_eq!(p.stored_samples(), 1);
    }

    #[test]
    fn object_headers_parse_inline_and_indexed_metadata() {
        let mut b = 3u32.to_le_bytes().to_vec();
        b.extend_from_slice(b"abc");
        b.push(1);
        b.extend_from_slice(&1u32.to_le_bytes());
        b.extend_from_slice(b"d");
        b.push(0xFF);
        b.extend_from_slice(&3u32.to_le_bytes());
        b.extend_from_slice(b"k=v");
        b.extend_from_slice(&[0; 32]);
        let table = vec![String::new(), "schema=x".into()];
        let h = parse_object_headers(&b, &table).unwrap();
        assert_eq!(h[0], ("abc".into(), "schema=x".into()));
        assert_eq!(h[1], ("d".into(), "k=v".into()));
        b[7] = 9;
        assert!(parse_object_headers(&b, &table).is_err());
    }
}
