//! Keyframes spilled to a file as they are recorded, so a take of any length
//! tracks in the same memory.
//!
//! With a [`KeyframeSpill`] resource in the world, the Keyframe stage writes
//! each frame to it as one fixed-size binary block instead of growing the
//! [`Keyframes`](voltrack_core::Keyframes) vectors. [`KeyframeSpill::finish`]
//! gives a [`SpilledRun`], which the writers stream from frame by frame
//! ([`crate::write_all_spilled`]) or, where a whole series is needed, one
//! joint at a time ([`SpilledRun::joint`]).
//!
//! A block, little-endian: the frame index (`u64`) and time (`f64`); per
//! joint, in calibration order, its centre (3 × `f32`), confidence (`f32`),
//! flag, filled and has-rotation bytes and the rotation (4 × `f32`); then per
//! pair, joint by joint, both points (6 × `f32`), snap distances and
//! confidences (2 × 2 × `f32`), flags and filled bytes (2 × 2 bytes). Every
//! value is kept bit for bit, so outputs are the same as from memory.
//!
//! ```
//! use voltrack_export::KeyframeSpill;
//!
//! let spill = KeyframeSpill::new(tempfile::tempfile()?, "a temporary file");
//! // ... insert it into the pipeline's world, run, then take it back out:
//! let run = spill.finish()?;
//! assert_eq!(run.frame_count(), 0);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```

use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Seek, SeekFrom, Write};

use bevy_ecs::prelude::*;
use glam::{Quat, Vec3};
use voltrack_core::{JointKeyframe, JointLocator, PairKeyframe, PairOf, PointPair};

use crate::{JointTrajectory, Trajectories};

/// The spill file could not be written or read back.
#[derive(Debug, thiserror::Error)]
pub enum SpillError {
    /// Writing or reading the file failed.
    #[error("cannot {action} the keyframe file ({place}): {source}")]
    Io {
        /// `write` or `read`.
        action: &'static str,
        /// Where the file is, for the message.
        place: String,
        /// What the OS said.
        source: std::io::Error,
    },
    /// The joints or pairs changed during the run, so the blocks would not line up.
    #[error(
        "the joints or pairs changed on frame {frame}: a spilled run needs the same ones every frame"
    )]
    LayoutChanged {
        /// The frame.
        frame: usize,
    },
}

const FRAME_HEADER_BYTES: usize = 16;
const JOINT_BYTES: usize = 12 + 4 + 3 + 16;
const PAIR_BYTES: usize = 24 + 8 + 8 + 4;

/// Which joints and pairs a block holds, fixed on the first frame.
#[derive(Debug, Clone)]
struct Layout {
    /// Joint entities in calibration order, with their names.
    joints: Vec<(Entity, String)>,
    /// Pair entities, grouped by joint in joint order (entity order within a joint).
    pairs: Vec<Vec<Entity>>,
}

impl Layout {
    fn block_bytes(&self) -> usize {
        FRAME_HEADER_BYTES
            + self.joints.len() * JOINT_BYTES
            + self.pairs.iter().map(Vec::len).sum::<usize>() * PAIR_BYTES
    }
}

/// Where the Keyframe stage writes its frames when present (see the module docs).
#[derive(Resource)]
pub struct KeyframeSpill {
    out: BufWriter<File>,
    place: String,
    layout: Option<Layout>,
    frames: usize,
    block: Vec<u8>,
}

impl KeyframeSpill {
    /// A spill into `file` (empty, readable and writable: `tempfile::tempfile_in`
    /// gives one that disappears when closed); `place` names it in messages.
    #[must_use]
    pub fn new(file: File, place: impl Into<String>) -> Self {
        Self {
            out: BufWriter::with_capacity(1 << 16, file),
            place: place.into(),
            layout: None,
            frames: 0,
            block: Vec::new(),
        }
    }

