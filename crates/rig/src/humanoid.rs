//! Humanoid bones (VRM's names) and how each common rig names them: ZeroEGGS, Mixamo, CMU, the
//! Unreal mannequin, SMPL-X and VRM, or a user's TOML map. A [`RigMap`] is one skeleton's checked
//! bone → joint assignment.

use crate::Error;
use motion::Skeleton;
use std::collections::BTreeMap;
use std::path::Path;
use std::sync::LazyLock;

/// One humanoid bone: its name, its parent bone, and the bones that continue its chain, in order of
/// preference (the first one both rigs have gives the bone's direction).
#[derive(Debug)]
pub struct HumanBone {
    pub name: String,
    pub parent: Option<usize>,
    pub next: Vec<usize>,
}

/// Every humanoid bone, parents first.
pub static BONES: LazyLock<Vec<HumanBone>> = LazyLock::new(build_bones);

/// The index of a humanoid bone by name.
pub fn bone_index(name: &str) -> Option<usize> {
    BONES.iter().position(|b| b.name == name)
}

fn build_bones() -> Vec<HumanBone> {
    let mut table: Vec<(String, Option<String>, Vec<String>)> = Vec::new();
    let mut add = |name: &str, parent: Option<&str>, next: &[&str]| {
        table.push((name.into(), parent.map(Into::into), next.iter().map(|s| s.to_string()).collect()))
    };
    add("hips", None, &["spine"]);
    add("spine", Some("hips"), &["chest", "upperChest", "neck"]);
    add("chest", Some("spine"), &["upperChest", "neck"]);
    add("upperChest", Some("chest"), &["neck"]);
    add("neck", Some("upperChest"), &["head"]);
    add("head", Some("neck"), &[]);
    for side in ["left", "right"] {
        let s = |bone: &str| format!("{side}{bone}");
        add(&s("Shoulder"), Some("upperChest"), &[&s("UpperArm")]);
        add(&s("UpperArm"), Some(&s("Shoulder")), &[&s("LowerArm")]);
        add(&s("LowerArm"), Some(&s("UpperArm")), &[&s("Hand")]);
        add(&s("Hand"), Some(&s("LowerArm")), &[&s("MiddleProximal")]);
        for (finger, parts) in FINGERS {
            for (k, part) in parts.iter().enumerate() {
                let parent = if k == 0 { s("Hand") } else { s(&format!("{finger}{}", parts[k - 1])) };
                let next: Vec<String> =
                    parts.get(k + 1).map(|p| s(&format!("{finger}{p}"))).into_iter().collect();
                let next: Vec<&str> = next.iter().map(String::as_str).collect();
                add(&s(&format!("{finger}{part}")), Some(&parent), &next);
            }
        }
        add(&s("UpperLeg"), Some("hips"), &[&s("LowerLeg")]);
        add(&s("LowerLeg"), Some(&s("UpperLeg")), &[&s("Foot")]);
        add(&s("Foot"), Some(&s("LowerLeg")), &[&s("Toes")]);
        add(&s("Toes"), Some(&s("Foot")), &[]);
    }
    let index = |name: &str| table.iter().position(|(n, _, _)| n == name).expect("a bone of the table");
    table
        .iter()
        .map(|(name, parent, next)| HumanBone {
            name: name.clone(),
            parent: parent.as_deref().map(index),
            next: next.iter().map(|n| index(n)).collect(),
        })
        .collect()
}

/// The fingers and their bones, thumb first (VRM 1.0 names).
const FINGERS: [(&str, [&str; 3]); 5] = [
    ("Thumb", ["Metacarpal", "Proximal", "Distal"]),
    ("Index", ["Proximal", "Intermediate", "Distal"]),
    ("Middle", ["Proximal", "Intermediate", "Distal"]),
    ("Ring", ["Proximal", "Intermediate", "Distal"]),
    ("Little", ["Proximal", "Intermediate", "Distal"]),
];

/// The rigs whose joint names are built in.
pub fn built_in_rigs() -> impl Iterator<Item = &'static str> {
    RIGS.iter().map(|(name, _)| *name).chain(["vrm"])
}

