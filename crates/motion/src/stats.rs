//! Per-dimension normalisation statistics of feature frames (DSG `mean.npz`/`std.npz`, or ours).
//!
//! Normalisation is `(x − mean) / max(std, 0.01)` and its inverse `x̂ · max(std, 0.01) + mean`, computed
//! in f64 (DSG `zeggs_data_to_lmdb.py` and `sample.py`). The 0.01 floor is a clip, not an epsilon:
//! dimensions that are constant in the data normalise to exactly 0.
//!
//! Files: the peers' pair of `.npz` archives (member `mean` in one, `std` in the other, f64), or our
//! `stats.safetensors` with f64 tensors `mean` and `std` of shape (D,), and, for models trained on
//! normalised speech features, `audio_mean` and `audio_std` of shape (audio dim,).

use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The floor applied to the standard deviation before dividing.
pub const STD_FLOOR: f64 = 0.01;
/// Our statistics file name inside a checkpoint or dataset folder.
pub const STATS_FILE: &str = "stats.safetensors";

#[derive(Debug, thiserror::Error)]
pub enum StatsError {
    #[error(transparent)]
    Array(#[from] fileio::Error),
    #[error("{path}: {message}")]
    Format { path: PathBuf, message: String },
    #[error("{path}: {source}")]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{0}")]
    Shape(String),
}

/// Mean and standard deviation (population, ddof 0) of every feature dimension.
#[derive(Debug, Clone, PartialEq)]
pub struct Stats {
    pub mean: Vec<f64>,
    pub std: Vec<f64>,
    /// Statistics of the speech features, when the model was trained on them normalised (as `prepare`
    /// does): generation normalises its speech features the same way. Absent for the peers' statistics
    /// (their networks read raw WavLM features).
    pub audio: Option<Box<Stats>>,
}

impl Stats {
    /// Checks that mean and std have the same length.
    pub fn new(mean: Vec<f64>, std: Vec<f64>) -> Result<Self, StatsError> {
        if mean.len() != std.len() {
            return Err(StatsError::Shape(format!("mean has {} dims but std has {}", mean.len(), std.len())));
        }
        Ok(Self { mean, std, audio: None })
    }

    pub fn dims(&self) -> usize {
        self.mean.len()
    }

    /// f64 statistics over all rows of all `arrays` (each row-major, `dims` values a row), two-pass.
    pub fn compute<'a>(
        arrays: impl IntoIterator<Item = &'a [f32]> + Clone,
        dims: usize,
    ) -> Result<Self, StatsError> {
        let mut rows = 0usize;
        let mut sum = vec![0.0f64; dims];
        for a in arrays.clone() {
            if dims == 0 || !a.len().is_multiple_of(dims) {
                return Err(StatsError::Shape(format!(
                    "an array of {} values is not rows of {dims}",
                    a.len()
                )));
            }
            rows += a.len() / dims;
            a.chunks_exact(dims)
                .for_each(|r| sum.iter_mut().zip(r).for_each(|(s, &x)| *s += Into::<f64>::into(x)));
        }
        if rows == 0 {
            return Err(StatsError::Shape("statistics need at least one frame".into()));
        }
        let mean: Vec<f64> = sum.iter().map(|s| s / rows as f64).collect();
        let mut sq = vec![0.0f64; dims];
        for a in arrays {
            for r in a.chunks_exact(dims) {
                sq.iter_mut()
                    .zip(r)
                    .zip(&mean)
                    .for_each(|((s, &x), m)| *s += (Into::<f64>::into(x) - m).powi(2));
            }
        }
        let std = sq.iter().map(|s| (s / rows as f64).sqrt()).collect();
        Ok(Self { mean, std, audio: None })
    }

    fn check_dims(&self, len: usize) -> Result<(), StatsError> {
        if self.dims() == 0 || !len.is_multiple_of(self.dims()) {
            return Err(StatsError::Shape(format!("{len} values are not frames of {} dims", self.dims())));
        }
        Ok(())
    }

    /// `(x − mean) / max(std, 0.01)` on every row of `frames` (row-major, `dims` values a row).
    pub fn normalise(&self, frames: &[f64]) -> Result<Vec<f64>, StatsError> {
        self.check_dims(frames.len())?;
        let scale: Vec<f64> = self.std.iter().map(|s| s.max(STD_FLOOR)).collect();
        let per_dim = (0..frames.len()).map(|i| i % self.dims());
        Ok(frames.iter().zip(per_dim).map(|(x, d)| (x - self.mean[d]) / scale[d]).collect())
    }

