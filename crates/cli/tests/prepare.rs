//! `ohgesture prepare` end to end on a generated ZeroEGGS-layout folder.

use std::path::Path;
use std::process::Command;

fn ohgesture(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ohgesture")).args(args).output().unwrap()
}

fn path(p: &Path) -> &str {
    p.to_str().unwrap()
}

#[test]
fn prepares_reports_and_rebuilds_nothing_the_second_time() {
    let tmp = tempfile::tempdir().unwrap();
    let (zeggs, out) = (tmp.path().join("zeggs"), tmp.path().join("dataset"));
    std::fs::create_dir(&zeggs).unwrap();
    data::testkit::write_take(&zeggs, "011_Happy_0_x_1_0", 6.0, 1).unwrap();
    data::testkit::write_take(&zeggs, "015_Happy_4_x_1_0", 5.0, 2).unwrap();
    data::testkit::write_take(&zeggs, "067_Speech_2_x_1_0", 5.0, 3).unwrap();
    std::fs::write(zeggs.join("info.csv"), "anim_bvh,validation\n015_Happy_4.bvh,TRUE\n").unwrap();

    let args = ["prepare", "--zeggs", path(&zeggs), "-o", path(&out), "--jobs", "2", "--json"];
    let first = ohgesture(&args);
    assert!(first.status.success(), "{}", String::from_utf8_lossy(&first.stderr));
    let report: serde_json::Value = serde_json::from_slice(&first.stdout).unwrap();
    assert_eq!(report["takes_found"], 3);
    assert_eq!(report["takes_used"], 2);
    assert_eq!(report["skipped"][0]["take"], "067_Speech_2_x_1_0");
    // 6 s → 120 frames → 4 windows; 5 s → 100 frames → 2 windows.
    assert_eq!(
        (report["train"]["windows"].as_u64(), report["valid"]["windows"].as_u64()),
        (Some(4), Some(2))
    );
    assert_eq!((report["rebuilt"].as_u64(), report["unchanged"].as_u64()), (Some(2), Some(0)));
    assert_eq!(report["audio"]["encoder"], "acoustic");
    for file in ["manifest.json", "stats.safetensors", "train.motion.f32", "valid.audio.f32"] {
        assert!(out.join(file).is_file(), "{file}");
    }

    let second = ohgesture(&args);
    let report: serde_json::Value = serde_json::from_slice(&second.stdout).unwrap();
    assert_eq!((report["rebuilt"].as_u64(), report["unchanged"].as_u64()), (Some(0), Some(2)));

    // Mapping the extra style brings it in; the human report goes to stderr.
    let mapped =
        ohgesture(&["prepare", "--zeggs", path(&zeggs), "-o", path(&out), "--styles", "Speech=Neutral"]);
    assert!(mapped.status.success());
    let text = String::from_utf8_lossy(&mapped.stderr);
    assert!(text.contains("3 takes found, 3 used, 0 skipped; 1 rebuilt, 2 unchanged"), "{text}");
}

#[test]
fn bad_input_fails_with_a_message() {
    let tmp = tempfile::tempdir().unwrap();
    let missing = tmp.path().join("nowhere");
    let out = ohgesture(&["prepare", "--zeggs", path(&missing), "-o", path(&tmp.path().join("d"))]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("nowhere: no such folder"));
    let out = ohgesture(&["prepare", "--zeggs", path(tmp.path()), "-o", "d", "--styles", "Speech=Calm"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("error: --styles 'Speech=Calm': 'Calm' is not an emotion"), "{err}");
    let help = ohgesture(&["prepare", "--help"]);
    assert!(String::from_utf8_lossy(&help.stdout).contains("ohgesture prepare --zeggs"));
}
