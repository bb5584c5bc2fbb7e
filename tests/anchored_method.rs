//! The anchored method's checks: exact anchoring within a topology segment,
//! transfer across rebuilds of a rigidly moving body, normal-aware snapping
//! at a contact, and a point put back when its surface rides off.

use glam::{Quat, Vec3};
use voltrack::core::FramePreps;
use voltrack::io::{AnchorSpec, Calibration, JointCalibration, MemorySource};
use voltrack::prelude::*;
use voltrack::spatial::TriangleBvh;
use voltrack::track::anchored::Surface;

/// A closed, lumpy ellipsoid (no symmetry a registration could slide along),
/// tessellated with `rings` × `sectors` quads whose seam starts at `phase`.
fn body(rings: usize, sectors: usize, phase: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let surface = |theta: f32, phi: f32| {
        let bump =
            1.0 + 0.08 * (3.0 * phi).sin() * (2.0 * theta).sin() + 0.05 * (5.0 * theta).cos();
        Vec3::new(
            0.25 * theta.sin() * phi.cos(),
            0.5 * theta.cos(),
            0.18 * theta.sin() * phi.sin(),
        ) * bump
    };
    let mut positions = vec![surface(0.0, 0.0)];
    for r in 1..rings {
        let theta = std::f32::consts::PI * r as f32 / rings as f32;
        for s in 0..sectors {
            let phi = phase + std::f32::consts::TAU * s as f32 / sectors as f32;
            positions.push(surface(theta, phi));
        }
    }
    positions.push(surface(std::f32::consts::PI, 0.0));
    let south = (positions.len() - 1) as u32;
    let at = |r: usize, s: usize| (1 + (r - 1) * sectors + s % sectors) as u32;
    let mut triangles = Vec::new();
    for s in 0..sectors {
        triangles.push([0, at(1, s + 1), at(1, s)]);
        triangles.push([south, at(rings - 1, s), at(rings - 1, s + 1)]);
    }
    for r in 1..rings - 1 {
        for s in 0..sectors {
            triangles.push([at(r, s), at(r, s + 1), at(r + 1, s + 1)]);
            triangles.push([at(r, s), at(r + 1, s + 1), at(r + 1, s)]);
        }
    }
    (positions, triangles)
}

fn frame(positions: Vec<Vec3>, triangles: Vec<[u32; 3]>, index: usize, key: u64) -> MeshFrame {
    MeshFrame {
        positions,
        triangles,
        topology: TopologyKey(key),
        frame_index: index,
        time_s: index as f64 / 30.0,
        origin: format!("frame {index}"),
    }
}

fn calibration(a: AnchorSpec, b: AnchorSpec) -> Calibration {
    Calibration {
        joints: vec![JointCalibration::new("joint", a, b)],
        frame1: Vec::new(),
    }
}

fn track(frames: Vec<MeshFrame>, calibration: Calibration) -> Trajectories {
    TrackerBuilder::new(MemorySource::new(frames, 30.0), calibration)
        .method(Method::Anchored)
        .prefetch(false)
        .build()
        .unwrap()
        .run()
        .unwrap()
}

#[test]
fn a_deformation_without_rebuilds_carries_points_exactly() {
    let (rest, triangles) = body(24, 32, 0.0);
    // A non-rigid deformation: a twist about y that grows, and a bulge.
    let frames: Vec<MeshFrame> = (0..20)
        .map(|i| {
            let t = i as f32 / 19.0;
            let moved = rest
                .iter()
                .map(|&p| {
                    let twist = Quat::from_rotation_y(0.6 * t * p.y);
                    twist * (p * (1.0 + 0.1 * t * p.y)) + Vec3::new(0.2 * t, 0.0, 0.0)
                })
                .collect();
            frame(moved, triangles.clone(), i, 1)
        })
        .collect();
    let (va, vb) = (100u32, 400u32);
    let run = track(
        frames.clone(),
        calibration(AnchorSpec::Vertex(va), AnchorSpec::Vertex(vb)),
    );
    for (keys, f) in run.joints[0].pairs[0].iter().zip(&frames) {
        assert_eq!(
            keys.positions[0], f.positions[va as usize],
            "frame {}",
            f.frame_index
        );
        assert_eq!(
            keys.positions[1], f.positions[vb as usize],
            "frame {}",
            f.frame_index
        );
        assert_eq!(keys.confidences, [1.0, 1.0]);
    }
}

