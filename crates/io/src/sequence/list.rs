//! Finding the frames of a file sequence: a folder or a glob, in natural order.

use std::path::{Path, PathBuf};

use crate::IoError;

/// The files of a sequence, ordered by the number in their names
/// (`f_2.obj` before `f_10.obj`).
///
/// `input` is a folder (every file whose extension is one of `extensions`,
/// compared case-insensitively) or a pattern whose file name holds `*` or `?`
/// (`captures/take3_*.obj`); a single file is a one-frame sequence.
pub fn list_frames(input: &Path, extensions: &[&str]) -> Result<Vec<PathBuf>, IoError> {
    let no_frames = |message: String| IoError::NoFrames {
        input: input.display().to_string(),
        message,
    };
    let has_ext = |p: &Path| {
        p.extension()
            .and_then(|e| e.to_str())
            .is_some_and(|e| extensions.iter().any(|x| x.eq_ignore_ascii_case(e)))
    };
    let name = input.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let mut files = if name.contains('*') || name.contains('?') {
        let dir = match input.parent() {
            Some(d) if !d.as_os_str().is_empty() => d,
            _ => Path::new("."),
        };
        read_dir(dir)?
            .into_iter()
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| glob_match(name, n))
            })
            .collect::<Vec<_>>()
    } else if input.is_dir() {
        read_dir(input)?
            .into_iter()
            .filter(|p| has_ext(p))
            .collect()
    } else if input.is_file() {
        vec![input.to_owned()]
    } else {
        return Err(no_frames("no such file or folder".into()));
    };
    if files.is_empty() {
        return Err(no_frames(format!(
            "no {} files found",
            extensions.join("/").to_uppercase()
        )));
    }
    files.sort_by(|a, b| natural_cmp(&file_name(a), &file_name(b)));
    Ok(files)
}

