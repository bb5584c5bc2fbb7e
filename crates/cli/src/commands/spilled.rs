//! The run summary of `voltrack track` read from the spilled keyframes, a
//! frame at a time, so it costs the same memory on any length of take.

use anyhow::Result;
use voltrack::export::SpilledRun;
use voltrack::io::Calibration;

/// Sorted frame numbers kept as ranges, at most [`RANGES_SHOWN`] + 1 of them:
/// enough to print the first ones and say that more follow.
#[derive(Debug, Default)]
pub struct FrameRanges {
    ranges: Vec<(usize, usize)>,
    count: usize,
    more: bool,
}

/// Ranges printed before `...`.
const RANGES_SHOWN: usize = 24;

impl FrameRanges {
    /// Adds the next frame (frames come in increasing order).
    pub fn push(&mut self, frame: usize) {
        self.count += 1;
        let full = self.ranges.len() > RANGES_SHOWN;
        match self.ranges.last_mut() {
            Some((_, end)) if *end + 1 == frame => *end = frame,
            _ if full => self.more = true,
            _ => self.ranges.push((frame, frame)),
        }
    }

    /// Frames pushed.
    #[must_use]
    pub fn count(&self) -> usize {
        self.count
    }
}

impl std::fmt::Display for FrameRanges {
    /// `3-7, 12, 40-41`, and `, ...` past the first [`RANGES_SHOWN`] ranges.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let shown: Vec<String> = self
            .ranges
            .iter()
            .take(RANGES_SHOWN)
            .map(|&(a, b)| {
                if a == b {
                    a.to_string()
                } else {
                    format!("{a}-{b}")
                }
            })
            .collect();
        let more = if self.more || self.ranges.len() > RANGES_SHOWN {
            ", ..."
        } else {
            ""
        };
        write!(f, "{}{more}", shown.join(", "))
    }
}

/// A snap farther than this share of the tracked points' spread marks a frame as doubtful.
const DOUBT_SHARE_OF_SPREAD: f32 = 0.02;

/// What [`crate::commands::track::print_summary`] prints, from a spilled run:
/// returns the lines for stdout and emits the warnings.
pub fn summary(run: &SpilledRun, seconds: f64) -> Result<Vec<String>> {
    let frames = run.frame_count();
    let names: Vec<&str> = run.joint_names().collect();
    let mut lines = vec![format!(
        "tracked {} joints over {frames} frames in {seconds:.2} s ({:.1} frames/s)",
        names.len(),
        frames as f64 / seconds.max(1e-9)
    )];
    // The spread of the tracked points stands in for the body's size, so the
    // doubt threshold follows the sequence's units.
    let (mut lo, mut hi) = (glam::Vec3::INFINITY, glam::Vec3::NEG_INFINITY);
    run.for_each_frame(|_, samples| {
        for (k, _) in samples.iter().flat_map(|s| &s.pairs) {
            for p in k.positions {
                lo = lo.min(p);
                hi = hi.max(p);
            }
        }
    })?;
    let doubt = DOUBT_SHARE_OF_SPREAD * (hi - lo).length();
    let mut worst = vec![0.0f32; names.len()];
    let mut doubtful = vec![0usize; names.len()];
    let mut flagged: Vec<FrameRanges> = names.iter().map(|_| FrameRanges::default()).collect();
    run.for_each_frame(|_, samples| {
        for (j, sample) in samples.iter().enumerate() {
            for (k, _) in &sample.pairs {
                for d in k.snap_distances {
                    worst[j] = worst[j].max(d);
                }
                // Counted per pair and frame, as the in-memory summary does.
                doubtful[j] += usize::from(k.snap_distances.iter().any(|&d| d > doubt));
            }
            if sample.keyframe.flagged {
                flagged[j].push(sample.keyframe.frame);
            }
        }
    })?;
    for (j, name) in names.iter().enumerate() {
        lines.push(format!(
            "  {name:<16} largest snap distance {:.6}",
            worst[j]
        ));
        if doubtful[j] > 0 {
            tracing::warn!(
                "joint `{name}`: on {} of {frames} frames a prediction was more than {doubt:.4} from the surface (see snap_distance in points.csv); the trajectory is unreliable there",
                doubtful[j]
            );
        }
        if flagged[j].count() > 0 {
            tracing::warn!(
                "joint `{name}`: {} of {frames} frames flagged as unsure (flag = 1 in joints.csv): {}",
                flagged[j].count(),
                flagged[j]
            );
        }
    }
    Ok(lines)
}

