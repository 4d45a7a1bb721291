use super::*;
use crate::autoencoder::TrainOptions;

/// One joint moving along x with the given amplitude (a sine) at 30 fps.
fn wave(amplitude: f64, frames: usize, phase: f64) -> Positions {
    let xyz =
        (0..frames).flat_map(|t| [amplitude * (t as f64 * 0.3 + phase).sin(), 0.1 * t as f64, 1.0]).collect();
    Positions::new(frames, 1, 30.0, xyz).unwrap()
}

fn labels() -> [Option<String>; 2] {
    [Some("Sad".to_string()), Some("Angry".to_string())]
}

fn assert_same_features(a: &Extractor, b: &Extractor, p: &Positions) {
    let (za, zb) = (a.encode(p).unwrap(), b.encode(p).unwrap());
    assert!(!za.is_empty());
    assert_eq!(za, zb, "the checkpoint round trip changed the features");
}

#[test]
fn pca_train_encode_classify_and_round_trip() {
    let (calm, big) = (wave(1.0, 200, 0.0), wave(5.0, 200, 1.0));
    let spec = WindowSpec { frames: 10, stride: 5 };
    let ex = Extractor::train(&[&calm, &big], &labels(), vec!["Hand".into()], spec, 4).unwrap();
    assert_eq!((ex.latent(), ex.kind()), (4, ExtractorKind::Pca));
    let Embedding::Pca(pca) = &ex.embedding else { panic!("PCA expected") };
    assert!(pca.explained_variance.windows(2).all(|w| w[0] >= w[1]));
    let z = ex.encode(&wave(5.0, 60, 2.0)).unwrap();
    let c = ex.classifier.as_ref().unwrap();
    assert_eq!(c.kind(), ClassifierKind::Softmax);
    assert!(z.chunks_exact(4).all(|w| c.predict(w) == "Angry"));

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("x.safetensors");
    ex.save(&path).unwrap();
    let back = Extractor::load(&path).unwrap();
    assert_eq!(back, ex);
    assert_same_features(&back, &ex, &calm);
}

#[test]
fn autoencoder_and_naive_bayes_round_trip() {
    let (calm, big) = (wave(1.0, 120, 0.0), wave(5.0, 120, 1.0));
    let config = ExtractorConfig {
        kind: ExtractorKind::Autoencoder,
        window: WindowSpec { frames: 12, stride: 6 },
        latent: 3,
        classifier: ClassifierKind::NaiveBayes,
        training: TrainOptions { epochs: 4, batch: 8, lr: 2e-3, ..TrainOptions::default() },
    };
    let mut epochs = Vec::new();
    let ex = Extractor::train_with(&[&calm, &big], &labels(), vec!["Hand".into()], &config, &mut |e, l| {
        epochs.push((e, l))
    })
    .unwrap();
    assert_eq!((ex.latent(), ex.kind()), (3, ExtractorKind::Autoencoder));
    assert_eq!(epochs.len(), 4);
    assert_eq!(ex.training_loss, epochs.iter().map(|e| e.1).collect::<Vec<_>>());
    assert_eq!(ex.classifier.as_ref().unwrap().kind(), ClassifierKind::NaiveBayes);
    assert_eq!(ex.encode(&calm).unwrap().len(), 19 * 3);

    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("ae.safetensors");
    ex.save(&path).unwrap();
    let back = Extractor::load(&path).unwrap();
    assert_eq!(back, ex);
    assert_same_features(&back, &ex, &big);
}

/// The checkpoint at `path` rewritten without tensor `drop` (and with `edit` applied to the header).
fn rewrite(path: &Path, drop: &str, edit: &dyn Fn(String) -> String) -> Vec<u8> {
    let bytes = std::fs::read(path).unwrap();
    let (_, meta) = safetensors::SafeTensors::read_metadata(&bytes).unwrap();
    let mut meta = meta.metadata().clone().unwrap();
    let header = meta.remove("ohgesture.extractor").unwrap();
    meta.insert("ohgesture.extractor".into(), edit(header));
    let file = safetensors::SafeTensors::deserialize(&bytes).unwrap();
    let kept: Vec<_> = file.tensors().into_iter().filter(|(n, _)| n != drop).collect();
    safetensors::serialize(kept, Some(meta)).unwrap()
}

#[test]
fn bad_checkpoints_name_the_file_and_field() {
    let p = wave(1.0, 40, 0.0);
    let ex = Extractor::train(&[&p], &[None], vec!["Hand".into()], WindowSpec { frames: 10, stride: 5 }, 2)
        .unwrap();
    let dir = tempfile::tempdir().unwrap();
    let good = dir.path().join("good.safetensors");
    ex.save(&good).unwrap();
    let bad = dir.path().join("bad.safetensors");
    let error_of = |bytes: &[u8]| {
        std::fs::write(&bad, bytes).unwrap();
        let e = Extractor::load(&bad).unwrap_err().to_string();
        assert!(e.contains("bad.safetensors"), "{e}");
        e
    };
    assert!(error_of(b"{}").contains("not a safetensors checkpoint"));
    let e = error_of(&rewrite(&good, "normaliser.std", &|h| h));
    assert!(e.contains("normaliser.std"), "{e}");
    let e = error_of(&rewrite(&good, "", &|h| h.replace("\"latent\":2", "\"latent\":3")));
    assert!(e.contains("pca.components") && e.contains("[3, 30]"), "{e}");
    let e = error_of(&rewrite(&good, "", &|h| h.replace("-v2", "-v9")));
    assert!(e.contains("format"), "{e}");
    assert!(Extractor::load(&dir.path().join("missing.safetensors"))
        .unwrap_err()
        .to_string()
        .contains("missing"));
}

#[test]
fn bad_sizes_are_errors() {
    let p = wave(1.0, 20, 0.0);
    let spec = WindowSpec { frames: 10, stride: 5 };
    assert!(Extractor::train(&[&p], &[None], vec!["Hand".into()], spec, 31).is_err());
    assert!(Extractor::train(&[&p], &[None], vec!["A".into(), "B".into()], spec, 2).is_err());
    let ex = Extractor::train(&[&p], &[None], vec!["Hand".into()], spec, 2).unwrap();
    assert!(ex.classifier.is_none());
    let mut fast = p.clone();
    fast.fps = 60.0;
    assert!(ex.encode(&fast).is_err());
    let short = ExtractorConfig {
        window: WindowSpec { frames: 8, stride: 4 },
        latent: 2,
        ..ExtractorConfig::default()
    };
    assert!(Extractor::train_with(&[&p], &[None], vec!["Hand".into()], &short, &mut |_, _| {}).is_err());
}
