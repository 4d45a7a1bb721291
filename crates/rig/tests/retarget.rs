//! Retargeting: every humanoid bone the rigs share points where the source's points, on every frame,
//! across names, proportions, rest poses and joint counts; a round trip returns the motion; bad maps
//! are named errors.

mod common;

use common::{source, target};
use glam::DVec3;
use motion::{Bvh, ReadOptions};
use rig::humanoid::{RigMap, BONES};

/// The largest angle, degrees, between a shared bone's direction in `a` and in `b` over all frames:
/// from the bone's joint to the joint of the first bone that continues its chain in both rigs.
fn worst_direction_deg(a: &Bvh, map_a: &RigMap, b: &Bvh, map_b: &RigMap) -> f64 {
    let positions = |bvh: &Bvh| motion::fk::fk(&bvh.skeleton.parents(), &bvh.local_pose()).1;
    let (pa, pb) = (positions(a), positions(b));
    let (na, nb) = (a.skeleton.joints.len(), b.skeleton.joints.len());
    let mut worst = 0.0f64;
    let mut compared = 0;
    for (bone, human) in BONES.iter().enumerate() {
        let (Some(ja), Some(jb)) = (map_a.joints[bone], map_b.joints[bone]) else { continue };
        let next = human.next.iter().find(|&&n| map_a.joints[n].is_some() && map_b.joints[n].is_some());
        let Some(&next) = next else { continue };
        let (ka, kb) = (map_a.joints[next].unwrap(), map_b.joints[next].unwrap());
        compared += 1;
        for f in 0..a.frames() {
            let da: DVec3 = pa[f * na + ka] - pa[f * na + ja];
            let db: DVec3 = pb[f * nb + kb] - pb[f * nb + jb];
            worst = worst.max(da.angle_between(db).to_degrees());
        }
    }
    assert!(compared >= 5, "only {compared} bones compared");
    worst
}

#[test]
fn bones_point_as_the_source_across_names_sizes_and_rest_poses() {
    let (src, skeleton) = (source(), target());
    let (map_s, map_t) = (RigMap::detect(&src.skeleton).unwrap(), RigMap::detect(&skeleton).unwrap());
    assert_eq!((map_s.source.as_str(), map_t.source.as_str()), ("zeggs", "unreal"));
    let (out, report) = rig::retarget(&src, &map_s, &skeleton, &map_t).unwrap();
    assert_eq!((out.frames(), out.skeleton.joints.len()), (src.frames(), 14));
    let worst = worst_direction_deg(&src, &map_s, &out, &map_t);
    assert!(worst < 1e-3, "a bone is {worst}° off the source's direction");
    assert!((report.scale - 0.5).abs() < 1e-9, "legs half as long: {}", report.scale);
    assert_eq!(report.unmatched, ["upperarm_twist_01_l"], "the twist joint has no source");
    // The hips follow the source's, at half the size.
    let hips = |bvh: &Bvh, f: usize| DVec3::from_slice(&bvh.frame(f)[..3]);
    for f in 0..src.frames() {
        assert!((hips(&out, f) - hips(&src, f) * 0.5).length() < 1e-6);
    }
}

