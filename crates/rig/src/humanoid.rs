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
pub const BUILT_IN: [&str; 6] = ["zeggs", "mixamo", "cmu", "unreal", "smplx", "vrm"];

/// A built-in rig's names: humanoid bone → joint name (Mixamo's are ZeroEGGS's, behind its
/// namespace prefix).
fn built_in(rig: &str) -> Vec<(String, String)> {
    let mut map = Vec::new();
    let sides = [("left", "Left", "L", "l"), ("right", "Right", "R", "r")];
    let mut put = |bone: String, joint: String| map.push((bone, joint));
    match rig {
        "zeggs" | "mixamo" => {
            for (bone, joint) in [
                ("hips", "Hips"),
                ("spine", "Spine"),
                ("chest", "Spine1"),
                ("upperChest", "Spine2"),
                ("neck", "Neck"),
                ("head", "Head"),
            ] {
                put(bone.into(), joint.into());
            }
            for (side, s, _, _) in sides {
                for (bone, joint) in [
                    ("Shoulder", "Shoulder"),
                    ("UpperArm", "Arm"),
                    ("LowerArm", "ForeArm"),
                    ("Hand", "Hand"),
                    ("UpperLeg", "UpLeg"),
                    ("LowerLeg", "Leg"),
                    ("Foot", "Foot"),
                    ("Toes", "ToeBase"),
                ] {
                    put(format!("{side}{bone}"), format!("{s}{joint}"));
                }
                for ((finger, parts), theirs) in
                    FINGERS.iter().zip(["Thumb", "Index", "Middle", "Ring", "Pinky"])
                {
                    for (k, part) in parts.iter().enumerate() {
                        put(format!("{side}{finger}{part}"), format!("{s}Hand{theirs}{}", k + 1));
                    }
                }
            }
        }
        "cmu" => {
            for (bone, joint) in [
                ("hips", "Hips"),
                ("spine", "LowerBack"),
                ("chest", "Spine"),
                ("upperChest", "Spine1"),
                ("neck", "Neck"),
                ("head", "Head"),
            ] {
                put(bone.into(), joint.into());
            }
            for (side, s, l, _) in sides {
                for (bone, joint) in [
                    ("Shoulder", "Shoulder"),
                    ("UpperArm", "Arm"),
                    ("LowerArm", "ForeArm"),
                    ("Hand", "Hand"),
                    ("UpperLeg", "UpLeg"),
                    ("LowerLeg", "Leg"),
                    ("Foot", "Foot"),
                    ("Toes", "ToeBase"),
                ] {
                    put(format!("{side}{bone}"), format!("{s}{joint}"));
                }
                put(format!("{side}ThumbProximal"), format!("{l}Thumb"));
            }
        }
        "unreal" => {
            for (bone, joint) in [
                ("hips", "pelvis"),
                ("spine", "spine_01"),
                ("chest", "spine_02"),
                ("upperChest", "spine_03"),
                ("neck", "neck_01"),
                ("head", "head"),
            ] {
                put(bone.into(), joint.into());
            }
            for (side, _, _, s) in sides {
                for (bone, joint) in [
                    ("Shoulder", "clavicle"),
                    ("UpperArm", "upperarm"),
                    ("LowerArm", "lowerarm"),
                    ("Hand", "hand"),
                    ("UpperLeg", "thigh"),
                    ("LowerLeg", "calf"),
                    ("Foot", "foot"),
                    ("Toes", "ball"),
                ] {
                    put(format!("{side}{bone}"), format!("{joint}_{s}"));
                }
                for ((finger, parts), theirs) in
                    FINGERS.iter().zip(["thumb", "index", "middle", "ring", "pinky"])
                {
                    for (k, part) in parts.iter().enumerate() {
                        put(format!("{side}{finger}{part}"), format!("{theirs}_0{}_{s}", k + 1));
                    }
                }
            }
        }
        "smplx" => {
            for (bone, joint) in [
                ("hips", "pelvis"),
                ("spine", "spine1"),
                ("chest", "spine2"),
                ("upperChest", "spine3"),
                ("neck", "neck"),
                ("head", "head"),
            ] {
                put(bone.into(), joint.into());
            }
            for (side, _, _, _) in sides {
                for (bone, joint) in [
                    ("Shoulder", "collar"),
                    ("UpperArm", "shoulder"),
                    ("LowerArm", "elbow"),
                    ("Hand", "wrist"),
                    ("UpperLeg", "hip"),
                    ("LowerLeg", "knee"),
                    ("Foot", "ankle"),
                    ("Toes", "foot"),
                ] {
                    put(format!("{side}{bone}"), format!("{side}_{joint}"));
                }
                for ((finger, parts), theirs) in
                    FINGERS.iter().zip(["thumb", "index", "middle", "ring", "pinky"])
                {
                    for (k, part) in parts.iter().enumerate() {
                        put(format!("{side}{finger}{part}"), format!("{side}_{theirs}{}", k + 1));
                    }
                }
            }
        }
        _ => {
            for bone in BONES.iter() {
                put(bone.name.clone(), bone.name.clone());
            }
        }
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
        for rig in BUILT_IN {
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
                BUILT_IN.join(", "),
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
