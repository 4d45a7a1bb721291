//! End-to-end runs of `train` on tiny in-memory datasets: overfitting, exact resume and stop, the run
//! folder as a checkpoint, configuration and dimension errors, non-finite losses, `init` from the golden
//! checkpoint.

mod common;

use common::{config, tiny, windows};
use model::checkpoint::MODEL_FILE;
use model::{Checkpoint, Denoiser, Inputs, Variant, View, Workspace};
use std::path::Path;
use std::sync::atomic::{AtomicBool, Ordering};
use train::run_dir::{self, OPTIMIZER_FILE};
use train::{train, InMemoryWindows, Progress, TrainConfig, TrainOptions, WindowDims, WindowSource};

fn options(stop: &AtomicBool) -> TrainOptions<'_> {
    TrainOptions {
        resume: false,
        init: None,
        stats: None,
        stop,
        deadline: None,
        devices: &[model::DeviceSpec::Cpu],
    }
}

fn run(
    data: &dyn WindowSource,
    valid: Option<&dyn WindowSource>,
    c: &TrainConfig,
    dir: &Path,
    opts: TrainOptions<'_>,
) -> train::Summary {
    train(data, valid, c, dir, opts, &mut |_| {}).unwrap()
}

#[test]
fn overfitting_four_windows_drops_the_loss_tenfold() {
    let mut c = config(Variant::Ohgesture, 400);
    c.model.network.latent = 32;
    c.model.network.ff = 64;
    c.cond_mask_prob = 0.0;
    c.checkpoint_every = 1000;
    let data = windows(&c.model, 4);
    let dir = tempfile::tempdir().unwrap();
    let mut losses = Vec::new();
    let stop = AtomicBool::new(false);
    train(&data, None, &c, dir.path(), options(&stop), &mut |p: &Progress| losses.push(p.loss)).unwrap();
    let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
    let (first, last) = (mean(&losses[..10]), mean(&losses[losses.len() - 20..]));
    eprintln!("loss: first 10 steps {first:.4}, last 20 steps {last:.4}");
    assert!(first > 10.0 * last, "loss fell only from {first} to {last}");
}

/// Every bit of the weights and optimiser state of a run's latest checkpoint, and its logged losses.
/// (Compared as values: the files' JSON headers put their metadata in hash-map order.)
type Fingerprint = (Vec<(String, Vec<u32>)>, Vec<(String, Vec<u32>)>, Vec<(u64, f64, Option<f64>)>);

fn fingerprint(dir: &Path) -> Fingerprint {
    let bits = |file: &str| -> Vec<(String, Vec<u32>)> {
        let map = model::checkpoint::read_safetensors(&dir.join(file)).unwrap();
        map.into_iter().map(|(k, t)| (k, t.data.iter().map(|v| v.to_bits()).collect())).collect()
    };
    let log = train::log::read(&dir.join(train::run_dir::LOG_FILE)).unwrap();
    (
        bits(MODEL_FILE),
        bits(OPTIMIZER_FILE),
        log.into_iter().map(|e| (e.step, e.loss, e.valid_loss)).collect(),
    )
}

fn assert_same(a: &Path, b: &Path, what: &str) {
    let (fa, fb) = (fingerprint(a), fingerprint(b));
    assert!(fa.0 == fb.0, "{what} changed the weights");
    assert!(fa.1 == fb.1, "{what} changed the optimiser state");
    assert_eq!(fa.2, fb.2, "{what} changed the logged losses");
}

