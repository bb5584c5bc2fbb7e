//! Stanford PLY frames: reading (ASCII, binary little and big endian) and writing.
//!
//! Parsing of the header and of each element record is done by `ply-rs-bw`
//! (the maintained fork of `ply-rs`: the original 0.1.3 panics on an element
//! count that overflows, which a file must never be able to cause). This module
//! drives it one record at a time so that an error can name the line (ASCII) or
//! the element and record index (binary), and checks every count in the header
//! against the bytes the file actually has before anything is allocated.
//!
//! Only vertex `x`/`y`/`z` (`float` or `double`) and the face list
//! `vertex_indices` (or `vertex_index`, any integer list type) matter to
//! tracking; every other property and element is read past. Vertices keep their
//! file order, so a calibration's `Vertex(i)` is the i-th vertex record, and
//! polygons are split into triangle fans.
//!
//! Writing is a fixed layout (three `float`s per vertex, `uchar`/`uint` face
//! lists) produced directly: building the crate's generic per-record maps just
//! to serialise them would cost more than the format itself.

use std::fmt::Write as _;
use std::io::Cursor;
use std::path::{Path, PathBuf};

use glam::Vec3;
use ply_rs_bw::parser::{Parser, Reader};
use ply_rs_bw::ply::{
    BeginList, ElementDef, Encoding, Header, PropertyAccess, PropertyAccessResult, PropertyType,
    ScalarType,
};
use voltrack_core::MeshFrame;

use crate::sequence::list_frames;
use crate::{FrameSource, IoError, TopologyTracker, validate_frame};

/// How the body of a written PLY file is encoded.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum PlyEncoding {
    /// Numbers as text, one record per line.
    Ascii,
    /// Little-endian binary (what most tools write; the smallest and fastest to read).
    #[default]
    BinaryLittleEndian,
    /// Big-endian binary.
    BinaryBigEndian,
}

/// Positions and triangles read from one PLY file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PlyMesh {
    /// Vertices in file order.
    pub positions: Vec<Vec3>,
    /// Triangles (polygons fan-triangulated), 0-based.
    pub triangles: Vec<[u32; 3]>,
}

/// Face-list property names, in the order they are looked for.
const FACE_LIST_NAMES: [&str; 2] = ["vertex_indices", "vertex_index"];

/// One vertex record: only the coordinates are kept.
#[derive(Default)]
struct VertexRecord {
    xyz: [f64; 3],
}

impl VertexRecord {
    fn slot(&mut self, name: &str) -> Option<&mut f64> {
        match name {
            "x" => Some(&mut self.xyz[0]),
            "y" => Some(&mut self.xyz[1]),
            "z" => Some(&mut self.xyz[2]),
            _ => None,
        }
    }
}

impl PropertyAccess for VertexRecord {
    fn new() -> Self {
        Self::default()
    }
    fn set_float(&mut self, name: &str, value: f32) -> PropertyAccessResult {
        // f32 -> f64 -> f32 is exact, so float files read back bit for bit.
        self.slot(name).map_or(PropertyAccessResult::Ignored, |s| {
            *s = f64::from(value);
            PropertyAccessResult::Set
        })
    }
    fn set_double(&mut self, name: &str, value: f64) -> PropertyAccessResult {
        self.slot(name).map_or(PropertyAccessResult::Ignored, |s| {
            *s = value;
            PropertyAccessResult::Set
        })
    }
}

/// One face record: its corner list, in whichever of the fields its list
/// type lands (`int` and `uint` lists, by far the most common, are filled in
/// place without an extra copy).
#[derive(Default)]
struct FaceRecord {
    as_i32: Vec<i32>,
    as_u32: Vec<u32>,
    /// `char`, `uchar`, `short` and `ushort` lists.
    small: Vec<i64>,
}

fn is_face_list(name: &str) -> bool {
    FACE_LIST_NAMES.contains(&name)
}

impl FaceRecord {
    fn take<T: Into<i64>>(&mut self, name: &str, values: Vec<T>) -> PropertyAccessResult {
        if !is_face_list(name) {
            return PropertyAccessResult::Ignored;
        }
        self.small = values.into_iter().map(Into::into).collect();
        PropertyAccessResult::Set
    }

    fn len(&self) -> usize {
        self.as_i32.len() + self.as_u32.len() + self.small.len()
    }