/// For each joint between two tracked segment frames (a parent and a child
/// joint), the functional centre fitted over the take (SCoRE), against the
/// tracked centre and the pair midpoint: where they disagree by much, the
/// calibration's centre or the pair deserve a look. The fit needs the whole
/// take, so the poses of the fit's two joints (only) are read at a time.
pub fn functional_centres(run: &SpilledRun, calibration: &Calibration) -> Result<Vec<String>> {
    let parents = calibration.parent_indices();
    let has_child = |j: usize| parents.contains(&Some(j));
    let poses = |j: usize| -> Result<Option<Vec<(glam::Quat, glam::Vec3)>>> {
        let mut out = Some(Vec::with_capacity(run.frame_count()));
        run.for_each_frame(|_, samples| {
            let k = &samples[j].keyframe;
            match (&mut out, k.rotation) {
                (Some(v), Some(r)) => v.push((r, k.position)),
                _ => out = None,
            }
        })?;
        Ok(out)
    };
    let mut lines = Vec::new();
    for j in 0..run.joint_count() {
        let Some(p) = parents.get(j).copied().flatten() else {
            continue;
        };
        if !has_child(j) || p >= run.joint_count() {
            continue;
        }
        let (Some(pp), Some(cp)) = (poses(p)?, poses(j)?) else {
            continue;
        };
        let Some(fit) = voltrack::track::centre::functional_centre(&pp, &cp) else {
            continue;
        };
        let n = pp.len().min(cp.len());
        let (mut to_tracked, mut to_midpoint) = (0.0f64, 0.0f64);
        run.for_each_frame(|k, samples| {
            if k >= n {
                return;
            }
            let centre = fit.at(pp[k], cp[k]);
            let sample = &samples[j];
            to_tracked += f64::from(centre.distance(sample.keyframe.position));
            if let Some((pair, _)) = sample.pairs.first() {
                let mid = (pair.positions[0] + pair.positions[1]) * 0.5;
                to_midpoint += f64::from(centre.distance(mid));
            }
        })?;
        let name = run.joint_names().nth(j).unwrap_or("?");
        let undetermined = if fit.condition < voltrack::track::centre::MIN_CONDITION {
            "; a direction the motion did not determine (a hinge's axis) is kept at the tracked centre"
        } else {
            ""
        };
        lines.push(format!(
            "  {:<16} functional centre {:.4} from the tracked centre, {:.4} from the pair midpoint (mean; condition {:.1e}{undetermined})",
            name,
            to_tracked / n as f64,
            to_midpoint / n as f64,
            fit.condition
        ));
    }
    if !lines.is_empty() {
        lines.insert(
            0,
            "functional joint centres (SCoRE over the take):".to_owned(),
        );
    }
    Ok(lines)
}

#[cfg(test)]
mod tests {
    use super::FrameRanges;

    fn ranges(frames: impl IntoIterator<Item = usize>) -> String {
        let mut r = FrameRanges::default();
        for f in frames {
            r.push(f);
        }
        r.to_string()
    }

    #[test]
    fn frames_are_shown_as_ranges() {
        assert_eq!(ranges([3, 4, 5, 9, 11, 12]), "3-5, 9, 11-12");
    }

    #[test]
    fn only_the_first_ranges_are_kept() {
        let mut r = FrameRanges::default();
        for f in (0..10_000).step_by(2) {
            r.push(f);
        }
        assert_eq!(r.count(), 5000);
        assert!(r.ranges.len() <= 25);
        let text = r.to_string();
        assert!(
            text.starts_with("0, 2, 4") && text.ends_with("46, ..."),
            "{text}"
        );
    }
}
