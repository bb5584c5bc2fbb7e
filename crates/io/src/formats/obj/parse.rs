//! The OBJ text parser: one pass over one buffer, no allocation per line.
//!
//! Lines are found with `memchr`, fields are byte slices, coordinates go
//! through `fast-float2` and face indices through a digit loop; only unusual
//! spellings (`+1`, a 20-digit index) fall back to the standard library, so
//! every number means what `str::parse` says it means. A large buffer is cut at
//! newlines into one chunk per thread: a first pass counts each chunk's lines
//! and vertices, so every chunk knows its first line number and how many
//! vertices precede it, and the chunks' results are joined in file order. The
//! result and the first error are the same whatever the number of threads.

use std::path::Path;

use glam::Vec3;

use super::ObjMesh;
use crate::IoError;
use crate::formats::numbers::{parse_f32, parse_i64};

/// Below this size a buffer is parsed on one thread: starting threads would cost more.
const MIN_BYTES_PER_THREAD: usize = 128 * 1024;

/// Parses OBJ text on up to `threads` threads; `path` is used in errors only.
///
/// The mesh and the error (if any) do not depend on `threads`.
pub fn parse_obj_threads(bytes: &[u8], path: &Path, threads: usize) -> Result<ObjMesh, IoError> {
    parse(bytes, path, threads, MIN_BYTES_PER_THREAD)
}

fn parse(bytes: &[u8], path: &Path, threads: usize, min_bytes: usize) -> Result<ObjMesh, IoError> {
    // Every line must be UTF-8; an earlier syntax error still wins over a later bad line.
    let (text, bad_utf8_line) = match std::str::from_utf8(bytes) {
        Ok(_) => (bytes, None),
        Err(e) => {
            let cut = memchr::memrchr(b'\n', &bytes[..e.valid_up_to()]).map_or(0, |i| i + 1);
            let line = 1 + memchr::memchr_iter(b'\n', &bytes[..cut]).count();
            (&bytes[..cut], Some(line))
        }
    };
    let chunks = split_at_newlines(text, threads.max(1), min_bytes);
    let mesh = if chunks.len() == 1 {
        let mut mesh = ObjMesh::default();
        parse_chunk(text, path, 1, 0, &mut mesh)?;
        mesh
    } else {
        parse_chunks(&chunks, path)?
    };
    match bad_utf8_line {
        Some(line) => Err(IoError::Parse {
            path: path.to_owned(),
            line: Some(line),
            message: "the line is not valid UTF-8".into(),
        }),
        None => Ok(mesh),
    }
}

