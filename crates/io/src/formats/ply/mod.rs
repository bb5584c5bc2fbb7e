//! Stanford PLY frames: reading (ASCII, binary little and big endian) and writing.
//!
//! Only vertex `x`/`y`/`z` (`float` or `double`) and the face list
//! `vertex_indices` (or `vertex_index`, any integer list type) matter to
//! tracking; every other property and element is read past. Vertices keep their
//! file order, so a calibration's `Vertex(i)` is the i-th vertex record, and
//! polygons are split into triangle fans.
//!
//! The reader is this module's own, not `ply-rs` 0.1.3 or its maintained fork
//! `ply-rs-bw` 4.0.1: the original panics on an element count that overflows,
//! and the fork, though correct and panic-free, hands over every value through
//! name-keyed setters and a heap list per face. On a 65k-triangle frame it was
//! about 4 times slower (binary) and 3 times slower (ASCII) than this reader
//! even with record types written for it, and about 30 times slower with its
//! generic records (`benches/decode.rs`, where it runs as the peer).
//! The fork is kept as a test oracle. The reader is strict: every count in the
//! header is checked against the bytes that follow before anything is
//! allocated, ASCII records are one per line with exactly the declared values,
//! and anything after the last record is an error, so a wrong count never
//! yields a silently shifted mesh. Errors name the file and the line (header,
//! ASCII) or the element, record and byte offset (binary).
//!
//! Writing is a fixed layout: three `float`s per vertex and `uchar`/`uint`
//! triangle lists.

use std::fmt::Write as _;
use std::path::Path;

use glam::Vec3;

use crate::IoError;
use crate::formats::numbers::ssse3::Ssse3;
use crate::formats::numbers::{parse_f32, parse_f64};

mod ascii_fast;

use ascii_fast::Plan;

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

/// A PLY scalar type.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Scalar {
    I8,
    U8,
    I16,
    U16,
    I32,
    U32,
    F32,
    F64,
}

impl Scalar {
    fn from_name(name: &str) -> Option<Self> {
        Some(match name {
            "char" | "int8" => Self::I8,
            "uchar" | "uint8" => Self::U8,
            "short" | "int16" => Self::I16,
            "ushort" | "uint16" => Self::U16,
            "int" | "int32" => Self::I32,
            "uint" | "uint32" => Self::U32,
            "float" | "float32" => Self::F32,
            "double" | "float64" => Self::F64,
            _ => return None,
        })
    }

    fn size(self) -> usize {
        match self {
            Self::I8 | Self::U8 => 1,
            Self::I16 | Self::U16 => 2,
            Self::I32 | Self::U32 | Self::F32 => 4,
            Self::F64 => 8,
        }
    }

    fn is_integer(self) -> bool {
        !matches!(self, Self::F32 | Self::F64)
    }

    fn name(self) -> &'static str {
        match self {
            Self::I8 => "char",
            Self::U8 => "uchar",
            Self::I16 => "short",
            Self::U16 => "ushort",
            Self::I32 => "int",
            Self::U32 => "uint",
            Self::F32 => "float",
            Self::F64 => "double",
        }
    }

    /// The range of an integer type, for ASCII values.
    fn integer_range(self) -> (i64, i64) {
        match self {
            Self::I8 => (i8::MIN.into(), i8::MAX.into()),
            Self::U8 => (0, u8::MAX.into()),
            Self::I16 => (i16::MIN.into(), i16::MAX.into()),
            Self::U16 => (0, u16::MAX.into()),
            Self::I32 => (i32::MIN.into(), i32::MAX.into()),
            Self::U32 => (0, u32::MAX.into()),
            Self::F32 | Self::F64 => (i64::MIN, i64::MAX),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Scalar(Scalar),
    List { count: Scalar, item: Scalar },
}

impl std::fmt::Display for Kind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Scalar(s) => f.write_str(s.name()),
            Self::List { count, item } => write!(f, "list {} {}", count.name(), item.name()),
        }
    }
}

