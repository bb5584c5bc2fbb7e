//! The OBJ text parser: one pass over one buffer, no allocation per line.
//!
//! The loop looks at each line's first bytes. A `v` or `f` line in the plain
//! form writers emit (`v x y z`, `f a b c` or `f a/t/n ...`, blanks between,
//! an optional `\r`) is read in place by the scanners of
//! [`numbers`](crate::formats::numbers), eight digits at a time; any other
//! line that matters (a comment after a value, an exponent, a negative index,
//! leading blanks, an error) goes through the general line parser, which
//! splits fields and reads them as `str::parse` does. Both give the same
//! result on the lines the fast path takes, so the fast path only decides
//! speed. Lines that are neither `v` nor `f` are skipped after a check that
//! they are valid UTF-8.
//!
//! A large buffer is cut at newlines into one chunk per thread, all parsed at
//! once. Every chunk but the first starts without knowing how many lines and
//! vertices precede it: it keeps positive face indices as they are (they count
//! from the file's start) and records the fewest vertices that must precede it
//! for every index to exist. Chunks are then joined in file order; a chunk whose
//! indices turn out not to exist, or that met a negative (relative) index, is
//! parsed again now that its first line and first vertex are known, which
//! gives the exact error. So the mesh and the first error (with its line) are
//! the same whatever the number of threads.

use std::path::Path;

use glam::Vec3;

use super::ObjMesh;
use crate::IoError;
use crate::formats::lines::{byte, is_blank, line_end, scan_index, skip_blanks};
use crate::formats::numbers::ssse3::Ssse3;
use crate::formats::numbers::{ScanDecimal, Swar, parse_f32, parse_i64};

/// Below this size a buffer is parsed on one thread: starting threads would cost more.
const MIN_BYTES_PER_THREAD: usize = 128 * 1024;

/// Corners a face may have on the fast path; larger polygons take the general one.
const FAST_CORNERS: usize = 8;

/// Parses OBJ text on up to `threads` threads; `path` is used in errors only.
///
/// The mesh and the error (if any) do not depend on `threads`.
pub fn parse_obj_threads(bytes: &[u8], path: &Path, threads: usize) -> Result<ObjMesh, IoError> {
    parse(bytes, path, threads, MIN_BYTES_PER_THREAD)
}

/// Parses OBJ text cut into `pieces` chunks at newlines, however small:
/// for tests of the chunk joins, which [`parse_obj_threads`] only makes on large files.
#[doc(hidden)]
pub fn parse_obj_in_pieces(bytes: &[u8], path: &Path, pieces: usize) -> Result<ObjMesh, IoError> {
    parse(bytes, path, pieces, 1)
}

fn parse(bytes: &[u8], path: &Path, threads: usize, min_bytes: usize) -> Result<ObjMesh, IoError> {
    let chunks = split_at_newlines(bytes, threads.max(1), min_bytes);
    if chunks.len() == 1 {
        let chunk = parse_chunk(bytes, Some(0));
        return match chunk.stop {
            None => Ok(chunk.mesh),
            Some(stop) => Err(stop.into_error(path, 1)),
        };
    }
    parse_chunks(&chunks, path)
}

/// `text` cut into at most `threads` pieces, each ending just after a newline (the last at the end).
fn split_at_newlines(text: &[u8], threads: usize, min_bytes: usize) -> Vec<&[u8]> {
    let pieces = threads.min(text.len() / min_bytes.max(1)).max(1);
    let mut chunks = Vec::with_capacity(pieces);
    let mut start = 0;
    for k in 1..pieces {
        let target = (text.len() * k / pieces).max(start);
        let Some(nl) = memchr::memchr(b'\n', &text[target..]) else {
            break;
        };
        let end = target + nl + 1;
        chunks.push(&text[start..end]);
        start = end;
    }
    chunks.push(&text[start..]);
    chunks
}

