//! The line-by-line OBJ reader that the fast parser replaced: the reference
//! for its semantics in tests and its baseline in the decode benchmark.

use std::path::Path;

use glam::Vec3;
use voltrack_io::IoError;
use voltrack_io::obj::ObjMesh;

/// Parses OBJ text; `path` is used in errors only.
pub fn parse_obj_line_by_line(bytes: &[u8], path: &Path) -> Result<ObjMesh, IoError> {
    let mut mesh = ObjMesh::default();
    let mut polygon: Vec<u32> = Vec::with_capacity(8);
    for (line_index, raw) in bytes.split(|&b| b == b'\n').enumerate() {
        let line_no = line_index + 1;
        let err = |message: String| IoError::Parse {
            path: path.to_owned(),
            line: Some(line_no),
            message,
        };
        let line =
            std::str::from_utf8(raw).map_err(|_| err("the line is not valid UTF-8".into()))?;
        let line = line.split('#').next().unwrap_or("").trim();
        let mut fields = line.split_ascii_whitespace();
        match fields.next() {
            Some("v") => {
                let mut xyz = [0.0f32; 3];
                for (axis, slot) in ["x", "y", "z"].iter().zip(&mut xyz) {
                    let text = fields
                        .next()
                        .ok_or_else(|| err(format!("vertex has no {axis} coordinate")))?;
                    *slot = text.parse().map_err(|_| {
                        err(format!("vertex {axis} coordinate `{text}` is not a number"))
                    })?;
                }
                mesh.positions.push(Vec3::from(xyz));
            }
            Some("f") => {
                polygon.clear();
                let count = mesh.positions.len() as i64;
                for corner in fields {
                    let text = corner.split('/').next().unwrap_or("");
                    let index: i64 = text
                        .parse()
                        .map_err(|_| err(format!("face index `{corner}` is not an integer")))?;
                    // OBJ indices are 1-based; negative ones count back from the last vertex.
                    let resolved = match index {
                        i if i > 0 => i - 1,
                        i if i < 0 => count + i,
                        _ => {
                            return Err(err(
                                "face index 0 is invalid (OBJ indices start at 1)".into()
                            ));
                        }
                    };
                    if resolved < 0 || resolved >= count {
                        return Err(err(format!(
                            "face index {index} refers to a vertex that does not exist ({count} vertices so far)"
                        )));
                    }
                    polygon.push(resolved as u32);
                }
                if polygon.len() < 3 {
                    return Err(err(format!(
                        "face has {} corners; at least 3 are needed",
                        polygon.len()
                    )));
                }
                for k in 1..polygon.len() - 1 {
                    mesh.triangles
                        .push([polygon[0], polygon[k], polygon[k + 1]]);
                }
            }
            _ => {}
        }
    }
    Ok(mesh)
}

/// The same triangles and the same positions, bit for bit (any NaN equal to any NaN).
// The decode bench includes this file for the reader alone.
#[allow(dead_code)]
pub fn same_mesh(a: &ObjMesh, b: &ObjMesh) -> bool {
    a.triangles == b.triangles
        && a.positions.len() == b.positions.len()
        && a.positions.iter().zip(&b.positions).all(|(p, q)| {
            p.to_array()
                .iter()
                .zip(q.to_array())
                .all(|(x, y)| x.to_bits() == y.to_bits() || x.is_nan() && y.is_nan())
        })
}
