//! End-to-end tests of `ohgesture audio encode`.

use std::path::Path;
use std::process::Command;

fn ohgesture(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_ohgesture")).args(args).output().unwrap()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A mono IEEE-float WAV (format tag 3), so the decoded samples are exactly `samples`.
fn write_float_wav(path: &Path, samples: &[f32], rate: u32) {
    let data_len = (samples.len() * 4) as u32;
    let mut b = Vec::new();
    b.extend_from_slice(b"RIFF");
    b.extend_from_slice(&(36 + data_len).to_le_bytes());
    b.extend_from_slice(b"WAVEfmt ");
    b.extend_from_slice(&16u32.to_le_bytes());
    b.extend_from_slice(&3u16.to_le_bytes()); // IEEE float
    b.extend_from_slice(&1u16.to_le_bytes()); // mono
    b.extend_from_slice(&rate.to_le_bytes());
    b.extend_from_slice(&(rate * 4).to_le_bytes());
    b.extend_from_slice(&4u16.to_le_bytes());
    b.extend_from_slice(&32u16.to_le_bytes());
    b.extend_from_slice(b"data");
    b.extend_from_slice(&data_len.to_le_bytes());
    for v in samples {
        b.extend_from_slice(&v.to_le_bytes());
    }
    std::fs::write(path, b).unwrap();
}

fn max_abs_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn acoustic_features_of_a_fixture_with_a_json_summary() {
    let Some(wav) = fileio::fixture("speech/mfa_dummy_1s.wav") else { return };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("a.npy");
    let r = ohgesture(&["audio", "encode", s(&wav), "-o", s(&out), "--encoder", "acoustic", "--json"]);
    assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    let summary: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(summary["frames"], 20);
    assert_eq!(summary["dim"], 57);
    let a = fileio::read_npy::<f32>(&out).unwrap();
    assert_eq!(a.shape, vec![20, 57]);
    assert!(a.data.iter().all(|v| v.is_finite()));
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn wavlm_from_the_unilm_pt_and_hf_safetensors_reproduces_transformers() {
    let (Some(io), Some(pt), Some(st), Some(cfg)) = (
        fileio::fixture("golden/wavlm_small_io.npz"),
        fileio::fixture("golden/wavlm_small_unilm.pt"),
        fileio::fixture("golden/wavlm_small_hf.safetensors"),
        fileio::fixture("golden/wavlm_small_hf_config.json"),
    ) else {
        return;
    };
    let mut npz = fileio::Npz::open(&io).unwrap();
    let wav = npz.array::<f32>("wav_4p4s").unwrap().data;
    let last = npz.array::<f32>("hf_4p4s_last_hidden_state").unwrap().data;
    let hidden = npz.array::<f32>("hf_4p4s_hidden_states").unwrap().data;
    let dir = tempfile::tempdir().unwrap();
    let input = dir.path().join("wav_4p4s.wav");
    write_float_wav(&input, &wav, 16000);
    for weights in [&pt, &st] {
        let out = dir.path().join("native.npy");
        // The unilm checkpoint carries its own structure (`cfg`); the safetensors file needs the json.
        let config: &[&str] = if weights == &pt { &[] } else { &["--config", s(&cfg)] };
        let base =
            [&["audio", "encode", s(&input), "-o", s(&out), "--weights", s(weights)][..], config].concat();
        let r = ohgesture(&[&base[..], &["--fps", "native"]].concat());
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let a = fileio::read_npy::<f32>(&out).unwrap();
        assert_eq!(a.shape, vec![219, 64]);
        let err = max_abs_diff(&a.data, &last);
        assert!(err <= 1e-4, "{}: last hidden state off by {err}", weights.display());

        let r = ohgesture(&[&base[..], &["--fps", "native", "--layer", "1"]].concat());
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        let a = fileio::read_npy::<f32>(&out).unwrap();
        let err = max_abs_diff(&a.data, &hidden[219 * 64..2 * 219 * 64]);
        assert!(err <= 1e-4, "{}: hidden state 1 off by {err}", weights.display());

        let r = ohgesture(&base);
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
        assert_eq!(fileio::read_npy::<f32>(&out).unwrap().shape, vec![88, 64]);
    }
}

#[test]
fn bad_requests_fail_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("x.npy");
    let missing = dir.path().join("nothing_here.wav");
    let r = ohgesture(&["audio", "encode", s(&missing), "-o", s(&out), "--encoder", "acoustic"]);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("nothing_here.wav"));

    let wav = dir.path().join("tone.wav");
    write_float_wav(&wav, &vec![0.1; 16000], 16000);
    let r = ohgesture(&["audio", "encode", s(&wav), "-o", s(&out)]);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("--weights"));
    let r = ohgesture(&["audio", "encode", s(&wav), "-o", s(&out), "--encoder", "acoustic", "--fps", "fast"]);
    assert!(!r.status.success());
    assert!(String::from_utf8_lossy(&r.stderr).contains("--fps fast"));
    assert!(!out.exists());
}
