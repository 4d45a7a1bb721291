//! A sequential network over `(channels, frames)` activations with one flat f32 parameter vector.

use super::layers::{self, Conv};
use crate::{Error, Result};
use rayon::prelude::*;
use splitmix::SplitMix64;

/// One layer. `Linear` flattens its input (channel-major, like `torch.flatten`) and outputs `(cout, 1)`;
/// `Reshape` turns `(n, 1)` into `(channels, n / channels)` (the decoder's `view(-1, 4, frames)`).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
pub enum Layer {
    Conv1d(Conv),
    ConvTranspose1d(Conv),
    Linear { cin: usize, cout: usize },
    LeakyRelu { slope: f32 },
    Reshape { channels: usize },
}

/// Activation shape: channels × frames.
pub type Shape = (usize, usize);

impl Layer {
    /// Weights then biases.
    pub fn params(&self) -> usize {
        match *self {
            Layer::Conv1d(c) | Layer::ConvTranspose1d(c) => c.weights() + c.cout,
            Layer::Linear { cin, cout } => cin * cout + cout,
            Layer::LeakyRelu { .. } | Layer::Reshape { .. } => 0,
        }
    }

    /// The output shape for an input shape, or why the layer does not fit it.
    pub fn output(&self, (c, t): Shape) -> std::result::Result<Shape, String> {
        let fits = |cin: usize| {
            if cin == c {
                Ok(())
            } else {
                Err(format!("{self:?} expects {cin} input channels, got {c}"))
            }
        };
        match *self {
            Layer::Conv1d(k) => {
                fits(k.cin)?;
                let t = k.conv_frames(t).filter(|&n| n > 0);
                Ok((k.cout, t.ok_or_else(|| format!("{self:?} needs more than {t:?} frames"))?))
            }
            Layer::ConvTranspose1d(k) => {
                fits(k.cin)?;
                Ok((k.cout, k.transposed_frames(t).ok_or_else(|| format!("{self:?} has no output"))?))
            }
            Layer::Linear { cin, cout } if cin == c * t => Ok((cout, 1)),
            Layer::Linear { cin, .. } => Err(format!("{self:?} expects {cin} inputs, got {c} × {t}")),
            Layer::LeakyRelu { .. } => Ok((c, t)),
            Layer::Reshape { channels } if channels > 0 && (c * t) % channels == 0 => {
                Ok((channels, c * t / channels))
            }
            Layer::Reshape { .. } => Err(format!("{self:?} cannot split {c} × {t} values")),
        }
    }

    /// Shapes of the weight and bias tensors (PyTorch layouts), if the layer has parameters.
    pub fn tensor_shapes(&self) -> Option<(Vec<usize>, Vec<usize>)> {
        match *self {
            Layer::Conv1d(c) => Some((vec![c.cout, c.cin, c.kernel], vec![c.cout])),
            Layer::ConvTranspose1d(c) => Some((vec![c.cin, c.cout, c.kernel], vec![c.cout])),
            Layer::Linear { cin, cout } => Some((vec![cout, cin], vec![cout])),
            _ => None,
        }
    }

    /// PyTorch's default init bound `1 / √fan_in` (for weights and biases alike).
    fn init_bound(&self) -> f32 {
        let fan_in = match *self {
            Layer::Conv1d(c) => c.cin * c.kernel,
            Layer::ConvTranspose1d(c) => c.cout * c.kernel,
            Layer::Linear { cin, .. } => cin,
            _ => 1,
        };
        1.0 / (fan_in as f32).sqrt()
    }

    fn forward(&self, p: &[f32], x: &[f32], (_, tin): Shape, (_, tout): Shape) -> Vec<f32> {
        match *self {
            Layer::Conv1d(c) => c.conv_forward(p, x, tin, tout),
            Layer::ConvTranspose1d(c) => c.transposed_forward(p, x, tin, tout),
            Layer::Linear { cout, .. } => layers::linear_forward(p, x, cout),
            Layer::LeakyRelu { slope } => layers::leaky_relu_forward(x, slope),
            Layer::Reshape { .. } => x.to_vec(),
        }
    }

    fn backward(&self, p: &[f32], g: &mut [f32], x: &[f32], dy: &[f32], (_, tin): Shape) -> Vec<f32> {
        match *self {
            Layer::Conv1d(c) => c.conv_backward(p, g, x, dy, tin),
            Layer::ConvTranspose1d(c) => c.transposed_backward(p, g, x, dy, tin),
            Layer::Linear { .. } => layers::linear_backward(p, g, x, dy),
            Layer::LeakyRelu { slope } => layers::leaky_relu_backward(x, dy, slope),
            Layer::Reshape { .. } => dy.to_vec(),
        }
    }
}

/// A checked stack of layers with its parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct Net {
    layers: Vec<Layer>,
    /// `shapes[i]` is layer `i`'s input shape; the last entry is the output shape.
    shapes: Vec<Shape>,
    offsets: Vec<usize>,
    pub params: Vec<f32>,
}

