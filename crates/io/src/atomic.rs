//! Writing files so that a failed run never leaves a half-written one.

use std::io::Write as _;
use std::path::Path;

use crate::IoError;

/// Writes `bytes` to a temporary file beside `path`, then renames it over `path`.
pub fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), IoError> {
    write_atomically_with(path, |file| file.write_all(bytes))
}

/// [`write_atomically`] with the temporary file filled by `write`: if it or the
/// rename fails (a full disk), the temporary file is removed and `path` is untouched.
fn write_atomically_with(
    path: &Path,
    write: impl FnOnce(&mut std::fs::File) -> std::io::Result<()>,
) -> Result<(), IoError> {
    let io = |source| IoError::Io {
        path: path.to_owned(),
        source,
    };
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.{}.tmp", std::process::id()));
    let result = std::fs::File::create(&tmp)
        .and_then(|mut f| {
            write(&mut f)?;
            f.sync_all()
        })
        .and_then(|()| std::fs::rename(&tmp, path));
    if result.is_err() {
        let _ = std::fs::remove_file(&tmp);
    }
    result.map_err(io)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_disk_that_fills_up_mid_write_leaves_nothing_behind() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("joints.csv");
        std::fs::write(&path, "the previous run\n").unwrap();
        // Half the bytes land, then the disk is full (ENOSPC), as `/dev/full` reports it.
        let e = write_atomically_with(&path, |f| {
            f.write_all(b"frame,time")?;
            Err(std::io::Error::from_raw_os_error(28))
        })
        .unwrap_err();
        let message = e.to_string();
        assert!(
            message.starts_with(&path.display().to_string()),
            "{message}"
        );
        assert!(message.contains("No space left on device"), "{message}");
        assert_eq!(
            std::fs::read_to_string(&path).unwrap(),
            "the previous run\n"
        );
        let left: Vec<_> = std::fs::read_dir(dir.path()).unwrap().collect();
        assert_eq!(left.len(), 1, "the temporary file was not removed");
    }

    #[test]
    fn the_real_full_device_fails_the_write_with_its_error() {
        // Writes to /dev/full fail with ENOSPC on Linux: the writer's real error comes through.
        let full = Path::new("/dev/full");
        if !full.exists() {
            eprintln!("SKIPPED: /dev/full does not exist on this system");
            return;
        }
        let mut device = std::fs::OpenOptions::new().write(true).open(full).unwrap();
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("points.csv");
        let e = write_atomically_with(&target, |_| {
            device.write_all(&[0; 4096])?;
            device.flush()
        })
        .unwrap_err();
        assert!(e.to_string().contains("No space left on device"), "{e}");
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
    }
}