#[test]
fn vertex_noise_does_not_tear_the_anchor_triangles() {
    // The deformation above on a finer body, with every vertex jittered on
    // every frame by up to 3 mm a coordinate (on a 1 m body), as a
    // reconstruction's vertices are: edges of about 2 cm then change by up
    // to 12 mm a frame, over a third of some, which a fixed tear test would
    // take for torn triangles. No triangle tears, so every point rides
    // its vertex exactly, noise and all.
    let (rest, triangles) = body(48, 64, 0.0);
    let jitter = |frame: usize, vertex: usize, axis: usize| {
        let mut h = (frame * 7919 + vertex * 104_729 + axis * 1_299_709) as u64;
        h ^= h >> 33;
        h = h.wrapping_mul(0xff51_afd7_ed55_8ccd);
        h ^= h >> 33;
        0.003 * (2.0 * (h % 10_000) as f32 / 10_000.0 - 1.0)
    };
    let frames: Vec<MeshFrame> = (0..20)
        .map(|i| {
            let t = i as f32 / 19.0;
            let moved = rest
                .iter()
                .enumerate()
                .map(|(v, &p)| {
                    let twist = Quat::from_rotation_y(0.6 * t * p.y);
                    let noise = Vec3::new(jitter(i, v, 0), jitter(i, v, 1), jitter(i, v, 2));
                    twist * (p * (1.0 + 0.1 * t * p.y)) + Vec3::new(0.2 * t, 0.0, 0.0) + noise
                })
                .collect();
            frame(moved, triangles.clone(), i, 1)
        })
        .collect();
    let pairs: Vec<(u32, u32)> = (0..6).map(|k| (300 + 400 * k, 330 + 400 * k)).collect();
    let calibration = Calibration {
        joints: pairs
            .iter()
            .enumerate()
            .map(|(k, &(a, b))| {
                JointCalibration::new(
                    format!("joint{k}"),
                    AnchorSpec::Vertex(a),
                    AnchorSpec::Vertex(b),
                )
            })
            .collect(),
        frame1: Vec::new(),
    };
    let run = track(frames.clone(), calibration);
    for (joint, &(va, vb)) in run.joints.iter().zip(&pairs) {
        for (keys, f) in joint.pairs[0].iter().zip(&frames) {
            let frame = f.frame_index;
            assert_eq!(keys.positions[0], f.positions[va as usize], "frame {frame}");
            assert_eq!(keys.positions[1], f.positions[vb as usize], "frame {frame}");
        }
    }
}

/// The body's rotation and shift at frame `i`: moving and turning.
fn rigid_motion(i: usize) -> (Quat, Vec3) {
    let t = i as f32;
    (
        Quat::from_rotation_y(0.035 * t) * Quat::from_rotation_x(0.01 * t),
        Vec3::new(0.012 * t, 0.004 * t, -0.006 * t),
    )
}

/// 36 frames of the body under [`rigid_motion`], rebuilt every 3 frames
/// with another tessellation.
fn rigidly_moving_rebuilt_body() -> Vec<MeshFrame> {
    let tessellations = [
        (60, 80, 0.0),
        (57, 86, 0.011),
        (63, 77, 0.037),
        (59, 83, 0.023),
    ];
    let mut frames = Vec::new();
    for i in 0..36 {
        let segment = i / 3;
        let (rings, sectors, phase) = tessellations[segment % tessellations.len()];
        let (rest, triangles) = body(rings, sectors, phase);
        let (rotation, shift) = rigid_motion(i);
        let moved = rest.iter().map(|&p| rotation * p + shift).collect();
        frames.push(frame(moved, triangles, i, segment as u64));
    }
    frames
}

#[test]
fn a_rigidly_moving_body_keeps_its_points_across_rebuilds() {
    let frames = rigidly_moving_rebuilt_body();
    let (rest0, _) = body(60, 80, 0.0);
    let (a0, b0) = (rest0[1500], rest0[3100]);
    let run = track(
        frames.clone(),
        calibration(AnchorSpec::Vertex(1500), AnchorSpec::Vertex(3100)),
    );
    let mut worst = 0.0f32;
    for (i, keys) in run.joints[0].pairs[0].iter().enumerate() {
        let (rotation, shift) = rigid_motion(i);
        for (k, p0) in [a0, b0].into_iter().enumerate() {
            let truth = rotation * p0 + shift;
            worst = worst.max(keys.positions[k].distance(truth));
        }
    }
    // The body is 1 m tall with facets of about 2 cm: tessellations differ
    // by about a millimetre, and the points must stay within a few of that
    // over 11 rebuilds (the published method is centimetres off here).
    assert!(worst < 0.003, "worst point error {worst} m");
}

