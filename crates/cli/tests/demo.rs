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
    the_sweep_reproduces_the_demo(&out, &report);
}

/// `eval sweep` over the demo's held-out takes: one row per point of the grid, and at the demo's own
/// setting (the default DDIM η 1 and its γ in the quick demo's 4 steps, the masked first seed) the
/// demo's figures.
fn the_sweep_reproduces_the_demo(out: &std::path::Path, report: &serde_json::Value) {
    let path = |p: &str| out.join(p).to_str().unwrap().to_string();
    let sweep = |extra: &[&str]| {
        let mut args: Vec<String> = ["eval", "sweep", "--checkpoint", &path("run"), "--reference"]
            .iter()
            .map(|s| s.to_string())
            .collect();
        args.extend([path("reference"), "--vectors".into(), path("corpus/vectors.vec")]);
        args.extend([
            "--extractor".into(),
            path("report/extractor.safetensors"),
            "--masked-first-seed".into(),
        ]);
        args.extend(extra.iter().map(|s| s.to_string()));
        Command::new(env!("CARGO_BIN_EXE_ohgesture")).args(args).output().unwrap()
    };
    let (grid, table) = (out.join("grid"), out.join("grid/sweep.json"));
    let grid = grid.to_str().unwrap();
    let default = generate::pipeline::Settings::default();
    assert!(matches!(default.sampler, diffusion::Sampler::Ddim { eta } if eta == 1.0), "the grid's sampler");
    let guidances = format!("1,{}", default.guidance);
    let run = sweep(&[
        "--ddim-steps",
        "4",
        "--ddpm-steps",
        "3",
        "--eta",
        "0.5,1",
        "--guidance",
        &guidances,
        "-o",
        grid,
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let markdown = String::from_utf8(run.stdout).unwrap();
    assert_eq!(markdown.lines().count(), 2 + 6, "a head, a rule and 2 γ × (2 η + DDPM) rows:\n{markdown}");
    let written: serde_json::Value = serde_json::from_slice(&std::fs::read(table).unwrap()).unwrap();
    let rows = written["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 6);
    let own = rows
        .iter()
        .find(|r| {
            let guidance = r["guidance"].as_f64() == Some(default.guidance as f64);
            r["sampler"] == "ddim" && r["eta"] == 1.0 && guidance && r["steps"] == 4
        })
        .expect("the demo's setting is in the grid");
    let demo = &report["report"];
    for (row_key, report_value) in [
        ("bc", &demo["bc_generated"]),
        ("bc_shifted", &demo["bc_generated_shifted"]),
        ("fgd_latent", &demo["fgd_latent"]["distance"]),
        ("fgd_raw", &demo["fgd_raw"]["distance"]),
        ("emotion_accuracy", &demo["emotion_accuracy"]["generated"]),
    ] {
        let (a, b) = (own[row_key].as_f64().unwrap(), report_value.as_f64().unwrap());
        assert!((a - b).abs() <= 1e-9 * b.abs().max(1.0), "{row_key}: sweep {a}, demo {b}");
    }
    let ddpm = rows.iter().find(|r| r["sampler"] == "ddpm").unwrap();
    assert!(ddpm["eta"].is_null() && ddpm["seconds_per_4s"].as_f64().unwrap() > 0.0);
    let page = std::fs::read_to_string(out.join("grid/sweep.html")).unwrap();
    assert!(page.contains(&format!("DDIM-4 η=1 γ={}", default.guidance)) && page.contains("<svg"));

    // The demo's network learnt the null speech, so it takes speech guidance (a third pass per step).
    assert!(std::fs::read_to_string(out.join("run/config.toml")).unwrap().contains("speech_mask_prob = 0.1"));
    let speech = out.join("speech");
    let args =
        ["--ddim-steps", "4", "--no-ddpm", "--eta", "0.5", "--guidance", "3", "--speech-guidance", "2"];
    let run = sweep(&[&args[..], &["-o", speech.to_str().unwrap()]].concat());
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    assert!(String::from_utf8(run.stdout).unwrap().contains("| DDIM-4 η=0.5 γ=3 γₛ=2 |"));

    let bad = sweep(&["--eta", "2", "-o", grid]);
    assert!(!bad.status.success() && String::from_utf8_lossy(&bad.stderr).contains("--eta 2"));
    let empty = tempfile::tempdir().unwrap();
    let run = Command::new(env!("CARGO_BIN_EXE_ohgesture"))
        .args(["eval", "sweep", "--checkpoint", &path("run"), "--reference"])
        .arg(empty.path())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&run.stderr);
    assert!(!run.status.success() && stderr.contains(&empty.path().display().to_string()), "{stderr}");
}
