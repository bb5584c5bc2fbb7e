//! Finding a calibration pair for each joint: two surface points on opposite
//! sides of the limb, straddling the joint centre across the bone.
//!
//! Users give approximate joint centres in RON:
//!
//! ```ron
//! (joints: [
//!     (name: "right_elbow", position: (0.31, 1.05, 0.06), parent: Some("right_shoulder")),
//!     (name: "right_shoulder", position: (0.18, 1.40, 0.02)),
//! ])
//! ```
//!
//! For each joint, rays are cast both ways through the centre in directions
//! perpendicular to the bone (from the parent, or to a child when there is no
//! parent); the direction whose two first hits make the shortest, most
//! balanced chord wins, and the vertex nearest each hit is the pair.

use std::path::Path;

use glam::Vec3;
use serde::{Deserialize, Serialize};
use voltrack_io::{AnchorSpec, Calibration, JointCalibration};

use crate::SynthError;
use voltrack_spatial::TriangleBvh;

/// Directions tried in the half-turn around the bone (each cast both ways).
const DIRECTIONS: usize = 36;

/// One approximate joint centre.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointCentre {
    /// The joint's name.
    pub name: String,
    /// Its approximate centre, mesh units.
    pub position: (f32, f32, f32),
    /// The joint the bone comes from, if any.
    #[serde(default)]
    pub parent: Option<String>,
}

impl JointCentre {
    fn point(&self) -> Vec3 {
        Vec3::new(self.position.0, self.position.1, self.position.2)
    }
}

/// The joint-centre file.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct JointCentres {
    /// The joints.
    pub joints: Vec<JointCentre>,
}

impl JointCentres {
    /// Reads a joint-centre file.
    pub fn load(path: &Path) -> Result<Self, SynthError> {
        let text = std::fs::read_to_string(path).map_err(|source| SynthError::Write {
            path: path.to_owned(),
            source,
        })?;
        Self::parse(&text, path)
    }

    /// Parses joint-centre text; `path` is used in errors only.
    pub fn parse(text: &str, path: &Path) -> Result<Self, SynthError> {
        let error = |message: String| SynthError::Centres {
            path: path.to_owned(),
            message,
        };
        let centres: Self = ron::from_str(text).map_err(|e| {
            error(format!(
                "line {}, column {}: {}",
                e.span.start.line, e.span.start.col, e.code
            ))
        })?;
        for j in &centres.joints {
            if !j.point().is_finite() {
                return Err(error(format!(
                    "joint `{}` has a non-finite position",
                    j.name
                )));
            }
            if let Some(p) = &j.parent
                && !centres.joints.iter().any(|o| &o.name == p)
            {
                return Err(error(format!(
                    "joint `{}` names parent `{p}`, which is not listed",
                    j.name
                )));
            }
        }
        Ok(centres)
    }
}

/// The pair found for one joint.
#[derive(Debug, Clone, PartialEq)]
pub struct FoundPair {
    /// The joint.
    pub name: String,
    /// Vertex nearest the first hit.
    pub a: u32,
    /// Vertex nearest the opposite hit.
    pub b: u32,
    /// Distance from the given centre to the midpoint of the two vertices, mesh units.
    pub midpoint_distance: f32,
}

/// Finds a pair for each joint on the mesh `positions`/`triangles`.
pub fn find_pairs(
    positions: &[Vec3],
    triangles: &[[u32; 3]],
    centres: &[JointCentre],
) -> Result<Vec<FoundPair>, SynthError> {
    let surface = PairSurface::new(positions, triangles)?;
    centres
        .iter()
        .map(|joint| surface.find_pair(centres, joint))
        .collect()
}

/// A mesh prepared for pair finding (its ray-cast index built once).
#[derive(Debug)]
pub struct PairSurface<'a> {
    positions: &'a [Vec3],
    triangles: &'a [[u32; 3]],
    bvh: TriangleBvh,
}

impl<'a> PairSurface<'a> {
    /// Indexes the mesh; fails on out-of-range indices or non-finite positions.
    pub fn new(positions: &'a [Vec3], triangles: &'a [[u32; 3]]) -> Result<Self, SynthError> {
        let bvh =
            TriangleBvh::build(positions, triangles).map_err(|source| SynthError::Spatial {
                what: "the calibration mesh".into(),
                source,
            })?;
        Ok(Self {
            positions,
            triangles,
            bvh,
        })
    }