#[test]
fn two_n_steps_equal_n_steps_resume_n_steps_bit_for_bit() {
    for variant in [Variant::Dsg, Variant::Ohgesture] {
        let c = config(variant, 10);
        let (data, valid) = (windows(&c.model, 9), windows(&c.model, 3));
        let stop = AtomicBool::new(false);
        let straight = tempfile::tempdir().unwrap();
        let s = run(&data, Some(&valid), &c, straight.path(), options(&stop));
        assert_eq!((s.first_step, s.step, s.stopped), (0, 10, false));
        // N steps, then resume to 2N.
        let split = tempfile::tempdir().unwrap();
        run(&data, Some(&valid), &TrainConfig { steps: 5, ..c.clone() }, split.path(), options(&stop));
        let resumed =
            run(&data, Some(&valid), &c, split.path(), TrainOptions { resume: true, ..options(&stop) });
        assert_eq!((resumed.first_step, resumed.step), (5, 10));
        assert_same(straight.path(), split.path(), &format!("{variant}: resume"));
        // Stopped by the flag at step 7 (a checkpoint there), then resumed.
        let stopped = tempfile::tempdir().unwrap();
        let flag = AtomicBool::new(false);
        let summary = train(&data, Some(&valid), &c, stopped.path(), options(&flag), &mut |p: &Progress| {
            if p.step == 7 {
                flag.store(true, Ordering::SeqCst)
            }
        })
        .unwrap();
        assert!(summary.stopped && summary.step == 7, "{summary:?}");
        assert!(run_dir::step_dir(stopped.path(), 7).is_dir());
        run(&data, Some(&valid), &c, stopped.path(), TrainOptions { resume: true, ..options(&stop) });
        assert_same(straight.path(), stopped.path(), &format!("{variant}: stop + resume"));
        // keep_last = 2: checkpoints 8 and 10 remain of 0, 4, 8, 10.
        let kept: Vec<u64> =
            run_dir::checkpoints(straight.path()).unwrap().into_iter().map(|(s, _)| s).collect();
        assert_eq!(kept, vec![8, 10]);
        assert!(straight.path().join(train::run_dir::PLOT_FILE).is_file());
    }
}

/// The warm-up and the cosine decay are what each step trains with: logged per step, followed by a
/// resumed run bit for bit, and different weights from the constant rate.
#[test]
fn a_scheduled_rate_trains_logs_and_resumes() {
    let constant = config(Variant::Ohgesture, 10);
    let c = TrainConfig { warmup_steps: 3, decay_steps: 8, lr_final: 1e-4, ..constant.clone() };
    let (data, stop) = (windows(&c.model, 9), AtomicBool::new(false));
    let straight = tempfile::tempdir().unwrap();
    run(&data, None, &c, straight.path(), options(&stop));
    let log = train::log::read(&straight.path().join(train::run_dir::LOG_FILE)).unwrap();
    let rates: Vec<f64> = log.iter().map(|e| e.lr).collect();
    // (Through JSON, which may move the last bit.)
    assert!((0..10).all(|s| (rates[s] - c.lr_at(s as u64)).abs() < 1e-15), "{rates:?}");
    assert!(
        rates[0] < rates[1] && rates[1] < rates[2] && rates[3] > rates[4] && rates[7] > rates[8],
        "{rates:?}"
    );
    assert!((rates[2] - c.lr).abs() < 1e-15 && (rates[9] - 1e-4).abs() < 1e-15, "{rates:?}");
    let split = tempfile::tempdir().unwrap();
    run(&data, None, &TrainConfig { steps: 6, ..c.clone() }, split.path(), options(&stop));
    run(&data, None, &c, split.path(), TrainOptions { resume: true, ..options(&stop) });
    assert_same(straight.path(), split.path(), "resuming a scheduled run");
    let flat = tempfile::tempdir().unwrap();
    run(&data, None, &constant, flat.path(), options(&stop));
    assert!(fingerprint(flat.path()).0 != fingerprint(straight.path()).0, "the schedule changed nothing");
}

