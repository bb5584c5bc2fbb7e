//! The calibration file: the vertex pairs around each joint, in RON.
//!
//! ```ron
//! (
//!     joints: [
//!         (name: "right_shoulder", a: Vertex(5120), b: Vertex(6403)),
//!         (name: "right_elbow", a: Vertex(10234), b: Vertex(20311), parent: Some("right_shoulder")),
//!         (name: "right_wrist", a: Point(0.312, 1.020, 0.051), b: Point(0.335, 0.998, 0.020),
//!          parent: Some("right_elbow"), centre: Some((0.322, 1.009, 0.036))),
//!     ],
//!     // optional: used when frame 1's mesh has another topology than frame 0's
//!     frame1: [
//!         (name: "right_elbow", a: Point(0.30, 1.10, 0.07), b: Point(0.28, 1.08, 0.11)),
//!     ],
//! )
//! ```
//!
//! `parent` names the calibrated joint one step nearer the body's root (the
//! segment from parent to joint is a bone); `centre` is the joint centre on
//! frame 0 when it is known better than the pair's midpoint. Both are
//! optional. Unknown fields are errors, so a misspelt `parnet:` is not
//! silently ignored.

use std::collections::{HashMap, HashSet};
use std::path::Path;

use bevy_ecs::prelude::*;
use glam::Vec3;
use serde::{Deserialize, Serialize};
use voltrack_core::{
    Anchor, CalibratedCentre, JointLocator, Keyframes, PairCalibration, PairKeyframes, PairOf,
    ParentJoint, PointPair,
};

use crate::IoError;

/// Where one point of a pair starts, as written in the file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum AnchorSpec {
    /// Vertex `i` (0-based, file order) of that frame's mesh.
    Vertex(u32),
    /// A position, snapped to the closest surface point of that frame's mesh.
    Point(f32, f32, f32),
}

impl From<AnchorSpec> for Anchor {
    fn from(spec: AnchorSpec) -> Self {
        match spec {
            AnchorSpec::Vertex(i) => Anchor::Vertex(i),
            AnchorSpec::Point(x, y, z) => Anchor::Point(Vec3::new(x, y, z)),
        }
    }
}

impl From<Anchor> for AnchorSpec {
    fn from(anchor: Anchor) -> Self {
        match anchor {
            Anchor::Vertex(i) => AnchorSpec::Vertex(i),
            Anchor::Point(p) => AnchorSpec::Point(p.x, p.y, p.z),
        }
    }
}

/// One joint's pair.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointCalibration {
    /// The joint's name, unique in the file.
    pub name: String,
    /// Point `a`.
    pub a: AnchorSpec,
    /// Point `b`.
    pub b: AnchorSpec,
    /// The calibrated joint one step nearer the body's root (`left_elbow` has
    /// `left_shoulder`); `None` for a root. Only read in `joints`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub parent: Option<String>,
    /// The joint centre on frame 0, mesh units, when known better than the
    /// pair's midpoint. Only read in `joints`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub centre: Option<(f32, f32, f32)>,
}

impl JointCalibration {
    /// A pair with no parent and no known centre.
    #[must_use]
    pub fn new(name: impl Into<String>, a: AnchorSpec, b: AnchorSpec) -> Self {
        Self {
            name: name.into(),
            a,
            b,
            parent: None,
            centre: None,
        }
    }

    /// The known frame-0 centre as a vector.
    #[must_use]
    pub fn centre_point(&self) -> Option<Vec3> {
        self.centre.map(|(x, y, z)| Vec3::new(x, y, z))
    }
}

/// The whole calibration file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Calibration {
    /// Frame-0 pairs, one per joint.
    pub joints: Vec<JointCalibration>,
    /// Frame-1 pairs, for joints whose frame-1 mesh has another topology.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub frame1: Vec<JointCalibration>,
}