    /// Finds the pair of one joint; `centres` holds its parent or child (for the bone direction).
    pub fn find_pair(
        &self,
        centres: &[JointCentre],
        joint: &JointCentre,
    ) -> Result<FoundPair, SynthError> {
        let (positions, triangles) = (self.positions, self.triangles);
        let no_pair = |message: String| SynthError::NoPair {
            joint: joint.name.clone(),
            message,
        };
        let centre = joint.point();
        let other = |name: &str| {
            centres
                .iter()
                .find(|c| c.name == name)
                .map(JointCentre::point)
        };
        let bone = match joint.parent.as_deref().and_then(other) {
            Some(parent) => centre - parent,
            None => match centres
                .iter()
                .find(|c| c.parent.as_deref() == Some(joint.name.as_str()))
            {
                Some(child) => child.point() - centre,
                None => {
                    return Err(no_pair(
                        "it has no parent or child joint to give the bone direction".into(),
                    ));
                }
            },
        };
        let reach = bone.length();
        if reach <= f32::EPSILON {
            return Err(no_pair(
                "it sits on its parent (or child), so the bone has no direction".into(),
            ));
        }
        let d = bone / reach;
        let first_hit = |dir: Vec3| -> Option<(f32, usize)> {
            self.bvh
                .cast_ray(centre, dir, reach)
                .map(|h| (h.t, h.triangle as usize))
        };
        let u = d.any_orthonormal_vector();
        let v = d.cross(u);
        let mut best: Option<(f32, Vec3, usize, Vec3, usize)> = None;
        for k in 0..DIRECTIONS {
            let angle = std::f32::consts::PI * k as f32 / DIRECTIONS as f32;
            let dir = u * angle.cos() + v * angle.sin();
            let (Some((ta, fa)), Some((tb, fb))) = (first_hit(dir), first_hit(-dir)) else {
                continue;
            };
            let score = ta + tb + 2.0 * (ta - tb).abs();
            if best.as_ref().is_none_or(|b| score < b.0) {
                best = Some((score, centre + dir * ta, fa, centre - dir * tb, fb));
            }
        }
        let Some((_, hit_a, tri_a, hit_b, tri_b)) = best else {
            return Err(no_pair(format!(
                "no direction across the bone hits the surface on both sides within {reach} of the centre; is the centre inside the mesh?"
            )));
        };
        let nearest = |hit: Vec3, t: usize| -> u32 {
            triangles[t]
                .into_iter()
                .min_by(|&i, &j| {
                    hit.distance_squared(positions[i as usize])
                        .total_cmp(&hit.distance_squared(positions[j as usize]))
                })
                .unwrap_or(triangles[t][0])
        };
        let (a, b) = (nearest(hit_a, tri_a), nearest(hit_b, tri_b));
        if a == b {
            return Err(no_pair(
                "both hits are nearest the same vertex; the mesh is too coarse here".into(),
            ));
        }
        let midpoint = (positions[a as usize] + positions[b as usize]) * 0.5;
        Ok(FoundPair {
            name: joint.name.clone(),
            a,
            b,
            midpoint_distance: midpoint.distance(centre),
        })
    }
}

