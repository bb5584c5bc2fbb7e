//! Whole files read into one buffer per thread, kept from file to file.
//!
//! A sequence reader parses hundreds of files of the same size on the same
//! few threads. Reading each into a fresh `Vec` makes the allocator hand out
//! (and the kernel zero) new pages every frame; one buffer a thread, grown to
//! the largest file so far, is read into in place.

use std::cell::RefCell;
use std::io::Read as _;
use std::path::Path;

use crate::IoError;

/// A buffer larger than this is not kept after use, so that one huge file does not pin memory.
const KEEP_BYTES: usize = 64 << 20;

thread_local! {
    static BUFFER: RefCell<Vec<u8>> = const { RefCell::new(Vec::new()) };
}

/// Reads `path` whole and passes its bytes to `parse`, in this thread's buffer.
pub(crate) fn with_file_bytes<T>(
    path: &Path,
    parse: impl FnOnce(&[u8]) -> Result<T, IoError>,
) -> Result<T, IoError> {
    let io = |source| IoError::Io {
        path: path.to_owned(),
        source,
    };
    // A nested call (not made today) gets a buffer of its own.
    let mut own = Vec::new();
    BUFFER.with(|cell| {
        let mut borrowed = cell.try_borrow_mut().ok();
        let buffer = borrowed.as_deref_mut().unwrap_or(&mut own);
        buffer.clear();
        let mut file = std::fs::File::open(path).map_err(io)?;
        if let Ok(meta) = file.metadata() {
            buffer.reserve(usize::try_from(meta.len()).unwrap_or(0));
        }
        file.read_to_end(buffer).map_err(io)?;
        let result = parse(buffer);
        if buffer.capacity() > KEEP_BYTES {
            *buffer = Vec::new();
        }
        result
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn each_read_sees_only_its_own_file() {
        let dir = tempfile::tempdir().unwrap();
        let (long, short) = (dir.path().join("long"), dir.path().join("short"));
        std::fs::write(&long, b"0123456789").unwrap();
        std::fs::write(&short, b"abc").unwrap();
        let read = |p: &Path| with_file_bytes(p, |b| Ok(b.to_vec())).unwrap();
        assert_eq!(read(&long), b"0123456789");
        assert_eq!(read(&short), b"abc");
        let e = with_file_bytes(&dir.path().join("missing"), |_| Ok(())).unwrap_err();
        assert!(e.to_string().contains("missing"), "{e}");
    }
}