/// The file names missing from a numbered sequence: when every name is the same
/// text around one run of digits (`frame_0007.obj`), the numbers between the
/// first and the last that no file has, spelt as their neighbours are.
#[must_use]
pub fn missing_frames(files: &[PathBuf]) -> Vec<String> {
    let parts: Vec<(String, String, String)> = files
        .iter()
        .filter_map(|f| {
            let name = file_name(f);
            let end = name.rfind(|c: char| c.is_ascii_digit())? + 1;
            let start = name[..end]
                .rfind(|c: char| !c.is_ascii_digit())
                .map_or(0, |i| i + 1);
            Some((
                name[..start].to_owned(),
                name[start..end].to_owned(),
                name[end..].to_owned(),
            ))
        })
        .collect();
    let Some((prefix, first, suffix)) = parts.first() else {
        return Vec::new();
    };
    if parts.len() != files.len() || parts.iter().any(|(p, _, s)| p != prefix || s != suffix) {
        return Vec::new();
    }
    let width = first.len();
    let padded = parts.iter().all(|(_, d, _)| d.len() == width);
    let mut numbers: Vec<u64> = parts
        .iter()
        .filter_map(|(_, d, _)| d.parse().ok())
        .collect();
    numbers.sort_unstable();
    let mut missing = Vec::new();
    for pair in numbers.windows(2) {
        for n in pair[0] + 1..pair[1] {
            // Enough to see the pattern; a sparse numbering would name thousands.
            if missing.len() == 100 {
                return missing;
            }
            missing.push(if padded {
                format!("{prefix}{n:0width$}{suffix}")
            } else {
                format!("{prefix}{n}{suffix}")
            });
        }
    }
    missing
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

fn read_dir(dir: &Path) -> Result<Vec<PathBuf>, IoError> {
    let io = |source| IoError::Io {
        path: dir.to_owned(),
        source,
    };
    let mut out = Vec::new();
    for entry in std::fs::read_dir(dir).map_err(io)? {
        let path = entry.map_err(io)?.path();
        if path.is_file() {
            out.push(path);
        }
    }
    Ok(out)
}

/// `*` matches any run of characters, `?` any one character.
fn glob_match(pattern: &str, name: &str) -> bool {
    let p: Vec<char> = pattern.chars().collect();
    let n: Vec<char> = name.chars().collect();
    let (mut pi, mut ni) = (0, 0);
    let mut star: Option<(usize, usize)> = None;
    while ni < n.len() {
        if pi < p.len() && (p[pi] == '?' || p[pi] == n[ni]) {
            pi += 1;
            ni += 1;
        } else if pi < p.len() && p[pi] == '*' {
            star = Some((pi, ni));
            pi += 1;
        } else if let Some((sp, sn)) = star {
            pi = sp + 1;
            ni = sn + 1;
            star = Some((sp, sn + 1));
        } else {
            return false;
        }
    }
    p[pi..].iter().all(|&c| c == '*')
}

/// Compares names so that runs of digits compare as numbers.
pub fn natural_cmp(a: &str, b: &str) -> std::cmp::Ordering {
    use std::cmp::Ordering;
    let (mut a, mut b) = (a.as_bytes(), b.as_bytes());
    loop {
        match (a.first(), b.first()) {
            (None, None) => return Ordering::Equal,
            (None, Some(_)) => return Ordering::Less,
            (Some(_), None) => return Ordering::Greater,
            (Some(x), Some(y)) if x.is_ascii_digit() && y.is_ascii_digit() => {
                let da = a.iter().take_while(|c| c.is_ascii_digit()).count();
                let db = b.iter().take_while(|c| c.is_ascii_digit()).count();
                let (na, nb) = (&a[..da], &b[..db]);
                let strip = |s: &[u8]| -> usize { s.iter().take_while(|&&c| c == b'0').count() };
                let (ta, tb) = (&na[strip(na)..], &nb[strip(nb)..]);
                let ord = ta.len().cmp(&tb.len()).then_with(|| ta.cmp(tb));
                if ord != Ordering::Equal {
                    return ord;
                }
                a = &a[da..];
                b = &b[db..];
            }
            (Some(x), Some(y)) => {
                if x != y {
                    return x.cmp(y);
                }
                a = &a[1..];
                b = &b[1..];
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn natural_order_puts_2_before_10() {
        let mut v = vec!["f_10.obj", "f_2.obj", "f_1.obj", "f_002b.obj", "g.obj"];
        v.sort_by(|a, b| natural_cmp(a, b));
        assert_eq!(v, ["f_1.obj", "f_2.obj", "f_002b.obj", "f_10.obj", "g.obj"]);
    }

    #[test]
    fn gaps_in_a_numbered_sequence_are_named() {
        let files = |names: &[&str]| names.iter().map(PathBuf::from).collect::<Vec<_>>();
        assert_eq!(
            missing_frames(&files(&["f_0001.obj", "f_0002.obj", "f_0005.obj"])),
            ["f_0003.obj", "f_0004.obj"]
        );
        assert_eq!(missing_frames(&files(&["a9.ply", "a11.ply"])), ["a10.ply"]);
        assert!(missing_frames(&files(&["f_1.obj", "f_2.obj", "f_3.obj"])).is_empty());
        // Names that are not one numbered series say nothing.
        assert!(missing_frames(&files(&["left_1.obj", "right_3.obj"])).is_empty());
        assert!(missing_frames(&files(&["scan.obj", "f_3.obj"])).is_empty());
    }

    #[test]
    fn globs() {
        assert!(glob_match("take_*.obj", "take_0001.obj"));
        assert!(!glob_match("take_*.obj", "take_0001.ply"));
        assert!(glob_match("f?.obj", "f1.obj"));
        assert!(!glob_match("f?.obj", "f12.obj"));
    }

    #[test]
    fn lists_a_folder_and_a_glob_in_natural_order() {
        let dir = tempfile::tempdir().unwrap();
        for n in ["f_10.obj", "f_2.obj", "f_1.OBJ", "notes.txt"] {
            std::fs::write(dir.path().join(n), "").unwrap();
        }
        let names = |v: Vec<PathBuf>| v.iter().map(|p| file_name(p)).collect::<Vec<_>>();
        let all = list_frames(dir.path(), &["obj"]).unwrap();
        assert_eq!(names(all), ["f_1.OBJ", "f_2.obj", "f_10.obj"]);
        let glob = list_frames(&dir.path().join("f_*.obj"), &["obj"]).unwrap();
        assert_eq!(names(glob), ["f_2.obj", "f_10.obj"]);
        let err = list_frames(&dir.path().join("nothing"), &["obj"]).unwrap_err();
        assert!(err.to_string().contains("no such file or folder"));
        let empty = tempfile::tempdir().unwrap();
        let err = list_frames(empty.path(), &["obj"]).unwrap_err();
        assert!(err.to_string().contains("no OBJ files found"), "{err}");
    }
}
