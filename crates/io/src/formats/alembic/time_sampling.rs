//! Time samplings: when each sample of a property happens, in seconds.

/// The `time_per_cycle` value that marks acyclic sampling (`f64::MAX / 32`).
const ACYCLIC_TIME_PER_CYCLE: f64 = f64::MAX / 32.0;
/// Times closer than this are the same time (the reference library's tolerance).
const TIME_EPSILON_S: f64 = 1e-9;

/// One record of the archive's time-sampling table.
#[derive(Debug, Clone, PartialEq)]
pub(crate) enum TimeSampling {
    /// Sample i at `start_s + i * step_s`.
    Uniform {
        /// Time of sample 0.
        start_s: f64,
        /// Time between samples.
        step_s: f64,
    },
    /// Sample i at `times_s[i % n] + (i / n) * cycle_s`.
    Cyclic {
        /// Times of the samples of the first cycle.
        times_s: Vec<f64>,
        /// Length of a cycle.
        cycle_s: f64,
    },
    /// Sample i at `times_s[i]`.
    Acyclic {
        /// Every sample's time.
        times_s: Vec<f64>,
    },
}

impl TimeSampling {
    /// Parses the whole table (root child 4). Index 0 is always present.
    pub(crate) fn parse_table(bytes: &[u8]) -> Result<Vec<Self>, String> {
        let mut out = Vec::new();
        let mut rest = bytes;
        while !rest.is_empty() {
            let index = out.len();
            let err = |what: &str| format!("time sampling {index}: {what}");
            // max_samples (u32) is informational, time_per_cycle (f64), count (u32).
            if rest.len() < 16 {
                return Err(err("the record is truncated"));
            }
            let cycle_s = f64::from_le_bytes(take8(&rest[4..12]));
            let n = u32::from_le_bytes([rest[12], rest[13], rest[14], rest[15]]) as usize;
            rest = &rest[16..];
            let need = n
                .checked_mul(8)
                .filter(|&b| b <= rest.len())
                .ok_or_else(|| {
                    err(&format!(
                        "{n} stored times do not fit in the {} bytes left",
                        rest.len()
                    ))
                })?;
            if n == 0 {
                return Err(err("it stores no times"));
            }
            let times_s: Vec<f64> = rest[..need]
                .chunks_exact(8)
                .map(|c| f64::from_le_bytes(take8(c)))
                .collect();
            rest = &rest[need..];
            if times_s.iter().any(|t| !t.is_finite()) {
                return Err(err("a stored time is not finite"));
            }
            if times_s.windows(2).any(|w| w[1] < w[0]) {
                return Err(err("the stored times decrease"));
            }
            let sampling = if cycle_s == ACYCLIC_TIME_PER_CYCLE {
                Self::Acyclic { times_s }
            } else {
                if !(cycle_s.is_finite() && cycle_s > 0.0) {
                    return Err(err(&format!("time per cycle {cycle_s} is not positive")));
                }
                if times_s.len() == 1 {
                    Self::Uniform {
                        start_s: times_s[0],
                        step_s: cycle_s,
                    }
                } else {
                    Self::Cyclic { times_s, cycle_s }
                }
            };
            out.push(sampling);
        }
        if out.is_empty() {
            // Files always store the identity sampling; tolerate its absence.
            out.push(Self::Uniform {
                start_s: 0.0,
                step_s: 1.0,
            });
        }
        Ok(out)
    }

    /// Time of sample `i`, or `None` when an acyclic sampling stores too few times.
    pub(crate) fn sample_time_s(&self, i: u64) -> Option<f64> {
        match self {
            Self::Uniform { start_s, step_s } => Some(start_s + i as f64 * step_s),
            Self::Cyclic { times_s, cycle_s } => {
                let n = times_s.len() as u64;
                let within = times_s.get(usize::try_from(i % n).ok()?)?;
                Some(within + (i / n) as f64 * cycle_s)
            }
            Self::Acyclic { times_s } => times_s.get(usize::try_from(i).ok()?).copied(),
        }
    }

    /// The index among `count` samples whose time is nearest to `time_s` (the earlier
    /// one on a tie), as the reference library's default sample selection does.
    pub(crate) fn near_index(&self, time_s: f64, count: u64) -> u64 {
        if count <= 1 {
            return 0;
        }
        let time = |i: u64| self.sample_time_s(i).unwrap_or(f64::INFINITY);
        // Sample times never decrease, so search for the first sample after `time_s`.
        let (mut lo, mut hi) = (0u64, count);
        while lo < hi {
            let mid = lo + (hi - lo) / 2;
            if time(mid) <= time_s + TIME_EPSILON_S {
                lo = mid + 1;
            } else {
                hi = mid;
            }
        }
        // `lo` is the ceiling, `lo - 1` the floor.
        if lo == 0 {
            return 0;
        }
        let floor = lo - 1;
        if lo >= count {
            return floor;
        }
        if (time_s - time(floor)).abs() <= (time(lo) - time_s).abs() {
            floor
        } else {
            lo
        }
    }
}

fn take8(c: &[u8]) -> [u8; 8] {
    let mut w = [0u8; 8];
    w.copy_from_slice(&c[..8]);
    w
}

#[cfg(test)]
mod tests {
    use super::*;

    fn record(tpc: f64, times: &[f64]) -> Vec<u8> {
        let mut v = 7u32.to_le_bytes().to_vec();
        v.extend_from_slice(&tpc.to_le_bytes());
        v.extend_from_slice(&(times.len() as u32).to_le_bytes());
        for t in times {
            v.extend_from_slice(&t.to_le_bytes());
        }
        v
    }

    #[test]
    fn classifies_and_times_samples() {
        let mut table = record(1.0, &[0.0]);
        table.extend(record(0.5, &[2.0]));
        table.extend(record(1.0, &[0.0, 0.25]));
        table.extend(record(ACYCLIC_TIME_PER_CYCLE, &[0.0, 0.1, 0.7]));
        let ts = TimeSampling::parse_table(&table).unwrap();
        assert_eq!(ts.len(), 4);
        assert_eq!(ts[1].sample_time_s(3), Some(3.5));
        assert_eq!(ts[2].sample_time_s(3), Some(1.25));
        assert_eq!(ts[3].sample_time_s(2), Some(0.7));
        assert_eq!(ts[3].sample_time_s(3), None);
        assert_eq!(ts[3].near_index(0.5, 3), 2);
        assert_eq!(ts[3].near_index(0.3, 3), 1);
        assert_eq!(ts[1].near_index(-4.0, 10), 0);
        assert_eq!(ts[1].near_index(40.0, 10), 9);
        assert_eq!(ts[2].near_index(1.25, 10), 3);
    }

    #[test]
    fn rejects_truncated_and_oversized_records() {
        let mut r = record(1.0, &[0.0]);
        r.truncate(20);
        assert!(TimeSampling::parse_table(&r).is_err());
        let mut r = record(1.0, &[0.0]);
        r[12..16].copy_from_slice(&u32::MAX.to_le_bytes());
        assert!(TimeSampling::parse_table(&r).is_err());
        assert!(TimeSampling::parse_table(&record(-1.0, &[0.0])).is_err());
    }
}
