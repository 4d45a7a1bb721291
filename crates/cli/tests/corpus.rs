//! End-to-end tests of `ohgesture corpus`.

use std::path::Path;
use std::process::Command;

fn ohgesture(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ohgesture")).args(args).output().expect("the binary runs")
}

#[test]
fn writes_a_small_corpus_whose_files_parse() {
    let dir = tempfile::tempdir().unwrap();
    let out_dir = dir.path().join("synthetic");
    let out = out_dir.to_str().unwrap();
    let run = ohgesture(&[
        "corpus",
        "-o",
        out,
        "--seed",
        "3",
        "--takes-per-emotion",
        "2",
        "--seconds",
        "6",
        "--json",
    ]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let json: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
    assert_eq!(json["summary"]["takes"], 12);
    assert_eq!(json["summary"]["validation_takes"], 6);

    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(out_dir.join("corpus.json")).unwrap()).unwrap();
    let takes = manifest["takes"].as_array().unwrap();
    assert_eq!(takes.len(), 12);
    for take in takes {
        let stem = take["name"].as_str().unwrap();
        let path = |ext: &str| out_dir.join(format!("{stem}.{ext}"));
        let bvh = motion::Bvh::read(path("bvh"), motion::ReadOptions::default()).unwrap();
        assert_eq!((bvh.frames(), bvh.skeleton.joints.len()), (360, 75), "{stem}");
        let wave = audio::load(&path("wav"), &audio::LoadOptions::default()).unwrap();
        assert_eq!((wave.sample_rate_hz, wave.samples.len()), (16_000, 96_000), "{stem}");
        let words = text::read_transcript(&path("TextGrid"), &text::ReadOptions::default()).unwrap();
        let listed: Vec<&str> =
            take["words"].as_array().unwrap().iter().map(|w| w["word"].as_str().unwrap()).collect();
        let read: Vec<&str> = words.words.iter().map(|w| w.label.as_str()).collect();
        assert_eq!(read, listed, "{stem}");
    }
    let info = std::fs::read_to_string(out_dir.join("info.csv")).unwrap();
    assert!(
        info.lines().nth(2).unwrap().starts_with("002_Neutral_1.wav,")
            && info.lines().nth(2).unwrap().ends_with(",TRUE")
    );
    let vectors = text::Vectors::open(&out_dir.join("vectors.vec"), &text::CachePolicy::Memory).unwrap();
    assert_eq!(vectors.dim(), 16);
    assert!(vectors.index_of("garden").is_some());
}

#[test]
fn refuses_a_folder_that_is_not_a_corpus() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("keep.txt"), "x").unwrap();
    let run = ohgesture(&["corpus", "-o", dir.path().to_str().unwrap(), "--takes-per-emotion", "1"]);
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("not empty") && err.contains("keep.txt"), "{err}");
    assert!(!Path::new(&dir.path().join("corpus.json")).exists());
}

#[test]
fn help_shows_an_example() {
    let run = ohgesture(&["corpus", "--help"]);
    assert!(run.status.success());
    let help = String::from_utf8_lossy(&run.stdout);
    assert!(help.contains("Example:") && help.contains("--takes-per-emotion"), "{help}");
}
