//! The trunk's parts, and the pin that holds a limb to its parent along the bone.
//!
//! Rebuilt every frame, nothing rides the surface, and a cluster on a
//! limb's middle (nearly a cylinder) cannot see the limb slide along
//! itself: on the capture-like every-frame walks the upper arms' and
//! thighs' poses slid 100 mm along their bones within 15 frames, while the
//! body bobbed up and down. A limb's ends can: the joint it hangs from.
//! So the root joints (calibrated joints without a parent: shoulders,
//! hips) are carried by the trunk's parts, each a cluster of markers
//! between neighbouring roots (the shoulder girdle, the pelvis), which are
//! not cylinders; and in a run of meshes rebuilt every frame (the test the
//! deadbands use) each segment's pose is moved along its bone until its
//! proximal joint is as far along the bone from where its parent's pose
//! (or its trunk part's) carries that joint as it was on the last frame
//! outside the run ([`pin_along_bone`], [`gap_along_bone`]): on a take
//! rebuilt every frame from the start, right there. A short run thus keeps
//! what the frames that rode the surface found (pinned to the trunk's
//! parts outright, RiggedFigure's joints went 2.5 → 17 mm on a take of 1–4
//! frame meshes). Across the bone the pose is left to its own markers,
//! which see it.

use bevy_ecs::prelude::*;
use glam::Vec3;
use voltrack_core::{MeshFrame, PointPair};

use super::cluster::{Bone, ClusterSettings, choose_markers, farthest_points};
use super::system::{Cluster, JointQuery, Marker, PoseRecord, corner_locations, frame0_joints};
use crate::geometry::RigidMotion;

/// Markers per trunk part.
pub const TRUNK_MARKERS: usize = 60;

/// A trunk part's reach about the line between two of its roots, as a share
/// of their distance (times [`ClusterSettings::max_radii`]): the shoulder
/// girdle's and the pelvis's depth. Of 0.4, 0.6 and 0.8 on CesiumMan's
/// noiseless every-frame take, 0.8 carried the roots best; at 0.4 the
/// pelvis got too few markers and was lost (`docs/accuracy-report.md`).
pub const TRUNK_RADIUS_SHARE: f32 = 0.8;

/// The groups of `roots` (frame-0 positions) that make the trunk's parts:
/// each root is joined to its nearest other root, and each connected group
/// of two or more is a part (shoulders with shoulders and hips with hips,
/// whatever the body's proportions). Each group lists its roots and its links.
#[must_use]
pub fn group_roots(roots: &[Vec3]) -> Vec<(Vec<usize>, Vec<(usize, usize)>)> {
    let n = roots.len();
    let mut links: Vec<(usize, usize)> = (0..n)
        .filter_map(|i| {
            let j = (0..n).filter(|&j| j != i).min_by(|&a, &b| {
                roots[i]
                    .distance(roots[a])
                    .total_cmp(&roots[i].distance(roots[b]))
            })?;
            Some((i.min(j), i.max(j)))
        })
        .collect();
    links.sort_unstable();
    links.dedup();
    let mut group: Vec<usize> = (0..n).collect();
    // Every link joins two groups; n rounds settle any chain.
    for _ in 0..n {
        for &(i, j) in &links {
            let g = group[i].min(group[j]);
            group[i] = g;
            group[j] = g;
        }
    }
    (0..n)
        .filter_map(|g| {
            let members: Vec<usize> = (0..n).filter(|&i| group[i] == g).collect();
            (members.len() >= 2).then(|| {
                let own = links
                    .iter()
                    .copied()
                    .filter(|(i, _)| group[*i] == g)
                    .collect();
                (members, own)
            })
        })
        .collect()
}

