//! The OBJ parser against the line-by-line reader it replaced and against tobj,
//! on random text, split into any number of chunks.

#[path = "support/obj_reference.rs"]
mod obj_reference;

use std::path::Path;

use obj_reference::same_mesh;
use proptest::prelude::*;
use voltrack_io::obj::{parse_obj, parse_obj_in_pieces};

/// One line of OBJ text, valid or not.
fn line() -> impl Strategy<Value = String> {
    let number = prop_oneof![
        (-1000.0f32..1000.0).prop_map(|x| x.to_string()),
        (-1.0f64..1.0).prop_map(|x| format!("{x:e}")),
        (-1.0f64..1.0).prop_map(|x| format!("{x:.3}")),
        Just("1.".to_string()),
        Just(".5".to_string()),
        Just("+2".to_string()),
        Just("nan".to_string()),
        Just("-inf".to_string()),
        Just("1e".to_string()),
        Just("x".to_string()),
        // Beside the fast path's limits: many digits, leading zeros, `-0`.
        (-1.0f64..1.0).prop_map(|x| format!("{x:.14}")),
        (0u64..u64::MAX).prop_map(|m| format!("{m}.5")),
        Just("-0".to_string()),
        Just("000000000001.25".to_string()),
        Just("-.5".to_string()),
        Just("-".to_string()),
    ];
    let index = prop_oneof![
        8 => (1i64..40).prop_map(|i| i.to_string()),
        2 => (-40i64..0).prop_map(|i| i.to_string()),
        1 => (1i64..40).prop_map(|i| format!("{i}/{i}/{i}")),
        1 => (1i64..40).prop_map(|i| format!("{i}//2")),
        1 => Just("0".to_string()),
        1 => Just("+3".to_string()),
        1 => Just("a".to_string()),
        1 => (1i64..40).prop_map(|i| format!("{i:08}")),
        1 => Just("00000000000000000000001".to_string()),
        1 => (1i64..40).prop_map(|i| format!("{i}/\u{e9}")),
        1 => (1i64..40).prop_map(|i| format!("{i}/#")),
    ];
    let space = prop_oneof![Just(" "), Just("  "), Just("\t")];
    prop_oneof![
        6 => (prop::collection::vec(number, 2..5), space.clone())
            .prop_map(|(xs, s)| format!("v{s}{}", xs.join(s))),
        5 => (prop::collection::vec(index, 2..12), space.clone())
            .prop_map(|(ix, s)| format!("f{s}{}", ix.join(" "))),
        1 => (prop::collection::vec(-10.0f32..10.0, 3), prop_oneof![Just(" "), Just(" \r"), Just("#c"), Just(" # c"), Just("\x0c"), Just(" 1")])
            .prop_map(|(xs, end)| format!("v {} {} {}{end}", xs[0], xs[1], xs[2])),
        1 => ((1i64..40), prop_oneof![Just(" "), Just("\r"), Just("#c"), Just(" #"), Just("\x0c"), Just("\r\r")])
            .prop_map(|(i, end)| format!("f 1 2 {i}{end}")),
        1 => Just("vt 0.5 0.5".to_string()),
        1 => Just("vn 0 0 1".to_string()),
        1 => Just("# a comment".to_string()),
        1 => Just("v 1 2 3 # trailing".to_string()),
        1 => Just("g group".to_string()),
        1 => Just(String::new()),
        1 => Just("  v 0 0 1  ".to_string()),
        // Whitespace `str::trim` takes off a line's ends but that does not
        // separate fields: a vertical tab, non-ASCII spaces.
        1 => prop_oneof![
            Just("\x0bv 1 2 3".to_string()),
            Just("v 1 2 3\x0b".to_string()),
            Just("v 1 2 .\x0b".to_string()),
            Just("\u{a0}f 1 2 3".to_string()),
            Just("\u{2028}v 0 0 1\u{3000}".to_string()),
            Just("v 1\x0b2 3 4".to_string()),
            Just("f 1/2\x0b 1 1".to_string()),
            Just("v\x0b ".to_string()),
            Just("f\u{a0}1 2 3".to_string()),
        ],
    ]
}

fn text() -> impl Strategy<Value = String> {
    (
        prop::collection::vec(line(), 0..80),
        prop_oneof![Just("\n"), Just("\r\n")],
        any::<bool>(),
    )
        .prop_map(|(lines, end, last)| {
            let mut t = lines.join(end);
            if last {
                t.push_str(end);
            }
            t
        })
}