/// Parses the chunks in parallel and joins them in file order.
fn parse_chunks(chunks: &[&[u8]], path: &Path) -> Result<ObjMesh, IoError> {
    let parsed: Vec<Chunk> = std::thread::scope(|s| {
        let handles: Vec<_> = chunks[1..]
            .iter()
            .map(|&c| s.spawn(move || parse_chunk(c, None)))
            .collect();
        let mut parsed = vec![parse_chunk(chunks[0], Some(0))];
        // A thread that panicked leaves its chunk to be parsed again below.
        parsed.extend(handles.into_iter().map(|h| {
            h.join().unwrap_or_else(|_| Chunk {
                stop: Some(Stop::NeedsBase),
                ..Chunk::default()
            })
        }));
        parsed
    });
    let vertices: usize = parsed.iter().map(|c| c.mesh.positions.len()).sum();
    let triangles: usize = parsed.iter().map(|c| c.mesh.triangles.len()).sum();
    let mut mesh = ObjMesh::default();
    let (mut first_line, mut base) = (1, 0);
    for (text, chunk) in chunks.iter().zip(parsed) {
        let chunk = match chunk.stop {
            Some(Stop::Error { .. }) | None if chunk.min_base <= base => chunk,
            _ => parse_chunk(text, Some(base)),
        };
        if let Some(stop) = chunk.stop {
            return Err(stop.into_error(path, first_line));
        }
        first_line += chunk.newlines;
        base += chunk.mesh.positions.len();
        if mesh.positions.is_empty() && mesh.triangles.is_empty() {
            mesh = chunk.mesh;
            mesh.positions
                .reserve_exact(vertices.saturating_sub(mesh.positions.len()));
            mesh.triangles
                .reserve_exact(triangles.saturating_sub(mesh.triangles.len()));
        } else {
            mesh.positions.extend_from_slice(&chunk.mesh.positions);
            mesh.triangles.extend_from_slice(&chunk.mesh.triangles);
        }
    }
    Ok(mesh)
}

/// Why a chunk stopped early.
#[derive(Debug)]
enum Stop {
    /// A bad line, counted from the chunk's first (0).
    Error { line: usize, message: String },
    /// A relative index needs the vertices before the chunk to be known.
    NeedsBase,
}

impl Stop {
    fn into_error(self, path: &Path, first_line: usize) -> IoError {
        let (line, message) = match self {
            Stop::Error { line, message } => (Some(first_line + line), message),
            Stop::NeedsBase => (None, "a parsing thread stopped unexpectedly".into()),
        };
        IoError::Parse {
            path: path.to_owned(),
            line,
            message,
        }
    }
}

/// What one chunk gave.
#[derive(Debug, Default)]
struct Chunk {
    mesh: ObjMesh,
    /// Newlines in the chunk, when it was read to its end.
    newlines: usize,
    /// The fewest vertices that must precede the chunk for its face indices to exist.
    min_base: usize,
    stop: Option<Stop>,
}

/// Parses one chunk; `base` is the number of vertices before it, if known.
fn parse_chunk(text: &[u8], base: Option<usize>) -> Chunk {
    parse_chunk_with(text, base, Ssse3::detect())
}

/// [`parse_chunk`], with SSSE3 or without.
fn parse_chunk_with(text: &[u8], base: Option<usize>, ssse3: Option<Ssse3>) -> Chunk {
    let mut parser = ChunkParser {
        text,
        base,
        mesh: ObjMesh {
            // A cheap guess from the size (a `v` line is about 35 bytes, an
            // `f` line about 20, and a mesh has twice as many faces as
            // vertices): growing the vectors once costs more than the slack.
            positions: Vec::with_capacity(text.len() / 64),
            triangles: Vec::with_capacity(text.len() / 32),
        },
        min_base: 0,
        polygon: Vec::new(),
        ssse3,
    };
    let (lines, stop) = match parser.run() {
        Ok(lines) => (lines, None),
        Err(stop) => (0, Some(stop)),
    };
    let unterminated = usize::from(text.last().is_some_and(|&b| b != b'\n'));
    Chunk {
        newlines: lines.saturating_sub(unterminated),
        min_base: parser.min_base,
        stop,
        mesh: parser.mesh,
    }
}