    /// The corners, whichever list type the file used (only one field is filled).
    fn corners(&self) -> impl Iterator<Item = i64> + '_ {
        let i32s = self.as_i32.iter().map(|&v| i64::from(v));
        let u32s = self.as_u32.iter().map(|&v| i64::from(v));
        i32s.chain(u32s).chain(self.small.iter().copied())
    }
}

impl PropertyAccess for FaceRecord {
    fn new() -> Self {
        Self::default()
    }
    fn begin_list_int(&mut self, name: &str, _len: usize) -> BeginList<'_, i32> {
        if is_face_list(name) {
            BeginList::Fill(&mut self.as_i32)
        } else {
            BeginList::UseSetter
        }
    }
    fn begin_list_uint(&mut self, name: &str, _len: usize) -> BeginList<'_, u32> {
        if is_face_list(name) {
            BeginList::Fill(&mut self.as_u32)
        } else {
            BeginList::UseSetter
        }
    }
    fn set_list_char(&mut self, name: &str, values: Vec<i8>) -> PropertyAccessResult {
        self.take(name, values)
    }
    fn set_list_uchar(&mut self, name: &str, values: Vec<u8>) -> PropertyAccessResult {
        self.take(name, values)
    }
    fn set_list_short(&mut self, name: &str, values: Vec<i16>) -> PropertyAccessResult {
        self.take(name, values)
    }
    fn set_list_ushort(&mut self, name: &str, values: Vec<u16>) -> PropertyAccessResult {
        self.take(name, values)
    }
}

/// Splits a face into a triangle fan. `vertex_count` is `None` while the
/// vertices have not been read yet (faces declared first); the indices are
/// then checked by [`check_deferred`].
fn push_fan(
    face: &FaceRecord,
    index: usize,
    vertex_count: Option<usize>,
    triangles: &mut Vec<[u32; 3]>,
    path: &Path,
) -> Result<(), IoError> {
    let bad = |message: String| IoError::Parse {
        path: path.to_owned(),
        line: None,
        message: format!("face {index}: {message}"),
    };
    if face.len() < 3 {
        return Err(bad(format!("{} corners; at least 3 are needed", face.len())));
    }
    let limit = vertex_count.unwrap_or(u32::MAX as usize + 1);
    let mut corners = face.corners().map(|c| match u32::try_from(c) {
        Ok(v) if (v as usize) < limit => Ok(v),
        _ => Err(bad(match vertex_count {
            Some(n) => format!("vertex index {c} does not exist ({n} vertices)"),
            None => format!("vertex index {c} is not a valid index"),
        })),
    });
    let (Some(first), Some(mut previous)) = (corners.next(), corners.next()) else {
        return Err(bad("fewer than 3 corners".into()));
    };
    let first = first?;
    for corner in corners {
        let corner = corner?;
        triangles.push([first, previous?, corner]);
        previous = Ok(corner);
    }
    Ok(())
}

/// Checks triangles read before the vertices; `face_of` maps each triangle to its face.
fn check_deferred(
    triangles: &[[u32; 3]],
    face_of: &[usize],
    vertex_count: usize,
    path: &Path,
) -> Result<(), IoError> {
    let bad = triangles
        .iter()
        .zip(face_of)
        .find_map(|(t, &f)| t.iter().find(|&&v| v as usize >= vertex_count).map(|&v| (f, v)));
    match bad {
        None => Ok(()),
        Some((face, v)) => Err(IoError::Parse {
            path: path.to_owned(),
            line: None,
            message: format!("face {face}: vertex index {v} does not exist ({vertex_count} vertices)"),
        }),
    }
}

/// A record of an element that does not matter to tracking.
struct Skipped;

impl PropertyAccess for Skipped {
    fn new() -> Self {
        Self
    }
}

/// Bytes a scalar takes in a binary body.
fn scalar_size(t: &ScalarType) -> usize {
    match t {
        ScalarType::Char | ScalarType::UChar => 1,
        ScalarType::Short | ScalarType::UShort => 2,
        ScalarType::Int | ScalarType::UInt | ScalarType::Float => 4,
        ScalarType::Double => 8,
    }
}

fn is_integer(t: &ScalarType) -> bool {
    !matches!(t, ScalarType::Float | ScalarType::Double)
}

