//! What computes a training step ([`open`] one for a list of devices). The trainer owns the data order, the batches, the run folder and
//! the schedule of logs and checkpoints; an engine owns the network and the AdamW state, on the CPU
//! ([`Cpu`]: the hand-written tape) or on burn devices (`crate::on_burn::Burn`).

use std::borrow::Cow;

use crate::{backward, huber_loss, params, AdamW, AdamWConfig, Error, Result, Scratch, Tape};
use model::{Batch, DeviceSpec, Weights};

/// One network and its optimiser state, stepping on batches.
pub trait Engine {
    /// One AdamW step on `batch`, whose clean motion is `x0` `(B, F, features)`; returns the loss
    /// before the update. A loss that is not finite is an error and leaves the weights as they were.
    fn step(&mut self, batch: &Batch<'_>, x0: &[f32], adamw: &AdamWConfig) -> Result<f64>;

    /// The loss on `batch` without an update.
    fn loss(&mut self, batch: &Batch<'_>, x0: &[f32]) -> Result<f64>;

    /// Steps taken.
    fn steps(&self) -> u64;

    /// The weights and the optimiser state, for a checkpoint.
    fn state(&self) -> (Cow<'_, Weights>, Cow<'_, AdamW>);
}

/// The error of a non-finite loss at the step about to be taken.
pub(crate) fn check_finite(loss: f64, steps: u64) -> Result<f64> {
    if loss.is_finite() {
        Ok(loss)
    } else {
        Err(Error::NonFinite { step: steps + 1, loss })
    }
}

/// The CPU engine: [`Tape`], [`backward()`] and [`AdamW`] over [`Weights`], on reused buffers.
pub(crate) struct Cpu {
    weights: Weights,
    optimizer: AdamW,
    tape: Tape,
    scratch: Scratch,
    grads: Weights,
    d_out: Vec<f32>,
}

impl Cpu {
    pub fn new(weights: Weights, optimizer: AdamW) -> Self {
        let grads = params::zeros_like(&weights);
        Self {
            weights,
            optimizer,
            tape: Tape::default(),
            scratch: Scratch::default(),
            grads,
            d_out: Vec::new(),
        }
    }
}

impl Engine for Cpu {
    fn step(&mut self, batch: &Batch<'_>, x0: &[f32], adamw: &AdamWConfig) -> Result<f64> {
        let loss = check_finite(self.loss(batch, x0)?, self.optimizer.step)?;
        backward(&self.weights, batch, &self.tape, &self.d_out, &mut self.grads, &mut self.scratch);
        self.optimizer.update(adamw, &mut self.weights, &mut self.grads);
        Ok(loss)
    }

    fn loss(&mut self, batch: &Batch<'_>, x0: &[f32]) -> Result<f64> {
        let out = self.tape.forward(&self.weights, batch);
        self.d_out.resize(out.len(), 0.0);
        Ok(huber_loss(out, x0, batch.batch, &mut self.d_out))
    }

    fn steps(&self) -> u64 {
        self.optimizer.step
    }

    fn state(&self) -> (Cow<'_, Weights>, Cow<'_, AdamW>) {
        (Cow::Borrowed(&self.weights), Cow::Borrowed(&self.optimizer))
    }
}

/// The engine for `devices`, starting from `weights` and `optimizer`: the CPU tape for `[]` or `[cpu]`,
/// else burn on those devices, the batch split across them in order.
pub fn open(devices: &[DeviceSpec], weights: Weights, optimizer: AdamW) -> Result<Box<dyn Engine>> {
    match devices {
        [] | [DeviceSpec::Cpu] => Ok(Box::new(Cpu::new(weights, optimizer))),
        _ => on_burn(devices, weights, optimizer),
    }
}

#[cfg(feature = "burn")]
fn on_burn(devices: &[DeviceSpec], weights: Weights, optimizer: AdamW) -> Result<Box<dyn Engine>> {
    Ok(Box::new(crate::on_burn::Burn::new(devices, &weights, &optimizer)?))
}

#[cfg(not(feature = "burn"))]
fn on_burn(devices: &[DeviceSpec], _: Weights, _: AdamW) -> Result<Box<dyn Engine>> {
    let list: Vec<String> = devices.iter().map(DeviceSpec::to_string).collect();
    Err(Error::Invalid(format!(
        "device {}: this build trains on the cpu only (build with --features burn, or wgpu for GPUs)",
        list.join(",")
    )))
}
