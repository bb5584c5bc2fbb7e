//! Parses arbitrary text as a calibration file and checks it: never a panic or a hang.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use voltrack_io::Calibration;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Ok(calibration) = Calibration::parse(text, Path::new("fuzz.ron")) {
        let _ = calibration.check();
        let _ = calibration.parent_indices();
        // What it writes, it reads back.
        let again = Calibration::parse(&calibration.to_ron_string(), Path::new("again.ron"));
        assert!(again.is_ok(), "{again:?}");
    }
});
