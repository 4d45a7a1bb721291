//! One take in memory: speech (samples, words, stresses) and the motion that goes with it.

use crate::gesture::{self, Cues, FPS};
use crate::prosody::{self, to_seconds, Utterance};
use crate::rng::Rng;
use crate::skeleton::skeleton;
use crate::speech;
use crate::style::{Emotion, Style};
use crate::textgrid::Word;
use motion::{Bvh, BvhError};
use std::path::Path;

/// The first of the three random streams (speech plan, synthesis, gesture) of take `index` of
/// `emotion`. Keyed by the take rank, not the one-hot index: the streams every corpus was written with.
fn first_stream(emotion: Emotion, index: u64) -> u64 {
    ((emotion.take_rank() as u64) << 32 | index) * 3
}

/// A generated take.
#[derive(Debug, Clone)]
pub struct Take {
    pub emotion: Emotion,
    pub duration_s: f64,
    /// Mono samples in [−1, 1] at [`prosody::SAMPLE_RATE_HZ`].
    pub samples: Vec<f32>,
    pub words: Vec<Word>,
    /// Onsets of the stressed syllables, seconds: the ground-truth beats.
    pub stresses_s: Vec<f64>,
    /// (start, end) of each phrase, seconds.
    pub phrases_s: Vec<(f64, f64)>,
    /// The motion at [`FPS`] on [`skeleton()`].
    pub motion: Bvh,
}

impl Take {
    /// 16-bit PCM mono WAV bytes of the speech.
    pub fn wav_bytes(&self) -> Result<Vec<u8>, hound::Error> {
        speech::wav_bytes(&self.samples)
    }

    /// The transcript as a Praat TextGrid (tier "words").
    pub fn textgrid(&self) -> String {
        crate::textgrid::textgrid(&self.words, self.duration_s)
    }

    /// Writes `<dir>/<stem>.wav`, `.TextGrid` and `.bvh`, each atomically (e.g. held-out speech for a
    /// demo, with the motion as its reference).
    pub fn write_files(&self, dir: &Path, stem: &str) -> Result<(), crate::Error> {
        let wav = self.wav_bytes().map_err(|source| crate::Error::Wav { name: stem.into(), source })?;
        fileio::write_atomic(&dir.join(format!("{stem}.wav")), &wav)?;
        fileio::write_atomic(&dir.join(format!("{stem}.TextGrid")), self.textgrid().as_bytes())?;
        let bvh = dir.join(format!("{stem}.bvh"));
        self.motion.write(bvh).map_err(|source| crate::Error::Motion { name: stem.into(), source })
    }
}

/// Generates take number `index` of `emotion` for `seed`: `duration_s` seconds of speech and motion.
/// Speech timing, audio noise and motion variation use separate random streams of (seed, emotion,
/// index), so the same arguments always give the same take. A corpus written by [`crate::write`] uses
/// indices `0..takes_per_emotion`; any other index gives unseen (held-out) speech and motion.
pub fn generate(emotion: Emotion, seed: u64, index: u64, duration_s: f64) -> Result<Take, BvhError> {
    generate_voiced(emotion, emotion, seed, index, duration_s)
}

/// Like [`generate`], with the speech in the prosody of `voice` and the gesture in the style of
/// `emotion`.
pub fn generate_voiced(
    emotion: Emotion,
    voice: Emotion,
    seed: u64,
    index: u64,
    duration_s: f64,
) -> Result<Take, BvhError> {
    let stream = first_stream(emotion, index);
    let prosody = voice.prosody();
    let utterance = prosody::plan(duration_s, &prosody, &mut Rng::new(seed, stream));
    let samples = speech::synthesize(&utterance, &prosody, &mut Rng::new(seed, stream + 1));
    let cues = cues(&utterance);
    let pose = gesture::perform(emotion, &cues, &mut Rng::new(seed, stream + 2));
    let motion = Bvh::from_local_pose(&skeleton(), &pose, 1.0 / FPS)?;
    let words = utterance
        .words
        .iter()
        .map(|w| Word { word: w.word.to_string(), start_s: to_seconds(w.start), end_s: to_seconds(w.end) })
        .collect();
    Ok(Take {
        emotion,
        duration_s: to_seconds(utterance.samples),
        samples,
        words,
        stresses_s: cues.beats_s,
        phrases_s: cues.phrases_s,
        motion,
    })
}