#[test]
fn work_done_as_frames_are_decoded_changes_nothing_in_the_results() {
    // The index and the vertex adjacency of each rebuild are built by the
    // stages' preps: on a background thread, on the pipeline's thread, or
    // (preps removed) by the stages themselves. All three must agree to the bit.
    let run = |prefetch: bool, keep_preps: bool| {
        let mut tracker = TrackerBuilder::new(
            MemorySource::new(rigidly_moving_rebuilt_body(), 30.0),
            calibration(AnchorSpec::Vertex(1500), AnchorSpec::Vertex(3100)),
        )
        .method(Method::Anchored)
        .prefetch(prefetch)
        .build()
        .unwrap();
        let mut preps = tracker
            .pipeline_mut()
            .world_mut()
            .resource_mut::<FramePreps>();
        assert_eq!(preps.len(), 2, "the index and adjacency preps");
        if !keep_preps {
            preps.take();
        }
        tracker.run().unwrap()
    };
    let background = run(true, true);
    assert_eq!(background, run(false, true));
    assert_eq!(background, run(true, false));
}

#[test]
fn normal_aware_snapping_keeps_the_wrist_on_the_arm() {
    // The arm's underside (normal −y) 4 mm above the torso's top (normal +y).
    let square = |y: f32, down: bool, offset: u32| {
        let p = vec![
            Vec3::new(-0.1, y, -0.1),
            Vec3::new(0.1, y, -0.1),
            Vec3::new(0.1, y, 0.1),
            Vec3::new(-0.1, y, 0.1),
        ];
        let t = if down {
            vec![
                [offset, offset + 1, offset + 2],
                [offset, offset + 2, offset + 3],
            ]
        } else {
            vec![
                [offset, offset + 2, offset + 1],
                [offset, offset + 3, offset + 2],
            ]
        };
        (p, t)
    };
    let (mut positions, mut triangles) = square(0.0, false, 0);
    let (arm_p, arm_t) = square(0.004, true, 4);
    positions.extend(arm_p);
    triangles.extend(arm_t);
    let mesh = frame(positions, triangles, 0, 0);
    let index = TriangleBvh::build(&mesh.positions, &mesh.triangles).unwrap();
    let surface = Surface {
        mesh: &mesh,
        index: &index,
    };
    // The query is nearer the torso, but a wrist point faces down.
    let query = Vec3::new(0.01, 0.001, 0.02);
    let snap = surface
        .snap_with_normal(query, -Vec3::Y, 0.3, 0.02)
        .unwrap();
    assert!(
        (snap.point.y - 0.004).abs() < 1e-6,
        "snapped to {}",
        snap.point
    );
    assert!(snap.normal_cos > 0.99);
    // Without the normal it would have taken the torso.
    let plain = surface
        .snap_with_normal(query, Vec3::ZERO, 0.3, 0.02)
        .unwrap();
    assert!(plain.point.y.abs() < 1e-6);
}

#[test]
fn a_point_whose_surface_rides_off_is_put_back_beside_its_partner() {
    // A limb with a coincident disc of surface around point a's vertex, as
    // when a rebuild merges the hand with the hip: from frame 3 the disc
    // moves away from the limb 4 cm a frame, as the hip does when the arm
    // swings off it, and a point anchored on it goes with it.
    let (limb, limb_triangles) = body(24, 32, 0.0);
    let at = |r: usize, s: usize| 1 + (r - 1) * 32 + s;
    let (va, vb) = (at(12, 8), at(12, 24));
    let near: Vec<usize> = (0..limb.len())
        .filter(|&v| limb[v].distance(limb[va]) < 0.1)
        .collect();
    let disc_of = |v: usize| near.iter().position(|&n| n == v);
    let disc_triangles: Vec<[u32; 3]> = limb_triangles
        .iter()
        .filter_map(|t| {
            let m = t.map(|v| disc_of(v as usize));
            Some([m[0]?, m[1]?, m[2]?].map(|k| (limb.len() + k) as u32))
        })
        .collect();
    assert!(disc_triangles.len() >= 6);
    let disc_a = (limb.len() + disc_of(va).unwrap()) as u32;
    let motion = |i: usize| Quat::from_rotation_y(0.03 * i as f32);
    let frames: Vec<MeshFrame> = (0..12usize)
        .map(|i| {
            let slide = Vec3::new(0.0, 0.0, 0.04 * i.saturating_sub(2) as f32);
            let mut positions: Vec<Vec3> = limb.iter().map(|&p| motion(i) * p).collect();
            positions.extend(near.iter().map(|&v| motion(i) * limb[v] + slide));
            let mut triangles = limb_triangles.clone();
            triangles.extend(&disc_triangles);
            frame(positions, triangles, i, 1)
        })
        .collect();
    let mut calibration = calibration(AnchorSpec::Vertex(disc_a), AnchorSpec::Vertex(vb as u32));
    // A parent joint higher up tells which point of the pair left the limb.
    let parent = JointCalibration::new(
        "parent",
        AnchorSpec::Vertex(at(4, 8) as u32),
        AnchorSpec::Vertex(at(4, 24) as u32),
    );
    calibration.joints.insert(0, parent);
    calibration.joints[1].parent = Some("parent".into());
    let run = track(frames, calibration);
    let joint = &run.joints[1];
    let mut held = 0;
    for (i, keys) in joint.pairs[0].iter().enumerate() {
        let truth = motion(i) * limb[va];
        let error = keys.positions[0].distance(truth);
        // Facets are about 5 cm: the point is put back within one.
        assert!(error < 0.05, "frame {i}: point a is {error} m off");
        if keys.confidences[0] <= 0.4 {
            held += 1;
        }
    }
    // The slide is 36 cm by the end; the frames it was held on say so.
    assert!(held >= 1, "no frame was marked as held");
}

