//! `ohgesture generate` end to end on the peers' random-init DSG checkpoint.
use std::path::{Path, PathBuf};
use std::process::Command;

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_ohgesture"))
}

/// (frames, dim) stand-in audio features at 20 fps.
fn write_features(dir: &Path, frames: usize, dim: usize) -> PathBuf {
    let path = dir.join(format!("audio_{frames}x{dim}.npy"));
    let data = (0..frames * dim).map(|i| ((i / dim) as f32 * 0.13 + (i % dim) as f32).sin() * 0.4).collect();
    fileio::write_npy(&path, &fileio::Array::new(vec![frames, dim], data)).unwrap();
    path
}

/// The fixtures `ckpt` (a path under the fixtures) needs with the ZeroEGGS statistics: the checkpoint
/// and the statistics folder; `None` (the test skips) without fixtures.
fn with_zeggs_stats(ckpt: &str) -> Option<(PathBuf, PathBuf)> {
    let (ckpt, mean) = (fileio::fixture(ckpt)?, fileio::fixture("zeggs/dsg_zeggs_mean_1141.npz")?);
    Some((ckpt, mean.parent()?.to_path_buf()))
}

/// `ohgesture generate --checkpoint ckpt --stats stats -o out`, for more arguments.
fn generate_to(ckpt: &Path, stats: &Path, out: &Path) -> Command {
    let mut cmd = bin();
    cmd.arg("generate")
        .args(["--checkpoint".as_ref(), ckpt.as_os_str(), "--stats".as_ref(), stats.as_os_str()])
        .args(["-o".as_ref(), out.as_os_str()]);
    cmd
}