fn cues(u: &Utterance) -> Cues {
    Cues {
        duration_s: to_seconds(u.samples),
        beats_s: u.stress_samples().into_iter().map(to_seconds).collect(),
        phrases_s: u.phrases.iter().map(|&(s, e)| (to_seconds(s), to_seconds(e))).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use eval::beat::{beat_consistency, BeatParams, ZEGGS_UPPER_BODY};
    use glam::DVec3;

    /// Beat consistency of the take's upper body against its own audio onsets moved by `shift_s`
    /// (circularly).
    fn bc(take: &Take, shift_s: f64) -> f64 {
        let t = eval::take::Take::from_bvh(&take.motion).unwrap();
        let upper = t.select(&ZEGGS_UPPER_BODY).unwrap();
        let onsets = audio::onset::onset_detect(&take.samples, 16_000).times_s;
        let shifted: Vec<f64> = onsets.iter().map(|o| (o + shift_s) % take.duration_s).collect();
        beat_consistency(&upper, 0..upper.frames, &shifted, None, &BeatParams::default()).unwrap().score
    }

    #[test]
    fn streams_are_those_corpora_were_written_with() {
        assert_eq!(first_stream(Emotion::Neutral, 0), 0);
        assert_eq!(first_stream(Emotion::Sad, 2), ((1 << 32) + 2) * 3);
        assert_eq!(first_stream(Emotion::Angry, 7), ((5 << 32) + 7) * 3);
    }

    #[test]
    fn gestures_beat_with_their_own_speech() {
        let mut gain = 0.0;
        for e in Emotion::TAKE_ORDER {
            let take = generate(e, 1, 0, 20.0).unwrap();
            let (own, shifted) = (bc(&take, 0.0), bc(&take, 1.3));
            eprintln!("{e:?}: BC own {own:.3}, shifted by 1.3 s {shifted:.3}");
            assert!(own - shifted > 0.05, "{e:?}: {own} vs {shifted}");
            gain += (own - shifted) / 6.0;
        }
        assert!(gain >= 0.1, "mean BC gain {gain}");
    }

    #[test]
    fn deterministic_and_takes_differ() {
        let a = generate(Emotion::Happy, 3, 1, 6.0).unwrap();
        let b = generate(Emotion::Happy, 3, 1, 6.0).unwrap();
        assert_eq!((&a.samples, &a.motion, &a.words), (&b.samples, &b.motion, &b.words));
        let c = generate(Emotion::Happy, 3, 2, 6.0).unwrap();
        assert_ne!(a.words, c.words);
        assert_ne!(a.motion.values, c.motion.values);
        assert_eq!(a.samples.len(), 96_000);
        assert_eq!(a.motion.frames(), 360);
    }

    #[test]
    fn stresses_fall_in_content_words() {
        let take = generate(Emotion::Neutral, 2, 0, 15.0).unwrap();
        assert!(take.stresses_s.len() >= 8);
        for &s in &take.stresses_s {
            let w = take.words.iter().find(|w| w.start_s <= s && s < w.end_s).expect("a word at each stress");
            let entry = crate::lexicon::all_words().find(|e| e.word == w.word).unwrap();
            assert!(entry.stress.is_some(), "stress at {s} in function word {}", w.word);
        }
        let spans_ok = take.words.windows(2).all(|p| p[0].end_s <= p[1].start_s && p[0].start_s < p[0].end_s);
        assert!(spans_ok);
    }

    #[test]
    fn motion_encodes_to_1141_and_stays_plausible() {
        let take = generate(Emotion::Angry, 0, 0, 6.0).unwrap();
        let text = take.motion.to_string();
        let back = motion::Bvh::parse(&text, "take.bvh", motion::ReadOptions::default()).unwrap();
        assert_eq!(back.frames(), take.motion.frames());
        let enc = motion::features::encode_bvh(&back, motion::features::FrameRate::Fps(20.0)).unwrap();
        assert_eq!(enc.values.len(), enc.frames * 1141);
        assert!(enc.values.iter().all(|v| v.is_finite()));
        let pose = back.local_pose();
        assert!(pose.rot.iter().all(|q| (q.length() - 1.0).abs() < 1e-9));
        // Forward kinematics: everything above the ground, the head above the shoulders, the hands in
        // front of the hips' back and below the top of the head.
        let (_, world) = motion::fk(&back.skeleton.parents(), &pose);
        let at = |f: usize, name: &str| world[f * 75 + crate::skeleton::joint(name)];
        for f in 0..pose.frames {
            assert!(world[f * 75..(f + 1) * 75].iter().all(|p| p.y > -1.0), "frame {f} below ground");
            let (hips, head) = (at(f, "Hips"), at(f, "HeadEnd"));
            assert!(hips.x.abs() < 5.0 && hips.z.abs() < 5.0, "frame {f}: the root drifts to {hips}");
            assert!(head.y > at(f, "RightArm").y + 5.0, "frame {f}");
            for hand in ["RightHand", "LeftHand"] {
                let h: DVec3 = at(f, hand);
                assert!(h.z > hips.z - 15.0 && h.y < head.y, "{hand} frame {f}: {h}");
            }
        }
    }

    /// Mean pose descriptors of a take: head, hands and upper spine relative to the hips (cm), and
    /// a tenth of the mean hand speed (cm/s).
    fn descriptor(take: &Take) -> Vec<f64> {
        let t = eval::take::Take::from_bvh(&take.motion).unwrap();
        let joints = ["Head", "RightHand", "LeftHand", "Spine3", "RightArm"];
        let p = t.select(&joints).unwrap();
        let hips = t.select(&["Hips"]).unwrap();
        let mut d = vec![0.0; joints.len() * 3 + 1];
        for f in 0..p.frames {
            let h = hips.at(f, 0);
            for j in 0..joints.len() {
                let x = p.at(f, j);
                (0..3).for_each(|k| d[3 * j + k] += (x[k] - h[k]) / p.frames as f64);
            }
        }
        let speed = eval::beat::joint_speeds(&p).unwrap();
        let hands = (0..p.frames).map(|f| speed[f * joints.len() + 1] + speed[f * joints.len() + 2]);
        d[joints.len() * 3] = 0.1 * hands.sum::<f64>() / (2 * p.frames) as f64;
        d
    }

    #[test]
    fn emotions_are_told_apart_by_motion_alone() {
        let train: Vec<Vec<f64>> =
            Emotion::TAKE_ORDER.iter().map(|&e| descriptor(&generate(e, 7, 0, 10.0).unwrap())).collect();
        for &e in &Emotion::TAKE_ORDER {
            let d = descriptor(&generate(e, 7, 1, 10.0).unwrap());
            let dist = |c: &Vec<f64>| c.iter().zip(&d).map(|(a, b)| (a - b).powi(2)).sum::<f64>();
            let nearest = (0..6).min_by(|&a, &b| dist(&train[a]).total_cmp(&dist(&train[b]))).unwrap();
            assert_eq!(
                Emotion::TAKE_ORDER[nearest],
                e,
                "a {e:?} take looks like {:?}",
                Emotion::TAKE_ORDER[nearest]
            );
        }
        // Posture: sad and old heads are lower and further forward than happy ones; relaxed leans back.
        let head = |e: Emotion| {
            let d = &train[Emotion::TAKE_ORDER.iter().position(|&x| x == e).unwrap()];
            (d[1], d[2])
        };
        assert!(head(Emotion::Sad).1 > head(Emotion::Happy).1 + 5.0);
        assert!(head(Emotion::Sad).0 < head(Emotion::Happy).0);
        assert!(head(Emotion::Old).1 > head(Emotion::Neutral).1 + 5.0);
        assert!(head(Emotion::Relaxed).1 < head(Emotion::Neutral).1);
    }
}
