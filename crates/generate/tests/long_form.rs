//! Long-form generation, guided and not, on networks of the published DSG size: one initialised here
//! (`Weights::init`, so these tests need no fixtures) and, with `OHGESTURE_FIXTURES`, the peers'
//! random-init weights (fixtures/golden) too.
use diffusion::Sampler;
use generate::{generate, parse_emotion, Conditions, Options, Unconditional};
use model::{ModelConfig, Variant, Weights};

fn networks() -> Vec<model::Denoiser> {
    let ours = Weights::init(ModelConfig::published(Variant::Dsg), 11);
    let mut nets = vec![model::Denoiser::new(ours)];
    if std::env::var_os("OHGESTURE_FIXTURES").is_some() {
        let path = fileio::fixture("golden/dsg_random_init_state_dict.pt").expect("the fixtures are set");
        nets.push(model::Checkpoint::load(&path, None).unwrap().denoiser().unwrap());
    }
    nets
}

/// Deterministic stand-in audio features `(frames, 1024)`: smooth curves, like interpolated WavLM.
fn audio(frames: usize) -> Vec<f32> {
    (0..frames * 1024).map(|i| ((i / 1024) as f32 * 0.11 + (i % 1024) as f32 * 0.7).sin() * 0.5).collect()
}

fn options(net: &model::Denoiser, guidance: f32, seed: u64) -> Options {
    let config = &net.weights.config;
    Options {
        sampler: Sampler::Ddim { eta: 0.0 },
        steps: 4,
        guidance,
        speech_guidance: 1.0,
        unconditional: Unconditional::Null,
        emotion: parse_emotion("happy", &config.emotions, 1.0).unwrap(),
        first_seed: vec![0.0; config.network.seed_frames * config.network.features],
        seed,
    }
}

fn run(net: &model::Denoiser, frames: usize, opts: &Options) -> Vec<f32> {
    let a = audio(frames);
    let cond = Conditions { frames, audio: &a, audio_dim: 1024, text: None };
    generate(net, &cond, opts, |_| {}).unwrap()
}

#[test]
fn any_length_gives_exactly_that_many_frames() {
    for net in networks() {
        any_length(&net);
    }
}

fn any_length(net: &model::Denoiser) {
    let opts = options(net, 1.0, 0);
    for frames in [10, 78, 80, 81] {
        let out = run(net, frames, &opts);
        assert_eq!(out.len(), frames * 1141, "{frames} frames");
        assert!(out.iter().all(|v| v.is_finite()));
    }
}

#[test]
fn seeds_repeat_and_differ_and_guidance_matters() {
    for net in networks() {
        seeds_and_guidance(&net);
    }
}

fn seeds_and_guidance(net: &model::Denoiser) {
    let frames = 40;
    let base = run(net, frames, &options(net, 1.0, 7));
    assert_eq!(base, run(net, frames, &options(net, 1.0, 7)), "one seed repeats");
    assert_ne!(base, run(net, frames, &options(net, 1.0, 8)), "two seeds differ");
    let guided = run(net, frames, &options(net, 2.5, 7));
    let change = base.iter().zip(&guided).map(|(a, b)| (a - b).abs()).fold(0.0, f32::max);
    assert!(change > 1e-3, "guidance 2.5 changed the output by only {change}");
    let mut to_sad = options(net, 2.5, 7);
    to_sad.unconditional =
        Unconditional::Emotion(parse_emotion("sad", &net.weights.config.emotions, 1.0).unwrap());
    assert_ne!(guided, run(net, frames, &to_sad), "emotion interpolation is not the null condition");
}

#[test]
fn speech_guidance_needs_a_network_that_learnt_the_null_speech() {
    let mut net = networks().swap_remove(0);
    let frames = 40;
    let a = audio(frames);
    let cond = Conditions { frames, audio: &a, audio_dim: 1024, text: None };
    let mut opts = options(&net, 3.0, 7);
    opts.speech_guidance = 2.0;
    let err = generate(&net, &cond, &opts, |_| {}).unwrap_err().to_string();
    assert!(err.contains("speech_guidance") && err.contains("speech_mask_prob"), "{err}");
    net.weights.config.speech_mask_prob = 0.1;
    let paper = run(&net, frames, &options(&net, 3.0, 7));
    let (speech, joint) =
        (run(&net, frames, &opts), run(&net, frames, &Options { speech_guidance: 3.0, ..opts.clone() }));
    assert!(speech.iter().all(|v| v.is_finite()) && speech != paper && speech != joint && joint != paper);
    opts.unconditional =
        Unconditional::Emotion(parse_emotion("sad", &net.weights.config.emotions, 1.0).unwrap());
    let err = generate(&net, &cond, &opts, |_| {}).unwrap_err().to_string();
    assert!(err.contains("speech_guidance") && err.contains("interpolation"), "{err}");
}

#[test]
fn joins_are_no_rougher_than_the_inside_of_a_window() {
    for net in networks() {
        smooth_joins(&net);
    }
}

fn smooth_joins(net: &model::Denoiser) {
    let frames = 230; // three windows: joins at timeline frames 72..80 and 152..160
    let out = run(net, frames, &options(net, 1.0, 3));
    let step = |f: usize| -> f32 {
        let (a, b) = (&out[f * 1141..(f + 1) * 1141], &out[(f + 1) * 1141..(f + 2) * 1141]);
        a.iter().zip(b).map(|(x, y)| (x - y).powi(2)).sum::<f32>().sqrt()
    };
    let in_join = |f: usize| (71..80).contains(&f) || (151..160).contains(&f);
    let join_max = (0..frames - 1).filter(|&f| in_join(f)).map(step).fold(0.0, f32::max);
    let inside_max = (0..frames - 1).filter(|&f| !in_join(f)).map(step).fold(0.0, f32::max);
    assert!(join_max <= inside_max, "largest change at a join {join_max} > inside a window {inside_max}");
}
