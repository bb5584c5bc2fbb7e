//! The Alembic reader against archives written by the official Alembic library
//! (`tools/alembic-fixtures/make_fixtures.py`) and against what that library read back
//! from them (the `.json` beside each archive), plus malformed and unsupported files.

use std::path::{Path, PathBuf};
use std::sync::mpsc;
use std::time::Duration;

use serde::Deserialize;
use voltrack_io::{AlembicArchive, AlembicSource, FrameSource, IoError};

#[derive(Deserialize)]
struct Dump {
    meshes: Vec<DumpMesh>,
}

#[derive(Deserialize)]
struct DumpMesh {
    path: String,
    animated: bool,
    samples: Vec<DumpSample>,
}

#[derive(Deserialize)]
struct DumpSample {
    time_s: f64,
    positions: Vec<[f64; 3]>,
    face_counts: Vec<i64>,
    face_indices: Vec<i64>,
}

const FIXTURES: [&str; 9] = [
    "constant_topology",
    "changing_topology",
    "xform_chain",
    "multi_mesh",
    "two_animated",
    "ngons",
    "acyclic",
    "cyclic",
    "empty_mesh",
];

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/fixtures/alembic")
        .join(rel)
}

fn dump(name: &str) -> Dump {
    let text = std::fs::read_to_string(fixture(&format!("{name}.json"))).unwrap();
    serde_json::from_str(&text).unwrap()
}

/// A triangle rotated so its smallest index comes first, keeping its orientation.
fn canonical(t: [u32; 3]) -> [u32; 3] {
    let k = (0..3).min_by_key(|&k| t[k]).unwrap();
    [t[k], t[(k + 1) % 3], t[(k + 2) % 3]]
}

/// Per face, the triangles of the reversed polygon fanned from its first corner, sorted.
fn expected_faces(counts: &[i64], indices: &[i64]) -> Vec<Vec<[u32; 3]>> {
    let mut start = 0;
    counts
        .iter()
        .map(|&n| {
            let n = n as usize;
            let face: Vec<u32> = indices[start..start + n]
                .iter()
                .map(|&i| i as u32)
                .collect();
            start += n;
            let mut reversed = face.clone();
            reversed[1..].reverse();
            let mut tris: Vec<[u32; 3]> = (1..n.saturating_sub(1))
                .map(|k| canonical([reversed[0], reversed[k], reversed[k + 1]]))
                .collect();
            tris.sort_unstable();
            tris
        })
        .collect()
}

/// Checks every frame of every mesh of fixture `name` against the library's dump.
fn check_against_dump(name: &str) {
    let dump = dump(name);
    assert!(!dump.meshes.is_empty(), "{name}: the dump lists no mesh");
    for mesh in &dump.meshes {
        let mut source = AlembicSource::open(&fixture(&format!("{name}.abc")), Some(&mesh.path))
            .unwrap_or_else(|e| panic!("{name} {}: {e}", mesh.path));
        assert_eq!(source.mesh_path(), mesh.path);
        assert_eq!(
            source.frame_count_hint(),
            Some(mesh.samples.len()),
            "{name}"
        );
        let mut previous: Option<(&DumpSample, voltrack_core::TopologyKey)> = None;
        for (i, expected) in mesh.samples.iter().enumerate() {
            let got = source.next_frame().expect("a frame per sample");
            let at = format!("{name} {} frame {i}", mesh.path);
            if expected.face_counts.is_empty() {
                match got {
                    Err(IoError::InvalidFrame { frame, .. }) => assert_eq!(frame, i, "{at}"),
                    other => {
                        panic!("{at}: an empty sample must be an error naming it, got {other:?}")
                    }
                }
                // The empty frame is a connectivity of its own: the next frame needs a new key.
                previous = previous.map(|(_, key)| (expected, key));
                continue;
            }
            let frame = got.unwrap_or_else(|e| panic!("{at}: {e}"));
            assert_eq!(frame.frame_index, i, "{at}");
            assert!(
                (frame.time_s - expected.time_s).abs() < 1e-12,
                "{at}: time {}",
                frame.time_s
            );
            assert_eq!(frame.positions.len(), expected.positions.len(), "{at}");
            for (k, (p, q)) in frame.positions.iter().zip(&expected.positions).enumerate() {
                let d = (p.as_dvec3() - glam::DVec3::from_array(*q))
                    .abs()
                    .max_element();
                assert!(d <= 1e-6, "{at}: vertex {k} is {p}, the library says {q:?}");
            }
            // Triangles come face by face, each face as many as the fan needs.
            let want = expected_faces(&expected.face_counts, &expected.face_indices);
            let mut tris = frame.triangles.iter();
            for (f, want_face) in want.iter().enumerate() {
                let mut got_face: Vec<[u32; 3]> = tris
                    .by_ref()
                    .take(want_face.len())
                    .map(|&t| canonical(t))
                    .collect();
                got_face.sort_unstable();
                assert_eq!(&got_face, want_face, "{at}: face {f}");
            }
            assert!(tris.next().is_none(), "{at}: extra triangles");
            if let Some((prev, key)) = previous {
                let same = prev.face_counts == expected.face_counts
                    && prev.face_indices == expected.face_indices
                    && prev.positions.len() == expected.positions.len();
                assert_eq!(
                    frame.topology == key,
                    same,
                    "{at}: topology key {:?}",
                    frame.topology
                );
            }
            previous = Some((expected, frame.topology));
        }
        assert!(
            source.next_frame().is_none(),
            "{name}: frames after the last sample"
        );
    }
}

