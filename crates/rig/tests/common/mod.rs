//! What the rig tests share: a small humanoid to move, and the world positions a glTF file gives.
#![allow(dead_code)] // each test file uses part of it

use glam::{Mat4, Quat, Vec3};
use motion::{Bvh, ReadOptions, Skeleton};

/// A small humanoid in ZeroEGGS names, T-posed, centimetres, with some motion.
pub fn source() -> Bvh {
    let mut text = String::from(
        "HIERARCHY\nROOT Hips\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n",
    );
    text += " JOINT Spine\n {\n  OFFSET 0 10 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n";
    text += "  JOINT Spine1\n  {\n   OFFSET 0 10 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n";
    text += "   JOINT Spine2\n   {\n    OFFSET 0 10 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n";
    text += "    JOINT Neck\n    {\n     OFFSET 0 15 0\n     CHANNELS 3 Zrotation Xrotation Yrotation\n";
    text += "     JOINT Head\n     {\n      OFFSET 0 10 0\n      CHANNELS 3 Zrotation Xrotation Yrotation\n      End Site\n      {\n       OFFSET 0 15 0\n      }\n     }\n    }\n";
    text +=
        "    JOINT LeftShoulder\n    {\n     OFFSET 5 12 0\n     CHANNELS 3 Zrotation Xrotation Yrotation\n";
    text +=
        "     JOINT LeftArm\n     {\n      OFFSET 12 0 0\n      CHANNELS 3 Zrotation Xrotation Yrotation\n";
    text += "      JOINT LeftForeArm\n      {\n       OFFSET 28 0 0\n       CHANNELS 3 Zrotation Xrotation Yrotation\n";
    text += "       JOINT LeftHand\n       {\n        OFFSET 25 0 0\n        CHANNELS 3 Zrotation Xrotation Yrotation\n        End Site\n        {\n         OFFSET 15 0 0\n        }\n       }\n      }\n     }\n    }\n   }\n  }\n }\n";
    text += " JOINT LeftUpLeg\n {\n  OFFSET 10 -5 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n";
    text += "  JOINT LeftLeg\n  {\n   OFFSET 0 -45 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n";
    text += "   JOINT LeftFoot\n   {\n    OFFSET 0 -42 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    End Site\n    {\n     OFFSET 0 -5 12\n    }\n   }\n  }\n }\n}\n";
    let frames = 12;
    text += &format!("MOTION\nFrames: {frames}\nFrame Time: 0.0333333\n");
    let joints = 13;
    for f in 0..frames {
        let t = f as f64 * 0.5;
        let mut row = vec![3.0 * t, 92.0 + t.sin(), -2.0 * t];
        for j in 0..joints {
            let a = (j as f64 + 1.0) * 7.0;
            row.extend([
                a * (t + j as f64).sin(),
                0.6 * a * (1.3 * t).cos(),
                0.4 * a * (0.7 * t + 1.0).sin(),
            ]);
        }
        text += &row.iter().map(|v| format!("{v:.4}")).collect::<Vec<_>>().join(" ");
        text += "\n";
    }
    Bvh::parse(&text, "source.bvh", ReadOptions::default()).unwrap()
}

