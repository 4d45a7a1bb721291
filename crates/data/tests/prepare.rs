//! `prepare` on folders laid out like ZeroEGGS, made here from generated takes (and, with
//! `OHGESTURE_FIXTURES`, from a cropped real take), then read back with `Dataset`.

use data::testkit::{speech_samples, write_take, write_wav, zeggs_bvh};
use data::{prepare, window_count, Dataset, PrepareOptions, Split, TextVectors};
use motion::features::layout::DIMS;
use std::path::Path;

/// (stem, seconds, seed) of the generated takes; 015_Happy_4 is flagged for validation in info.csv,
/// 067_Speech_2 has a style that is not an emotion.
const TAKES: [(&str, f64, u64); 5] = [
    ("006_Sad_0_x_1_0", 5.5, 1),
    ("011_Happy_0_x_1_0", 6.0, 2),
    ("015_Happy_4_x_1_0", 5.0, 3),
    ("021_Old_0_x_1_0", 5.2, 4),
    ("067_Speech_2_x_1_0", 4.6, 5),
];

const INFO_CSV: &str = "audio_filename,style,anim_bvh,validation\n\
    006_Sad_0.wav,Sad,006_Sad_0.bvh,FALSE\n\
    015_Happy_4.wav,Happy,015_Happy_4.bvh,TRUE\n";

fn corpus(dir: &Path) {
    for (stem, seconds, seed) in TAKES {
        write_take(dir, stem, seconds, seed).unwrap();
    }
    std::fs::write(dir.join("info.csv"), INFO_CSV).unwrap();
    // A transcript for 021_Old_0 (MFA word list: start, end, word).
    std::fs::write(
        dir.join("021_Old_0_x_1_0.words.tsv"),
        "0.5\t1.2\thello\n1.2\t2.0\tworld\n3.0\t3.5\tzzz\n",
    )
    .unwrap();
}

/// Clip length of a generated take: 60 fps decimated to 20 (`ceil(n / 3)`) vs `floor(samples·20/16000)`.
fn expected_frames(seconds: f64) -> usize {
    let motion = ((seconds * 60.0).round() as usize).div_ceil(3);
    let audio = (seconds * 16_000.0).round() as usize * 20 / 16_000;
    motion.min(audio)
}

fn options(zeggs: &Path, out: &Path) -> PrepareOptions {
    PrepareOptions { jobs: Some(2), ..PrepareOptions::new(zeggs, out) }
}

