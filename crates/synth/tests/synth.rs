//! End-to-end checks of synthesised sequences on the RiggedFigure fixture.

use std::path::{Path, PathBuf};

use glam::Vec3;
use voltrack_io::gltf::Character;
use voltrack_io::{AnchorSpec, Calibration, FrameSource, ObjSequence, read_obj};
use voltrack_spatial::{BruteForceIndex, SurfaceQuery};
use voltrack_synth::pseudo_normals::PseudoNormals;
use voltrack_synth::remesh::{remesh_at, weld};
use voltrack_synth::{Segmenting, SynthError, SynthOptions, synthesize};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../io/tests/fixtures/gltf")
        .join(name)
}

fn small(segmenting: Segmenting) -> SynthOptions {
    SynthOptions {
        frames: 6,
        segmenting,
        triangle_target: 3000,
        ..SynthOptions::default()
    }
}

/// The character's posed surface at frame `f`, scaled like the output.
fn source_at(c: &Character, f: usize, fps: f64, scale: f32) -> Vec<Vec3> {
    let mut p = Vec::new();
    c.posed_positions(&c.pose_at(f as f64 / fps), &mut p);
    p.iter().map(|v| *v * scale).collect()
}

fn read_csv(path: &Path) -> Vec<Vec<String>> {
    std::fs::read_to_string(path)
        .unwrap()
        .lines()
        .map(|l| l.split(',').map(str::to_owned).collect())
        .collect()
}

#[test]
fn remeshed_segments_lie_on_the_source_and_change_topology() {
    let c = Character::load(&fixture("RiggedFigure.glb")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let options = small(Segmenting::Fixed(2));
    let summary = synthesize(&c, &options, dir.path()).unwrap();
    assert_eq!(summary.segment_starts, [0, 2, 4]);
    for &n in &summary.triangle_counts {
        let error = (n as f64 - 3000.0).abs() / 3000.0;
        assert!(error <= 0.10, "{n} triangles for a 3000 target");
    }
    assert!(
        summary.vertex_counts.windows(2).all(|w| w[0] != w[1]),
        "{:?}",
        summary.vertex_counts
    );
    assert!((summary.height_m - 1.75).abs() < 1e-4);

    let mut seq = ObjSequence::open(&dir.path().join("mesh"), 30.0).unwrap();
    let mut topologies = Vec::new();
    for f in 0..options.frames {
        let frame = seq.next_frame().unwrap().unwrap();
        let source = source_at(&c, f, 30.0, summary.scale);
        let surface = BruteForceIndex::new(&source, c.triangles()).unwrap();
        // Every vertex on the posed source surface (to float precision, in metres).
        let worst = frame
            .positions
            .iter()
            .map(|p| surface.distance_to_point(*p))
            .fold(0.0f32, f32::max);
        assert!(
            worst < 2e-5,
            "frame {f}: a vertex is {worst} m off the source surface"
        );
        if summary.segment_starts.contains(&f) {
            // Closed like a capture's hull: no edge borders a single triangle.
            let mut uses = std::collections::HashMap::new();
            for t in &frame.triangles {
                for k in 0..3 {
                    let (a, b) = (t[k], t[(k + 1) % 3]);
                    *uses.entry((a.min(b), a.max(b))).or_insert(0u32) += 1;
                }
            }
            let open = uses.values().filter(|&&n| n % 2 == 1).count();
            assert_eq!(open, 0, "frame {f}: {open} edges border one triangle");
            // No new vertex sits on a source vertex.
            let closest = frame
                .positions
                .iter()
                .flat_map(|p| source.iter().map(move |s| (*p - *s).length()))
                .fold(f32::INFINITY, f32::min);
            assert!(
                closest > 1e-5,
                "frame {f}: a vertex coincides with a source vertex ({closest})"
            );
        }
        topologies.push(frame.topology);
    }
    assert!(seq.next_frame().is_none());
    // Connectivity changes exactly at segment starts.
    assert_eq!(topologies[0], topologies[1]);
    assert_ne!(topologies[1], topologies[2]);
    assert_ne!(topologies[3], topologies[4]);

    // Truth points: frame 0's equal the calibrated vertices; all lie on the source.
    let calibration = Calibration::load(&dir.path().join("calibration.ron")).unwrap();
    let frame0 = read_obj(&dir.path().join("mesh/frame_00000.obj")).unwrap();
    let points = read_csv(&dir.path().join("truth/points.csv"));
    assert_eq!(
        points[0],
        ["frame", "time", "joint", "point", "x", "y", "z"]
    );
    assert_eq!(
        points.len() - 1,
        options.frames * calibration.joints.len() * 2
    );
    for row in &points[1..] {
        let f: usize = row[0].parse().unwrap();
        let p = Vec3::new(
            row[4].parse().unwrap(),
            row[5].parse().unwrap(),
            row[6].parse().unwrap(),
        );
        let source = source_at(&c, f, 30.0, summary.scale);
        let d = BruteForceIndex::new(&source, c.triangles())
            .unwrap()
            .distance_to_point(p);
        assert!(d < 2e-5, "{row:?} is {d} off the surface");
        if f == 0 {
            let joint = calibration
                .joints
                .iter()
                .find(|j| j.name == row[2])
                .unwrap();
            let AnchorSpec::Vertex(v) = (if row[3] == "a" { joint.a } else { joint.b }) else {
                panic!("synthetic calibrations use vertex ids");
            };
            assert_eq!(frame0.positions[v as usize], p);
        }
    }

    let meta: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("meta.json")).unwrap())
            .unwrap();
    assert_eq!(meta["character"], "RiggedFigure");
    assert_eq!(meta["frames"], 6);
    assert_eq!(meta["segment_length"], 2);
    assert_eq!(meta["segment_starts"], serde_json::json!([0, 2, 4]));
    assert_eq!(meta["triangle_counts"].as_array().unwrap().len(), 3);
    assert_eq!(
        meta["joints"].as_array().unwrap().len(),
        calibration.joints.len()
    );
}

