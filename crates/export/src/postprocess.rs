//! Gap filling and low-pass filtering applied to recorded trajectories.

use glam::Vec3;

use crate::butterworth::{CutoffError, low_pass};
use crate::gap_fill::fill_gaps;
use crate::markers::rate_hz;
use crate::{JointTrajectory, SpillError, SpilledRun, Trajectories};

/// What to do to the trajectories before they are written.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct PostProcess {
    /// Zero-lag 4th-order Butterworth low-pass at this cutoff (off when `None`).
    pub cutoff_hz: Option<f64>,
    /// Replace flagged frames by a cubic spline through the trusted ones.
    pub fill_gaps: bool,
}

impl PostProcess {
    /// Whether anything is to be done.
    #[must_use]
    pub fn is_noop(&self) -> bool {
        self.cutoff_hz.is_none() && !self.fill_gaps
    }

    /// Fills gaps (first), then filters every joint centre and tracked point.
    /// Returns how many centre samples were filled.
    pub fn apply(&self, run: &mut Trajectories) -> Result<usize, CutoffError> {
        let mut filled_count = 0;
        for joint in &mut run.joints {
            filled_count += self.apply_joint(joint)?;
        }
        Ok(filled_count)
    }

    /// [`apply`](Self::apply) on a spilled run, in place, one marker (a joint
    /// centre, one point of a pair) at a time: each needs its whole series,
    /// so only one series is in memory at once.
    pub fn apply_spilled(&self, run: &mut SpilledRun) -> Result<usize, PostProcessError> {
        if self.is_noop() {
            return Ok(0);
        }
        let mut filled_count = 0;
        for j in 0..run.joint_count() {
            let pairs = run.pair_count(j);
            let markers =
                std::iter::once(None).chain((0..pairs).flat_map(|p| [Some((p, 0)), Some((p, 1))]));
            // Each marker on its own: what apply_joint does to a joint, one
            // series in memory at a time.
            for point in markers {
                let mut series = run.series(j, point)?;
                let filled = if self.fill_gaps {
                    let filled =
                        fill_series(&series.times_s, &mut series.positions, &series.flagged);
                    if point.is_none() {
                        filled_count += filled.iter().filter(|&&f| f).count();
                    }
                    Some(filled)
                } else {
                    None
                };
                if let Some(cutoff) = self.cutoff_hz {
                    filter_series(&mut series.positions, rate_hz(&series.times_s), cutoff)?;
                }
                run.replace_series(j, point, &series.positions, filled.as_deref())?;
            }
        }
        Ok(filled_count)
    }

    /// Gap filling then filtering of one joint; returns how many centre samples were filled.
    pub fn apply_joint(&self, joint: &mut JointTrajectory) -> Result<usize, CutoffError> {
        let mut filled_count = 0;
        {
            let times: Vec<f64> = joint.keyframes.iter().map(|k| k.time_s).collect();
            if self.fill_gaps {
                let bad: Vec<bool> = joint.keyframes.iter().map(|k| k.flagged).collect();
                let mut positions: Vec<Vec3> = joint.keyframes.iter().map(|k| k.position).collect();
                let filled = fill_series(&times, &mut positions, &bad);
                for (k, p) in joint.keyframes.iter_mut().zip(positions) {
                    k.position = p;
                }
                filled_count += filled.iter().filter(|&&f| f).count();
                joint.filled = filled;
                joint.pairs_filled = joint
                    .pairs
                    .iter_mut()
                    .map(|pair| {
                        let t: Vec<f64> = pair.iter().map(|k| k.time_s).collect();
                        let mut sides = vec![[false; 2]; pair.len()];
                        #[allow(clippy::needless_range_loop)] // `s` indexes three per-side arrays
                        for s in 0..2 {
                            let bad: Vec<bool> = pair.iter().map(|k| k.flagged[s]).collect();
                            let mut p: Vec<Vec3> = pair.iter().map(|k| k.positions[s]).collect();
                            let filled = fill_series(&t, &mut p, &bad);
                            for (i, k) in pair.iter_mut().enumerate() {
                                k.positions[s] = p[i];
                                sides[i][s] = filled[i];
                            }
                        }
                        sides
                    })
                    .collect();
            }
            if let Some(cutoff) = self.cutoff_hz {
                let rate = rate_hz(&times);
                let mut positions: Vec<Vec3> = joint.keyframes.iter().map(|k| k.position).collect();
                filter_series(&mut positions, rate, cutoff)?;
                for (k, p) in joint.keyframes.iter_mut().zip(positions) {
                    k.position = p;
                }
                for pair in &mut joint.pairs {
                    for s in 0..2 {
                        let mut p: Vec<Vec3> = pair.iter().map(|k| k.positions[s]).collect();
                        filter_series(&mut p, rate, cutoff)?;
                        for (k, q) in pair.iter_mut().zip(p) {
                            k.positions[s] = q;
                        }
                    }
                }
            }
        }
        Ok(filled_count)
    }
}

/// Post-processing a spilled run failed.
#[derive(Debug, thiserror::Error)]
pub enum PostProcessError {
    /// The cutoff cannot be used at the run's rate.
    #[error(transparent)]
    Cutoff(#[from] CutoffError),
    /// The spilled keyframes could not be read or written.
    #[error(transparent)]
    Spill(#[from] SpillError),
}

fn fill_series(times: &[f64], positions: &mut [Vec3], bad: &[bool]) -> Vec<bool> {
    let mut filled = vec![false; positions.len()];
    for axis in 0..3 {
        let mut y: Vec<f64> = positions.iter().map(|p| f64::from(p[axis])).collect();
        filled = fill_gaps(times, &mut y, bad);
        for (p, v) in positions.iter_mut().zip(y) {
            p[axis] = v as f32;
        }
    }
    filled
}

fn filter_series(positions: &mut [Vec3], rate: f64, cutoff: f64) -> Result<(), CutoffError> {
    for axis in 0..3 {
        let y: Vec<f64> = positions.iter().map(|p| f64::from(p[axis])).collect();
        let y = low_pass(&y, rate, cutoff)?;
        for (p, v) in positions.iter_mut().zip(y) {
            p[axis] = v as f32;
        }
    }
    Ok(())
}
