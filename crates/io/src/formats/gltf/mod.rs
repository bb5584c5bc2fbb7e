//! Skinned, animated glTF 2.0 characters: loading, animation sampling through
//! the node hierarchy, linear blend skinning, and a [`FrameSource`](crate::FrameSource).
//!
//! ```no_run
//! use voltrack_io::gltf::Character;
//!
//! let man = Character::load("CesiumMan.glb".as_ref())?;
//! let pose = man.pose_at(0.5); // seconds; the clip loops
//! let mut surface = Vec::new();
//! man.posed_positions(&pose, &mut surface);
//! let joints = man.joint_positions(&pose);
//! # Ok::<(), voltrack_io::IoError>(())
//! ```

mod animation;
mod buffers;
mod character;
mod semantics;
mod source;

pub use animation::{Channel, Clip, Curve, Interpolation, Property};
pub use character::{Character, Pose};
pub use source::GltfSource;