    fn io(&self, action: &'static str) -> impl FnOnce(std::io::Error) -> SpillError + '_ {
        move |source| SpillError::Io {
            action,
            place: self.place.clone(),
            source,
        }
    }

    /// Appends one frame.
    pub(crate) fn record(
        &mut self,
        frame: usize,
        time_s: f64,
        joints: &Query<(Entity, &JointLocator)>,
        pairs: &Query<(Entity, &PointPair, &PairOf)>,
    ) -> Result<(), SpillError> {
        let layout = match self.layout.take() {
            Some(layout) => layout,
            None => layout_of(joints, pairs),
        };
        let count_pairs: usize = layout.pairs.iter().map(Vec::len).sum();
        if joints.iter().len() != layout.joints.len() || pairs.iter().len() != count_pairs {
            return Err(SpillError::LayoutChanged { frame });
        }
        let mut block = std::mem::take(&mut self.block);
        block.clear();
        block.extend_from_slice(&(frame as u64).to_le_bytes());
        block.extend_from_slice(&time_s.to_le_bytes());
        for &(entity, _) in &layout.joints {
            let (_, joint) = joints
                .get(entity)
                .map_err(|_| SpillError::LayoutChanged { frame })?;
            put_joint(
                &mut block,
                &JointKeyframe {
                    frame,
                    time_s,
                    position: joint.position,
                    confidence: joint.confidence,
                    flagged: joint.flagged,
                    rotation: joint.rotation,
                },
                false,
            );
        }
        for &entity in layout.pairs.iter().flatten() {
            let (_, pair, _) = pairs
                .get(entity)
                .map_err(|_| SpillError::LayoutChanged { frame })?;
            put_pair(
                &mut block,
                &PairKeyframe {
                    frame,
                    time_s,
                    positions: [pair.a.reported_position(), pair.b.reported_position()],
                    snap_distances: [pair.a.snap_distance, pair.b.snap_distance],
                    confidences: [pair.a.reported_confidence(), pair.b.reported_confidence()],
                    flagged: [pair.a.flagged, pair.b.flagged],
                },
                [false; 2],
            );
        }
        let written = self.out.write_all(&block);
        self.block = block;
        self.layout = Some(layout);
        written.map_err(self.io("write"))?;
        self.frames += 1;
        Ok(())
    }

    /// Flushes the file and opens it for reading.
    pub fn finish(self) -> Result<SpilledRun, SpillError> {
        let Self {
            out,
            place,
            layout,
            frames,
            ..
        } = self;
        let io = |source| SpillError::Io {
            action: "write",
            place: place.clone(),
            source,
        };
        let file = out.into_inner().map_err(|e| io(e.into_error()))?;
        let layout = layout.unwrap_or(Layout {
            joints: Vec::new(),
            pairs: Vec::new(),
        });
        Ok(SpilledRun {
            file,
            place,
            frames,
            block_bytes: layout.block_bytes(),
            layout,
        })
    }
}

/// Joints in calibration order, pairs by entity, as [`Trajectories::from_world`] orders them.
fn layout_of(
    joints: &Query<(Entity, &JointLocator)>,
    pairs: &Query<(Entity, &PointPair, &PairOf)>,
) -> Layout {
    let mut ordered: Vec<(usize, Entity, String)> = joints
        .iter()
        .map(|(e, j)| (j.order, e, j.name.clone()))
        .collect();
    ordered.sort_by_key(|(order, entity, _)| (*order, *entity));
    let mut all_pairs: Vec<(Entity, Entity)> = pairs.iter().map(|(e, _, of)| (of.0, e)).collect();
    all_pairs.sort_by_key(|&(_, entity)| entity);
    let pairs = ordered
        .iter()
        .map(|(_, joint, _)| {
            all_pairs
                .iter()
                .filter(|(of, _)| of == joint)
                .map(|&(_, e)| e)
                .collect()
        })
        .collect();
    Layout {
        joints: ordered.into_iter().map(|(_, e, n)| (e, n)).collect(),
        pairs,
    }
}

fn put_f32s(block: &mut Vec<u8>, values: &[f32]) {
    for v in values {
        block.extend_from_slice(&v.to_le_bytes());
    }
}

fn put_joint(block: &mut Vec<u8>, k: &JointKeyframe, filled: bool) {
    put_f32s(block, &k.position.to_array());
    put_f32s(block, &[k.confidence]);
    block.extend_from_slice(&[
        u8::from(k.flagged),
        u8::from(filled),
        u8::from(k.rotation.is_some()),
    ]);
    put_f32s(block, &k.rotation.unwrap_or(Quat::IDENTITY).to_array());
}

fn put_pair(block: &mut Vec<u8>, k: &PairKeyframe, filled: [bool; 2]) {
    put_f32s(block, &k.positions[0].to_array());
    put_f32s(block, &k.positions[1].to_array());
    put_f32s(block, &k.snap_distances);
    put_f32s(block, &k.confidences);
    block.extend_from_slice(&[
        u8::from(k.flagged[0]),
        u8::from(k.flagged[1]),
        u8::from(filled[0]),
        u8::from(filled[1]),
    ]);
}

/// Reads little-endian values off a block.
struct Cursor<'a>(&'a [u8]);

impl Cursor<'_> {
    fn bytes<const N: usize>(&mut self) -> [u8; N] {
        let (head, rest) = self.0.split_at(N);
        self.0 = rest;
        head.try_into().unwrap_or([0; N])
    }
    fn f32(&mut self) -> f32 {
        f32::from_le_bytes(self.bytes())
    }
    fn vec3(&mut self) -> Vec3 {
        Vec3::new(self.f32(), self.f32(), self.f32())
    }
    fn flag(&mut self) -> bool {
        self.bytes::<1>()[0] != 0
    }
}

