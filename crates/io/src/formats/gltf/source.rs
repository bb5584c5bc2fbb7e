//! A glTF character as a frame source: its posed surface sampled at a frame rate.

use std::path::Path;

use glam::Vec3;
use voltrack_core::{MeshFrame, TopologyKey};

use super::Character;
use crate::{FrameSource, IoError, validate_frame};

/// Frames of a glTF character sampled at `fps`: frame `i` is the pose at
/// `i / fps` seconds, the animation looping. A file without an animation
/// repeats its static mesh. The triangles never change, so every frame has
/// the same [`TopologyKey`].
#[derive(Debug)]
pub struct GltfSource {
    character: Character,
    fps: f64,
    frames: usize,
    next: usize,
    positions: Vec<Vec3>,
    failed: bool,
}

impl GltfSource {
    /// Opens `path`. `frames` defaults to one loop of the animation
    /// (rounded up, at least one frame); a file without an animation needs it.
    pub fn open(path: &Path, fps: f64, frames: Option<usize>) -> Result<Self, IoError> {
        Self::new(Character::load(path)?, fps, frames)
    }

    /// A source over an already loaded character; see [`GltfSource::open`].
    pub fn new(character: Character, fps: f64, frames: Option<usize>) -> Result<Self, IoError> {
        let input = character.path().display().to_string();
        if !(fps.is_finite() && fps > 0.0) {
            return Err(IoError::NoFrames {
                input,
                message: format!("the frame rate must be positive, not {fps}"),
            });
        }
        let frames = match (frames, character.clip()) {
            (Some(n), _) => n,
            (None, Some(clip)) => ((f64::from(clip.duration_s()) * fps).ceil() as usize).max(1),
            (None, None) => {
                character.require_animation()?;
                0
            }
        };
        if frames == 0 {
            return Err(IoError::NoFrames {
                input,
                message: "zero frames were asked for".into(),
            });
        }
        Ok(Self {
            character,
            fps,
            frames,
            next: 0,
            positions: Vec::new(),
            failed: false,
        })
    }

    /// The character being sampled.
    #[must_use]
    pub fn character(&self) -> &Character {
        &self.character
    }
}

impl FrameSource for GltfSource {
    fn next_frame(&mut self) -> Option<Result<MeshFrame, IoError>> {
        if self.failed || self.next >= self.frames {
            return None;
        }
        let index = self.next;
        self.next += 1;
        let time_s = index as f64 / self.fps;
        let pose = self.character.pose_at(time_s);
        self.character.posed_positions(&pose, &mut self.positions);
        let frame = MeshFrame {
            positions: self.positions.clone(),
            triangles: self.character.triangles().to_vec(),
            topology: TopologyKey(0),
            frame_index: index,
            time_s,
            origin: format!("{}@{time_s:.4}s", self.character.path().display()),
        };
        let result = validate_frame(&frame).map(|()| frame);
        self.failed = result.is_err();
        Some(result)
    }

    fn frame_count_hint(&self) -> Option<usize> {
        Some(self.frames)
    }

    fn describe(&self) -> String {
        format!(
            "{} frames of {} at {} fps",
            self.frames,
            self.character.path().display(),
            self.fps
        )
    }
}
