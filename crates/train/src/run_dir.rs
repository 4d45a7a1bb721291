//! The run folder. Its root is a checkpoint folder (`model.safetensors`, `config.toml`,
//! `stats.safetensors`) holding the latest checkpoint, plus `train.toml`, `optimizer.safetensors`,
//! `log.jsonl`, `loss.png` and `checkpoints/step-NNNNNNN/` (the last `keep_last`, each complete).
//!
//! A checkpoint is first written whole into `checkpoints/.step-NNNNNNN.partial/` and renamed, so a
//! `step-*` folder is never half-written, and an old one is renamed to `.step-NNNNNNN.removing` before
//! it is deleted, so it is never half-deleted either; resuming reads the newest one. Root files are each
//! replaced atomically (`fileio::write_atomic`); a process killed between two of them leaves the root
//! mixed from two consecutive checkpoints (each file whole), which the resumed run rewrites first.
//! What a killed process leaves behind (temporary files, `.partial` and `.removing` folders) is removed
//! by [`remove_leftovers`] when the next run starts.

use safetensors::SafeTensors;
use std::path::{Path, PathBuf};

use crate::params::is_trainable;
use crate::{AdamW, Error, Result, TrainConfig};
use model::checkpoint::{read_safetensors, write_safetensors, MODEL_FILE, STATS_FILE};
use model::{Checkpoint, ModelConfig, TensorMap, Weights};

pub const TRAIN_FILE: &str = "train.toml";
pub const OPTIMIZER_FILE: &str = "optimizer.safetensors";
pub const LOG_FILE: &str = "log.jsonl";
pub const PLOT_FILE: &str = "loss.png";
pub const CHECKPOINTS: &str = "checkpoints";

/// The folder of the checkpoint at `step`.
pub fn step_dir(run: &Path, step: u64) -> PathBuf {
    run.join(CHECKPOINTS).join(format!("step-{step:07}"))
}

/// Complete checkpoints under `run/checkpoints`, oldest first.
pub fn checkpoints(run: &Path) -> Result<Vec<(u64, PathBuf)>> {
    let dir = run.join(CHECKPOINTS);
    if !dir.is_dir() {
        return Ok(Vec::new());
    }
    let mut found = Vec::new();
    for entry in std::fs::read_dir(&dir).map_err(|e| Error::io(&dir, e))? {
        let path = entry.map_err(|e| Error::io(&dir, e))?.path();
        let step = path
            .file_name()
            .and_then(|n| n.to_str())
            .and_then(|n| n.strip_prefix("step-"))
            .and_then(|s| s.parse().ok());
        if let Some(step) = step {
            found.push((step, path));
        }
    }
    found.sort();
    Ok(found)
}

/// What a checkpoint holds besides the network's files.
pub struct Saved<'a> {
    pub step: u64,
    pub weights: &'a Weights,
    pub optimizer: &'a AdamW,
    pub config: &'a TrainConfig,
    /// Bytes of `stats.safetensors`, where the run has statistics.
    pub stats: Option<&'a [u8]>,
}

/// Writes the files of a checkpoint into `dir` (each atomically).
fn write_files(dir: &Path, s: &Saved<'_>) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let ckpt = Checkpoint {
        config: s.weights.config.clone(),
        tensors: s.weights.to_tensors(),
        source: dir.to_path_buf(),
        stats: None,
    };
    ckpt.save_folder(dir)?;
    if let Some(stats) = s.stats {
        fileio::write_atomic(&dir.join(STATS_FILE), stats)?;
    }
    fileio::write_atomic(&dir.join(TRAIN_FILE), s.config.to_toml().as_bytes())?;
    write_optimizer(&dir.join(OPTIMIZER_FILE), s.optimizer)
}

/// Saves a checkpoint: `checkpoints/step-N/` (complete or absent; kept as it is when it exists), then the
/// root copy, then removes all but the newest `keep_last` checkpoints.
pub fn save(run: &Path, s: &Saved<'_>) -> Result<()> {
    let dir = step_dir(run, s.step);
    // A step's state is a function of the step, so an existing folder of this step already holds it.
    if !dir.exists() {
        let partial = run.join(CHECKPOINTS).join(format!(".step-{:07}.partial", s.step));
        if partial.exists() {
            std::fs::remove_dir_all(&partial).map_err(|e| Error::io(&partial, e))?;
        }
        write_files(&partial, s)?;
        // The files are synced; syncing the folders too makes the new entries survive a power loss.
        sync_dir(&partial)?;
        std::fs::rename(&partial, &dir).map_err(|e| Error::io(&dir, e))?;
        sync_dir(&run.join(CHECKPOINTS))?;
    }
    write_files(run, s)?;
    let all = checkpoints(run)?;
    for (step, old) in all.iter().take(all.len().saturating_sub(s.config.keep_last)) {
        remove_checkpoint(run, *step, old)?;
    }
    Ok(())
}

