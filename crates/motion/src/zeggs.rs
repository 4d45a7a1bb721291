//! The 75-joint ZeroEGGS skeleton (the one DiffuseStyleGesture's 1141-d features are defined on).
//!
//! Names and parents are those of ZeroEGGS `data/processed_v1/data_definition.json` (also hard-coded in
//! DSG `process_zeggs_bvh.py`). The depth-first order of the hierarchy equals the index order. Feature
//! files list joints in this order, whatever order a BVH file stores them in: [`match_joints`] maps a
//! file's skeleton onto it by name.

/// Number of joints of the ZeroEGGS skeleton.
pub const JOINT_COUNT: usize = 75;

/// Joint names, in feature order.
pub const JOINT_NAMES: [&str; JOINT_COUNT] = [
    "Hips",
    "Spine",
    "Spine1",
    "Spine2",
    "Spine3",
    "Neck",
    "Neck1",
    "Head",
    "HeadEnd",
    "RightShoulder",
    "RightArm",
    "RightForeArm",
    "RightHand",
    "RightHandThumb1",
    "RightHandThumb2",
    "RightHandThumb3",
    "RightHandThumb4",
    "RightHandIndex1",
    "RightHandIndex2",
    "RightHandIndex3",
    "RightHandIndex4",
    "RightHandMiddle1",
    "RightHandMiddle2",
    "RightHandMiddle3",
    "RightHandMiddle4",
    "RightHandRing1",
    "RightHandRing2",
    "RightHandRing3",
    "RightHandRing4",
    "RightHandPinky1",
    "RightHandPinky2",
    "RightHandPinky3",
    "RightHandPinky4",
    "RightForeArmEnd",
    "RightArmEnd",
    "LeftShoulder",
    "LeftArm",
    "LeftForeArm",
    "LeftHand",
    "LeftHandThumb1",
    "LeftHandThumb2",
    "LeftHandThumb3",
    "LeftHandThumb4",
    "LeftHandIndex1",
    "LeftHandIndex2",
    "LeftHandIndex3",
    "LeftHandIndex4",
    "LeftHandMiddle1",
    "LeftHandMiddle2",
    "LeftHandMiddle3",
    "LeftHandMiddle4",
    "LeftHandRing1",
    "LeftHandRing2",
    "LeftHandRing3",
    "LeftHandRing4",
    "LeftHandPinky1",
    "LeftHandPinky2",
    "LeftHandPinky3",
    "LeftHandPinky4",
    "LeftForeArmEnd",
    "LeftArmEnd",
    "RightUpLeg",
    "RightLeg",
    "RightFoot",
    "RightToeBase",
    "RightToeBaseEnd",
    "RightLegEnd",
    "RightUpLegEnd",
    "LeftUpLeg",
    "LeftLeg",
    "LeftFoot",
    "LeftToeBase",
    "LeftToeBaseEnd",
    "LeftLegEnd",
    "LeftUpLegEnd",
];

/// Parent index of every joint (`None` for the root `Hips`), in feature order.
pub const PARENTS: [Option<usize>; JOINT_COUNT] = {
    const RAW: [i32; JOINT_COUNT] = [
        -1, 0, 1, 2, 3, 4, 5, 6, 7, 4, 9, 10, 11, 12, 13, 14, 15, 12, 17, 18, 19, 12, 21, 22, 23, 12, 25, 26,
        27, 12, 29, 30, 31, 12, 11, 4, 35, 36, 37, 38, 39, 40, 41, 38, 43, 44, 45, 38, 47, 48, 49, 38, 51,
        52, 53, 38, 55, 56, 57, 38, 37, 0, 61, 62, 63, 64, 63, 62, 0, 68, 69, 70, 71, 70, 69,
    ];
    let mut out = [None; JOINT_COUNT];
    let mut i = 0;
    while i < JOINT_COUNT {
        if RAW[i] >= 0 {
            out[i] = Some(RAW[i] as usize);
        }
        i += 1;
    }
    out
};

/// Index of `Hips` (the root; its forward axis gives the character's facing).
pub const HIPS: usize = 0;
/// Index of `Spine2` (projected on the ground it is the features' root position).
pub const SPINE2: usize = 3;
/// Index of `Head` (its forward axis gives the gaze direction).
pub const HEAD: usize = 7;

