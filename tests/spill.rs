//! Keyframes spilled to a file give the same run, and the same bytes, as in memory.

use voltrack::export::{KeyframeSpill, Trajectories, write_all, write_all_spilled};
use voltrack::io::demo::DemoLimb;
use voltrack::{Method, TrackerBuilder};

fn limb() -> DemoLimb {
    DemoLimb {
        frames: 12,
        triangles: 600,
        remesh_every: 3,
        ..DemoLimb::default()
    }
}

fn in_memory(method: Method) -> Trajectories {
    let limb = limb();
    let mut tracker = TrackerBuilder::new(limb.source(), limb.calibration())
        .method(method)
        .build()
        .unwrap();
    tracker.run().unwrap()
}

fn spilled(method: Method) -> voltrack::export::SpilledRun {
    let limb = limb();
    let mut tracker = TrackerBuilder::new(limb.source(), limb.calibration())
        .method(method)
        .build()
        .unwrap();
    let spill = KeyframeSpill::new(tempfile::tempfile().unwrap(), "a temporary file");
    tracker.run_spilled_with(&(), spill).unwrap()
}

#[test]
fn a_spilled_run_reads_back_as_the_run_in_memory() {
    for method in Method::ALL {
        let memory = in_memory(method);
        let spilled = spilled(method);
        assert_eq!(spilled.frame_count(), 12);
        // Rotations, confidences and flags included (the default method tracks rotations).
        assert!(
            method != Method::Anchored
                || memory.joints[1]
                    .keyframes
                    .iter()
                    .any(|k| k.rotation.is_some())
        );
        assert_eq!(spilled.load().unwrap(), memory, "{method:?}");
    }
}

#[test]
fn outputs_streamed_from_a_spill_are_byte_identical() {
    for method in Method::ALL {
        let memory = in_memory(method);
        let spilled = spilled(method);
        let dir = tempfile::tempdir().unwrap();
        let (a, b) = (dir.path().join("memory"), dir.path().join("spilled"));
        let from_memory = write_all(&memory, &a).unwrap();
        let streamed = write_all_spilled(&spilled, &b).unwrap();
        assert_eq!(from_memory.len(), streamed.len());
        for (x, y) in from_memory.iter().zip(&streamed) {
            assert_eq!(x.file_name(), y.file_name());
            let (x, y) = (std::fs::read(x).unwrap(), std::fs::read(y).unwrap());
            assert!(!x.is_empty());
            assert!(x == y, "{method:?}: {} differs", y.len());
        }
        // Nothing but the three files (no temporaries left behind).
        assert_eq!(std::fs::read_dir(&b).unwrap().count(), 3);
    }
}

#[test]
fn an_empty_spill_writes_what_an_empty_run_writes() {
    let spill = KeyframeSpill::new(tempfile::tempfile().unwrap(), "a temporary file");
    let run = spill.finish().unwrap();
    let dir = tempfile::tempdir().unwrap();
    write_all(&Trajectories::default(), &dir.path().join("a")).unwrap();
    write_all_spilled(&run, &dir.path().join("b")).unwrap();
    for file in ["joints.csv", "points.csv", "trajectories.json"] {
        assert_eq!(
            std::fs::read_to_string(dir.path().join("a").join(file)).unwrap(),
            std::fs::read_to_string(dir.path().join("b").join(file)).unwrap()
        );
    }
}

#[test]
fn gap_filling_and_filtering_a_spill_one_joint_at_a_time_match_memory() {
    use voltrack::export::PostProcess;
    let post = PostProcess {
        cutoff_hz: Some(6.0),
        fill_gaps: true,
    };
    let flag = |joint: &mut voltrack::export::JointTrajectory| {
        for i in [4, 5, 9] {
            joint.keyframes[i].flagged = true;
            joint.pairs[0][i].flagged[1] = true;
        }
    };
    let mut memory = in_memory(Method::Paper);
    flag(&mut memory.joints[1]);
    let filled = post.apply(&mut memory).unwrap();
    assert_eq!(filled, 3);
    let mut spilled = spilled(Method::Paper);
    let mut elbow = spilled.joint(1).unwrap();
    flag(&mut elbow);
    spilled.replace_joint(1, &elbow).unwrap();
    assert_eq!(post.apply_spilled(&mut spilled).unwrap(), filled);
    let dir = tempfile::tempdir().unwrap();
    let a = write_all(&memory, &dir.path().join("a")).unwrap();
    let b = write_all_spilled(&spilled, &dir.path().join("b")).unwrap();
    for (x, y) in a.iter().zip(&b) {
        let (x, y) = (std::fs::read(x).unwrap(), std::fs::read(y).unwrap());
        assert!(x == y, "{} differs", y.len());
    }
    // The filled column says which samples gap filling replaced.
    let csv = std::fs::read_to_string(dir.path().join("b/joints.csv")).unwrap();
    assert_eq!(csv.lines().filter(|l| l.ends_with(",1")).count(), 3);
}
