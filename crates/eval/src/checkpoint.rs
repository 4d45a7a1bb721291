//! safetensors files with a JSON header in the metadata: named f64/f32 tensors, shape-checked on reading,
//! every error naming the file and the tensor or field.

use crate::nn::{Layer, Net, Shape};
use crate::{Error, Result};
use safetensors::{Dtype, SafeTensors};
use std::collections::HashMap;
use std::path::Path;

/// Collects tensors, then writes them atomically.
#[derive(Default)]
pub(crate) struct TensorWriter {
    tensors: Vec<(String, Dtype, Vec<usize>, Vec<u8>)>,
}

impl TensorWriter {
    pub fn f64(&mut self, name: &str, shape: Vec<usize>, data: &[f64]) {
        let bytes = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.tensors.push((name.to_string(), Dtype::F64, shape, bytes));
    }

    pub fn f32(&mut self, name: &str, shape: Vec<usize>, data: &[f32]) {
        let bytes = data.iter().flat_map(|x| x.to_le_bytes()).collect();
        self.tensors.push((name.to_string(), Dtype::F32, shape, bytes));
    }

    /// `prefix.{layer}.weight` and `.bias` of every layer with parameters (PyTorch shapes).
    pub fn net(&mut self, prefix: &str, net: &Net) {
        for (i, layer) in net.layers().iter().enumerate() {
            if let Some((w, b)) = layer.tensor_shapes() {
                let p = net.layer_params(i);
                let nw: usize = w.iter().product();
                self.f32(&format!("{prefix}.{i}.weight"), w, &p[..nw]);
                self.f32(&format!("{prefix}.{i}.bias"), b, &p[nw..]);
            }
        }
    }

    pub fn write(self, path: &Path, metadata: HashMap<String, String>) -> Result<()> {
        let what = path.display().to_string();
        let mut views = Vec::with_capacity(self.tensors.len());
        for (name, dtype, shape, bytes) in &self.tensors {
            let view = safetensors::tensor::TensorView::new(*dtype, shape.clone(), bytes)
                .map_err(|e| Error::input(format!("{what}: tensor '{name}'"), e.to_string()))?;
            views.push((name.clone(), view));
        }
        let bytes = safetensors::serialize(views, Some(metadata))
            .map_err(|e| Error::input(&what, format!("serialising: {e}")))?;
        Ok(fileio::write_atomic(path, &bytes)?)
    }
}

/// Reads tensors of a parsed file, checking dtype and shape.
pub(crate) struct TensorReader<'a> {
    path: &'a Path,
    file: SafeTensors<'a>,
    metadata: HashMap<String, String>,
}

impl<'a> TensorReader<'a> {
    pub fn parse(path: &'a Path, bytes: &'a [u8]) -> Result<Self> {
        let bad = |e: safetensors::SafeTensorError| {
            Error::input(path.display().to_string(), format!("not a safetensors checkpoint: {e}"))
        };
        let (_, meta) = SafeTensors::read_metadata(bytes).map_err(bad)?;
        let file = SafeTensors::deserialize(bytes).map_err(bad)?;
        Ok(Self { path, file, metadata: meta.metadata().clone().unwrap_or_default() })
    }

    /// An error about `field` of this file.
    pub fn error(&self, field: &str, message: impl Into<String>) -> Error {
        Error::input(format!("{}: {field}", self.path.display()), message)
    }

    pub fn metadata(&self, key: &str) -> Result<&str> {
        self.metadata.get(key).map(String::as_str).ok_or_else(|| self.error(key, "metadata entry missing"))
    }

    fn bytes(&self, name: &str, dtype: Dtype, shape: &[usize]) -> Result<&'a [u8]> {
        let t = self.file.tensor(name).map_err(|e| self.error(&format!("tensor '{name}'"), e.to_string()))?;
        if t.dtype() != dtype || t.shape() != shape {
            return Err(self.error(
                &format!("tensor '{name}'"),
                format!("is {:?} {:?}, expected {dtype:?} {shape:?}", t.dtype(), t.shape()),
            ));
        }
        Ok(t.data())
    }

    pub fn f64(&self, name: &str, shape: &[usize]) -> Result<Vec<f64>> {
        let data = self.bytes(name, Dtype::F64, shape)?;
        let v: Vec<f64> =
            data.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().expect("8 bytes"))).collect();
        self.finite(name, v.iter().all(|x| x.is_finite()))?;
        Ok(v)
    }

    pub fn f32(&self, name: &str, shape: &[usize]) -> Result<Vec<f32>> {
        let data = self.bytes(name, Dtype::F32, shape)?;
        let v: Vec<f32> =
            data.chunks_exact(4).map(|b| f32::from_le_bytes(b.try_into().expect("4 bytes"))).collect();
        self.finite(name, v.iter().all(|x| x.is_finite()))?;
        Ok(v)
    }

    fn finite(&self, name: &str, ok: bool) -> Result<()> {
        if ok {
            Ok(())
        } else {
            Err(self.error(&format!("tensor '{name}'"), "holds non-finite values"))
        }
    }

    /// The network written by [`TensorWriter::net`] for these layers and input shape.
    pub fn net(&self, prefix: &str, layers: Vec<Layer>, input: Shape) -> Result<Net> {
        let mut params = Vec::new();
        for (i, layer) in layers.iter().enumerate() {
            if let Some((w, b)) = layer.tensor_shapes() {
                params.extend(self.f32(&format!("{prefix}.{i}.weight"), &w)?);
                params.extend(self.f32(&format!("{prefix}.{i}.bias"), &b)?);
            }
        }
        Net::with_params(layers, input, params).map_err(|e| self.error(prefix, e.to_string()))
    }
}
