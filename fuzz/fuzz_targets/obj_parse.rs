//! Parses arbitrary bytes as OBJ, whole and cut into pieces: never a panic, and
//! the same mesh or the same error however the text is cut.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use voltrack_io::obj::{parse_obj, parse_obj_in_pieces};

fuzz_target!(|data: &[u8]| {
    let path = Path::new("fuzz.obj");
    let whole = parse_obj(data, path);
    let cut = parse_obj_in_pieces(data, path, 3);
    match (&whole, &cut) {
        (Ok(a), Ok(b)) => {
            assert_eq!(a.triangles, b.triangles);
            assert_eq!(a.positions.len(), b.positions.len());
        }
        (Err(a), Err(b)) => assert_eq!(a.to_string(), b.to_string()),
        _ => panic!("one piece and three disagree: {whole:?} vs {cut:?}"),
    }
});
