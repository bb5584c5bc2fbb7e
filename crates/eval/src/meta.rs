//! The truth folder's `meta.json`: what was generated and the body height errors are scaled by.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::EvalError;

/// The fields of `meta.json` the scorer reads; unknown extra fields are ignored.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthMeta {
    /// Name of the character the sequence was generated from.
    pub character: String,
    /// Body height in metres; errors are also reported as a share of it.
    pub height_m: f64,
    /// Frames per second of the sequence.
    pub fps: f64,
    /// Number of frames generated.
    pub frames: usize,
    /// Names of the calibrated joints (the ones a tracker is expected to report).
    pub joints: Vec<String>,
    /// How many frames share one mesh topology (the generator's setting, kept as written).
    #[serde(default)]
    pub segment_length: Option<serde_json::Value>,
    /// Standard deviation of the vertex noise added, in millimetres.
    #[serde(default)]
    pub noise_sigma_mm: f64,
    /// Random seed of the generator.
    #[serde(default)]
    pub seed: u64,
}

impl TruthMeta {
    /// Reads and checks `meta.json`.
    pub fn read(path: &Path) -> Result<Self, EvalError> {
        let text = std::fs::read_to_string(path).map_err(|e| EvalError::io(path, e))?;
        let meta: Self = serde_json::from_str(&text).map_err(|source| EvalError::Meta {
            path: path.to_path_buf(),
            source,
        })?;
        let invalid = |what: String| EvalError::MetaInvalid {
            path: path.to_path_buf(),
            what,
        };
        if !(meta.height_m.is_finite() && meta.height_m > 0.0) {
            return Err(invalid(format!(
                "height_m is {}, expected a positive number",
                meta.height_m
            )));
        }
        if !(meta.fps.is_finite() && meta.fps > 0.0) {
            return Err(invalid(format!(
                "fps is {}, expected a positive number",
                meta.fps
            )));
        }
        if meta.joints.is_empty() {
            return Err(invalid("joints is empty".to_string()));
        }
        Ok(meta)
    }

    /// `error_mm` as a percentage of body height.
    pub fn pct_of_height(&self, error_mm: f64) -> f64 {
        error_mm / (self.height_m * 1000.0) * 100.0
    }
}
