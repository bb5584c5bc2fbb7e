//! Work a stage has done on each frame as soon as it is decoded.
//!
//! A rebuilt mesh needs a new spatial index, and building one for 65,000
//! triangles costs more than tracking the frame. Nothing in it depends on
//! the tracking, so a stage registers a [`FramePrep`]; the Load stage runs
//! it on each frame where it decodes (on its background thread, frames
//! ahead of the pipeline) and hands the result over with the frame as a
//! [`PreparedFrame`] on the mesh entity. A stage that finds nothing there
//! (no Load stage that runs preps, or a prep that declined) does the work
//! itself, so a prep changes when work is done, never what comes out.
//!
//! ```
//! use std::any::Any;
//! use voltrack_core::{ForFrame, FramePrep, FramePreps, MeshFrame, Pipeline, PreparedFrame, run_preps};
//!
//! /// Counts each frame's triangles ahead of the pipeline.
//! struct CountTriangles;
//! impl FramePrep for CountTriangles {
//!     fn prepare(&mut self, frame: &MeshFrame) -> Option<Box<dyn Any + Send + Sync>> {
//!         Some(Box::new(ForFrame::new(frame, frame.triangles.len())))
//!     }
//! }
//!
//! let mut pipeline = Pipeline::new();
//! pipeline.world_mut().resource_mut::<FramePreps>().add(CountTriangles);
//!
//! // What the Load stage does with each frame, and how a stage takes the result.
//! let frame = MeshFrame { triangles: vec![[0, 1, 2]], ..MeshFrame::default() };
//! let mut preps = pipeline.world_mut().resource_mut::<FramePreps>().take();
//! let mut prepared: PreparedFrame = run_preps(&mut preps, &frame);
//! assert_eq!(prepared.take_for::<usize>(&frame), Some(1));
//! ```

use std::any::Any;
use std::sync::{Mutex, PoisonError};

use bevy_ecs::prelude::*;

use crate::{MeshFrame, TopologyKey};

/// Work done on each decoded frame before the pipeline sees it.
///
/// `prepare` is called once per frame, in sequence order, possibly on
/// another thread than the pipeline's; it sees every frame, so it can keep
/// state (the last topology, buffers to reuse).
pub trait FramePrep: Send + 'static {
    /// The work's result for `frame`, or `None` when there is nothing to hand over.
    fn prepare(&mut self, frame: &MeshFrame) -> Option<Box<dyn Any + Send + Sync>>;
}

/// The preps stages registered, taken by the Load stage when it starts.
/// (A mutex only so that preps need not be `Sync`: they run on one thread.)
#[derive(Resource, Default)]
pub struct FramePreps(Mutex<Vec<Box<dyn FramePrep>>>);

impl FramePreps {
    /// Registers `prep`.
    pub fn add(&mut self, prep: impl FramePrep) {
        self.list().push(Box::new(prep));
    }

    /// Takes every registered prep, leaving none.
    pub fn take(&mut self) -> Vec<Box<dyn FramePrep>> {
        std::mem::take(self.list())
    }

    /// How many preps are registered.
    #[must_use]
    pub fn len(&mut self) -> usize {
        self.list().len()
    }

    /// Whether none is.
    #[must_use]
    pub fn is_empty(&mut self) -> bool {
        self.list().is_empty()
    }

    fn list(&mut self) -> &mut Vec<Box<dyn FramePrep>> {
        // Only `&mut self` reaches the list, so the lock is never contended
        // nor poisoned by another holder.
        self.0.get_mut().unwrap_or_else(PoisonError::into_inner)
    }
}

/// Runs every prep on `frame`, in order, collecting what they hand over.
pub fn run_preps(preps: &mut [Box<dyn FramePrep>], frame: &MeshFrame) -> PreparedFrame {
    PreparedFrame(preps.iter_mut().filter_map(|p| p.prepare(frame)).collect())
}

/// A prep's result for one frame, tagged with the frame and its connectivity
/// so that a stage uses it only on the frame it was made for.
#[derive(Debug)]
pub struct ForFrame<T> {
    /// The frame it was made for.
    pub frame: usize,
    /// That frame's connectivity.
    pub topology: TopologyKey,
    /// The result.
    pub value: T,
}

impl<T> ForFrame<T> {
    /// `value`, made for `frame`.
    pub fn new(frame: &MeshFrame, value: T) -> Self {
        Self {
            frame: frame.frame_index,
            topology: frame.topology,
            value,
        }
    }

    /// The value, if it was made for `mesh`.
    #[must_use]
    pub fn for_frame(self, mesh: &MeshFrame) -> Option<T> {
        (self.frame == mesh.frame_index && self.topology == mesh.topology).then_some(self.value)
    }
}

/// What the preps handed over with the mesh entity's current frame.
#[derive(Component, Default)]
pub struct PreparedFrame(pub Vec<Box<dyn Any + Send + Sync>>);

impl PreparedFrame {
    /// Takes out the first result of type `T`, if any.
    pub fn take<T: Any>(&mut self) -> Option<T> {
        let at = self.0.iter().position(|item| item.is::<T>())?;
        self.0.swap_remove(at).downcast::<T>().ok().map(|b| *b)
    }

    /// Takes out the first [`ForFrame<T>`] and its value if it was made for `mesh`.
    pub fn take_for<T: Any>(&mut self, mesh: &MeshFrame) -> Option<T> {
        self.take::<ForFrame<T>>()?.for_frame(mesh)
    }
}

impl std::fmt::Debug for PreparedFrame {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "PreparedFrame({} results)", self.0.len())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    struct Triangles;
    impl FramePrep for Triangles {
        fn prepare(&mut self, frame: &MeshFrame) -> Option<Box<dyn Any + Send + Sync>> {
            Some(Box::new(frame.triangles.len()))
        }
    }

    struct Declines;
    impl FramePrep for Declines {
        fn prepare(&mut self, _: &MeshFrame) -> Option<Box<dyn Any + Send + Sync>> {
            None
        }
    }

    #[test]
    fn results_are_taken_by_type_once() {
        let frame = MeshFrame {
            triangles: vec![[0, 1, 2]; 3],
            ..MeshFrame::default()
        };
        let mut preps: Vec<Box<dyn FramePrep>> = vec![Box::new(Declines), Box::new(Triangles)];
        let mut prepared = run_preps(&mut preps, &frame);
        assert_eq!(prepared.0.len(), 1);
        assert_eq!(prepared.take::<f32>(), None);
        assert_eq!(prepared.take::<usize>(), Some(3));
        assert_eq!(prepared.take::<usize>(), None);
    }

    #[test]
    fn a_result_tagged_for_another_frame_is_not_handed_over() {
        let frame = MeshFrame {
            frame_index: 4,
            topology: TopologyKey(2),
            ..MeshFrame::default()
        };
        let other = MeshFrame {
            frame_index: 5,
            ..frame.clone()
        };
        let mut prepared = PreparedFrame(vec![Box::new(ForFrame::new(&frame, 7u8))]);
        assert_eq!(prepared.take_for::<u8>(&other), None);
        let mut prepared = PreparedFrame(vec![Box::new(ForFrame::new(&frame, 7u8))]);
        assert_eq!(prepared.take_for::<u8>(&frame), Some(7));
    }
}
