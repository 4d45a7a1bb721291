//! End-to-end tests of `ohgesture text`.

use std::process::Command;

fn ohgesture(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ohgesture")).args(args).output().expect("the binary runs")
}

fn fixture(rel: &str) -> Option<String> {
    fileio::fixture(rel).map(|p| p.to_string_lossy().into_owned())
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn words_lists_a_transcript_as_json() {
    let Some(tsv) = fixture("zeggs/001_Neutral_0_x_1_0.words.tsv") else { return };
    let out = ohgesture(&["text", "words", &tsv, "--json"]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let json: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let words = json["words"].as_array().unwrap();
    assert_eq!((words.len(), json["format"].as_str()), (216, Some("tsv")));
    assert_eq!((words[0]["label"].as_str(), words[0]["start_s"].as_f64()), (Some("i"), Some(5.98)));
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn align_writes_frames_of_word_vectors() {
    let (Some(grid), Some(vec)) =
        (fixture("zeggs/001_Neutral_0_x_1_0.TextGrid"), fixture("vectors/gensim_lee_fasttext.vec"))
    else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out_path = dir.path().join("text.npy");
    let cache = dir.path().to_string_lossy().into_owned();
    let args = [
        "text",
        "align",
        &grid,
        "--vectors",
        &vec,
        "--frames",
        "2428",
        "--lookup",
        "lower",
        "--cache-dir",
        &cache,
    ];
    let out = ohgesture(&[&args[..], &["-o", out_path.to_str().unwrap(), "--json"]].concat());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!((summary["frames"].as_u64(), summary["dim"].as_u64()), (Some(2428), Some(10)));
    let array = fileio::read_npy::<f32>(&out_path).unwrap();
    assert_eq!(array.shape, [2428, 10]);
    // "think" spans 6.06 .. 6.3 s: frames int(121.2) = 121 .. int(126.0) = 126.
    let vectors = text::Vectors::open(std::path::Path::new(&vec), &text::CachePolicy::Memory).unwrap();
    let think = vectors.get("think").expect("'think' is in the Lee vocabulary");
    for f in 121..126 {
        assert_eq!(array.row(f), think.as_slice(), "frame {f}");
    }
    assert!(array.row(0).iter().all(|&x| x == 0.0), "silence before the first word is zero");
    assert!(summary["oov_count"].as_u64().unwrap() > 0);
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn subword_vectors_need_a_bin_and_fill_unknown_words() {
    let (Some(tsv), Some(vec), Some(bin)) = (
        fixture("speech/dsg_tts_align_process.tsv"),
        fixture("vectors/gensim_lee_fasttext.vec"),
        fixture("vectors/gensim_lee_fasttext.bin"),
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out_path = dir.path().join("t.npy").to_string_lossy().into_owned();
    let cache = dir.path().to_string_lossy().into_owned();
    let common = ["text", "align", &tsv, "--frames", "185", "--cache-dir", &cache, "-o", &out_path];
    let out = ohgesture(&[&common[..], &["--vectors", &vec, "--oov", "subword"]].concat());
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("fastText .bin"));
    let out = ohgesture(&[&common[..], &["--vectors", &bin, "--json"]].concat());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert!(summary["oov_words"].as_array().unwrap().iter().any(|w| w == "diffusestylegesture"));
    let array = fileio::read_npy::<f32>(std::path::Path::new(&out_path)).unwrap();
    // Every word frame has a vector (known or from n-grams): the gaps are the silences only.
    let non_zero = (0..185).filter(|&f| array.row(f).iter().any(|&x| x != 0.0)).count();
    assert_eq!(non_zero as u64, summary["frames_with_text"].as_u64().unwrap());
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn clear_errors_for_tiers_and_untimed_text() {
    let (Some(grid), Some(lab), Some(vec)) = (
        fixture("speech/mfa_michaelandsickmichael.TextGrid"),
        fixture("speech/mfa_acoustic_corpus.lab"),
        fixture("vectors/gensim_lee_fasttext.vec"),
    ) else {
        return;
    };
    let out = ohgesture(&["text", "words", &grid]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("\"sickmichael\"") && err.contains("--tier"), "{err}");
    let out = ohgesture(&["text", "words", &grid, "--tier", "sickmichael"]);
    assert!(out.status.success() && String::from_utf8_lossy(&out.stdout).lines().count() > 10);

    let dir = tempfile::tempdir().unwrap();
    let out_path = dir.path().join("lab.npy").to_string_lossy().into_owned();
    let args = ["text", "align", &lab, "--vectors", &vec, "--frames", "534", "--no-cache", "-o", &out_path];
    let out = ohgesture(&args);
    assert!(!out.status.success() && String::from_utf8_lossy(&out.stderr).contains("--spread-untimed"));
    let out = ohgesture(&[&args[..], &["--spread-untimed"]].concat());
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert_eq!(fileio::read_npy::<f32>(std::path::Path::new(&out_path)).unwrap().shape, [534, 10]);
}
