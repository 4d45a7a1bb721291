//! The burn network (the reference definition) against the peers' PyTorch outputs (golden/MANIFEST.md
//! §1–2, max |Δ| ≤ 1e-4) and the hand-written CPU network against it, every variant, batch 1 and 2,
//! conditioned and not. Runs on flex (`--features burn`) and, in a build with `--features wgpu`, on the
//! default wgpu adapter too (Mesa's lavapipe where there is no GPU; skipped, saying why, where none
//! opens).
#![cfg(feature = "burn")]

use fileio::{fixture, Array};
use model::net::{self, Net};
use model::{Checkpoint, Denoiser, DeviceSpec, InputArrays, ModelConfig, Variant, Weights, Workspace};

const TOL: f32 = 1e-4;

fn max_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    a.iter().zip(b).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max)
}

/// The burn devices this build can test on.
fn devices() -> Vec<DeviceSpec> {
    let mut devices = vec![DeviceSpec::Flex];
    if cfg!(feature = "wgpu") {
        match net::open(DeviceSpec::Wgpu(None)) {
            Ok(_) => devices.push(DeviceSpec::Wgpu(None)),
            Err(e) => eprintln!("skipping wgpu: {e}"),
        }
    }
    devices
}

fn cpu_forward(cpu: &Denoiser, case: &InputArrays, uncond: &[bool]) -> Vec<f32> {
    let mut out = vec![0.0; case.x.data.len()];
    cpu.forward(&case.inputs().unwrap(), uncond, &mut Workspace::default(), &mut out).unwrap();
    out
}

/// Every `(case, golden member, uncond)`: burn against the golden, the CPU network against burn.
fn check(checkpoint: &str, cases: &[(&str, &str, bool)]) {
    let Some(path) = fixture(checkpoint) else { return };
    let cpu = Checkpoint::load(&path, None).unwrap().denoiser().unwrap();
    for spec in devices() {
        let burn = Net::new(&cpu.weights, &net::open(spec).unwrap());
        for &(case_name, member, uncond) in cases {
            let Some(case_path) = fixture(case_name) else { return };
            let case = InputArrays::read_npz(&case_path).unwrap();
            let flags = vec![uncond; case.batch()];
            let got = burn.infer(&case.inputs().unwrap(), &flags).unwrap();
            let want = fileio::Npz::open(&case_path).unwrap().array::<f32>(member).unwrap().data;
            let (golden, cpu_to_burn) =
                (max_diff(&got, &want), max_diff(&cpu_forward(&cpu, &case, &flags), &got));
            eprintln!("{spec} {case_name}:{member}: max |Δ| {golden:e} to PyTorch; the CPU network {cpu_to_burn:e} from it");
            assert!(golden <= TOL && cpu_to_burn <= TOL, "{spec} {case_name}:{member}");
        }
    }
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn dsg_matches_pytorch() {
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
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn ohgesture_compat_matches_pytorch() {
    check(
        "golden/ohg_random_init.safetensors",
        &[
            ("golden/ohg_forward_case1_b1.npz", "out", false),
            ("golden/ohg_forward_case1_b1.npz", "out_uncond", true),
            ("golden/ohg_forward_case2_b2_batchmix.npz", "out_per_sample_b1", false),
        ],
    );
}

/// The paper's variant has no PyTorch golden (the peers' code cannot run it): the CPU network against
/// the burn one on its published shapes, at 88 frames, a batch of two with a key mask.
#[test]
fn ohgesture_cpu_matches_the_reference() {
    let mut config = ModelConfig::published(Variant::Ohgesture);
    config.network.layers = 2;
    let weights = Weights::init(config.clone(), 5);
    let cpu = Denoiser::new(weights.clone());
    let case = random_inputs(&config, 2);
    for spec in devices() {
        let burn = Net::new(&weights, &net::open(spec).unwrap());
        for uncond in [[false, true], [true, false]] {
            let got = burn.infer(&case.inputs().unwrap(), &uncond).unwrap();
            let diff = max_diff(&cpu_forward(&cpu, &case, &uncond), &got);
            eprintln!("{spec} ohgesture {uncond:?}: the CPU network {diff:e} from it");
            assert!(diff <= TOL, "{spec}: {diff}");
        }
    }
}

/// Pseudo-random inputs of `batch` samples at the configuration's frames, one key masked in three.
fn random_inputs(c: &ModelConfig, batch: usize) -> InputArrays {
    let n = &c.network;
    let f = n.frames;
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut values = |len: usize| -> Vec<f32> {
        (0..len)
            .map(|_| {
                state = state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
                ((state >> 40) as f32 / (1u64 << 24) as f32 - 0.5) * 2.0
            })
            .collect()
    };
    let mut style = vec![0.0; batch * c.styles()];
    for s in 0..batch {
        style[s * c.styles() + s % c.styles()] = 1.0;
    }
    InputArrays {
        x: Array::new(vec![batch, n.features, 1, f], values(batch * n.features * f)),
        t: Array::new(vec![batch], (0..batch as i64).map(|s| 17 + 400 * s).collect()),
        seed: Array::new(
            vec![batch, n.features, 1, n.seed_frames],
            values(batch * n.features * n.seed_frames),
        ),
        style: Array::new(vec![batch, c.styles()], style),
        audio: Array::new(vec![batch, f, c.audio.dim], values(batch * f * c.audio.dim)),
        text: Some(Array::new(vec![batch, f, c.text.dim], values(batch * f * c.text.dim))),
        mask_local: Some(Array::new(vec![batch, f], (0..batch * f).map(|i| i % 3 != 1).collect())),
    }
}

#[test]
fn weights_survive_the_round_trip_through_burn() {
    for variant in [Variant::Dsg, Variant::Ohgesture, Variant::OhgestureCompat] {
        let mut config = ModelConfig::published(variant);
        config.network.layers = 1;
        let weights = Weights::init(config, 2);
        let back = Net::new(&weights, &net::open(DeviceSpec::Flex).unwrap()).weights();
        assert!(weights.to_tensors() == back.to_tensors(), "{variant}");
    }
}