/// Removes an old checkpoint by first renaming it out of the `step-*` names, so that a kill during the
/// deletion leaves a `.removing` folder (cleaned up later) rather than a `step-*` folder missing files.
fn remove_checkpoint(run: &Path, step: u64, dir: &Path) -> Result<()> {
    let doomed = run.join(CHECKPOINTS).join(format!(".step-{step:07}.removing"));
    if doomed.exists() {
        std::fs::remove_dir_all(&doomed).map_err(|e| Error::io(&doomed, e))?;
    }
    std::fs::rename(dir, &doomed).map_err(|e| Error::io(dir, e))?;
    std::fs::remove_dir_all(&doomed).map_err(|e| Error::io(&doomed, e))
}

/// Flushes a folder's entries (new and renamed files) to disk; a no-op where folders cannot be opened.
fn sync_dir(dir: &Path) -> Result<()> {
    #[cfg(unix)]
    std::fs::File::open(dir).and_then(|f| f.sync_all()).map_err(|e| Error::io(dir, e))?;
    #[cfg(not(unix))]
    let _ = dir;
    Ok(())
}

/// Whether a name in the run folder is debris of an interrupted write: a temporary file of
/// `fileio::write_atomic` or a checkpoint folder being written or deleted.
fn is_leftover(name: &str) -> bool {
    let temp = name.starts_with(".ohgesture-") && name.ends_with(".tmp");
    let folder = name.starts_with(".step-") && (name.ends_with(".partial") || name.ends_with(".removing"));
    temp || folder
}

/// Removes what an interrupted run (SIGKILL, power loss) left in `run` and `run/checkpoints`; returns
/// how many entries it removed. Only one process may train in a run folder at a time.
pub fn remove_leftovers(run: &Path) -> Result<usize> {
    let mut removed = 0;
    for dir in [run.to_path_buf(), run.join(CHECKPOINTS)] {
        let Ok(entries) = std::fs::read_dir(&dir) else { continue };
        for entry in entries {
            let path = entry.map_err(|e| Error::io(&dir, e))?.path();
            if !path.file_name().and_then(|n| n.to_str()).is_some_and(is_leftover) {
                continue;
            }
            tracing::info!("removing {}, left by an interrupted run", path.display());
            let result =
                if path.is_dir() { std::fs::remove_dir_all(&path) } else { std::fs::remove_file(&path) };
            result.map_err(|e| Error::io(&path, e))?;
            removed += 1;
        }
    }
    Ok(removed)
}

/// Loads the weights and optimiser state of the checkpoint folder `dir`, checking that they belong to
/// `model` and to `step`.
pub fn load(dir: &Path, model: &ModelConfig, step: u64) -> Result<(Weights, AdamW)> {
    let ckpt = Checkpoint::load(dir, Some(model.variant))?;
    if &ckpt.config != model {
        return Err(Error::run(dir, "its config.toml differs from the run's [model] configuration"));
    }
    let weights =
        Weights::from_tensors(ckpt.tensors, ckpt.config, &dir.join(MODEL_FILE).display().to_string())?;
    let optimizer = read_optimizer(&dir.join(OPTIMIZER_FILE), &weights)?;
    if optimizer.step != step {
        return Err(Error::run(
            dir,
            format!("the optimiser state is at step {}, the folder name says {step}", optimizer.step),
        ));
    }
    Ok((weights, optimizer))
}

/// `optimizer.safetensors`: `m.<name>` and `v.<name>` for every trainable tensor (PyTorch layout), the step
/// in the metadata (`step`).
fn write_optimizer(path: &Path, opt: &AdamW) -> Result<()> {
    let mut map = TensorMap::new();
    for (prefix, moments) in [("m.", &opt.m), ("v.", &opt.v)] {
        for (name, t) in moments.to_tensors().into_iter().filter(|(n, _)| is_trainable(n)) {
            map.insert(format!("{prefix}{name}"), t);
        }
    }
    Ok(write_safetensors(path, &map, [("step", opt.step.to_string())])?)
}

fn read_optimizer(path: &Path, weights: &Weights) -> Result<AdamW> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    let (_, meta) = SafeTensors::read_metadata(&bytes)
        .map_err(|e| Error::run(path, format!("not a safetensors file: {e}")))?;
    let step = meta
        .metadata()
        .as_ref()
        .and_then(|m| m.get("step"))
        .and_then(|s| s.parse().ok())
        .ok_or_else(|| Error::run(path, "no `step` in the metadata"))?;
    let mut all = read_safetensors(path)?;
    let buffers: TensorMap = weights.to_tensors().into_iter().filter(|(n, _)| !is_trainable(n)).collect();
    let mut moments = |prefix: &str| -> Result<Weights> {
        let mut map: TensorMap = buffers.clone();
        let keys: Vec<String> = all.keys().filter(|k| k.starts_with(prefix)).cloned().collect();
        for k in keys {
            let t = all.remove(&k).expect("listed");
            map.insert(k[prefix.len()..].to_string(), t);
        }
        Ok(Weights::from_tensors(map, weights.config.clone(), &format!("{} ({prefix}*)", path.display()))?)
    };
    let (m, v) = (moments("m.")?, moments("v.")?);
    Ok(AdamW { m, v, step })
}