/// The fewest bytes one record of `element` can take: binary scalars and list
/// counts have fixed sizes; in ASCII every property is at least one character
/// and a separator. Never 0, so a count larger than the file is always caught.
fn min_record_bytes(element: &ElementDef, encoding: Encoding) -> usize {
    let size: usize = element
        .properties
        .values()
        .map(|p| match (&p.data_type, encoding) {
            (_, Encoding::Ascii) => 2,
            (PropertyType::Scalar(t), _) => scalar_size(t),
            (PropertyType::List(count, _), _) => scalar_size(count),
        })
        .sum();
    size.max(1)
}

/// Flattens the crate's multi-line messages into one line.
fn one_line(message: &str) -> String {
    message
        .split(['\n', '\t'])
        .map(str::trim)
        .filter(|s| !s.is_empty())
        .collect::<Vec<_>>()
        .join(" ")
}

/// What the vertex and face elements look like, checked against the header
/// before the body is read.
struct Layout {
    vertex: String,
    face: Option<String>,
}

fn check_header(header: &Header, header_text: &str, path: &Path) -> Result<Layout, IoError> {
    let bad = |message: String| IoError::Parse {
        path: path.to_owned(),
        line: None,
        message,
    };
    // The crate keys elements and properties by name, so a repeated name would
    // silently merge two declarations and misalign the body: refuse it.
    let declared = |word: &str| {
        header_text
            .lines()
            .filter(|l| l.split_ascii_whitespace().next() == Some(word))
            .count()
    };
    let properties: usize = header.elements.values().map(|e| e.properties.len()).sum();
    if declared("element") != header.elements.len() || declared("property") != properties {
        return Err(bad(
            "the header declares an element or property name twice".into(),
        ));
    }
    let vertex = header
        .elements
        .get("vertex")
        .ok_or_else(|| bad("the header has no `vertex` element".into()))?;
    for axis in ["x", "y", "z"] {
        match vertex.properties.get(axis).map(|p| &p.data_type) {
            Some(PropertyType::Scalar(ScalarType::Float | ScalarType::Double)) => {}
            Some(other) => {
                return Err(bad(format!(
                    "vertex property `{axis}` is {other:?}; only float or double coordinates are read"
                )));
            }
            None => return Err(bad(format!("the vertex element has no `{axis}` property"))),
        }
    }
    let face = match header.elements.get("face") {
        None => None,
        Some(face) => {
            let list = FACE_LIST_NAMES
                .iter()
                .find_map(|n| face.properties.get(*n))
                .ok_or_else(|| {
                    bad("the face element has no `vertex_indices` (or `vertex_index`) list".into())
                })?;
            match &list.data_type {
                PropertyType::List(count, value) if is_integer(count) && is_integer(value) => {}
                other => {
                    return Err(bad(format!(
                        "face property `{}` is {other:?}; it must be a list of integers",
                        list.name
                    )));
                }
            }
            if FACE_LIST_NAMES
                .iter()
                .all(|n| face.properties.contains_key(*n))
            {
                return Err(bad(
                    "the face element has both `vertex_indices` and `vertex_index`".into(),
                ));
            }
            Some(face.name.clone())
        }
    };
    Ok(Layout {
        vertex: vertex.name.clone(),
        face,
    })
}

/// Reads records one at a time from either encoding, so errors can say where.
struct Body<'a> {
    bytes: &'a [u8],
    /// Byte offset of the next unread record.
    offset: usize,
    /// 1-based line of the next record (ASCII only).
    line: usize,
    encoding: Encoding,
    path: &'a Path,
}

