//! Motion on a user's character (.glb): a rig posed away from its BVH rest, under a turned and scaled
//! armature node, is animated so that every shared bone points as the source's, and the file keeps
//! its mesh, skin and own animations.

mod common;

use common::{source, target, world_positions};
use glam::{DQuat, DVec3, Vec3};
use motion::pose::LocalPose;
use motion::Bvh;
use rig::humanoid::{RigMap, BONES};
use rig::{Character, GlbOptions};

/// The Unreal-named body as a character file: its default pose bent away from the BVH rest (so its
/// rest rotations are not the identity), in metres, under an `Armature` node turned 30° about the
/// vertical, scaled by 2 and moved.
fn character() -> Vec<u8> {
    let skeleton = target();
    let n = skeleton.joints.len();
    let bend = |j: usize| {
        DQuat::from_euler(glam::EulerRot::ZXY, 0.2 * (j as f64).sin(), 0.1 * j as f64 % 0.3, 0.05 * j as f64)
    };
    let pose = LocalPose {
        joints: n,
        frames: 1,
        rot: (0..n).map(bend).collect(),
        pos: skeleton.joints.iter().map(|j| j.offset).collect(),
    };
    let posed = Bvh::from_local_pose(&skeleton, &pose, 1.0 / 30.0).unwrap();
    let glb = rig::to_glb(&posed, &GlbOptions::default()).unwrap();
    wrap_in_armature(&glb)
}

/// `glb` with its scene's joint root under a new `Armature` node.
fn wrap_in_armature(glb: &[u8]) -> Vec<u8> {
    let json_len = u32::from_le_bytes(glb[12..16].try_into().unwrap()) as usize;
    let mut doc: serde_json::Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    let armature = doc["nodes"].as_array().unwrap().len();
    let turn = DQuat::from_rotation_y(30f64.to_radians()).as_quat().to_array();
    doc["nodes"].as_array_mut().unwrap().push(serde_json::json!({
        "name": "Armature", "rotation": turn, "scale": [2.0, 2.0, 2.0], "translation": [0.3, 0.0, -0.2], "children": [0],
    }));
    doc["scenes"][0]["nodes"][0] = armature.into();
    let mut text = serde_json::to_vec(&doc).unwrap();
    text.resize(text.len().next_multiple_of(4), b' ');
    let bin = &glb[20 + json_len..];
    let mut out = b"glTF".to_vec();
    out.extend(2u32.to_le_bytes());
    out.extend(((12 + 8 + text.len() + bin.len()) as u32).to_le_bytes());
    out.extend((text.len() as u32).to_le_bytes());
    out.extend(b"JSON");
    out.extend(text);
    out.extend(bin);
    out
}

#[test]
fn the_character_moves_as_the_source_under_its_armature() {
    let src = source();
    let character = Character::parse(&character(), "character.glb").unwrap();
    let (map_s, map_c) =
        (RigMap::detect(&src.skeleton).unwrap(), RigMap::detect(character.skeleton()).unwrap());
    assert_eq!(map_c.source, "unreal");
    let names: Vec<String> = character.skeleton().joints.iter().map(|j| j.name.clone()).collect();
    let (bytes, report) = character.animate(&src, &map_s, &map_c).unwrap();
    assert_eq!(report.unmatched, ["upperarm_twist_01_l"]);
    let doc = gltf::Gltf::from_slice(&bytes).unwrap().document;
    assert_eq!(doc.animations().next().unwrap().name(), Some("ohgesture"), "ours plays first");
    assert_eq!((doc.animations().count(), doc.skins().count(), doc.meshes().count()), (2, 1, 1));

    let (_, source_pos) = motion::fk::fk(&src.skeleton.parents(), &src.local_pose());
    let ns = src.skeleton.joints.len();
    let mut worst = 0.0f64;
    for f in 0..src.frames() {
        let world = world_positions(&bytes, f, src.frame_time_s);
        let at = |name: &str| world.iter().find(|(n, _, _)| n == name).unwrap().1;
        for (bone, human) in BONES.iter().enumerate() {
            let (Some(s), Some(c)) = (map_s.joints[bone], map_c.joints[bone]) else { continue };
            let next = human.next.iter().find(|&&n| map_s.joints[n].is_some() && map_c.joints[n].is_some());
            let Some(&next) = next else { continue };
            let want: DVec3 = source_pos[f * ns + map_s.joints[next].unwrap()] - source_pos[f * ns + s];
            let got: Vec3 = at(&names[map_c.joints[next].unwrap()]) - at(&names[c]);
            // In f64: an f32 arccosine cannot tell angles below 0.03° apart.
            worst = worst.max(got.as_dvec3().angle_between(want).to_degrees());
        }
    }
    assert!(worst < 0.01, "a bone is {worst}° off the source's direction");
    // The hips follow the source's in the scene, scaled by the legs' ratio (the armature included).
    let hips = |f: usize| {
        world_positions(&bytes, f, src.frame_time_s).iter().find(|(n, _, _)| n == "pelvis").unwrap().1
    };
    let source_hips = |f: usize| (source_pos[f * ns] * report.scale).as_vec3();
    for f in 0..src.frames() {
        assert!(
            hips(f).distance(source_hips(f)) < 1e-4,
            "frame {f}: hips at {} not {}",
            hips(f),
            source_hips(f)
        );
    }
}

#[test]
fn files_that_are_no_character_are_named_errors() {
    let bare =
        rig::to_glb(&source(), &GlbOptions { mesh: rig::MeshKind::None, ..GlbOptions::default() }).unwrap();
    for (bytes, expected) in
        [(&b"not a glb"[..], "not a binary glTF"), (&bare[..], "no skin"), (&bare[..40], "runs past the end")]
    {
        let err = Character::parse(bytes, "me.glb").err().expect("an error").to_string();
        assert!(err.contains("me.glb") && err.contains(expected), "{expected}: {err}");
    }
}
