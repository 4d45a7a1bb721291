//! `train.toml`: the hyper-parameters of a run and the network it trains.

use serde::{Deserialize, Serialize};
use std::path::Path;

use crate::{AdamWConfig, Error, Result};
use model::ModelConfig;

/// Everything a run needs besides its data. Every field has a default: the peers' values (PEERS.md §F)
/// except the batch, which is sized for a CPU.
///
/// Layer dropout: **none**. The peers train with dropout 0.1 inside the transformer layers and on the
/// local-attention probabilities; this trainer applies no layer dropout (there is no setting for it), so
/// a step is a deterministic function of the weights, the data and the step's seed. Condition dropout
/// (`cond_mask_prob`) is applied as the peers do.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct TrainConfig {
    /// AdamW learning rate: the peak of the schedule that `warmup_steps` and `decay_steps` shape
    /// (the peers: 3e-5, constant).
    pub lr: f64,
    /// Steps over which the rate rises linearly to `lr` (step s trains at `lr`·(s + 1)/`warmup_steps`);
    /// 0: none (the peers).
    pub warmup_steps: u64,
    /// The step at which the rate, after the warm-up, has fallen along a half cosine to `lr_final`, and
    /// stays; 0: no decay, `lr` throughout (the peers). Counted from the run's first step, so a run's
    /// rate at each step does not depend on `steps`, which a resume may change.
    pub decay_steps: u64,
    /// The rate at and after `decay_steps`.
    pub lr_final: f64,
    /// The step at which the half cosine begins, so that the rate holds at `lr` from the end of the
    /// warm-up until then (a warm-up, stable, decay schedule: a short run keeps its full rate for most
    /// of its steps and settles at the end); 0: the cosine starts at the end of the warm-up.
    #[serde(skip_serializing_if = "is_zero")]
    pub decay_from: u64,
    /// AdamW (β1, β2) (the peers: PyTorch's default 0.9, 0.999).
    pub betas: [f64; 2],
    /// AdamW ε.
    pub eps: f64,
    /// AdamW decoupled weight decay (the peers: 0).
    pub weight_decay: f64,
    /// Windows per step (the peers: 300 for DSG, 640 for OHGesture; 32 here, for CPUs).
    pub batch: usize,
    /// Optimiser steps of the whole run (a resumed run continues up to this count).
    pub steps: u64,
    /// Probability, per sample and independently, of dropping the emotion embedding and of dropping the
    /// seed (PEERS.md §A.3).
    pub cond_mask_prob: f64,
    /// Probability of dropping the emotion embedding, where it should differ from the seed's
    /// `cond_mask_prob`; absent: `cond_mask_prob` for both (the peers). Every dropped emotion is a
    /// sample that does not learn its emotion's style; guidance needs only some.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub style_mask_prob: Option<f64>,
    /// Classifier-free guidance γ inside the loss (the paper's Algorithm 1, step 6): the x̂0 scored is
    /// γ·G(x_t, t, c) + (1 − γ)·G(x_t, t, c∅), c∅ without the emotion and the seed. 1 (the peers'
    /// code) scores G(c) alone; any other γ runs both branches, twice the work per step. A network
    /// trained so predicts x0 through the mix: sample it with the same `--guidance`.
    pub guidance: f32,
    /// Seed of the initial weights, the data order, the timesteps, the noise and the dropout masks.
    pub seed: u64,
    /// Steps between checkpoints (a checkpoint is also written at the last step and on stop).
    pub checkpoint_every: u64,
    /// Checkpoints kept under `checkpoints/` (the oldest are removed).
    pub keep_last: usize,
    /// Steps between validation losses (when validation windows are given).
    pub valid_every: u64,
    /// Validation windows used (the first ones of the validation source), with fixed t and noise.
    pub valid_windows: usize,
    /// Steps between lines of `log.jsonl`.
    pub log_every: u64,
    /// The network.
    pub model: ModelConfig,
}