/// World positions of every node at key `frame`, from the file alone: node TRS, with the animation's
/// key `frame` replacing what it animates, composed down the node tree.
pub fn world_positions(bytes: &[u8], frame: usize, frame_time_s: f64) -> Vec<(String, Vec3, Mat4)> {
    let gltf = gltf::Gltf::from_slice(bytes).expect("a valid glb");
    let blob = gltf.blob.as_deref().expect("a binary chunk");
    let doc = &gltf.document;
    let mut local: Vec<(Vec3, Quat, Vec3)> = doc
        .nodes()
        .map(|n| {
            let (t, r, s) = n.transform().decomposed();
            (Vec3::from(t), Quat::from_array(r), Vec3::from(s))
        })
        .collect();
    let animation = doc.animations().next().expect("one animation");
    for channel in animation.channels() {
        let reader = channel.reader(|_| Some(blob));
        let node = channel.target().node().index();
        match reader.read_outputs().unwrap() {
            gltf::animation::util::ReadOutputs::Rotations(r) => {
                local[node].1 = Quat::from_array(r.into_f32().nth(frame).unwrap())
            }
            gltf::animation::util::ReadOutputs::Translations(mut t) => {
                local[node].0 = Vec3::from(t.nth(frame).unwrap())
            }
            _ => panic!("only rotations and translations are animated"),
        }
        let time = reader.read_inputs().unwrap().nth(frame).unwrap();
        assert!((f64::from(time) - frame as f64 * frame_time_s).abs() < 1e-4, "key {frame} at {time} s");
    }
    let mut world = vec![None; local.len()];
    fn visit(node: gltf::Node, parent: Mat4, local: &[(Vec3, Quat, Vec3)], world: &mut [Option<Mat4>]) {
        let (t, r, s) = local[node.index()];
        let m = parent * Mat4::from_scale_rotation_translation(s, r, t);
        world[node.index()] = Some(m);
        for child in node.children() {
            visit(child, m, local, world);
        }
    }
    for node in doc.default_scene().unwrap().nodes() {
        visit(node, Mat4::IDENTITY, &local, &mut world);
    }
    doc.nodes()
        .map(|n| {
            let m = world[n.index()].expect("every node is in the scene");
            (n.name().unwrap_or("").to_string(), m.w_axis.truncate(), m)
        })
        .collect()
}

/// The same body as an Unreal mannequin at half the size, arms in an A-pose, with a twist joint in
/// the upper arm and three spine joints.
pub fn target() -> Skeleton {
    let text = "HIERARCHY\nROOT pelvis\n{\n OFFSET 0 0 0\n CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n \
JOINT spine_01\n {\n  OFFSET 0 5 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  \
JOINT spine_02\n  {\n   OFFSET 0 5 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n   \
JOINT spine_03\n   {\n    OFFSET 0 5 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    \
JOINT neck_01\n    {\n     OFFSET 0 7 0\n     CHANNELS 3 Zrotation Xrotation Yrotation\n     \
JOINT head\n     {\n      OFFSET 0 5 0\n      CHANNELS 3 Zrotation Xrotation Yrotation\n      End Site\n      {\n       OFFSET 0 8 0\n      }\n     }\n    }\n    \
JOINT clavicle_l\n    {\n     OFFSET 3 6 0\n     CHANNELS 3 Zrotation Xrotation Yrotation\n     \
JOINT upperarm_l\n     {\n      OFFSET 6 0 0\n      CHANNELS 3 Zrotation Xrotation Yrotation\n      \
JOINT upperarm_twist_01_l\n      {\n       OFFSET 5 -5 0\n       CHANNELS 3 Zrotation Xrotation Yrotation\n       \
JOINT lowerarm_l\n       {\n        OFFSET 5 -5 0\n        CHANNELS 3 Zrotation Xrotation Yrotation\n        \
JOINT hand_l\n        {\n         OFFSET 9 -9 0\n         CHANNELS 3 Zrotation Xrotation Yrotation\n         End Site\n         {\n          OFFSET 5 -5 0\n         }\n        }\n       }\n      }\n     }\n    }\n   }\n  }\n }\n \
JOINT thigh_l\n {\n  OFFSET 5 -2 0\n  CHANNELS 3 Zrotation Xrotation Yrotation\n  \
JOINT calf_l\n  {\n   OFFSET 0 -22.5 0\n   CHANNELS 3 Zrotation Xrotation Yrotation\n   \
JOINT foot_l\n   {\n    OFFSET 0 -21 0\n    CHANNELS 3 Zrotation Xrotation Yrotation\n    End Site\n    {\n     OFFSET 0 -2 6\n    }\n   }\n  }\n }\n}\n\
MOTION\nFrames: 1\nFrame Time: 0.0333333\n";
    let zeros = vec!["0"; 6 + 3 * 13].join(" ");
    Bvh::parse(&format!("{text}{zeros}\n"), "target.bvh", ReadOptions::default()).unwrap().skeleton
}