#[test]
fn without_remeshing_truth_follows_the_skinned_source_and_joints_are_complete() {
    let c = Character::load(&fixture("RiggedFigure.glb")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let options = SynthOptions {
        frames: 4,
        segmenting: Segmenting::Off,
        ..SynthOptions::default()
    };
    let summary = synthesize(&c, &options, dir.path()).unwrap();
    assert_eq!(summary.triangle_counts, [c.triangles().len()]);
    let calibration = Calibration::load(&dir.path().join("calibration.ron")).unwrap();
    let points = read_csv(&dir.path().join("truth/points.csv"));
    for row in &points[1..] {
        let f: usize = row[0].parse().unwrap();
        let joint = calibration
            .joints
            .iter()
            .find(|j| j.name == row[2])
            .unwrap();
        let AnchorSpec::Vertex(v) = (if row[3] == "a" { joint.a } else { joint.b }) else {
            panic!("vertex ids expected");
        };
        let p = Vec3::new(
            row[4].parse().unwrap(),
            row[5].parse().unwrap(),
            row[6].parse().unwrap(),
        );
        let skinned = source_at(&c, f, 30.0, summary.scale)[v as usize];
        assert!(
            (p - skinned).length() < 1e-6,
            "frame {f} {row:?} vs {skinned}"
        );
    }
    let joints = read_csv(&dir.path().join("truth/joints.csv"));
    assert_eq!(joints[0], ["frame", "time", "joint", "x", "y", "z"]);
    let names = c.joint_names();
    assert_eq!(joints.len() - 1, 4 * names.len());
    let row = &joints[1 + 3 * names.len() + 5];
    let expected = c.joint_positions(&c.pose_at(3.0 / 30.0))[5] * summary.scale;
    assert_eq!(row[2], names[5]);
    let got = Vec3::new(
        row[3].parse().unwrap(),
        row[4].parse().unwrap(),
        row[5].parse().unwrap(),
    );
    assert_eq!(got, expected);
}

#[test]
fn calibration_midpoints_sit_near_the_true_joint_centres() {
    let c = Character::load(&fixture("RiggedFigure.glb")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let summary = synthesize(&c, &small(Segmenting::Fixed(6)), dir.path()).unwrap();
    assert!(summary.pairs.len() >= 6, "{:?}", summary.pairs);
    for p in &summary.pairs {
        // Limbs of a 1.75 m figure are under 0.15 m thick; the midpoint of a
        // chord across one stays within a few centimetres of the bone.
        assert!(
            p.midpoint_distance < 0.05,
            "{}: {} m",
            p.name,
            p.midpoint_distance
        );
    }
}

#[test]
fn cesium_man_pairs_straddle_its_joints() {
    let c = Character::load(&fixture("CesiumMan.glb")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let options = SynthOptions {
        frames: 1,
        triangle_target: 12_000,
        ..SynthOptions::default()
    };
    let summary = synthesize(&c, &options, dir.path()).unwrap();
    // Elbows, wrists, knees and ankles at least (shoulders and hips too).
    assert!(summary.pairs.len() >= 8, "{:?}", summary.pairs);
    for p in &summary.pairs {
        assert!(
            p.midpoint_distance < 0.02,
            "{}: {} m",
            p.name,
            p.midpoint_distance
        );
    }
    let error = (summary.triangle_counts[0] as f64 - 12_000.0).abs() / 12_000.0;
    assert!(error <= 0.10, "{:?}", summary.triangle_counts);
}

#[test]
fn random_segments_are_seeded_and_recorded() {
    let c = Character::load(&fixture("RiggedFigure.glb")).unwrap();
    let run = |seed: u64| {
        let dir = tempfile::tempdir().unwrap();
        let options = SynthOptions {
            frames: 9,
            seed,
            triangle_target: 1000,
            ..small(Segmenting::Random { min: 2, max: 4 })
        };
        let summary = synthesize(&c, &options, dir.path()).unwrap();
        let meta: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.path().join("meta.json")).unwrap())
                .unwrap();
        assert_eq!(meta["segment_length"], serde_json::json!([2, 4]));
        assert_eq!(
            meta["segment_starts"],
            serde_json::json!(summary.segment_starts)
        );
        let frame0 = std::fs::read_to_string(dir.path().join("mesh/frame_00000.obj")).unwrap();
        (summary.segment_starts, frame0)
    };
    let (a, mesh_a) = run(5);
    let (b, mesh_b) = run(5);
    assert_eq!(a, b);
    assert_eq!(mesh_a, mesh_b, "the same seed gives the same files");
    assert!(
        a.windows(2).all(|w| (2..=4).contains(&(w[1] - w[0]))),
        "{a:?}"
    );
    let (_, mesh_c) = run(6);
    assert_ne!(
        mesh_a, mesh_c,
        "another seed orders the vertices differently"
    );
}

#[test]
fn noise_moves_vertices_by_about_sigma() {
    let c = Character::load(&fixture("RiggedFigure.glb")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let options = SynthOptions {
        frames: 1,
        segmenting: Segmenting::Off,
        noise_sigma_mm: 2.0,
        seed: 9,
        ..SynthOptions::default()
    };
    let summary = synthesize(&c, &options, dir.path()).unwrap();
    let frame0 = read_obj(&dir.path().join("mesh/frame_00000.obj")).unwrap();
    let clean = source_at(&c, 0, 30.0, summary.scale);
    let sq: f64 = frame0
        .positions
        .iter()
        .zip(&clean)
        .map(|(a, b)| f64::from((*a - *b).length_squared()))
        .sum();
    let rms_per_axis_mm = (sq / (3.0 * clean.len() as f64)).sqrt() * 1000.0;
    assert!((rms_per_axis_mm - 2.0).abs() < 0.25, "{rms_per_axis_mm} mm");
}

#[test]
fn oversized_grids_and_unknown_joints_are_refused() {
    let c = Character::load(&fixture("RiggedFigure.glb")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let e = synthesize(
        &c,
        &SynthOptions {
            max_grid_bytes: 1 << 20,
            triangle_target: 2_000_000,
            ..small(Segmenting::Fixed(2))
        },
        dir.path(),
    )
    .unwrap_err();
    assert!(matches!(e, SynthError::GridTooLarge { .. }), "{e}");
    assert!(e.to_string().contains("MiB"), "{e}");
    let e = synthesize(
        &c,
        &SynthOptions {
            joints: Some(vec!["left_elbow".into()]),
            ..small(Segmenting::Off)
        },
        dir.path(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("`left_elbow`") && e.contains("arm_joint_L_2"),
        "{e}"
    );
}

/// Checks a rebuilt mesh is closed (each directed edge once, its reverse once)
/// and encloses `volume` (so it faces outward).
fn assert_closed_outward(m: &voltrack_synth::remesh::Remeshed, volume: f32) {
    let mut edges = std::collections::HashMap::new();
    for tri in &m.triangles {
        for k in 0..3 {
            *edges.entry((tri[k], tri[(k + 1) % 3])).or_insert(0) += 1;
        }
    }
    assert!(
        edges
            .iter()
            .all(|(&(a, b), &c)| c == 1 && edges.get(&(b, a)) == Some(&1))
    );
    let v: f32 = m
        .triangles
        .iter()
        .map(|tri| {
            let [a, b, c] = tri.map(|i| m.positions[i as usize]);
            a.dot(b.cross(c)) / 6.0
        })
        .sum();
    assert!((v - volume).abs() < 0.05 * volume, "{v}");
}

#[test]
fn a_cube_split_along_seams_is_welded_and_rebuilt_closed() {
    // Each face has its own four vertices, as texture seams leave them.
    let corner = |i: u32| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32);
    let faces = [
        [0, 2, 3, 1],
        [4, 5, 7, 6],
        [0, 1, 5, 4],
        [2, 6, 7, 3],
        [0, 4, 6, 2],
        [1, 3, 7, 5],
    ];
    let mut p = Vec::new();
    let mut t = Vec::new();
    for f in faces {
        let base = p.len() as u32;
        p.extend(f.map(corner));
        t.push([base, base + 1, base + 2]);
        t.push([base, base + 2, base + 3]);
    }
    let welded = weld(&p, &t);
    let distinct: std::collections::HashSet<u32> = welded.iter().flatten().copied().collect();
    assert_eq!(distinct.len(), 8);
    let q = BruteForceIndex::new(&p, &t).unwrap();
    let n = PseudoNormals::new(&p, &welded);
    let m = remesh_at(&p, &t, &welded, &q, &n, 0.1, 1 << 30).unwrap();
    assert_closed_outward(&m, 1.0);
}

#[test]
fn surface_nets_of_a_cube_is_closed_and_outward() {
    // A unit cube, 12 triangles, counter-clockwise from outside.
    let p: Vec<Vec3> = (0..8)
        .map(|i| Vec3::new((i & 1) as f32, ((i >> 1) & 1) as f32, ((i >> 2) & 1) as f32))
        .collect();
    let t = vec![
        [0, 2, 1],
        [1, 2, 3],
        [4, 5, 6],
        [5, 7, 6],
        [0, 1, 4],
        [1, 5, 4],
        [2, 6, 3],
        [3, 6, 7],
        [0, 4, 2],
        [2, 4, 6],
        [1, 3, 5],
        [3, 7, 5],
    ];
    let q = BruteForceIndex::new(&p, &t).unwrap();
    let n = PseudoNormals::new(&p, &t);
    let m = remesh_at(&p, &t, &t, &q, &n, 0.1, 1 << 30).unwrap();
    assert_closed_outward(&m, 1.0);
}

fn distance(a: &[String], b: &[String]) -> f32 {
    let p = |r: &[String]| {
        Vec3::new(
            r[4].parse().unwrap(),
            r[5].parse().unwrap(),
            r[6].parse().unwrap(),
        )
    };
    p(a).distance(p(b))
}

#[test]
fn snapped_points_are_the_truth_on_a_mesh_that_is_the_true_surface() {
    let c = Character::load(&fixture("RiggedFigure.glb")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    // No rebuild, no noise: every true point lies on the written mesh, so snapping moves none.
    synthesize(&c, &small(Segmenting::Off), dir.path()).unwrap();
    let truth = read_csv(&dir.path().join("truth/points.csv"));
    let snapped = read_csv(&dir.path().join("truth/snapped_points.csv"));
    assert_eq!(truth.len(), snapped.len());
    assert_eq!(truth[0], snapped[0]);
    for (t, s) in truth[1..].iter().zip(&snapped[1..]) {
        assert_eq!(t[..4], s[..4]);
        assert!(distance(t, s) < 1e-5, "{t:?} vs {s:?}");
    }
}

#[test]
fn rebuild_smoothing_moves_rebuilt_surfaces_off_the_truth_by_seeded_amounts() {
    let c = Character::load(&fixture("RiggedFigure.glb")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let options = SynthOptions {
        rebuild_smoothing_passes: 6,
        seed: 2,
        ..small(Segmenting::Fixed(1))
    };
    let summary = synthesize(&c, &options, dir.path()).unwrap();
    assert_eq!(summary.smoothing_passes.len(), 6);
    assert!(summary.smoothing_passes.iter().all(|&p| p <= 6));
    let distinct: std::collections::BTreeSet<usize> =
        summary.smoothing_passes.iter().copied().collect();
    assert!(distinct.len() > 1, "{:?}", summary.smoothing_passes);
    for (passes, rms) in summary
        .smoothing_passes
        .iter()
        .zip(&summary.rebuild_offset_rms)
    {
        // Under a voxel (some 3 cm at 3,000 triangles; Laplacian shrinking goes with the voxel's
        // square): detail is smoothed, the body keeps its shape.
        assert_eq!(*passes == 0, *rms == 0.0, "{passes} passes, {rms} m");
        assert!(*rms < 0.03, "{rms} m");
    }
    let truth = read_csv(&dir.path().join("truth/points.csv"));
    let snapped = read_csv(&dir.path().join("truth/snapped_points.csv"));
    let worst = truth[1..]
        .iter()
        .zip(&snapped[1..])
        .map(|(t, s)| distance(t, s))
        .fold(0.0f32, f32::max);
    // Under about a voxel (some 3 cm at 3,000 triangles): the corners are rounded off.
    assert!(worst > 1e-4 && worst < 0.05, "{worst} m");
    // The same seed gives the same sequence.
    let again = tempfile::tempdir().unwrap();
    let repeat = synthesize(&c, &options, again.path()).unwrap();
    assert_eq!(repeat.smoothing_passes, summary.smoothing_passes);
}

#[test]
fn contact_brings_the_hands_to_the_body_and_needs_arms() {
    let c = Character::load(&fixture("RiggedFigure.glb")).unwrap();
    let plain = tempfile::tempdir().unwrap();
    let touching = tempfile::tempdir().unwrap();
    let options = small(Segmenting::Fixed(5));
    synthesize(&c, &options, plain.path()).unwrap();
    let contact = SynthOptions {
        contact: true,
        ..options.clone()
    };
    let summary = synthesize(&c, &contact, touching.path()).unwrap();
    assert_eq!(
        summary.contact_shoulders,
        ["arm_joint_L_1", "arm_joint_R_1"]
    );
    assert!(
        summary.contact_touching_share.iter().all(|&s| s > 0.5),
        "{:?}",
        summary.contact_touching_share
    );
    assert!(summary.contact_mean_angle_deg.iter().all(|&a| a > 1.0));
    // The wrists (the last joints of each arm chain) come nearer the hips' vertical axis.
    let spread = |dir: &Path| -> f32 {
        let rows = read_csv(&dir.join("truth/joints.csv"));
        let at = |name: &str| -> Vec3 {
            let r = rows.iter().find(|r| r[0] == "0" && r[2] == name).unwrap();
            Vec3::new(r[3].parse().unwrap(), 0.0, r[5].parse().unwrap())
        };
        let hips = at("torso_joint_1");
        at("arm_joint_L_3").distance(hips) + at("arm_joint_R_3").distance(hips)
    };
    let (before, after) = (spread(plain.path()), spread(touching.path()));
    assert!(after < before - 0.05, "{before} m, then {after} m");
    // The arms touch the body but do not pass through it: the rebuilt surface stays one closed
    // piece about as large as the plain one (merging removes a little of it, piercing would add).
    let area = |dir: &Path| {
        let mesh = read_obj(&dir.join("mesh/frame_00000.obj")).unwrap();
        voltrack_synth::remesh::surface_area(&mesh.positions, &mesh.triangles)
    };
    let (a0, a1) = (area(plain.path()), area(touching.path()));
    assert!(a1 < a0 * 1.02 && a1 > a0 * 0.8, "{a0} m², then {a1} m²");

    let simple = Character::load(&fixture("RiggedSimple.glb")).unwrap();
    let error = synthesize(&simple, &contact, touching.path())
        .unwrap_err()
        .to_string();
    assert!(
        error.contains("needs arms") && error.contains("Bone.001"),
        "{error}"
    );
}

#[test]
fn true_segment_rotations_turn_each_joints_children_with_it() {
    let c = Character::load(&fixture("RiggedFigure.glb")).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let options = SynthOptions {
        frames: 12,
        segmenting: Segmenting::Off,
        ..SynthOptions::default()
    };
    synthesize(&c, &options, dir.path()).unwrap();
    let names = c.joint_names();
    let parents = c.joint_parents();
    let rows = read_csv(&dir.path().join("truth/rotations.csv"));
    assert_eq!(rows[0], ["frame", "time", "joint", "qw", "qx", "qy", "qz"]);
    assert_eq!(rows.len() - 1, options.frames * names.len());
    let joints = read_csv(&dir.path().join("truth/joints.csv"));
    let at = |table: &[Vec<String>], f: usize, j: usize, from: usize| -> Vec<f32> {
        let row = &table[1 + f * names.len() + j];
        assert_eq!(row[2], names[j]);
        row[from..].iter().map(|v| v.parse().unwrap()).collect()
    };
    let mut turned = 0.0f32;
    for f in 0..options.frames {
        for (child, parent) in parents.iter().enumerate() {
            let Some(j) = *parent else { continue };
            let q = at(&rows, f, j, 3);
            let q = glam::Quat::from_xyzw(q[1], q[2], q[3], q[0]);
            assert!((q.length() - 1.0).abs() < 1e-5);
            if f == 0 {
                assert!(q.angle_between(glam::Quat::IDENTITY) < 1e-5);
            }
            let p = |f: usize, k: usize| Vec3::from_slice(&at(&joints, f, k, 3));
            let bone0 = p(0, child) - p(0, j);
            let bone = p(f, child) - p(f, j);
            // The child hangs from the joint's node: its bone turns with the joint's segment.
            assert!(
                (q * bone0 - bone).length() < 1e-4 * bone0.length().max(1e-3) + 1e-5,
                "frame {f}, {} → {}: {bone0} turned {} against {bone}",
                names[j],
                names[child],
                q * bone0
            );
            turned = turned.max(q.angle_between(glam::Quat::IDENTITY));
        }
    }
    assert!(turned > 0.1, "the clip barely moves: {turned} rad");
}
