//! Choosing a segment's cluster of virtual markers on frame 0.
//!
//! A marker is a vertex of frame 0's mesh that belongs to one bone clearly:
//! along its middle (a tenth of the bone away from the joints, where skin
//! folds), within a few limb radii of the bone, facing away from it, and
//! much nearer to it than to any other bone. Of those, a farthest-point sample spreads the markers
//! over the whole segment, so that their errors are independent and the
//! segment's shape (not a single cylinder) pins its pose.

use glam::Vec3;

/// A bone on frame 0: from the joint centre the segment starts at to its child's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Bone {
    /// The proximal joint centre.
    pub start: Vec3,
    /// The distal joint centre.
    pub end: Vec3,
    /// The limb's radius about the bone, mesh units (half the pairs' width).
    pub radius: f32,
}

impl Bone {
    /// Where `p` projects along the bone (0 at `start`, 1 at `end`) and its
    /// distance from the bone's segment.
    #[must_use]
    pub fn locate(&self, p: Vec3) -> (f32, f32) {
        let axis = self.end - self.start;
        let length_sq = axis.length_squared();
        if length_sq <= 0.0 {
            return (0.0, p.distance(self.start));
        }
        let s = (p - self.start).dot(axis) / length_sq;
        let foot = self.start + axis * s.clamp(0.0, 1.0);
        (s, p.distance(foot))
    }
}

/// How markers are chosen.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ClusterSettings {
    /// Markers per segment (fewer where fewer vertices qualify).
    pub markers: usize,
    /// The part of the bone markers may lie along (0 = start, 1 = end).
    pub span: (f32, f32),
    /// Farthest a marker may be from its bone, in limb radii.
    pub max_radii: f32,
    /// A marker's distance to any other bone over its distance to its own
    /// must exceed this.
    pub clearance: f32,
    /// Least cosine between a marker's normal and the direction away from its bone.
    pub min_normal_cos: f32,
    /// A segment with fewer qualifying vertices gets no cluster.
    pub min_markers: usize,
}

impl Default for ClusterSettings {
    fn default() -> Self {
        Self {
            markers: 40,
            // A tenth of the bone from each joint: near enough to reach the
            // limb's tapers, which pin the pose along it, and clear of the
            // joint's fold. Of 0–1, 0.1–0.9, 0.15–0.85 and 0.2–0.8 on the
            // report's takes, it gave the best joint centres
            // (`docs/accuracy-report.md`).
            span: (0.1, 0.9),
            max_radii: 1.6,
            clearance: 1.5,
            min_normal_cos: 0.5,
            min_markers: 8,
        }
    }
}

/// Area-weighted vertex normals (zero for an isolated vertex).
#[must_use]
pub fn vertex_normals(positions: &[Vec3], triangles: &[[u32; 3]]) -> Vec<Vec3> {
    let mut normals = vec![Vec3::ZERO; positions.len()];
    for &[i, j, k] in triangles {
        let (Some(&a), Some(&b), Some(&c)) = (
            positions.get(i as usize),
            positions.get(j as usize),
            positions.get(k as usize),
        ) else {
            continue;
        };
        // Twice the area times the unit normal: larger faces weigh more.
        let n = (b - a).cross(c - a);
        for v in [i, j, k] {
            normals[v as usize] += n;
        }
    }
    for n in &mut normals {
        *n = n.normalize_or_zero();
    }
    normals
}

/// For each bone, the vertices chosen as its markers (indices into
/// `positions`), spread by farthest-point sampling; empty for a bone with
/// fewer than `settings.min_markers` qualifying vertices.
#[must_use]
pub fn choose_markers(
    positions: &[Vec3],
    normals: &[Vec3],
    bones: &[Bone],
    settings: &ClusterSettings,
) -> Vec<Vec<u32>> {
    let mut candidates: Vec<Vec<u32>> = vec![Vec::new(); bones.len()];
    for (v, (&p, &n)) in positions.iter().zip(normals).enumerate() {
        let located: Vec<(f32, f32)> = bones.iter().map(|b| b.locate(p)).collect();
        let Some((own, &(s, d))) = located
            .iter()
            .enumerate()
            .min_by(|a, b| a.1.1.total_cmp(&b.1.1))
        else {
            continue;
        };
        let bone = &bones[own];
        if !(settings.span.0..=settings.span.1).contains(&s) || d > settings.max_radii * bone.radius
        {
            continue;
        }
        let clear = located
            .iter()
            .enumerate()
            .all(|(k, &(_, other))| k == own || other > settings.clearance * d);
        let axis_point = bone.start + (bone.end - bone.start) * s;
        let outward = (p - axis_point).normalize_or_zero();
        if clear && n.dot(outward) >= settings.min_normal_cos {
            candidates[own].push(v as u32);
        }
    }
    candidates
        .into_iter()
        .zip(bones)
        .map(|(found, bone)| {
            if found.len() < settings.min_markers {
                return Vec::new();
            }
            farthest_points(
                positions,
                &found,
                settings.markers,
                (bone.start + bone.end) / 2.0,
            )
        })
        .collect()
}

