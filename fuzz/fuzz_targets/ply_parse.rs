//! Parses arbitrary bytes as PLY (ASCII and binary): never a panic, a hang or an unbounded allocation.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    if let Ok(mesh) = voltrack_io::ply::parse_ply(data, Path::new("fuzz.ply")) {
        let n = mesh.positions.len();
        assert!(mesh.triangles.iter().flatten().all(|&i| (i as usize) < n));
    }
});
