//! Loading evaluation inputs: joint positions from a BVH file (forward kinematics in f64) and audio
//! onsets from a speech file (librosa-default detector at 16 kHz, hop 512).

use crate::positions::Positions;
use crate::{Error, Result};
use std::path::{Path, PathBuf};

/// The `.bvh` files of a folder by stem, sorted.
pub fn bvh_files(dir: &Path) -> Result<Vec<(String, PathBuf)>> {
    let entries = std::fs::read_dir(dir).map_err(|source| Error::Io { path: dir.to_path_buf(), source })?;
    let mut out = Vec::new();
    for entry in entries {
        let path = entry.map_err(|source| Error::Io { path: dir.to_path_buf(), source })?.path();
        if path.extension().is_some_and(|e| e.eq_ignore_ascii_case("bvh")) {
            if let Some(stem) = path.file_stem().and_then(|s| s.to_str()) {
                out.push((stem.to_string(), path.clone()));
            }
        }
    }
    out.sort();
    Ok(out)
}

/// A motion take: world joint positions (file units, cm for ZeroEGGS) with the joint names.
#[derive(Debug, Clone)]
pub struct Take {
    pub names: Vec<String>,
    pub positions: Positions,
}

impl Take {
    /// Reads a BVH file and runs forward kinematics (`motion::fk`) on every frame.
    pub fn read_bvh(path: &Path) -> Result<Self> {
        let bvh = motion::Bvh::read(path, motion::ReadOptions::default())
            .map_err(|e| Error::input(path.display().to_string(), e.to_string()))?;
        Self::from_bvh(&bvh).map_err(|e| Error::input(path.display().to_string(), e.to_string()))
    }

    /// Forward kinematics of a parsed BVH.
    pub fn from_bvh(bvh: &motion::Bvh) -> Result<Self> {
        let pose = bvh.local_pose();
        let (_, global_pos) = motion::fk(&bvh.skeleton.parents(), &pose);
        let xyz = global_pos.iter().flat_map(|p| [p.x, p.y, p.z]).collect();
        let positions = Positions::new(pose.frames, pose.joints, bvh.fps(), xyz)?;
        Ok(Self { names: bvh.skeleton.joints.iter().map(|j| j.name.clone()).collect(), positions })
    }

    /// The take restricted to the named joints, in the order given.
    pub fn select(&self, names: &[&str]) -> Result<Positions> {
        self.positions.select_joints(&crate::positions::joint_indices(&self.names, names)?)
    }
}

/// The sample rate onsets are detected at (EMAGE loads audio with `librosa.load(sr=16000)`).
pub const ONSET_SAMPLE_RATE_HZ: u32 = 16_000;

/// A speech waveform as 16 kHz mono samples (`librosa.load(path, sr=16000)`).
pub fn read_speech(path: &Path) -> Result<Vec<f32>> {
    let opts = audio::LoadOptions::default();
    let wave =
        audio::load(path, &opts).map_err(|e| Error::input(path.display().to_string(), e.to_string()))?;
    if wave.sample_rate_hz != ONSET_SAMPLE_RATE_HZ {
        return Err(Error::input(
            path.display().to_string(),
            format!("decoded at {} Hz, expected {ONSET_SAMPLE_RATE_HZ} Hz", wave.sample_rate_hz),
        ));
    }
    Ok(wave.samples)
}

/// Onset times in seconds of the 16 kHz samples `samples[range]`, relative to the range start.
pub fn onset_times_s(samples: &[f32], range: std::ops::Range<usize>) -> Result<Vec<f64>> {
    let span = samples.get(range.clone()).ok_or_else(|| {
        Error::input("audio range", format!("{range:?} is not within the {} samples", samples.len()))
    })?;
    Ok(audio::onset::onset_detect(span, ONSET_SAMPLE_RATE_HZ).times_s)
}
