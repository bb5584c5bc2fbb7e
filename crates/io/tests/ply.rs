//! PLY reading across encodings and layouts, its errors, and agreement with OBJ.

use std::path::{Path, PathBuf};

use glam::Vec3;
use proptest::prelude::*;
use voltrack_core::MeshFrame;
use voltrack_io::ply::{PlyMesh, parse_ply, ply_bytes};
use voltrack_io::{
    FrameSource, IoError, OpenOptions, PlyEncoding, PlySequence, open_sequence, read_ply,
    write_obj, write_ply,
};

const ENCODINGS: [PlyEncoding; 3] = [
    PlyEncoding::Ascii,
    PlyEncoding::BinaryLittleEndian,
    PlyEncoding::BinaryBigEndian,
];

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/ply")
        .join(name)
}

fn parse(bytes: &[u8]) -> Result<PlyMesh, IoError> {
    parse_ply(bytes, Path::new("t.ply"))
}

fn bits(p: &[Vec3]) -> Vec<[u32; 3]> {
    p.iter()
        .map(|v| [v.x.to_bits(), v.y.to_bits(), v.z.to_bits()])
        .collect()
}

/// The same file read by ply-rs-bw, fanned into triangles the same way.
fn oracle(bytes: &[u8]) -> PlyMesh {
    use ply_rs_bw::parser::Parser;
    use ply_rs_bw::ply::{DefaultElement, Property};
    let ply = Parser::<DefaultElement>::new()
        .read_ply(&mut &bytes[..])
        .expect("the oracle reads the file");
    let coordinate = |v: &DefaultElement, k: &str| match v.get(k) {
        Some(Property::Float(f)) => *f,
        Some(Property::Double(d)) => *d as f32,
        other => panic!("oracle: vertex {k} is {other:?}"),
    };
    let positions = ply.payload["vertex"]
        .iter()
        .map(|v| Vec3::new(coordinate(v, "x"), coordinate(v, "y"), coordinate(v, "z")))
        .collect();
    let mut triangles = Vec::new();
    for face in ply.payload.get("face").into_iter().flatten() {
        let list = face
            .get("vertex_indices")
            .or_else(|| face.get("vertex_index"))
            .and_then(Property::to_u32_list)
            .expect("oracle: face list");
        for k in 1..list.len() - 1 {
            triangles.push([list[0], list[k], list[k + 1]]);
        }
    }
    PlyMesh {
        positions,
        triangles,
    }
}

/// Coordinates that are hard to round-trip: thirds, subnormals, negative zero, large values.
fn awkward_mesh() -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let positions = vec![
        Vec3::new(1.0 / 3.0, -2.0 / 7.0, 0.1),
        Vec3::new(-0.0, 1e-45, 3.4e38),
        Vec3::new(123_456.79, -1.5e-7, 2.0),
        Vec3::new(0.5, 0.25, -0.125),
        Vec3::new(-1.0, 6.02e23, 1.175_494_4e-38),
    ];
    let triangles = vec![[0, 1, 2], [0, 2, 3], [4, 3, 2], [1, 4, 0]];
    (positions, triangles)
}

#[test]
fn every_encoding_reads_back_the_written_mesh_bit_for_bit() {
    let (positions, triangles) = awkward_mesh();
    let dir = tempfile::tempdir().unwrap();
    for encoding in ENCODINGS {
        let path = dir.path().join(format!("{encoding:?}.ply"));
        write_ply(&path, &positions, &triangles, encoding).unwrap();
        let mesh = read_ply(&path).unwrap();
        assert_eq!(bits(&mesh.positions), bits(&positions), "{encoding:?}");
        assert_eq!(mesh.triangles, triangles, "{encoding:?}");
        let oracle = oracle(&std::fs::read(&path).unwrap());
        assert_eq!(bits(&oracle.positions), bits(&positions), "{encoding:?}");
        assert_eq!(oracle.triangles, triangles, "{encoding:?}");
    }
    let ascii = ply_bytes(&positions, &triangles, PlyEncoding::Ascii);
    assert!(ascii.starts_with(b"ply\nformat ascii 1.0\n"));
    let binary = ply_bytes(&positions, &triangles, PlyEncoding::default());
    assert!(binary.starts_with(b"ply\nformat binary_little_endian 1.0\n"));
}

