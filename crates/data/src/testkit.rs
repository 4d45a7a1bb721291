//! Small generated takes in the ZeroEGGS layout, for tests and examples (no licensed data needed):
//! a BVH on the 75-joint ZeroEGGS skeleton with smooth deterministic motion, and speech-like PCM16 audio.

use crate::error::{Error, Result};
use motion::zeggs::{JOINT_COUNT, JOINT_NAMES, PARENTS};
use motion::{Bvh, Channel, Joint, Skeleton};
use std::f64::consts::TAU;
use std::path::{Path, PathBuf};

/// The ZeroEGGS skeleton as ZeroEGGS files lay it out: root `Xposition Yposition Zposition Zrotation
/// Yrotation Xrotation`, every other joint `Zrotation Yrotation Xrotation`; bones 10 cm along +y
/// (the hips 90 cm up), End Sites on the leaves.
pub fn zeggs_skeleton() -> Skeleton {
    use Channel::*;
    let joints = (0..JOINT_COUNT)
        .map(|j| Joint {
            name: JOINT_NAMES[j].into(),
            parent: PARENTS[j],
            offset: if j == 0 { glam::DVec3::new(0.0, 90.0, 0.0) } else { glam::DVec3::new(1.0, 10.0, 0.5) },
            channels: if j == 0 {
                vec![Xposition, Yposition, Zposition, Zrotation, Yrotation, Xrotation]
            } else {
                vec![Zrotation, Yrotation, Xrotation]
            },
            end_site: (!PARENTS.contains(&Some(j))).then_some(glam::DVec3::new(0.0, 5.0, 0.0)),
        })
        .collect();
    Skeleton { joints }
}

/// `frames` frames at `fps` of smooth motion (different for each `seed`) on [`zeggs_skeleton`].
pub fn zeggs_bvh(frames: usize, fps: f64, seed: u64) -> Bvh {
    let skeleton = zeggs_skeleton();
    let phase = seed as f64 * 0.7;
    let mut values = Vec::with_capacity(frames * skeleton.channel_count());
    for f in 0..frames {
        let t = f as f64 / fps;
        values.extend([5.0 * (0.5 * t + phase).sin(), 90.0, 3.0 * (0.3 * t).cos()]);
        values.extend([2.0 * (0.4 * t).sin(), 25.0 * (0.2 * t + phase).sin(), 3.0 * (0.6 * t).cos()]);
        for j in 1..JOINT_COUNT {
            for axis in 0..3 {
                let w = 0.8 + ((j * 3 + axis) % 7) as f64 * 0.35;
                values.push(12.0 * (w * t + phase + axis as f64).sin());
            }
        }
    }
    Bvh { skeleton, frame_time_s: 1.0 / fps, values }
}

/// `seconds` of speech-like mono PCM16 at `rate_hz`: a gliding harmonic voice in syllable bursts with
/// a little noise (different for each `seed`).
pub fn speech_samples(seconds: f64, rate_hz: u32, seed: u64) -> Vec<i16> {
    let n = (seconds * rate_hz as f64).round() as usize;
    let mut noise = seed.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
    (0..n)
        .map(|i| {
            let t = i as f64 / rate_hz as f64;
            let f0 = 120.0 + 30.0 * (TAU * 0.5 * t + seed as f64).sin();
            let voice: f64 = (1..=5).map(|h| (TAU * f0 * h as f64 * t).sin() / h as f64).sum();
            let syllables = (TAU * 2.0 * t).sin().powi(2);
            noise = noise.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let white = ((noise >> 33) as f64 / (1u64 << 31) as f64) - 0.5;
            let x = 0.3 * syllables * voice + 0.02 * white;
            (x.clamp(-1.0, 1.0) * 32767.0) as i16
        })
        .collect()
}

/// Writes PCM16 mono `samples` at `rate_hz` to `path`.
pub fn write_wav(path: &Path, samples: &[i16], rate_hz: u32) -> Result<()> {
    let spec = hound::WavSpec {
        channels: 1,
        sample_rate: rate_hz,
        bits_per_sample: 16,
        sample_format: hound::SampleFormat::Int,
    };
    let io = |e: hound::Error| Error::Io { path: path.into(), source: std::io::Error::other(e) };
    let mut w = hound::WavWriter::create(path, spec).map_err(io)?;
    for &s in samples {
        w.write_sample(s).map_err(io)?;
    }
    w.finalize().map_err(io)
}

/// Writes `<dir>/<stem>.bvh` (60 fps, like ZeroEGGS) and `<dir>/<stem>.wav` (16 kHz) of `seconds`.
pub fn write_take(dir: &Path, stem: &str, seconds: f64, seed: u64) -> Result<(PathBuf, PathBuf)> {
    let (bvh, wav) = (dir.join(format!("{stem}.bvh")), dir.join(format!("{stem}.wav")));
    zeggs_bvh((seconds * 60.0).round() as usize, 60.0, seed).write(&bvh)?;
    write_wav(&wav, &speech_samples(seconds, 16_000, seed), 16_000)?;
    Ok((bvh, wav))
}