/// Samples per gradient task: the batch is split into fixed chunks whose gradients are summed in order,
/// so results do not depend on the thread count.
const CHUNK: usize = 8;

impl Net {
    /// Checks that the layers chain from `input` and initialises them as PyTorch does, from `seed`.
    pub fn new(layers: Vec<Layer>, input: Shape, seed: u64) -> Result<Self> {
        let mut net = Self::shaped(layers, input)?;
        let mut rng = SplitMix64::new(seed);
        for (layer, &at) in net.layers.iter().zip(&net.offsets) {
            let bound = layer.init_bound();
            net.params[at..at + layer.params()].iter_mut().for_each(|p| *p = rng.symmetric_f32(bound));
        }
        Ok(net)
    }

    /// The network with the given parameters (length checked).
    pub fn with_params(layers: Vec<Layer>, input: Shape, params: Vec<f32>) -> Result<Self> {
        let mut net = Self::shaped(layers, input)?;
        if params.len() != net.params.len() {
            return Err(Error::input(
                "network",
                format!("{} parameters given, the layers need {}", params.len(), net.params.len()),
            ));
        }
        net.params = params;
        Ok(net)
    }

    fn shaped(layers: Vec<Layer>, input: Shape) -> Result<Self> {
        let mut shapes = vec![input];
        let mut offsets = Vec::with_capacity(layers.len());
        let mut count = 0;
        for (i, layer) in layers.iter().enumerate() {
            let next = layer.output(shapes[i]).map_err(|m| Error::input(format!("layer {i}"), m))?;
            shapes.push(next);
            offsets.push(count);
            count += layer.params();
        }
        Ok(Self { layers, shapes, offsets, params: vec![0.0; count] })
    }

    pub fn layers(&self) -> &[Layer] {
        &self.layers
    }

    pub fn input_shape(&self) -> Shape {
        self.shapes[0]
    }

    /// The output shape after the first `layers` layers.
    pub fn shape_after(&self, layers: usize) -> Shape {
        self.shapes[layers]
    }

    /// Parameters of layer `i` (weights then bias).
    pub fn layer_params(&self, i: usize) -> &[f32] {
        &self.params[self.offsets[i]..self.offsets[i] + self.layers[i].params()]
    }

    /// Runs layers `range` on `x` (shape `shape_after(range.start)`).
    pub fn forward_range(&self, x: &[f32], range: std::ops::Range<usize>) -> Vec<f32> {
        let mut a = x.to_vec();
        for i in range {
            a = self.layers[i].forward(self.layer_params(i), &a, self.shapes[i], self.shapes[i + 1]);
        }
        a
    }

    /// Every activation of a full pass: the input first, the output last.
    pub fn forward_all(&self, x: &[f32]) -> Vec<Vec<f32>> {
        let mut acts = vec![x.to_vec()];
        for (i, layer) in self.layers.iter().enumerate() {
            let y = layer.forward(self.layer_params(i), &acts[i], self.shapes[i], self.shapes[i + 1]);
            acts.push(y);
        }
        acts
    }

    /// Back-propagates `dy` (gradient at the output) through the pass `acts`, adding parameter gradients
    /// into `grad`; returns the gradient at the input.
    pub fn backward(&self, acts: &[Vec<f32>], dy: Vec<f32>, grad: &mut [f32]) -> Vec<f32> {
        let mut d = dy;
        for (i, layer) in self.layers.iter().enumerate().rev() {
            let (at, n) = (self.offsets[i], layer.params());
            d = layer.backward(self.layer_params(i), &mut grad[at..at + n], &acts[i], &d, self.shapes[i]);
        }
        d
    }

    /// Sum of per-sample losses and their parameter gradient over `batch` (sample indices). `loss(i, out)`
    /// returns sample `i`'s loss and its gradient at the output `out`.
    pub fn batch_gradient<F>(&self, inputs: &[&[f32]], loss: F) -> (f64, Vec<f32>)
    where
        F: Fn(usize, &[f32]) -> (f64, Vec<f32>) + Sync,
    {
        let parts: Vec<(f64, Vec<f32>)> = (0..inputs.len())
            .collect::<Vec<_>>()
            .par_chunks(CHUNK)
            .map(|chunk| {
                let mut grad = vec![0.0; self.params.len()];
                let mut total = 0.0;
                for &i in chunk {
                    let acts = self.forward_all(inputs[i]);
                    let (l, dy) = loss(i, acts.last().expect("input activation"));
                    total += l;
                    self.backward(&acts, dy, &mut grad);
                }
                (total, grad)
            })
            .collect();
        let mut grad = vec![0.0; self.params.len()];
        let mut total = 0.0;
        for (l, g) in parts {
            total += l;
            grad.iter_mut().zip(&g).for_each(|(a, b)| *a += b);
        }
        (total, grad)
    }
}