/// The trunk's parts on frame 0, each with the root joints it carries; none
/// with fewer than two roots, or where too few vertices qualify.
pub(super) fn build_trunks(
    mesh: &MeshFrame,
    normals: &[Vec3],
    joints: &JointQuery<'_, '_>,
    pairs: &Query<&PointPair>,
    clusters: &[Cluster],
    settings: &ClusterSettings,
    body_size: f32,
) -> Vec<(Cluster, Vec<Entity>)> {
    let frame0 = frame0_joints(joints, pairs);
    let roots: Vec<(Entity, Vec3)> = clusters
        .iter()
        .filter(|c| joints.get(c.joint).is_ok_and(|j| j.3.is_none()))
        .filter_map(|c| frame0.get(&c.joint).map(|f| (c.joint, f.0)))
        .collect();
    let positions: Vec<Vec3> = roots.iter().map(|r| r.1).collect();
    group_roots(&positions)
        .into_iter()
        .filter_map(|(members, links)| {
            let part = trunk_part(
                mesh, normals, &positions, &links, clusters, settings, body_size,
            )?;
            tracing::debug!(
                "trunk part of {} roots: {} markers",
                members.len(),
                part.markers.len()
            );
            Some((part, members.iter().map(|&i| roots[i].0).collect()))
        })
        .collect()
}

/// One trunk part: the vertices near the lines between its `roots` and
/// nearer to them than to any limb bone, spread by farthest-point sampling.
fn trunk_part(
    mesh: &MeshFrame,
    normals: &[Vec3],
    roots: &[Vec3],
    links: &[(usize, usize)],
    clusters: &[Cluster],
    settings: &ClusterSettings,
    body_size: f32,
) -> Option<Cluster> {
    let mut bones: Vec<Bone> = links
        .iter()
        .map(|&(i, j)| {
            let (start, end) = (roots[i], roots[j]);
            let radius = (TRUNK_RADIUS_SHARE * start.distance(end)).max(0.01 * body_size);
            Bone { start, end, radius }
        })
        .collect();
    let own = bones.len();
    bones.extend(clusters.iter().map(|c| Bone {
        start: c.centres0[0],
        end: c.centres0[1],
        radius: 0.0,
    }));
    // The whole line between the roots, and any vertex nearer to it than to
    // a limb: the girdle meets the limbs at the roots themselves.
    let wide = ClusterSettings {
        markers: usize::MAX,
        span: (0.0, 1.0),
        clearance: 1.0,
        ..*settings
    };
    let chosen = choose_markers(&mesh.positions, normals, &bones, &wide);
    let found: Vec<u32> = chosen[..own].iter().flatten().copied().collect();
    let members: Vec<Vec3> = links
        .iter()
        .flat_map(|&(i, j)| [roots[i], roots[j]])
        .collect();
    let seed = members.iter().sum::<Vec3>() / members.len().max(1) as f32;
    let vertices = farthest_points(&mesh.positions, &found, TRUNK_MARKERS, seed);
    let corner = corner_locations(&mesh.triangles, vertices.iter().copied());
    let markers: Vec<Marker> = vertices
        .iter()
        .filter_map(|&v| {
            let location = *corner.get(&v)?;
            Some(Marker::at(
                location,
                mesh.positions[v as usize],
                normals[v as usize],
            ))
        })
        .collect();
    if markers.len() < settings.min_markers {
        return None;
    }
    let centroid0 = markers.iter().map(|m| m.layout0).sum::<Vec3>() / markers.len() as f32;
    Some(Cluster {
        joint: Entity::PLACEHOLDER,
        child: Entity::PLACEHOLDER,
        markers,
        centroid0,
        // No bone: a trunk part is never restarted about one.
        axis0: Vec3::ZERO,
        centres0: [centroid0, centroid0],
        history: Vec::new(),
        fit: None,
        record: PoseRecord::default(),
        held_gap: 0.0,
    })
}

/// How far along the bone `parent` (the parent segment's pose, frame 0 →
/// now) carries the cluster's first joint from where its newest pose does.
#[must_use]
pub fn gap_along_bone(cluster: &Cluster, parent: &RigidMotion) -> f32 {
    let Some(pose) = cluster.history.first() else {
        return 0.0;
    };
    let joint0 = cluster.centres0[0];
    let gap = parent.apply(joint0) - pose.apply(joint0);
    let along = gap.dot(pose.rotate(cluster.axis0));
    if along.is_finite() { along } else { 0.0 }
}

