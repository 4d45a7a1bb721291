//! `ohgesture denoise` and `ohgesture convert` end to end on the golden weights.

use fileio::{fixture, Npz};
use std::path::Path;
use std::process::{Command, Output};

fn ohgesture(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_ohgesture")).args(args).output().unwrap()
}

fn ok(args: &[&str]) -> String {
    let out = ohgesture(args);
    assert!(out.status.success(), "{args:?} failed: {}", String::from_utf8_lossy(&out.stderr));
    String::from_utf8(out.stdout).unwrap()
}

/// `out` and `out_uncond` of a denoise output file, with their shape.
fn outputs(path: &Path) -> (Vec<usize>, Vec<f32>, Vec<f32>) {
    let mut npz = Npz::open(path).unwrap();
    let out = npz.array::<f32>("out").unwrap();
    let uncond = npz.array::<f32>("out_uncond").unwrap();
    assert_eq!(out.shape, uncond.shape);
    (out.shape, out.data, uncond.data)
}

/// The library's x̂0 for the inputs of a golden case, conditional and null-conditioned.
fn library(checkpoint: &Path, case: &Path) -> (Vec<f32>, Vec<f32>) {
    let net = model::Checkpoint::load(checkpoint, None).unwrap().denoiser().unwrap();
    let arrays = model::InputArrays::read_npz(case).unwrap();
    let inputs = arrays.inputs().unwrap();
    let mut ws = model::Workspace::default();
    let len = arrays.x.data.len();
    let (mut cond, mut null) = (vec![0.0; len], vec![0.0; len]);
    net.forward(&inputs, &[false], &mut ws, &mut cond).unwrap();
    net.forward(&inputs, &[true], &mut ws, &mut null).unwrap();
    (cond, null)
}

fn max_diff(a: &[f32], b: &[f32]) -> f32 {
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn denoise_writes_out_and_out_uncond_and_convert_round_trips() {
    let (Some(pt), Some(case), Some(mean)) = (
        fixture("golden/dsg_random_init_state_dict.pt"),
        fixture("golden/dsg_forward_case1_b1.npz"),
        fixture("zeggs/dsg_zeggs_mean_1141.npz"),
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out_pt = dir.path().join("out.npz");
    let (pt_s, case_s) = (pt.to_str().unwrap(), case.to_str().unwrap());
    let json =
        ok(&["denoise", "--checkpoint", pt_s, "--inputs", case_s, "-o", out_pt.to_str().unwrap(), "--json"]);
    let summary: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!(summary["variant"], "dsg");
    assert_eq!(summary["frames"], 88);
    let (shape, cond, null) = outputs(&out_pt);
    assert_eq!(shape, vec![1, 1141, 1, 88]);
    let (want_cond, want_null) = library(&pt, &case);
    // The CLI runs the pair as one batch of two, so the summation order differs slightly from batch 1.
    assert!(max_diff(&cond, &want_cond) < 1e-5 && max_diff(&null, &want_null) < 1e-5);
    assert!(max_diff(&cond, &null) > 1e-2, "masking seed and emotion must change x̂0");
    // The reference network on burn's CPU backend (the tests build it) gives the same x̂0.
    let out_flex = dir.path().join("flex.npz");
    let json = ok(&[
        "denoise",
        "--checkpoint",
        pt_s,
        "--inputs",
        case_s,
        "-o",
        out_flex.to_str().unwrap(),
        "--device",
        "flex",
        "--json",
    ]);
    assert!(json.contains("\"device\":\"flex\""), "{json}");
    let (_, cond_flex, null_flex) = outputs(&out_flex);
    assert!(max_diff(&cond, &cond_flex) < 1e-4 && max_diff(&null, &null_flex) < 1e-4);

    let folder = dir.path().join("ckpt");
    let json =
        ok(&["convert", pt_s, "-o", folder.to_str().unwrap(), "--stats", mean.to_str().unwrap(), "--json"]);
    let summary: serde_json::Value = serde_json::from_str(&json).unwrap();
    assert_eq!((summary["variant"].as_str(), summary["tensors"].as_u64()), (Some("dsg"), Some(115)));
    for file in ["model.safetensors", "config.toml", "stats.safetensors"] {
        assert!(folder.join(file).is_file(), "{file} missing");
    }
    let config = std::fs::read_to_string(folder.join("config.toml")).unwrap();
    assert!(config.contains("variant = \"dsg\"") && config.contains("\"Relaxed\""), "{config}");
    let out_folder = dir.path().join("out2.npz");
    ok(&[
        "denoise",
        "--checkpoint",
        folder.to_str().unwrap(),
        "--inputs",
        case_s,
        "-o",
        out_folder.to_str().unwrap(),
    ]);
    let (_, cond2, null2) = outputs(&out_folder);
    assert_eq!((cond2, null2), (cond, null), "the converted folder gives the same x̂0");
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn mismatched_variant_and_bad_inputs_fail_with_the_reason() {
    let (Some(pt), Some(case), Some(ohg_case)) = (
        fixture("golden/dsg_random_init_state_dict.pt"),
        fixture("golden/dsg_forward_case1_b1.npz"),
        fixture("golden/ohg_forward_case1_b1.npz"),
    ) else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("o.npz");
    let (pt_s, out_s) = (pt.to_str().unwrap(), out.to_str().unwrap());
    let r = ohgesture(&[
        "denoise",
        "--checkpoint",
        pt_s,
        "--variant",
        "ohgesture",
        "--inputs",
        case.to_str().unwrap(),
        "-o",
        out_s,
    ]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && err.contains("missing keys: text_linear_encoder"), "{err}");
    // OHGesture inputs carry text, which the DSG network does not take.
    let r =
        ohgesture(&["denoise", "--checkpoint", pt_s, "--inputs", ohg_case.to_str().unwrap(), "-o", out_s]);
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(!r.status.success() && err.contains("text") && err.contains("dsg"), "{err}");
    let on = |device: &str| {
        let args = [
            "denoise",
            "--checkpoint",
            pt_s,
            "--inputs",
            case.to_str().unwrap(),
            "-o",
            out_s,
            "--device",
            device,
        ];
        let r = ohgesture(&args);
        (r.status.success(), String::from_utf8_lossy(&r.stderr).into_owned())
    };
    // A build without the GPU network says how to get one.
    if cfg!(not(feature = "wgpu")) {
        let (done, err) = on("wgpu");
        assert!(!done && err.contains("--features wgpu"), "{err}");
    }
    let (done, err) = on("gpu");
    assert!(!done && err.contains("expected cpu, flex, wgpu or wgpu:N"), "{err}");
    assert!(!out.exists(), "no output on failure");
    let help = ok(&["denoise", "--help"]);
    assert!(help.contains("Example") && help.contains("out_uncond"), "{help}");
    assert!(ok(&["convert", "--help"]).contains("Example"));
}