#[derive(Debug)]
struct Property {
    name: String,
    kind: Kind,
}

#[derive(Debug)]
struct Element {
    name: String,
    count: usize,
    properties: Vec<Property>,
}

impl Element {
    fn property(&self, name: &str) -> Option<usize> {
        self.properties.iter().position(|p| p.name == name)
    }

    /// The fewest bytes one record can take: binary scalars and list counts
    /// have fixed sizes; in ASCII every value is at least one character and a
    /// separator. A face list (`face_list`) holds at least 3 corners. Never 0,
    /// so a count larger than the file is always caught.
    fn min_record_bytes(&self, format: Format, face_list: Option<usize>) -> usize {
        let size: usize = self
            .properties
            .iter()
            .enumerate()
            .map(|(i, p)| {
                let corners = if face_list == Some(i) { 3 } else { 0 };
                match (p.kind, format) {
                    (Kind::Scalar(_), Format::Ascii) => 2,
                    (Kind::List { .. }, Format::Ascii) => 2 * (1 + corners),
                    (Kind::Scalar(s), _) => s.size(),
                    (Kind::List { count, item }, _) => count.size() + corners * item.size(),
                }
            })
            .sum();
        size.max(1)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Format {
    Ascii,
    LittleEndian,
    BigEndian,
}

#[derive(Debug)]
struct Header {
    format: Format,
    elements: Vec<Element>,
    /// Byte offset of the body.
    body_offset: usize,
    /// 1-based line of the body's first line (ASCII).
    body_line: usize,
}

fn parse_error(path: &Path, line: Option<usize>, message: String) -> IoError {
    IoError::Parse {
        path: path.to_owned(),
        line,
        message,
    }
}

/// Parses the header, which is ASCII lines up to `end_header`.
fn parse_header(bytes: &[u8], path: &Path) -> Result<Header, IoError> {
    let mut offset = 0;
    let mut line_no = 0;
    let mut format = None;
    let mut elements: Vec<Element> = Vec::new();
    loop {
        line_no += 1;
        let err = |message: String| parse_error(path, Some(line_no), format!("header: {message}"));
        let rest = &bytes[offset..];
        let Some(end) = rest.iter().position(|&b| b == b'\n') else {
            return Err(err(if line_no == 1 {
                "the file is empty or is not a PLY file".into()
            } else {
                "the header has no `end_header` line".into()
            }));
        };
        offset += end + 1;
        let line = std::str::from_utf8(&rest[..end])
            .map_err(|_| err("the line is not valid UTF-8".into()))?;
        let line = line.strip_suffix('\r').unwrap_or(line);
        if line_no == 1 {
            if line != "ply" {
                return Err(err(
                    "the file does not start with `ply`; it is not a PLY file".into(),
                ));
            }
            continue;
        }
        let mut words = line.split_ascii_whitespace();
        let keyword = words.next();
        let words: Vec<&str> = words.collect();
        match (keyword, words.as_slice()) {
            (Some("end_header"), []) => break,
            (Some("comment" | "obj_info") | None, _) => {}
            (Some("format"), [name, version]) => {
                if format.is_some() {
                    return Err(err("a second `format` line".into()));
                }
                if *version != "1.0" {
                    return Err(err(format!("PLY version `{version}`; only 1.0 exists")));
                }
                format = Some(match *name {
                    "ascii" => Format::Ascii,
                    "binary_little_endian" => Format::LittleEndian,
                    "binary_big_endian" => Format::BigEndian,
                    other => return Err(err(format!("unknown format `{other}`"))),
                });
            }
            (Some("element"), [name, count]) => {
                let count = count
                    .parse()
                    .map_err(|_| err(format!("element count `{count}` is not a whole number")))?;
                if elements.iter().any(|e| e.name == *name) {
                    return Err(err(format!("a second element named `{name}`")));
                }
                elements.push(Element {
                    name: (*name).to_owned(),
                    count,
                    properties: Vec::new(),
                });
            }
            (Some("property"), words) => {
                let scalar = |name: &str| {
                    Scalar::from_name(name).ok_or_else(|| err(format!("unknown type `{name}`")))
                };
                let (kind, name) = match words {
                    ["list", count, item, name] => {
                        let count = scalar(count)?;
                        if !count.is_integer() {
                            return Err(err(format!(
                                "a list count must be an integer type, not `{}`",
                                count.name()
                            )));
                        }
                        let item = scalar(item)?;
                        (Kind::List { count, item }, *name)
                    }
                    [ty, name] => (Kind::Scalar(scalar(ty)?), *name),
                    _ => return Err(err(format!("cannot read the property line `{line}`"))),
                };
                let Some(element) = elements.last_mut() else {
                    return Err(err("a property before any element".into()));
                };
                if element.property(name).is_some() {
                    return Err(err(format!(
                        "a second property `{name}` in element `{}`",
                        element.name
                    )));
                }
                element.properties.push(Property {
                    name: name.to_owned(),
                    kind,
                });
            }
            _ => return Err(err(format!("cannot read the line `{line}`"))),
        }
    }
    let format = format
        .ok_or_else(|| parse_error(path, None, "header: there is no `format` line".into()))?;
    Ok(Header {
        format,
        elements,
        body_offset: offset,
        body_line: line_no + 1,
    })
}

/// What each element means to the reader.
#[derive(Debug, Clone, Copy)]
enum Role {
    /// Property indices of x, y and z.
    Vertex([usize; 3]),
    /// Property index of the corner list.
    Face(usize),
    Skip,
}

fn roles(header: &Header, path: &Path) -> Result<Vec<Role>, IoError> {
    let bad = |message: String| parse_error(path, None, format!("header: {message}"));
    if !header.elements.iter().any(|e| e.name == "vertex") {
        return Err(bad("there is no `vertex` element".into()));
    }
    header
        .elements
        .iter()
        .map(|element| match element.name.as_str() {
            "vertex" => {
                let mut xyz = [0; 3];
                for (slot, axis) in xyz.iter_mut().zip(["x", "y", "z"]) {
                    let i = element
                        .property(axis)
                        .ok_or_else(|| bad(format!("the vertex element has no `{axis}`")))?;
                    match element.properties[i].kind {
                        Kind::Scalar(Scalar::F32 | Scalar::F64) => *slot = i,
                        other => {
                            return Err(bad(format!(
                                "vertex `{axis}` is `{other}`; only float or double coordinates are read"
                            )));
                        }
                    }
                }
                Ok(Role::Vertex(xyz))
            }
            "face" => {
                let found: Vec<usize> = FACE_LIST_NAMES
                    .iter()
                    .filter_map(|n| element.property(n))
                    .collect();
                let &[i] = found.as_slice() else {
                    return Err(bad(if found.is_empty() {
                        "the face element has no `vertex_indices` (or `vertex_index`) list".into()
                    } else {
                        "the face element has both `vertex_indices` and `vertex_index`".into()
                    }));
                };
                let property = &element.properties[i];
                match property.kind {
                    Kind::List { item, .. } if item.is_integer() => Ok(Role::Face(i)),
                    other => Err(bad(format!(
                        "face `{}` is `{other}`; it must be a list of integers",
                        property.name
                    ))),
                }
            }
            _ => Ok(Role::Skip),
        })
        .collect()
}

/// Builds the mesh as records arrive, whatever the encoding.
struct Builder<'a> {
    mesh: PlyMesh,
    /// Known once the vertex element has been read.
    vertex_count: Option<usize>,
    /// Only when faces come before vertices: the face of each triangle, for
    /// checking its indices afterwards.
    deferred_faces: Vec<usize>,
    path: &'a Path,
}

impl Builder<'_> {
    /// Adds one face as a triangle fan; `corners` yields the raw list values.
    fn face(
        &mut self,
        index: usize,
        corner_count: usize,
        mut corners: impl FnMut() -> Result<i64, String>,
    ) -> Result<(), String> {
        if corner_count < 3 {
            return Err(format!("{corner_count} corners; at least 3 are needed"));
        }
        let limit = self.vertex_count.unwrap_or(u32::MAX as usize + 1);
        let vertex_count = self.vertex_count;
        let mut next = || -> Result<u32, String> {
            let c = corners()?;
            match u32::try_from(c) {
                Ok(v) if (v as usize) < limit => Ok(v),
                _ => Err(match vertex_count {
                    Some(n) => format!("vertex index {c} does not exist ({n} vertices)"),
                    None => format!("vertex index {c} is not a valid index"),
                }),
            }
        };
        let first = next()?;
        let mut previous = next()?;
        for _ in 2..corner_count {
            let corner = next()?;
            self.mesh.triangles.push([first, previous, corner]);
            previous = corner;
        }
        if vertex_count.is_none() {
            let added = corner_count - 2;
            self.deferred_faces
                .resize(self.deferred_faces.len() + added, index);
        }
        Ok(())
    }

