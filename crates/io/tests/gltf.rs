//! glTF loading, animation sampling and skinning, checked against values
//! computed here from the files' own data.

use std::path::{Path, PathBuf};

use glam::{Mat4, Quat, Vec3};
use voltrack_io::FrameSource;
use voltrack_io::gltf::{Character, GltfSource};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/gltf")
        .join(name)
}

fn close(a: Vec3, b: Vec3, tol: f32) -> bool {
    (a - b).length() <= tol
}

/// RiggedSimple by hand: read vertex, joints, weights, inverse binds and the
/// animation keys with the gltf crate directly, build each joint's world
/// matrix from the node matrices and the key's TRS, and blend.
#[test]
fn rigged_simple_skinning_matches_a_hand_computed_vertex() {
    let path = fixture("RiggedSimple.glb");
    let bytes = std::fs::read(&path).unwrap();
    let g = gltf::Gltf::from_slice(&bytes).unwrap();
    let blob = g.blob.clone().unwrap();
    let get = |_: gltf::Buffer<'_>| Some(blob.as_slice());
    let doc = &g.document;
    let node = |i: usize| doc.nodes().nth(i).unwrap();
    let mesh_node = doc.nodes().find(|n| n.skin().is_some()).unwrap();
    let skin = mesh_node.skin().unwrap();
    let prim = mesh_node.mesh().unwrap().primitives().next().unwrap();
    let reader = prim.reader(get);
    let positions: Vec<[f32; 3]> = reader.read_positions().unwrap().collect();
    let joints: Vec<[u16; 4]> = reader.read_joints(0).unwrap().into_u16().collect();
    let weights: Vec<[f32; 4]> = reader.read_weights(0).unwrap().into_f32().collect();
    let ibm: Vec<Mat4> = skin
        .reader(get)
        .read_inverse_bind_matrices()
        .unwrap()
        .map(|m| Mat4::from_cols_array_2d(&m))
        .collect();
    // A vertex that both bones move.
    let v = (0..positions.len())
        .find(|&i| weights[i][0] > 0.1 && weights[i][1] > 0.1)
        .unwrap();

    // Key 20 of the animation; all three channels (on Bone.001) share its times.
    let key = 20;
    let anim = doc.animations().next().unwrap();
    let mut time = 0.0;
    let mut t = None;
    let mut r = None;
    let mut s = None;
    for ch in anim.channels() {
        assert_eq!(ch.target().node().index(), 4);
        let rd = ch.reader(get);
        time = rd.read_inputs().unwrap().nth(key).unwrap();
        use gltf::animation::util::ReadOutputs::*;
        match rd.read_outputs().unwrap() {
            Translations(it) => t = it.clone().nth(key),
            Rotations(it) => r = it.into_f32().nth(key),
            Scales(it) => s = it.clone().nth(key),
            MorphTargetWeights(_) => unreachable!(),
        }
    }
    let bone001_local = Mat4::from_scale_rotation_translation(
        Vec3::from(s.unwrap()),
        Quat::from_array(r.unwrap()),
        Vec3::from(t.unwrap()),
    );
    let matrix = |i: usize| match node(i).transform() {
        gltf::scene::Transform::Matrix { matrix } => Mat4::from_cols_array_2d(&matrix),
        _ => panic!("node {i} is expected to hold a matrix"),
    };
    // Z_UP (0) -> Armature (1) -> Bone (3) -> Bone.001 (4).
    let bone_world = matrix(0) * matrix(1) * matrix(3);
    let bone001_world = bone_world * bone001_local;
    let joint_world = |j: u16| match skin.joints().nth(usize::from(j)).unwrap().index() {
        3 => bone_world,
        4 => bone001_world,
        other => panic!("unexpected joint node {other}"),
    };
    let p = Vec3::from(positions[v]);
    let wsum: f32 = weights[v].iter().sum();
    let mut expected = Vec3::ZERO;
    for k in 0..4 {
        let w = weights[v][k] / wsum;
        if w > 0.0 {
            let j = joints[v][k];
            expected += (joint_world(j) * ibm[usize::from(j)]).transform_point3(p) * w;
        }
    }

    let character = Character::load(&path).unwrap();
    let pose = character.pose_at_clip_time(time);
    let mut posed = Vec::new();
    character.posed_positions(&pose, &mut posed);
    assert_eq!(posed.len(), positions.len());
    assert!(
        close(posed[v], expected, 1e-5),
        "{} vs {expected}",
        posed[v]
    );
    // The bend must actually move the vertex away from its rest place.
    let rest = character.pose_at_clip_time(-1.0);
    let mut rest_posed = Vec::new();
    character.posed_positions(&rest, &mut rest_posed);
    let first_key_moved = (posed[v] - rest_posed[v]).length();
    assert!(
        first_key_moved > 1e-3,
        "vertex {v} did not move ({first_key_moved})"
    );

    // Joint truth: node origins in world space.
    let names = character.joint_names();
    assert_eq!(names, ["Bone", "Bone.001"]);
    let jp = character.joint_positions(&pose);
    assert!(close(jp[1], bone001_world.w_axis.truncate(), 1e-5));
    assert_eq!(character.joint_parents(), vec![None, Some(0)]);
}

