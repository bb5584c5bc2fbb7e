//! The marker table that TRC, C3D, glTF and Alembic share: a marker per joint
//! centre (named as the joint) and per tracked point (`<joint>_a`, `<joint>_b`;
//! `<joint>_a1`, `<joint>_b1`, ... for further pairs).

use glam::Vec3;

use crate::Trajectories;

/// One marker's samples.
#[derive(Debug, Clone, PartialEq)]
pub struct Marker {
    /// Label.
    pub name: String,
    /// Position at every frame, in the trajectories' units (metres), Y up.
    pub positions: Vec<Vec3>,
    /// Tracking confidence at every frame, 0..1.
    pub confidences: Vec<f32>,
    /// Frames the tracker flagged as unreliable.
    pub flagged: Vec<bool>,
    /// Frames filled in by gap filling.
    pub filled: Vec<bool>,
}

impl Marker {
    /// Whether frame `i` is a measured, trusted sample (not flagged, not filled).
    #[must_use]
    pub fn is_valid(&self, i: usize) -> bool {
        !self.flagged[i] && !self.filled[i]
    }
}

/// Every marker over the frames all joints share.
#[derive(Debug, Clone, PartialEq)]
pub struct MarkerTable {
    /// Sample times, seconds.
    pub times_s: Vec<f64>,
    /// Frame indices.
    pub frames: Vec<usize>,
    /// The markers: per joint, its centre then its pairs' points.
    pub markers: Vec<Marker>,
}

impl MarkerTable {
    /// The markers of `run`, cut to the frames every joint has.
    #[must_use]
    pub fn new(run: &Trajectories) -> Self {
        let n = run.common_frame_count();
        let first = run.joints.first();
        let times_s = first
            .map(|j| j.keyframes[..n].iter().map(|k| k.time_s).collect())
            .unwrap_or_default();
        let frames = first
            .map(|j| j.keyframes[..n].iter().map(|k| k.frame).collect())
            .unwrap_or_default();
        let mut markers = Vec::new();
        for joint in &run.joints {
            let keys = &joint.keyframes[..n];
            markers.push(Marker {
                name: joint.name.clone(),
                positions: keys.iter().map(|k| k.position).collect(),
                confidences: keys.iter().map(|k| k.confidence).collect(),
                flagged: keys.iter().map(|k| k.flagged).collect(),
                filled: (0..n).map(|i| joint.is_filled(i)).collect(),
            });
            for (p, pair) in joint.pairs.iter().enumerate() {
                for (s, side) in ["a", "b"].iter().enumerate() {
                    let suffix = if p == 0 { String::new() } else { p.to_string() };
                    let keys = &pair[..n.min(pair.len())];
                    markers.push(Marker {
                        name: format!("{}_{side}{suffix}", joint.name),
                        positions: keys.iter().map(|k| k.positions[s]).collect(),
                        confidences: keys.iter().map(|k| k.confidences[s]).collect(),
                        flagged: keys.iter().map(|k| k.flagged[s]).collect(),
                        filled: (0..keys.len())
                            .map(|i| joint.is_pair_filled(p, i, s))
                            .collect(),
                    });
                }
            }
        }
        // A pair shorter than its joint would misalign the table: keep full markers only.
        markers.retain(|m| m.positions.len() == n);
        Self {
            times_s,
            frames,
            markers,
        }
    }

    /// Number of frames.
    #[must_use]
    pub fn frame_count(&self) -> usize {
        self.times_s.len()
    }

    /// Sampling rate in Hz from the median frame interval (30 Hz for a single frame).
    #[must_use]
    pub fn rate_hz(&self) -> f64 {
        rate_hz(&self.times_s)
    }
}

/// Sampling rate in Hz from the median interval of `times_s` (30 Hz if undefined).
#[must_use]
pub fn rate_hz(times_s: &[f64]) -> f64 {
    let mut dts: Vec<f64> = times_s.windows(2).map(|w| w[1] - w[0]).collect();
    dts.retain(|d| d.is_finite() && *d > 0.0);
    if dts.is_empty() {
        return 30.0;
    }
    dts.sort_by(f64::total_cmp);
    // Frame times are i / fps in floating point: round off the last bits (30.000000000000007).
    let rate = 1.0 / dts[dts.len() / 2];
    (rate * 1e6).round() / 1e6
}