    fn finish(self) -> Result<PlyMesh, IoError> {
        let n = self.mesh.positions.len();
        let bad = self
            .mesh
            .triangles
            .iter()
            .zip(&self.deferred_faces)
            .find_map(|(t, &f)| t.iter().find(|&&v| v as usize >= n).map(|&v| (f, v)));
        match bad {
            None => Ok(self.mesh),
            Some((face, v)) => Err(parse_error(
                self.path,
                None,
                format!("face {face}: vertex index {v} does not exist ({n} vertices)"),
            )),
        }
    }
}

/// Reads binary scalars from the body.
struct Binary<'a> {
    bytes: &'a [u8],
    pos: usize,
    big_endian: bool,
}

impl Binary<'_> {
    #[inline]
    fn take<const N: usize>(&mut self) -> Result<[u8; N], String> {
        let bytes = self
            .bytes
            .get(self.pos..self.pos + N)
            .and_then(|b| <[u8; N]>::try_from(b).ok())
            .ok_or_else(|| "the file ends inside this record".to_owned())?;
        self.pos += N;
        Ok(bytes)
    }

    #[inline]
    fn float(&mut self, s: Scalar) -> Result<f64, String> {
        let big = self.big_endian;
        Ok(match s {
            Scalar::F32 => {
                let b = self.take::<4>()?;
                f64::from(if big {
                    f32::from_be_bytes(b)
                } else {
                    f32::from_le_bytes(b)
                })
            }
            Scalar::F64 => {
                let b = self.take::<8>()?;
                if big {
                    f64::from_be_bytes(b)
                } else {
                    f64::from_le_bytes(b)
                }
            }
            integer => self.integer(integer)? as f64,
        })
    }

    #[inline]
    fn integer(&mut self, s: Scalar) -> Result<i64, String> {
        let big = self.big_endian;
        macro_rules! read {
            ($t:ty, $n:literal) => {{
                let b = self.take::<$n>()?;
                i64::from(if big {
                    <$t>::from_be_bytes(b)
                } else {
                    <$t>::from_le_bytes(b)
                })
            }};
        }
        Ok(match s {
            Scalar::I8 => read!(i8, 1),
            Scalar::U8 => read!(u8, 1),
            Scalar::I16 => read!(i16, 2),
            Scalar::U16 => read!(u16, 2),
            Scalar::I32 => read!(i32, 4),
            Scalar::U32 => read!(u32, 4),
            Scalar::F32 | Scalar::F64 => return Err("an integer was expected".into()),
        })
    }

    #[inline]
    fn skip(&mut self, n: usize) -> Result<(), String> {
        match self.pos.checked_add(n) {
            Some(end) if end <= self.bytes.len() => {
                self.pos = end;
                Ok(())
            }
            _ => Err("the file ends inside this record".into()),
        }
    }

    /// A list count, checked against the bytes left before anything is read.
    #[inline]
    fn list_count(&mut self, count: Scalar, item: Scalar) -> Result<usize, String> {
        let n = self.integer(count)?;
        let n = usize::try_from(n).map_err(|_| format!("negative list length {n}"))?;
        let left = self.bytes.len() - self.pos;
        if n.checked_mul(item.size()).is_none_or(|b| b > left) {
            return Err(format!(
                "a list of {n} values, but only {left} bytes are left"
            ));
        }
        Ok(n)
    }

    fn record(
        &mut self,
        role: Role,
        element: &Element,
        index: usize,
        out: &mut Builder,
    ) -> Result<(), String> {
        match role {
            Role::Vertex(xyz) => {
                let mut p = [0.0f64; 3];
                for (i, property) in element.properties.iter().enumerate() {
                    match property.kind {
                        Kind::Scalar(s) => match xyz.iter().position(|&a| a == i) {
                            Some(axis) => p[axis] = self.float(s)?,
                            None => self.skip(s.size())?,
                        },
                        Kind::List { count, item } => {
                            let n = self.list_count(count, item)?;
                            self.skip(n * item.size())?;
                        }
                    }
                }
                // f32 -> f64 -> f32 is exact, so float files read back bit for bit.
                out.mesh
                    .positions
                    .push(Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32));
            }
            Role::Face(list) => {
                for (i, property) in element.properties.iter().enumerate() {
                    match property.kind {
                        Kind::Scalar(s) => self.skip(s.size())?,
                        Kind::List { count, item } => {
                            let n = self.list_count(count, item)?;
                            if i == list {
                                out.face(index, n, || self.integer(item))?;
                            } else {
                                self.skip(n * item.size())?;
                            }
                        }
                    }
                }
            }
            Role::Skip => {
                for property in &element.properties {
                    match property.kind {
                        Kind::Scalar(s) => self.skip(s.size())?,
                        Kind::List { count, item } => {
                            let n = self.list_count(count, item)?;
                            self.skip(n * item.size())?;
                        }
                    }
                }
            }
        }
        Ok(())
    }
}