/// How a built-in rig names the humanoid bones. Patterns name a side's bones with `{side}` (left),
/// `{Side}` (Left), `{S}` (L) or `{s}` (l), and a finger's with `{finger}` and `{k}` (1 to 3).
struct RigNames {
    /// hips, spine, chest, upperChest, neck, head.
    centre: [&'static str; 6],
    /// The pattern of a limb bone, with `{bone}` for the names in `limbs`.
    limb: &'static str,
    /// Shoulder, UpperArm, LowerArm, Hand, UpperLeg, LowerLeg, Foot, Toes.
    limbs: [&'static str; 8],
    /// The pattern of a finger bone and the names of thumb, index, middle, ring and little finger,
    /// for rigs with fingers.
    fingers: Option<(&'static str, [&'static str; 5])>,
    /// Further (bone, joint) patterns.
    extra: &'static [(&'static str, &'static str)],
}

/// The limb bones of [`RigNames::limbs`], in its order.
const LIMBS: [&str; 8] = ["Shoulder", "UpperArm", "LowerArm", "Hand", "UpperLeg", "LowerLeg", "Foot", "Toes"];

/// The rigs whose joint names are built in: their names, and how they name the bones (VRM names
/// them as [`BONES`] does).
const RIGS: [(&str, RigNames); 5] = [
    ("zeggs", ZEGGS),
    // Mixamo's names are ZeroEGGS's behind a `mixamorig:` namespace.
    ("mixamo", ZEGGS),
    (
        "cmu",
        RigNames {
            centre: ["Hips", "LowerBack", "Spine", "Spine1", "Neck", "Head"],
            limbs: ["Shoulder", "Arm", "ForeArm", "Hand", "UpLeg", "Leg", "Foot", "ToeBase"],
            fingers: None,
            extra: &[("{side}ThumbProximal", "{S}Thumb")],
            ..ZEGGS
        },
    ),
    (
        "unreal",
        RigNames {
            centre: ["pelvis", "spine_01", "spine_02", "spine_03", "neck_01", "head"],
            limb: "{bone}_{s}",
            limbs: ["clavicle", "upperarm", "lowerarm", "hand", "thigh", "calf", "foot", "ball"],
            fingers: Some(("{finger}_0{k}_{s}", ["thumb", "index", "middle", "ring", "pinky"])),
            extra: &[],
        },
    ),
    (
        "smplx",
        RigNames {
            centre: ["pelvis", "spine1", "spine2", "spine3", "neck", "head"],
            limb: "{side}_{bone}",
            limbs: ["collar", "shoulder", "elbow", "wrist", "hip", "knee", "ankle", "foot"],
            fingers: Some(("{side}_{finger}{k}", ["thumb", "index", "middle", "ring", "pinky"])),
            extra: &[],
        },
    ),
];

const ZEGGS: RigNames = RigNames {
    centre: ["Hips", "Spine", "Spine1", "Spine2", "Neck", "Head"],
    limb: "{Side}{bone}",
    limbs: ["Shoulder", "Arm", "ForeArm", "Hand", "UpLeg", "Leg", "Foot", "ToeBase"],
    fingers: Some(("{Side}Hand{finger}{k}", ["Thumb", "Index", "Middle", "Ring", "Pinky"])),
    extra: &[],
};

/// A built-in rig's names: humanoid bone → joint name.
fn built_in(rig: &str) -> Vec<(String, String)> {
    let Some((_, names)) = RIGS.iter().find(|(name, _)| *name == rig) else {
        return BONES.iter().map(|b| (b.name.clone(), b.name.clone())).collect();
    };
    let centre = ["hips", "spine", "chest", "upperChest", "neck", "head"];
    let mut map: Vec<(String, String)> =
        centre.iter().zip(names.centre).map(|(bone, joint)| (bone.to_string(), joint.to_string())).collect();
    for (side, upper, letter) in [("left", "Left", "L"), ("right", "Right", "R")] {
        let fill = |pattern: &str| {
            pattern
                .replace("{side}", side)
                .replace("{Side}", upper)
                .replace("{S}", letter)
                .replace("{s}", &letter.to_lowercase())
        };
        for (bone, joint) in LIMBS.iter().zip(names.limbs) {
            map.push((format!("{side}{bone}"), fill(&names.limb.replace("{bone}", joint))));
        }
        if let Some((pattern, theirs)) = names.fingers {
            for ((finger, parts), theirs) in FINGERS.iter().zip(theirs) {
                for (k, part) in parts.iter().enumerate() {
                    let joint = pattern.replace("{finger}", theirs).replace("{k}", &(k + 1).to_string());
                    map.push((format!("{side}{finger}{part}"), fill(&joint)));
                }
            }
        }
        map.extend(names.extra.iter().map(|(bone, joint)| (fill(bone), fill(joint))));
    }
    map
}

/// A joint name without its namespace prefix (`mixamorig:Hips` → `Hips`).
fn plain(name: &str) -> &str {
    name.rsplit(':').next().unwrap_or(name)
}

/// One skeleton's humanoid bones: bone index → joint index.
#[derive(Debug, Clone, PartialEq)]
pub struct RigMap {
    /// Where the names came from: a built-in rig's name, or the map file.
    pub source: String,
    pub joints: Vec<Option<usize>>,
}

impl RigMap {
    /// The built-in rig that names the most of `skeleton`'s joints (at least its hips and four more).
    pub fn detect(skeleton: &Skeleton) -> Result<RigMap, Error> {
        let mut best: Option<RigMap> = None;
        for rig in built_in_rigs() {
            // Mixamo's names are ZeroEGGS's behind a `mixamorig:` namespace (`mixamorig1:` too).
            let named = |joint: &str, name: &str| match rig {
                "mixamo" => joint.starts_with("mixamorig") && plain(joint) == name,
                _ => joint == name,
            };
            let joints =
                resolve(&built_in(rig), |name| skeleton.joints.iter().position(|j| named(&j.name, name)));
            let map = RigMap { source: rig.into(), joints };
            if map.count() > best.as_ref().map_or(0, RigMap::count) {
                best = Some(map);
            }
        }
        match best {
            Some(map) if map.count() >= 5 && map.joints[0].is_some() => map.checked(skeleton),
            found => Err(Error::Map(format!(
                "no built-in rig ({}) names this skeleton's hips and limbs (the best, {}, names {} of its {} joints); give a map",
                built_in_rigs().collect::<Vec<_>>().join(", "),
                found.as_ref().map_or("none", |m| m.source.as_str()),
                found.as_ref().map_or(0, RigMap::count),
                skeleton.joints.len()
            ))),
        }
    }

