//! Named f32 tensors as checkpoints hold them (PyTorch layout: C order, Linear weights `[out, in]`).

use std::collections::BTreeMap;

/// A dense f32 tensor in C (row-major) order.
#[derive(Debug, Clone, PartialEq)]
pub struct Tensor {
    pub shape: Vec<usize>,
    pub data: Vec<f32>,
}

impl Tensor {
    pub fn new(shape: Vec<usize>, data: Vec<f32>) -> Self {
        assert_eq!(shape.iter().product::<usize>(), data.len(), "shape {shape:?} does not fit the data");
        Self { shape, data }
    }
}

/// A state dict: parameter name → tensor, sorted by name.
pub type TensorMap = BTreeMap<String, Tensor>;