/// One joint's sample on one frame, read from a [`SpilledRun`].
#[derive(Debug, Clone, PartialEq)]
pub struct JointSample {
    /// The centre.
    pub keyframe: JointKeyframe,
    /// Whether gap filling replaced it.
    pub filled: bool,
    /// Each pair's points, and whether gap filling replaced point `a`, `b`.
    pub pairs: Vec<(PairKeyframe, [bool; 2])>,
}

/// One marker's samples over the take, from [`SpilledRun::series`].
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Frame times, seconds.
    pub times_s: Vec<f64>,
    /// Positions.
    pub positions: Vec<Vec3>,
    /// Frames flagged unreliable.
    pub flagged: Vec<bool>,
}

/// A recorded run on disk; see the module docs.
#[derive(Debug)]
pub struct SpilledRun {
    file: File,
    place: String,
    frames: usize,
    block_bytes: usize,
    layout: Layout,
}

impl SpilledRun {
    /// Frames recorded.
    #[must_use]
    pub fn frame_count(&self) -> usize {
        self.frames
    }

    /// Joint names, in calibration order.
    pub fn joint_names(&self) -> impl Iterator<Item = &str> {
        self.layout.joints.iter().map(|(_, n)| n.as_str())
    }

    /// Number of joints.
    #[must_use]
    pub fn joint_count(&self) -> usize {
        self.layout.joints.len()
    }

    /// Number of pairs of joint `j`.
    #[must_use]
    pub fn pair_count(&self, j: usize) -> usize {
        self.layout.pairs.get(j).map_or(0, Vec::len)
    }