/// Parses OBJ text cut into `pieces` chunks at newlines, however small:
/// for tests of the chunk joins, which [`parse_obj_threads`] only makes on large files.
#[doc(hidden)]
pub fn parse_obj_in_pieces(bytes: &[u8], path: &Path, pieces: usize) -> Result<ObjMesh, IoError> {
    parse(bytes, path, pieces, 1)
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

/// Parses the chunks in parallel and joins them in order.
fn parse_chunks(chunks: &[&[u8]], path: &Path) -> Result<ObjMesh, IoError> {
    let counts: Vec<(usize, usize)> = std::thread::scope(|s| {
        let handles: Vec<_> = chunks[1..]
            .iter()
            .map(|c| s.spawn(|| count_lines_and_vertices(c)))
            .collect();
        let mut counts = vec![count_lines_and_vertices(chunks[0])];
        counts.extend(handles.into_iter().map(|h| h.join().unwrap_or((0, 0))));
        counts
    });
    let mut starts = Vec::with_capacity(chunks.len());
    let (mut line, mut vertex) = (1, 0);
    for &(lines, vertices) in &counts {
        starts.push((line, vertex));
        line += lines;
        vertex += vertices;
    }
    let results: Vec<Result<ObjMesh, IoError>> = std::thread::scope(|s| {
        let run = |(chunk, &(line, vertex)): (&&[u8], &(usize, usize))| {
            let mut mesh = ObjMesh::default();
            parse_chunk(chunk, path, line, vertex, &mut mesh).map(|()| mesh)
        };
        let handles: Vec<_> = chunks[1..]
            .iter()
            .zip(&starts[1..])
            .map(|job| s.spawn(move || run(job)))
            .collect();
        let mut results = vec![run((&chunks[0], &starts[0]))];
        results.extend(handles.into_iter().map(|h| {
            h.join().unwrap_or_else(|_| {
                Err(IoError::Parse {
                    path: path.to_owned(),
                    line: None,
                    message: "a parsing thread stopped unexpectedly".into(),
                })
            })
        }));
        results
    });
    let mut mesh = ObjMesh {
        positions: Vec::with_capacity(vertex),
        triangles: Vec::new(),
    };
    let mut parts = Vec::with_capacity(results.len());
    for result in results {
        parts.push(result?);
    }
    mesh.triangles
        .reserve(parts.iter().map(|p| p.triangles.len()).sum());
    for part in parts {
        mesh.positions.extend_from_slice(&part.positions);
        mesh.triangles.extend_from_slice(&part.triangles);
    }
    Ok(mesh)
}

/// Newlines, and lines that are `v` records, in `chunk`.
fn count_lines_and_vertices(chunk: &[u8]) -> (usize, usize) {
    let (mut lines, mut vertices, mut start) = (0, 0, 0);
    for nl in memchr::memchr_iter(b'\n', chunk) {
        vertices += usize::from(first_field(&chunk[start..nl]).0 == b"v");
        lines += 1;
        start = nl + 1;
    }
    vertices += usize::from(first_field(&chunk[start..]).0 == b"v");
    (lines, vertices)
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

/// Parses one chunk whose first line is `first_line` and which `vertex_base` vertices precede.
fn parse_chunk(
    text: &[u8],
    path: &Path,
    first_line: usize,
    vertex_base: usize,
    mesh: &mut ObjMesh,
) -> Result<(), IoError> {
    let mut polygon: Vec<u32> = Vec::with_capacity(8);
    let mut line_no = first_line;
    let mut start = 0;
    while start <= text.len() {
        let end = memchr::memchr(b'\n', &text[start..]).map_or(text.len(), |i| start + i);
        let (keyword, rest) = first_field(&text[start..end]);
        match keyword {
            b"v" => parse_vertex(rest, &mut mesh.positions)
                .map_err(|message| parse_error(path, line_no, message))?,
            b"f" => {
                let count = (vertex_base + mesh.positions.len()) as i64;
                parse_face(rest, count, &mut polygon)
                    .map_err(|message| parse_error(path, line_no, message))?;
                for k in 1..polygon.len() - 1 {
                    mesh.triangles
                        .push([polygon[0], polygon[k], polygon[k + 1]]);
                }
            }
            _ => {}
        }
        start = end + 1;
        line_no += 1;
    }
    Ok(())
}

fn parse_error(path: &Path, line: usize, message: String) -> IoError {
    IoError::Parse {
        path: path.to_owned(),
        line: Some(line),
        message,
    }
}

#[inline]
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

/// The corners of one face as 0-based indices into the `count` vertices read so far.
#[inline]
fn parse_face(rest: &[u8], count: i64, polygon: &mut Vec<u32>) -> Result<(), String> {
    polygon.clear();
    for corner in Fields(rest) {
        let text = memchr::memchr(b'/', corner).map_or(corner, |i| &corner[..i]);
        let index = parse_i64(text).ok_or_else(|| {
            format!(
                "face index `{}` is not an integer",
                String::from_utf8_lossy(corner)
            )
        })?;
        // OBJ indices are 1-based; negative ones count back from the last vertex.
        let resolved = match index {
            i if i > 0 => i - 1,
            i if i < 0 => count + i,
            _ => return Err("face index 0 is invalid (OBJ indices start at 1)".into()),
        };
        if resolved < 0 || resolved >= count {
            return Err(format!(
                "face index {index} refers to a vertex that does not exist ({count} vertices so far)"
            ));
        }
        polygon.push(resolved as u32);
    }
    if polygon.len() < 3 {
        return Err(format!(
            "face has {} corners; at least 3 are needed",
            polygon.len()
        ));
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