/// A one-triangle file with a STEP translation, LINEAR rotation, CUBICSPLINE
/// scale and a LINEAR morph-weight channel, under a translated parent.
fn write_tiny(dir: &Path) -> PathBuf {
    let mut bin: Vec<f32> = Vec::new();
    bin.extend([0., 0., 0., 1., 0., 0., 0., 1., 0.]); // positions @0
    bin.extend([0., 0., 1., 0., 0., 1., 0., 0., 1.]); // morph target @36
    bin.extend([0., 1., 2.]); // times @72
    bin.extend([1., 0., 0., 2., 0., 0., 3., 0., 0.]); // step translations @84
    let q1 = Quat::from_rotation_z(1.0);
    let q2 = Quat::from_rotation_z(2.0);
    bin.extend([0., 0., 0., 1.]); // linear rotations @120
    bin.extend(q1.to_array());
    bin.extend(q2.to_array());
    // cubic scale @168: per key in-tangent, value, out-tangent
    bin.extend([0., 0., 0., 1., 1., 1., 2., 0., 0.]);
    bin.extend([0., 4., 0., 3., 1., 1., 0., 0., 0.]);
    bin.extend([0., 0., 0., 1., 1., 1., 0., 0., 0.]);
    bin.extend([0., 1., 0.5]); // weights @276
    let bytes: Vec<u8> = bin.iter().flat_map(|f| f.to_le_bytes()).collect();
    assert_eq!(bytes.len(), 288);
    std::fs::write(dir.join("tiny.bin"), &bytes).unwrap();
    let views: Vec<String> = [
        (0, 36),
        (36, 36),
        (72, 12),
        (84, 36),
        (120, 48),
        (168, 108),
        (276, 12),
    ]
    .iter()
    .map(|(o, l)| format!(r#"{{"buffer":0,"byteOffset":{o},"byteLength":{l}}}"#))
    .collect();
    let json = format!(
        r#"{{
  "asset": {{"version": "2.0"}},
  "scene": 0,
  "scenes": [{{"nodes": [0]}}],
  "nodes": [
    {{"name": "parent", "translation": [10, 0, 0], "children": [1]}},
    {{"name": "tri", "mesh": 0}}
  ],
  "meshes": [{{"primitives": [{{"attributes": {{"POSITION": 0}}, "targets": [{{"POSITION": 1}}]}}], "weights": [0]}}],
  "buffers": [{{"uri": "tiny.bin", "byteLength": 288}}],
  "bufferViews": [{views}],
  "accessors": [
    {{"bufferView": 0, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0,0,0], "max": [1,1,0]}},
    {{"bufferView": 1, "componentType": 5126, "count": 3, "type": "VEC3", "min": [0,0,1], "max": [0,0,1]}},
    {{"bufferView": 2, "componentType": 5126, "count": 3, "type": "SCALAR", "min": [0], "max": [2]}},
    {{"bufferView": 3, "componentType": 5126, "count": 3, "type": "VEC3"}},
    {{"bufferView": 4, "componentType": 5126, "count": 3, "type": "VEC4"}},
    {{"bufferView": 5, "componentType": 5126, "count": 9, "type": "VEC3"}},
    {{"bufferView": 6, "componentType": 5126, "count": 3, "type": "SCALAR"}}
  ],
  "animations": [{{
    "name": "wiggle",
    "samplers": [
      {{"input": 2, "output": 3, "interpolation": "STEP"}},
      {{"input": 2, "output": 4, "interpolation": "LINEAR"}},
      {{"input": 2, "output": 5, "interpolation": "CUBICSPLINE"}},
      {{"input": 2, "output": 6, "interpolation": "LINEAR"}}
    ],
    "channels": [
      {{"sampler": 0, "target": {{"node": 1, "path": "translation"}}}},
      {{"sampler": 1, "target": {{"node": 1, "path": "rotation"}}}},
      {{"sampler": 2, "target": {{"node": 1, "path": "scale"}}}},
      {{"sampler": 3, "target": {{"node": 1, "path": "weights"}}}}
    ]
  }}]
}}"#,
        views = views.join(",")
    );
    let path = dir.join("tiny.gltf");
    std::fs::write(&path, json).unwrap();
    path
}