struct ChunkParser<'a> {
    text: &'a [u8],
    base: Option<usize>,
    mesh: ObjMesh,
    min_base: usize,
    /// The general path's corners, kept to avoid an allocation per face.
    polygon: Vec<u32>,
    /// Numbers are read 16 bytes at a time where the processor can.
    ssse3: Option<Ssse3>,
}

impl ChunkParser<'_> {
    /// Parses every line; the number of lines read.
    fn run(&mut self) -> Result<usize, Stop> {
        let text = self.text;
        let (mut i, mut line) = (0, 0);
        while let Some(&first) = text.get(i) {
            i = match first {
                b'\n' => i + 1,
                b'v' | b'f' => match text.get(i + 1) {
                    Some(b' ' | b'\t') => {
                        let fast = if first == b'v' {
                            self.fast_vertex(i + 2)
                        } else {
                            self.fast_triangle(i + 2).or_else(|| self.fast_face(i + 2))
                        };
                        match fast {
                            Some(next) => next,
                            None => self.general_line(i, line)?,
                        }
                    }
                    // `v` alone, `v#...`, `v\r`: the general path says what is
                    // wrong; and `v` before whitespace that `str::trim` takes off.
                    None | Some(b'\n' | b'\r' | b'\x0b' | b'\x0c' | b'#' | 0x80..) => {
                        self.general_line(i, line)?
                    }
                    // A longer keyword (`vt`, `vn`, `fo`...).
                    Some(_) => self.skip_line(i, line)?,
                },
                // Leading blanks, and whitespace the general path trims as
                // `str::trim` does (a vertical tab, non-ASCII spaces).
                b' ' | b'\t' | b'\r' | b'\x0b' | b'\x0c' | 0x80.. => self.general_line(i, line)?,
                _ => self.skip_line(i, line)?,
            };
            line += 1;
        }
        Ok(line)
    }

    /// `x y z` at `i` in the plain form; the index past the line.
    #[inline(always)]
    fn fast_vertex(&mut self, i: usize) -> Option<usize> {
        if let Some(ssse3) = self.ssse3 {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the token is only made where the processor has SSSE3.
            #[allow(unsafe_code)]
            return unsafe { self.fast_vertex_ssse3(ssse3, i) };
            #[cfg(not(target_arch = "x86_64"))]
            match ssse3 {}
        }
        self.fast_vertex_scalar(i)
    }

    #[inline(never)]
    fn fast_vertex_scalar(&mut self, i: usize) -> Option<usize> {
        self.vertex_with(i, Swar)
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "ssse3")]
    fn fast_vertex_ssse3(&mut self, ssse3: Ssse3, i: usize) -> Option<usize> {
        self.vertex_with(i, ssse3)
    }

    /// [`Self::fast_vertex`] with `numbers` reading each number.
    #[inline(always)]
    fn vertex_with(&mut self, i: usize, numbers: impl ScanDecimal) -> Option<usize> {
        let t = self.text;
        let (x, i) = numbers.scan_f32(t, skip_blanks(t, i))?;
        if !is_blank(byte(t, i)) {
            return None;
        }
        let (y, i) = numbers.scan_f32(t, skip_blanks(t, i))?;
        if !is_blank(byte(t, i)) {
            return None;
        }
        let (z, i) = numbers.scan_f32(t, skip_blanks(t, i))?;
        let next = line_end(t, i)?;
        self.mesh.positions.push(Vec3::new(x, y, z));
        Some(next)
    }

    /// `a b c` at `i`, three positive indices and single spaces, the most
    /// common face line: read without the corner loop of [`Self::fast_face`].
    #[inline(always)]
    fn fast_triangle(&mut self, i: usize) -> Option<usize> {
        let t = self.text;
        let (a, na) = scan_index(t, i)?;
        let j = i + na;
        if byte(t, j) != b' ' {
            return None;
        }
        let (b, nb) = scan_index(t, j + 1)?;
        let j = j + 1 + nb;
        if byte(t, j) != b' ' {
            return None;
        }
        let (c, nc) = scan_index(t, j + 1)?;
        let j = j + 1 + nc;
        if byte(t, j) != b'\n' {
            return None;
        }
        let local = self.mesh.positions.len();
        let limit = self.base.map_or(u64::MAX, |b| (b + local) as u64);
        // No digit reads as index 0, which wraps past every limit.
        if a.wrapping_sub(1) >= limit || b.wrapping_sub(1) >= limit || c.wrapping_sub(1) >= limit {
            return None;
        }
        let largest = a.max(b).max(c) as usize;
        self.min_base = self.min_base.max(largest.saturating_sub(local));
        self.mesh
            .triangles
            .push([(a - 1) as u32, (b - 1) as u32, (c - 1) as u32]);
        Some(j + 1)
    }

    /// Positive corners at `i`, each optionally followed by `/...`; the index past the line.
    #[inline(always)]
    fn fast_face(&mut self, i: usize) -> Option<usize> {
        let t = self.text;
        let local = self.mesh.positions.len();
        // Without a base, any index may exist: `min_base` is checked at the join.
        let limit = self.base.map_or(u64::MAX, |b| (b + local) as u64);
        let mut corners = [0u32; FAST_CORNERS];
        let mut n = 0;
        let mut largest = 0u64;
        let mut j = skip_blanks(t, i);
        let next = loop {
            let (index, digits) = scan_index(t, j)?;
            // No digit reads as index 0, which wraps past every limit.
            if index.wrapping_sub(1) >= limit || n == FAST_CORNERS {
                return None;
            }
            j += digits;
            if byte(t, j) == b'/' {
                j = skip_corner_rest(t, j)?;
            }
            corners[n] = (index - 1) as u32;
            n += 1;
            largest = largest.max(index);
            // Another corner after blanks, or the end of the line. (Tests, not
            // a `match`: a jump table here is mispredicted at every corner.)
            let k = skip_blanks(t, j);
            if k > j && byte(t, k).is_ascii_digit() {
                j = k;
            } else {
                break line_end(t, k)?;
            }
        };
        if n < 3 {
            return None;
        }
        self.min_base = self.min_base.max((largest as usize).saturating_sub(local));
        if n == 3 {
            self.mesh
                .triangles
                .push([corners[0], corners[1], corners[2]]);
        } else {
            for k in 1..n - 1 {
                self.mesh
                    .triangles
                    .push([corners[0], corners[k], corners[k + 1]]);
            }
        }
        Some(next)
    }

    /// The end of the line starting at `i`.
    #[inline]
    fn end_of_line(&self, i: usize) -> usize {
        memchr::memchr(b'\n', &self.text[i..]).map_or(self.text.len(), |n| i + n)
    }

    /// A line that is neither `v` nor `f`: only its encoding is checked.
    fn skip_line(&self, i: usize, line: usize) -> Result<usize, Stop> {
        let end = self.end_of_line(i);
        check_utf8(&self.text[i..end], line)?;
        Ok(end + 1)
    }

    /// Any line, field by field, as `str::parse` reads each field.
    #[cold]
    fn general_line(&mut self, i: usize, line: usize) -> Result<usize, Stop> {
        let end = self.end_of_line(i);
        let bytes = &self.text[i..end];
        check_utf8(bytes, line)?;
        // What precedes a comment, without the whitespace `str::trim` takes
        // off its ends (Unicode's, a wider set than the separators between fields).
        let bytes = std::str::from_utf8(bytes).map_or(bytes, |text| {
            text.split('#').next().unwrap_or("").trim().as_bytes()
        });
        let at_line = |message: String| Stop::Error { line, message };
        let (keyword, rest) = first_field(bytes);
        match keyword {
            b"v" => parse_vertex(rest, &mut self.mesh.positions).map_err(at_line)?,
            b"f" => {
                let local = self.mesh.positions.len();
                let limit = self.base.map(|b| (b + local) as i64);
                let mut largest = 0;
                let parsed = parse_face(rest, limit, &mut self.polygon, &mut largest);
                // Before any error: an index before it may be what is really wrong.
                self.min_base = self.min_base.max(largest.saturating_sub(local));
                parsed.map_err(|e| match e {
                    FaceError::Message(m) => at_line(m),
                    FaceError::Relative => Stop::NeedsBase,
                })?;
                let p = &self.polygon;
                for k in 1..p.len() - 1 {
                    self.mesh.triangles.push([p[0], p[k], p[k + 1]]);
                }
            }
            _ => {}
        }
        Ok(end + 1)
    }
}