#[cfg(test)]
mod tests {
    use super::*;
    use model::Variant;

    fn tiny_config(keep_last: usize) -> TrainConfig {
        let mut config = TrainConfig { keep_last, ..TrainConfig::default() };
        let n = &mut config.model.network;
        (n.features, n.latent, n.layers, n.ff, n.timestep_table, n.heads, n.local_heads) =
            (6, 16, 1, 8, 10, 2, 2);
        (n.style_latent, n.audio_latent, n.seed_frames, n.frames, n.local_window) = (4, 4, 2, 4, 2);
        (config.model.variant, config.model.diffusion_steps) = (Variant::Ohgesture, 10);
        config
    }

    #[test]
    fn leftovers_of_a_killed_run_are_removed_and_checkpoints_kept() {
        let dir = tempfile::tempdir().unwrap();
        let config = tiny_config(3);
        let w = Weights::init(config.model.clone(), 1);
        let opt = AdamW::new(&w);
        save(dir.path(), &Saved { step: 0, weights: &w, optimizer: &opt, config: &config, stats: None })
            .unwrap();
        let ckpts = dir.path().join(CHECKPOINTS);
        for debris in [".step-0000004.partial", ".step-0000002.removing"] {
            std::fs::create_dir(ckpts.join(debris)).unwrap();
            std::fs::write(ckpts.join(debris).join(MODEL_FILE), b"half").unwrap();
        }
        std::fs::write(dir.path().join(".ohgesture-abc.tmp"), b"half").unwrap();
        std::fs::write(ckpts.join(".ohgesture-def.tmp"), b"half").unwrap();
        // Names that only look similar are not ours to delete.
        std::fs::write(dir.path().join("notes.tmp"), b"mine").unwrap();
        assert_eq!(remove_leftovers(dir.path()).unwrap(), 4);
        let mut left: Vec<String> = std::fs::read_dir(&ckpts)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        left.sort();
        assert_eq!(left, ["step-0000000"]);
        assert!(dir.path().join("notes.tmp").is_file());
        assert_eq!(remove_leftovers(dir.path()).unwrap(), 0);
        load(&step_dir(dir.path(), 0), &config.model, 0).unwrap();
    }

    #[test]
    fn saved_files_are_byte_identical_for_equal_state() {
        let config = tiny_config(2);
        let w = Weights::init(config.model.clone(), 7);
        let opt = AdamW { step: 5, ..AdamW::new(&w) };
        let write = || {
            let dir = tempfile::tempdir().unwrap();
            let saved = Saved { step: 5, weights: &w, optimizer: &opt, config: &config, stats: None };
            save(dir.path(), &saved).unwrap();
            [MODEL_FILE, OPTIMIZER_FILE, TRAIN_FILE, model::checkpoint::CONFIG_FILE]
                .map(|f| std::fs::read(step_dir(dir.path(), 5).join(f)).unwrap())
        };
        // HashMaps differ in order between instances too, so a few writes would catch unsorted metadata.
        let first = write();
        for _ in 0..4 {
            assert!(write() == first, "a checkpoint's bytes changed between identical saves");
        }
    }

    #[test]
    fn checkpoints_round_trip_and_old_ones_are_removed() {
        let dir = tempfile::tempdir().unwrap();
        let config = tiny_config(2);
        let w = Weights::init(config.model.clone(), 1);
        let mut opt = AdamW::new(&w);
        opt.m.output.b[2] = 0.25;
        opt.v.layers[0].norm1.gamma[1] = 3.0;
        for step in [10, 20, 30] {
            opt.step = step;
            save(
                dir.path(),
                &Saved { step, weights: &w, optimizer: &opt, config: &config, stats: Some(b"stats") },
            )
            .unwrap();
        }
        let kept: Vec<u64> = checkpoints(dir.path()).unwrap().into_iter().map(|(s, _)| s).collect();
        assert_eq!(kept, vec![20, 30]);
        let (w2, opt2) = load(&step_dir(dir.path(), 30), &config.model, 30).unwrap();
        assert_eq!(w2.to_tensors(), w.to_tensors());
        assert_eq!((opt2.m.output.b[2], opt2.v.layers[0].norm1.gamma[1], opt2.step), (0.25, 3.0, 30));
        let err = load(&step_dir(dir.path(), 30), &config.model, 20).unwrap_err().to_string();
        assert!(err.contains("step 30"), "{err}");
        // The root is a loadable checkpoint folder with the statistics.
        let root = Checkpoint::load(dir.path(), None).unwrap();
        assert_eq!(root.config, config.model);
        assert_eq!(std::fs::read(dir.path().join(STATS_FILE)).unwrap(), b"stats");
    }
}
