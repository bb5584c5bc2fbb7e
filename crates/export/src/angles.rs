//! Joint angles from joint centres, tracked pairs and the calibration's bones.
//!
//! The definitions use only the skeleton (each joint's calibrated `parent`),
//! so they apply to any naming; names are matched afterwards to say which
//! anatomical angle a definition is at a given joint (the `anatomy` column).
//! With P the parent of joint J and C its first child (calibration order),
//! `up` the vertical (+Y for the meshes):
//!
//! | angle | where | definition |
//! |---|---|---|
//! | `flexion` | J has P and C | angle between P→J and J→C; 0° = straight. Elbow and knee flexion |
//! | `elevation` | J has C, no P (a chain root) | angle between J→C and −up; 0° = hanging, 90° = horizontal. Shoulder elevation |
//! | `plane_of_elevation` | as `elevation`, and J's mirror joint (left ↔ right in the name) is a chain root too | azimuth of J→C about up, 0° = straight out to the side (along the mirror → J line), +90° = forward (`up × right`); ISB's plane of elevation |
//! | `axial_rotation` | J has C, and both J and C have a tracked pair | rotation about J→C of C's pair axis (b − a) relative to J's pair axis, minus its frame-0 value, unwrapped; right-hand rule about J→C. At the elbow: forearm pronation/supination. Where the tracker gives segment rotations (J's and P's), the twist of P⁻¹·J about frame 0's J→C instead |
//!
//! Every angle is in degrees; its velocity (deg/s) is the central difference
//! over the frame times (one-sided at the ends).
//!
//! Anatomical names: a chain is an arm chain if its joints' names contain
//! `arm`, `shoulder`, `elbow`, `wrist`, `hand` or `clavicle`, a leg chain for
//! `leg`, `hip`, `knee`, `ankle`, `thigh`, `foot`, `shin` or `calf`. A joint
//! named with one of `shoulder elbow wrist hip knee ankle` takes that role;
//! otherwise its depth in the chain does (0: shoulder / hip, 1: elbow / knee,
//! 2: wrist / ankle). The `anatomy` label is `<role>_<angle>`, and the elbow's
//! axial rotation is `forearm_pronation_supination`.

use std::fmt::Write as _;

use glam::{DVec3, Quat, Vec3};

use crate::{Skeleton, Trajectories};

/// The angles defined above.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum AngleKind {
    /// Angle between the incoming and the outgoing bone.
    Flexion,
    /// Angle of a chain's first bone from hanging straight down.
    Elevation,
    /// Azimuth of a chain's first bone, 0 at the side, 90° forward.
    PlaneOfElevation,
    /// Long-axis rotation of the outgoing bone, from the pairs' axes.
    AxialRotation,
}

impl AngleKind {
    /// The name in `angles.csv`.
    #[must_use]
    pub fn label(self) -> &'static str {
        match self {
            Self::Flexion => "flexion",
            Self::Elevation => "elevation",
            Self::PlaneOfElevation => "plane_of_elevation",
            Self::AxialRotation => "axial_rotation",
        }
    }
}

/// One angle of one joint over the frames.
#[derive(Debug, Clone, PartialEq)]
pub struct AngleSeries {
    /// The joint the angle is at.
    pub joint: String,
    /// Which angle.
    pub kind: AngleKind,
    /// Anatomical name where the names tell (`elbow_flexion`, ...).
    pub anatomy: Option<String>,
    /// Value at every frame, degrees.
    pub degrees: Vec<f64>,
    /// Rate of change at every frame, degrees per second.
    pub velocity_deg_s: Vec<f64>,
    /// Frames where a joint or point the angle uses was gap-filled.
    pub filled: Vec<bool>,
    /// Frames where a joint the angle uses is flagged (below the tracker's
    /// confidence threshold): the angle is unsure there.
    pub flagged: Vec<bool>,
}

/// What the angles are computed from; `[joint][frame]` everywhere.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct AngleInput {
    /// Joint names.
    pub names: Vec<String>,
    /// Each joint's parent.
    pub skeleton: Skeleton,
    /// Frame times, seconds.
    pub times_s: Vec<f64>,
    /// Joint centres.
    pub centres: Vec<Vec<Vec3>>,
    /// Each joint's first pair (`a`, `b`) at every frame, if it has one.
    pub pairs: Vec<Option<Vec<[Vec3; 2]>>>,
    /// Segment rotations relative to frame 0, where tracked.
    pub rotations: Vec<Option<Vec<Quat>>>,
    /// Gap-filled frames of each joint (centre or pair).
    pub filled: Vec<Vec<bool>>,
    /// Flagged frames of each joint (empty: none).
    pub flagged: Vec<Vec<bool>>,
    /// The vertical direction.
    pub up: Vec3,
}

