//! The CPU engine.

use std::borrow::Cow;

use super::{check_finite, Engine};
use crate::{backward, huber_loss, params, AdamW, AdamWConfig, Objective, Result, Scratch, Tape};
use model::{Batch, Weights};

/// The CPU engine: [`Tape`], [`backward()`] and [`AdamW`] over [`Weights`], on reused buffers.
pub(crate) struct Cpu {
    weights: Weights,
    optimizer: AdamW,
    tape: Tape,
    scratch: Scratch,
    grads: Weights,
    d_out: Vec<f32>,
    objective: Objective,
}

impl Cpu {
    pub fn new(weights: Weights, optimizer: AdamW, objective: Objective) -> Self {
        let grads = params::zeros_like(&weights);
        Self {
            weights,
            optimizer,
            tape: Tape::default(),
            scratch: Scratch::default(),
            grads,
            d_out: Vec::new(),
            objective,
        }
    }

    /// The loss of `batch`, its forward pass recorded on the tape and its gradient in `d_out`.
    fn record(&mut self, batch: &Batch<'_>, x0: &[f32]) -> f64 {
        // The forward's products read the weights from panels packed once a step (as inference does),
        // not from a copy made in every product: the output layer alone runs once per sample.
        self.weights.pack();
        let out = self.tape.forward(&self.weights, batch);
        self.d_out.resize(out.len(), 0.0);
        let windows = batch.batch / self.objective.copies();
        huber_loss(out, x0, windows, self.objective, &mut self.d_out)
    }
}

/// A step's parallel regions run on one team of spinning threads (as a forward pass does): rayon's
/// sleeping workers cost a wake-up per region, and a small network's step has hundreds of them.
fn on_team<R>(f: impl FnOnce() -> R) -> R {
    model::team::run(rayon::current_num_threads(), f)
}

impl Engine for Cpu {
    fn step(&mut self, batch: &Batch<'_>, x0: &[f32], adamw: &AdamWConfig) -> Result<f64> {
        on_team(|| {
            let loss = check_finite(self.record(batch, x0), self.optimizer.step)?;
            backward(&self.weights, batch, &self.tape, &self.d_out, &mut self.grads, &mut self.scratch);
            self.optimizer.update(adamw, &mut self.weights, &mut self.grads);
            Ok(loss)
        })
    }

    fn loss(&mut self, batch: &Batch<'_>, x0: &[f32]) -> Result<f64> {
        Ok(on_team(|| self.record(batch, x0)))
    }

    fn steps(&self) -> u64 {
        self.optimizer.step
    }

    fn state(&self) -> (Cow<'_, Weights>, Cow<'_, AdamW>) {
        (Cow::Borrowed(&self.weights), Cow::Borrowed(&self.optimizer))
    }
}
