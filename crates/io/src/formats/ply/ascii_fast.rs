//! ASCII records in the plain form writers emit, read in place.
//!
//! A vertex element whose properties are all `float`, and a face element
//! whose only property is an integer list, are the layouts nearly every
//! ASCII PLY file has. Their lines (`x y z ...`, `3 a b c`, blanks between,
//! an optional `\r`) are read with the scanners the OBJ reader uses; anything
//! else, on any line, is left to the general record parser, which reads each
//! value as `str::parse` does, so the fast path only decides speed.

use glam::Vec3;

use super::{Element, Kind, Role, Scalar};
use crate::formats::lines::{byte, is_blank, line_end, scan_index, skip_blanks};
use crate::formats::numbers::ssse3::Ssse3;
use crate::formats::numbers::{ScanDecimal, Swar};

/// Corners a face may have on the fast path.
pub(super) const FAST_CORNERS: usize = 8;

/// Values a vertex record may have on the fast path.
const FAST_VERTEX_VALUES: usize = 16;

/// How an element's records can be read on the fast path.
#[derive(Debug, Clone, Copy)]
pub(super) enum Plan {
    /// `values` floats, of which `xyz` are the position.
    Vertex { values: usize, xyz: [usize; 3] },
    /// One list: a count up to `max_count`, then indices up to `max_index`.
    Face { max_count: u64, max_index: u64 },
    /// Every record takes the general path.
    General,
}

impl Plan {
    pub(super) fn for_element(element: &Element, role: Role) -> Self {
        let properties = &element.properties;
        match role {
            Role::Vertex(xyz)
                if properties.len() <= FAST_VERTEX_VALUES
                    && properties
                        .iter()
                        .all(|p| p.kind == Kind::Scalar(Scalar::F32)) =>
            {
                Self::Vertex {
                    values: properties.len(),
                    xyz,
                }
            }
            Role::Face(0) if properties.len() == 1 => match properties[0].kind {
                Kind::List { count, item } if count.is_integer() && item.is_integer() => {
                    let max = |s: Scalar| u64::try_from(s.integer_range().1).unwrap_or(0);
                    Self::Face {
                        max_count: max(count).min(FAST_CORNERS as u64),
                        max_index: max(item),
                    }
                }
                _ => Self::General,
            },
            _ => Self::General,
        }
    }
}

/// A vertex line at `pos` with `values` floats; the position and the index
/// past the line. With `ssse3`, numbers are read 16 bytes at a time.
#[inline(always)]
pub(super) fn vertex(
    bytes: &[u8],
    pos: usize,
    values: usize,
    xyz: [usize; 3],
    ssse3: Option<Ssse3>,
) -> Option<(Vec3, usize)> {
    if let Some(ssse3) = ssse3 {
        #[cfg(target_arch = "x86_64")]
        // SAFETY: the token is only made where the processor has SSSE3.
        #[allow(unsafe_code)]
        return unsafe { vertex_ssse3(bytes, pos, values, xyz, ssse3) };
        #[cfg(not(target_arch = "x86_64"))]
        match ssse3 {}
    }
    vertex_with(bytes, pos, values, xyz, Swar)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "ssse3")]
fn vertex_ssse3(
    bytes: &[u8],
    pos: usize,
    values: usize,
    xyz: [usize; 3],
    ssse3: Ssse3,
) -> Option<(Vec3, usize)> {
    vertex_with(bytes, pos, values, xyz, ssse3)
}

/// [`vertex`] with `numbers` reading each number.
#[inline(always)]
fn vertex_with(
    bytes: &[u8],
    pos: usize,
    values: usize,
    xyz: [usize; 3],
    numbers: impl ScanDecimal,
) -> Option<(Vec3, usize)> {
    let mut p = [0.0f32; 3];
    let mut i = skip_blanks(bytes, pos);
    for k in 0..values {
        if k > 0 {
            if !is_blank(byte(bytes, i)) {
                return None;
            }
            i = skip_blanks(bytes, i);
        }
        let (v, j) = numbers.scan_f32(bytes, i)?;
        for (slot, &axis) in p.iter_mut().zip(&xyz) {
            if axis == k {
                *slot = v;
            }
        }
        i = j;
    }
    Some((Vec3::from(p), line_end(bytes, i)?))
}

/// A face line at `pos`: the corners, how many, and the index past the line.
/// Lists of fewer than 3 corners take the general path, which says what is wrong.
#[inline(always)]
pub(super) fn face(
    bytes: &[u8],
    pos: usize,
    max_count: u64,
    max_index: u64,
) -> Option<([u64; FAST_CORNERS], usize, usize)> {
    let mut i = skip_blanks(bytes, pos);
    let (n, digits) = scan_index(bytes, i)?;
    if digits == 0 || n < 3 || n > max_count {
        return None;
    }
    i += digits;
    let mut corners = [0u64; FAST_CORNERS];
    for corner in &mut corners[..n as usize] {
        if !is_blank(byte(bytes, i)) {
            return None;
        }
        i = skip_blanks(bytes, i);
        let (v, digits) = scan_index(bytes, i)?;
        if digits == 0 || v > max_index {
            return None;
        }
        *corner = v;
        i += digits;
    }
    Some((corners, n as usize, line_end(bytes, i)?))
}

#[cfg(test)]
mod tests {
    use std::path::Path;

    use proptest::prelude::*;

    use super::super::parse_ply_with;