impl Default for TrainConfig {
    fn default() -> Self {
        Self {
            lr: 3e-5,
            warmup_steps: 0,
            decay_steps: 0,
            lr_final: 0.0,
            decay_from: 0,
            betas: [0.9, 0.999],
            eps: 1e-8,
            weight_decay: 0.0,
            batch: 32,
            steps: 450_000,
            cond_mask_prob: 0.1,
            style_mask_prob: None,
            guidance: 1.0,
            seed: 0,
            checkpoint_every: 5000,
            keep_last: 3,
            valid_every: 1000,
            valid_windows: 256,
            log_every: 10,
            model: ModelConfig::default(),
        }
    }
}

impl TrainConfig {
    /// Reads and checks a `train.toml`; errors name the file and the field.
    pub fn read(path: &Path) -> Result<Self> {
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let config_err = |message: String| Error::Config { path: path.to_path_buf(), message };
        let config: Self = match legacy_table(&text).map_err(config_err)? {
            Some(table) => Self::deserialize(table),
            None => toml::from_str(&text), // keeps the line and column in its errors
        }
        .map_err(|e| config_err(e.to_string()))?;
        config.validate().map_err(|e| config_err(e.to_string()))?;
        Ok(config)
    }

    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("a training configuration always serialises")
    }

    /// What each step scores (see `guidance`).
    pub fn objective(&self) -> crate::Objective {
        crate::Objective { guidance: self.guidance }
    }

    /// Each condition's dropout probability in a training batch; the speech's is the network's
    /// (`model.speech_mask_prob`), since it decides what guidance's c∅ hears.
    pub fn dropout(&self) -> crate::Dropout {
        crate::Dropout {
            style: self.style_mask_prob.unwrap_or(self.cond_mask_prob),
            seed: self.cond_mask_prob,
            speech: self.model.speech_mask_prob,
        }
    }

    /// The learning rate of step `step` (0-based: the step that takes the weights from `step` to
    /// `step + 1` optimiser steps).
    pub fn lr_at(&self, step: u64) -> f64 {
        let warmup = self.warmup_steps;
        if step < warmup {
            return self.lr * (step + 1) as f64 / warmup as f64;
        }
        if self.decay_steps == 0 {
            return self.lr;
        }
        let start = warmup.max(self.decay_from);
        let progress = (step.saturating_sub(start) as f64 / (self.decay_steps - start) as f64).min(1.0);
        self.lr_final + (self.lr - self.lr_final) * 0.5 * (1.0 + (std::f64::consts::PI * progress).cos())
    }

    /// AdamW's hyper-parameters for step `step`, its rate from [`TrainConfig::lr_at`].
    pub fn adamw_at(&self, step: u64) -> AdamWConfig {
        let lr = self.lr_at(step);
        AdamWConfig { lr, betas: self.betas, eps: self.eps, weight_decay: self.weight_decay }
    }

    /// The fields that change a run's trajectory and differ between `self` and the configuration a run
    /// was started with (empty: resuming with `self` continues the run exactly). The schedule fields
    /// (`steps`, `checkpoint_every`, `keep_last`, `valid_every`, `valid_windows`, `log_every`) may change.
    pub fn trajectory_changes(&self, saved: &TrainConfig) -> Vec<&'static str> {
        let fields = [
            ("lr", self.lr != saved.lr),
            ("warmup_steps", self.warmup_steps != saved.warmup_steps),
            ("decay_steps", self.decay_steps != saved.decay_steps),
            ("lr_final", self.lr_final != saved.lr_final),
            ("decay_from", self.decay_from != saved.decay_from),
            ("betas", self.betas != saved.betas),
            ("eps", self.eps != saved.eps),
            ("weight_decay", self.weight_decay != saved.weight_decay),
            ("batch", self.batch != saved.batch),
            ("cond_mask_prob", self.cond_mask_prob != saved.cond_mask_prob),
            ("style_mask_prob", self.style_mask_prob != saved.style_mask_prob),
            ("guidance", self.guidance != saved.guidance),
            ("seed", self.seed != saved.seed),
            ("model", self.model != saved.model),
        ];
        fields.into_iter().filter(|(_, differs)| *differs).map(|(name, _)| name).collect()
    }

    /// Checks every field's range; the error names the field.
    pub fn validate(&self) -> Result<()> {
        let bad = |field: &str, why: String| Err(Error::Invalid(format!("{field}: {why}")));
        if !(self.lr.is_finite() && self.lr > 0.0) {
            return bad("lr", format!("{} must be a positive number", self.lr));
        }
        if !(self.lr_final.is_finite() && (0.0..=self.lr).contains(&self.lr_final)) {
            return bad("lr_final", format!("{} must be in [0, lr = {}]", self.lr_final, self.lr));
        }
        if self.decay_steps != 0 && self.decay_steps <= self.warmup_steps {
            let why = format!(
                "{} must be 0 (no decay) or above warmup_steps = {}",
                self.decay_steps, self.warmup_steps
            );
            return bad("decay_steps", why);
        }
        if self.decay_from != 0 && !(self.warmup_steps..self.decay_steps).contains(&self.decay_from) {
            let why = format!(
                "{} must be 0 (the end of the warm-up) or in [warmup_steps = {}, decay_steps = {})",
                self.decay_from, self.warmup_steps, self.decay_steps
            );
            return bad("decay_from", why);
        }
        if let Some(b) = self.betas.iter().find(|b| !(0.0..1.0).contains(*b)) {
            return bad("betas", format!("{b} must be in [0, 1)"));
        }
        if !(self.eps.is_finite() && self.eps > 0.0) {
            return bad("eps", format!("{} must be a positive number", self.eps));
        }
        if !(self.weight_decay.is_finite() && self.weight_decay >= 0.0) {
            return bad("weight_decay", format!("{} must be a non-negative number", self.weight_decay));
        }
        for (field, p) in
            [("cond_mask_prob", Some(self.cond_mask_prob)), ("style_mask_prob", self.style_mask_prob)]
        {
            if let Some(p) = p.filter(|p| !(0.0..=1.0).contains(p)) {
                return bad(field, format!("{p} must be in [0, 1]"));
            }
        }
        if !(self.guidance.is_finite() && self.guidance > 0.0 && self.guidance <= 10.0) {
            return bad("guidance", format!("{} must be in (0, 10]", self.guidance));
        }
        for (field, value) in [
            ("batch", self.batch as u64),
            ("checkpoint_every", self.checkpoint_every),
            ("keep_last", self.keep_last as u64),
            ("valid_every", self.valid_every),
            ("log_every", self.log_every),
        ] {
            if value == 0 {
                return bad(field, "must be at least 1".into());
            }
        }
        self.model.validate().map_err(|e| Error::Invalid(format!("model: {e}")))
    }
}

