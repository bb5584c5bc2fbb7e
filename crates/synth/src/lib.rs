//! Capture-like mesh sequences with ground truth, from rigged glTF characters
//! (the output folder is described in the crate README).
//!
//! A volumetric capture rebuilds its mesh every few frames (new vertices, new
//! connectivity) and deforms it in between; tracking methods drift across
//! those rebuilds. [`synthesize`] imitates that from a skinned, animated glTF
//! character: the sequence is split into segments, at each segment's first
//! frame the posed surface is rebuilt on a voxel grid (signed distance +
//! surface nets, voxel size searched for a triangle target), and each new
//! vertex then rides on the skinned source surface until the next rebuild.
//! Because every vertex and every calibrated point is anchored to the source
//! surface, their true positions, and the true joint centres, are known at
//! every frame.
//!
//! Two options make the sequence harder in the ways real reconstructions are:
//! [`rebuild_variation`] (each rebuild smooths its surface differently) and
//! [`contact`] (the arms posed against the body). The truth folder also holds
//! each true point snapped to each frame's mesh, the best a surface tracker can
//! do.
//!
//! [`calibrate`] finds a calibration pair across each joint, for synthetic and
//! real sequences alike.

pub mod calibrate;
pub mod contact;
mod error;
mod index;
mod joints;
pub mod pseudo_normals;
mod random;
pub mod rebuild_variation;
pub mod remesh;
mod segments;
mod sequence;

pub use error::SynthError;
pub use index::BuildIndex;
pub use joints::select_joints;
pub use random::SeededRng;
pub use segments::Segmenting;
pub use sequence::{SynthOptions, SynthSummary, output_paths, synthesize};
