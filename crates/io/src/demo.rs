//! A built-in capture-like sequence: a bending arm whose mesh is rebuilt with
//! new vertices and connectivity every few frames, as volumetric captures are.
//!
//! The arm is a tube with rounded ends, straight along +x at rest: the upper
//! arm from the shoulder (origin) to the elbow, the forearm from the elbow to
//! the wrist. Each frame the whole arm swings about the shoulder and the elbow
//! flexes; the surface follows by linear blend skinning across the elbow. The
//! true joint centres are known at every frame ([`DemoLimb::joint_position`]),
//! so the demo can report how far a tracker drifts.

use std::f32::consts::{PI, TAU};

use glam::{Quat, Vec3};
use voltrack_core::{MeshFrame, TopologyKey};

use crate::calibration::{AnchorSpec, Calibration, JointCalibration};
use crate::{FrameSource, IoError, validate_frame};

/// Upper-arm length, shoulder to elbow, in metres.
pub const UPPER_ARM_M: f32 = 0.30;
/// Forearm length, elbow to wrist, in metres.
pub const FOREARM_M: f32 = 0.27;
/// The joints the demo tracks, shoulder to wrist.
pub const JOINTS: [&str; 3] = ["shoulder", "elbow", "wrist"];

/// The demo's settings.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DemoLimb {
    /// Frames in the sequence.
    pub frames: usize,
    /// Frame rate.
    pub fps: f64,
    /// Triangles per frame, roughly (each rebuild varies it by a few per cent).
    pub triangles: usize,
    /// Frames between mesh rebuilds; 0 never rebuilds.
    pub remesh_every: usize,
    /// Seed of the rebuilds' variations.
    pub seed: u64,
}

impl Default for DemoLimb {
    fn default() -> Self {
        Self {
            frames: 90,
            fps: 30.0,
            triangles: 8_000,
            remesh_every: 5,
            seed: 7,
        }
    }
}

/// One rebuild's resolution and placement of vertices.
#[derive(Debug, Clone)]
struct Tessellation {
    /// Rest-pose coordinates of every vertex: (s along the arm, angle around it).
    params: Vec<(f32, f32)>,
    triangles: Vec<[u32; 3]>,
}

/// A small deterministic generator (SplitMix64) so the demo needs no dependency.
struct SplitMix(u64);

impl SplitMix {
    fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    fn unit(&mut self) -> f32 {
        (self.next_u64() >> 40) as f32 / (1u64 << 24) as f32
    }
}

const SHOULDER_RADIUS_M: f32 = 0.055;
const WRIST_RADIUS_M: f32 = 0.032;

fn length_m() -> f32 {
    UPPER_ARM_M + FOREARM_M
}

/// Radius of the arm at `s` (metres from the shoulder; negative and beyond the
/// wrist are the rounded caps).
fn radius_at(s: f32) -> f32 {
    let l = length_m();
    let base = |s: f32| {
        let u = (s / l).clamp(0.0, 1.0);
        let elbow = 0.008 * (-((s - UPPER_ARM_M) / 0.05).powi(2)).exp();
        SHOULDER_RADIUS_M + (WRIST_RADIUS_M - SHOULDER_RADIUS_M) * u + elbow
    };
    if s < 0.0 {
        let r0 = base(0.0);
        r0 * (1.0 - (s / r0).powi(2)).max(0.0).sqrt()
    } else if s > l {
        let r1 = base(l);
        r1 * (1.0 - ((s - l) / r1).powi(2)).max(0.0).sqrt()
    } else {
        base(s)
    }
}

impl DemoLimb {
    /// Swing of the whole arm about the shoulder at time `t` seconds.
    fn swing(&self, t: f32) -> Quat {
        Quat::from_rotation_y(0.6 * (TAU * 0.35 * t).sin())
            * Quat::from_rotation_z(0.25 * (TAU * 0.22 * t).sin())
            * Quat::from_rotation_x(0.4 * (TAU * 0.5 * t).sin())
    }

    /// Elbow flexion at time `t` seconds, in radians.
    fn flexion(&self, t: f32) -> f32 {
        0.35 + 0.55 * (1.0 - (TAU * 0.45 * t).cos())
    }

    fn shoulder_position(&self, t: f32) -> Vec3 {
        Vec3::new(0.0, 1.4, 0.0) + Vec3::new(0.02, 0.015, 0.0) * (TAU * 0.3 * t).sin()
    }

    fn time_s(&self, frame: usize) -> f32 {
        (frame as f64 / self.fps) as f32
    }

    /// The true centre of `joint` (one of [`JOINTS`]) at `frame`.
    #[must_use]
    pub fn joint_position(&self, joint: &str, frame: usize) -> Option<Vec3> {
        let t = self.time_s(frame);
        let s = match joint {
            "shoulder" => 0.0,
            "elbow" => UPPER_ARM_M,
            "wrist" => length_m(),
            _ => return None,
        };
        Some(self.pose(Vec3::new(s, 0.0, 0.0), t))
    }