    /// A user's map: a TOML table of humanoid bone = "joint name" (`hips = "pelvis"`).
    pub fn read(path: &Path, skeleton: &Skeleton) -> Result<RigMap, Error> {
        let at = |message: String| Error::Map(format!("{}: {message}", path.display()));
        let text = std::fs::read_to_string(path).map_err(|e| at(e.to_string()))?;
        let table: BTreeMap<String, String> =
            toml::from_str(&text).map_err(|e| at(format!("expected lines of bone = \"joint\": {e}")))?;
        let mut joints = vec![None; BONES.len()];
        for (bone, joint) in &table {
            let b = bone_index(bone).ok_or_else(|| {
                at(format!("'{bone}' is not a humanoid bone (expected one of {})", names().join(", ")))
            })?;
            let j = skeleton.index_of(joint).ok_or_else(|| {
                at(format!("{bone} = \"{joint}\": the skeleton has no joint named \"{joint}\""))
            })?;
            joints[b] = Some(j);
        }
        RigMap { source: path.display().to_string(), joints }.checked(skeleton).map_err(|e| at(e.to_string()))
    }

    /// How many humanoid bones are assigned.
    pub fn count(&self) -> usize {
        self.joints.iter().flatten().count()
    }

    /// The hips are assigned, no joint twice, and every bone's joint lies below the joint of its
    /// nearest assigned ancestor bone (a map that crosses the hierarchy, or turns back on itself, fails).
    fn checked(self, skeleton: &Skeleton) -> Result<RigMap, Error> {
        let name = |j: usize| skeleton.joints[j].name.as_str();
        if self.joints[0].is_none() {
            return Err(Error::Map("the map has no hips (the root of the humanoid bones)".into()));
        }
        for (b, joint) in self.joints.iter().enumerate() {
            let Some(j) = *joint else { continue };
            if let Some(other) = self.joints[..b].iter().position(|o| *o == Some(j)) {
                return Err(Error::Map(format!(
                    "joint {} is both {} and {}",
                    name(j),
                    BONES[other].name,
                    BONES[b].name
                )));
            }
            let mut ancestor = BONES[b].parent;
            while let Some(a) = ancestor {
                if let Some(aj) = self.joints[a] {
                    if !is_below(skeleton, j, aj) {
                        return Err(Error::Map(format!(
                            "{} ({}) is not below {} ({}): the map crosses the skeleton's hierarchy",
                            BONES[b].name,
                            name(j),
                            BONES[a].name,
                            name(aj)
                        )));
                    }
                    break;
                }
                ancestor = BONES[a].parent;
            }
        }
        Ok(self)
    }
}

fn resolve(names: &[(String, String)], find: impl Fn(&str) -> Option<usize>) -> Vec<Option<usize>> {
    let mut joints = vec![None; BONES.len()];
    for (bone, joint) in names {
        if let (Some(b), Some(j)) = (bone_index(bone), find(joint)) {
            joints[b] = Some(j);
        }
    }
    joints
}

/// Whether joint `j` is a strict descendant of joint `ancestor`.
fn is_below(skeleton: &Skeleton, j: usize, ancestor: usize) -> bool {
    let mut at = skeleton.joints[j].parent;
    let mut steps = 0;
    while let Some(p) = at {
        if p == ancestor {
            return true;
        }
        steps += 1;
        if steps > skeleton.joints.len() {
            return false;
        }
        at = skeleton.joints[p].parent;
    }
    false
}

fn names() -> Vec<&'static str> {
    BONES.iter().map(|b| b.name.as_str()).collect()
}