fn generate(ckpt: &Path, stats: &Path, audio: &Path, out: &Path, extra: &[&str]) -> std::process::Output {
    generate_to(ckpt, stats, out)
        .args(["--audio-features".as_ref(), audio.as_os_str()])
        .args(["--sampler", "ddim", "--json"])
        .args(extra)
        .output()
        .unwrap()
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn any_length_gives_a_bvh_of_that_duration() {
    let Some((ckpt, stats)) = with_zeggs_stats("golden/dsg_random_init_state_dict.pt") else { return };
    let dir = tempfile::tempdir().unwrap();
    // 0.5 s, 3.9 s, 4 s and 61 s at 20 fps.
    for (frames, steps) in [(10, "3"), (78, "3"), (80, "3"), (1220, "20")] {
        let audio = write_features(dir.path(), frames, 1024);
        let out = dir.path().join(format!("out_{frames}.bvh"));
        let run = generate(&ckpt, &stats, &audio, &out, &["--steps", steps, "--emotion", "happy"]);
        assert!(run.status.success(), "{frames} frames: {}", String::from_utf8_lossy(&run.stderr));
        let bvh = motion::Bvh::read(&out, Default::default()).unwrap();
        assert_eq!(bvh.frames(), frames * 3, "{frames} frames at 20 fps → 60 fps");
        assert!((bvh.frame_time_s - 1.0 / 60.0).abs() < 1e-6);
        assert_eq!(bvh.skeleton.joints.len(), 75);
        let summary: serde_json::Value = serde_json::from_slice(&run.stdout).unwrap();
        assert_eq!(summary["frames"], frames * 3);
        assert!(summary["real_time_factor"].as_f64().unwrap() > 0.0);
    }
    // A .glb name writes binary glTF: the 75 joints as nodes and the mannequin.
    let (audio, glb) = (write_features(dir.path(), 40, 1024), dir.path().join("out.glb"));
    let run = generate(&ckpt, &stats, &audio, &glb, &["--steps", "3"]);
    assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
    let bytes = std::fs::read(&glb).unwrap();
    let text = String::from_utf8_lossy(&bytes);
    assert!(bytes.starts_with(b"glTF") && text.contains("\"Hips\"") && text.contains("\"mannequin\""));
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn mismatched_inputs_are_clear_errors_and_leave_no_file() {
    let Some((ckpt, stats)) = with_zeggs_stats("golden/dsg_random_init_state_dict.pt") else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.bvh");
    let audio = write_features(dir.path(), 40, 13);
    let run = generate(&ckpt, &stats, &audio, &out, &["--steps", "2", "--emotion", "sad"]);
    assert!(!run.status.success());
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("13") && err.contains("1024"), "{err}");
    let audio = write_features(dir.path(), 40, 1024);
    // The libraries name settings; the command line names them as its flags.
    let run = generate(&ckpt, &stats, &audio, &out, &["--steps", "2", "--emotion", "joyful"]);
    assert!(String::from_utf8_lossy(&run.stderr).contains("error: --emotion 'joyful'"));
    let run = generate(&ckpt, &stats, &audio, &out, &["--steps", "0"]);
    assert!(String::from_utf8_lossy(&run.stderr).contains("error: --steps 0: expected 1 to "));
    let run = generate(&ckpt, &stats, &audio, &out, &["--eta", "2"]);
    assert!(String::from_utf8_lossy(&run.stderr).contains("error: --eta 2: expected a number from 0 to 1"));
    let run = generate(&ckpt, &stats, &audio, &out, &["--speech-guidance", "2"]);
    assert!(
        String::from_utf8_lossy(&run.stderr).contains("error: --speech-guidance: 2 needs a network trained")
    );
    assert!(!out.exists());
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn speech_is_encoded_as_the_checkpoint_expects() {
    let (Some((ckpt, stats)), Some(wav), Some(small)) = (
        with_zeggs_stats("golden/dsg_random_init_state_dict.pt"),
        fileio::fixture("speech/mfa_dummy_1s.wav"),
        fileio::fixture("golden/wavlm_small_hf.safetensors"),
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("out.bvh");
    let with = |extra: &[&std::ffi::OsStr]| {
        generate_to(&ckpt, &stats, &out)
            .args(["--audio".as_ref(), wav.as_os_str()])
            .args(["--steps", "2"])
            .args(extra)
            .output()
            .unwrap()
    };
    let run = with(&[]);
    assert!(
        String::from_utf8_lossy(&run.stderr).contains("--wavlm"),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    // The small WavLM of the goldens encodes the speech, but 64-d features do not fit a 1024-d model.
    let config = small.with_file_name("wavlm_small_hf_config.json");
    let folder = dir.path().join("wavlm");
    std::fs::create_dir(&folder).unwrap();
    std::fs::copy(&small, folder.join("model.safetensors")).unwrap();
    std::fs::copy(&config, folder.join("config.json")).unwrap();
    let run = with(&["--wavlm".as_ref(), folder.as_os_str()]);
    let err = String::from_utf8_lossy(&run.stderr);
    assert!(err.contains("64") && err.contains("1024"), "{err}");
    assert!(!out.exists());
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn a_transcript_feeds_the_text_of_an_ohgesture_checkpoint() {
    let (Some((ckpt, stats)), Some(vectors)) = (
        with_zeggs_stats("golden/ohg_random_init.safetensors"),
        fileio::fixture("vectors/gensim_EN.1-10.cbow1_wind5_hs0_neg10_size300_smpl1e-05.txt"),
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    // Words of that small 300-d vocabulary, in the first 3 s.
    let grid = dir.path().join("words.tsv");
    std::fs::write(&grid, "0.20\t0.80\tone\n1.00\t1.60\tdog\n1.70\t2.50\tbanana\n").unwrap();
    // The vectors are indexed beside their file: work on a copy, never in the fixtures.
    let local_vectors = dir.path().join("vectors.txt");
    std::fs::copy(&vectors, &local_vectors).unwrap();
    let audio = write_features(dir.path(), 60, 1024);
    let run_with = |name: &str, text: &[&std::ffi::OsStr]| {
        let out = dir.path().join(name);
        let run = generate_to(&ckpt, &stats, &out)
            .args(["--audio-features".as_ref(), audio.as_os_str()])
            .args(["--steps", "2", "--emotion", "neutral"])
            .args(text)
            .output()
            .unwrap();
        assert!(run.status.success(), "{}", String::from_utf8_lossy(&run.stderr));
        std::fs::read_to_string(out).unwrap()
    };
    let silent = run_with("silent.bvh", &[]);
    let spoken = run_with(
        "spoken.bvh",
        &["--transcript".as_ref(), grid.as_os_str(), "--vectors".as_ref(), local_vectors.as_os_str()],
    );
    assert_ne!(silent, spoken, "the words must reach the network");
}
