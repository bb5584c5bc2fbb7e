//! The file formats other tools read, each behind [`TrajectoryWriter`].
//!
//! | format | module | file | read by |
//! |---|---|---|---|
//! | TRC | [`trc`] | `trajectories.trc` | OpenSim (`TRCFileAdapter`), Mokka |
//! | C3D | [`c3d`] | `trajectories.c3d` | Visual3D, Vicon Nexus, ezc3d, py-c3d |
//! | BVH | [`bvh`] | `trajectories.bvh` | Blender, Maya, MotionBuilder |
//! | GLB | [`gltf`] | `trajectories.glb` | Blender, three.js, any glTF 2.0 viewer |
//! | Alembic | [`alembic`] | `trajectories.abc` | Maya, Houdini, Blender (Ogawa) |

pub mod alembic;
pub mod bvh;
pub mod c3d;
pub mod gltf;
pub mod trc;

use std::path::{Path, PathBuf};

use crate::writers::write_file;
use crate::{ExportError, ExportOptions, Trajectories};

/// A file format for the recorded trajectories.
///
/// Implementors encode; [`TrajectoryWriter::write`] writes the bytes to a
/// temporary file beside `path` and renames it, so a failure leaves nothing behind.
pub trait TrajectoryWriter {
    /// Format name, as `--export` spells it (`trc`, `c3d`, ...).
    fn name(&self) -> &'static str;
    /// File extension, without the dot.
    fn extension(&self) -> &'static str;
    /// The file's bytes; an `Err` says what cannot be encoded.
    fn encode(&self, run: &Trajectories, options: &ExportOptions) -> Result<Vec<u8>, String>;

    /// Encodes and writes `path` atomically.
    fn write(
        &self,
        run: &Trajectories,
        options: &ExportOptions,
        path: &Path,
    ) -> Result<(), ExportError> {
        let bytes = self
            .encode(run, options)
            .map_err(|message| ExportError::Encode {
                path: path.to_owned(),
                message,
            })?;
        write_file(path, &bytes)
    }
}

/// The formats `voltrack track --export` offers.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Format {
    /// `joints.csv` and `points.csv` (and `trajectories.json`, always written).
    Csv,
    /// OpenSim marker file.
    Trc,
    /// C3D point data.
    C3d,
    /// Biovision hierarchy (needs the calibration's `parent` links).
    Bvh,
    /// Binary glTF 2.0.
    Glb,
    /// Alembic (Ogawa) locators.
    Abc,
}

impl Format {
    /// Every format.
    pub const ALL: [Self; 6] = [
        Self::Csv,
        Self::Trc,
        Self::C3d,
        Self::Bvh,
        Self::Glb,
        Self::Abc,
    ];

    /// The writer of a binary or text format; `None` for CSV (see [`crate::write_all`]).
    #[must_use]
    pub fn writer(self) -> Option<Box<dyn TrajectoryWriter>> {
        match self {
            Self::Csv => None,
            Self::Trc => Some(Box::new(trc::TrcWriter)),
            Self::C3d => Some(Box::new(c3d::C3dWriter)),
            Self::Bvh => Some(Box::new(bvh::BvhWriter)),
            Self::Glb => Some(Box::new(gltf::GlbWriter)),
            Self::Abc => Some(Box::new(alembic::AlembicWriter)),
        }
    }
}

/// Writes `trajectories.<ext>` into `dir` for every format of `formats` but CSV.
pub fn write_formats(
    run: &Trajectories,
    options: &ExportOptions,
    formats: &[Format],
    dir: &Path,
) -> Result<Vec<PathBuf>, ExportError> {
    let mut written = Vec::new();
    for writer in formats.iter().filter_map(|f| f.writer()) {
        let path = dir.join(format!("trajectories.{}", writer.extension()));
        writer.write(run, options, &path)?;
        written.push(path);
    }
    Ok(written)
}