fn parse_integer(text: &str, s: Scalar, what: &Property) -> Result<i64, String> {
    let (lo, hi) = s.integer_range();
    match crate::formats::numbers::parse_i64(text.as_bytes()) {
        Some(v) if (lo..=hi).contains(&v) => Ok(v),
        _ => Err(format!(
            "`{}` value `{text}` is not a {}",
            what.name,
            s.name()
        )),
    }
}

/// Parses ASCII values of one record line.
struct AsciiRecord<'a> {
    values: std::str::SplitAsciiWhitespace<'a>,
}

impl<'a> AsciiRecord<'a> {
    fn next(&mut self, what: &Property) -> Result<&'a str, String> {
        self.values
            .next()
            .ok_or_else(|| format!("the line ends before `{}`", what.name))
    }

    fn integer(&mut self, s: Scalar, what: &Property) -> Result<i64, String> {
        let text = self.next(what)?;
        parse_integer(text, s, what)
    }

    fn float(&mut self, s: Scalar, what: &Property) -> Result<f64, String> {
        let text = self.next(what)?;
        let bad = || format!("`{}` value `{text}` is not a number", what.name);
        match s {
            // Parsed as f32 directly so that text written from f32 reads back bit for bit.
            Scalar::F32 => parse_f32(text.as_bytes()).map(f64::from).ok_or_else(bad),
            Scalar::F64 => parse_f64(text.as_bytes()).ok_or_else(bad),
            integer => parse_integer(text, integer, what).map(|v| v as f64),
        }
    }

    fn list_count(&mut self, count: Scalar, what: &Property) -> Result<usize, String> {
        let n = self.integer(count, what)?;
        usize::try_from(n).map_err(|_| format!("`{}` has negative length {n}", what.name))
    }

    /// Reads past one value of any kind, checking it parses.
    fn skip(&mut self, property: &Property) -> Result<(), String> {
        match property.kind {
            Kind::Scalar(s) => self.float(s, property).map(drop),
            Kind::List { count, item } => {
                let n = self.list_count(count, property)?;
                for _ in 0..n {
                    self.float(item, property)?;
                }
                Ok(())
            }
        }
    }

    fn record(
        mut self,
        role: Role,
        element: &Element,
        index: usize,
        out: &mut Builder,
    ) -> Result<(), String> {
        match role {
            Role::Vertex(xyz) => {
                let mut p = [0.0f64; 3];
                for (i, property) in element.properties.iter().enumerate() {
                    match (property.kind, xyz.iter().position(|&a| a == i)) {
                        (Kind::Scalar(s), Some(axis)) => p[axis] = self.float(s, property)?,
                        _ => self.skip(property)?,
                    }
                }
                out.mesh
                    .positions
                    .push(Vec3::new(p[0] as f32, p[1] as f32, p[2] as f32));
            }
            Role::Face(list) => {
                for (i, property) in element.properties.iter().enumerate() {
                    match property.kind {
                        Kind::List { count, item } if i == list => {
                            let n = self.list_count(count, property)?;
                            out.face(index, n, || self.integer(item, property))?;
                        }
                        _ => self.skip(property)?,
                    }
                }
            }
            Role::Skip => {
                for property in &element.properties {
                    self.skip(property)?;
                }
            }
        }
        match self.values.next() {
            None => Ok(()),
            Some(extra) => Err(format!(
                "the line has more values than `{}` declares (from `{extra}`)",
                element.name
            )),
        }
    }
}