#[test]
fn a_passed_deadline_saves_and_stops_like_the_stop_flag() {
    let c = config(Variant::Dsg, 5);
    let data = windows(&c.model, 4);
    let dir = tempfile::tempdir().unwrap();
    let stop = AtomicBool::new(false);
    let past = Some(std::time::Instant::now());
    let summary = run(&data, None, &c, dir.path(), TrainOptions { deadline: past, ..options(&stop) });
    assert!(summary.stopped && summary.step == 0, "{summary:?}");
    assert!(Checkpoint::load(dir.path(), None).is_ok(), "the step-0 checkpoint is saved");
    let later = Some(std::time::Instant::now() + std::time::Duration::from_secs(3600));
    let summary =
        run(&data, None, &c, dir.path(), TrainOptions { resume: true, deadline: later, ..options(&stop) });
    assert!(!summary.stopped && summary.step == 5, "{summary:?}");
}

#[test]
fn a_run_folder_is_a_checkpoint_that_runs() {
    let c = config(Variant::OhgestureCompat, 3);
    let data = windows(&c.model, 4);
    let dir = tempfile::tempdir().unwrap();
    let stop = AtomicBool::new(false);
    run(&data, None, &c, dir.path(), options(&stop));
    let net: Denoiser = Checkpoint::load(dir.path(), None).unwrap().denoiser().unwrap();
    assert_eq!(net.weights.config, c.model);
    let n = &c.model.network;
    let x = vec![0.1; n.features * n.frames];
    let seed = vec![0.0; n.features * n.seed_frames];
    let audio = vec![0.2; n.frames * c.model.audio.dim];
    let text = vec![0.3; n.frames * c.model.text.dim];
    let style = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0];
    let (f, m) = (n.frames, &c.model);
    let inp = Inputs {
        x: View::new("x", &x, [1, n.features, 1, f]).unwrap(),
        t: View::new("t", &[10], [1]).unwrap(),
        seed: View::new("seed", &seed, [1, n.features, 1, n.seed_frames]).unwrap(),
        style: View::new("style", &style, [1, style.len()]).unwrap(),
        audio: View::new("audio", &audio, [1, f, m.audio.dim]).unwrap(),
        text: Some(View::new("text", &text, [1, f, m.text.dim]).unwrap()),
        mask_local: None,
    };
    let mut out = vec![0.0; x.len()];
    net.forward(&inp, &[false], &mut Workspace::default(), &mut out).unwrap();
    assert!(out.iter().all(|v| v.is_finite()) && out.iter().any(|v| *v != 0.0));
    // Not resuming into an existing run is refused; resuming an empty folder is an error too.
    let err = train(&data, None, &c, dir.path(), options(&stop), &mut |_| {}).unwrap_err().to_string();
    assert!(err.contains("already holds a training run"), "{err}");
    let other = TrainConfig { lr: 1e-4, seed: 9, ..c.clone() };
    let err =
        train(&data, None, &other, dir.path(), TrainOptions { resume: true, ..options(&stop) }, &mut |_| {});
    let err = err.unwrap_err().to_string();
    assert!(err.contains("train.toml") && err.contains("lr, seed"), "{err}");
    let empty = tempfile::tempdir().unwrap();
    let err =
        train(&data, None, &c, empty.path(), TrainOptions { resume: true, ..options(&stop) }, &mut |_| {})
            .unwrap_err();
    assert!(err.to_string().contains("no checkpoint"), "{err}");
}

#[test]
fn bad_configuration_and_mismatched_data_are_named() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("train.toml");
    std::fs::write(&path, "lr = 1e-4\nbatchsize = 8\n").unwrap();
    let err = TrainConfig::read(&path).unwrap_err().to_string();
    assert!(err.contains("train.toml") && err.contains("batchsize"), "{err}");
    std::fs::write(&path, "lr = -1.0\n").unwrap();
    assert!(TrainConfig::read(&path).unwrap_err().to_string().contains("lr: -1"));
    let c = config(Variant::Dsg, 2);
    let mut other = c.model.clone();
    other.audio.dim = 7;
    let stop = AtomicBool::new(false);
    let err = train(&windows(&other, 4), None, &c, dir.path(), options(&stop), &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(err.contains("audio_dim is 7") && err.contains("audio.dim is 10"), "{err}");
    let err = train(&windows(&c.model, 3), None, &c, dir.path(), options(&stop), &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(err.contains("3 training windows") && err.contains("batch of 4"), "{err}");
}

/// A source whose windows carry an emotion label the model does not have.
struct Relabelled(InMemoryWindows);

impl WindowSource for Relabelled {
    fn dims(&self) -> WindowDims {
        self.0.dims()
    }
    fn len(&self) -> usize {
        self.0.len()
    }
    fn window(&self, i: usize) -> train::WindowRef<'_> {
        train::WindowRef { emotion: 7, ..self.0.window(i) }
    }
}