/// A skeleton that is not the ZeroEGGS one.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SkeletonMismatch {
    #[error(
        "not the 75-joint ZeroEGGS skeleton: missing joints [{}], unexpected joints [{}]",
        missing.join(", "),
        unexpected.join(", ")
    )]
    Joints { missing: Vec<String>, unexpected: Vec<String> },
    #[error("joint '{joint}' has parent '{found}', the ZeroEGGS skeleton has '{expected}'")]
    Parent { joint: String, found: String, expected: String },
}

/// For each ZeroEGGS joint (feature order), the index of the joint with that name among `names`
/// (a file's joints, whose parents are `parents`).
///
/// Fails when names are missing or extra (listing both), or when a joint hangs off another parent.
pub fn match_joints<S: AsRef<str>>(
    names: &[S],
    parents: &[Option<usize>],
) -> Result<Vec<usize>, SkeletonMismatch> {
    let index_of = |name: &str| names.iter().position(|n| n.as_ref() == name);
    let missing: Vec<String> =
        JOINT_NAMES.iter().filter(|n| index_of(n).is_none()).map(|n| n.to_string()).collect();
    let unexpected: Vec<String> =
        names.iter().map(AsRef::as_ref).filter(|n| !JOINT_NAMES.contains(n)).map(str::to_string).collect();
    if !missing.is_empty() || !unexpected.is_empty() || names.len() != JOINT_COUNT {
        return Err(SkeletonMismatch::Joints { missing, unexpected });
    }
    let map: Vec<usize> = JOINT_NAMES.iter().filter_map(|n| index_of(n)).collect();
    for (z, &file_index) in map.iter().enumerate() {
        let found = parents.get(file_index).copied().flatten().map_or("(none)".into(), |p| {
            names.get(p).map_or_else(|| format!("#{p}"), |n| n.as_ref().to_string())
        });
        let expected = PARENTS[z].map_or("(none)".into(), |p| JOINT_NAMES[p].to_string());
        if found != expected {
            return Err(SkeletonMismatch::Parent { joint: JOINT_NAMES[z].into(), found, expected });
        }
    }
    Ok(map)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    #[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
    fn matches_the_zeroeggs_data_definition() {
        let Some(path) = fileio::fixture("zeggs/zeggs_data_definition_v1.json") else { return };
        let json: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
        let names: Vec<&str> =
            json["bone_names"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
        let parents: Vec<i64> =
            json["parents"].as_array().unwrap().iter().map(|v| v.as_i64().unwrap()).collect();
        assert_eq!(names, JOINT_NAMES);
        let ours: Vec<i64> = PARENTS.iter().map(|p| p.map_or(-1, |p| p as i64)).collect();
        assert_eq!(parents, ours);
    }

    #[test]
    fn parents_precede_children_and_named_indices_fit() {
        for (i, p) in PARENTS.iter().enumerate() {
            assert_eq!(p.is_none(), i == 0);
            assert!(p.is_none_or(|p| p < i), "joint {i}");
        }
        assert_eq!(JOINT_NAMES[HIPS], "Hips");
        assert_eq!(JOINT_NAMES[SPINE2], "Spine2");
        assert_eq!(JOINT_NAMES[HEAD], "Head");
    }

    #[test]
    fn joints_match_by_name_and_mismatches_are_listed() {
        // The same skeleton stored in reverse order maps back by name.
        let names: Vec<&str> = JOINT_NAMES.iter().rev().copied().collect();
        let parents: Vec<Option<usize>> =
            (0..JOINT_COUNT).map(|f| PARENTS[JOINT_COUNT - 1 - f].map(|p| JOINT_COUNT - 1 - p)).collect();
        let map = match_joints(&names, &parents).unwrap();
        assert!(map.iter().enumerate().all(|(z, &f)| names[f] == JOINT_NAMES[z]));

        let mut renamed: Vec<&str> = JOINT_NAMES.to_vec();
        renamed[7] = "Skull";
        let err = match_joints(&renamed, &PARENTS).unwrap_err().to_string();
        assert!(err.contains("missing joints [Head]") && err.contains("unexpected joints [Skull]"), "{err}");

        let mut reparented = PARENTS;
        reparented[8] = Some(6);
        let err = match_joints(&JOINT_NAMES, &reparented).unwrap_err().to_string();
        assert!(err.contains("'HeadEnd' has parent 'Neck1'") && err.contains("'Head'"), "{err}");
    }
}
