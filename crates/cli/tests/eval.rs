//! End-to-end tests of `ohgesture eval` and `ohgesture eval frechet`.

use std::path::Path;
use std::process::Command;

fn ohgesture() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ohgesture"))
}

fn write_features(path: &Path, rows: usize, values: Vec<f64>) {
    let cols = values.len() / rows;
    fileio::write_npy(path, &fileio::Array::new(vec![rows, cols], values)).unwrap();
}

#[test]
fn frechet_of_two_files() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.npy"), dir.path().join("b.npy"));
    // 1-d: mean 1, variance 2 vs mean 2, variance 8 → (1−2)² + (√2 − √8)² = 3.
    write_features(&a, 2, vec![0.0, 2.0]);
    write_features(&b, 2, vec![0.0, 4.0]);
    let out = ohgesture().args(["eval", "frechet"]).arg(&a).arg(&b).arg("--json").output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!((json["distance"].as_f64().unwrap() - 3.0).abs() < 1e-12, "{json}");
    assert_eq!(json["dims"], 1);
    assert_eq!(json["eps_fallback"], false);
}

#[test]
fn frechet_rejects_bad_shapes() {
    let dir = tempfile::tempdir().unwrap();
    let (a, b) = (dir.path().join("a.npy"), dir.path().join("b.npy"));
    fileio::write_npy(&a, &fileio::Array::new(vec![4], vec![1.0f64, 2.0, 3.0, 4.0])).unwrap();
    write_features(&b, 2, vec![0.0, 4.0]);
    let out = ohgesture().args(["eval", "frechet"]).arg(&a).arg(&b).output().unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("a.npy") && err.contains("2-d"), "{err}");
    let missing = ohgesture().args(["eval", "frechet", "/nonexistent.npy"]).arg(&b).output().unwrap();
    assert!(!missing.status.success());
    assert!(String::from_utf8_lossy(&missing.stderr).contains("/nonexistent.npy"));
}

#[test]
fn eval_needs_both_folders() {
    let out = ohgesture().args(["eval", "--reference", "."]).output().unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--generated"));
}

#[test]
fn bad_extractor_checkpoint_names_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("broken.safetensors");
    std::fs::write(&bad, b"not a checkpoint").unwrap();
    let out = ohgesture()
        .args(["eval", "--reference", ".", "--generated", ".", "--extractor"])
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("broken.safetensors") && err.contains("safetensors"), "{err}");
    let bad_kind = ohgesture()
        .args(["eval", "train-extractor", "--reference", ".", "-o", "x.safetensors", "--kind", "nope"])
        .output()
        .unwrap();
    assert!(!bad_kind.status.success());
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn report_on_real_take() {
    let (Some(bvh_path), Some(wav)) = (
        fileio::fixture("zeggs/067_Speech_2_x_1_0_30fps_unifiedgesture.bvh"),
        fileio::fixture("zeggs/067_Speech_2_x_1_0.wav"),
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let (reference, generated, out_dir) =
        (dir.path().join("ref"), dir.path().join("gen"), dir.path().join("rep"));
    std::fs::create_dir_all(&reference).unwrap();
    std::fs::create_dir_all(&generated).unwrap();
    let name = "067_Speech_2_x_1_0";
    std::os::unix::fs::symlink(&bvh_path, reference.join(format!("{name}.bvh"))).unwrap();
    std::os::unix::fs::symlink(&wav, reference.join(format!("{name}.wav"))).unwrap();
    // Generated: the same take with the right elbow frozen at its first frame.
    let mut bvh = motion::Bvh::read(&bvh_path, motion::ReadOptions::default()).unwrap();
    let elbow = bvh.skeleton.index_of("RightForeArm").unwrap();
    let (start, width) = (bvh.skeleton.channel_starts()[elbow], bvh.skeleton.channel_count());
    for f in 1..bvh.frames() {
        for c in start..start + 3 {
            bvh.values[f * width + c] = bvh.values[c];
        }
    }
    bvh.write(generated.join(format!("{name}.bvh"))).unwrap();
    std::fs::write(generated.join("unmatched.bvh"), "not read").unwrap();

    let train = |kind: &str, path: &Path| {
        let out = ohgesture()
            .args([
                "eval",
                "train-extractor",
                "--latent",
                "16",
                "--epochs",
                "8",
                "--seed",
                "3",
                "--kind",
                kind,
            ])
            .arg("--reference")
            .arg(&reference)
            .arg("-o")
            .arg(path)
            .arg("--json")
            .output()
            .unwrap();
        assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
        serde_json::from_slice::<serde_json::Value>(&out.stdout).unwrap()
    };
    let pca = train("pca", &dir.path().join("pca.safetensors"));
    assert_eq!((pca["kind"].as_str(), pca["epochs"].as_u64()), (Some("pca"), Some(0)));
    assert_eq!(pca["explained_variance"].as_array().unwrap().len(), 16);
    let extractor = dir.path().join("extractor.safetensors");
    let summary = train("autoencoder", &extractor);
    assert_eq!(summary["kind"], "autoencoder");
    assert_eq!(summary["latent"], 16);
    assert_eq!(summary["epochs"], 8);
    assert!(summary["final_loss"].as_f64().unwrap() < 1.0, "{summary}");
    assert_eq!(summary["fps"].as_f64().unwrap().round(), 30.0);

    let out = ohgesture()
        .args(["eval", "--reference"])
        .arg(&reference)
        .arg("--generated")
        .arg(&generated)
        .arg("-o")
        .arg(&out_dir)
        .arg("--extractor")
        .arg(&extractor)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out_dir.join("report.json")).unwrap()).unwrap();
    let pair = &report["pairs"][0];
    assert_eq!(pair["name"], name);
    assert_eq!(pair["frames"], 2065);
    let (bc_r, bc_g) = (pair["bc_reference"].as_f64().unwrap(), pair["bc_generated"].as_f64().unwrap());
    assert!(bc_r > 0.0 && bc_r < 1.0 && bc_g > 0.0 && bc_g < 1.0, "{bc_r} {bc_g}");
    assert!(report["fgd_raw"]["distance"].as_f64().unwrap() > 1.0, "{}", report["fgd_raw"]);
    assert!(report["fgd_latent"]["distance"].as_f64().unwrap() > 0.1, "{}", report["fgd_latent"]);
    assert!(report["hellinger_velocity"].as_f64().unwrap() > 0.0);
    assert!(pair["mse"].as_f64().unwrap() > 0.0);
    assert_eq!(report["unpaired"][0], "unmatched");
    let html = std::fs::read_to_string(out_dir.join("report.html")).unwrap();
    assert!(html.contains("<table>") && html.matches("<svg").count() >= 3, "report lacks tables or plots");
    assert!(!html.contains("src=") && !html.contains("href="), "report must be self-contained");
    let without_ns = html.replace("xmlns=\"http://www.w3.org/2000/svg\"", "");
    assert!(!without_ns.contains("http"), "report must not reference URLs");
}