#[test]
fn quads_extra_vertex_properties_and_extra_elements() {
    let path = fixture("cube_quads_normals_colours.ply");
    let mesh = read_ply(&path).unwrap();
    assert_eq!(mesh.positions.len(), 8);
    assert_eq!(mesh.positions[6], Vec3::ONE);
    assert_eq!(mesh.positions[4], Vec3::Z);
    assert_eq!(
        mesh.triangles,
        [
            [0, 3, 2],
            [0, 2, 1],
            [4, 5, 6],
            [4, 6, 7],
            [0, 1, 5],
            [0, 5, 4],
            [1, 2, 6],
            [1, 6, 5],
            [2, 3, 7],
            [2, 7, 6],
            [3, 0, 4],
            [3, 4, 7]
        ]
    );
    assert_eq!(mesh, oracle(&std::fs::read(&path).unwrap()));
}

#[test]
fn faces_before_vertices_double_coordinates_uint_lists_and_crlf() {
    let mesh = read_ply(&fixture("pentagon_faces_first_double_crlf.ply")).unwrap();
    assert_eq!(
        mesh.positions,
        [
            Vec3::new(0.1, 0.2, 0.300_000_000_000_000_04_f64 as f32),
            Vec3::new(-150.0, 2.5, -0.0),
            Vec3::new(3.25, -4.75, 1e-7_f64 as f32),
            Vec3::ONE,
            Vec3::new(-2.0, 0.0, 0.125),
        ]
    );
    assert_eq!(mesh.triangles, [[0, 1, 2], [0, 2, 3], [0, 3, 4], [4, 3, 0]]);
}

/// Writes binary PLY values by hand, in either byte order.
struct Bytes {
    out: Vec<u8>,
    big: bool,
}

macro_rules! put {
    ($($name:ident: $t:ty),*) => {
        impl Bytes {
            $(fn $name(&mut self, v: $t) -> &mut Self {
                let b = if self.big { v.to_be_bytes() } else { v.to_le_bytes() };
                self.out.extend_from_slice(&b);
                self
            })*
        }
    };
}
put!(i8: i8, u8: u8, u16: u16, i32: i32, u32: u32, f32: f32, f64: f64);

fn binary(header: &str, big: bool) -> Bytes {
    Bytes {
        out: header.as_bytes().to_vec(),
        big,
    }
}

#[test]
fn big_endian_doubles_ushort_list_counts_and_skipped_lists() {
    let mut b = binary(
        "ply\nformat binary_big_endian 1.0\nelement vertex 4\nproperty double x\nproperty double y\n\
         property double z\nproperty float nx\nproperty list uchar float weights\nelement face 2\n\
         property list ushort int vertex_indices\nproperty list uchar float texcoord\n\
         element edge 1\nproperty int vertex1\nproperty int vertex2\nend_header\n",
        true,
    );
    let corners: [(f64, f64, f64); 4] = [
        (0.0, 0.0, 0.0),
        (1.0, 0.0, 0.0),
        (1.0, 1.0, 0.0),
        (0.1, 0.2, 0.3),
    ];
    for (i, (x, y, z)) in corners.into_iter().enumerate() {
        b.f64(x).f64(y).f64(z).f32(0.5).u8(i as u8);
        for k in 0..i {
            b.f32(k as f32);
        }
    }
    b.u16(4).i32(0).i32(1).i32(2).i32(3).u8(2).f32(0.0).f32(1.0);
    b.u16(3).i32(3).i32(2).i32(1).u8(0);
    b.i32(0).i32(1);
    let mesh = parse(&b.out).unwrap();
    assert_eq!(mesh.positions[3], Vec3::new(0.1, 0.2, 0.3));
    assert_eq!(mesh.triangles, [[0, 1, 2], [0, 2, 3], [3, 2, 1]]);
    assert_eq!(mesh, oracle(&b.out));
}

#[test]
fn little_endian_type_aliases_and_signed_list_counts() {
    let mut b = binary(
        "ply\nformat binary_little_endian 1.0\ncomment aliases\nelement vertex 3\n\
         property uint8 quality\nproperty float32 x\nproperty float32 y\nproperty float32 z\n\
         element face 1\nproperty int8 material\nproperty list int8 uint16 vertex_index\nend_header\n",
        false,
    );
    for (q, p) in [
        (9u8, [0.0f32, 0.0, 1.0]),
        (8, [1.0, 0.0, 1.0]),
        (7, [0.0, 1.0, 1.0]),
    ] {
        b.u8(q).f32(p[0]).f32(p[1]).f32(p[2]);
    }
    b.i8(-1).i8(3).u16(2).u16(1).u16(0);
    let mesh = parse(&b.out).unwrap();
    assert_eq!(
        mesh.positions,
        [Vec3::Z, Vec3::new(1.0, 0.0, 1.0), Vec3::new(0.0, 1.0, 1.0)]
    );
    assert_eq!(mesh.triangles, [[2, 1, 0]]);
    assert_eq!(mesh, oracle(&b.out));
}