/// A smooth open tube along y, 1 m long and 5 cm in radius, as `rings` ×
/// `sectors` quads whose seam starts at `phase`: nothing on its middle
/// tells a registration where along it a patch is.
fn tube(rings: usize, sectors: usize, phase: f32) -> (Vec<Vec3>, Vec<[u32; 3]>) {
    let mut positions = Vec::new();
    for r in 0..=rings {
        let y = -0.5 + r as f32 / rings as f32;
        for s in 0..sectors {
            let phi = phase + std::f32::consts::TAU * s as f32 / sectors as f32;
            positions.push(Vec3::new(0.05 * phi.cos(), y, 0.05 * phi.sin()));
        }
    }
    let at = |r: usize, s: usize| (r * sectors + s % sectors) as u32;
    let mut triangles = Vec::new();
    for r in 0..rings {
        for s in 0..sectors {
            triangles.push([at(r, s), at(r + 1, s + 1), at(r, s + 1)]);
            triangles.push([at(r, s), at(r + 1, s), at(r + 1, s + 1)]);
        }
    }
    (positions, triangles)
}

#[test]
fn a_slide_no_registration_can_see_is_flagged_and_a_seen_motion_is_not() {
    // Rebuilt every frame and swinging: the prediction (the last frame's
    // motion) errs every frame, across the tube, which the patch sees and
    // corrects, and along it, which it cannot.
    let shift = |i: usize| {
        let swing = (std::f32::consts::TAU * i as f32 / 30.0).sin();
        Vec3::new(0.04 * swing, 0.04 * swing, 0.0)
    };
    let frames: Vec<MeshFrame> = (0..60)
        .map(|i| {
            let (positions, triangles) = tube(100 + i % 7, 40 + i % 5, 0.013 * i as f32);
            let moved = positions.iter().map(|&p| p + shift(i)).collect();
            frame(moved, triangles, i, i as u64)
        })
        .collect();
    let (positions0, _) = tube(100, 40, 0.0);
    let (a, b) = (50 * 40, 50 * 40 + 20);
    let run = track(
        frames,
        calibration(AnchorSpec::Vertex(a), AnchorSpec::Vertex(b)),
    );
    let keys = &run.joints[0].pairs[0];
    let error = |i: usize, k: usize| {
        let truth = positions0[[a, b][k] as usize] + shift(i);
        keys[i].positions[k].distance(truth)
    };
    let mut flagged_far = 0;
    let mut far = 0;
    for (i, key) in keys.iter().enumerate() {
        for k in 0..2 {
            if error(i, k) > 0.01 {
                far += 1;
                flagged_far += usize::from(key.flagged[k]);
            }
        }
    }
    let last = keys.last().unwrap();
    let last_errors = [error(keys.len() - 1, 0), error(keys.len() - 1, 1)];
    assert!(
        far > 0,
        "the points were expected to slide: {last_errors:?}"
    );
    assert_eq!(
        flagged_far, far,
        "every point more than 1 cm off (1 % of the body) is flagged; last frame: errors {last_errors:?}, confidences {:?}",
        last.confidences
    );

    // The lumpy body, moved rigidly and rebuilt every three frames: each
    // registration sees every motion, and no point is flagged.
    let run = track(
        rigidly_moving_rebuilt_body(),
        calibration(AnchorSpec::Vertex(1500), AnchorSpec::Vertex(3100)),
    );
    for key in &run.joints[0].pairs[0] {
        assert_eq!(
            key.flagged,
            [false, false],
            "frame {}: {:?}",
            key.frame,
            key.confidences
        );
    }
}