    /// `x̂ · max(std, 0.01) + mean` on every row of `frames`.
    pub fn denormalise(&self, frames: &[f64]) -> Result<Vec<f64>, StatsError> {
        self.check_dims(frames.len())?;
        let per_dim = (0..frames.len()).map(|i| i % self.dims());
        Ok(frames.iter().zip(per_dim).map(|(x, d)| x * self.std[d].max(STD_FLOOR) + self.mean[d]).collect())
    }

    /// The peers' pair: `mean_npz` holding member `mean`, `std_npz` holding member `std`.
    pub fn read_peer_npz(mean_npz: &Path, std_npz: &Path) -> Result<Self, StatsError> {
        let mean = fileio::read_npz_member::<f64>(mean_npz, "mean")?.data;
        let std = fileio::read_npz_member::<f64>(std_npz, "std")?.data;
        Self::new(mean, std)
    }

    /// Our `stats.safetensors` (f64 or f32 tensors `mean`, `std`, and optionally `audio_mean`,
    /// `audio_std`).
    pub fn read_safetensors(path: &Path) -> Result<Self, StatsError> {
        let bytes = std::fs::read(path).map_err(|source| StatsError::Io { path: path.into(), source })?;
        let format = |message: String| StatsError::Format { path: path.into(), message };
        let file = safetensors::SafeTensors::deserialize(&bytes).map_err(|e| format(e.to_string()))?;
        let read = |name: &str| -> Result<Vec<f64>, StatsError> {
            let t = file.tensor(name).map_err(|e| format(format!("tensor '{name}': {e}")))?;
            let data = t.data();
            match t.dtype() {
                safetensors::Dtype::F64 => {
                    Ok(data.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().unwrap())).collect())
                }
                safetensors::Dtype::F32 => Ok(data
                    .chunks_exact(4)
                    .map(|b| f32::from_le_bytes(b.try_into().unwrap()) as f64)
                    .collect()),
                other => Err(format(format!("tensor '{name}' has dtype {other:?}, expected F64 or F32"))),
            }
        };
        let mut stats = Self::new(read("mean")?, read("std")?).map_err(|e| format(e.to_string()))?;
        let names = file.names();
        let has = |name: &str| names.contains(&name);
        match (has("audio_mean"), has("audio_std")) {
            (true, true) => {
                let audio =
                    Self::new(read("audio_mean")?, read("audio_std")?).map_err(|e| format(e.to_string()))?;
                stats.audio = Some(Box::new(audio));
            }
            (false, false) => {}
            _ => return Err(format("has only one of audio_mean and audio_std".into())),
        }
        Ok(stats)
    }

    /// Writes our `stats.safetensors` (f64), atomically.
    pub fn write_safetensors(&self, path: &Path) -> Result<(), StatsError> {
        let format = |e: safetensors::SafeTensorError| StatsError::Format {
            path: path.into(),
            message: e.to_string(),
        };
        let bytes = |v: &[f64]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
        let mut arrays = vec![("mean", &self.mean), ("std", &self.std)];
        if let Some(audio) = &self.audio {
            arrays.extend([("audio_mean", &audio.mean), ("audio_std", &audio.std)]);
        }
        let data: Vec<(&str, Vec<u8>, usize)> = arrays.iter().map(|(n, v)| (*n, bytes(v), v.len())).collect();
        let tensors = data
            .iter()
            .map(|(name, bytes, len)| {
                let view = safetensors::tensor::TensorView::new(safetensors::Dtype::F64, vec![*len], bytes);
                Ok((*name, view.map_err(format)?))
            })
            .collect::<Result<Vec<_>, StatsError>>()?;
        let out = safetensors::serialize(tensors, None::<HashMap<String, String>>).map_err(format)?;
        fileio::write_atomic(path, &out)?;
        Ok(())
    }

    /// Statistics from a file or folder:
    /// * a `.safetensors` file (ours);
    /// * an `.npz` file whose name contains `mean` (its sibling with `std` in place of `mean` is read too);
    /// * a folder holding `stats.safetensors`, or else `mean.npz` and `std.npz`.
    pub fn load(path: &Path) -> Result<Self, StatsError> {
        let format = |message: &str| StatsError::Format { path: path.into(), message: message.into() };
        if path.is_dir() {
            let ours = path.join(STATS_FILE);
            if ours.is_file() {
                return Self::read_safetensors(&ours);
            }
            let (mean, std) = (path.join("mean.npz"), path.join("std.npz"));
            if mean.is_file() && std.is_file() {
                return Self::read_peer_npz(&mean, &std);
            }
            if let Some(mean) = single_mean_npz(path) {
                return Self::load(&mean);
            }
            return Err(format(
                "folder holds neither stats.safetensors, mean.npz + std.npz, nor one *mean*.npz beside its *std*.npz",
            ));
        }
        let name = path.file_name().and_then(|n| n.to_str()).unwrap_or_default();
        match path.extension().and_then(|e| e.to_str()) {
            Some("safetensors") => Self::read_safetensors(path),
            Some("npz") if name.contains("mean") => {
                Self::read_peer_npz(path, &path.with_file_name(name.replacen("mean", "std", 1)))
            }
            _ => Err(format("expected stats.safetensors, a *mean*.npz (beside its *std*.npz) or a folder")),
        }
    }
}