impl AngleInput {
    /// The angles' input from recorded (and maybe post-processed) trajectories, Y up.
    #[must_use]
    pub fn from_trajectories(run: &Trajectories, skeleton: &Skeleton) -> Self {
        let n = run.common_frame_count();
        let times_s = run
            .joints
            .first()
            .map(|j| j.keyframes[..n].iter().map(|k| k.time_s).collect())
            .unwrap_or_default();
        Self {
            names: run.joints.iter().map(|j| j.name.clone()).collect(),
            skeleton: skeleton.clone(),
            times_s,
            centres: run
                .joints
                .iter()
                .map(|j| j.keyframes[..n].iter().map(|k| k.position).collect())
                .collect(),
            pairs: run
                .joints
                .iter()
                .map(|j| {
                    j.pairs
                        .first()
                        .filter(|p| p.len() >= n)
                        .map(|p| p[..n].iter().map(|k| k.positions).collect())
                })
                .collect(),
            rotations: run
                .joints
                .iter()
                .map(|j| j.keyframes[..n].iter().map(|k| k.rotation).collect())
                .collect(),
            filled: run
                .joints
                .iter()
                .map(|j| {
                    (0..n)
                        .map(|i| {
                            j.is_filled(i) || j.is_pair_filled(0, i, 0) || j.is_pair_filled(0, i, 1)
                        })
                        .collect()
                })
                .collect(),
            flagged: run
                .joints
                .iter()
                .map(|j| j.keyframes[..n].iter().map(|k| k.flagged).collect())
                .collect(),
            up: Vec3::Y,
        }
    }
}

/// Every angle the skeleton defines, joint by joint in calibration order.
#[must_use]
pub fn joint_angles(input: &AngleInput) -> Vec<AngleSeries> {
    let joints = input.names.len();
    let n = input.times_s.len();
    let skeleton = &input.skeleton;
    let parent = |j: usize| skeleton.parent(j).filter(|&p| p < joints);
    let up = input.up.as_dvec3().normalize_or(DVec3::Y);
    let at = |j: usize, t: usize| input.centres[j][t].as_dvec3();
    let mut out = Vec::new();
    for j in 0..joints {
        let Some(c) = skeleton.first_child(j).filter(|&c| c < joints) else {
            continue;
        };
        let role = role_of(&input.names, skeleton, j);
        // Whether any of the joints `ids` is marked at each frame.
        let any_of = |marks: &[Vec<bool>], ids: &[usize]| -> Vec<bool> {
            (0..n)
                .map(|t| {
                    ids.iter()
                        .any(|&i| marks.get(i).is_some_and(|f| f.get(t) == Some(&true)))
                })
                .collect()
        };
        let mut push = |kind: AngleKind, degrees: Vec<f64>, ids: &[usize]| {
            let anatomy = role.map(|r| match (r, kind) {
                ("elbow", AngleKind::AxialRotation) => "forearm_pronation_supination".to_owned(),
                _ => format!("{r}_{}", kind.label()),
            });
            out.push(AngleSeries {
                joint: input.names[j].clone(),
                kind,
                anatomy,
                velocity_deg_s: velocity(&input.times_s, &degrees),
                degrees,
                filled: any_of(&input.filled, ids),
                flagged: any_of(&input.flagged, ids),
            });
        };
        if let Some(p) = parent(j) {
            let flexion = (0..n)
                .map(|t| angle_between(at(j, t) - at(p, t), at(c, t) - at(j, t)))
                .collect();
            push(AngleKind::Flexion, flexion, &[p, j, c]);
        } else {
            let elevation = (0..n)
                .map(|t| angle_between(at(c, t) - at(j, t), -up))
                .collect();
            push(AngleKind::Elevation, elevation, &[j, c]);
            if let Some((mirror, side)) = mirror_of(&input.names, skeleton, j)
                && parent(mirror).is_none()
            {
                let plane = (0..n)
                    .map(|t| {
                        let outward = horizontal(at(j, t) - at(mirror, t), up);
                        let right = if side == Side::Right {
                            outward
                        } else {
                            -outward
                        };
                        let forward = up.cross(right);
                        let h = horizontal(at(c, t) - at(j, t), up);
                        h.dot(forward).atan2(h.dot(outward)).to_degrees()
                    })
                    .collect();
                push(AngleKind::PlaneOfElevation, plane, &[j, c, mirror]);
            }
        }
        let rotations = (
            input.rotations.get(j).and_then(Option::as_ref),
            parent(j).and_then(|p| input.rotations.get(p).and_then(Option::as_ref)),
        );
        if let (Some(qj), qp) = rotations
            && qj.len() >= n
        {
            let axis0 = (at(c, 0) - at(j, 0)).normalize_or_zero();
            let twist = (0..n)
                .map(|t| {
                    let rel = qp.map_or(qj[t], |qp| qp[t].inverse() * qj[t]).as_dquat();
                    let v = DVec3::new(rel.x, rel.y, rel.z);
                    (2.0 * v.dot(axis0).atan2(rel.w)).to_degrees()
                })
                .collect::<Vec<_>>();
            push(AngleKind::AxialRotation, wrap_series(twist), &[j, c]);
        } else if let (Some(pj), Some(pc)) = (&input.pairs[j], &input.pairs[c]) {
            let raw: Vec<f64> = (0..n)
                .map(|t| {
                    let axis = (at(c, t) - at(j, t)).normalize_or_zero();
                    let e = pj[t][1].as_dvec3() - pj[t][0].as_dvec3();
                    let w = pc[t][1].as_dvec3() - pc[t][0].as_dvec3();
                    let e = e - axis * e.dot(axis);
                    let w = w - axis * w.dot(axis);
                    e.cross(w).dot(axis).atan2(e.dot(w)).to_degrees()
                })
                .collect();
            push(AngleKind::AxialRotation, wrap_series(raw), &[j, c]);
        }
    }
    out
}

