//! Opening any supported sequence: the format is chosen from file extensions.

use std::path::Path;

use crate::sequence::list_frames;
use crate::{FrameSource, IoError, ObjSequence, PlySequence};

/// How to open a sequence.
#[derive(Debug, Clone, PartialEq)]
pub struct OpenOptions {
    /// Frame rate of file sequences (frame `i` is at `i / fps` seconds).
    pub fps: f64,
    /// The mesh object to read from a container holding several (Alembic, glTF);
    /// must be `None` for OBJ and PLY sequences.
    pub object: Option<String>,
    /// Frames to sample from an animated glTF (default: one loop of its animation).
    pub frames: Option<usize>,
    /// Threads that parse OBJ and PLY files (`None`: one per core); frames do not depend on it.
    pub threads: Option<usize>,
}

impl OpenOptions {
    /// Options for a sequence at `fps` frames per second, with no object chosen.
    #[must_use]
    pub fn new(fps: f64) -> Self {
        Self {
            fps,
            object: None,
            frames: None,
            threads: None,
        }
    }
}

/// The formats an input can be in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum SequenceFormat {
    /// Wavefront OBJ, one file per frame.
    Obj,
    /// Stanford PLY, one file per frame.
    Ply,
    /// Alembic archive (`.abc`).
    Alembic,
    /// glTF (`.glb`, `.gltf`).
    Gltf,
}

/// Every extension [`detect_format`] recognises.
const EXTENSIONS: [&str; 5] = ["obj", "ply", "abc", "glb", "gltf"];

impl SequenceFormat {
    /// The format a file extension (without the dot, any case) stands for.
    #[must_use]
    pub fn from_extension(extension: &str) -> Option<Self> {
        match extension.to_ascii_lowercase().as_str() {
            "obj" => Some(Self::Obj),
            "ply" => Some(Self::Ply),
            "abc" => Some(Self::Alembic),
            "glb" | "gltf" => Some(Self::Gltf),
            _ => None,
        }
    }

    /// The format's usual name, for messages.
    #[must_use]
    pub fn name(self) -> &'static str {
        match self {
            Self::Obj => "OBJ",
            Self::Ply => "PLY",
            Self::Alembic => "Alembic",
            Self::Gltf => "glTF",
        }
    }
}

fn unsupported(input: &Path, message: String) -> IoError {
    IoError::Unsupported {
        path: input.to_owned(),
        message,
    }
}

fn extension_of(path: &Path) -> Option<&str> {
    path.extension().and_then(|e| e.to_str())
}

/// The format of `input`: a file (its extension), a glob (the extension in the
/// pattern, or else those of the files it matches) or a folder (those of the
/// files in it with a known extension). Files of two formats are an error
/// naming both, as is a glob matching a file of no known format.
pub fn detect_format(input: &Path) -> Result<SequenceFormat, IoError> {
    let name = input.file_name().and_then(|n| n.to_str()).unwrap_or("");
    let is_glob = name.contains(['*', '?']);
    let literal_extension = extension_of(input).filter(|e| !e.contains(['*', '?']));
    if input.is_file() || (is_glob && literal_extension.is_some()) {
        let extension = literal_extension.unwrap_or("");
        return SequenceFormat::from_extension(extension).ok_or_else(|| {
            unsupported(
                input,
                format!(
                    "`.{extension}` is not a mesh format voltrack reads (use .obj, .ply, .abc, .glb or .gltf)"
                ),
            )
        });
    }
    let files = list_frames(input, &EXTENSIONS)?;
    let mut found: Vec<(SequenceFormat, usize)> = Vec::new();
    for file in &files {
        let Some(format) = extension_of(file).and_then(SequenceFormat::from_extension) else {
            // Only a glob lists files regardless of extension.
            return Err(unsupported(
                input,
                format!(
                    "the pattern matches {}, which is in no format voltrack reads",
                    file.display()
                ),
            ));
        };
        match found.iter_mut().find(|(f, _)| *f == format) {
            Some((_, count)) => *count += 1,
            None => found.push((format, 1)),
        }
    }
    found.sort();
    match found.as_slice() {
        [(format, _)] => Ok(*format),
        _ => {
            let listed: Vec<String> = found
                .iter()
                .map(|(f, n)| format!("{n} {} file{}", f.name(), if *n == 1 { "" } else { "s" }))
                .collect();
            Err(unsupported(
                input,
                format!(
                    "found files of several formats ({}); choose one with a pattern such as `{}`",
                    listed.join(", "),
                    input.join("*.ply").display()
                ),
            ))
        }
    }
}

