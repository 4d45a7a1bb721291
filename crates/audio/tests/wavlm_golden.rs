//! WavLM against transformers 5.27 and microsoft/unilm (golden MANIFEST §7), atol 1e-4.

use audio::wavlm::encode::{interpolate_align_corners, Layer};
use audio::wavlm::{canonical_name, WavLm, WavLmConfig};
use fileio::Npz;
use std::path::Path;

const ATOL: f32 = 1e-4;

fn assert_close(name: &str, got: &[f32], want: &[f32]) {
    assert_eq!(got.len(), want.len(), "{name}: size");
    let worst = got.iter().zip(want).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
    eprintln!("{name}: max |error| {worst:.2e}");
    assert!(worst <= ATOL, "{name}: max |error| {worst} > {ATOL}");
}

fn small_model() -> Option<(WavLm, Npz, std::path::PathBuf)> {
    let weights = fileio::fixture("golden/wavlm_small_hf.safetensors")?;
    let config = fileio::fixture("golden/wavlm_small_hf_config.json")?;
    let io = fileio::fixture("golden/wavlm_small_io.npz")?;
    let model = WavLm::load(&weights, Some(&config)).unwrap();
    Some((model, Npz::open(&io).unwrap(), io))
}

fn check(model: &WavLm, io: &mut Npz, io_path: &Path, tag: &str, frames: usize) {
    let wav = io.array::<f32>(&format!("wav_{tag}")).unwrap().data;
    let out = model.forward(&wav, true).unwrap();
    assert_eq!(out.last_hidden_state.rows, frames);
    let want = |io: &mut Npz, name: &str| io.array::<f32>(name).unwrap();
    assert_close(
        &format!("{tag} extract_features"),
        &out.extract_features.data,
        &want(io, &format!("hf_{tag}_extract_features")).data,
    );
    assert_close(
        &format!("{tag} last_hidden_state"),
        &out.last_hidden_state.data,
        &want(io, &format!("hf_{tag}_last_hidden_state")).data,
    );
    assert_close(
        &format!("{tag} unilm x"),
        &out.last_hidden_state.data,
        &want(io, &format!("unilm_{tag}_extract_features_x")).data,
    );
    let hidden = want(io, &format!("hf_{tag}_hidden_states"));
    assert_eq!(hidden.shape, vec![3, 1, frames, 64]);
    assert_eq!(out.hidden_states.len(), 3);
    let per = frames * 64;
    for (k, h) in out.hidden_states.iter().enumerate() {
        assert_close(&format!("{tag} hidden_states[{k}]"), &h.data, &hidden.data[k * per..(k + 1) * per]);
    }
    let golden = Npz::open(io_path).unwrap().array::<f64>(&format!("dsg_wav2wavlm_{tag}_88")).unwrap();
    let (shape, dsg) = (golden.shape, golden.data);
    assert_eq!(shape, vec![1, 88, 64]);
    let dsg: Vec<f32> = dsg.into_iter().map(|v| v as f32).collect();
    let interp = interpolate_align_corners(&out.last_hidden_state, 88);
    assert_close(&format!("{tag} DSG wav2wavlm 88"), &interp.data, &dsg);
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn hf_safetensors_reproduces_transformers_1s() {
    let Some((model, mut io, path)) = small_model() else { return };
    check(&model, &mut io, &path, "1s", 49);
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn hf_safetensors_reproduces_transformers_4p4s() {
    let Some((model, mut io, path)) = small_model() else { return };
    check(&model, &mut io, &path, "4p4s", 219);
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn the_unilm_key_map_agrees_with_the_canonical_names() {
    let Some(path) = fileio::fixture("golden/wavlm_key_map_hf_to_unilm.json") else { return };
    let map: std::collections::BTreeMap<String, String> =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    assert_eq!(map.len(), 70);
    for (hf, unilm) in &map {
        assert_eq!(canonical_name(hf), canonical_name(unilm), "{hf} ↔ {unilm}");
    }
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn a_missing_or_misshapen_tensor_is_a_clear_error() {
    let Some(weights) = fileio::fixture("golden/wavlm_small_hf.safetensors") else { return };
    // The small file with WavLM-Large's structure: the first conv layer's shape is fine (512,1,10), the
    // projection is not.
    let err = WavLm::load(&weights, None).unwrap_err().to_string();
    assert!(
        err.contains("wavlm_small_hf.safetensors") && err.contains("feature_projection.projection.weight"),
        "{err}"
    );
    let cfg = WavLmConfig {
        num_hidden_layers: 3,
        hidden_size: 64,
        num_attention_heads: 4,
        intermediate_size: 128,
        ..WavLmConfig::large()
    };
    let mut t = audio::wavlm::TensorMap::from_safetensors(&weights, audio::wavlm::NAMING).unwrap();
    let err = WavLm::from_tensors(cfg, &mut t).unwrap_err().to_string();
    assert!(err.contains("missing tensor encoder.layers.2."), "{err}");
}

/// Asserts two row blocks agree to 1e-6 (the same computation; only thread scheduling may differ).
fn assert_rows(name: &str, got: &[f32], want: &[f32]) {
    assert_eq!(got.len(), want.len(), "{name}");
    let worst = got.iter().zip(want).map(|(a, b)| (a - b).abs()).fold(0.0f32, f32::max);
    assert!(worst <= 1e-6, "{name}: {worst}");
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn whole_files_go_window_by_window_with_the_peers_conventions() {
    let Some((model, mut io, _)) = small_model() else { return };
    let wav = io.array::<f32>("wav_4p4s").unwrap().data;
    let h = 64;
    // 6 s = 120 frames at 20 fps: two windows of 80 new frames.
    let long: Vec<f32> = wav.iter().chain(&wav[..25_600]).copied().collect();
    let mut calls = Vec::new();
    let m = model.encode_motion_rate(&long, Layer::Last, &mut |d, t| calls.push((d, t))).unwrap();
    assert_eq!((m.rows, m.cols), (120, h));
    assert_eq!(calls, vec![(1, 2), (2, 2)]);
    let window = |start: isize| -> Vec<f32> {
        (0..70_400)
            .map(|i| long.get((start + i) as usize).copied().filter(|_| start + i >= 0).unwrap_or(0.0))
            .collect()
    };
    let frames =
        |w: &[f32]| interpolate_align_corners(&model.forward(w, false).unwrap().last_hidden_state, 88);
    // Window 0: 6400 zeros, then samples 0..64000; window 1: samples 57600..121600, zero past the end.
    assert_rows("window 0", &m.data[..80 * h], &frames(&window(-6400)).data[8 * h..]);
    assert_rows("window 1", &m.data[80 * h..], &frames(&window(57_600)).data[8 * h..48 * h]);

    // Native, ≤ 500 frames: one pass over the whole waveform.
    let native = model.encode_native(&long, Layer::Hidden(1), &mut |_, _| {}).unwrap();
    let once = model.forward(&long, true).unwrap();
    assert_eq!(native.rows, 299);
    assert_rows("native single pass", &native.data, &once.hidden_states[1].data);

    // Native, 13.2 s = 659 frames: windows of 500 frames with 50 frames of real context.
    let longer: Vec<f32> = wav.iter().chain(&wav).chain(&wav).copied().collect();
    let native = model.encode_native(&longer, Layer::Last, &mut |_, _| {}).unwrap();
    assert_eq!(native.rows, model.config().n_frames(longer.len()));
    let first = model.forward(&longer[..549 * 320 + 400], false).unwrap().last_hidden_state;
    assert_rows("native window 0", &native.data[..500 * h], &first.data[..500 * h]);
    let second = model.forward(&longer[450 * 320..], false).unwrap().last_hidden_state;
    assert_rows("native window 1", &native.data[500 * h..], &second.data[50 * h..]);
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn too_short_input_and_bad_layers_are_errors() {
    let Some((model, _, _)) = small_model() else { return };
    assert!(model.forward(&[0.1; 399], false).unwrap_err().to_string().contains("at least 400 samples"));
    let err = model.features(&[0.1; 16_000], Layer::Hidden(3)).unwrap_err();
    assert_eq!(err.setting(), Some("layer"));
    assert_eq!(err.to_string(), "layer 3: expected a hidden state of this WavLM, 0 to 2");
    let empty = model.encode_motion_rate(&[0.0; 700], Layer::Last, &mut |_, _| {}).unwrap();
    assert_eq!(empty.rows, 0);
}