#[test]
fn every_fixture_matches_the_reference_library() {
    for name in FIXTURES {
        check_against_dump(name);
    }
}

#[test]
fn changing_topology_changes_key_and_returns_new_key_for_old_topology() {
    let mut source = AlembicSource::open(&fixture("changing_topology.abc"), None).unwrap();
    let keys: Vec<u64> = std::iter::from_fn(|| source.next_frame())
        .map(|f| f.unwrap().topology.0)
        .collect();
    // Blocks of three frames; the fourth block repeats the first block's connectivity.
    assert_eq!(keys.len(), 12);
    for b in 0..4 {
        assert!(keys[3 * b..3 * b + 3].iter().all(|&k| k == keys[3 * b]));
        if b > 0 {
            assert_ne!(keys[3 * b], keys[3 * b - 1]);
        }
    }
}

#[test]
fn triangles_face_outwards_after_the_winding_flip() {
    // The sheet lies in the xy plane and faces +z once wound counter-clockwise.
    let mut source = AlembicSource::open(&fixture("constant_topology.abc"), None).unwrap();
    let frame = source.next_frame().unwrap().unwrap();
    for t in 0..frame.triangle_count() {
        let [a, b, c] = frame.triangle_corners(t as u32);
        assert!((b - a).cross(c - a).z > 0.0, "triangle {t} faces away");
    }
}

#[test]
fn default_mesh_is_the_only_animated_one() {
    let source = AlembicSource::open(&fixture("multi_mesh.abc"), None).unwrap();
    assert_eq!(source.mesh_path(), "/group/moving");
    let source = AlembicSource::open(&fixture("xform_chain.abc"), None).unwrap();
    assert_eq!(source.mesh_path(), "/rig/arm/hand/handShape");
    assert!(source.describe().contains("xform_chain.abc"));
}

#[test]
fn ambiguous_or_missing_mesh_errors_list_the_candidates() {
    let err = AlembicSource::open(&fixture("two_animated.abc"), None)
        .err()
        .unwrap();
    // Callers (the CLI's `--object` hint) match the variant, not the text.
    match &err {
        IoError::ChooseObject { candidates, .. } => assert_eq!(candidates, &["/a", "/b"]),
        other => panic!("expected ChooseObject, got {other:?}"),
    }
    let err = err.to_string();
    assert!(
        err.contains("two_animated.abc") && err.contains("/a") && err.contains("/b"),
        "{err}"
    );
    let err = AlembicSource::open(&fixture("multi_mesh.abc"), Some("/nope"))
        .err()
        .unwrap()
        .to_string();
    assert!(
        err.contains("/nope") && err.contains("/group/moving") && err.contains("/still"),
        "{err}"
    );
    let err = AlembicSource::open(&fixture("multi_mesh.abc"), Some("/group"))
        .err()
        .unwrap()
        .to_string();
    assert!(err.contains("not a PolyMesh"), "{err}");
}

#[test]
fn list_meshes_agrees_with_the_library() {
    for name in FIXTURES {
        let archive = AlembicArchive::open(&fixture(&format!("{name}.abc"))).unwrap();
        let listed = archive.list_meshes().unwrap();
        let dump = dump(name);
        assert_eq!(listed.len(), dump.meshes.len(), "{name}");
        for (got, want) in listed.iter().zip(&dump.meshes) {
            assert_eq!(got.path, want.path, "{name}");
            assert_eq!(got.sample_count, want.samples.len() as u64, "{name}");
            assert_eq!(got.animated, want.animated, "{name} {}", got.path);
        }
    }
}

#[test]
fn in_memory_archives_read_like_files() {
    let bytes = std::fs::read(fixture("ngons.abc")).unwrap();
    let mut a = AlembicSource::from_bytes(bytes, "ngons.abc", None).unwrap();
    let mut b = AlembicSource::open(&fixture("ngons.abc"), None).unwrap();
    for _ in 0..3 {
        let (fa, fb) = (
            a.next_frame().unwrap().unwrap(),
            b.next_frame().unwrap().unwrap(),
        );
        assert_eq!(fa.positions, fb.positions);
        assert_eq!(fa.triangles, fb.triangles);
    }
}