fn err(bytes: &[u8]) -> String {
    parse(bytes).unwrap_err().to_string()
}

#[test]
fn malformed_files_name_the_line_or_the_record() {
    let header = "ply\nformat ascii 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
                  property float z\nelement face 1\nproperty list uchar int vertex_indices\nend_header\n";
    let body = "0 0 0\n1 0 0\n0 1 0\n3 0 1 2\n";
    assert!(parse(format!("{header}{body}").as_bytes()).is_ok());
    // The smallest records, and no newline after the last one.
    assert!(parse(format!("{header}0 0 0\n1 0 0\n0 1 0\n3 0 1 2").as_bytes()).is_ok());
    assert_eq!(
        err(format!("{header}0 0 0\n1 zero 0\n0 1 0\n3 0 1 2\n").as_bytes()),
        "t.ply:11: vertex 1: `y` value `zero` is not a number"
    );
    assert_eq!(
        err(format!("{header}0 0 0\n1 0 0\n0 1 0\n3 0 1 7\n").as_bytes()),
        "t.ply:13: face 0: vertex index 7 does not exist (3 vertices)"
    );
    assert_eq!(
        err(format!("{header}0 0 0 9\n1 0 0\n0 1 0\n3 0 1 2\n").as_bytes()),
        "t.ply:10: vertex 0: the line has more values than `vertex` declares (from `9`)"
    );
    assert_eq!(
        err(format!("{header}0 0 0\n1 0 0\n0 1 0\n2 0 1  \n").as_bytes()),
        "t.ply:13: face 0: 2 corners; at least 3 are needed"
    );
    // Every face has at least 3 corners, so a header claiming more faces than
    // that leaves room for is refused up front.
    assert_eq!(
        err(format!("{header}0 0 0\n1 0 0\n0 1 0\n2 0 1\n").as_bytes()),
        "t.ply: the header declares 1 `face` records but only 6 bytes follow"
    );
    assert_eq!(
        err(format!("{header}0 0 0\n1 0 0\n0 1 0\n3 0 1 -2\n").as_bytes()),
        "t.ply:13: face 0: vertex index -2 does not exist (3 vertices)"
    );
    assert_eq!(
        err(format!("{header}{body}3 0 1 2\n").as_bytes()),
        "t.ply:14: values follow the last record the header declares"
    );
    assert_eq!(
        err(header.replace("float y", "int y").as_bytes()),
        "t.ply: header: vertex `y` is `int`; only float or double coordinates are read"
    );
    assert_eq!(
        err(header
            .replace("property float z\n", "property float z\nproperty float x\n")
            .as_bytes()),
        "t.ply:7: header: a second property `x` in element `vertex`"
    );
    assert_eq!(
        err(header.replace("ascii", "binary_middle_endian").as_bytes()),
        "t.ply:2: header: unknown format `binary_middle_endian`"
    );
    assert_eq!(
        err(header.replace("end_header\n", "").as_bytes()),
        "t.ply:9: header: the header has no `end_header` line"
    );
    assert_eq!(
        err(b"solid cube\nfacet normal 0 0 1\n"),
        "t.ply:1: header: the file does not start with `ply`; it is not a PLY file"
    );
    assert!(err(b"").contains("the file is empty or is not a PLY file"));
    let faceless = header.replace(
        "list uchar int vertex_indices",
        "list uchar float vertex_indices",
    );
    assert!(err(faceless.as_bytes()).contains("it must be a list of integers"));
}

#[test]
fn binary_errors_name_the_element_and_record() {
    let (positions, triangles) = awkward_mesh();
    let full = ply_bytes(&positions, &triangles, PlyEncoding::BinaryLittleEndian);
    let body = full.len() - positions.len() * 12 - triangles.len() * 13;
    // Cut inside the third vertex: fixed-size records are checked up front.
    assert_eq!(
        err(&full[..body + 2 * 12 + 5]),
        "t.ply: the header declares 5 `vertex` records but only 29 bytes follow"
    );
    // Cut inside the last face: faces vary in size, so this is found while reading.
    let quad = [positions.clone(), vec![Vec3::ONE]].concat();
    let mut b = binary(
        &String::from_utf8_lossy(&full[..body]).replace("vertex 5", "vertex 6"),
        false,
    );
    for p in &quad {
        b.f32(p.x).f32(p.y).f32(p.z);
    }
    for t in &triangles {
        b.u8(3).u32(t[0]).u32(t[1]).u32(t[2]);
    }
    b.out.truncate(b.out.len() - 13);
    b.u8(4).u32(0).u32(1).u32(2).u32(5);
    assert_eq!(parse(&b.out).unwrap().triangles.len(), 5);
    let e = err(&b.out[..b.out.len() - 1]);
    assert_eq!(
        e,
        format!(
            "t.ply: face 3 of 4 (byte {}): a list of 4 values, but only 15 bytes are left",
            b.out.len() - 17
        )
    );
    assert_eq!(
        err(&full[..full.len() - 1]),
        "t.ply: the header declares 4 `face` records but only 51 bytes follow"
    );
    // A corner pointing past the vertices.
    let mut bad = full.clone();
    let last = bad.len() - 4;
    bad[last..].copy_from_slice(&99u32.to_le_bytes());
    assert_eq!(
        err(&bad),
        format!(
            "t.ply: face 3 of 4 (byte {}): vertex index 99 does not exist (5 vertices)",
            bad.len() - 13
        )
    );
    let mut extra = full;
    extra.push(0);
    assert_eq!(
        err(&extra),
        "t.ply: 1 bytes follow the last record the header declares"
    );
}

