//! Loads arbitrary bytes as a glTF/GLB character and samples a few posed frames.
#![no_main]

use std::path::Path;

use libfuzzer_sys::fuzz_target;
use voltrack_io::FrameSource;
use voltrack_io::gltf::{Character, GltfSource};

fuzz_target!(|data: &[u8]| {
    let Ok(character) = Character::from_slice(data, Path::new("fuzz.glb")) else {
        return;
    };
    let _ = character.joint_positions(&character.pose_at(0.25));
    if let Ok(mut source) = GltfSource::new(character, 30.0, Some(4)) {
        while let Some(frame) = source.next_frame() {
            if frame.is_err() {
                break;
            }
        }
    }
});
