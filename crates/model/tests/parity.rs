//! Parity of the forward pass with the peers' PyTorch outputs (golden/MANIFEST.md §1–2, max |Δ| ≤ 1e-4),
//! loading the golden weights directly and again after a round trip through a checkpoint folder.

use fileio::{fixture, Array};
use model::{Checkpoint, Denoiser, InputArrays, Variant, Workspace};
use std::path::Path;

const TOL: f32 = 1e-4;

/// A golden output member as C-order f32 (the peers' outputs are permuted tensors, saved Fortran-ordered).
fn golden(path: &Path, name: &str) -> Vec<f32> {
    fileio::Npz::open(path).unwrap().array::<f32>(name).unwrap().data
}

fn max_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

fn run(net: &Denoiser, case: &InputArrays, uncond: bool, ws: &mut Workspace) -> Vec<f32> {
    let mut out = vec![0.0; case.x.data.len()];
    net.forward(&case.inputs().unwrap(), &vec![uncond; case.batch()], ws, &mut out).unwrap();
    out
}

fn assert_close(name: &str, got: &[f32], want: &[f32]) {
    let d = max_diff(got, want);
    eprintln!("{name}: max |Δ| = {d:e}");
    assert!(d <= TOL, "{name}: max |Δ| = {d:e} > {TOL:e}");
    assert!(want.iter().any(|v| v.abs() > 0.1), "{name}: the golden is trivially small");
}

/// Checks `out` (and `out_uncond` where `uncond` names it) of every `(file, expected member)` pair.
fn check_cases(net: &Denoiser, cases: &[(&Path, &str, Option<&str>)]) {
    let mut ws = Workspace::default();
    for (path, out_name, uncond_name) in cases {
        let case = InputArrays::read_npz(path).unwrap();
        let label = format!("{}:{out_name}", path.display());
        assert_close(&label, &run(net, &case, false, &mut ws), &golden(path, out_name));
        if let Some(u) = uncond_name {
            let label = format!("{}:{u}", path.display());
            assert_close(&label, &run(net, &case, true, &mut ws), &golden(path, u));
        }
    }
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn dsg_forward_matches_pytorch_from_pt_and_after_convert() {
    let (Some(pt), Some(c1), Some(c2)) = (
        fixture("golden/dsg_random_init_state_dict.pt"),
        fixture("golden/dsg_forward_case1_b1.npz"),
        fixture("golden/dsg_forward_case2_b2.npz"),
    ) else {
        return;
    };
    let ckpt = Checkpoint::load(&pt, None).unwrap();
    assert_eq!(ckpt.config.variant, Variant::Dsg);
    let dir = tempfile::tempdir().unwrap();
    ckpt.save_folder(dir.path()).unwrap();
    let cases = [(c1.as_path(), "out", Some("out_uncond")), (c2.as_path(), "out", Some("out_uncond"))];
    check_cases(&ckpt.denoiser().unwrap(), &cases);
    let converted = Checkpoint::load(dir.path(), None).unwrap();
    assert_eq!(converted.config.variant, Variant::Dsg);
    check_cases(&converted.denoiser().unwrap(), &cases);
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn ohgesture_compat_matches_pytorch_per_sample_from_safetensors_and_after_convert() {
    let (Some(st), Some(c1), Some(c2)) = (
        fixture("golden/ohg_random_init.safetensors"),
        fixture("golden/ohg_forward_case1_b1.npz"),
        fixture("golden/ohg_forward_case2_b2_batchmix.npz"),
    ) else {
        return;
    };
    let ckpt = Checkpoint::load(&st, None).unwrap();
    assert_eq!(
        ckpt.config.variant,
        Variant::OhgestureCompat,
        "a bare OHGesture checkpoint is the compat variant"
    );
    let dir = tempfile::tempdir().unwrap();
    ckpt.save_folder(dir.path()).unwrap();
    // Batch 2 through the compat variant never mixes samples: it matches each sample run alone.
    let cases = [(c1.as_path(), "out", Some("out_uncond")), (c2.as_path(), "out_per_sample_b1", None)];
    check_cases(&ckpt.denoiser().unwrap(), &cases);
    let converted = Checkpoint::load(dir.path(), None).unwrap();
    assert_eq!(converted.config.variant, Variant::OhgestureCompat);
    check_cases(&converted.denoiser().unwrap(), &cases);
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn guidance_pair_as_one_batch_equals_two_passes() {
    let (Some(pt), Some(c1)) =
        (fixture("golden/dsg_random_init_state_dict.pt"), fixture("golden/dsg_forward_case1_b1.npz"))
    else {
        return;
    };
    let net = Checkpoint::load(&pt, None).unwrap().denoiser().unwrap();
    let one = InputArrays::read_npz(&c1).unwrap();
    let pair = one.doubled();
    let mut out = vec![0.0; pair.x.data.len()];
    net.forward(&pair.inputs().unwrap(), &[false, true], &mut Workspace::default(), &mut out).unwrap();
    let half = one.x.data.len();
    assert_close("pair:cond", &out[..half], &golden(&c1, "out"));
    assert_close("pair:uncond", &out[half..], &golden(&c1, "out_uncond"));
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn text_changes_the_output_of_text_variants() {
    let (Some(st), Some(c1)) =
        (fixture("golden/ohg_random_init.safetensors"), fixture("golden/ohg_forward_case1_b1.npz"))
    else {
        return;
    };
    let case = InputArrays::read_npz(&c1).unwrap();
    let text = case.text.as_ref().unwrap();
    let silent = InputArrays {
        text: Some(Array::new(text.shape.clone(), vec![0.0; text.data.len()])),
        ..case.clone()
    };
    let mut ws = Workspace::default();
    for variant in [Variant::OhgestureCompat, Variant::Ohgesture] {
        let net = Checkpoint::load(&st, Some(variant)).unwrap().denoiser().unwrap();
        let d = max_diff(&run(&net, &case, false, &mut ws), &run(&net, &silent, false, &mut ws));
        assert!(d > 1e-2, "{variant}: text changed the output by only {d:e}");
    }
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn attention_over_time_differs_from_per_token_and_reaches_the_past_only_through_time() {
    let (Some(st), Some(c1)) =
        (fixture("golden/ohg_random_init.safetensors"), fixture("golden/ohg_forward_case1_b1.npz"))
    else {
        return;
    };
    let case = InputArrays::read_npz(&c1).unwrap();
    // Perturb frame 60 of x_t: the per-token model changes frames 60..=76 only (PEERS.md §A.5), the
    // temporal one changes every frame.
    let mut poked = case.clone();
    for feat in 0..1141 {
        poked.x.data[feat * 88 + 60] += 1.0;
    }
    let mut ws = Workspace::default();
    let changed_frames = |variant: Variant, ws: &mut Workspace| -> Vec<usize> {
        let net = Checkpoint::load(&st, Some(variant)).unwrap().denoiser().unwrap();
        let (a, b) = (run(&net, &case, false, ws), run(&net, &poked, false, ws));
        (0..88).filter(|&f| (0..1141).any(|d| (a[d * 88 + f] - b[d * 88 + f]).abs() > 1e-6)).collect()
    };
    assert_eq!(changed_frames(Variant::OhgestureCompat, &mut ws), (60..=76).collect::<Vec<_>>());
    assert_eq!(changed_frames(Variant::Ohgesture, &mut ws), (0..88).collect::<Vec<_>>());
}
