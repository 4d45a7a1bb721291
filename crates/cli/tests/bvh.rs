//! End-to-end tests of `ohgesture bvh info` and `ohgesture bvh convert`.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const SMALL: &str = "HIERARCHY\nROOT mixamorig:Hips\n{\n\tOFFSET 1 2 3\n\t\
    CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation \n\tJOINT Head\n\t{\n\t\t\
    OFFSET 0 10 0\n\t\tCHANNELS 3 Xrotation Yrotation Zrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 5 0\n\t\t}\n\t}\n}\n\
    MOTION\nFrames: 3\nFrame Time: 0.0333333\n\
    0 90 0 0 0 0 10 0 0\n\
    2 90 0 20 0 0 20 0 0\n\
    4 90 0 40 0 0 30 0 0\n";

fn ohgesture(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ohgesture")).args(args).output().expect("run ohgesture")
}

fn ok_stdout(args: &[&str]) -> String {
    let out = ohgesture(args);
    assert!(out.status.success(), "{args:?} failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

fn small_file(dir: &Path) -> PathBuf {
    let path = dir.join("small.bvh");
    std::fs::write(&path, SMALL).unwrap();
    path
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn info_json_lists_joints_parents_channels_and_timing() {
    let dir = tempfile::tempdir().unwrap();
    let path = small_file(dir.path());
    let v: Value = serde_json::from_str(&ok_stdout(&["bvh", "info", "--json", s(&path)])).unwrap();
    let want = serde_json::json!({
        "joints": [
            {"name": "mixamorig:Hips", "parent": null,
             "channels": ["Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"],
             "offset": [1.0, 2.0, 3.0]},
            {"name": "Head", "parent": "mixamorig:Hips",
             "channels": ["Xrotation", "Yrotation", "Zrotation"], "offset": [0.0, 10.0, 0.0]}
        ],
        "frames": 3,
        "frame_time": 0.0333333,
        "duration_s": 3.0 * 0.0333333,
    });
    assert_eq!(v, want);
    let text = ok_stdout(&["bvh", "info", s(&path)]);
    assert!(text.contains("2 joints, 1 End Sites, 9 channels per frame"), "{text}");
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn info_json_on_the_zeggs_take() {
    let Some(path) = fileio::fixture("zeggs/067_Speech_2_x_1_0_30fps_unifiedgesture.bvh") else { return };
    let v: Value = serde_json::from_str(&ok_stdout(&["bvh", "info", "--json", s(&path)])).unwrap();
    let joints = v["joints"].as_array().unwrap();
    assert_eq!(joints.len(), 75);
    assert_eq!(joints[0]["name"], "Hips");
    assert_eq!(joints[0]["parent"], Value::Null);
    let root_channels = ["Xposition", "Yposition", "Zposition", "Zrotation", "Yrotation", "Xrotation"];
    assert_eq!(joints[0]["channels"], serde_json::json!(root_channels));
    assert_eq!(joints[0]["offset"], serde_json::json!([0.0, 87.035881, 0.0]));
    assert_eq!(joints[1]["parent"], "Hips");
    assert_eq!(v["frames"], 2065);
    assert_eq!(v["frame_time"], 0.03333333333333333);
    assert!((v["duration_s"].as_f64().unwrap() - 68.8333333).abs() < 1e-6);
}

#[test]
fn extra_motion_lines_warn_and_missing_ones_fail_unless_lenient() {
    let dir = tempfile::tempdir().unwrap();
    let extra = dir.path().join("extra.bvh");
    std::fs::write(&extra, SMALL.replace("Frames: 3", "Frames: 2")).unwrap();
    let out = ohgesture(&["bvh", "info", "--json", s(&extra)]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let warning = String::from_utf8_lossy(&out.stderr);
    assert!(warning.contains("extra.bvh:") && warning.contains("reading the first 2"), "{warning}");
    assert_eq!(serde_json::from_slice::<Value>(&out.stdout).unwrap()["frames"], 2);

    let short = dir.path().join("short.bvh");
    std::fs::write(&short, SMALL.replace("Frames: 3", "Frames: 4")).unwrap();
    let out = ohgesture(&["bvh", "info", "--json", s(&short)]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("short.bvh:") && err.contains("'Frames: 4' but only 3"), "{err}");
    let v: Value =
        serde_json::from_str(&ok_stdout(&["bvh", "info", "--json", "--lenient", s(&short)])).unwrap();
    assert_eq!(v["frames"], 3);
}

#[test]
fn errors_name_the_file_and_line() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("bad.bvh");
    std::fs::write(&path, SMALL.replace("Zrotation Xrotation", "Zrotation Qrotation")).unwrap();
    let out = ohgesture(&["bvh", "info", s(&path)]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.bvh:5: unknown channel 'Qrotation'"), "{err}");
    let out = ohgesture(&["bvh", "info", "/nonexistent/take.bvh"]);
    assert!(String::from_utf8_lossy(&out.stderr).contains("/nonexistent/take.bvh"));
}

#[test]
fn convert_rewrites_canonically() {
    let dir = tempfile::tempdir().unwrap();
    let path = small_file(dir.path());
    let out = dir.path().join("out.bvh");
    ok_stdout(&["bvh", "convert", s(&path), s(&out)]);
    let text = std::fs::read_to_string(&out).unwrap();
    assert!(text.contains("ROOT mixamorig:Hips\n{\n\tOFFSET 1.000000 2.000000 3.000000\n"), "{text}");
    assert!(text.contains("\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0.000000 5.000000 0.000000\n\t\t}\n"), "{text}");
    assert!(text.ends_with("Frames: 3\nFrame Time: 0.0333333\n0.000000 90.000000 0.000000 0.000000 0.000000 0.000000 10.000000 0.000000 0.000000\n2.000000 90.000000 0.000000 20.000000 0.000000 0.000000 20.000000 0.000000 0.000000\n4.000000 90.000000 0.000000 40.000000 0.000000 0.000000 30.000000 0.000000 0.000000\n"), "{text}");
}

#[test]
fn convert_resamples_with_interpolation() {
    let dir = tempfile::tempdir().unwrap();
    let path = small_file(dir.path());
    let out = dir.path().join("60.bvh");
    ok_stdout(&["bvh", "convert", s(&path), s(&out), "--fps", "60"]);
    let bvh = motion::Bvh::read(&out, motion::ReadOptions::default()).unwrap();
    assert_eq!(bvh.frames(), 5);
    assert!((bvh.frame_time_s - 1.0 / 60.0).abs() < 1e-15);
    // Halfway between frames 0 and 1 (up to the file's rounded frame time): positions lerp, rotations
    // slerp; each rotation changes about one axis, so its Euler angles interpolate linearly too. The
    // root sits at gimbal lock (Xrotation 90 in ZXY order) and still comes back as written.
    let mid = bvh.frame(1);
    let want = [1.0, 90.0, 0.0, 10.0, 0.0, 0.0, 15.0, 0.0, 0.0];
    for (got, want) in mid.iter().zip(want) {
        assert!((got - want).abs() < 1e-4, "{mid:?}");
    }
    let bad = ohgesture(&["bvh", "convert", s(&path), s(&out), "--fps", "0"]);
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("fps"));
}

#[test]
fn help_has_examples() {
    for sub in ["info", "convert"] {
        let text = ok_stdout(&["bvh", sub, "--help"]);
        assert!(text.contains(&format!("ohgesture bvh {sub} ")), "{text}");
    }
}