    /// The true rotation since frame 0 of the segment that starts at `joint`:
    /// the upper arm's for `shoulder`, the forearm's for `elbow` (away from
    /// the elbow's blended skin both move rigidly); `None` for other names.
    #[must_use]
    pub fn segment_rotation(&self, joint: &str, frame: usize) -> Option<Quat> {
        let at = |t: f32| match joint {
            "shoulder" => Some(self.swing(t)),
            "elbow" => Some(self.swing(t) * Quat::from_rotation_z(self.flexion(t))),
            _ => None,
        };
        Some(at(self.time_s(frame))? * at(0.0)?.inverse())
    }

    /// Poses a rest-pose point (arm along +x from the origin) at time `t`.
    fn pose(&self, rest: Vec3, t: f32) -> Vec3 {
        let elbow = Vec3::new(UPPER_ARM_M, 0.0, 0.0);
        let bent = elbow + Quat::from_rotation_z(self.flexion(t)) * (rest - elbow);
        // Blend weight of the forearm across the elbow (linear blend skinning).
        let w = ((rest.x - (UPPER_ARM_M - 0.06)) / 0.12).clamp(0.0, 1.0);
        let w = w * w * (3.0 - 2.0 * w);
        let local = rest * (1.0 - w) + bent * w;
        self.shoulder_position(t) + self.swing(t) * local
    }

    fn rest_point(s: f32, angle: f32) -> Vec3 {
        let r = radius_at(s);
        Vec3::new(s, r * angle.cos(), r * angle.sin())
    }

    /// The tessellation of rebuild number `rebuild`.
    fn tessellation(&self, rebuild: u64) -> Tessellation {
        let mut rng = SplitMix(self.seed ^ rebuild.wrapping_mul(0xA24B_AED4_963E_E407));
        let l = length_m();
        let span = l + SHOULDER_RADIUS_M + WRIST_RADIUS_M;
        let mean_circumference = TAU * 0.5 * (SHOULDER_RADIUS_M + WRIST_RADIUS_M);
        let target = self.triangles.max(64) as f32 * (0.92 + 0.16 * rng.unit());
        // Roughly square quads: around / along = circumference / length.
        let around = ((target * 0.5 * mean_circumference / span).sqrt().round() as usize).max(6)
            + (rebuild % 3) as usize;
        let along = ((target * 0.5 / around as f32).round() as usize).max(3);
        let angle_offset = rng.unit() * TAU;
        let s_jitter = rng.unit() - 0.5;
        let mut params = Vec::with_capacity(around * (along - 1) + 2);
        params.push((-SHOULDER_RADIUS_M, 0.0));
        for i in 1..along {
            // Rings are spaced along the arm, the caps sampled by angle so they stay round.
            let u = (i as f32 + 0.35 * s_jitter).clamp(0.5, along as f32 - 0.5) / along as f32;
            let s = -SHOULDER_RADIUS_M + u * span;
            let twist = angle_offset
                + if i.is_multiple_of(2) {
                    0.0
                } else {
                    PI / around as f32
                };
            for j in 0..around {
                params.push((s, twist + TAU * j as f32 / around as f32));
            }
        }
        params.push((l + WRIST_RADIUS_M, 0.0));
        let ring = |i: usize, j: usize| (1 + (i - 1) * around + j % around) as u32;
        let last = (params.len() - 1) as u32;
        let mut triangles = Vec::with_capacity(2 * around * along);
        for j in 0..around {
            triangles.push([0, ring(1, j + 1), ring(1, j)]);
            triangles.push([last, ring(along - 1, j), ring(along - 1, j + 1)]);
        }
        for i in 1..along - 1 {
            for j in 0..around {
                let (a, b, c, d) = (
                    ring(i, j),
                    ring(i, j + 1),
                    ring(i + 1, j),
                    ring(i + 1, j + 1),
                );
                // Alternate the quad diagonal with the rebuild so connectivity differs.
                if (i + j + rebuild as usize).is_multiple_of(2) {
                    triangles.push([a, b, d]);
                    triangles.push([a, d, c]);
                } else {
                    triangles.push([a, b, c]);
                    triangles.push([b, d, c]);
                }
            }
        }
        // Shuffle the vertex order, as a reconstruction would number them anew.
        let n = params.len();
        let mut order: Vec<u32> = (0..n as u32).collect();
        for k in (1..n).rev() {
            let m = (rng.next_u64() % (k as u64 + 1)) as usize;
            order.swap(k, m);
        }
        let mut new_index = vec![0u32; n];
        for (new, &old) in order.iter().enumerate() {
            new_index[old as usize] = new as u32;
        }
        let params = order.iter().map(|&old| params[old as usize]).collect();
        for tri in &mut triangles {
            for v in tri.iter_mut() {
                *v = new_index[*v as usize];
            }
        }
        Tessellation { params, triangles }
    }

    fn rebuild_index(&self, frame: usize) -> u64 {
        frame.checked_div(self.remesh_every).unwrap_or(0) as u64
    }

