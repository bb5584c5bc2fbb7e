//! BVH (Biovision hierarchy): the calibration's bones with a rotation per frame.
//!
//! - `ROOT voltrack_origin` sits at the origin and never moves. Each chain root
//!   (a joint with no calibrated parent) is a `JOINT` under it with a zero
//!   `OFFSET` and six channels whose positions are its world position, so
//!   readers that add position channels to the offset and readers that replace
//!   it agree.
//! - Every other joint has its parent's frame-0 offset (`OFFSET` = its frame-0
//!   position minus its parent's) and three rotation channels,
//!   `Zrotation Xrotation Yrotation` (degrees, `v' = Rz·Rx·Ry·v`).
//! - A joint's rotation aims its bone at its first child: the shortest rotation
//!   from the frame-0 direction to the frame-t direction, or the tracked
//!   segment rotation where the tracker has one ([`voltrack_core::JointKeyframe::rotation`]).
//!   Bone lengths are frame 0's, so a child's head is exact in direction and
//!   off by the change of the tracked bone length. A joint without children
//!   ends with an `End Site` and keeps its parent's rotation.
//! - Coordinates are in the trajectories' units (metres) with
//!   [`ExportOptions::up`] as the vertical axis; `Frame Time` is the median
//!   frame interval.

use std::fmt::Write as _;

use glam::{EulerRot, Quat, Vec3};

use crate::formats::TrajectoryWriter;
use crate::markers::rate_hz;
use crate::{ExportOptions, Trajectories};

/// Writes `.bvh`.
#[derive(Debug, Clone, Copy, Default)]
pub struct BvhWriter;

impl TrajectoryWriter for BvhWriter {
    fn name(&self) -> &'static str {
        "bvh"
    }

    fn extension(&self) -> &'static str {
        "bvh"
    }

    fn encode(&self, run: &Trajectories, options: &ExportOptions) -> Result<Vec<u8>, String> {
        bvh_text(run, options).map(String::into_bytes)
    }
}

/// Name of the fixed root joint.
pub const ROOT_NAME: &str = "voltrack_origin";

/// The BVH text of `run`.
pub fn bvh_text(run: &Trajectories, options: &ExportOptions) -> Result<String, String> {
    let n = run.common_frame_count();
    let joints = run.joints.len();
    if n == 0 || joints == 0 {
        return Err("no frames to write".into());
    }
    let skeleton = &options.skeleton;
    let parent = |j: usize| skeleton.parent(j).filter(|&p| p < joints);
    let positions: Vec<Vec<Vec3>> = run
        .joints
        .iter()
        .map(|j| {
            j.keyframes[..n]
                .iter()
                .map(|k| options.up.from_y_up(k.position))
                .collect()
        })
        .collect();
    let children: Vec<Vec<usize>> = (0..joints)
        .map(|j| (0..joints).filter(|&c| parent(c) == Some(j)).collect())
        .collect();
    let up_turn = match options.up {
        crate::UpAxis::Y => Quat::IDENTITY,
        crate::UpAxis::Z => Quat::from_rotation_x(std::f32::consts::FRAC_PI_2),
    };
    // World rotation of each joint at each frame.
    let mut world = vec![vec![Quat::IDENTITY; n]; joints];
    let order = topological(joints, &parent);
    for &j in &order {
        for t in 0..n {
            world[j][t] = match children[j].first() {
                Some(&c) => {
                    if let Some(q) = run.joints[j].keyframes[t].rotation {
                        // Segment rotations are Y-up like the trajectories.
                        up_turn * q * up_turn.inverse()
                    } else {
                        let d0 = positions[c][0] - positions[j][0];
                        let dt = positions[c][t] - positions[j][t];
                        match (d0.try_normalize(), dt.try_normalize()) {
                            (Some(a), Some(b)) => Quat::from_rotation_arc(a, b),
                            _ => Quat::IDENTITY,
                        }
                    }
                }
                None => parent(j).map_or(Quat::IDENTITY, |p| world[p][t]),
            };
        }
    }

    let mut out = String::from("HIERARCHY\n");
    let _ = writeln!(out, "ROOT {ROOT_NAME}\n{{");
    out.push_str("\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n");
    let names: Vec<String> = run.joints.iter().map(|j| bvh_name(&j.name)).collect();
    let mut channel_order = Vec::new();
    for &root in order.iter().filter(|&&j| parent(j).is_none()) {
        write_joint(
            &mut out,
            root,
            1,
            &names,
            &children,
            &positions,
            &parent,
            &mut channel_order,
        );
    }
    out.push_str("}\n");
    let _ = writeln!(out, "MOTION\nFrames: {n}");
    let times: Vec<f64> = run.joints[0].keyframes[..n]
        .iter()
        .map(|k| k.time_s)
        .collect();
    let _ = writeln!(out, "Frame Time: {}", 1.0 / rate_hz(&times));
    for t in 0..n {
        out.push_str("0 0 0 0 0 0");
        for &j in &channel_order {
            let local = match parent(j) {
                Some(p) => world[p][t].inverse() * world[j][t],
                None => {
                    let p = positions[j][t];
                    let _ = write!(out, " {} {} {}", p.x, p.y, p.z);
                    world[j][t]
                }
            };
            let (z, x, y) = local.normalize().to_euler(EulerRot::ZXY);
            let _ = write!(
                out,
                " {} {} {}",
                z.to_degrees(),
                x.to_degrees(),
                y.to_degrees()
            );
        }
        out.push('\n');
    }
    Ok(out)
}