#[test]
fn a_user_map_names_any_rig_and_bad_maps_are_named_errors() {
    let skeleton = target();
    let dir = tempfile::tempdir().unwrap();
    let write = |text: &str| {
        let path = dir.path().join("map.toml");
        std::fs::write(&path, text).unwrap();
        path
    };
    let good = write("hips = \"pelvis\"\nspine = \"spine_01\"\nleftUpperArm = \"upperarm_l\"\nleftLowerArm = \"lowerarm_l\"\n");
    assert_eq!(RigMap::read(&good, &skeleton).unwrap().count(), 4);
    for (text, expected) in [
        ("hips = \"pelvis\"\nhipz = \"spine_01\"\n", "'hipz' is not a humanoid bone"),
        ("hips = \"pelvs\"\n", "the skeleton has no joint named \"pelvs\""),
        ("spine = \"spine_01\"\n", "no hips"),
        ("hips = \"pelvis\"\nleftUpperArm = \"lowerarm_l\"\nleftLowerArm = \"upperarm_l\"\n", "is not below"),
        ("hips = \"pelvis\"\nspine = \"pelvis\"\n", "is both hips and spine"),
        ("hips = [1, 2]\n", "expected lines of bone = \"joint\""),
    ] {
        let err = RigMap::read(&write(text), &skeleton).unwrap_err().to_string();
        assert!(err.contains("map.toml") && err.contains(expected), "{text:?}: {err}");
    }
    let odd = Bvh::parse("HIERARCHY\nROOT A\n{\n OFFSET 0 0 0\n CHANNELS 3 Xposition Yposition Zposition\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n0 0 0\n", "a.bvh", ReadOptions::default()).unwrap();
    let err = RigMap::detect(&odd.skeleton).unwrap_err().to_string();
    assert!(err.contains("give a map"), "{err}");
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn zeggs_motion_on_mixamo_and_cmu_and_back() {
    let read = |f: &str| Bvh::read(fileio::fixture(f).unwrap(), ReadOptions::default()).unwrap();
    let zeggs = read("zeggs/067_Speech_2_x_1_0_30fps_unifiedgesture.bvh");
    let map_z = RigMap::detect(&zeggs.skeleton).unwrap();
    for (file, rig) in [("bvh/bvhpy_mixamo_freebvh.bvh", "mixamo"), ("bvh/cmu_01_01_assimp.bvh", "cmu")] {
        let target = read(file).skeleton;
        let map_t = RigMap::detect(&target).unwrap();
        assert_eq!(map_t.source, rig, "{file}");
        let (out, report) = rig::retarget(&zeggs, &map_z, &target, &map_t).unwrap();
        let worst = worst_direction_deg(&zeggs, &map_z, &out, &map_t);
        eprintln!(
            "{file}: {} bones, worst direction {worst:.2e}°, scale {:.3}, unmatched {:?}",
            report.bones.len(),
            report.scale,
            report.unmatched
        );
        assert!(worst < 5.0, "{file}: a bone is {worst}° off");
        if rig == "mixamo" {
            let (back, _) = rig::retarget(&out, &map_t, &zeggs.skeleton, &map_z).unwrap();
            let worst = round_trip_deg(&zeggs, &back, &map_z, &map_t);
            eprintln!("ZeroEGGS → Mixamo → ZeroEGGS: worst local rotation {worst:.2e}°");
            assert!(worst < 1.0, "the round trip moved a joint by {worst}°");
        }
    }
}

/// The largest change, degrees, of the local rotation of the ZeroEGGS joints that carry a bone both
/// ways directly (parent and direction joints carried too, nothing in between).
fn round_trip_deg(original: &Bvh, back: &Bvh, map: &RigMap, other: &RigMap) -> f64 {
    let shared = |b: usize| map.joints[b].is_some() && other.joints[b].is_some();
    let parents = original.skeleton.parents();
    let direct: Vec<usize> = BONES
        .iter()
        .enumerate()
        .filter(|(b, human)| {
            let j = map.joints[*b].unwrap_or(usize::MAX);
            let parent_ok = human.parent.is_some_and(|p| shared(p) && parents.get(j) == Some(&map.joints[p]));
            let next = human.next.iter().find(|&&n| shared(n));
            let next_ok = next.is_none_or(|&n| parents[map.joints[n].unwrap()] == Some(j));
            shared(*b) && parent_ok && next_ok
        })
        .map(|(b, _)| map.joints[b].unwrap())
        .collect();
    assert!(direct.len() >= 20, "only {} joints compared", direct.len());
    let (pa, pb) = (original.local_pose(), back.local_pose());
    let mut worst = 0.0f64;
    for f in 0..original.frames() {
        for &j in &direct {
            let (a, b) = (pa.rot[pa.index(f, j)], pb.rot[pb.index(f, j)]);
            worst = worst.max(a.angle_between(b).to_degrees());
        }
    }
    worst
}