    fn err(&self, action: &'static str) -> impl Fn(std::io::Error) -> SpillError + '_ {
        move |source| SpillError::Io {
            action,
            place: self.place.clone(),
            source,
        }
    }

    fn decode(&self, block: &[u8]) -> Vec<JointSample> {
        let mut c = Cursor(block);
        let frame = u64::from_le_bytes(c.bytes()) as usize;
        let time_s = f64::from_le_bytes(c.bytes());
        let mut samples: Vec<JointSample> = (0..self.layout.joints.len())
            .map(|_| {
                let position = c.vec3();
                let confidence = c.f32();
                let (flagged, filled, has_rotation) = (c.flag(), c.flag(), c.flag());
                let r = Quat::from_xyzw(c.f32(), c.f32(), c.f32(), c.f32());
                JointSample {
                    keyframe: JointKeyframe {
                        frame,
                        time_s,
                        position,
                        confidence,
                        flagged,
                        rotation: has_rotation.then_some(r),
                    },
                    filled,
                    pairs: Vec::new(),
                }
            })
            .collect();
        for (sample, pairs) in samples.iter_mut().zip(&self.layout.pairs) {
            for _ in pairs {
                let positions = [c.vec3(), c.vec3()];
                let snap_distances = [c.f32(), c.f32()];
                let confidences = [c.f32(), c.f32()];
                let flagged = [c.flag(), c.flag()];
                let filled = [c.flag(), c.flag()];
                sample.pairs.push((
                    PairKeyframe {
                        frame,
                        time_s,
                        positions,
                        snap_distances,
                        confidences,
                        flagged,
                    },
                    filled,
                ));
            }
        }
        samples
    }

    /// Calls `each` with every frame's samples, in order, reading the file once.
    pub fn for_each_frame(
        &self,
        mut each: impl FnMut(usize, &[JointSample]),
    ) -> Result<(), SpillError> {
        let mut file = &self.file;
        file.seek(SeekFrom::Start(0)).map_err(self.err("read"))?;
        let mut reader = BufReader::with_capacity(1 << 16, file);
        let mut block = vec![0; self.block_bytes];
        for i in 0..self.frames {
            reader.read_exact(&mut block).map_err(self.err("read"))?;
            each(i, &self.decode(&block));
        }
        Ok(())
    }

    /// One joint's whole trajectory (with its filled marks).
    pub fn joint(&self, j: usize) -> Result<JointTrajectory, SpillError> {
        let mut joint = JointTrajectory {
            name: self.layout.joints[j].1.clone(),
            pairs: vec![Vec::with_capacity(self.frames); self.layout.pairs[j].len()],
            pairs_filled: vec![Vec::with_capacity(self.frames); self.layout.pairs[j].len()],
            keyframes: Vec::with_capacity(self.frames),
            filled: Vec::with_capacity(self.frames),
        };
        self.for_each_frame(|_, samples| {
            let sample = &samples[j];
            joint.keyframes.push(sample.keyframe);
            joint.filled.push(sample.filled);
            for (p, (key, filled)) in sample.pairs.iter().enumerate() {
                joint.pairs[p].push(*key);
                joint.pairs_filled[p].push(*filled);
            }
        })?;
        // As recorded in memory: no marks at all until gap filling sets one.
        if !joint.filled.contains(&true) {
            joint.filled.clear();
        }
        if !joint.pairs_filled.iter().flatten().any(|f| f[0] || f[1]) {
            joint.pairs_filled.clear();
        }
        Ok(joint)
    }

    /// Writes `joint` (as [`joint`](Self::joint) gave it, then changed: positions,
    /// filled marks) back over joint `j`'s samples.
    pub fn replace_joint(&mut self, j: usize, joint: &JointTrajectory) -> Result<(), SpillError> {
        let joint_at = FRAME_HEADER_BYTES + j * JOINT_BYTES;
        let pairs_before: usize = self.layout.pairs[..j].iter().map(Vec::len).sum();
        let pairs_at =
            FRAME_HEADER_BYTES + self.layout.joints.len() * JOINT_BYTES + pairs_before * PAIR_BYTES;
        let mut file = &self.file;
        let mut bytes = Vec::new();
        for i in 0..self.frames.min(joint.keyframes.len()) {
            let start = (i * self.block_bytes) as u64;
            bytes.clear();
            put_joint(&mut bytes, &joint.keyframes[i], joint.is_filled(i));
            file.seek(SeekFrom::Start(start + joint_at as u64))
                .and_then(|_| file.write_all(&bytes))
                .map_err(self.err("write"))?;
            bytes.clear();
            for (p, pair) in joint.pairs.iter().enumerate() {
                put_pair(
                    &mut bytes,
                    &pair[i],
                    [joint.is_pair_filled(p, i, 0), joint.is_pair_filled(p, i, 1)],
                );
            }
            file.seek(SeekFrom::Start(start + pairs_at as u64))
                .and_then(|_| file.write_all(&bytes))
                .map_err(self.err("write"))?;
        }
        Ok(())
    }

    /// One marker's series over the take: joint `j`'s centre (`point: None`)
    /// or side `side` (0 = `a`, 1 = `b`) of its pair `pair` (`Some((pair, side))`).
    pub fn series(&self, j: usize, point: Option<(usize, usize)>) -> Result<Series, SpillError> {
        let mut series = Series {
            times_s: Vec::with_capacity(self.frames),
            positions: Vec::with_capacity(self.frames),
            flagged: Vec::with_capacity(self.frames),
        };
        self.for_each_frame(|_, samples| {
            let sample = &samples[j];
            let (position, flagged) = match point {
                None => (sample.keyframe.position, sample.keyframe.flagged),
                Some((p, s)) => {
                    let (k, _) = &sample.pairs[p];
                    (k.positions[s], k.flagged[s])
                }
            };
            series.times_s.push(sample.keyframe.time_s);
            series.positions.push(position);
            series.flagged.push(flagged);
        })?;
        Ok(series)
    }

    /// Writes `positions` (and, if given, the filled marks) over a marker's
    /// series, as [`series`](Self::series) names it.
    pub fn replace_series(
        &mut self,
        j: usize,
        point: Option<(usize, usize)>,
        positions: &[Vec3],
        filled: Option<&[bool]>,
    ) -> Result<(), SpillError> {
        let pairs_before: usize = self.layout.pairs[..j].iter().map(Vec::len).sum();
        // Byte offsets within a block of the position and of the filled mark.
        let (at, filled_at) = match point {
            None => {
                let joint = FRAME_HEADER_BYTES + j * JOINT_BYTES;
                (joint, joint + 12 + 4 + 1)
            }
            Some((p, s)) => {
                let pair = FRAME_HEADER_BYTES
                    + self.layout.joints.len() * JOINT_BYTES
                    + (pairs_before + p) * PAIR_BYTES;
                (pair + 12 * s, pair + 24 + 8 + 8 + 2 + s)
            }
        };
        let mut file = &self.file;
        for (i, p) in positions.iter().enumerate().take(self.frames) {
            let start = (i * self.block_bytes) as u64;
            let mut bytes = Vec::with_capacity(12);
            put_f32s(&mut bytes, &p.to_array());
            file.seek(SeekFrom::Start(start + at as u64))
                .and_then(|_| file.write_all(&bytes))
                .map_err(self.err("write"))?;
            if let Some(filled) = filled {
                file.seek(SeekFrom::Start(start + filled_at as u64))
                    .and_then(|_| file.write_all(&[u8::from(filled[i])]))
                    .map_err(self.err("write"))?;
            }
        }
        Ok(())
    }

    /// The whole run in memory, as [`Trajectories::from_world`] would have gathered it
    /// (with the filled marks).
    pub fn load(&self) -> Result<Trajectories, SpillError> {
        Ok(Trajectories {
            joints: (0..self.joint_count())
                .map(|j| self.joint(j))
                .collect::<Result<_, _>>()?,
        })
    }
}