/// Expected vertex 1 (at (1,0,0), morph +z) of the tiny file at clip time `t`,
/// from the given local TRS and weight.
fn tiny_vertex1(t: Vec3, r: Quat, s: Vec3, w: f32) -> Vec3 {
    let local = Mat4::from_scale_rotation_translation(s, r, t);
    (Mat4::from_translation(Vec3::new(10., 0., 0.)) * local).transform_point3(Vec3::new(1., 0., w))
}

#[test]
fn every_interpolation_mode_at_and_between_keys() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiny(dir.path());
    let c = Character::load(&path).unwrap();
    assert_eq!(c.clip_names(), ["wiggle"]);
    let mut out = Vec::new();
    let q1 = Quat::from_rotation_z(1.0);
    let q2 = Quat::from_rotation_z(2.0);

    // At the keys every curve gives its key value.
    for (time, t, r, s, w) in [
        (0.0, Vec3::X, Quat::IDENTITY, Vec3::ONE, 0.0),
        (1.0, 2.0 * Vec3::X, q1, Vec3::new(3., 1., 1.), 1.0),
        (2.0, 3.0 * Vec3::X, q2, Vec3::ONE, 0.5),
    ] {
        c.posed_positions(&c.pose_at_clip_time(time), &mut out);
        let e = tiny_vertex1(t, r, s, w);
        assert!(close(out[1], e, 1e-5), "t={time}: {} vs {e}", out[1]);
    }

    // Between keys 0 and 1 at s = 0.25 (dt = 1).
    let u = 0.25f32;
    let step_t = Vec3::X; // STEP holds key 0
    let slerp_r = Quat::from_rotation_z(u * 1.0); // slerp about one axis: angle scales
    // Hermite, x component of scale: p0 = 1, m0 = out-tangent 2, p1 = 3, m1 = in-tangent 0;
    // y component: p0 = 1, m0 = 0, p1 = 1, m1 = in-tangent 4.
    let h = |p0: f32, m0: f32, p1: f32, m1: f32| {
        let (u2, u3) = (u * u, u * u * u);
        (2. * u3 - 3. * u2 + 1.) * p0
            + (u3 - 2. * u2 + u) * m0
            + (-2. * u3 + 3. * u2) * p1
            + (u3 - u2) * m1
    };
    let cubic_s = Vec3::new(h(1., 2., 3., 0.), h(1., 0., 1., 4.), 1.0);
    let lin_w = 0.25;
    c.posed_positions(&c.pose_at_clip_time(u), &mut out);
    let e = tiny_vertex1(step_t, slerp_r, cubic_s, lin_w);
    assert!(close(out[1], e, 1e-5), "{} vs {e}", out[1]);

    // Between keys 1 and 2 at 1.5: weights linear 1 -> 0.5.
    c.posed_positions(&c.pose_at_clip_time(1.5), &mut out);
    let e = tiny_vertex1(
        2.0 * Vec3::X,
        Quat::from_rotation_z(1.5),
        Vec3::new(h2(3., 0., 1., 0.), h2(1., 0., 1., 0.), 1.0),
        0.75,
    );
    assert!(close(out[1], e, 1e-5), "{} vs {e}", out[1]);

    // Looping: sequence time 2.5 is clip time 0.5.
    let a = c.pose_at(2.5);
    assert!((a.clip_time_s - 0.5).abs() < 1e-6);
}

