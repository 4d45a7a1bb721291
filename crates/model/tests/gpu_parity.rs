//! The `wgpu` network against the peers' PyTorch outputs (golden/MANIFEST.md §1–2, max |Δ| ≤ 1e-4) and
//! against the CPU network, on the first wgpu adapter (`CUBECL_WGPU_DEFAULT_DEVICE` picks another;
//! Mesa's lavapipe where there is no GPU). Runs with `cargo test -p model --features wgpu`.
#![cfg(feature = "wgpu")]

use burn_tensor::{Device, DeviceKind};
use fileio::fixture;
use model::gpu::GpuDenoiser;
use model::{Checkpoint, InputArrays, Workspace};

const TOL: f32 = 1e-4;

fn max_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

/// Every `(checkpoint, case, golden member, uncond)`: the GPU output against the golden and the CPU.
fn check(checkpoint: &str, cases: &[(&str, &str, bool)]) {
    let Some(path) = fixture(checkpoint) else { return };
    let cpu = Checkpoint::load(&path, None).unwrap().denoiser().unwrap();
    let gpu = GpuDenoiser::new(&cpu.weights, Device::wgpu(DeviceKind::DefaultDevice));
    for &(case_name, member, uncond) in cases {
        let Some(case_path) = fixture(case_name) else { return };
        let case = InputArrays::read_npz(&case_path).unwrap();
        let flags = vec![uncond; case.batch()];
        let got = gpu.forward(&case.inputs(), &flags).unwrap();
        let want = fileio::Npz::open(&case_path).unwrap().array::<f32>(member).unwrap().data;
        let mut on_cpu = vec![0.0; case.x.len()];
        cpu.forward(&case.inputs(), &flags, &mut Workspace::default(), &mut on_cpu).unwrap();
        let (golden, against_cpu) = (max_diff(&got, &want), max_diff(&got, &on_cpu));
        eprintln!("{case_name}:{member}: max |Δ| {golden:e} to PyTorch, {against_cpu:e} to the CPU network");
        assert!(golden <= TOL && against_cpu <= TOL, "{case_name}:{member}");
    }
}

#[test]
fn dsg_on_the_gpu_matches_pytorch() {
    check(
        "golden/dsg_random_init_state_dict.pt",
        &[
            ("golden/dsg_forward_case1_b1.npz", "out", false),
            ("golden/dsg_forward_case1_b1.npz", "out_uncond", true),
            ("golden/dsg_forward_case2_b2.npz", "out", false),
            ("golden/dsg_forward_case2_b2.npz", "out_uncond", true),
        ],
    );
}

#[test]
fn ohgesture_compat_on_the_gpu_matches_pytorch() {
    check(
        "golden/ohg_random_init.safetensors",
        &[
            ("golden/ohg_forward_case1_b1.npz", "out", false),
            ("golden/ohg_forward_case1_b1.npz", "out_uncond", true),
            ("golden/ohg_forward_case2_b2_batchmix.npz", "out_per_sample_b1", false),
        ],
    );
}