#[test]
fn counts_larger_than_the_file_are_refused_before_allocating() {
    let (positions, triangles) = awkward_mesh();
    for encoding in ENCODINGS {
        let good =
            String::from_utf8_lossy(&ply_bytes(&positions, &triangles, encoding)).into_owned();
        let huge = good.replacen("element vertex 5", "element vertex 4000000000000000000", 1);
        let e = parse(huge.as_bytes()).unwrap_err().to_string();
        assert!(
            e.contains("declares 4000000000000000000 `vertex` records but only"),
            "{encoding:?}: {e}"
        );
        let overflow = good.replacen("element face 4", "element face 99999999999999999999999", 1);
        let e = parse(overflow.as_bytes()).unwrap_err().to_string();
        assert!(e.contains("is not a whole number"), "{encoding:?}: {e}");
    }
    // A list claiming more values than the file holds.
    let mut b = binary(
        "ply\nformat binary_little_endian 1.0\nelement vertex 3\nproperty float x\nproperty float y\n\
         property float z\nelement face 1\nproperty list uint uint vertex_indices\nend_header\n",
        false,
    );
    for _ in 0..9 {
        b.f32(0.0);
    }
    b.u32(u32::MAX).u32(0).u32(0).u32(0);
    let e = err(&b.out);
    assert!(
        e.contains("face 0 of 1") && e.contains("a list of 4294967295 values"),
        "{e}"
    );
}

/// A small valid file in each encoding, from generated coordinates.
fn valid_file() -> impl Strategy<Value = Vec<u8>> {
    (proptest::collection::vec(-1e3f32..1e3, 12..=24), 0usize..3).prop_map(|(coords, encoding)| {
        let positions: Vec<Vec3> = coords.chunks_exact(3).map(Vec3::from_slice).collect();
        let n = positions.len() as u32;
        let triangles: Vec<[u32; 3]> = (0..n - 2).map(|i| [i, i + 1, (i + 2) % n]).collect();
        ply_bytes(&positions, &triangles, ENCODINGS[encoding])
    })
}

proptest! {
    #[test]
    fn truncated_files_never_panic_and_binary_ones_always_fail(
        file in valid_file(),
        cut in 0.0f64..1.0,
    ) {
        let len = (file.len() as f64 * cut) as usize;
        let result = parse(&file[..len]);
        if !file.starts_with(b"ply\nformat ascii") {
            prop_assert!(result.is_err(), "a binary file cut to {len} of {} bytes read", file.len());
        } else if !file[len..].iter().all(u8::is_ascii_whitespace) {
            // A cut inside the last number can leave a valid file; anything else must fail.
            let rest = file[len..].trim_ascii_end();
            let cut_last_number = !rest.iter().any(u8::is_ascii_whitespace)
                && file[..len].last().is_some_and(u8::is_ascii_digit);
            prop_assert!(result.is_err() || cut_last_number);
        } else {
            prop_assert!(result.is_ok());
        }
    }

    #[test]
    fn flipped_bits_never_panic(
        file in valid_file(),
        flips in proptest::collection::vec((0.0f64..1.0, 0u8..8), 1..8),
    ) {
        let mut bytes = file;
        for (at, bit) in flips {
            let i = ((bytes.len() as f64 * at) as usize).min(bytes.len() - 1);
            bytes[i] ^= 1 << bit;
        }
        let _ = parse(&bytes);
    }
}