/// Hermite at s = 0.5.
fn h2(p0: f32, m0: f32, p1: f32, m1: f32) -> f32 {
    0.5 * p0 + 0.125 * m0 + 0.5 * p1 - 0.125 * m1
}

#[test]
fn source_samples_the_clip_with_a_constant_topology() {
    let path = fixture("RiggedFigure.glb");
    let mut source = GltfSource::open(&path, 30.0, Some(5)).unwrap();
    assert_eq!(source.frame_count_hint(), Some(5));
    let character = Character::load(&path).unwrap();
    let mut expected = Vec::new();
    let mut keys = Vec::new();
    let mut n = 0;
    while let Some(frame) = source.next_frame() {
        let frame = frame.unwrap();
        character.posed_positions(&character.pose_at(frame.time_s), &mut expected);
        assert_eq!(frame.positions, expected);
        assert_eq!(frame.triangles, character.triangles());
        keys.push(frame.topology);
        n += 1;
    }
    assert_eq!(n, 5);
    assert!(keys.windows(2).all(|k| k[0] == k[1]));
    // Without a count, one loop of the 1.25 s clip at 30 fps.
    let source = GltfSource::open(&path, 30.0, None).unwrap();
    assert_eq!(source.frame_count_hint(), Some(38));
}

#[test]
fn static_meshes_need_a_frame_count_and_name_what_is_missing() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiny(dir.path());
    // Drop the animation.
    let text = std::fs::read_to_string(&path).unwrap();
    let cut = text.find(",\n  \"animations\"").unwrap();
    let static_path = dir.path().join("static.gltf");
    std::fs::write(&static_path, format!("{}\n}}", &text[..cut])).unwrap();
    let c = Character::load(&static_path).unwrap();
    let e = c.require_skin().unwrap_err().to_string();
    assert!(e.contains("no skin"), "{e}");
    let e = GltfSource::open(&static_path, 30.0, None)
        .unwrap_err()
        .to_string();
    assert!(e.contains("no animation"), "{e}");
    let mut s = GltfSource::open(&static_path, 30.0, Some(3)).unwrap();
    let f0 = s.next_frame().unwrap().unwrap();
    let f2 = s.nth_frame_for_test(1);
    assert_eq!(f0.positions, f2.positions);
    assert_eq!(f0.positions[1], Vec3::new(11., 0., 0.));
}

trait NthFrame {
    fn nth_frame_for_test(&mut self, skip: usize) -> voltrack_core::MeshFrame;
}
impl<S: FrameSource> NthFrame for S {
    fn nth_frame_for_test(&mut self, skip: usize) -> voltrack_core::MeshFrame {
        for _ in 0..skip {
            self.next_frame().unwrap().unwrap();
        }
        self.next_frame().unwrap().unwrap()
    }
}

#[test]
fn broken_files_are_errors_not_panics() {
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiny(dir.path());
    // The .bin is shorter than declared.
    std::fs::write(dir.path().join("tiny.bin"), [0u8; 100]).unwrap();
    let e = Character::load(&path).unwrap_err().to_string();
    assert!(e.contains("declares 288 bytes"), "{e}");
    let e = Character::from_slice(b"not gltf", Path::new("x.glb"))
        .unwrap_err()
        .to_string();
    assert!(e.starts_with("x.glb"), "{e}");
    // Truncated GLB.
    let bytes = std::fs::read(fixture("RiggedSimple.glb")).unwrap();
    assert!(Character::from_slice(&bytes[..bytes.len() / 2], Path::new("cut.glb")).is_err());
}

#[test]
fn cesium_man_has_nineteen_joints_and_walks() {
    let c = Character::load(&fixture("CesiumMan.glb")).unwrap();
    assert_eq!(c.joint_names().len(), 19);
    assert_eq!(c.vertex_count(), 3273);
    assert_eq!(c.triangles().len(), 4672);
    let a = c.joint_positions(&c.pose_at(0.0));
    let b = c.joint_positions(&c.pose_at(0.5));
    assert!(a.iter().zip(&b).any(|(a, b)| (*a - *b).length() > 0.05));
}

