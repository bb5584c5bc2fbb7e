//! Frames by index, decoded on demand, with a small cache.
//!
//! [`FrameSource`] reads a sequence front to back; a viewer jumps around. Each
//! format gets the cheapest random access it allows: a file sequence reads
//! the one file, an Alembic archive decodes the one sample, the demo arm
//! generates the one frame, and any other source (glTF) is reopened and
//! skipped forward when the wanted frame is behind it. Only the last few
//! frames are kept, so memory does not grow with the length of the take.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::sync::Arc;

use voltrack_core::{MeshFrame, TopologyKey};
use voltrack_io::demo::DemoLimb;
use voltrack_io::sequence::list_frames;
use voltrack_io::{
    AlembicSource, FrameSource, IoError, OpenOptions, SequenceFormat, detect_format, open_sequence,
    read_obj, read_ply, validate_frame,
};

use crate::ViewError;

/// Frames kept decoded by default: enough for scrubbing back and forth and
/// for the page's read-ahead, small next to a take.
pub const DEFAULT_CACHE_FRAMES: usize = 8;

type Geometry = (Vec<glam::Vec3>, Vec<[u32; 3]>);

/// How frame `i` is produced.
enum Access {
    /// One file per frame, read on its own.
    Files {
        files: Vec<PathBuf>,
        fps: f64,
        read: fn(&Path) -> Result<Geometry, IoError>,
    },
    /// An Alembic archive, which decodes any sample directly.
    Alembic(Box<AlembicSource>),
    /// The built-in arm, generated directly.
    Demo(DemoLimb),
    /// Any other source: read forward, reopened to go back.
    Forward {
        input: PathBuf,
        options: OpenOptions,
        /// The open source and the index of the frame it returns next.
        open: Option<(Box<dyn FrameSource>, usize)>,
    },
}

fn read_obj_geometry(path: &Path) -> Result<Geometry, IoError> {
    read_obj(path).map(|m| (m.positions, m.triangles))
}

fn read_ply_geometry(path: &Path) -> Result<Geometry, IoError> {
    read_ply(path).map(|m| (m.positions, m.triangles))
}

/// A sequence that hands out any frame by index.
pub struct FrameStore {
    access: Access,
    frame_count: usize,
    description: String,
    cache: VecDeque<Arc<MeshFrame>>,
    cache_frames: usize,
}

impl std::fmt::Debug for FrameStore {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FrameStore")
            .field("frame_count", &self.frame_count)
            .field("description", &self.description)
            .field("cached", &self.cache.len())
            .finish_non_exhaustive()
    }
}

impl FrameStore {
    /// Opens `input` (anything `voltrack track` reads) for access by index.
    pub fn open(input: &Path, options: &OpenOptions) -> Result<Self, ViewError> {
        let format = detect_format(input)?;
        let per_file = |extension: &str, read| -> Result<Access, ViewError> {
            if options.object.is_some() {
                // The io crate words this refusal; reuse it.
                open_sequence(input, options)?;
            }
            if !(options.fps.is_finite() && options.fps > 0.0) {
                return Err(ViewError::Options(format!(
                    "the frame rate must be positive, not {}",
                    options.fps
                )));
            }
            Ok(Access::Files {
                files: list_frames(input, &[extension])?,
                fps: options.fps,
                read,
            })
        };
        let access = match format {
            SequenceFormat::Obj => per_file("obj", read_obj_geometry as _)?,
            SequenceFormat::Ply => per_file("ply", read_ply_geometry as _)?,
            SequenceFormat::Alembic => Access::Alembic(Box::new(AlembicSource::open(
                input,
                options.object.as_deref(),
            )?)),
            SequenceFormat::Gltf => Access::Forward {
                input: input.to_owned(),
                options: options.clone(),
                open: None,
            },
        };
        Self::new(access, || open_sequence(input, options))
    }

    /// The built-in demo arm.
    pub fn demo(limb: DemoLimb) -> Result<Self, ViewError> {
        Self::new(Access::Demo(limb), || Ok(Box::new(limb.source())))
    }