impl Calibration {
    /// Reads and checks a calibration file.
    pub fn load(path: &Path) -> Result<Self, IoError> {
        let text = std::fs::read_to_string(path).map_err(|source| IoError::Io {
            path: path.to_owned(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses and checks calibration text; `path` is only used in errors.
    pub fn parse(text: &str, path: &Path) -> Result<Self, IoError> {
        let error = |message: String| IoError::Calibration {
            path: path.to_owned(),
            message,
        };
        let calibration: Calibration = ron::from_str(text).map_err(|e| {
            error(format!(
                "line {}, column {}: {}",
                e.span.start.line, e.span.start.col, e.code
            ))
        })?;
        calibration.check().map_err(error)?;
        Ok(calibration)
    }

    /// Checks names are unique, frame-1 entries name frame-0 joints, and points are finite.
    pub fn check(&self) -> Result<(), String> {
        if self.joints.is_empty() {
            return Err("`joints` is empty: name at least one joint".into());
        }
        let mut names = HashSet::new();
        for joint in &self.joints {
            if joint.name.is_empty() {
                return Err("a joint has an empty name".into());
            }
            if !names.insert(joint.name.as_str()) {
                return Err(format!("joint `{}` is listed twice", joint.name));
            }
        }
        for joint in &self.joints {
            if let Some(parent) = &joint.parent {
                if parent == &joint.name {
                    return Err(format!("joint `{}` names itself as its parent", joint.name));
                }
                if !names.contains(parent.as_str()) {
                    return Err(format!(
                        "joint `{}` names parent `{parent}`, which is not in `joints`",
                        joint.name
                    ));
                }
            }
            if let Some((x, y, z)) = joint.centre
                && !(x.is_finite() && y.is_finite() && z.is_finite())
            {
                return Err(format!("joint `{}`: `centre` is not finite", joint.name));
            }
        }
        if let Some(name) = self.parent_cycle() {
            return Err(format!(
                "the `parent` links of joint `{name}` form a cycle: a joint cannot be its own ancestor"
            ));
        }
        let mut frame1_names = HashSet::new();
        for joint in &self.frame1 {
            if !names.contains(joint.name.as_str()) {
                return Err(format!(
                    "`frame1` names joint `{}`, which is not in `joints`",
                    joint.name
                ));
            }
            if !frame1_names.insert(joint.name.as_str()) {
                return Err(format!("`frame1` lists joint `{}` twice", joint.name));
            }
            if joint.parent.is_some() || joint.centre.is_some() {
                return Err(format!(
                    "`frame1` entry `{}` has `parent` or `centre`: give those in `joints`",
                    joint.name
                ));
            }
        }
        for (list, joint) in self
            .joints
            .iter()
            .map(|j| ("joints", j))
            .chain(self.frame1.iter().map(|j| ("frame1", j)))
        {
            for (side, spec) in [("a", joint.a), ("b", joint.b)] {
                if let AnchorSpec::Point(x, y, z) = spec
                    && !(x.is_finite() && y.is_finite() && z.is_finite())
                {
                    return Err(format!(
                        "{list}: joint `{}` point {side} is not finite",
                        joint.name
                    ));
                }
            }
        }
        Ok(())
    }

    /// The first joint on a `parent` cycle, if the links have one.
    fn parent_cycle(&self) -> Option<&str> {
        let parent: HashMap<&str, &str> = self
            .joints
            .iter()
            .filter_map(|j| j.parent.as_deref().map(|p| (j.name.as_str(), p)))
            .collect();
        for joint in &self.joints {
            let mut at = joint.name.as_str();
            for _ in 0..=self.joints.len() {
                match parent.get(at) {
                    Some(&p) => at = p,
                    None => break,
                }
            }
            if parent.contains_key(at) {
                return Some(joint.name.as_str());
            }
        }
        None
    }

    /// Whether any joint names a parent (the skeleton-based pieces need one).
    #[must_use]
    pub fn has_parents(&self) -> bool {
        self.joints.iter().any(|j| j.parent.is_some())
    }

    /// Index in `joints` of each joint's parent, in file order.
    #[must_use]
    pub fn parent_indices(&self) -> Vec<Option<usize>> {
        self.joints
            .iter()
            .map(|j| {
                j.parent
                    .as_deref()
                    .and_then(|p| self.joints.iter().position(|o| o.name == p))
            })
            .collect()
    }

    /// The pair calibration of each joint, in file order.
    pub fn pairs(&self) -> impl Iterator<Item = (&str, PairCalibration)> {
        self.joints.iter().map(|joint| {
            let frame1 = self
                .frame1
                .iter()
                .find(|j| j.name == joint.name)
                .map(|j| [j.a.into(), j.b.into()]);
            (
                joint.name.as_str(),
                PairCalibration {
                    frame0: [joint.a.into(), joint.b.into()],
                    frame1,
                },
            )
        })
    }

    /// The file's text.
    #[must_use]
    pub fn to_ron_string(&self) -> String {
        ron::ser::to_string_pretty(self, ron::ser::PrettyConfig::default().struct_names(false))
            .unwrap_or_default()
    }

    /// Spawns one joint locator and one pair entity per joint, in file order,
    /// ready for the tracking stages; returns the joint entities.
    pub fn spawn(&self, world: &mut World) -> Vec<Entity> {
        let entities: Vec<Entity> = self
            .pairs()
            .enumerate()
            .map(|(order, (name, calibration))| {
                let joint = world
                    .spawn((JointLocator::new(name, order), Keyframes::default()))
                    .id();
                world.spawn((
                    PointPair::default(),
                    calibration,
                    PairOf(joint),
                    PairKeyframes::default(),
                ));
                joint
            })
            .collect();
        for (joint, (entity, parent)) in self
            .joints
            .iter()
            .zip(entities.iter().zip(self.parent_indices()))
        {
            if let Some(parent) = parent {
                world
                    .entity_mut(*entity)
                    .insert(ParentJoint(entities[parent]));
            }
            if let Some(centre) = joint.centre_point() {
                world.entity_mut(*entity).insert(CalibratedCentre(centre));
            }
        }
        entities
    }

    /// Writes the file (to a temporary name first, then renamed).
    pub fn save(&self, path: &Path) -> Result<(), IoError> {
        crate::atomic::write_atomically(path, self.to_ron_string().as_bytes())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const EXAMPLE: &str = r#"(
        joints: [
            (name: "right_shoulder", a: Vertex(5120), b: Vertex(6403)),
            (name: "right_elbow", a: Vertex(10234), b: Vertex(20311), parent: Some("right_shoulder")),
            (name: "right_wrist", a: Point(0.312, 1.020, 0.051), b: Point(0.335, 0.998, 0.020),
             parent: Some("right_elbow"), centre: Some((0.322, 1.009, 0.036))),
        ],
        // optional: used when frame 1's mesh has another topology than frame 0's
        frame1: [
            (name: "right_elbow", a: Point(0.30, 1.10, 0.07), b: Point(0.28, 1.08, 0.11)),
        ],
    )"#;

    #[test]
    fn parses_the_documented_example() {
        let c = Calibration::parse(EXAMPLE, Path::new("c.ron")).unwrap();
        assert_eq!(c.joints.len(), 3);
        assert_eq!(c.joints[1].a, AnchorSpec::Vertex(10234));
        let pairs: Vec<_> = c.pairs().collect();
        assert_eq!(pairs[1].0, "right_elbow");
        assert_eq!(
            pairs[1].1.frame1.unwrap()[1],
            Anchor::Point(Vec3::new(0.28, 1.08, 0.11))
        );
        assert!(pairs[2].1.frame1.is_none());
    }

    #[test]
    fn round_trips_through_text() {
        let c = Calibration::parse(EXAMPLE, Path::new("c.ron")).unwrap();
        let again = Calibration::parse(&c.to_ron_string(), Path::new("c.ron")).unwrap();
        assert_eq!(c, again);
    }

    #[test]
    fn rejects_duplicates_and_unknown_frame1_names() {
        let dup = r#"(joints: [(name: "k", a: Vertex(1), b: Vertex(2)), (name: "k", a: Vertex(3), b: Vertex(4))])"#;
        let e = Calibration::parse(dup, Path::new("c.ron")).unwrap_err();
        assert!(e.to_string().contains("joint `k` is listed twice"), "{e}");
        let unknown = r#"(joints: [(name: "k", a: Vertex(1), b: Vertex(2))], frame1: [(name: "x", a: Vertex(1), b: Vertex(2))])"#;
        let e = Calibration::parse(unknown, Path::new("c.ron")).unwrap_err();
        assert!(e.to_string().contains("`x`"), "{e}");
    }

    #[test]
    fn reads_parents_and_centres() {
        let c = Calibration::parse(EXAMPLE, Path::new("c.ron")).unwrap();
        assert_eq!(c.joints[1].parent.as_deref(), Some("right_shoulder"));
        assert_eq!(c.joints[0].parent, None);
        assert_eq!(c.parent_indices(), vec![None, Some(0), Some(1)]);
        assert_eq!(
            c.joints[2].centre_point(),
            Some(Vec3::new(0.322, 1.009, 0.036))
        );
        assert!(c.has_parents());
    }

    #[test]
    fn misspelt_fields_are_named() {
        for (text, field) in [
            (
                r#"(joints: [(name: "k", a: Vertex(1), b: Vertex(2), parnet: Some("x"))])"#,
                "parnet",
            ),
            (
                r#"(joints: [(name: "k", a: Vertex(1), b: Vertex(2))], frame_1: [])"#,
                "frame_1",
            ),
        ] {
            let e = Calibration::parse(text, Path::new("c.ron")).unwrap_err();
            assert!(e.to_string().contains(field), "{e}");
        }
    }

    #[test]
    fn rejects_unknown_and_cyclic_parents() {
        let unknown = r#"(joints: [(name: "k", a: Vertex(1), b: Vertex(2), parent: Some("hip"))])"#;
        let e = Calibration::parse(unknown, Path::new("c.ron")).unwrap_err();
        assert!(e.to_string().contains("parent `hip`"), "{e}");
        let cycle = r#"(joints: [(name: "a", a: Vertex(1), b: Vertex(2), parent: Some("b")), (name: "b", a: Vertex(3), b: Vertex(4), parent: Some("a"))])"#;
        let e = Calibration::parse(cycle, Path::new("c.ron")).unwrap_err();
        assert!(e.to_string().contains("cycle"), "{e}");
    }

    #[test]
    fn syntax_errors_name_file_and_line() {
        let e = Calibration::parse("(joints: [\n(name: 3)])", Path::new("calib.ron")).unwrap_err();
        let msg = e.to_string();
        assert!(msg.starts_with("calib.ron: line 2"), "{msg}");
    }
}
