//! The reduced demo (`--quick`): every artefact exists and parses. Whether the model learns is the full
//! demo's business (its report.json), not this test's.

use std::process::Command;

#[test]
fn quick_demo_writes_every_artefact() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("demo");
    let run = Command::new(env!("CARGO_BIN_EXE_ohgesture"))
        .args(["demo", "--quick", "--json", "-o", out.to_str().unwrap()])
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let demo: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert!(demo["train"]["steps"].as_u64().unwrap() > 0);
    let accuracy = demo["emotion_accuracy_all_emotions"].as_f64().unwrap();
    assert!((0.0..=1.0).contains(&accuracy));

    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out.join("report/report.json")).unwrap()).unwrap();
    let pairs = report["report"]["pairs"].as_array().unwrap();
    assert_eq!(pairs.len(), 6, "one held-out take per emotion");
    for key in ["bc_generated", "bc_generated_shifted", "bc_reference"] {
        assert!(report["report"][key].as_f64().is_some(), "{key} missing");
    }
    let html = std::fs::read_to_string(out.join("report/report.html")).unwrap();
    assert!(html.contains("<svg") && html.contains("Beat consistency"));
    assert!(model::Checkpoint::load(&out.join("run"), None).is_ok());
    for pair in pairs {
        let name = pair["name"].as_str().unwrap();
        for path in [out.join(format!("generated/{name}.bvh")), out.join(format!("reference/{name}.bvh"))] {
            let bvh = motion::Bvh::read(&path, motion::ReadOptions::default()).unwrap();
            assert_eq!(bvh.skeleton.joints.len(), 75, "{}", path.display());
        }
        let wave =
            audio::load(&out.join(format!("reference/{name}.wav")), &audio::LoadOptions::default()).unwrap();
        assert!(!wave.samples.is_empty());
    }
    let emotions = std::fs::read_dir(out.join("emotions")).unwrap().count();
    assert_eq!(emotions, 36, "each held-out take in each of the six emotions");
    assert!(out.join("run/loss.png").is_file());
    let page = std::fs::read_to_string(out.join("viewer.html")).unwrap();
    assert!(page.contains("window.OHG_CONFIG = {") && page.contains("data:audio/wav;base64,"));
    assert!(!page.contains("/viewer.js"), "the viewer page needs no server");
}