/// A series relative to its first value, unwrapped.
fn wrap_series(raw: Vec<f64>) -> Vec<f64> {
    let first = raw.first().copied().unwrap_or(0.0);
    unwrap_degrees(&raw)
        .into_iter()
        .map(|a| a - first)
        .collect()
}

/// Removes the 360° jumps of an angle series.
fn unwrap_degrees(raw: &[f64]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::with_capacity(raw.len());
    let mut offset = 0.0f64;
    for (i, &a) in raw.iter().enumerate() {
        if i > 0 {
            let step = a + offset - out[i - 1];
            offset -= 360.0 * (step / 360.0).round();
        }
        out.push(a + offset);
    }
    out
}

fn angle_between(a: DVec3, b: DVec3) -> f64 {
    let (Some(a), Some(b)) = (a.try_normalize(), b.try_normalize()) else {
        return f64::NAN;
    };
    a.cross(b).length().atan2(a.dot(b)).to_degrees()
}

fn horizontal(v: DVec3, up: DVec3) -> DVec3 {
    (v - up * v.dot(up)).normalize_or_zero()
}

fn velocity(times: &[f64], degrees: &[f64]) -> Vec<f64> {
    let n = degrees.len();
    (0..n)
        .map(|i| {
            let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
            let dt = times[b] - times[a];
            if dt > 0.0 {
                (degrees[b] - degrees[a]) / dt
            } else {
                0.0
            }
        })
        .collect()
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Side {
    Left,
    Right,
}

/// Word tokens of a name as byte ranges: split at non-alphanumerics and lower→upper steps.
fn tokens(name: &str) -> Vec<(usize, usize)> {
    let bytes = name.as_bytes();
    let mut out = Vec::new();
    let mut start = None;
    for i in 0..=bytes.len() {
        let c = bytes.get(i).copied();
        let alnum = c.is_some_and(|c| c.is_ascii_alphanumeric());
        let camel = i > 0
            && alnum
            && c.is_some_and(|c| c.is_ascii_uppercase())
            && bytes[i - 1].is_ascii_lowercase();
        if let Some(s) = start
            && (!alnum || camel)
        {
            out.push((s, i));
            start = None;
        }
        if alnum && start.is_none() {
            start = Some(i);
        }
    }
    out
}

/// `j`'s side from a `l`/`left`/`r`/`right` word of its name, and that word's range.
fn side_of(name: &str) -> Option<(Side, (usize, usize))> {
    tokens(name)
        .into_iter()
        .find_map(|(s, e)| match name[s..e].to_ascii_lowercase().as_str() {
            "l" | "left" => Some((Side::Left, (s, e))),
            "r" | "right" => Some((Side::Right, (s, e))),
            _ => None,
        })
}

/// `j`'s mirror joint and `j`'s side: the joint named as `j` with left and
/// right swapped, else the only other chain root of the same limb kind on the
/// other side (CesiumMan's `arm_joint_L__4_` and `arm_joint_R`).
fn mirror_of(names: &[String], skeleton: &Skeleton, j: usize) -> Option<(usize, Side)> {
    let name = &names[j];
    let (side, (s, e)) = side_of(name)?;
    let token = &name[s..e];
    let other = if side == Side::Left { "right" } else { "left" };
    let mut swapped = swap_case(token, other);
    if token.len() == 1 {
        swapped.truncate(1);
    }
    let candidate = format!("{}{swapped}{}", &name[..s], &name[e..]);
    if let Some(m) = names.iter().position(|n| *n == candidate) {
        return Some((m, side));
    }
    let role = role_of(names, skeleton, j)?;
    let others: Vec<usize> = (0..names.len())
        .filter(|&m| {
            m != j
                && skeleton.parent(m).is_none()
                && skeleton.first_child(m).is_some()
                && side_of(&names[m]).is_some_and(|(s, _)| s != side)
                && role_of(names, skeleton, m) == Some(role)
        })
        .collect();
    match others.as_slice() {
        [m] => Some((*m, side)),
        _ => None,
    }
}

/// `word` in `like`'s case style (UPPER, Capitalised or lower).
fn swap_case(like: &str, word: &str) -> String {
    if like.chars().all(|c| c.is_ascii_uppercase()) {
        word.to_ascii_uppercase()
    } else if like.starts_with(|c: char| c.is_ascii_uppercase()) {
        let mut w = word.to_owned();
        w[..1].make_ascii_uppercase();
        w
    } else {
        word.to_owned()
    }
}

const ARM_WORDS: [&str; 6] = ["arm", "shoulder", "elbow", "wrist", "hand", "clavicle"];
const LEG_WORDS: [&str; 8] = [
    "leg", "hip", "knee", "ankle", "thigh", "foot", "shin", "calf",
];
const ROLES: [&str; 6] = ["shoulder", "elbow", "wrist", "hip", "knee", "ankle"];

/// The anatomical role of joint `j`, if the names tell.
fn role_of(names: &[String], skeleton: &Skeleton, j: usize) -> Option<&'static str> {
    let lower = names[j].to_lowercase();
    if let Some(r) = ROLES.iter().find(|r| lower.contains(*r)) {
        return Some(r);
    }
    let mut chain = vec![j];
    let mut at = j;
    while let Some(p) = skeleton.parent(at).filter(|&p| p < names.len()) {
        if chain.contains(&p) {
            break;
        }
        chain.push(p);
        at = p;
    }
    let words = |list: &[&str]| {
        chain.iter().any(|&i| {
            let n = names[i].to_lowercase();
            list.iter().any(|w| n.contains(w))
        })
    };
    let depth = chain.len() - 1;
    let roles = if words(&ARM_WORDS) {
        ["shoulder", "elbow", "wrist"]
    } else if words(&LEG_WORDS) {
        ["hip", "knee", "ankle"]
    } else {
        return None;
    };
    roles.get(depth).copied()
}

/// `angles.csv`: `frame,time,joint,angle,anatomy,degrees,velocity_deg_s,filled,flag`,
/// frame-major; `flag` is 1 where a joint the angle uses is flagged.
#[must_use]
pub fn angles_csv(series: &[AngleSeries], frames: &[usize], times_s: &[f64]) -> String {
    let mut out =
        String::from("frame,time,joint,angle,anatomy,degrees,velocity_deg_s,filled,flag\n");
    for (i, (&frame, &time)) in frames.iter().zip(times_s).enumerate() {
        for s in series {
            let _ = writeln!(
                out,
                "{frame},{time},{},{},{},{},{},{},{}",
                s.joint,
                s.kind.label(),
                s.anatomy.as_deref().unwrap_or(""),
                s.degrees[i],
                s.velocity_deg_s[i],
                u8::from(s.filled[i]),
                u8::from(s.flagged.get(i).copied().unwrap_or(false))
            );
        }
    }
    out
}