fn is_zero(v: &u64) -> bool {
    *v == 0
}

/// Files written before the schedule's length moved into the network's configuration (the checkpoint's
/// `config.toml`, which generation reads) name `diffusion_steps` at the top: such a file as a table with
/// the field moved under `[model]`; `None` for any other file.
fn legacy_table(text: &str) -> std::result::Result<Option<toml::Table>, String> {
    let Ok(mut table) = text.parse::<toml::Table>() else { return Ok(None) };
    let Some(steps) = table.remove("diffusion_steps") else { return Ok(None) };
    let model = table.entry("model").or_insert_with(|| toml::Table::new().into());
    let Some(model) = model.as_table_mut() else { return Err("model: expected a table".into()) };
    if let Some(inner) = model.get("diffusion_steps").filter(|inner| **inner != steps) {
        return Err(format!(
            "diffusion_steps = {steps} and model.diffusion_steps = {inner}: give it once, under [model]"
        ));
    }
    model.insert("diffusion_steps".into(), steps);
    Ok(Some(table))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_round_trip_and_bad_fields_are_named() {
        let c: TrainConfig = toml::from_str("").unwrap();
        assert_eq!(c, TrainConfig::default());
        assert_eq!((c.lr, c.betas, c.cond_mask_prob), (3e-5, [0.9, 0.999], 0.1));
        assert_eq!(toml::from_str::<TrainConfig>(&c.to_toml()).unwrap(), c);
        assert_eq!(c.dropout(), crate::Dropout { style: 0.1, seed: 0.1, speech: 0.0 }, "the peers'");
        let mut split = c.clone();
        (split.style_mask_prob, split.model.speech_mask_prob) = (Some(0.2), 0.1);
        assert_eq!(split.dropout(), crate::Dropout { style: 0.2, seed: 0.1, speech: 0.1 });
        assert_eq!(toml::from_str::<TrainConfig>(&split.to_toml()).unwrap(), split);
        assert_eq!(split.trajectory_changes(&c), ["style_mask_prob", "model"]);
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("train.toml");
        for (text, needle) in [
            ("lrr = 1e-4\n", "lrr"),
            ("batch = \"big\"\n", "batch"),
            ("batch = 0\n", "batch: must be at least 1"),
            ("betas = [0.9, 1.5]\n", "betas"),
            ("[model.network]\nlatnt = 3\n", "latnt"),
            ("diffusion_steps = 6000\n", "diffusion_steps 6000 must be in 1..=5000"),
            ("[model]\ndiffusion_steps = 0\n", "diffusion_steps 0 must be in 1..=5000"),
            ("diffusion_steps = 500\n[model]\ndiffusion_steps = 1000\n", "give it once"),
            ("guidance = 0\n", "guidance: 0 must be in (0, 10]"),
            ("lr = 1e-3\nlr_final = 2e-3\n", "lr_final: 0.002 must be in [0, lr = 0.001]"),
            ("warmup_steps = 10\ndecay_steps = 10\n", "decay_steps: 10 must be 0"),
            ("decay_steps = 100\ndecay_from = 100\n", "decay_from: 100 must be 0"),
            ("decay_from = 5\n", "decay_from: 5 must be 0"),
            ("style_mask_prob = 1.5\n", "style_mask_prob: 1.5 must be in [0, 1]"),
            ("[model]\nspeech_mask_prob = -0.1\n", "speech_mask_prob -0.1 must be in [0, 1]"),
        ] {
            std::fs::write(&path, text).unwrap();
            let err = TrainConfig::read(&path).unwrap_err().to_string();
            assert!(err.contains("train.toml") && err.contains(needle), "{text}: {err}");
        }
    }

    #[test]
    fn a_file_naming_the_schedule_at_the_top_still_reads() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("train.toml");
        std::fs::write(&path, "lr = 1e-3\ndiffusion_steps = 500\n[model]\nfps = 30.0\n").unwrap();
        let c = TrainConfig::read(&path).unwrap();
        assert_eq!((c.lr, c.model.diffusion_steps, c.model.fps), (1e-3, 500, 30.0));
        std::fs::write(&path, "diffusion_steps = 1000\n").unwrap();
        assert_eq!(TrainConfig::read(&path).unwrap(), TrainConfig::default());
        let written: toml::Table = toml::from_str(&TrainConfig::default().to_toml()).unwrap();
        assert!(!written.contains_key("diffusion_steps"));
        assert_eq!(written["model"]["diffusion_steps"].as_integer(), Some(1000));
    }

    #[test]
    fn the_rate_warms_up_linearly_then_falls_along_a_half_cosine() {
        let c =
            TrainConfig { lr: 1e-3, warmup_steps: 4, decay_steps: 104, lr_final: 1e-4, ..Default::default() };
        let close = |a: f64, b: f64| (a - b).abs() < 1e-15;
        assert!([2.5e-4, 5e-4, 7.5e-4, 1e-3].iter().enumerate().all(|(s, &lr)| close(c.lr_at(s as u64), lr)));
        assert!(close(c.lr_at(54), 1e-4 + 0.9e-3 * 0.5)); // half way down
        assert!(close(c.lr_at(104), 1e-4) && close(c.lr_at(10_000), 1e-4));
        assert!((5..104).all(|s| c.lr_at(s) < c.lr_at(s - 1)));
        let constant = TrainConfig::default();
        assert!([0, 1, 450_000].iter().all(|&s| constant.lr_at(s) == constant.lr));
        assert_eq!(c.adamw_at(54).lr, c.lr_at(54));
        // Held at the peak from the warm-up's end to `decay_from`, then the same half cosine, shorter.
        let held = TrainConfig { decay_from: 54, ..c.clone() };
        assert!((3..=54).all(|s| close(held.lr_at(s), 1e-3)));
        assert!(close(held.lr_at(79), 1e-4 + 0.9e-3 * 0.5) && close(held.lr_at(104), 1e-4));
        assert!((55..104).all(|s| held.lr_at(s) < held.lr_at(s - 1)));
        assert!(!held.to_toml().contains("decay_from = 0") && !c.to_toml().contains("decay_from"));
        assert_eq!(held.trajectory_changes(&c), ["decay_from"]);
    }
}