/// Past the `/texture/normal` part of a corner at `j` (a `/`), or `None` for
/// anything the general path must see (a comment, a form feed, non-ASCII).
#[inline(always)]
fn skip_corner_rest(text: &[u8], mut j: usize) -> Option<usize> {
    while let Some(&b) = text.get(j) {
        match b {
            b' ' | b'\t' | b'\r' | b'\n' => break,
            b'#' | b'\x0c' | 0x80.. => return None,
            _ => j += 1,
        }
    }
    Some(j)
}

fn check_utf8(line: &[u8], at: usize) -> Result<(), Stop> {
    if line.is_ascii() || std::str::from_utf8(line).is_ok() {
        Ok(())
    } else {
        Err(Stop::Error {
            line: at,
            message: "the line is not valid UTF-8".into(),
        })
    }
}

/// A field ends at ASCII whitespace (as `split_ascii_whitespace` has it) or a comment.
#[inline]
fn is_separator(b: u8) -> bool {
    matches!(b, b' ' | b'\t' | b'\r' | b'\x0c' | b'\n')
}

/// The first field of `line` and what follows it; a `#` ends the line.
#[inline]
fn first_field(line: &[u8]) -> (&[u8], &[u8]) {
    let mut i = 0;
    while i < line.len() && is_separator(line[i]) {
        i += 1;
    }
    let start = i;
    while i < line.len() && !is_separator(line[i]) && line[i] != b'#' {
        i += 1;
    }
    let rest = if i < line.len() && line[i] == b'#' {
        &[][..]
    } else {
        &line[i..]
    };
    (&line[start..i], rest)
}