#[test]
fn a_sequence_keys_topology_and_stops_at_a_broken_frame() {
    let dir = tempfile::tempdir().unwrap();
    let (positions, triangles) = awkward_mesh();
    let p = |i: usize| dir.path().join(format!("take_{i}.ply"));
    write_ply(&p(0), &positions, &triangles, PlyEncoding::Ascii).unwrap();
    write_ply(&p(1), &positions, &triangles, PlyEncoding::BinaryBigEndian).unwrap();
    write_ply(
        &p(2),
        &positions,
        &triangles[..3],
        PlyEncoding::BinaryLittleEndian,
    )
    .unwrap();
    std::fs::write(p(10), b"ply\nformat ascii 1.0\nend_header\n").unwrap();
    write_ply(&p(11), &positions, &triangles, PlyEncoding::default()).unwrap();
    let mut seq = PlySequence::open(&dir.path().join("take_*.ply"), 50.0).unwrap();
    assert_eq!(seq.frame_count_hint(), Some(5));
    let frames: Vec<_> = std::iter::from_fn(|| seq.next_frame()).collect();
    assert_eq!(frames.len(), 4, "reading stops after the broken frame");
    let ok: Vec<&MeshFrame> = frames[..3].iter().map(|f| f.as_ref().unwrap()).collect();
    assert_eq!(ok[0].topology, ok[1].topology);
    assert_ne!(ok[1].topology, ok[2].topology);
    assert_eq!(ok[2].time_s, 2.0 / 50.0);
    assert_eq!(ok[2].origin, p(2).display().to_string());
    let e = frames[3].as_ref().unwrap_err().to_string();
    assert!(
        e.contains("take_10.ply") && e.contains("no `vertex` element"),
        "{e}"
    );
}

/// Frame `f` of a small deforming sequence whose connectivity changes at
/// frame 3 and changes back at frame 5.
fn deforming_frame(f: usize) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let octahedron = [Vec3::X, -Vec3::X, Vec3::Y, -Vec3::Y, Vec3::Z, -Vec3::Z];
    let mut positions: Vec<Vec3> = octahedron
        .iter()
        .enumerate()
        .map(|(i, &v)| {
            v * (1.0 + 0.1 * ((f * 7 + i) as f32 * 0.37).sin()) + Vec3::splat(f as f32 / 3.0)
        })
        .collect();
    let mut triangles = vec![
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    if (3..5).contains(&f) {
        // A new vertex splits the first face into three.
        positions.push((positions[0] + positions[2] + positions[4]) / 3.0 * 1.01);
        triangles.splice(0..1, [[0, 2, 6], [2, 4, 6], [4, 0, 6]]);
    }
    (positions, triangles)
}

fn read_all(input: &Path) -> Vec<MeshFrame> {
    let mut source = open_sequence(input, &OpenOptions::new(24.0)).unwrap();
    std::iter::from_fn(|| source.next_frame())
        .map(Result::unwrap)
        .collect()
}

#[test]
fn obj_and_ply_sequences_read_to_identical_frames() {
    let dir = tempfile::tempdir().unwrap();
    let folders = ["obj", "ascii", "le", "be"].map(|n| {
        let d = dir.path().join(n);
        std::fs::create_dir(&d).unwrap();
        d
    });
    for f in 0..7 {
        let (positions, triangles) = deforming_frame(f);
        let name = format!("frame_{f}");
        write_obj(
            &folders[0].join(format!("{name}.obj")),
            &positions,
            &triangles,
        )
        .unwrap();
        for (folder, encoding) in folders[1..].iter().zip(ENCODINGS) {
            write_ply(
                &folder.join(format!("{name}.ply")),
                &positions,
                &triangles,
                encoding,
            )
            .unwrap();
        }
    }
    let obj = read_all(&folders[0]);
    assert_eq!(obj.len(), 7);
    let keys: Vec<u64> = obj.iter().map(|f| f.topology.0).collect();
    assert_eq!(keys, [0, 0, 0, 1, 1, 2, 2]);
    for folder in &folders[1..] {
        let ply = read_all(&folder.join("frame_*.ply"));
        assert_eq!(ply.len(), obj.len(), "{}", folder.display());
        for (a, b) in obj.iter().zip(&ply) {
            assert_eq!(
                bits(&a.positions),
                bits(&b.positions),
                "frame {}",
                a.frame_index
            );
            assert_eq!(a.triangles, b.triangles);
            assert_eq!(a.topology, b.topology);
            assert_eq!(
                (a.frame_index, a.time_s.to_bits()),
                (b.frame_index, b.time_s.to_bits())
            );
            assert!(
                b.origin.ends_with(&format!("frame_{}.ply", b.frame_index)),
                "{}",
                b.origin
            );
        }
    }
    // The frames really deform: positions are not all equal.
    assert_ne!(obj[0].positions, obj[1].positions);
}