#[test]
fn builds_the_expected_windows_and_rebuilds_only_what_changed() {
    let tmp = tempfile::tempdir().unwrap();
    let (zeggs, out) = (tmp.path().join("zeggs"), tmp.path().join("dataset"));
    std::fs::create_dir(&zeggs).unwrap();
    corpus(&zeggs);

    let report = prepare(&options(&zeggs, &out)).unwrap();
    assert_eq!((report.takes_found, report.takes_used, report.rebuilt, report.unchanged), (5, 4, 4, 0));
    assert_eq!(report.skipped.len(), 1);
    assert_eq!(report.skipped[0].take, "067_Speech_2_x_1_0");
    assert!(report.skipped[0].reason.contains("style 'Speech'"), "{}", report.skipped[0].reason);
    let windows = |stems: &[&str]| -> usize {
        let secs = |s: &&str| TAKES.iter().find(|t| t.0 == *s).unwrap().1;
        stems.iter().map(|s| window_count(expected_frames(secs(s)), 88, 10)).sum()
    };
    let train = ["006_Sad_0_x_1_0", "011_Happy_0_x_1_0", "021_Old_0_x_1_0"];
    assert_eq!(report.train.windows, windows(&train));
    assert_eq!(report.valid.windows, windows(&["015_Happy_4_x_1_0"]));
    assert_eq!((report.train.windows, report.valid.windows), (4 + 3 + 2, 2));

    let dataset = Dataset::open(&out).unwrap();
    let info = dataset.info();
    assert_eq!(
        (info.fps, info.window, info.stride, info.seed_frames, info.features),
        (20.0, 88, 10, 8, DIMS)
    );
    assert_eq!((info.audio.encoder.as_str(), info.audio.dim, info.text_dim), ("acoustic", 57, None));
    assert_eq!(info.emotions, ["Happy", "Sad", "Neutral", "Old", "Angry", "Relaxed"]);
    let clips: Vec<(&str, usize, Split, usize)> =
        info.clips.iter().map(|c| (c.name.as_str(), c.emotion, c.split, c.frames)).collect();
    assert_eq!(
        clips,
        [
            ("006_Sad_0_x_1_0", 1, Split::Train, expected_frames(5.5)),
            ("011_Happy_0_x_1_0", 0, Split::Train, expected_frames(6.0)),
            ("021_Old_0_x_1_0", 3, Split::Train, expected_frames(5.2)),
            ("015_Happy_4_x_1_0", 0, Split::Valid, expected_frames(5.0)),
        ]
    );
    check_normalised_over_train(&out, &dataset);
    check_windows_match_the_takes(&zeggs, &dataset);

    // Nothing changed: nothing rebuilt, the shards are left alone.
    let shard = out.join("train.motion.f32");
    let written = std::fs::metadata(&shard).unwrap().modified().unwrap();
    let again = prepare(&options(&zeggs, &out)).unwrap();
    assert_eq!((again.rebuilt, again.unchanged, again.shards_written), (0, 4, false));
    assert_eq!(std::fs::metadata(&shard).unwrap().modified().unwrap(), written);

    // New speech for one take rebuilds that take only, and the shards.
    let wav = zeggs.join("011_Happy_0_x_1_0.wav");
    write_wav(&wav, &speech_samples(6.0, 16_000, 99), 16_000).unwrap();
    let changed = prepare(&options(&zeggs, &out)).unwrap();
    assert_eq!((changed.rebuilt, changed.unchanged, changed.shards_written), (1, 3, true));
    let reopened = Dataset::open(&out).unwrap();
    assert_ne!(reopened.info().clips[1].key, info.clips[1].key);
    assert_eq!(reopened.info().clips[0].key, info.clips[0].key);
    check_windows_match_the_takes(&zeggs, &reopened);

    // Rewriting a file with the same bytes changes its time, not its hash: nothing rebuilt.
    write_wav(&wav, &speech_samples(6.0, 16_000, 99), 16_000).unwrap();
    assert_eq!(prepare(&options(&zeggs, &out)).unwrap().rebuilt, 0);
}

/// Normalised training motion and speech features have zero mean and unit std in every dimension
/// whose std is above the 0.01 floor (the others are constant and normalise to 0).
fn check_normalised_over_train(dir: &Path, dataset: &Dataset) {
    let stats = dataset.stats();
    let frames = dataset.info().train.frames;
    let varying = check_normalised(&dir.join("train.motion.f32"), frames, &stats.std);
    assert!(varying > 300, "only {varying} varying motion dims");
    let audio = stats.audio.as_ref().expect("prepare records the speech statistics");
    assert_eq!(audio.dims(), dataset.info().audio.dim);
    let varying = check_normalised(&dir.join("train.audio.f32"), frames, &audio.std);
    assert!(varying > audio.dims() / 2, "only {varying} varying speech dims");
}

/// Checks one normalised shard of `frames` rows of `raw_std.len()` values; returns the varying dims.
fn check_normalised(shard: &Path, frames: usize, raw_std: &[f64]) -> usize {
    let dims = raw_std.len();
    let bytes = std::fs::read(shard).unwrap();
    let values: Vec<f32> = bytes.chunks_exact(4).map(|b| f32::from_le_bytes(b.try_into().unwrap())).collect();
    assert_eq!(values.len(), frames * dims, "{}", shard.display());
    let mut varying = 0;
    for (d, &raw) in raw_std.iter().enumerate() {
        let column = values.iter().skip(d).step_by(dims).map(|&x| x as f64);
        let mean = column.clone().sum::<f64>() / frames as f64;
        let std = (column.map(|x| (x - mean).powi(2)).sum::<f64>() / frames as f64).sqrt();
        assert!(mean.abs() < 1e-4, "{} dim {d}: mean {mean}", shard.display());
        if raw >= 0.01 {
            varying += 1;
            assert!((std - 1.0).abs() < 1e-4, "{} dim {d}: std {std}", shard.display());
        } else {
            assert!(std < 1.0 + 1e-6, "{} dim {d}: std {std}", shard.display());
        }
    }
    varying
}

/// Raw speech features normalised with the dataset's speech statistics, as its shards hold them.
fn normalised_speech(dataset: &Dataset, raw: &[f32]) -> Vec<f64> {
    let raw: Vec<f64> = raw.iter().map(|&x| x as f64).collect();
    dataset.stats().audio.as_ref().expect("speech statistics").normalise(&raw).unwrap()
}