/// Refuses a count the rest of the file cannot hold, before allocating for it.
fn check_count(
    element: &Element,
    role: Role,
    format: Format,
    remaining: usize,
    path: &Path,
) -> Result<(), IoError> {
    let face_list = match role {
        Role::Face(list) => Some(list),
        _ => None,
    };
    // The last ASCII line may lack its newline.
    let slack = usize::from(format == Format::Ascii);
    match element
        .count
        .checked_mul(element.min_record_bytes(format, face_list))
    {
        Some(n) if n <= remaining + slack => Ok(()),
        _ => Err(parse_error(
            path,
            None,
            format!(
                "the header declares {} `{}` records but only {remaining} bytes follow",
                element.count, element.name
            ),
        )),
    }
}

fn reserve(out: &mut Builder, role: Role, count: usize) {
    match role {
        Role::Vertex(_) => out.mesh.positions.reserve_exact(count),
        Role::Face(_) => out.mesh.triangles.reserve(count),
        Role::Skip => {}
    }
}

fn parse_binary(
    bytes: &[u8],
    header: &Header,
    roles: &[Role],
    out: &mut Builder,
) -> Result<(), IoError> {
    let mut body = Binary {
        bytes,
        pos: header.body_offset,
        big_endian: header.format == Format::BigEndian,
    };
    for (element, &role) in header.elements.iter().zip(roles) {
        check_count(
            element,
            role,
            header.format,
            bytes.len() - body.pos,
            out.path,
        )?;
        reserve(out, role, element.count);
        for index in 0..element.count {
            let start = body.pos;
            body.record(role, element, index, out)
                .map_err(|message| binary_error(out.path, element, index, start, &message))?;
        }
        if let Role::Vertex(_) = role {
            out.vertex_count = Some(element.count);
        }
    }
    let extra = bytes.len() - body.pos;
    if extra > 0 {
        return Err(parse_error(
            out.path,
            None,
            format!("{extra} bytes follow the last record the header declares"),
        ));
    }
    Ok(())
}