impl Body<'_> {
    fn error(&self, element: &ElementDef, index: usize, message: &str) -> IoError {
        let message = one_line(message);
        match self.encoding {
            Encoding::Ascii => IoError::Parse {
                path: self.path.to_owned(),
                line: Some(self.line),
                message: format!("{} {index}: {message}", element.name),
            },
            _ => IoError::Parse {
                path: self.path.to_owned(),
                line: None,
                message: format!(
                    "{} {index} of {} (byte {}): {message}",
                    element.name, element.count, self.offset
                ),
            },
        }
    }

    /// Refuses a count the rest of the file cannot hold, before allocating for it.
    fn check_count(&self, element: &ElementDef) -> Result<(), IoError> {
        let remaining = self.bytes.len() - self.offset;
        let needed = element
            .count
            .checked_mul(min_record_bytes(element, self.encoding));
        match needed {
            Some(n) if n <= remaining => Ok(()),
            _ => Err(IoError::Parse {
                path: self.path.to_owned(),
                line: None,
                message: format!(
                    "the header declares {} `{}` records but only {remaining} bytes follow the header",
                    element.count, element.name
                ),
            }),
        }
    }

    fn record<E: PropertyAccess>(
        &mut self,
        parser: &Parser<E>,
        element: &ElementDef,
        index: usize,
    ) -> Result<E, IoError> {
        let rest = &self.bytes[self.offset..];
        match self.encoding {
            Encoding::Ascii => {
                let end = rest
                    .iter()
                    .position(|&b| b == b'\n')
                    .map_or(rest.len(), |i| i + 1);
                if end == 0 {
                    return Err(self.error(element, index, "the file ends early"));
                }
                let text = std::str::from_utf8(&rest[..end])
                    .map_err(|_| self.error(element, index, "the line is not valid UTF-8"))?;
                let record = parser
                    .read_ascii_element(text, element)
                    .map_err(|e| self.error(element, index, &e.to_string()))?;
                self.offset += end;
                self.line += 1;
                Ok(record)
            }
            encoding => {
                let mut cursor = Cursor::new(rest);
                let record = if encoding == Encoding::BinaryBigEndian {
                    parser.read_big_endian_element(&mut cursor, element)
                } else {
                    parser.read_little_endian_element(&mut cursor, element)
                };
                let record = record.map_err(|e| {
                    let message = if e.kind() == std::io::ErrorKind::UnexpectedEof {
                        "the file ends inside this record".to_owned()
                    } else {
                        e.to_string()
                    };
                    self.error(element, index, &message)
                })?;
                // The cursor never moves past the slice, so this stays in bounds.
                self.offset += usize::try_from(cursor.position()).unwrap_or(rest.len());
                Ok(record)
            }
        }
    }
}

/// Parses a PLY file's bytes; `path` is used in errors only.
pub fn parse_ply(bytes: &[u8], path: &Path) -> Result<PlyMesh, IoError> {
    let mut reader = Reader::new(Cursor::new(bytes));
    let header = Parser::<Skipped>::new()
        .read_header(&mut reader)
        .map_err(|e| IoError::Parse {
            path: path.to_owned(),
            line: e.line(),
            message: format!("header: {}", one_line(&e.to_string())),
        })?;
    let header_len = usize::try_from(reader.get_ref().position())
        .unwrap_or(bytes.len())
        .min(bytes.len());
    let header_text = String::from_utf8_lossy(&bytes[..header_len]);
    let layout = check_header(&header, &header_text, path)?;

    let mut body = Body {
        bytes,
        offset: header_len,
        line: header_text.lines().count() + 1,
        encoding: header.encoding,
        path,
    };
    let mut mesh = PlyMesh::default();
    let mut vertex_count = None;
    // Filled only when faces come before vertices: the face of each triangle.
    let mut deferred_faces: Vec<usize> = Vec::new();
    let (vertices, faces, skipped) = (
        Parser::<VertexRecord>::new(),
        Parser::<FaceRecord>::new(),
        Parser::<Skipped>::new(),
    );
    for element in header.elements.values() {
        body.check_count(element)?;
        if element.name == layout.vertex {
            mesh.positions.reserve_exact(element.count);
            for i in 0..element.count {
                let [x, y, z] = body.record(&vertices, element, i)?.xyz;
                mesh.positions.push(Vec3::new(x as f32, y as f32, z as f32));
            }
            vertex_count = Some(element.count);
        } else if layout.face.as_deref() == Some(element.name.as_str()) {
            mesh.triangles.reserve(element.count);
            for i in 0..element.count {
                let face = body.record(&faces, element, i)?;
                let before = mesh.triangles.len();
                push_fan(&face, i, vertex_count, &mut mesh.triangles, path)?;
                if vertex_count.is_none() {
                    deferred_faces.resize(deferred_faces.len() + mesh.triangles.len() - before, i);
                }
            }
        } else {
            for i in 0..element.count {
                body.record(&skipped, element, i)?;
            }
        }
    }
    if !deferred_faces.is_empty() {
        check_deferred(&mesh.triangles, &deferred_faces, mesh.positions.len(), path)?;
    }
    Ok(mesh)
}

/// Reads one PLY file.
pub fn read_ply(path: &Path) -> Result<PlyMesh, IoError> {
    let bytes = std::fs::read(path).map_err(|source| IoError::Io {
        path: path.to_owned(),
        source,
    })?;
    parse_ply(&bytes, path)
}