fn max_abs_diff(got: &[f32], expected: &[f64]) -> f64 {
    assert_eq!(got.len(), expected.len());
    got.iter().zip(expected).map(|(a, b)| (*a as f64 - b).abs()).fold(0.0, f64::max)
}

/// Every window is the right slice of its take's own features (computed here, independently).
fn check_windows_match_the_takes(zeggs: &Path, dataset: &Dataset) {
    let stats = dataset.stats();
    for split in [Split::Train, Split::Valid] {
        let mut seen = 0;
        for clip in dataset.clips(split) {
            let bvh =
                motion::Bvh::read(zeggs.join(format!("{}.bvh", clip.name)), Default::default()).unwrap();
            let encoded = motion::features::encode_bvh(&bvh, motion::features::FrameRate::Fps(20.0)).unwrap();
            let motion = stats.normalise(&encoded.values).unwrap();
            let wave = audio::load(&zeggs.join(format!("{}.wav", clip.name)), &Default::default()).unwrap();
            let sound = audio::acoustic::encode(&wave.samples, 16_000, 20.0).unwrap();
            let sound = normalised_speech(dataset, &sound.data);
            for k in 0..clip.windows {
                let w = dataset.window(split, clip.first_window + k);
                let start = k * 10;
                assert_eq!((w.clip, w.start_frame, w.emotion), (clip.name.as_str(), start, clip.emotion));
                assert_eq!(w.motion.len(), 88 * DIMS);
                let worst = max_abs_diff(w.motion, &motion[start * DIMS..(start + 88) * DIMS]);
                // The cache holds f32 features, normalised in f64: within f32 rounding of the reference.
                assert!(worst < 1e-3, "{} window {k}: motion differs by {worst}", clip.name);
                let worst = max_abs_diff(w.audio, &sound[start * 57..(start + 88) * 57]);
                assert!(worst < 1e-5, "{} window {k}: speech features differ by {worst}", clip.name);
                assert_eq!(w.text, None);
                seen += 1;
            }
        }
        assert_eq!(seen, dataset.windows(split));
    }
}

#[test]
fn transcripts_become_word_vectors_and_missing_ones_zeros() {
    let tmp = tempfile::tempdir().unwrap();
    let (zeggs, out) = (tmp.path().join("zeggs"), tmp.path().join("dataset"));
    std::fs::create_dir(&zeggs).unwrap();
    write_take(&zeggs, "021_Old_0_x_1_0", 5.0, 4).unwrap();
    write_take(&zeggs, "016_Relaxed_0_x_1_0", 5.0, 6).unwrap();
    std::fs::write(
        zeggs.join("021_Old_0_x_1_0.words.tsv"),
        "0.5\t1.2\thello\n1.2\t2.0\tWorld\n3.0\t3.5\tzzz\n",
    )
    .unwrap();
    let vectors = tmp.path().join("tiny.vec");
    std::fs::write(&vectors, "2 3\nhello 0.5 -1 2\nworld 1 2 3\n").unwrap();
    let mut opts = options(&zeggs, &out);
    opts.features.vectors = Some(TextVectors::open(&vectors).unwrap());
    let report = prepare(&opts).unwrap();
    assert_eq!((report.text_dim, report.without_transcript, report.valid.windows), (Some(3), 1, 0));

    let dataset = Dataset::open(&out).unwrap();
    let old = dataset.clips(Split::Train).find(|c| c.name.starts_with("021")).unwrap().clone();
    assert!(old.transcript);
    let w = dataset.window(Split::Train, old.first_window);
    let text = w.text.unwrap();
    assert_eq!(text.len(), 88 * 3);
    let frame = |f: usize| &text[f * 3..f * 3 + 3];
    // int(0.5·20) = 10 .. int(1.2·20) = 24 hello, 24..40 world, 60..70 an unknown word (zeros).
    assert_eq!(
        (frame(9), frame(10), frame(23)),
        ([0.0; 3].as_slice(), [0.5, -1.0, 2.0].as_slice(), [0.5, -1.0, 2.0].as_slice())
    );
    assert_eq!(
        (frame(24), frame(39), frame(40), frame(65)),
        ([1.0, 2.0, 3.0].as_slice(), [1.0, 2.0, 3.0].as_slice(), [0.0; 3].as_slice(), [0.0; 3].as_slice())
    );
    let relaxed = dataset.clips(Split::Train).find(|c| c.name.starts_with("016")).unwrap().clone();
    let w = dataset.window(Split::Train, relaxed.first_window);
    assert!(!relaxed.transcript && w.text.unwrap().iter().all(|&x| x == 0.0));

    // Dropping the vectors rebuilds every take (other options) and removes the text shards.
    let plain = prepare(&options(&zeggs, &out)).unwrap();
    assert_eq!((plain.rebuilt, plain.text_dim), (2, None));
    assert!(!out.join("train.text.f32").exists());
}

