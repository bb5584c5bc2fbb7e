//! A local web viewer for voltrack: mesh sequences and tracking results in
//! the browser, and calibration pairs picked by clicking.
//!
//! [`Viewer::bind`] opens a sequence ([`FrameStore`]), reads the result and
//! truth folders, and listens on 127.0.0.1; [`Viewer::serve`] answers the
//! page (three.js, embedded in the binary) and its API (see [`server`]).
//!
//! ```
//! use voltrack_io::demo::DemoLimb;
//! use voltrack_view::{FrameStore, ViewerConfig, ViewerState};
//!
//! let demo = DemoLimb { frames: 3, triangles: 500, ..DemoLimb::default() };
//! let state = ViewerState::new(ViewerConfig::new(FrameStore::demo(demo)?))?;
//! let reply = state.respond("GET", "/api/frame/2", &[]);
//! let frame = voltrack_view::payload::decode_frame(&reply.body).unwrap();
//! assert_eq!(frame.positions.len(), demo.frame(2).positions.len());
//! assert_eq!(state.respond("GET", "/../Cargo.toml", &[]).status, 404);
//! # Ok::<(), voltrack_view::ViewError>(())
//! ```

mod error;
pub mod frames;
pub mod payload;
pub mod server;
pub mod suggest;
pub mod tracks;

use std::path::PathBuf;

pub use error::ViewError;
pub use frames::FrameStore;
pub use server::{Reply, StopHandle, Viewer, ViewerState};

/// What the viewer shows.
#[derive(Debug)]
pub struct ViewerConfig {
    /// The sequence.
    pub frames: FrameStore,
    /// A `voltrack track --out` folder (`joints.csv`, `points.csv`).
    pub result: Option<PathBuf>,
    /// A `voltrack synth` folder (`truth/joints.csv`, `truth/points.csv`).
    pub truth: Option<PathBuf>,
    /// The calibration file to load and save.
    pub calibration: Option<PathBuf>,
}

impl ViewerConfig {
    /// The sequence alone.
    #[must_use]
    pub fn new(frames: FrameStore) -> Self {
        Self {
            frames,
            result: None,
            truth: None,
            calibration: None,
        }
    }
}