fn write_joint(
    out: &mut String,
    j: usize,
    depth: usize,
    names: &[String],
    children: &[Vec<usize>],
    positions: &[Vec<Vec3>],
    parent: &dyn Fn(usize) -> Option<usize>,
    channel_order: &mut Vec<usize>,
) {
    let tab = "\t".repeat(depth);
    let offset = parent(j).map_or(Vec3::ZERO, |p| positions[j][0] - positions[p][0]);
    let _ = writeln!(out, "{tab}JOINT {}\n{tab}{{", names[j]);
    let _ = writeln!(out, "{tab}\tOFFSET {} {} {}", offset.x, offset.y, offset.z);
    if parent(j).is_none() {
        let _ = writeln!(
            out,
            "{tab}\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation"
        );
    } else {
        let _ = writeln!(out, "{tab}\tCHANNELS 3 Zrotation Xrotation Yrotation");
    }
    channel_order.push(j);
    if children[j].is_empty() {
        // An end site a tenth of the incoming bone further on (or 1 cm up for a lone joint).
        let tip = parent(j)
            .map(|p| (positions[j][0] - positions[p][0]) * 0.1)
            .filter(|d| d.length() > 0.0)
            .unwrap_or(Vec3::Y * 0.01);
        let _ = writeln!(
            out,
            "{tab}\tEnd Site\n{tab}\t{{\n{tab}\t\tOFFSET {} {} {}\n{tab}\t}}",
            tip.x, tip.y, tip.z
        );
    }
    for &c in &children[j] {
        write_joint(
            out,
            c,
            depth + 1,
            names,
            children,
            positions,
            parent,
            channel_order,
        );
    }
    let _ = writeln!(out, "{tab}}}");
}

/// Joints ordered parents first.
fn topological(joints: usize, parent: &dyn Fn(usize) -> Option<usize>) -> Vec<usize> {
    let mut order = Vec::with_capacity(joints);
    let mut placed = vec![false; joints];
    while order.len() < joints {
        let before = order.len();
        for j in 0..joints {
            if !placed[j] && parent(j).is_none_or(|p| placed[p]) {
                placed[j] = true;
                order.push(j);
            }
        }
        if order.len() == before {
            // A cycle (the calibration parser refuses them): treat the rest as roots.
            for (j, done) in placed.iter_mut().enumerate() {
                if !*done {
                    *done = true;
                    order.push(j);
                }
            }
        }
    }
    order
}

/// A joint name as BVH tokens allow: no whitespace or braces.
fn bvh_name(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_whitespace() || c == '{' || c == '}' {
                '_'
            } else {
                c
            }
        })
        .collect()
}