/// Moves the cluster's newest pose along its bone until its first joint is
/// `held` (mesh units, along the bone) short of where `parent` (the parent
/// segment's pose of this frame, frame 0 → now) carries that joint. Across
/// the bone the pose is unchanged.
pub fn pin_along_bone(cluster: &mut Cluster, parent: &RigidMotion, held: f32) {
    let shift = gap_along_bone(cluster, parent) - held;
    let Some(pose) = cluster.history.first_mut() else {
        return;
    };
    let axis = pose.rotate(cluster.axis0).as_dvec3();
    pose.translation += axis * f64::from(shift);
}

#[cfg(test)]
mod tests {
    use glam::{DQuat, DVec3};

    use super::*;

    #[test]
    fn roots_group_with_their_nearest_neighbours() {
        // Shoulders 35 cm apart at 1.4 m, hips 20 cm apart at 0.9 m.
        let roots = [
            Vec3::new(-0.175, 1.4, 0.0),
            Vec3::new(-0.1, 0.9, 0.0),
            Vec3::new(0.175, 1.4, 0.0),
            Vec3::new(0.1, 0.9, 0.0),
        ];
        let groups = group_roots(&roots);
        assert_eq!(groups.len(), 2, "{groups:?}");
        assert_eq!(groups[0], (vec![0, 2], vec![(0, 2)]));
        assert_eq!(groups[1], (vec![1, 3], vec![(1, 3)]));
        // A lone root makes no part.
        assert!(group_roots(&roots[..1]).is_empty());
        // Three in a row chain into one part.
        let row = [Vec3::ZERO, Vec3::X * 0.1, Vec3::X * 0.25];
        assert_eq!(
            group_roots(&row),
            vec![(vec![0, 1, 2], vec![(0, 1), (1, 2)])]
        );
    }

    #[test]
    fn a_pose_is_pinned_to_its_parent_along_the_bone_only() {
        let mut cluster = Cluster {
            joint: Entity::PLACEHOLDER,
            child: Entity::PLACEHOLDER,
            markers: Vec::new(),
            centroid0: Vec3::new(0.0, -0.15, 0.0),
            axis0: -Vec3::Y,
            centres0: [Vec3::ZERO, Vec3::new(0.0, -0.3, 0.0)],
            history: vec![RigidMotion::IDENTITY],
            fit: None,
            record: PoseRecord::default(),
            held_gap: 0.0,
        };
        let turn = DQuat::from_axis_angle(DVec3::Z, 30f64.to_radians());
        let bone = turn * DVec3::NEG_Y;
        let across = turn * DVec3::X;
        // Turned 30° about z, slid 40 mm down its bone and 5 mm across it.
        let slid = RigidMotion::about(DVec3::ZERO, turn, bone * 0.04 + across * 0.005);
        cluster.history[0] = slid;
        // The parent carries the joint 10 mm up.
        let parent = RigidMotion::about(DVec3::ZERO, DQuat::IDENTITY, DVec3::new(0.0, 0.01, 0.0));
        pin_along_bone(&mut cluster, &parent, 0.0);
        let pinned = cluster.history[0];
        let gap = parent.apply_f64(DVec3::ZERO) - pinned.apply_f64(DVec3::ZERO);
        assert!(gap.dot(bone).abs() < 1e-6, "along the bone: {gap:?}");
        // Across the bone the pose keeps what its markers saw.
        let moved = pinned.translation - slid.translation;
        assert!(moved.dot(across).abs() < 1e-6, "{moved:?}");
        assert!(pinned.rotation.angle_between(turn) < 1e-12);
        // Holding the offset the last frame outside a run had: 5 mm short.
        cluster.history[0] = slid;
        pin_along_bone(&mut cluster, &parent, 0.005);
        assert!((gap_along_bone(&cluster, &parent) - 0.005).abs() < 1e-6);
    }
}
