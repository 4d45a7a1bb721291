//! The corpus files, read back the way the evaluation reads real data, keep the known relation:
//! stressed syllables are audio onsets, and the motion's beats follow its own speech better than the
//! same speech moved by 1.3 s.
//!
//! By default a small corpus is generated; `OHGESTURE_CORPUS_DIR=<folder>` checks an existing one
//! instead (e.g. the default corpus of `ohgesture corpus`) and prints its figures.

use eval::beat::{beat_consistency, BeatParams, ZEGGS_UPPER_BODY};
use eval::take::{onset_times_s, read_speech, Take};
use std::path::{Path, PathBuf};

const SHIFT_S: f64 = 1.3;
/// Two onset hops (512 samples at 16 kHz).
const ONSET_TOLERANCE_S: f64 = 0.064;

struct Figures {
    takes: usize,
    bc_own: f64,
    bc_shifted: f64,
    recall: f64,
}

fn evaluate(dir: &Path) -> Figures {
    let manifest: serde_json::Value =
        serde_json::from_slice(&std::fs::read(dir.join("corpus.json")).unwrap()).unwrap();
    let takes = manifest["takes"].as_array().unwrap();
    let (mut own, mut shifted, mut hits, mut stresses) = (0.0, 0.0, 0, 0);
    for take in takes {
        let stem = take["name"].as_str().unwrap();
        let motion = Take::read_bvh(&dir.join(format!("{stem}.bvh"))).unwrap();
        let upper = motion.select(&ZEGGS_UPPER_BODY).unwrap();
        let samples = read_speech(&dir.join(format!("{stem}.wav"))).unwrap();
        let onsets = onset_times_s(&samples, 0..samples.len()).unwrap();
        let duration_s = take["duration_s"].as_f64().unwrap();
        let moved: Vec<f64> = onsets.iter().map(|o| (o + SHIFT_S) % duration_s).collect();
        let bc = |o: &[f64]| {
            beat_consistency(&upper, 0..upper.frames, o, None, &BeatParams::default()).unwrap().score
        };
        own += bc(&onsets);
        shifted += bc(&moved);
        for s in take["stresses_s"].as_array().unwrap().iter().map(|s| s.as_f64().unwrap()) {
            stresses += 1;
            hits += usize::from(onsets.iter().any(|o| (o - s).abs() <= ONSET_TOLERANCE_S));
        }
    }
    let n = takes.len() as f64;
    Figures {
        takes: takes.len(),
        bc_own: own / n,
        bc_shifted: shifted / n,
        recall: hits as f64 / stresses as f64,
    }
}

#[test]
fn corpus_files_keep_the_speech_to_gesture_relation() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = match std::env::var_os("OHGESTURE_CORPUS_DIR") {
        Some(d) => PathBuf::from(d),
        None => {
            let config = corpus::CorpusConfig {
                seed: 5,
                takes_per_emotion: 1,
                take_seconds: 20.0,
                vector_dim: 4,
                ..Default::default()
            };
            corpus::write(&config, tmp.path(), &indicatif::ProgressBar::hidden()).unwrap();
            tmp.path().to_path_buf()
        }
    };
    let f = evaluate(&dir);
    eprintln!(
        "{} takes: BC own {:.3}, shifted by {SHIFT_S} s {:.3} (gain {:.3}); stressed-syllable onset recall {:.3}",
        f.takes,
        f.bc_own,
        f.bc_shifted,
        f.bc_own - f.bc_shifted,
        f.recall
    );
    assert!(f.bc_own - f.bc_shifted >= 0.1, "BC gain {:.3}", f.bc_own - f.bc_shifted);
    assert!(f.recall >= 0.8, "onset recall {:.3}", f.recall);
}

/// The evaluation's own emotion classifier (PCA of upper-body windows + Gaussian naive Bayes), fitted
/// on two takes per emotion, recognises a third, unseen take of each emotion from its motion alone.
#[test]
fn the_evaluation_classifier_tells_the_six_emotions_apart() {
    use eval::extractor::Extractor;
    use eval::windows::WindowSpec;
    let upper = |e: corpus::Emotion, index: u64| {
        let take = corpus::generate(e, 11, index, 10.0).unwrap();
        Take::from_bvh(&take.motion).unwrap().select(&ZEGGS_UPPER_BODY).unwrap()
    };
    let (mut train, mut labels) = (Vec::new(), Vec::new());
    for e in corpus::Emotion::TAKE_ORDER {
        for index in 0..2 {
            train.push(upper(e, index));
            labels.push(Some(e.name().to_string()));
        }
    }
    let joints = ZEGGS_UPPER_BODY.iter().map(|s| s.to_string()).collect();
    let refs: Vec<_> = train.iter().collect();
    let ex = Extractor::train(&refs, &labels, joints, WindowSpec::GENEA_30, 16).unwrap();
    let classifier = ex.classifier.as_ref().unwrap();
    let (mut hits, mut windows) = (0, 0);
    for e in corpus::Emotion::TAKE_ORDER {
        let z = ex.encode(&upper(e, 2)).unwrap();
        let right = z.chunks_exact(ex.latent()).filter(|z| classifier.predict(z) == e.name()).count();
        eprintln!("{e:?}: {right} of {} windows", z.len() / ex.latent());
        hits += right;
        windows += z.len() / ex.latent();
    }
    let accuracy = hits as f64 / windows as f64;
    eprintln!("emotion accuracy on unseen takes: {accuracy:.3} over {windows} windows");
    assert!(accuracy >= 0.9, "accuracy {accuracy:.3}");
}