/// Found by fuzzing: a vertical tab ends a line as `str::trim` has it.
#[test]
fn whitespace_the_reference_trims_is_trimmed() {
    let path = Path::new("fuzz.obj");
    for text in [
        " \nv 1234567.125 .\x0b",
        "v 1 2 3\x0b\nv 4 5 6\nv 7 8 9\nf 1 2 3\x0b",
        "\x0bv 1 2 3\n\u{a0}v 4 5 6\u{2028}\nv 7 8 9\nf 1 2 3",
        "v\x0b ",
        "v 1 2 3\nv 1 2 3\nv 1 2 3\nf\u{a0}",
        "v\x0b1 2 3",
    ] {
        let reference = obj_reference::parse_obj_line_by_line(text.as_bytes(), path);
        let ours = parse_obj(text.as_bytes(), path);
        match (&reference, &ours) {
            (Ok(a), Ok(b)) => assert!(same_mesh(a, b), "{text:?}"),
            (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string(), "{text:?}"),
            _ => panic!("{text:?}: {reference:?} vs {ours:?}"),
        }
    }
    assert_eq!(
        parse_obj(b"\x0bv 1 2 3\n", path).unwrap().positions.len(),
        1
    );
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(150))]

    #[test]
    fn agrees_with_the_line_by_line_reader_in_any_number_of_pieces(text in text()) {
        let path = Path::new("t.obj");
        let reference = obj_reference::parse_obj_line_by_line(text.as_bytes(), path);
        for pieces in 1..=4 {
            let ours = parse_obj_in_pieces(text.as_bytes(), path, pieces);
            match (&reference, &ours) {
                (Ok(a), Ok(b)) => prop_assert!(same_mesh(a, b), "{pieces} pieces"),
                (Err(a), Err(b)) => prop_assert_eq!(a.to_string(), b.to_string()),
                _ => prop_assert!(false, "{pieces} pieces: {reference:?} vs {ours:?}"),
            }
        }
    }

    #[test]
    fn valid_files_give_tobj_s_triangles(
        vertices in prop::collection::vec(prop::array::uniform3(-10.0f32..10.0), 3..30),
        faces in prop::collection::vec(prop::collection::vec(any::<prop::sample::Index>(), 3..6), 1..30),
    ) {
        let mut text = String::new();
        for [x, y, z] in &vertices {
            text += &format!("v {x} {y} {z}\n");
        }
        for face in &faces {
            let corners: Vec<String> =
                face.iter().map(|i| (i.index(vertices.len()) + 1).to_string()).collect();
            text += &format!("f {}\n", corners.join(" "));
        }
        let ours = parse_obj(text.as_bytes(), Path::new("t.obj")).unwrap();
        let options = tobj::LoadOptions { triangulate: true, ..Default::default() };
        let (models, _) = tobj::load_obj_buf(&mut text.as_bytes(), &options, |_| {
            Err(tobj::LoadError::OpenFileFailed)
        })
        .unwrap();
        let mesh = &models[0].mesh;
        prop_assert_eq!(mesh.indices.len(), ours.triangles.len() * 3);
        // tobj renumbers the vertices a model uses; corner positions must agree.
        for (k, &i) in mesh.indices.iter().enumerate() {
            let theirs = &mesh.positions[3 * i as usize..3 * i as usize + 3];
            let mine = ours.positions[ours.triangles[k / 3][k % 3] as usize].to_array();
            prop_assert_eq!(theirs, &mine[..]);
        }
    }
}

#[test]
fn large_files_split_across_threads_keep_order_and_line_numbers() {
    let mut text = String::new();
    for i in 0..40_000 {
        text += &format!("v {i} {}.5 -{i}e-3\n", i % 7);
    }
    for i in 1..39_999 {
        text += &format!("f {i} {} -1\n", i + 1);
    }
    let path = Path::new("big.obj");
    let one = voltrack_io::obj::parse_obj_threads(text.as_bytes(), path, 1).unwrap();
    for threads in [2, 3, 8] {
        let many = voltrack_io::obj::parse_obj_threads(text.as_bytes(), path, threads).unwrap();
        assert!(same_mesh(&one, &many), "{threads} threads");
    }
    assert_eq!(one.positions[12345].x, 12345.0);
    text += "f 1 2 40001\n";
    let lines = text.lines().count();
    let e = voltrack_io::obj::parse_obj_threads(text.as_bytes(), path, 4).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "big.obj:{lines}: face index 40001 refers to a vertex that does not exist (40000 vertices so far)"
        )
    );
}

#[test]
fn invalid_utf8_names_its_line_unless_an_earlier_line_fails() {
    let path = Path::new("t.obj");
    let e = parse_obj(b"v 0 0 0\n# caf\xe9\nv 1 1 1\n", path).unwrap_err();
    assert_eq!(e.to_string(), "t.obj:2: the line is not valid UTF-8");
    let e = parse_obj(b"v 0 x 0\n# caf\xe9\n", path).unwrap_err();
    assert_eq!(
        e.to_string(),
        "t.obj:1: vertex y coordinate `x` is not a number"
    );
}