#[test]
fn rotating_a_joint_subtree_turns_what_hangs_below_it() {
    let c = Character::load(&fixture("RiggedSimple.glb")).unwrap();
    let pose = c.pose_at(0.4);
    let mut before = Vec::new();
    c.posed_positions(&pose, &mut before);
    let joints = c.joint_positions(&pose);
    let turn = Quat::from_axis_angle(Vec3::new(0.3, 0.9, 0.1).normalize(), 0.7);

    // The root carries everything: the whole surface turns rigidly about it.
    let mut whole = pose.clone();
    c.rotate_joint_subtree(&mut whole, 0, turn);
    let mut after = Vec::new();
    c.posed_positions(&whole, &mut after);
    for (b, a) in before.iter().zip(&after) {
        let expected = joints[0] + turn * (*b - joints[0]);
        assert!(a.distance(expected) < 1e-4, "{a} vs {expected}");
    }

    // The child bone: the root stays, the child joint is the pivot, and some of the surface moves.
    let mut child = pose.clone();
    c.rotate_joint_subtree(&mut child, 1, turn);
    let moved_joints = c.joint_positions(&child);
    assert!(moved_joints[0].distance(joints[0]) < 1e-6);
    assert!(moved_joints[1].distance(joints[1]) < 1e-6);
    c.posed_positions(&child, &mut after);
    let moved = before
        .iter()
        .zip(&after)
        .filter(|(b, a)| b.distance(**a) > 1e-3)
        .count();
    assert!(
        moved > 0 && moved < before.len(),
        "{moved} of {}",
        before.len()
    );

    // An unknown joint changes nothing.
    let mut none = pose.clone();
    c.rotate_joint_subtree(&mut none, 99, turn);
    c.posed_positions(&none, &mut after);
    assert_eq!(before, after);
}

#[test]
fn an_accessor_of_the_wrong_shape_is_refused_before_it_is_read() {
    // Found by `cargo fuzz run gltf_load`: the gltf crate's weight reader asserted.
    let bytes = std::fs::read(fixture("fuzz/weights-stride-too-small.glb")).unwrap();
    let e = Character::from_slice(&bytes, Path::new("fuzzed.glb"))
        .unwrap_err()
        .to_string();
    assert!(
        e.starts_with("fuzzed.glb: accessor 4: buffer view 2 has a byte stride of 12"),
        "{e}"
    );

    // Also found by fuzzing: a target path the gltf crate does not validate.
    let bytes = std::fs::read(fixture("fuzz/unknown-animation-path.glb")).unwrap();
    let e = Character::from_slice(&bytes, Path::new("fuzzed.glb"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("animates an unknown property"), "{e}");

    // And one that the gltf crate's own validation indexed unchecked.
    let bytes = std::fs::read(fixture("fuzz/position-accessor-out-of-range.glb")).unwrap();
    let e = Character::from_slice(&bytes, Path::new("fuzzed.glb"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("attribute Positions names accessor"), "{e}");

    // The tiny file with its rotation keys declared VEC3: named, not read.
    let dir = tempfile::tempdir().unwrap();
    let path = write_tiny(dir.path());
    let json = std::fs::read_to_string(&path).unwrap();
    let bad = json.replacen(
        r#"{"bufferView": 4, "componentType": 5126, "count": 3, "type": "VEC4"}"#,
        r#"{"bufferView": 4, "componentType": 5126, "count": 4, "type": "VEC3"}"#,
        1,
    );
    assert_ne!(bad, json);
    std::fs::write(&path, bad).unwrap();
    let e = Character::load(&path).unwrap_err().to_string();
    assert!(
        e.contains("accessor 4 (values of animation 0 channel 1) is Vec3 of F32"),
        "{e}"
    );

    // A channel aimed at a node that does not exist.
    let json = std::fs::read_to_string(&path).unwrap();
    let fixed = json.replacen(
        r#""count": 4, "type": "VEC3"}"#,
        r#""count": 3, "type": "VEC4"}"#,
        1,
    );
    let bad = fixed.replacen(r#""node": 1"#, r#""node": 7"#, 1);
    assert_ne!(bad, fixed);
    std::fs::write(&path, bad).unwrap();
    let e = Character::load(&path).unwrap_err().to_string();
    assert!(
        e.contains("targets node 7, but the file has 2 nodes"),
        "{e}"
    );
}