#[test]
fn truncated_archives_fail_naming_the_file() {
    let bytes = std::fs::read(fixture("constant_topology.abc")).unwrap();
    for len in [0, 10, 16, 100, bytes.len() / 2, bytes.len() - 1] {
        let result = AlembicSource::from_bytes(bytes[..len].to_vec(), "cut.abc", None);
        let mut frames = 0;
        match result {
            Err(e) => assert!(e.to_string().contains("cut.abc"), "{e}"),
            Ok(mut s) => {
                while let Some(f) = s.next_frame() {
                    frames += 1;
                    if let Err(e) = f {
                        assert!(e.to_string().contains("cut.abc"), "{e}");
                    }
                }
            }
        }
        assert!(frames <= 6);
    }
}

#[test]
fn hdf5_archives_are_refused_with_advice() {
    let dir = fixture("hdf5");
    let mut seen = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "abc") {
            continue;
        }
        seen += 1;
        match AlembicSource::open(&path, None) {
            Err(IoError::Unsupported { message, .. }) => assert_eq!(
                message,
                "HDF5 Alembic archives are not supported; re-export as Ogawa"
            ),
            Err(other) => panic!("{}: {other}", path.display()),
            Ok(_) => panic!("{} opened", path.display()),
        }
    }
    assert_eq!(seen, 4);
}

/// Opens `path` (the default mesh and every listed mesh) and reads every frame,
/// returning how many frames decoded; errors are fine, panics are not.
fn read_everything(path: PathBuf) -> usize {
    let bytes = std::fs::read(&path).unwrap();
    let name = path.display().to_string();
    let mut decoded = 0;
    let mut targets = vec![None];
    if let Ok(archive) = AlembicArchive::from_bytes(bytes.clone(), &name)
        && let Ok(meshes) = archive.list_meshes()
    {
        targets.extend(meshes.into_iter().map(|m| Some(m.path)));
    }
    for target in targets {
        match AlembicSource::from_bytes(bytes.clone(), &name, target.as_deref()) {
            Err(e) => assert!(e.to_string().contains(&name), "{e}"),
            Ok(mut source) => {
                // Bounded: a crafted sample count may be huge with little data behind it.
                for _ in 0..100_000 {
                    match source.next_frame() {
                        None => break,
                        Some(Ok(_)) => decoded += 1,
                        Some(Err(e)) => assert!(e.to_string().contains(&name), "{e}"),
                    }
                }
            }
        }
    }
    decoded
}

fn read_dir_with_budget(dir: &str) -> Vec<(String, usize)> {
    let mut out = Vec::new();
    let mut paths: Vec<PathBuf> = std::fs::read_dir(fixture(dir))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "abc"))
        .collect();
    paths.sort();
    for path in paths {
        let (tx, rx) = mpsc::channel();
        let p = path.clone();
        let worker = std::thread::spawn(move || {
            let _ = tx.send(read_everything(p));
        });
        match rx.recv_timeout(Duration::from_secs(20)) {
            Ok(n) => out.push((path.file_name().unwrap().to_string_lossy().into_owned(), n)),
            Err(_) => {
                let panicked = worker.join().is_err();
                panic!(
                    "{}: {}",
                    path.display(),
                    if panicked { "panicked" } else { "hung" }
                );
            }
        }
    }
    out
}

#[test]
fn fuzzer_reproducers_fail_cleanly() {
    let results = read_dir_with_budget("fuzz");
    println!("{results:?}");
    assert!(
        results.len() >= 44,
        "the 44 reproducers of the Alembic repository"
    );
}

#[test]
fn pybind_archives_read_cleanly() {
    let results = read_dir_with_budget("pybind");
    println!("{results:?}");
    assert!(results.len() >= 10);
    // The cube archives hold real PolyMeshes that decode.
    let decoded = |n: &str| results.iter().find(|(f, _)| f == n).map(|r| r.1);
    assert!(decoded("cube.abc").unwrap() > 0);
}

#[test]
fn garbage_payloads_are_frame_errors_like_the_reference_library_sees_them() {
    // polyMesh1's last face index is 7 with only 7 points (the reference library reads
    // the same arrays); the reader reports it per frame and goes on.
    let mut s = AlembicSource::open(&fixture("pybind/polyMesh1.abc"), None).unwrap();
    assert_eq!(s.mesh_path(), "/meshy");
    let results: Vec<_> = std::iter::from_fn(|| s.next_frame()).collect();
    assert_eq!(results.len(), 2);
    for (i, r) in results.iter().enumerate() {
        match r {
            Err(IoError::InvalidFrame { frame, message, .. }) => {
                assert_eq!(*frame, i);
                assert!(
                    message.contains("face index") && message.contains("7 vertices"),
                    "{message}"
                );
            }
            other => panic!("frame {i}: {other:?}"),
        }
    }
    // A SubD with no samples has no frames.
    let mut s = AlembicSource::open(&fixture("pybind/facesetSubD1.abc"), None).unwrap();
    assert!(s.next_frame().is_none());
}
