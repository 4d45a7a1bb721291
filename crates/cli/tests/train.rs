//! End-to-end tests of `ohgesture train`: corpus → prepare → train → resume → generate, no fixtures.

use std::path::Path;
use std::process::{Command, Output};

fn ohgesture(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ohgesture")).args(args).output().expect("the binary runs")
}

fn ok(out: Output) -> serde_json::Value {
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap_or(serde_json::Value::Null)
}

/// A tiny network, so that a step takes milliseconds.
const TINY: &str = "lr = 1e-3\nbatch = 4\nsteps = 6\ncheckpoint_every = 3\nvalid_every = 3\nvalid_windows = 4\n\
log_every = 1\n[model.network]\nlatent = 16\nlayers = 1\nheads = 2\nff = 32\nlocal_heads = 2\nstyle_latent = 4\n\
audio_latent = 4\n";

fn dataset(dir: &Path) -> String {
    let corpus = dir.join("corpus");
    let data = dir.join("data");
    let c = corpus.to_str().unwrap();
    ok(ohgesture(&["corpus", "-o", c, "--takes-per-emotion", "2", "--seconds", "5", "--json"]));
    let vectors = corpus.join("vectors.vec");
    let d = data.to_str().unwrap();
    ok(ohgesture(&["prepare", "--zeggs", c, "-o", d, "--vectors", vectors.to_str().unwrap(), "--json"]));
    d.to_string()
}

#[test]
fn trains_resumes_and_the_run_generates() {
    let dir = tempfile::tempdir().unwrap();
    let data = dataset(dir.path());
    let config = dir.path().join("tiny.toml");
    std::fs::write(&config, TINY).unwrap();
    let run = dir.path().join("run");
    let r = run.to_str().unwrap();
    let train = |extra: &[&str]| {
        let mut args =
            vec!["train", "--data", &data, "--config", config.to_str().unwrap(), "-o", r, "--json"];
        args.extend_from_slice(extra);
        ok(ohgesture(&args))
    };
    let first = train(&["--steps", "3"]);
    assert_eq!((first["first_step"].as_u64(), first["step"].as_u64()), (Some(0), Some(3)));
    // The run moves to the reference network on burn's CPU backend (the tests build it).
    let resumed = train(&["--resume", "--device", "flex"]);
    assert_eq!((resumed["first_step"].as_u64(), resumed["step"].as_u64()), (Some(3), Some(6)));
    for file in
        ["model.safetensors", "config.toml", "stats.safetensors", "log.jsonl", "loss.png", "train.toml"]
    {
        assert!(run.join(file).is_file(), "{file} missing from the run");
    }
    let stem = "001_Neutral_0_x_1_0";
    let corpus = dir.path().join("corpus");
    let wav = corpus.join(format!("{stem}.wav"));
    let grid = corpus.join(format!("{stem}.TextGrid"));
    let bvh = dir.path().join("out.bvh");
    let summary = ok(ohgesture(&[
        "generate",
        "--checkpoint",
        r,
        "--audio",
        wav.to_str().unwrap(),
        "--transcript",
        grid.to_str().unwrap(),
        "--vectors",
        corpus.join("vectors.vec").to_str().unwrap(),
        "--emotion",
        "sad",
        "--steps",
        "3",
        "--device",
        "flex",
        "-o",
        bvh.to_str().unwrap(),
        "--json",
    ]));
    // 5 s of speech at 60 fps.
    assert_eq!(summary["frames"], 300);
    let motion = motion::Bvh::read(&bvh, motion::ReadOptions::default()).unwrap();
    assert_eq!((motion.frames(), motion.skeleton.joints.len()), (300, 75));
}

#[test]
fn bad_config_and_missing_dataset_are_named_errors() {
    let dir = tempfile::tempdir().unwrap();
    let missing = ohgesture(&["train", "--data", "/nonexistent/data", "-o", "/tmp/never"]);
    assert!(!missing.status.success());
    assert!(String::from_utf8_lossy(&missing.stderr).contains("/nonexistent/data"));
    let data = dataset(dir.path());
    let config = dir.path().join("bad.toml");
    std::fs::write(&config, "lr = 1e-3\nbatchsize = 4\n").unwrap();
    let out = dir.path().join("run");
    let bad = ohgesture(&[
        "train",
        "--data",
        &data,
        "--config",
        config.to_str().unwrap(),
        "-o",
        out.to_str().unwrap(),
    ]);
    assert!(!bad.status.success());
    let err = String::from_utf8_lossy(&bad.stderr);
    assert!(err.contains("bad.toml") && err.contains("batchsize"), "{err}");
    let twice = ohgesture(&["train", "--data", &data, "-o", out.to_str().unwrap(), "--device", "flex,flex"]);
    let err = String::from_utf8_lossy(&twice.stderr);
    assert!(!twice.status.success() && err.contains("flex is listed twice"), "{err}");
}
