//! The training forward pass equals `model::Denoiser::forward` (with condition dropout = the null
//! condition), on `Weights::init` tiny configurations and on the golden random-init checkpoints.

mod common;

use common::{tiny, to_feature_major, Owned};
use fileio::{fixture, Npz};
use model::{Checkpoint, Denoiser, Inputs, Variant, View, Weights, Workspace};
use train::Tape;

/// Max |Δ| between the tape's x̂0 and the denoiser's on `batch`; both dropouts of a sample follow `uncond`.
fn max_diff(w: &Weights, batch: &Owned) -> f32 {
    let n = &w.config.network;
    let (b, f, d) = (batch.batch, n.frames, n.features);
    let ours = to_feature_major(Tape::default().forward(w, &batch.view()), b, f, d);
    let x = to_feature_major(&batch.x_t, b, f, d);
    let t: Vec<i64> = batch.t.iter().map(|&t| t as i64).collect();
    let c = &w.config;
    let inputs = Inputs {
        x: View::new("x", &x, [b, d, 1, f]).unwrap(),
        t: View::new("t", &t, [b]).unwrap(),
        seed: View::new("seed", &batch.seed, [b, d, 1, n.seed_frames]).unwrap(),
        style: View::new("style", &batch.style, [b, c.styles()]).unwrap(),
        audio: View::new("audio", &batch.audio, [b, f, c.audio.dim]).unwrap(),
        text: batch.text.as_deref().map(|t| View::new("text", t, [b, f, c.text.dim]).unwrap()),
        mask_local: None,
    };
    let uncond: Vec<bool> = batch.keep_style.iter().map(|k| !k).collect();
    let mut theirs = vec![0.0; x.len()];
    Denoiser::new(w.clone()).forward(&inputs, &uncond, &mut Workspace::default(), &mut theirs).unwrap();
    assert!(theirs.iter().any(|v| v.abs() > 0.1));
    ours.iter().zip(&theirs).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max)
}

#[test]
fn tape_equals_denoiser_on_init_weights() {
    for variant in Variant::ALL {
        let w = Weights::init(tiny(variant), 9);
        let batch = Owned::random(&w.config, &[(true, true), (false, false), (true, true)], 1);
        let d = max_diff(&w, &batch);
        eprintln!("{variant}: max |Δ| {d:e}");
        assert!(d <= 1e-5, "{variant}: max |Δ| {d:e}");
    }
}

/// A golden forward case as a training batch (x frame-major, all conditions kept).
fn golden_batch(path: &std::path::Path, w: &Weights) -> Owned {
    let mut npz = Npz::open(path).unwrap();
    let x = npz.array::<f32>("x").unwrap();
    let (b, d, f) = (x.shape[0], x.shape[1], x.shape[3]);
    let mut x_t = vec![0.0; x.data.len()];
    for s in 0..b {
        for c in 0..d {
            for fr in 0..f {
                x_t[(s * f + fr) * d + c] = x.data[(s * d + c) * f + fr];
            }
        }
    }
    assert!(npz.array::<bool>("mask_local").unwrap().data.iter().all(|&m| m), "golden masks are all true");
    Owned {
        batch: b,
        x_t,
        t: npz.array::<i64>("t").unwrap().data.iter().map(|&t| t as usize).collect(),
        seed: npz.array::<f32>("seed").unwrap().data,
        style: npz.array::<f32>("style").unwrap().data,
        audio: npz.array::<f32>("audio").unwrap().data,
        text: w.config.variant.has_text().then(|| npz.array::<f32>("text").unwrap().data),
        keep_style: vec![true; b],
        keep_seed: vec![true; b],
    }
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn tape_equals_denoiser_on_golden_checkpoints() {
    let cases = [
        ("golden/dsg_random_init_state_dict.pt", "golden/dsg_forward_case1_b1.npz", None),
        ("golden/dsg_random_init_state_dict.pt", "golden/dsg_forward_case2_b2.npz", None),
        (
            "golden/ohg_random_init.safetensors",
            "golden/ohg_forward_case1_b1.npz",
            Some(Variant::OhgestureCompat),
        ),
        (
            "golden/ohg_random_init.safetensors",
            "golden/ohg_forward_case2_b2_batchmix.npz",
            Some(Variant::Ohgesture),
        ),
    ];
    for (weights, case, variant) in cases {
        let (Some(weights), Some(case)) = (fixture(weights), fixture(case)) else { return };
        let ckpt = Checkpoint::load(&weights, variant).unwrap();
        let w = Weights::from_tensors(ckpt.tensors, ckpt.config, "golden").unwrap();
        let mut batch = golden_batch(&case, &w);
        let d = max_diff(&w, &batch);
        eprintln!("{}: max |Δ| {d:e}", case.display());
        assert!(d <= 1e-5, "{}: max |Δ| {d:e}", case.display());
        batch.keep_style = vec![false; batch.batch];
        batch.keep_seed = vec![false; batch.batch];
        let d = max_diff(&w, &batch);
        assert!(d <= 1e-5, "{} (null condition): max |Δ| {d:e}", case.display());
    }
}