fn binary_error(
    path: &Path,
    element: &Element,
    record: usize,
    byte: usize,
    message: &str,
) -> IoError {
    parse_error(
        path,
        None,
        format!(
            "{} {record} of {} (byte {byte}): {message}",
            element.name, element.count
        ),
    )
}

fn parse_ascii(
    bytes: &[u8],
    header: &Header,
    roles: &[Role],
    out: &mut Builder,
    fast: bool,
) -> Result<(), IoError> {
    let mut pos = header.body_offset;
    let mut line_no = header.body_line - 1;
    // The next line holding any value, with its number.
    let next_line = |pos: &mut usize, line_no: &mut usize| -> Option<(usize, &[u8])> {
        while *pos < bytes.len() {
            let rest = &bytes[*pos..];
            let end = memchr::memchr(b'\n', rest).unwrap_or(rest.len());
            *pos += (end + 1).min(rest.len());
            *line_no += 1;
            let line = &rest[..end];
            if !line.iter().all(u8::is_ascii_whitespace) {
                return Some((*line_no, line));
            }
        }
        None
    };
    for (element, &role) in header.elements.iter().zip(roles) {
        check_count(element, role, header.format, bytes.len() - pos, out.path)?;
        reserve(out, role, element.count);
        let ssse3 = Ssse3::detect();
        let plan = if fast {
            Plan::for_element(element, role)
        } else {
            Plan::General
        };
        for index in 0..element.count {
            // The plain form first; any other line takes the general path below.
            match plan {
                Plan::Vertex { values, xyz } => {
                    if let Some((p, next)) = ascii_fast::vertex(bytes, pos, values, xyz, ssse3) {
                        out.mesh.positions.push(p);
                        (pos, line_no) = (next, line_no + 1);
                        continue;
                    }
                }
                Plan::Face {
                    max_count,
                    max_index,
                } => {
                    if let Some((corners, n, next)) =
                        ascii_fast::face(bytes, pos, max_count, max_index)
                    {
                        line_no += 1;
                        let mut values = corners[..n].iter();
                        out.face(index, n, || Ok(values.next().map_or(0, |&v| v as i64)))
                            .map_err(|message| {
                                parse_error(
                                    out.path,
                                    Some(line_no),
                                    format!("{} {index}: {message}", element.name),
                                )
                            })?;
                        pos = next;
                        continue;
                    }
                }
                Plan::General => {}
            }
            let Some((line, text)) = next_line(&mut pos, &mut line_no) else {
                return Err(parse_error(
                    out.path,
                    None,
                    format!(
                        "the file ends before {} {index} of {}",
                        element.name, element.count
                    ),
                ));
            };
            let at_line = |message: String| {
                parse_error(
                    out.path,
                    Some(line),
                    format!("{} {index}: {message}", element.name),
                )
            };
            let text = std::str::from_utf8(text)
                .map_err(|_| at_line("the line is not valid UTF-8".into()))?;
            let record = AsciiRecord {
                values: text.split_ascii_whitespace(),
            };
            record.record(role, element, index, out).map_err(at_line)?;
        }
        if let Role::Vertex(_) = role {
            out.vertex_count = Some(element.count);
        }
    }
    if let Some((line, _)) = next_line(&mut pos, &mut line_no) {
        return Err(parse_error(
            out.path,
            Some(line),
            "values follow the last record the header declares".into(),
        ));
    }
    Ok(())
}