    fn new(
        access: Access,
        open: impl Fn() -> Result<Box<dyn FrameSource>, IoError>,
    ) -> Result<Self, ViewError> {
        let source = open()?;
        let description = source.describe();
        let frame_count = match &access {
            Access::Files { files, .. } => files.len(),
            Access::Alembic(source) => usize::try_from(source.frame_count()).unwrap_or(usize::MAX),
            Access::Demo(limb) => limb.frames,
            Access::Forward { .. } => match source.frame_count_hint() {
                Some(n) => n,
                // Counted once up front; each frame is dropped as soon as it is read.
                None => {
                    let mut source = source;
                    let mut n = 0;
                    while let Some(frame) = source.next_frame() {
                        frame?;
                        n += 1;
                    }
                    n
                }
            },
        };
        if frame_count == 0 {
            return Err(ViewError::Options(format!("{description} has no frames")));
        }
        Ok(Self {
            access,
            frame_count,
            description,
            cache: VecDeque::new(),
            cache_frames: DEFAULT_CACHE_FRAMES,
        })
    }

    /// Keeps at most `frames` (at least 1) decoded frames.
    #[must_use]
    pub fn with_cache_frames(mut self, frames: usize) -> Self {
        self.cache_frames = frames.max(1);
        self
    }

    /// Number of frames.
    #[must_use]
    pub fn frame_count(&self) -> usize {
        self.frame_count
    }

    /// What the sequence is, for the page and logs.
    #[must_use]
    pub fn describe(&self) -> &str {
        &self.description
    }

    /// Number of frames decoded and kept right now.
    #[must_use]
    pub fn cached_frames(&self) -> usize {
        self.cache.len()
    }

    /// Frame `index`, decoded now or taken from the cache.
    pub fn frame(&mut self, index: usize) -> Result<Arc<MeshFrame>, ViewError> {
        if index >= self.frame_count {
            return Err(ViewError::NoSuchFrame {
                frame: index,
                frame_count: self.frame_count,
            });
        }
        if let Some(at) = self.cache.iter().position(|f| f.frame_index == index) {
            let frame = self.cache.remove(at).expect("position is in range");
            self.cache.push_front(frame.clone());
            return Ok(frame);
        }
        let frame = Arc::new(self.decode(index)?);
        self.cache.push_front(frame.clone());
        self.cache.truncate(self.cache_frames);
        Ok(frame)
    }

    fn decode(&mut self, index: usize) -> Result<MeshFrame, ViewError> {
        let frame = match &mut self.access {
            Access::Files { files, fps, read } => {
                let path = &files[index];
                let (positions, triangles) = read(path)?;
                MeshFrame {
                    positions,
                    triangles,
                    // Keys are only comparable along one read; a viewer compares meshes instead.
                    topology: TopologyKey(index as u64),
                    frame_index: index,
                    time_s: index as f64 / *fps,
                    origin: path.display().to_string(),
                }
            }
            Access::Alembic(source) => source.read_frame(index as u64)?,
            Access::Demo(limb) => limb.frame(index),
            Access::Forward {
                input,
                options,
                open,
            } => {
                if open.as_ref().is_none_or(|(_, next)| *next > index) {
                    *open = Some((open_sequence(input, options)?, 0));
                }
                let (source, next) = open.as_mut().expect("opened above");
                loop {
                    let Some(frame) = source.next_frame() else {
                        return Err(ViewError::NoSuchFrame {
                            frame: index,
                            frame_count: *next,
                        });
                    };
                    *next += 1;
                    let frame = frame?;
                    if *next > index {
                        break frame;
                    }
                }
            }
        };
        validate_frame(&frame)?;
        Ok(frame)
    }

    /// Whether frames 0 and 1 have the same vertex count and triangles (then
    /// `frame1` calibration entries are not used).
    pub fn frame1_shares_topology(&mut self) -> Result<bool, ViewError> {
        if self.frame_count < 2 {
            return Ok(true);
        }
        let first = self.frame(0)?;
        let second = self.frame(1)?;
        Ok(first.positions.len() == second.positions.len() && first.triangles == second.triangles)
    }
}
