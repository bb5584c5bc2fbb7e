//! Wavefront OBJ frames: reading (positions and faces) and writing.
//!
//! Only `v` and `f` records matter to tracking; texture coordinates, normals,
//! groups and materials are skipped. Vertices keep their file order, so a
//! calibration's `Vertex(i)` is the i-th `v` line, and polygons are split into
//! triangle fans. The parser ([`parse_obj_threads`]) reads one buffer in one
//! pass, without allocating per line, and can split it across threads.

use std::fmt::Write as _;
use std::path::Path;

use glam::Vec3;

use crate::IoError;

mod parse;

pub use parse::{parse_obj_in_pieces, parse_obj_threads};

/// Positions and triangles parsed from one OBJ file.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ObjMesh {
    /// Vertices in file order.
    pub positions: Vec<Vec3>,
    /// Triangles (polygons fan-triangulated), 0-based.
    pub triangles: Vec<[u32; 3]>,
}

/// Parses OBJ text on one thread; `path` is used in errors only.
pub fn parse_obj(bytes: &[u8], path: &Path) -> Result<ObjMesh, IoError> {
    parse_obj_threads(bytes, path, 1)
}

/// Reads one OBJ file on one thread.
pub fn read_obj(path: &Path) -> Result<ObjMesh, IoError> {
    read_obj_threads(path, 1)
}

/// Reads one OBJ file, parsing it on up to `threads` threads (the result does not depend on how many).
pub fn read_obj_threads(path: &Path, threads: usize) -> Result<ObjMesh, IoError> {
    crate::formats::file_buffer::with_file_bytes(path, |bytes| {
        parse_obj_threads(bytes, path, threads)
    })
}

/// OBJ text for a mesh, with coordinates at full `f32` precision (they read back bit for bit).
#[must_use]
pub fn obj_string(positions: &[Vec3], triangles: &[[u32; 3]]) -> String {
    let mut out = String::with_capacity(positions.len() * 36 + triangles.len() * 24);
    for p in positions {
        let _ = writeln!(out, "v {} {} {}", p.x, p.y, p.z);
    }
    for [a, b, c] in triangles {
        let _ = writeln!(out, "f {} {} {}", a + 1, b + 1, c + 1);
    }
    out
}

/// Writes a mesh as OBJ (to a temporary name, then renamed).
pub fn write_obj(path: &Path, positions: &[Vec3], triangles: &[[u32; 3]]) -> Result<(), IoError> {
    crate::atomic::write_atomically(path, obj_string(positions, triangles).as_bytes())
}

crate::sequence::files::file_sequence_type!(
    /// A folder or glob of OBJ files, one frame each, in natural order.
    ObjSequence,
    "obj",
    "OBJ",
    |path| read_obj(path).map(|m| (m.positions, m.triangles))
);

#[cfg(test)]
mod tests {
    use super::*;
    use crate::FrameSource as _;

    fn parse(text: &str) -> Result<ObjMesh, IoError> {
        parse_obj(text.as_bytes(), Path::new("t.obj"))
    }

    #[test]
    fn reads_vertices_in_file_order_and_fans_polygons() {
        let m = parse(
            "# quad\nv 0 0 0\nv 1 0 0\nvt 0 0\nv 1 1 0\nv 0 1 0 # trailing\nvn 0 0 1\ng side\nf 1/1/1 2//1 3 4\nf -1 -2 -3\n",
        )
        .unwrap();
        assert_eq!(m.positions.len(), 4);
        assert_eq!(m.positions[2], Vec3::new(1.0, 1.0, 0.0));
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 2, 3], [3, 2, 1]]);
    }

    #[test]
    fn errors_name_the_line() {
        let e = parse("v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 7\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.obj:4: face index 7 refers to a vertex that does not exist (3 vertices so far)"
        );
        let e = parse("v 0 zero 0\n").unwrap_err();
        assert_eq!(
            e.to_string(),
            "t.obj:1: vertex y coordinate `zero` is not a number"
        );
        let e = parse("v 0 0 0\nf 1 1\n").unwrap_err();
        assert!(e.to_string().contains("t.obj:2: face has 2 corners"));
    }

    #[test]
    fn writing_round_trips_bit_for_bit() {
        let positions = vec![Vec3::new(0.1, -2.5e-7, 1.0 / 3.0), Vec3::ONE, Vec3::X];
        let triangles = vec![[0, 1, 2]];
        let m = parse(&obj_string(&positions, &triangles)).unwrap();
        assert_eq!(m.positions, positions);
        assert_eq!(m.triangles, triangles);
    }

    #[test]
    fn sequence_keys_topology_and_times() {
        let dir = tempfile::tempdir().unwrap();
        let tri = [[0u32, 1, 2]];
        let p = [Vec3::ZERO, Vec3::X, Vec3::Y, Vec3::Z];
        write_obj(&dir.path().join("f_0.obj"), &p[..3], &tri).unwrap();
        write_obj(&dir.path().join("f_1.obj"), &p[..3], &tri).unwrap();
        write_obj(&dir.path().join("f_2.obj"), &p, &[[0, 1, 3]]).unwrap();
        let mut seq = ObjSequence::open(dir.path(), 25.0).unwrap();
        let frames: Vec<_> = std::iter::from_fn(|| seq.next_frame())
            .map(Result::unwrap)
            .collect();
        assert_eq!(frames.len(), 3);
        assert_eq!(frames[0].topology, frames[1].topology);
        assert_ne!(frames[1].topology, frames[2].topology);
        assert_eq!(frames[2].time_s, 2.0 / 25.0);
        assert!(frames[2].origin.ends_with("f_2.obj"));
    }

    #[test]
    fn a_frame_without_triangles_is_an_error_naming_the_frame() {
        let dir = tempfile::tempdir().unwrap();
        std::fs::write(dir.path().join("a.obj"), "v 0 0 0\n").unwrap();
        let mut seq = ObjSequence::open(dir.path(), 30.0).unwrap();
        let e = seq.next_frame().unwrap().unwrap_err();
        assert!(e.to_string().starts_with("frame 0 ("), "{e}");
        assert!(e.to_string().ends_with("the mesh has no triangles"), "{e}");
        assert!(seq.next_frame().is_none());
    }
}