    /// Frame `frame` of the sequence.
    #[must_use]
    pub fn frame(&self, frame: usize) -> MeshFrame {
        let rebuild = self.rebuild_index(frame);
        let tess = self.tessellation(rebuild);
        self.pose_tessellation(&tess, frame, rebuild)
    }

    fn pose_tessellation(&self, tess: &Tessellation, frame: usize, rebuild: u64) -> MeshFrame {
        let t = self.time_s(frame);
        MeshFrame {
            positions: tess
                .params
                .iter()
                .map(|&(s, a)| self.pose(Self::rest_point(s, a), t))
                .collect(),
            triangles: tess.triangles.clone(),
            topology: TopologyKey(rebuild),
            frame_index: frame,
            time_s: frame as f64 / self.fps,
            origin: format!("demo frame {frame}"),
        }
    }

    /// A calibration for [`JOINTS`]: on frame 0, the vertices nearest to the
    /// surface on either side of each joint, across the limb.
    #[must_use]
    pub fn calibration(&self) -> Calibration {
        let mesh = self.frame(0);
        let t = self.time_s(0);
        let nearest = |target: Vec3| -> u32 {
            let mut best = (f32::INFINITY, 0u32);
            for (i, p) in mesh.positions.iter().enumerate() {
                let d = p.distance_squared(target);
                if d < best.0 {
                    best = (d, i as u32);
                }
            }
            best.1
        };
        let along = [0.0, UPPER_ARM_M, length_m()];
        let joints = JOINTS
            .iter()
            .zip(along)
            .enumerate()
            .map(|(k, (name, s))| {
                let a = self.pose(Self::rest_point(s, 0.5 * PI), t);
                let b = self.pose(Self::rest_point(s, 1.5 * PI), t);
                let centre = self.pose(Vec3::new(s, 0.0, 0.0), t);
                JointCalibration {
                    parent: k.checked_sub(1).map(|p| JOINTS[p].to_owned()),
                    centre: Some((centre.x, centre.y, centre.z)),
                    ..JointCalibration::new(
                        *name,
                        AnchorSpec::Vertex(nearest(a)),
                        AnchorSpec::Vertex(nearest(b)),
                    )
                }
            })
            .collect();
        Calibration {
            joints,
            frame1: Vec::new(),
        }
    }

    /// The sequence as a [`FrameSource`].
    #[must_use]
    pub fn source(&self) -> DemoSequence {
        DemoSequence {
            limb: *self,
            next: 0,
            cached: None,
        }
    }
}

/// The frames of a [`DemoLimb`], generated on demand.
pub struct DemoSequence {
    limb: DemoLimb,
    next: usize,
    cached: Option<(u64, Tessellation)>,
}

impl FrameSource for DemoSequence {
    fn next_frame(&mut self) -> Option<Result<MeshFrame, IoError>> {
        if self.next >= self.limb.frames {
            return None;
        }
        let frame = self.next;
        self.next += 1;
        let rebuild = self.limb.rebuild_index(frame);
        if self.cached.as_ref().is_none_or(|(r, _)| *r != rebuild) {
            self.cached = Some((rebuild, self.limb.tessellation(rebuild)));
        }
        let (_, tess) = self.cached.as_ref()?;
        let mesh = self.limb.pose_tessellation(tess, frame, rebuild);
        Some(validate_frame(&mesh).map(|()| mesh))
    }

    fn frame_count_hint(&self) -> Option<usize> {
        Some(self.limb.frames)
    }

    fn describe(&self) -> String {
        format!(
            "the built-in demo arm ({} frames, about {} triangles, rebuilt every {} frames)",
            self.limb.frames, self.limb.triangles, self.limb.remesh_every
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rebuilds_change_vertices_and_connectivity() {
        let demo = DemoLimb {
            triangles: 2_000,
            ..DemoLimb::default()
        };
        let a = demo.frame(0);
        let b = demo.frame(demo.remesh_every);
        assert_ne!(a.topology, b.topology);
        assert_ne!(a.positions.len(), b.positions.len());
        assert_eq!(demo.frame(1).triangles, a.triangles);
        for m in [&a, &b] {
            validate_frame(m).unwrap();
            let n = m.triangles.len() as f32;
            assert!((n - 2_000.0).abs() / 2_000.0 < 0.15, "{n} triangles");
        }
    }

    #[test]
    fn surface_encloses_the_joints_and_calibration_straddles_them() {
        let demo = DemoLimb::default();
        let calibration = demo.calibration();
        let mesh = demo.frame(0);
        for joint in &calibration.joints {
            let centre = demo.joint_position(&joint.name, 0).unwrap();
            let [AnchorSpec::Vertex(a), AnchorSpec::Vertex(b)] = [joint.a, joint.b] else {
                panic!("vertex anchors expected");
            };
            let mid = (mesh.positions[a as usize] + mesh.positions[b as usize]) * 0.5;
            assert!(
                mid.distance(centre) < 0.045,
                "{}: {}",
                joint.name,
                mid.distance(centre)
            );
        }
    }
}