/// The fields of a line, left to right, up to a `#`.
struct Fields<'a>(&'a [u8]);

impl<'a> Iterator for Fields<'a> {
    type Item = &'a [u8];
    #[inline]
    fn next(&mut self) -> Option<&'a [u8]> {
        let (field, rest) = first_field(self.0);
        self.0 = rest;
        (!field.is_empty()).then_some(field)
    }
}

fn parse_vertex(rest: &[u8], positions: &mut Vec<Vec3>) -> Result<(), String> {
    let mut fields = Fields(rest);
    let mut xyz = [0.0f32; 3];
    for (axis, slot) in ["x", "y", "z"].iter().zip(&mut xyz) {
        let text = fields
            .next()
            .ok_or_else(|| format!("vertex has no {axis} coordinate"))?;
        *slot = parse_f32(text).ok_or_else(|| {
            format!(
                "vertex {axis} coordinate `{}` is not a number",
                String::from_utf8_lossy(text)
            )
        })?;
    }
    positions.push(Vec3::from(xyz));
    Ok(())
}

enum FaceError {
    Message(String),
    /// A negative index while the vertex count is unknown.
    Relative,
}

/// The corners of one face as 0-based indices, into `polygon`. `count` is
/// the number of vertices read so far when known; without it, indices are
/// not checked; `largest` is raised to the largest 1-based index read (even
/// when a later corner fails), for the caller's check.
fn parse_face(
    rest: &[u8],
    count: Option<i64>,
    polygon: &mut Vec<u32>,
    largest: &mut usize,
) -> Result<(), FaceError> {
    polygon.clear();
    for corner in Fields(rest) {
        let text = memchr::memchr(b'/', corner).map_or(corner, |i| &corner[..i]);
        let index = parse_i64(text).ok_or_else(|| {
            FaceError::Message(format!(
                "face index `{}` is not an integer",
                String::from_utf8_lossy(corner)
            ))
        })?;
        // OBJ indices are 1-based; negative ones count back from the last vertex.
        let resolved = match (index, count) {
            (0, _) => {
                return Err(FaceError::Message(
                    "face index 0 is invalid (OBJ indices start at 1)".into(),
                ));
            }
            (i, _) if i > 0 => i - 1,
            (i, Some(count)) => count + i,
            (_, None) => return Err(FaceError::Relative),
        };
        if let Some(count) = count
            && (resolved < 0 || resolved >= count)
        {
            return Err(FaceError::Message(format!(
                "face index {index} refers to a vertex that does not exist ({count} vertices so far)"
            )));
        }
        *largest = (*largest).max(resolved as usize + 1);
        polygon.push(resolved as u32);
    }
    if polygon.len() < 3 {
        return Err(FaceError::Message(format!(
            "face has {} corners; at least 3 are needed",
            polygon.len()
        )));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use proptest::prelude::*;

    use super::*;

    proptest! {
        /// The vector path is what this machine takes; the scalar one must
        /// read every text the same, for machines without SSSE3.
        #[test]
        fn the_scalar_path_reads_as_the_vector_one(
            lines in prop::collection::vec(
                prop_oneof![
                    (any::<f32>(), -1e3f32..1e3, -1.0f32..1.0).prop_map(|(x, y, z)| format!("v {x} {y} {z}")),
                    (-1.0f64..1.0, 0usize..14).prop_map(|(x, places)| format!("v {x:.places$} 0 -{x:.places$}")),
                    (1u32..60, 1u32..60, 1u32..60).prop_map(|(a, b, c)| format!("f {a} {b} {c}")),
                    (1u32..60, 1u32..60).prop_map(|(a, b)| format!("f {a}/1 {b}//2 3 4")),
                    Just("v 1e3 2 3".to_string()),
                    Just("# note".to_string()),
                ],
                0..60,
            ),
        ) {
            let text = lines.join("\n");
            let scalar = parse_chunk_with(text.as_bytes(), Some(0), None);
            let vector = parse_chunk(text.as_bytes(), Some(0));
            let bits = |c: &Chunk| c.mesh.positions.iter().map(|p| p.to_array().map(f32::to_bits)).collect::<Vec<_>>();
            prop_assert_eq!(bits(&scalar), bits(&vector));
            prop_assert_eq!(&scalar.mesh.triangles, &vector.mesh.triangles);
            prop_assert_eq!(format!("{:?}", scalar.stop), format!("{:?}", vector.stop));
        }
    }

    #[test]
    fn chunks_end_at_newlines_and_cover_the_text() {
        let text: Vec<u8> = (0..100_000)
            .flat_map(|i| format!("v {i} 0 0\n").into_bytes())
            .collect();
        let chunks = split_at_newlines(&text, 4, MIN_BYTES_PER_THREAD);
        assert_eq!(chunks.len(), 4);
        assert_eq!(chunks.concat(), text);
        assert!(chunks[..3].iter().all(|c| c.ends_with(b"\n")));
    }

    #[test]
    fn a_chunk_without_its_base_defers_index_checks() {
        let chunk = parse_chunk(b"v 0 0 0\nf 1 2 5\nf 3/1 4//2 2/2/2\n", None);
        assert!(chunk.stop.is_none());
        assert_eq!(chunk.mesh.triangles, vec![[0, 1, 4], [2, 3, 1]]);
        // Index 5 needs 4 vertices before the chunk's first.
        assert_eq!(chunk.min_base, 4);
        assert_eq!(chunk.newlines, 3);
        // An index read before a later error still counts.
        let chunk = parse_chunk(b"v 0 0 0\nf 2/2/2 1/1/1", None);
        assert!(matches!(&chunk.stop, Some(Stop::Error { line: 1, .. })));
        assert_eq!(chunk.min_base, 1);
        let chunk = parse_chunk(b"v 0 0 0\nf 1 2 -1\n", None);
        assert!(matches!(chunk.stop, Some(Stop::NeedsBase)));
        let chunk = parse_chunk(b"v 0 0 0\nf 1 2 5\n", Some(4));
        assert!(chunk.stop.is_none());
        let chunk = parse_chunk(b"v 0 0 0\nf 1 2 5\n", Some(3));
        assert!(
            matches!(&chunk.stop, Some(Stop::Error { line: 1, message }) if message.contains("(4 vertices so far)")),
            "{:?}",
            chunk.stop
        );
    }
}
