//! Which skin joints are calibrated.

use crate::SynthError;

/// Words of limb joints worth tracking, matched case-insensitively.
const LIMB_WORDS: [&str; 10] = [
    "shoulder", "elbow", "wrist", "hip", "knee", "ankle", "arm", "leg", "forearm", "thigh",
];

/// Indices of the joints to calibrate: the `requested` names (in that order),
/// or by default every joint whose name has a limb word (arm, leg, elbow,
/// knee, ...) and that has a parent joint, falling back to every joint with a
/// parent joint.
pub fn select_joints(
    names: &[&str],
    parents: &[Option<usize>],
    requested: Option<&[String]>,
) -> Result<Vec<usize>, SynthError> {
    if let Some(requested) = requested {
        return requested
            .iter()
            .map(|name| {
                names
                    .iter()
                    .position(|n| n == name)
                    .ok_or_else(|| SynthError::UnknownJoint {
                        name: name.clone(),
                        available: names.join(", "),
                    })
            })
            .collect();
    }
    let has_parent = |j: usize| parents.get(j).copied().flatten().is_some();
    let limbs: Vec<usize> = (0..names.len())
        .filter(|&j| {
            let lower = names[j].to_lowercase();
            has_parent(j) && LIMB_WORDS.iter().any(|w| lower.contains(w))
        })
        .collect();
    if !limbs.is_empty() {
        return Ok(limbs);
    }
    Ok((0..names.len()).filter(|&j| has_parent(j)).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_pick_limbs_and_unknown_names_list_the_joints() {
        let names = ["torso", "arm_R", "arm_R_2", "neck"];
        let parents = [None, Some(0), Some(1), Some(0)];
        assert_eq!(select_joints(&names, &parents, None).unwrap(), [1, 2]);
        let plain = ["Bone", "Bone.001"];
        assert_eq!(select_joints(&plain, &[None, Some(0)], None).unwrap(), [1]);
        let e = select_joints(&names, &parents, Some(&["elbow".into()]))
            .unwrap_err()
            .to_string();
        assert!(
            e.contains("`elbow`") && e.contains("torso, arm_R, arm_R_2, neck"),
            "{e}"
        );
        assert_eq!(
            select_joints(&names, &parents, Some(&["neck".into()])).unwrap(),
            [3]
        );
    }
}