#[test]
fn a_window_that_does_not_fit_is_an_error_naming_it() {
    let c = config(Variant::Ohgesture, 2);
    let dir = tempfile::tempdir().unwrap();
    let stop = AtomicBool::new(false);
    let data = Relabelled(windows(&c.model, 4));
    let err = train(&data, None, &c, dir.path(), options(&stop), &mut |_| {}).unwrap_err().to_string();
    assert!(
        err.contains("emotion 7 is not below the model's 6 emotions") && err.contains("window "),
        "{err}"
    );
}

#[test]
fn a_non_finite_loss_stops_and_keeps_the_last_checkpoint() {
    let c = TrainConfig { checkpoint_every: 1, ..config(Variant::Dsg, 6) };
    let n = &c.model.network;
    let mut data = windows(&c.model, 4);
    let mut bad = vec![0.0; n.frames * n.features];
    bad[5] = f32::NAN;
    data.push(&bad, &vec![0.0; n.frames * c.model.audio.dim], None, 0).unwrap();
    let dir = tempfile::tempdir().unwrap();
    let stop = AtomicBool::new(false);
    let err = train(&data, None, &c, dir.path(), options(&stop), &mut |_| {}).unwrap_err();
    let message = err.to_string();
    assert!(matches!(err, train::Error::NonFinite { .. }) && message.contains("step "), "{message}");
    let kept = run_dir::checkpoints(dir.path()).unwrap();
    let last = kept.last().unwrap().0;
    assert!(message.contains(&format!("step {}:", last + 1)), "{message} with checkpoints {kept:?}");
    Checkpoint::load(dir.path(), None).unwrap().denoiser().unwrap();
}

#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn init_from_the_golden_checkpoint_checks_dimensions_and_trains() {
    let Some(pt) = fileio::fixture("golden/dsg_random_init_state_dict.pt") else { return };
    let init = Checkpoint::load(&pt, None).unwrap();
    let stop = AtomicBool::new(false);
    let c = TrainConfig { batch: 1, steps: 1, ..TrainConfig::default() };
    let dir = tempfile::tempdir().unwrap();
    // A dataset with the tiny dimensions is refused, naming both numbers.
    let opts = TrainOptions { init: Some(init.clone()), ..options(&stop) };
    let err = train(&windows(&tiny(Variant::Dsg), 2), None, &c, dir.path(), opts, &mut |_| {})
        .unwrap_err()
        .to_string();
    assert!(err.contains("frames is 22") && err.contains("network.frames is 88"), "{err}");
    let data = windows(&init.config, 1);
    let opts = TrainOptions { init: Some(init.clone()), ..options(&stop) };
    let summary = train(&data, None, &c, dir.path(), opts, &mut |_| {}).unwrap();
    assert_eq!((summary.step, summary.model.variant), (1, Variant::Dsg));
    let trained = Checkpoint::load(dir.path(), None).unwrap();
    assert_eq!(trained.config.variant, Variant::Dsg);
    let (a, b) =
        (&trained.tensors["output_process.poseFinal.bias"], &init.tensors["output_process.poseFinal.bias"]);
    assert_ne!(a, b, "one step moved the weights");
    let moved = a.data.iter().zip(&b.data).map(|(x, y)| (x - y).abs()).fold(0.0, f32::max);
    assert!(moved < 1e-4, "one AdamW step moves a weight by at most about lr: {moved}");
}
