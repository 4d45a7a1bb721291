//! The exported glTF, read back with the `gltf` crate: its joints stand where our forward kinematics
//! of the BVH puts them, its skin moves the mannequin rigidly with its bones, and bad input is an error.

mod common;

use common::world_positions;
use glam::{Mat4, Vec3};
use motion::{Bvh, ReadOptions};
use rig::{to_glb, GlbOptions, MeshKind};

/// A two-bone arm with a translated root, written in centimetres.
const ARM: &str = "HIERARCHY
ROOT Hips
{
  OFFSET 0 90 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Shoulder
  {
    OFFSET 0 40 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    JOINT Hand
    {
      OFFSET 30 0 0
      CHANNELS 3 Zrotation Xrotation Yrotation
      End Site
      {
        OFFSET 10 0 0
      }
    }
  }
}
MOTION
Frames: 3
Frame Time: 0.0333333
0 90 0 0 0 0 0 0 0 0 0 0
5 91 -2 10 20 30 -40 5 170 90 -30 60
10 92 -4 175 -60 -120 80 -170 10 -179 45 0
";

/// Our forward kinematics of `bvh` at `frame`, metres.
fn fk_m(bvh: &Bvh, frame: usize, unit_m: f64) -> Vec<Vec3> {
    let (_, gpos) = motion::fk::fk(&bvh.skeleton.parents(), &bvh.local_pose());
    let n = bvh.skeleton.joints.len();
    gpos[frame * n..(frame + 1) * n].iter().map(|p| (*p * unit_m).as_vec3()).collect()
}

fn assert_joints_follow_fk(bvh: &Bvh, frames: &[usize], unit_m: f64, what: &str) -> f32 {
    let bytes = to_glb(bvh, &GlbOptions { unit_m, mesh: MeshKind::None }).unwrap();
    let mut worst = 0.0f32;
    for &f in frames {
        let glb = world_positions(&bytes, f, bvh.frame_time_s);
        for ((name, at, _), (joint, expected)) in
            glb.iter().zip(bvh.skeleton.joints.iter().zip(fk_m(bvh, f, unit_m)))
        {
            assert_eq!(name, &joint.name, "{what}: nodes are the joints, in order");
            let gap = at.distance(expected);
            worst = worst.max(gap);
            assert!(gap < 1e-4, "{what}: {name} at frame {f} is {gap} m from FK");
        }
    }
    eprintln!(
        "{what}: {} joints, {} frames, worst FK gap {worst:.2e} m",
        bvh.skeleton.joints.len(),
        frames.len()
    );
    worst
}

#[test]
fn the_exported_joints_stand_where_forward_kinematics_puts_them() {
    let bvh = Bvh::parse(ARM, "arm.bvh", ReadOptions::default()).unwrap();
    assert_joints_follow_fk(&bvh, &[0, 1, 2], 0.01, "arm");
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn real_skeletons_export_to_their_forward_kinematics() {
    for (file, unit_m) in
        [("zeggs/067_Speech_2_x_1_0_30fps_unifiedgesture.bvh", 0.01), ("bvh/cmu_01_01_assimp.bvh", 0.0254)]
    {
        let bvh = Bvh::read(fileio::fixture(file).unwrap(), ReadOptions::default()).unwrap();
        let last = bvh.frames() - 1;
        assert_joints_follow_fk(&bvh, &[0, 1, last / 3, last / 2, last], unit_m, file);
    }
}

#[test]
fn the_mannequin_moves_rigidly_with_its_bones() {
    let bvh = Bvh::parse(ARM, "arm.bvh", ReadOptions::default()).unwrap();
    let bytes = to_glb(&bvh, &GlbOptions::default()).unwrap();
    let gltf = gltf::Gltf::from_slice(&bytes).unwrap();
    let blob = gltf.blob.as_deref().unwrap();
    let node = gltf.document.nodes().find(|n| n.mesh().is_some()).expect("a mesh node");
    let skin = node.skin().expect("the mesh is skinned");
    let joint_nodes: Vec<usize> = skin.joints().map(|j| j.index()).collect();
    let inverse_binds: Vec<Mat4> = skin
        .reader(|_| Some(blob))
        .read_inverse_bind_matrices()
        .unwrap()
        .map(|m| Mat4::from_cols_array_2d(&m))
        .collect();
    let primitive = node.mesh().unwrap().primitives().next().unwrap();
    let reader = primitive.reader(|_| Some(blob));
    let positions: Vec<Vec3> = reader.read_positions().unwrap().map(Vec3::from).collect();
    let joints: Vec<[u16; 4]> = reader.read_joints(0).unwrap().into_u16().collect();
    let weights: Vec<[f32; 4]> = reader.read_weights(0).unwrap().into_f32().collect();
    assert!(positions.len() > 50 && reader.read_indices().unwrap().into_u32().count() % 3 == 0);
    for frame in 0..3 {
        let posed = world_positions(&bytes, frame, bvh.frame_time_s);
        for ((v, j), w) in positions.iter().zip(&joints).zip(&weights) {
            assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-5);
            if w[0] < 1.0 {
                continue;
            }
            // Skinned with one joint: the vertex keeps its distance from that joint (which the
            // inverse bind matrix places in the bind pose).
            let node = joint_nodes[j[0] as usize];
            let skinned = (posed[node].2 * inverse_binds[j[0] as usize]).transform_point3(*v);
            let (before, after) = (
                v.distance(inverse_binds[j[0] as usize].inverse().w_axis.truncate()),
                skinned.distance(posed[node].1),
            );
            assert!(
                (before - after).abs() < 1e-4,
                "frame {frame}: a vertex moved {before} → {after} from its joint"
            );
        }
    }
}

#[test]
fn the_file_is_a_glb_with_its_parts() {
    let bvh = Bvh::parse(ARM, "arm.bvh", ReadOptions::default()).unwrap();
    let bytes = to_glb(&bvh, &GlbOptions::default()).unwrap();
    assert_eq!(&bytes[..4], b"glTF");
    assert_eq!(u32::from_le_bytes(bytes[8..12].try_into().unwrap()) as usize, bytes.len());
    let doc = gltf::Gltf::from_slice(&bytes).unwrap().document;
    assert_eq!(doc.nodes().count(), 4, "three joints and the mannequin");
    assert_eq!(doc.skins().count(), 1);
    let bare = to_glb(&bvh, &GlbOptions { mesh: MeshKind::None, ..GlbOptions::default() }).unwrap();
    let doc = gltf::Gltf::from_slice(&bare).unwrap().document;
    assert_eq!((doc.nodes().count(), doc.meshes().count(), doc.skins().count()), (3, 0, 0));
}

#[test]
fn bad_input_is_an_error_and_leaves_no_file() {
    let empty = Bvh::parse(
        &ARM.replace("Frames: 3", "Frames: 0").lines().take(26).collect::<Vec<_>>().join("\n"),
        "e.bvh",
        ReadOptions::default(),
    );
    if let Ok(empty) = empty {
        assert!(to_glb(&empty, &GlbOptions::default()).unwrap_err().to_string().contains("no frames"));
    }
    let bvh = Bvh::parse(ARM, "arm.bvh", ReadOptions::default()).unwrap();
    let err = to_glb(&bvh, &GlbOptions { unit_m: 0.0, ..GlbOptions::default() }).unwrap_err();
    assert!(err.to_string().contains("expected a positive number"), "{err}");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("missing/take.glb");
    assert!(rig::write_glb(&bvh, &GlbOptions::default(), &path).is_err());
    assert!(!path.exists());
}
