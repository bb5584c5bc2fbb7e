//! The angle definitions on poses whose angles are known by construction.

use glam::{Quat, Vec3};
use voltrack_export::{AngleInput, AngleKind, Skeleton, angles_csv, joint_angles};

/// A right arm (shoulder → elbow → wrist) and a left shoulder with an elbow, over
/// three frames: elbow bent 0°, 45°, 90°; the upper arm raised forward 0°, 30°, 60°;
/// the wrist pair turned 0°, 20°, 40° about the forearm.
fn arm() -> AngleInput {
    let names = [
        "right_shoulder",
        "right_elbow",
        "right_wrist",
        "left_shoulder",
        "left_elbow",
    ]
    .map(str::to_owned)
    .to_vec();
    let mut centres = vec![Vec::new(); 5];
    let mut pairs = vec![Vec::new(); 5];
    // Facing +z with y up, the right side is −x.
    for i in 0..3 {
        let raise = Quat::from_rotation_x(-(30f32 * i as f32).to_radians()); // forward is +z
        let bend = Quat::from_rotation_x(-(45f32 * i as f32).to_radians());
        let shoulder = Vec3::new(-0.2, 1.4, 0.0);
        let elbow = shoulder + raise * Vec3::new(0.0, -0.3, 0.0);
        let forearm = raise * bend * Vec3::new(0.0, -0.25, 0.0);
        let wrist = elbow + forearm;
        let left = Vec3::new(0.2, 1.4, 0.0);
        for (j, p) in [
            shoulder,
            elbow,
            wrist,
            left,
            left + Vec3::new(0.0, -0.3, 0.0),
        ]
        .into_iter()
        .enumerate()
        {
            centres[j].push(p);
        }
        let across = raise * bend * Vec3::X * 0.03;
        let twist = Quat::from_axis_angle(forearm.normalize(), (20f32 * i as f32).to_radians());
        for (j, axis) in [(1, across), (2, twist * across)] {
            pairs[j].push([centres[j][i] - axis, centres[j][i] + axis]);
        }
        for j in [0, 3, 4] {
            pairs[j].push([
                centres[j][i] - Vec3::X * 0.03,
                centres[j][i] + Vec3::X * 0.03,
            ]);
        }
    }
    AngleInput {
        names,
        skeleton: Skeleton::new(vec![None, Some(0), Some(1), None, Some(3)]),
        times_s: vec![0.0, 0.1, 0.2],
        centres,
        pairs: pairs.into_iter().map(Some).collect(),
        rotations: vec![None; 5],
        filled: vec![vec![false, true, false]; 5],
        flagged: Vec::new(),
        up: Vec3::Y,
    }
}

fn series<'a>(
    all: &'a [voltrack_export::AngleSeries],
    joint: &str,
    kind: AngleKind,
) -> &'a voltrack_export::AngleSeries {
    all.iter()
        .find(|s| s.joint == joint && s.kind == kind)
        .unwrap_or_else(|| panic!("no {kind:?} at {joint}"))
}

fn close(got: &[f64], want: &[f64]) {
    for (g, w) in got.iter().zip(want) {
        assert!((g - w).abs() < 1e-3, "{got:?} vs {want:?}");
    }
}

#[test]
fn flexion_elevation_plane_and_pronation_match_the_construction() {
    let angles = joint_angles(&arm());
    let flexion = series(&angles, "right_elbow", AngleKind::Flexion);
    assert_eq!(flexion.anatomy.as_deref(), Some("elbow_flexion"));
    close(&flexion.degrees, &[0.0, 45.0, 90.0]);
    close(&flexion.velocity_deg_s, &[450.0, 450.0, 450.0]);
    assert_eq!(flexion.filled, [false, true, false]);

    let elevation = series(&angles, "right_shoulder", AngleKind::Elevation);
    assert_eq!(elevation.anatomy.as_deref(), Some("shoulder_elevation"));
    close(&elevation.degrees, &[0.0, 30.0, 60.0]);
    // Raised straight forward: plane of elevation 90° (frame 0 hangs, so its azimuth is undefined).
    let plane = series(&angles, "right_shoulder", AngleKind::PlaneOfElevation);
    close(&plane.degrees[1..], &[90.0, 90.0]);

    let pronation = series(&angles, "right_elbow", AngleKind::AxialRotation);
    assert_eq!(
        pronation.anatomy.as_deref(),
        Some("forearm_pronation_supination")
    );
    close(&pronation.degrees, &[0.0, 20.0, 40.0]);
    // The wrist has no child: no angle is defined there.
    assert!(angles.iter().all(|s| s.joint != "right_wrist"));
}

#[test]
fn segment_rotations_take_over_the_long_axis_rotation() {
    let mut input = arm();
    let axis = (input.centres[2][0] - input.centres[1][0]).normalize();
    input.rotations[1] = Some(
        (0..3)
            .map(|i| Quat::from_axis_angle(axis, (-15f32 * i as f32).to_radians()))
            .collect(),
    );
    let angles = joint_angles(&input);
    close(
        &series(&angles, "right_elbow", AngleKind::AxialRotation).degrees,
        &[0.0, -15.0, -30.0],
    );
}

#[test]
fn names_without_anatomy_still_get_the_skeleton_angles() {
    let mut input = arm();
    input.names = ["Bone", "Bone.001", "Bone.002", "Other", "Other.001"]
        .map(str::to_owned)
        .to_vec();
    let angles = joint_angles(&input);
    let flexion = series(&angles, "Bone.001", AngleKind::Flexion);
    assert_eq!(flexion.anatomy, None);
    close(&flexion.degrees, &[0.0, 45.0, 90.0]);
    // No left/right in the names: no plane of elevation.
    assert!(angles.iter().all(|s| s.kind != AngleKind::PlaneOfElevation));
}

#[test]
fn an_angle_is_flagged_where_a_joint_it_uses_is() {
    let mut input = arm();
    // The right wrist (joint 2) is unsure on frame 2 only; the left arm is sure.
    input.flagged = vec![vec![false; 3]; 5];
    input.flagged[2][2] = true;
    let angles = joint_angles(&input);
    // The elbow's flexion and pronation use the wrist; the shoulder's
    // elevation uses the shoulder and the elbow only.
    assert_eq!(
        series(&angles, "right_elbow", AngleKind::Flexion).flagged,
        [false, false, true]
    );
    assert_eq!(
        series(&angles, "right_elbow", AngleKind::AxialRotation).flagged,
        [false, false, true]
    );
    assert_eq!(
        series(&angles, "right_shoulder", AngleKind::Elevation).flagged,
        [false; 3]
    );
    // And `angles.csv` says so in its `flag` column.
    let csv = angles_csv(&angles, &[0, 1, 2], &input.times_s);
    assert!(csv.starts_with("frame,time,joint,angle,anatomy,degrees,velocity_deg_s,filled,flag\n"));
    let flexion_rows: Vec<&str> = csv
        .lines()
        .filter(|l| l.contains(",right_elbow,flexion,"))
        .collect();
    assert_eq!(flexion_rows.len(), 3);
    assert!(flexion_rows[..2].iter().all(|l| l.ends_with(",0")));
    assert!(flexion_rows[2].ends_with(",1"), "{}", flexion_rows[2]);
}
