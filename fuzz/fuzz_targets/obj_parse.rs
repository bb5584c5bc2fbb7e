//! Parses arbitrary bytes as OBJ, whole and cut into pieces, and with the
//! line-by-line reader it replaced (`str::parse` per field): never a panic,
//! and the same mesh (every coordinate bit for bit) or the same error.
#![no_main]

#[path = "../../crates/io/tests/support/obj_reference.rs"]
mod obj_reference;

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use voltrack_io::obj::{parse_obj, parse_obj_in_pieces};

fuzz_target!(|data: &[u8]| {
    let path = Path::new("fuzz.obj");
    let whole = parse_obj(data, path);
    let cut = parse_obj_in_pieces(data, path, 3);
    let reference = obj_reference::parse_obj_line_by_line(data, path);
    for (name, other) in [("three pieces", &cut), ("the line-by-line reader", &reference)] {
        match (&whole, other) {
            (Ok(a), Ok(b)) => assert!(obj_reference::same_mesh(a, b), "one piece and {name} disagree"),
            (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
            _ => panic!("one piece and {name} disagree: {whole:?} vs {other:?}"),
        }
    }
});