/// `count` of `candidates` spread out: the one nearest `seed` first, then
/// repeatedly the one farthest from all chosen.
pub(crate) fn farthest_points(
    positions: &[Vec3],
    candidates: &[u32],
    count: usize,
    seed: Vec3,
) -> Vec<u32> {
    let at = |v: u32| positions[v as usize];
    let mut nearest = vec![f32::INFINITY; candidates.len()];
    let mut chosen = Vec::with_capacity(count.min(candidates.len()));
    let mut next = candidates
        .iter()
        .enumerate()
        .min_by(|a, b| at(*a.1).distance(seed).total_cmp(&at(*b.1).distance(seed)))
        .map(|(k, _)| k);
    while let Some(k) = next {
        if chosen.len() >= count {
            break;
        }
        let picked = at(candidates[k]);
        chosen.push(candidates[k]);
        next = None;
        let mut farthest = 0.0;
        for (m, &v) in candidates.iter().enumerate() {
            nearest[m] = nearest[m].min(at(v).distance(picked));
            if nearest[m] > farthest {
                farthest = nearest[m];
                next = Some(m);
            }
        }
    }
    chosen
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A capped cylinder of radius `r` along +X from `x0` to `x1`, as a point cloud with normals.
    fn cylinder(x0: f32, x1: f32, r: f32) -> (Vec<Vec3>, Vec<Vec3>) {
        let mut p = Vec::new();
        let mut n = Vec::new();
        for i in 0..=40 {
            let x = x0 + (x1 - x0) * i as f32 / 40.0;
            for k in 0..24 {
                let a = k as f32 / 24.0 * std::f32::consts::TAU;
                let radial = Vec3::new(0.0, a.cos(), a.sin());
                p.push(Vec3::new(x, 0.0, 0.0) + radial * r);
                n.push(radial);
            }
        }
        (p, n)
    }

    #[test]
    fn markers_lie_on_the_middle_of_their_own_bone_and_spread_over_it() {
        // Two limbs end to end: an upper arm from 0 to 0.3 and a forearm to 0.55.
        let (p, n) = cylinder(0.0, 0.55, 0.04);
        let bones = [
            Bone {
                start: Vec3::ZERO,
                end: Vec3::X * 0.3,
                radius: 0.04,
            },
            Bone {
                start: Vec3::X * 0.3,
                end: Vec3::X * 0.55,
                radius: 0.04,
            },
        ];
        let settings = ClusterSettings::default();
        let chosen = choose_markers(&p, &n, &bones, &settings);
        for (bone, markers) in bones.iter().zip(&chosen) {
            assert_eq!(markers.len(), settings.markers);
            let mut angles = Vec::new();
            for &v in markers {
                let (s, _) = bone.locate(p[v as usize]);
                assert!((settings.span.0..=settings.span.1).contains(&s), "s = {s}");
                angles.push(p[v as usize].z.atan2(p[v as usize].y));
            }
            // Spread all round the limb, not on one side.
            let mean = angles
                .iter()
                .map(|a| Vec3::new(a.cos(), a.sin(), 0.0))
                .sum::<Vec3>()
                / angles.len() as f32;
            assert!(mean.length() < 0.3, "one-sided: {mean}");
        }
    }

    #[test]
    fn a_surface_facing_the_bone_or_far_from_it_is_not_chosen() {
        let bone = Bone {
            start: Vec3::ZERO,
            end: Vec3::X,
            radius: 0.05,
        };
        let p = vec![
            Vec3::new(0.5, 0.05, 0.0),
            Vec3::new(0.5, 0.05, 0.0),
            Vec3::new(0.5, 0.5, 0.0),
        ];
        let n = vec![Vec3::Y, -Vec3::Y, Vec3::Y];
        let settings = ClusterSettings {
            min_markers: 1,
            ..ClusterSettings::default()
        };
        assert_eq!(choose_markers(&p, &n, &[bone], &settings), vec![vec![0]]);
        let too_few = ClusterSettings {
            min_markers: 2,
            ..settings
        };
        assert_eq!(
            choose_markers(&p, &n, &[bone], &too_few),
            vec![Vec::<u32>::new()]
        );
    }
}
