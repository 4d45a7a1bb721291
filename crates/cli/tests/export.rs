//! `ohgesture export` and `generate -o *.glb`: binary glTF files, and named errors.

use std::process::Command;

fn ohgesture(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ohgesture")).args(args).output().unwrap()
}

const POSE: &str = "HIERARCHY
ROOT Hips
{
  OFFSET 0 0 0
  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
  JOINT Head
  {
    OFFSET 0 50 0
    CHANNELS 3 Zrotation Xrotation Yrotation
    End Site
    {
      OFFSET 0 20 0
    }
  }
}
MOTION
Frames: 2
Frame Time: 0.0333333
0 90 0 0 0 0 0 0 0
1 90 0 10 0 0 20 0 0
";

#[test]
fn a_bvh_exports_to_glb_with_and_without_a_mesh() {
    let dir = tempfile::tempdir().unwrap();
    let bvh = dir.path().join("pose.bvh");
    std::fs::write(&bvh, POSE).unwrap();
    for mesh in ["mannequin", "none"] {
        let glb = dir.path().join(format!("{mesh}.glb"));
        let out = ohgesture(&[
            "export",
            bvh.to_str().unwrap(),
            "-o",
            glb.to_str().unwrap(),
            "--mesh",
            mesh,
            "--json",
        ]);
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!((summary["joints"].as_u64(), summary["frames"].as_u64()), (Some(2), Some(2)));
        let bytes = std::fs::read(&glb).unwrap();
        assert_eq!(&bytes[..4], b"glTF");
        let has_mesh = String::from_utf8_lossy(&bytes).contains("\"mannequin\"");
        assert_eq!(has_mesh, mesh == "mannequin");
    }
}

#[test]
fn a_bad_bvh_is_a_named_error_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let bvh = dir.path().join("broken.bvh");
    std::fs::write(&bvh, "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0\n").unwrap();
    let glb = dir.path().join("out.glb");
    let out = ohgesture(&["export", bvh.to_str().unwrap(), "-o", glb.to_str().unwrap()]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("broken.bvh"), "{err}");
    assert!(!glb.exists());
}

/// The ZeroEGGS take and the Mixamo skeleton of the fixtures.
fn zeggs_and_mixamo() -> (std::path::PathBuf, std::path::PathBuf) {
    let fixture = |name: &str| fileio::fixture(name).expect("the fixtures are there");
    (fixture("zeggs/067_Speech_2_x_1_0_30fps_unifiedgesture.bvh"), fixture("bvh/bvhpy_mixamo_freebvh.bvh"))
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn zeggs_motion_retargets_onto_mixamo_as_bvh_and_glb() {
    let (zeggs, mixamo) = zeggs_and_mixamo();
    let dir = tempfile::tempdir().unwrap();
    for ext in ["bvh", "glb"] {
        let out = dir.path().join(format!("on_mixamo.{ext}"));
        let args = [
            "retarget",
            zeggs.to_str().unwrap(),
            "--to",
            mixamo.to_str().unwrap(),
            "-o",
            out.to_str().unwrap(),
            "--json",
        ];
        let run = ohgesture(&args);
        assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
        let summary: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
        assert_eq!(
            (summary["source_rig"].as_str(), summary["target_rig"].as_str()),
            (Some("zeggs"), Some("mixamo"))
        );
        assert_eq!(summary["bones"].as_array().unwrap().len(), 52);
        assert!(
            String::from_utf8_lossy(&run.stderr).contains("mixamorig:LeftEye"),
            "unmatched joints are listed"
        );
        if ext == "bvh" {
            let bvh = motion::Bvh::read(&out, Default::default()).unwrap();
            assert_eq!((bvh.frames(), bvh.skeleton.joints[0].name.as_str()), (2065, "mixamorig:Hips"));
        } else {
            assert!(std::fs::read(&out).unwrap().starts_with(b"glTF"));
        }
    }
    let map = dir.path().join("bad.toml");
    std::fs::write(&map, "hips = \"Pelvis\"\n").unwrap();
    let out = dir.path().join("never.bvh");
    let run = ohgesture(&[
        "retarget",
        zeggs.to_str().unwrap(),
        "--to",
        mixamo.to_str().unwrap(),
        "--map",
        map.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success() && err.contains("bad.toml") && err.contains("\"Pelvis\""), "{err}");
    assert!(!out.exists());
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn zeggs_motion_animates_a_character_file() {
    let (zeggs, mixamo) = zeggs_and_mixamo();
    let dir = tempfile::tempdir().unwrap();
    let path = |name: &str| dir.path().join(name).to_str().unwrap().to_string();
    // A rigged character: the Mixamo skeleton with its mannequin.
    let made = ohgesture(&["export", mixamo.to_str().unwrap(), "-o", &path("character.glb")]);
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
    let args = [
        "retarget",
        zeggs.to_str().unwrap(),
        "--to",
        &path("character.glb"),
        "-o",
        &path("talking.glb"),
        "--json",
    ];
    let run = ohgesture(&args);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(
        (summary["target_rig"].as_str(), summary["bones"].as_array().unwrap().len()),
        (Some("mixamo"), 52)
    );
    let bytes = std::fs::read(path("talking.glb")).unwrap();
    let text = String::from_utf8_lossy(&bytes);
    assert!(bytes.starts_with(b"glTF") && text.contains("\"ohgesture\"") && text.contains("\"mannequin\""));
    let wrong = ohgesture(&[
        "retarget",
        zeggs.to_str().unwrap(),
        "--to",
        &path("character.glb"),
        "-o",
        &path("t.bvh"),
    ]);
    assert!(!wrong.status.success() && String::from_utf8_lossy(&wrong.stderr).contains("written as .glb"));
}