/// Parses a PLY file's bytes; `path` is used in errors only.
pub fn parse_ply(bytes: &[u8], path: &Path) -> Result<PlyMesh, IoError> {
    parse_ply_with(bytes, path, true)
}

/// [`parse_ply`], with the ASCII fast path (`fast`) or without it, for tests.
fn parse_ply_with(bytes: &[u8], path: &Path, fast: bool) -> Result<PlyMesh, IoError> {
    let header = parse_header(bytes, path)?;
    let roles = roles(&header, path)?;
    let mut out = Builder {
        mesh: PlyMesh::default(),
        vertex_count: None,
        deferred_faces: Vec::new(),
        path,
    };
    match header.format {
        Format::Ascii => parse_ascii(bytes, &header, &roles, &mut out, fast)?,
        Format::LittleEndian | Format::BigEndian => parse_binary(bytes, &header, &roles, &mut out)?,
    }
    out.finish()
}

/// Reads one PLY file.
pub fn read_ply(path: &Path) -> Result<PlyMesh, IoError> {
    crate::formats::file_buffer::with_file_bytes(path, |bytes| parse_ply(bytes, path))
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
            let mut put =
                |v: [u8; 4], le: [u8; 4]| out.extend_from_slice(if big { &v } else { &le });
            for p in positions {
                for c in p.to_array() {
                    put(c.to_be_bytes(), c.to_le_bytes());
                }
            }
            for tri in triangles {
                out.push(3);
                for &i in tri {
                    out.extend_from_slice(&if big {
                        i.to_be_bytes()
                    } else {
                        i.to_le_bytes()
                    });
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

crate::sequence::files::file_sequence_type!(
    /// A folder or glob of PLY files, one frame each, in natural order.
    PlySequence,
    "ply",
    "PLY",
    |path| read_ply(path).map(|m| (m.positions, m.triangles))
);

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<PlyMesh, IoError> {
        parse_ply(text.as_bytes(), Path::new("t.ply"))
    }

    const XYZ: &str = "property float x\nproperty float y\nproperty float z\n";

    #[test]
    fn indices_of_faces_read_before_vertices_are_checked_afterwards() {
        let head = format!(
            "ply\nformat ascii 1.0\nelement face 2\nproperty list uchar int vertex_indices\n\
             element vertex 3\n{XYZ}end_header\n"
        );
        let ok = parse(&format!("{head}3 0 1 2\n4 2 1 0 1\n0 0 0\n1 0 0\n0 1 0\n")).unwrap();
        assert_eq!(ok.triangles, [[0, 1, 2], [2, 1, 0], [2, 0, 1]]);
        let e = parse(&format!("{head}3 0 1 2\n4 2 1 0 3\n0 0 0\n1 0 0\n0 1 0\n")).unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.ply: face 1: vertex index 3 does not exist (3 vertices)"
        );
    }

    #[test]
    fn an_element_without_properties_cannot_claim_more_records_than_bytes() {
        // Zero-size records would otherwise make a huge count a very long loop.
        let e = parse(&format!(
            "ply\nformat binary_little_endian 1.0\nelement vertex 0\n{XYZ}element nothing 1000000\nend_header\n"
        ))
        .unwrap_err();
        assert!(e.to_string().contains("1000000 `nothing` records"), "{e}");
    }

    #[test]
    fn header_structure_errors_name_the_line() {
        let e = parse("ply\nformat ascii 1.0\nproperty float x\nend_header\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.ply:3: header: a property before any element"
        );
        let e =
            parse("ply\nformat ascii 1.0\nelement f 1\nproperty list float int v\nend_header\n")
                .unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.ply:4: header: a list count must be an integer type, not `float`"
        );
        let e = parse("ply\nformat ascii 2.0\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.ply:2: header: PLY version `2.0`; only 1.0 exists"
        );
        let e = parse("ply\nelement vertex 0\nend_header\n").unwrap_err();
        assert_eq!(e.to_string(), "t.ply: header: there is no `format` line");
        let e = parse(&format!(
            "ply\nformat ascii 1.0\nelement vertex 0\n{XYZ}element vertex 0\nend_header\n"
        ))
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.ply:7: header: a second element named `vertex`"
        );
    }

    #[test]
    fn type_names_and_their_aliases() {
        for (a, b) in [
            ("char", "int8"),
            ("uchar", "uint8"),
            ("short", "int16"),
            ("ushort", "uint16"),
            ("int", "int32"),
            ("uint", "uint32"),
            ("float", "float32"),
            ("double", "float64"),
        ] {
            let s = Scalar::from_name(a).unwrap();
            assert_eq!(Scalar::from_name(b), Some(s));
            assert_eq!(s.name(), a);
        }
        assert_eq!(Scalar::from_name("int64"), None);
    }
}