/// A PLY file for a mesh: `float` coordinates (ASCII ones at full precision,
/// so every encoding reads back bit for bit) and `uchar`/`uint` triangle lists.
#[must_use]
pub fn ply_bytes(positions: &[Vec3], triangles: &[[u32; 3]], encoding: PlyEncoding) -> Vec<u8> {
    let format = match encoding {
        PlyEncoding::Ascii => "ascii",
        PlyEncoding::BinaryLittleEndian => "binary_little_endian",
        PlyEncoding::BinaryBigEndian => "binary_big_endian",
    };
    let mut header = String::new();
    let _ = write!(
        header,
        "ply\nformat {format} 1.0\nelement vertex {}\nproperty float x\nproperty float y\nproperty float z\n\
         element face {}\nproperty list uchar uint vertex_indices\nend_header\n",
        positions.len(),
        triangles.len()
    );
    let mut out = header.into_bytes();
    match encoding {
        PlyEncoding::Ascii => {
            let mut text = String::with_capacity(positions.len() * 36 + triangles.len() * 24);
            for p in positions {
                let _ = writeln!(text, "{} {} {}", p.x, p.y, p.z);
            }
            for [a, b, c] in triangles {
                let _ = writeln!(text, "3 {a} {b} {c}");
            }
            out.extend_from_slice(text.as_bytes());
        }
        PlyEncoding::BinaryLittleEndian | PlyEncoding::BinaryBigEndian => {
            let big = encoding == PlyEncoding::BinaryBigEndian;
            out.reserve(positions.len() * 12 + triangles.len() * 13);
            let mut put = |v: [u8; 4], le: [u8; 4]| out.extend_from_slice(if big { &v } else { &le });
            for p in positions {
                for c in p.to_array() {
                    put(c.to_be_bytes(), c.to_le_bytes());
                }
            }
            for tri in triangles {
                out.push(3);
                for &i in tri {
                    out.extend_from_slice(&if big { i.to_be_bytes() } else { i.to_le_bytes() });
                }
            }
        }
    }
    out
}

/// Writes a mesh as PLY (to a temporary name, then renamed).
pub fn write_ply(
    path: &Path,
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    encoding: PlyEncoding,
) -> Result<(), IoError> {
    crate::atomic::write_atomically(path, &ply_bytes(positions, triangles, encoding))
}

/// A folder or glob of PLY files, one frame each, in natural order.
#[derive(Debug)]
pub struct PlySequence {
    files: Vec<PathBuf>,
    next: usize,
    fps: f64,
    topology: TopologyTracker,
    failed: bool,
}

impl PlySequence {
    /// Lists the frames of `input` (a folder, a glob such as `take/f_*.ply`, or one file).
    /// Frame `i` is at time `i / fps` seconds.
    pub fn open(input: &Path, fps: f64) -> Result<Self, IoError> {
        if !(fps.is_finite() && fps > 0.0) {
            return Err(IoError::NoFrames {
                input: input.display().to_string(),
                message: format!("the frame rate must be positive, not {fps}"),
            });
        }
        Ok(Self {
            files: list_frames(input, &["ply"])?,
            next: 0,
            fps,
            topology: TopologyTracker::default(),
            failed: false,
        })
    }

    /// The files, in frame order.
    #[must_use]
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    fn read(&mut self, index: usize) -> Result<MeshFrame, IoError> {
        let path = &self.files[index];
        let mesh = read_ply(path)?;
        let frame = MeshFrame {
            topology: self.topology.key_for(mesh.positions.len(), &mesh.triangles),
            positions: mesh.positions,
            triangles: mesh.triangles,
            frame_index: index,
            time_s: index as f64 / self.fps,
            origin: path.display().to_string(),
        };
        validate_frame(&frame)?;
        Ok(frame)
    }
}

impl FrameSource for PlySequence {
    fn next_frame(&mut self) -> Option<Result<MeshFrame, IoError>> {
        if self.failed || self.next >= self.files.len() {
            return None;
        }
        let index = self.next;
        self.next += 1;
        let frame = self.read(index);
        self.failed = frame.is_err();
        Some(frame)
    }

    fn frame_count_hint(&self) -> Option<usize> {
        Some(self.files.len())
    }

    fn describe(&self) -> String {
        let dir = self
            .files
            .first()
            .and_then(|f| f.parent())
            .map(|d| d.display().to_string())
            .unwrap_or_default();
        format!("{} PLY files in {dir}", self.files.len())
    }
}