#[test]
fn broken_datasets_and_inputs_give_clear_errors() {
    let tmp = tempfile::tempdir().unwrap();
    let (zeggs, out) = (tmp.path().join("zeggs"), tmp.path().join("dataset"));
    std::fs::create_dir(&zeggs).unwrap();
    write_take(&zeggs, "011_Happy_0_x_1_0", 5.0, 2).unwrap();
    prepare(&options(&zeggs, &out)).unwrap();

    // A truncated shard names the file and both sizes.
    let shard = out.join("train.audio.f32");
    let bytes = std::fs::read(&shard).unwrap();
    std::fs::write(&shard, &bytes[..bytes.len() - 8]).unwrap();
    let err = Dataset::open(&out).unwrap_err().to_string();
    let expected = format!(
        "expected {} bytes (100 frames × 57 audio values of the train split), found {}",
        bytes.len(),
        bytes.len() - 8
    );
    assert!(err.contains("train.audio.f32") && err.contains(&expected), "{err}");
    // prepare repairs it from the cache without recomputing features, and removes what a killed run
    // left behind.
    let leftover = out.join("cache").join(".ohgesture-killed.tmp");
    std::fs::write(&leftover, b"half").unwrap();
    let repaired = prepare(&options(&zeggs, &out)).unwrap();
    assert_eq!((repaired.rebuilt, repaired.shards_written), (0, true));
    assert_eq!(std::fs::read(&shard).unwrap(), bytes);
    assert!(!leftover.exists());

    let manifest = out.join("manifest.json");
    std::fs::write(&manifest, "{\"format\": \"ohgesture-dataset\", \"clips\": [").unwrap();
    let err = Dataset::open(&out).unwrap_err().to_string();
    assert!(err.contains("manifest.json: not a dataset manifest"), "{err}");
    let err = Dataset::open(&tmp.path().join("none")).unwrap_err().to_string();
    assert!(err.contains("none: no such folder"), "{err}");

    // Inputs: not the ZeroEGGS skeleton, an unreadable WAV, nothing usable.
    let mut bvh = zeggs_bvh(300, 60.0, 1);
    bvh.skeleton.joints[7].name = "Skull".into();
    bvh.write(zeggs.join("012_Happy_1_x_1_0.bvh")).unwrap();
    std::fs::copy(zeggs.join("011_Happy_0_x_1_0.wav"), zeggs.join("012_Happy_1_x_1_0.wav")).unwrap();
    let err = prepare(&options(&zeggs, &out)).unwrap_err().to_string();
    assert!(
        err.contains(
            "012_Happy_1_x_1_0.bvh: not the 75-joint ZeroEGGS skeleton: the first missing joint is 'Head'"
        ),
        "{err}"
    );
    std::fs::remove_file(zeggs.join("012_Happy_1_x_1_0.bvh")).unwrap();
    std::fs::write(zeggs.join("011_Happy_0_x_1_0.wav"), b"RIFF....not a wave").unwrap();
    let err = prepare(&options(&zeggs, &out)).unwrap_err().to_string();
    assert!(err.contains("011_Happy_0_x_1_0.wav"), "{err}");
    let empty = tmp.path().join("empty");
    std::fs::create_dir(&empty).unwrap();
    write_take(&empty, "067_Speech_2_x_1_0", 5.0, 2).unwrap();
    let err = prepare(&options(&empty, &out)).unwrap_err().to_string();
    assert!(
        err.contains("no usable takes (1 BVH files found; skipped 067_Speech_2_x_1_0: style 'Speech'"),
        "{err}"
    );
    let err = prepare(&options(&tmp.path().join("missing"), &out)).unwrap_err().to_string();
    assert!(err.contains("missing: no such folder"), "{err}");
}

