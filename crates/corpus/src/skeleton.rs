//! The corpus skeleton: the 75 ZeroEGGS joints (`motion::zeggs` names and parents) with our own bone
//! lengths, in cm, for an adult of about 175 cm, in a T-pose facing +Z with +Y up (the character's right
//! arm along −X). Channels as ZeroEGGS writes them: the root `Xposition Yposition Zposition Zrotation
//! Yrotation Xrotation`, every other joint `Zrotation Yrotation Xrotation`; leaves get a zero End Site.

use glam::DVec3;
use motion::zeggs::{JOINT_COUNT, JOINT_NAMES, PARENTS};
use motion::{Channel, Joint, Skeleton};

/// Height of the hips above the ground in the rest pose, cm (the legs' length).
pub const HIPS_HEIGHT_CM: f64 = 97.5;

/// Rest offset from the parent of the joints on the middle line and the right side, cm. Left joints
/// are the mirror images (x negated) of their right twins.
const OFFSETS_CM: [(&str, [f64; 3]); 42] = [
    ("Hips", [0.0, HIPS_HEIGHT_CM, 0.0]),
    ("Spine", [0.0, 8.0, -1.5]),
    ("Spine1", [0.0, 9.5, 0.0]),
    ("Spine2", [0.0, 10.5, 0.0]),
    ("Spine3", [0.0, 11.0, 0.0]),
    ("Neck", [0.0, 15.5, 0.5]),
    ("Neck1", [0.0, 4.8, 0.5]),
    ("Head", [0.0, 4.8, 0.5]),
    ("HeadEnd", [0.0, 12.5, 0.0]),
    ("RightShoulder", [-3.2, 12.0, -0.5]),
    ("RightArm", [-13.0, 0.0, 0.0]),
    ("RightForeArm", [-28.0, 0.0, 0.0]),
    ("RightHand", [-25.5, 0.0, 0.0]),
    ("RightHandThumb1", [-3.5, -2.5, 3.2]),
    ("RightHandThumb2", [-3.2, 0.0, 0.0]),
    ("RightHandThumb3", [-3.0, 0.0, 0.0]),
    ("RightHandThumb4", [-2.6, 0.0, 0.0]),
    ("RightHandIndex1", [-9.5, 0.3, 2.4]),
    ("RightHandIndex2", [-4.0, 0.0, 0.0]),
    ("RightHandIndex3", [-2.8, 0.0, 0.0]),
    ("RightHandIndex4", [-2.3, 0.0, 0.0]),
    ("RightHandMiddle1", [-9.8, 0.3, 0.3]),
    ("RightHandMiddle2", [-4.4, 0.0, 0.0]),
    ("RightHandMiddle3", [-3.1, 0.0, 0.0]),
    ("RightHandMiddle4", [-2.5, 0.0, 0.0]),
    ("RightHandRing1", [-9.2, 0.2, -1.8]),
    ("RightHandRing2", [-4.0, 0.0, 0.0]),
    ("RightHandRing3", [-3.0, 0.0, 0.0]),
    ("RightHandRing4", [-2.4, 0.0, 0.0]),
    ("RightHandPinky1", [-8.4, 0.0, -3.8]),
    ("RightHandPinky2", [-3.2, 0.0, 0.0]),
    ("RightHandPinky3", [-2.4, 0.0, 0.0]),
    ("RightHandPinky4", [-2.1, 0.0, 0.0]),
    ("RightForeArmEnd", [0.0, 0.0, 0.0]),
    ("RightArmEnd", [0.0, 0.0, 0.0]),
    ("RightUpLeg", [-9.5, -3.0, 0.5]),
    ("RightLeg", [0.0, -44.0, 0.0]),
    ("RightFoot", [0.0, -43.0, -0.5]),
    ("RightToeBase", [0.0, -7.5, 13.0]),
    ("RightToeBaseEnd", [0.0, 0.0, 6.5]),
    ("RightLegEnd", [0.0, 0.0, 0.0]),
    ("RightUpLegEnd", [0.0, 0.0, 0.0]),
];

/// The rest offset of `name`, cm.
fn offset_cm(name: &str) -> DVec3 {
    let (twin, mirror) = match name.strip_prefix("Left") {
        Some(rest) => (format!("Right{rest}"), true),
        None => (name.to_string(), false),
    };
    let [x, y, z] = OFFSETS_CM.iter().find(|(n, _)| *n == twin).map(|(_, o)| *o).unwrap_or([0.0; 3]);
    DVec3::new(if mirror { -x } else { x }, y, z)
}

/// The ZeroEGGS skeleton with the corpus's bone lengths and channel layout.
pub fn skeleton() -> Skeleton {
    use Channel::*;
    let has_child = |j: usize| PARENTS.contains(&Some(j));
    let joints = (0..JOINT_COUNT)
        .map(|j| Joint {
            name: JOINT_NAMES[j].to_string(),
            parent: PARENTS[j],
            offset: offset_cm(JOINT_NAMES[j]),
            channels: match PARENTS[j] {
                None => vec![Xposition, Yposition, Zposition, Zrotation, Yrotation, Xrotation],
                Some(_) => vec![Zrotation, Yrotation, Xrotation],
            },
            end_site: (!has_child(j)).then_some(DVec3::ZERO),
        })
        .collect();
    Skeleton { joints }
}

/// Index of a ZeroEGGS joint by name; panics on a name that is not one (a programming error).
pub fn joint(name: &str) -> usize {
    JOINT_NAMES.iter().position(|n| *n == name).unwrap_or_else(|| panic!("no ZeroEGGS joint {name}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_joint_has_an_offset_and_the_body_is_plausible() {
        let s = skeleton();
        assert_eq!(s.joints.len(), 75);
        assert_eq!(s.channel_count(), 6 + 74 * 3);
        let named: Vec<&str> = OFFSETS_CM.iter().map(|(n, _)| *n).collect();
        for name in JOINT_NAMES {
            let twin = name.replacen("Left", "Right", 1);
            assert!(named.contains(&twin.as_str()), "{name} has no offset");
        }
        // Rest-pose heights: head top about 175 cm, arm span about 170 cm, symmetric.
        let rest = |name: &str| {
            let mut j = Some(joint(name));
            let mut p = DVec3::ZERO;
            while let Some(i) = j {
                p += s.joints[i].offset;
                j = s.joints[i].parent;
            }
            p
        };
        let top = rest("HeadEnd").y;
        assert!((165.0..185.0).contains(&top), "{top}");
        let span = rest("LeftHandMiddle4").x - rest("RightHandMiddle4").x;
        assert!((155.0..185.0).contains(&span), "{span}");
        assert_eq!(rest("LeftHand").x, -rest("RightHand").x);
        assert!(rest("RightToeBaseEnd").y.abs() < 1e-9, "feet on the ground");
    }
}