/// The one `*mean*.npz` in `dir` that has its `*std*.npz` sibling (as DSG ships `dsg_zeggs_mean_1141.npz`
/// style names), or `None` when there is none or more than one.
fn single_mean_npz(dir: &Path) -> Option<std::path::PathBuf> {
    let mut found = std::fs::read_dir(dir).ok()?.filter_map(|e| {
        let path = e.ok()?.path();
        let name = path.file_name()?.to_str()?.to_string();
        let pair = path.with_file_name(name.replacen("mean", "std", 1));
        (name.contains("mean") && name.ends_with(".npz") && pair.is_file()).then_some(path)
    });
    let first = found.next()?;
    found.next().is_none().then_some(first)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn compute_normalise_and_back() {
        let a = [1.0f32, 10.0, 3.0, 10.0];
        let b = [5.0f32, 10.0];
        let stats = Stats::compute([&a[..], &b[..]], 2).unwrap();
        assert_eq!(stats.mean, vec![3.0, 10.0]);
        assert!((stats.std[0] - (8.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!(stats.std[1], 0.0);
        let x = [5.0, 10.5];
        let n = stats.normalise(&x).unwrap();
        assert!((n[0] - 2.0 / stats.std[0]).abs() < 1e-15);
        assert!((n[1] - 50.0).abs() < 1e-12, "constant dims divide by the 0.01 floor");
        let back = stats.denormalise(&n).unwrap();
        assert!(back.iter().zip(&x).all(|(a, b)| (a - b).abs() < 1e-12));
        assert!(stats.normalise(&[1.0, 2.0, 3.0]).is_err());
        assert!(Stats::compute([&a[..3]], 2).is_err());
    }

    #[test]
    fn safetensors_round_trip_and_folder_lookup() {
        let dir = tempfile::tempdir().unwrap();
        let stats = Stats::new(vec![1.5, -2.0, 1e-300], vec![0.25, 0.0, 7.0]).unwrap();
        stats.write_safetensors(&dir.path().join(STATS_FILE)).unwrap();
        assert_eq!(Stats::load(dir.path()).unwrap(), stats);
        assert_eq!(Stats::load(&dir.path().join(STATS_FILE)).unwrap(), stats);
        let mut with_audio = stats.clone();
        with_audio.audio = Some(Box::new(Stats::new(vec![-50.0, 3.0], vec![30.0, 9.0]).unwrap()));
        let path = dir.path().join("with_audio.safetensors");
        with_audio.write_safetensors(&path).unwrap();
        assert_eq!(Stats::load(&path).unwrap(), with_audio, "the speech statistics travel in the same file");
        let err = Stats::load(&dir.path().join("nothing.txt")).unwrap_err().to_string();
        assert!(err.contains("nothing.txt"), "{err}");
        std::fs::write(dir.path().join("bad.safetensors"), b"garbage").unwrap();
        let err = Stats::load(&dir.path().join("bad.safetensors")).unwrap_err().to_string();
        assert!(err.contains("bad.safetensors"), "{err}");
    }

    #[test]
    #[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
    fn reads_the_dsg_statistics() {
        let Some(mean) = fileio::fixture("zeggs/dsg_zeggs_mean_1141.npz") else { return };
        let stats = Stats::load(&mean).unwrap();
        assert_eq!(stats.dims(), 1141);
        // PEERS §C.2: 677 dimensions are constant; gaze_dir z has mean ≈ 96.95.
        assert_eq!(stats.std.iter().filter(|&&s| s < STD_FLOOR).count(), 677);
        assert!((stats.mean[1140] - 96.95).abs() < 0.01, "{}", stats.mean[1140]);
    }

    #[test]
    #[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
    fn a_folder_with_one_peer_mean_std_pair_loads() {
        let Some(mean) = fileio::fixture("zeggs/dsg_zeggs_mean_1141.npz") else { return };
        let stats = Stats::load(mean.parent().unwrap()).unwrap();
        assert_eq!(stats.dims(), 1141);
        let empty = tempfile::tempdir().unwrap();
        let err = Stats::load(empty.path()).unwrap_err().to_string();
        assert!(err.contains("*mean*.npz"), "{err}");
    }
}