/// The real ZeroEGGS take (30 fps BVH, 16 kHz speech), cropped to 6 s and renamed to an emotion style.
#[test]
#[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
fn a_cropped_real_take() {
    let Some(bvh_path) = fileio::fixture("zeggs/067_Speech_2_x_1_0_30fps_unifiedgesture.bvh") else { return };
    let Some(wav_path) = fileio::fixture("zeggs/067_Speech_2_x_1_0.wav") else { return };
    let tmp = tempfile::tempdir().unwrap();
    let (zeggs, out) = (tmp.path().join("zeggs"), tmp.path().join("dataset"));
    std::fs::create_dir(&zeggs).unwrap();
    let mut bvh = motion::Bvh::read(&bvh_path, Default::default()).unwrap();
    bvh.values.truncate(180 * bvh.skeleton.channel_count());
    bvh.write(zeggs.join("016_Relaxed_0_x_1_0.bvh")).unwrap();
    let mut reader = hound::WavReader::open(&wav_path).unwrap();
    let samples: Vec<i16> = reader.samples::<i16>().take(6 * 16_000).map(Result::unwrap).collect();
    write_wav(&zeggs.join("016_Relaxed_0_x_1_0.wav"), &samples, 16_000).unwrap();
    std::fs::copy(fileio::fixture("zeggs/zeggs_info.csv").unwrap(), zeggs.join("info.csv")).unwrap();

    let report = prepare(&options(&zeggs, &out)).unwrap();
    let dataset = Dataset::open(&out).unwrap();
    let clip = &dataset.info().clips[0];
    // 30 → 20 fps by slerp: 180 frames over 6 s give 120 frames; the speech gives 120.
    let encoded = motion::features::encode_bvh(&bvh, motion::features::FrameRate::Fps(20.0)).unwrap();
    assert_eq!((clip.frames, clip.emotion, clip.split), (encoded.frames.min(120), 5, Split::Train));
    assert_eq!(report.train.windows, window_count(clip.frames, 88, 10));
    check_windows_match_the_takes(&zeggs, &dataset);
    println!("prepare on 6 s of the real take: {:.0} frames/s", report.rebuilt_frames_per_second);
}

/// The WavLM path, with a tiny randomly initialised WavLM (real weights are not in the fixtures).
#[test]
fn wavlm_features_are_the_encoders_own() {
    let tmp = tempfile::tempdir().unwrap();
    let (zeggs, out) = (tmp.path().join("zeggs"), tmp.path().join("dataset"));
    std::fs::create_dir(&zeggs).unwrap();
    write_take(&zeggs, "011_Happy_0_x_1_0", 5.0, 2).unwrap();
    let config = audio::wavlm::WavLmConfig {
        hidden_size: 16,
        num_hidden_layers: 1,
        num_attention_heads: 2,
        intermediate_size: 32,
        conv_dim: vec![8; 7],
        num_conv_pos_embeddings: 4,
        num_conv_pos_embedding_groups: 2,
        ..audio::wavlm::WavLmConfig::large()
    };
    let model = std::sync::Arc::new(audio::wavlm::WavLm::random(config, 7).unwrap());
    let mut opts = options(&zeggs, &out);
    opts.features.audio = data::AudioEncoder::Wavlm {
        model: model.clone(),
        name: "wavlm-tiny".into(),
        identity: "random 7".into(),
    };
    let report = prepare(&opts).unwrap();
    assert_eq!((report.audio.encoder.as_str(), report.audio.dim), ("wavlm-tiny", 16));

    let dataset = Dataset::open(&out).unwrap();
    let wave = audio::load(&zeggs.join("011_Happy_0_x_1_0.wav"), &Default::default()).unwrap();
    let expected =
        model.encode_motion_rate(&wave.samples, audio::wavlm::encode::Layer::Last, &mut |_, _| {}).unwrap();
    assert_eq!(dataset.windows(Split::Train), 2);
    let w = dataset.window(Split::Train, 1);
    let worst = max_abs_diff(w.audio, &normalised_speech(&dataset, &expected.data)[10 * 16..98 * 16]);
    assert!(worst < 1e-5, "the WavLM features, normalised: off by {worst}");
    assert!(w.audio.iter().any(|&x| x != 0.0));

    // Another encoder is another option: every take is rebuilt.
    let other = data::AudioEncoder::Wavlm { model, name: "wavlm-tiny".into(), identity: "random 8".into() };
    opts.features.audio = other;
    assert_eq!(prepare(&opts).unwrap().rebuilt, 1);
}
