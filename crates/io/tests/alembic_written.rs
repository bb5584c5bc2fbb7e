//! The Alembic reader on archives built byte by byte by the test writer: structures
//! the reference library does not produce (unshared blocks, cycles, deep nesting).

#[path = "support/ogawa_writer.rs"]
mod ogawa_writer;

use ogawa_writer::{Ogawa, POLYMESH_MD, Sample, grid, mesh_archive, object, polymesh_props, root};
use voltrack_io::{AlembicSource, FrameSource};

fn frames(bytes: Vec<u8>) -> Vec<voltrack_core::MeshFrame> {
    let mut s = AlembicSource::from_bytes(bytes, "written.abc", None).unwrap();
    std::iter::from_fn(|| s.next_frame())
        .map(|f| f.unwrap())
        .collect()
}

fn sequence() -> Vec<Sample> {
    vec![
        grid(2, 1, 0.0),
        grid(2, 1, 0.5),
        grid(3, 2, 0.0),
        grid(3, 2, 0.1),
        grid(2, 1, 0.2),
    ]
}

#[test]
fn parent_translation_moves_every_vertex() {
    let samples = sequence();
    let t: Vec<[f64; 3]> = (0..samples.len()).map(|i| [i as f64, 0.5, -0.25]).collect();
    let got = frames(mesh_archive(&samples, Some(&t), true));
    assert_eq!(got.len(), samples.len());
    for (i, (f, s)) in got.iter().zip(&samples).enumerate() {
        assert_eq!(f.origin, "written.abc:/xf/mesh");
        assert!((f.time_s - i as f64 / 24.0).abs() < 1e-12);
        for (p, q) in f.positions.iter().zip(&s.positions) {
            let want = glam::Vec3::new(q[0] + t[i][0] as f32, q[1] + 0.5, q[2] - 0.25);
            assert!(
                (*p - want).abs().max_element() < 1e-6,
                "frame {i}: {p} vs {want}"
            );
        }
    }
}

#[test]
fn keys_follow_connectivity_with_and_without_shared_blocks() {
    for share in [true, false] {
        let keys: Vec<u64> = frames(mesh_archive(&sequence(), None, share))
            .iter()
            .map(|f| f.topology.0)
            .collect();
        assert_eq!(keys[0], keys[1], "shared blocks: {share}");
        assert_ne!(keys[1], keys[2]);
        assert_eq!(keys[2], keys[3], "shared blocks: {share}");
        assert_ne!(keys[3], keys[4]);
    }
}

#[test]
fn an_object_cycle_is_an_error_not_a_loop() {
    let mut o = Ogawa::new(true);
    let props = polymesh_props(&mut o, &sequence());
    let leaf = object(&mut o, props, &[]);
    let xf = object(&mut o, 0, &[("mesh", POLYMESH_MD, leaf)]);
    let top = object(&mut o, 0, &[("xf", "", xf)]);
    let r = root(&mut o, top, 24.0);
    let mut bytes = o.finish(r);
    // Make /xf's child point back at the top object.
    let slot = xf as usize + 16;
    bytes[slot..slot + 8].copy_from_slice(&top.to_le_bytes());
    let err = AlembicSource::from_bytes(bytes.clone(), "cycle.abc", None)
        .err()
        .unwrap();
    assert!(err.to_string().contains("referenced twice"), "{err}");
    // And at itself.
    bytes[slot..slot + 8].copy_from_slice(&xf.to_le_bytes());
    let err = AlembicSource::from_bytes(bytes, "cycle.abc", None)
        .err()
        .unwrap();
    assert!(err.to_string().contains("contains itself"), "{err}");
}

#[test]
fn a_shared_object_group_is_an_error() {
    let mut o = Ogawa::new(true);
    let props = polymesh_props(&mut o, &sequence());
    let leaf = object(&mut o, props, &[]);
    let top = object(
        &mut o,
        0,
        &[("a", POLYMESH_MD, leaf), ("b", POLYMESH_MD, leaf)],
    );
    let r = root(&mut o, top, 24.0);
    let err = AlembicSource::from_bytes(o.finish(r), "dag.abc", None)
        .err()
        .unwrap();
    assert!(err.to_string().contains("dag.abc"), "{err}");
    assert!(err.to_string().contains("referenced twice"), "{err}");
}

#[test]
fn a_too_deep_hierarchy_is_an_error() {
    let mut o = Ogawa::new(true);
    let props = polymesh_props(&mut o, &sequence());
    let mut node = object(&mut o, props, &[]);
    for _ in 0..300 {
        node = object(&mut o, 0, &[("n", "", node)]);
    }
    let top = object(&mut o, 0, &[("n", "", node)]);
    let r = root(&mut o, top, 24.0);
    let err = AlembicSource::from_bytes(o.finish(r), "deep.abc", None)
        .err()
        .unwrap();
    assert!(err.to_string().contains("deeper than"), "{err}");
}

#[test]
fn an_unfinished_archive_is_still_read() {
    let mut bytes = mesh_archive(&sequence(), None, true);
    bytes[5] = 0; // the writer's "still writing" flag
    assert_eq!(frames(bytes).len(), 5);
}

#[test]
fn a_sample_count_beyond_the_stored_samples_is_an_error() {
    let mut bytes = mesh_archive(&sequence(), None, true);
    // The P header's sample count (u32 after the info word) claims one more sample
    // than is stored: the last frame must fail cleanly, the earlier ones decode.
    let pattern = [0xAAu8, 0x31, 0x00, 0x00, 5, 0, 0, 0];
    let at = bytes
        .windows(8)
        .position(|w| w == pattern)
        .expect("the P header");
    bytes[at + 4] = 6;
    let mut s = AlembicSource::from_bytes(bytes, "short.abc", None).unwrap();
    let results: Vec<_> = std::iter::from_fn(|| s.next_frame()).collect();
    assert_eq!(results.len(), 6);
    assert!(results[..5].iter().all(Result::is_ok));
    let err = results[5].as_ref().unwrap_err().to_string();
    assert!(
        err.contains("short.abc") && err.contains(".geom/P"),
        "{err}"
    );
}

#[test]
fn a_single_sample_without_change_flags_reads() {
    // Neither constant nor changed-range flags: first changed 1, last changed 0.
    let got = frames(mesh_archive(
        &[grid(2, 1, 0.0)],
        Some(&[[0.0, 1.0, 0.0]]),
        true,
    ));
    assert_eq!(got.len(), 1);
    assert_eq!(got[0].triangle_count(), 4);
    assert!((got[0].positions[0].y - 1.0).abs() < 1e-6);
}