/// Opens `input` (a file, folder or glob) in whichever format its extension names.
pub fn open_sequence(input: &Path, options: &OpenOptions) -> Result<Box<dyn FrameSource>, IoError> {
    let format = detect_format(input)?;
    let per_file = |source: Box<dyn FrameSource>| match &options.object {
        None => Ok(source),
        Some(object) => Err(unsupported(
            input,
            format!(
                "an object (`{object}`) can only be chosen in Alembic or glTF files, not in {} files",
                format.name()
            ),
        )),
    };
    match format {
        SequenceFormat::Obj => per_file(Box::new(
            ObjSequence::open(input, options.fps)?.with_threads(options.threads),
        )),
        SequenceFormat::Ply => per_file(Box::new(
            PlySequence::open(input, options.fps)?.with_threads(options.threads),
        )),
        // Sample times come from the archive, so `fps` is not used.
        SequenceFormat::Alembic => Ok(Box::new(crate::AlembicSource::open(
            input,
            options.object.as_deref(),
        )?)),
        // A skinned, animated character sampled at `fps` (one loop by default).
        SequenceFormat::Gltf => per_file(Box::new(crate::formats::gltf::GltfSource::open(
            input,
            options.fps,
            options.frames,
        )?)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::Vec3;

    const TRI: [Vec3; 3] = [Vec3::ZERO, Vec3::X, Vec3::Y];

    fn touch(dir: &Path, name: &str) {
        std::fs::write(dir.join(name), "").unwrap();
    }

    #[test]
    fn formats_come_from_files_folders_and_globs() {
        let dir = tempfile::tempdir().unwrap();
        let d = dir.path();
        touch(d, "a_1.PLY");
        touch(d, "a_2.ply");
        touch(d, "notes.txt");
        assert_eq!(detect_format(d).unwrap(), SequenceFormat::Ply);
        assert_eq!(
            detect_format(&d.join("a_1.PLY")).unwrap(),
            SequenceFormat::Ply
        );
        assert_eq!(detect_format(&d.join("a_*")).unwrap(), SequenceFormat::Ply);
        // The pattern's own extension decides, even before any file matches.
        assert_eq!(
            detect_format(&d.join("b_*.obj")).unwrap(),
            SequenceFormat::Obj
        );
        assert_eq!(detect_format(&d.join("x.glb")).ok(), None);
        touch(d, "x.glb");
        assert_eq!(
            detect_format(&d.join("x.glb")).unwrap(),
            SequenceFormat::Gltf
        );
        let e = detect_format(&d.join("notes.txt")).unwrap_err();
        assert!(e.to_string().contains("`.txt` is not a mesh format"), "{e}");
        let e = detect_format(&d.join("*")).unwrap_err();
        assert!(
            e.to_string().contains("notes.txt, which is in no format"),
            "{e}"
        );
    }

    #[test]
    fn a_mixed_folder_names_what_it_found() {
        let dir = tempfile::tempdir().unwrap();
        for n in ["f_1.obj", "f_2.obj", "f_1.ply"] {
            touch(dir.path(), n);
        }
        let e = detect_format(dir.path()).unwrap_err().to_string();
        assert!(
            e.contains("found files of several formats (2 OBJ files, 1 PLY file)"),
            "{e}"
        );
        let e = open_sequence(dir.path(), &OpenOptions::new(30.0))
            .err()
            .unwrap();
        assert!(e.to_string().contains("several formats"), "{e}");
    }

    #[test]
    fn opens_obj_and_ply_sequences_through_one_call() {
        let dir = tempfile::tempdir().unwrap();
        crate::write_obj(&dir.path().join("o_0.obj"), &TRI, &[[0, 1, 2]]).unwrap();
        let ply = dir.path().join("p");
        std::fs::create_dir(&ply).unwrap();
        for i in 0..2 {
            crate::write_ply(
                &ply.join(format!("p_{i}.ply")),
                &TRI,
                &[[0, 2, 1]],
                crate::PlyEncoding::default(),
            )
            .unwrap();
        }
        let mut obj = open_sequence(&dir.path().join("*.obj"), &OpenOptions::new(30.0)).unwrap();
        assert_eq!(obj.next_frame().unwrap().unwrap().triangles, [[0, 1, 2]]);
        let mut ply = open_sequence(&ply, &OpenOptions::new(10.0)).unwrap();
        assert_eq!(ply.frame_count_hint(), Some(2));
        assert!(
            ply.describe().starts_with("2 PLY files"),
            "{}",
            ply.describe()
        );
        let frames: Vec<_> = std::iter::from_fn(|| ply.next_frame()).collect();
        let last = frames.last().unwrap().as_ref().unwrap();
        assert_eq!(
            (last.triangles.as_slice(), last.time_s),
            (&[[0, 2, 1]][..], 0.1)
        );
    }

    #[test]
    fn objects_and_unconnected_formats_are_refused_clearly() {
        let dir = tempfile::tempdir().unwrap();
        crate::write_obj(&dir.path().join("o_0.obj"), &TRI, &[[0, 1, 2]]).unwrap();
        let options = OpenOptions {
            object: Some("body".into()),
            ..OpenOptions::new(30.0)
        };
        let e = open_sequence(dir.path(), &options)
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("an object (`body`) can only be chosen"), "{e}");
        touch(dir.path(), "take.abc");
        let e = open_sequence(&dir.path().join("take.abc"), &OpenOptions::new(30.0))
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("take.abc"), "{e}");
        touch(dir.path(), "scan.gltf");
        let e = open_sequence(&dir.path().join("scan.gltf"), &OpenOptions::new(30.0))
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("scan.gltf"), "{e}");
    }
}
