//! Opens arbitrary bytes as an Alembic archive and decodes every frame of every mesh.
#![no_main]

use libfuzzer_sys::fuzz_target;
use voltrack_io::{AlembicArchive, AlembicSource, FrameSource};

/// Crafted sample counts can be huge with little data behind them; frames past this
/// add nothing the first ones did not exercise.
const MAX_FRAMES: usize = 64;

fuzz_target!(|data: &[u8]| {
    let mut targets = vec![None];
    if let Ok(archive) = AlembicArchive::from_bytes(data.to_vec(), "fuzz.abc") {
        if let Ok(meshes) = archive.list_meshes() {
            targets.extend(meshes.into_iter().map(|m| Some(m.path)));
        }
    }
    for target in targets {
        if let Ok(mut source) =
            AlembicSource::from_bytes(data.to_vec(), "fuzz.abc", target.as_deref())
        {
            for _ in 0..MAX_FRAMES {
                if source.next_frame().is_none() {
                    break;
                }
            }
        }
    }
});