/// The calibration file of the pairs (`Vertex(i)` anchors), with each
/// joint's given centre and its parent: the nearest ancestor in `centres`
/// that has a pair (a skin joint between two calibrated ones is skipped).
#[must_use]
pub fn to_calibration(pairs: &[FoundPair], centres: &[JointCentre]) -> Calibration {
    let find = |name: &str| centres.iter().find(|c| c.name == name);
    let calibrated = |name: &str| pairs.iter().any(|p| p.name == name);
    Calibration {
        joints: pairs
            .iter()
            .map(|p| {
                let given = find(&p.name);
                let mut parent = given.and_then(|c| c.parent.clone());
                // Bounded walk: a cyclic centres file must not hang.
                for _ in 0..centres.len() {
                    match parent.as_deref() {
                        Some(name) if !calibrated(name) => {
                            parent = find(name).and_then(|c| c.parent.clone());
                        }
                        _ => break,
                    }
                }
                JointCalibration {
                    parent: parent.filter(|name| calibrated(name)),
                    centre: given.map(|c| c.position),
                    ..JointCalibration::new(
                        p.name.clone(),
                        AnchorSpec::Vertex(p.a),
                        AnchorSpec::Vertex(p.b),
                    )
                }
            })
            .collect(),
        frame1: Vec::new(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A closed square tube along +y of half-width `r` from y = 0 to y = 2.
    fn tube(r: f32, rings: usize) -> (Vec<Vec3>, Vec<[u32; 3]>) {
        let sides = 16;
        let mut p = Vec::new();
        for ring in 0..=rings {
            let y = 2.0 * ring as f32 / rings as f32;
            for s in 0..sides {
                let a = std::f32::consts::TAU * s as f32 / sides as f32;
                p.push(Vec3::new(r * a.cos(), y, r * a.sin()));
            }
        }
        let mut t = Vec::new();
        for ring in 0..rings {
            for s in 0..sides {
                let i = (ring * sides + s) as u32;
                let j = (ring * sides + (s + 1) % sides) as u32;
                let k = i + sides as u32;
                let l = j + sides as u32;
                t.push([i, k, j]);
                t.push([j, k, l]);
            }
        }
        (p, t)
    }

    #[test]
    fn a_tube_gives_a_balanced_pair_across_it() {
        let (p, t) = tube(0.1, 20);
        let centres = JointCentres::parse(
            r#"(joints: [(name: "root", position: (0.0, 0.2, 0.0)), (name: "knee", position: (0.0, 1.0, 0.0), parent: Some("root"))])"#,
            Path::new("c.ron"),
        )
        .unwrap();
        let pairs = find_pairs(&p, &t, &centres.joints).unwrap();
        let knee = &pairs[1];
        let (a, b) = (p[knee.a as usize], p[knee.b as usize]);
        // Opposite sides, across the bone (perpendicular to y), near the centre.
        assert!((a - b).length() > 0.18, "{a} {b}");
        assert!(((a - b).normalize().y).abs() < 0.2);
        assert!(knee.midpoint_distance < 0.06, "{}", knee.midpoint_distance);
        // The root has no parent and uses its child for the direction.
        assert!(pairs[0].midpoint_distance < 0.06);
        let cal = to_calibration(&pairs, &centres.joints);
        assert_eq!(cal.joints[1].a, AnchorSpec::Vertex(knee.a));
        assert_eq!(cal.joints[1].parent.as_deref(), Some("root"));
        assert_eq!(cal.joints[1].centre, Some((0.0, 1.0, 0.0)));
        assert_eq!(cal.joints[0].parent, None);
    }

    #[test]
    fn parents_skip_joints_without_a_pair() {
        let centres = JointCentres::parse(
            r#"(joints: [(name: "hip", position: (0,0,0)), (name: "spine", position: (0,1,0), parent: Some("hip")), (name: "neck", position: (0,2,0), parent: Some("spine"))])"#,
            Path::new("c.ron"),
        )
        .unwrap();
        let pair = |name: &str| FoundPair {
            name: name.into(),
            a: 0,
            b: 1,
            midpoint_distance: 0.0,
        };
        let cal = to_calibration(&[pair("hip"), pair("neck")], &centres.joints);
        assert_eq!(cal.joints[1].parent.as_deref(), Some("hip"));
    }

    #[test]
    fn the_documented_input_format_parses() {
        let c = JointCentres::parse(
            r#"(joints: [
                (name: "right_elbow", position: (0.31, 1.05, 0.06), parent: Some("right_shoulder")),
                (name: "right_shoulder", position: (0.18, 1.40, 0.02)),
            ])"#,
            Path::new("centres.ron"),
        )
        .unwrap();
        assert_eq!(c.joints[0].parent.as_deref(), Some("right_shoulder"));
        assert_eq!(c.joints[1].parent, None);
        assert_eq!(c.joints[0].position, (0.31, 1.05, 0.06));
        let e = JointCentres::parse("(joints: [(name: 1)])", Path::new("centres.ron")).unwrap_err();
        assert!(e.to_string().starts_with("centres.ron: line 1"), "{e}");
    }

    #[test]
    fn lonely_joints_and_outside_centres_are_errors() {
        let (p, t) = tube(0.1, 4);
        let lonely = [JointCentre {
            name: "x".into(),
            position: (0.0, 1.0, 0.0),
            parent: None,
        }];
        let e = find_pairs(&p, &t, &lonely).unwrap_err().to_string();
        assert!(e.contains("`x`") && e.contains("no parent"), "{e}");
        let outside = [
            JointCentre {
                name: "a".into(),
                position: (5.0, 0.0, 0.0),
                parent: None,
            },
            JointCentre {
                name: "b".into(),
                position: (5.0, 1.0, 0.0),
                parent: Some("a".into()),
            },
        ];
        let e = find_pairs(&p, &t, &outside).unwrap_err().to_string();
        assert!(e.contains("inside the mesh"), "{e}");
        let e = JointCentres::parse(
            r#"(joints: [(name: "a", position: (0,0,0), parent: Some("zz"))])"#,
            Path::new("c.ron"),
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("`zz`"), "{e}");
    }
}
