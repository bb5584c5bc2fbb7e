//! Writes small truth and result folders in the prescribed formats for the tests.
#![allow(dead_code)]

use std::fmt::Write as _;
use std::path::Path;

/// Frames per second of the test sequences.
pub const FPS: f64 = 30.0;

/// A synthetic sequence: calibrated joints plus skin joints the tracker does not report.
pub struct Scene {
    pub joints: Vec<&'static str>,
    pub extra_skin_joints: Vec<&'static str>,
    pub frames: usize,
    pub height_m: f64,
}

impl Scene {
    pub fn small() -> Self {
        Self {
            joints: vec!["Hips", "LeftKnee", "RightKnee"],
            extra_skin_joints: vec!["Spine"],
            frames: 20,
            height_m: 1.6,
        }
    }

    /// True joint centre: moves smoothly and differs per joint.
    pub fn joint_m(&self, frame: usize, joint: usize) -> [f64; 3] {
        let t = frame as f64 / FPS;
        [
            0.1 * joint as f64 + 0.05 * t,
            0.9 - 0.2 * joint as f64,
            0.3 * (t * 2.0).sin(),
        ]
    }

    /// True surface point a/b of a joint: either side of the centre.
    pub fn point_m(&self, frame: usize, joint: usize, point: char) -> [f64; 3] {
        let c = self.joint_m(frame, joint);
        let side = if point == 'a' { 1.0 } else { -1.0 };
        [c[0], c[1], c[2] + side * 0.06]
    }

    pub fn time_s(frame: usize) -> f64 {
        frame as f64 / FPS
    }

    pub fn write_truth(&self, root: &Path) {
        std::fs::create_dir_all(root.join("truth")).unwrap();
        let meta = serde_json::json!({
            "character": "TestFigure",
            "height_m": self.height_m,
            "fps": FPS,
            "frames": self.frames,
            "joints": self.joints,
            "segment_length": 5,
            "noise_sigma_mm": 0.0,
            "seed": 7,
            "generator": "tests"
        });
        std::fs::write(root.join("meta.json"), meta.to_string()).unwrap();

        let mut joints = String::from("frame,time,joint,x,y,z\n");
        let mut points = String::from("frame,time,joint,point,x,y,z\n");
        for frame in 0..self.frames {
            let t = Self::time_s(frame);
            let skin = self.joints.iter().chain(&self.extra_skin_joints);
            for (j, name) in skin.enumerate() {
                let p = self.joint_m(frame, j);
                let _ = writeln!(joints, "{frame},{t},{name},{},{},{}", p[0], p[1], p[2]);
            }
            for (j, name) in self.joints.iter().enumerate() {
                for label in ['a', 'b'] {
                    let p = self.point_m(frame, j, label);
                    let _ = writeln!(
                        points,
                        "{frame},{t},{name},{label},{},{},{}",
                        p[0], p[1], p[2]
                    );
                }
            }
        }
        std::fs::write(root.join("truth/joints.csv"), joints).unwrap();
        std::fs::write(root.join("truth/points.csv"), points).unwrap();
    }

    /// A result whose joints and points are the truth moved by `offset_m(frame, joint)`.
    pub fn write_result(&self, dir: &Path, offset_m: impl Fn(usize, usize) -> [f64; 3]) {
        self.write_result_split(dir, &offset_m, &offset_m);
    }

    /// A result with separate offsets for joint centres and surface points.
    pub fn write_result_split(
        &self,
        dir: &Path,
        joint_offset_m: &dyn Fn(usize, usize) -> [f64; 3],
        point_offset_m: &dyn Fn(usize, usize) -> [f64; 3],
    ) {
        std::fs::create_dir_all(dir).unwrap();
        let mut joints = String::from("frame,time,joint,x,y,z\n");
        let mut points = String::from("frame,time,joint,point,x,y,z,snap_distance\n");
        for frame in 0..self.frames {
            let t = Self::time_s(frame);
            for (j, name) in self.joints.iter().enumerate() {
                let o = joint_offset_m(frame, j);
                let p = self.joint_m(frame, j);
                let _ = writeln!(
                    joints,
                    "{frame},{t},{name},{},{},{}",
                    p[0] + o[0],
                    p[1] + o[1],
                    p[2] + o[2]
                );
                let o = point_offset_m(frame, j);
                for label in ['a', 'b'] {
                    let p = self.point_m(frame, j, label);
                    let _ = writeln!(
                        points,
                        "{frame},{t},{name},{label},{},{},{},0.001",
                        p[0] + o[0],
                        p[1] + o[1],
                        p[2] + o[2]
                    );
                }
            }
        }
        std::fs::write(dir.join("joints.csv"), joints).unwrap();
        std::fs::write(dir.join("points.csv"), points).unwrap();
    }
}

/// A temp folder holding `truth/` (the truth root) and `result/`, written from `scene`.
pub fn folders(scene: &Scene, offset_m: impl Fn(usize, usize) -> [f64; 3]) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    scene.write_truth(&dir.path().join("truth_root"));
    scene.write_result(&dir.path().join("result"), offset_m);
    dir
}

/// Replaces the text of `file` with `edit(text)`.
pub fn edit(file: &Path, edit: impl FnOnce(String) -> String) {
    let text = std::fs::read_to_string(file).unwrap();
    std::fs::write(file, edit(text)).unwrap();
}

/// Like [`folders`], with separate joint and point offsets.
pub fn folders_split(
    scene: &Scene,
    joint_offset_m: &dyn Fn(usize, usize) -> [f64; 3],
    point_offset_m: &dyn Fn(usize, usize) -> [f64; 3],
) -> tempfile::TempDir {
    let dir = tempfile::tempdir().unwrap();
    scene.write_truth(&dir.path().join("truth_root"));
    scene.write_result_split(&dir.path().join("result"), joint_offset_m, point_offset_m);
    dir
}