    /// A value of a record line, valid or not.
    fn value() -> impl Strategy<Value = String> {
        prop_oneof![
            6 => (-1000.0f32..1000.0).prop_map(|x| x.to_string()),
            1 => (-1.0f64..1.0).prop_map(|x| format!("{x:e}")),
            1 => (-1.0f64..1.0).prop_map(|x| format!("{x:.14}")),
            4 => (0u32..6).prop_map(|i| i.to_string()),
            1 => Just("300".to_string()),
            1 => Just("-1".to_string()),
            1 => Just("+2".to_string()),
            1 => Just("12345678".to_string()),
            1 => Just("x".to_string()),
            1 => Just("nan".to_string()),
        ]
    }

    /// A record line: values joined by blanks, with an ending.
    fn line() -> impl Strategy<Value = String> {
        (
            prop::collection::vec(value(), 0..7),
            prop_oneof![Just(" "), Just("\t"), Just("  ")],
            prop_oneof![
                4 => Just("\n"),
                1 => Just("\r\n"),
                1 => Just(" \n"),
                1 => Just("\x0c\n"),
                1 => Just("\n\n"),
            ],
            any::<bool>(),
        )
            .prop_map(|(values, blank, end, lead)| {
                format!("{}{}{end}", if lead { " " } else { "" }, values.join(blank))
            })
    }

    /// Mostly well-formed vertex lines (`values` floats), some of any shape.
    fn vertex_line(values: usize) -> impl Strategy<Value = String> {
        prop_oneof![
            12 => (prop::collection::vec(-10.0f32..10.0, values), prop_oneof![Just("\n"), Just("\r\n")])
                .prop_map(|(v, end)| format!("{}{end}", v.iter().map(f32::to_string).collect::<Vec<_>>().join(" "))),
            1 => line(),
        ]
    }

    /// Mostly well-formed face lines, some of any shape.
    fn face_line() -> impl Strategy<Value = String> {
        prop_oneof![
            12 => prop::collection::vec(0u32..6, 3..6)
                .prop_map(|c| format!("{} {}\n", c.len(), c.iter().map(u32::to_string).collect::<Vec<_>>().join(" "))),
            1 => line(),
        ]
    }

    /// A header the fast path takes (floats, one list), or one it does not.
    fn header(vertices: usize, faces: usize, variant: usize, faces_first: bool) -> String {
        let (vertex, face) = match variant {
            0 => (
                "property float x\nproperty float y\nproperty float z\n",
                "property list uchar int vertex_indices\n",
            ),
            1 => (
                "property float y\nproperty float x\nproperty float nx\nproperty float z\n",
                "property list uint uint vertex_index\n",
            ),
            _ => (
                "property double x\nproperty float y\nproperty float z\n",
                "property list char short vertex_indices\n",
            ),
        };
        let vertex = format!("element vertex {vertices}\n{vertex}");
        let face = format!("element face {faces}\n{face}");
        let elements = if faces_first {
            face + &vertex
        } else {
            vertex + &face
        };
        format!("ply\nformat ascii 1.0\n{elements}end_header\n")
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(300))]

        /// With or without the fast path, the same mesh or the same error.
        #[test]
        fn the_fast_path_reads_as_the_general_one(
            (variant, vertices) in (0usize..3).prop_flat_map(|variant| {
                let values = if variant == 1 { 4 } else { 3 };
                (Just(variant), prop::collection::vec(vertex_line(values), 5..9))
            }),
            faces in prop::collection::vec(face_line(), 0..6),
            faces_first in any::<bool>(),
        ) {
            let mut text = header(vertices.len(), faces.len(), variant, faces_first);
            let body = if faces_first { [faces.concat(), vertices.concat()] } else { [vertices.concat(), faces.concat()] };
            text += &body.concat();
            let path = Path::new("t.ply");
            let fast = parse_ply_with(text.as_bytes(), path, true);
            let general = parse_ply_with(text.as_bytes(), path, false);
            match (&fast, &general) {
                (Ok(a), Ok(b)) => {
                    prop_assert_eq!(&a.triangles, &b.triangles);
                    let bits = |m: &super::super::PlyMesh| m.positions.iter().map(|p| p.to_array().map(f32::to_bits)).collect::<Vec<_>>();
                    prop_assert_eq!(bits(a), bits(b));
                }
                (Err(a), Err(b)) => prop_assert_eq!(a.to_string(), b.to_string()),
                _ => prop_assert!(false, "{fast:?} vs {general:?}\n{text}"),
            }
        }
    }

    #[test]
    fn plain_files_take_the_fast_path_and_read_back() {
        let text = "ply\nformat ascii 1.0\nelement vertex 4\nproperty float x\nproperty float y\nproperty float z\n\
                    element face 2\nproperty list uchar int vertex_indices\nend_header\n\
                    0 0 0\n1 0 0\n1 1 0\n0.5 -0.25 1e0\n3 0 1 2\n4 0 1 2 3\n";
        let m = parse_ply_with(text.as_bytes(), Path::new("t.ply"), true).unwrap();
        assert_eq!(m.positions[3], glam::Vec3::new(0.5, -0.25, 1.0));
        assert_eq!(m.triangles, vec![[0, 1, 2], [0, 1, 2], [0, 2, 3]]);
        assert_eq!(
            super::vertex(b"1 2.5 -3\n", 0, 3, [0, 1, 2], None).map(|v| v.1),
            Some(9)
        );
        assert_eq!(
            super::face(b"3 0 1 2\r\n", 0, 8, 9).map(|f| (f.1, f.2)),
            Some((3, 9))
        );
        assert_eq!(super::face(b"2 0 1\n", 0, 8, 9), None);
    }
}
