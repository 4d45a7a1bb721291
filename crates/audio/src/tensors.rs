//! A network's f32 tensors by canonical name (each network's [`Naming`]), read from safetensors.

use crate::{Error, Result};
use safetensors::{Dtype, SafeTensors};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One f32 tensor in PyTorch's (C order) layout.
#[derive(Debug, Clone, PartialEq)]
pub struct Tensor {
    pub shape: Vec<usize>,
    pub data: Vec<f32>,
}

/// The tensors of one weights file, keyed by canonical name. [`TensorMap::take`] hands each one out once
/// and checks its shape; [`TensorMap::leftover`] lists what the model did not use.
#[derive(Debug)]
pub struct TensorMap {
    path: PathBuf,
    naming: Naming,
    tensors: BTreeMap<String, Tensor>,
}

/// How a network's checkpoints name their tensors.
#[derive(Debug, Clone, Copy)]
pub struct Naming {
    /// The network, for messages ("WavLM", "Whisper").
    pub network: &'static str,
    /// A file's tensor name → the name the network takes it by.
    pub canonical: fn(&str) -> String,
}

impl TensorMap {
    /// Tensors from any reader (a PyTorch `.pt` reader, tests), renamed by `naming`.
    pub fn from_named(
        path: &Path,
        named: impl IntoIterator<Item = (String, Tensor)>,
        naming: Naming,
    ) -> Result<Self> {
        let mut tensors = BTreeMap::new();
        for (name, tensor) in named {
            let key = (naming.canonical)(&name);
            if tensors.insert(key.clone(), tensor).is_some() {
                return Err(Error::Weights {
                    path: path.to_owned(),
                    what: format!("two tensors are named {key}"),
                });
            }
        }
        Ok(Self { path: path.to_owned(), naming, tensors })
    }

    /// Reads a `.safetensors` file (f32, f16 or bf16 tensors; all become f32).
    pub fn from_safetensors(path: &Path, naming: Naming) -> Result<Self> {
        let bad = |what: String| Error::Weights { path: path.to_owned(), what };
        let file = std::fs::File::open(path).map_err(|source| Error::Io { path: path.to_owned(), source })?;
        // SAFETY: the map is read-only and lives only inside this function; the file is not expected to
        // change while it is read (a concurrent writer could at worst produce garbage values).
        let map = unsafe { memmap2::Mmap::map(&file) }
            .map_err(|source| Error::Io { path: path.to_owned(), source })?;
        let st = SafeTensors::deserialize(&map).map_err(|e| bad(format!("not a safetensors file: {e}")))?;
        let mut named = Vec::new();
        for (name, view) in st.tensors() {
            let data =
                to_f32(view.dtype(), view.data()).map_err(|what| bad(format!("tensor {name}: {what}")))?;
            named.push((name, Tensor { shape: view.shape().to_vec(), data }));
        }
        Self::from_named(path, named, naming)
    }

    pub fn contains(&self, name: &str) -> bool {
        self.tensors.contains_key(name)
    }
}

/// Where a network gets its parameters from, by canonical name and expected shape.
pub trait TensorSource {
    /// The file (for messages).
    fn path(&self) -> &Path;
    /// The tensor `name` with exactly `shape`, or an error naming both.
    fn take(&mut self, name: &str, shape: &[usize]) -> Result<Vec<f32>>;
    /// Like [`TensorSource::take`], `None` when the source has no such tensor.
    fn take_optional(&mut self, name: &str, shape: &[usize]) -> Result<Option<Vec<f32>>>;
    /// Names not taken yet.
    fn leftover(&self) -> Vec<String>;
}

impl TensorSource for TensorMap {
    fn path(&self) -> &Path {
        &self.path
    }

    /// Removes the tensor `name` (canonical) and checks its shape.
    fn take(&mut self, name: &str, shape: &[usize]) -> Result<Vec<f32>> {
        let tensor = self.tensors.remove(name).ok_or_else(|| Error::Weights {
            path: self.path.clone(),
            what: format!(
                "missing tensor {name} (shape {shape:?}); is this a {} checkpoint of this configuration?",
                self.naming.network
            ),
        })?;
        if tensor.shape != shape {
            return Err(Error::Weights {
                path: self.path.clone(),
                what: format!(
                    "tensor {name} has shape {:?}, the configuration needs {shape:?}",
                    tensor.shape
                ),
            });
        }
        Ok(tensor.data)
    }

    fn take_optional(&mut self, name: &str, shape: &[usize]) -> Result<Option<Vec<f32>>> {
        if self.contains(name) {
            self.take(name, shape).map(Some)
        } else {
            Ok(None)
        }
    }

    fn leftover(&self) -> Vec<String> {
        self.tensors.keys().cloned().collect()
    }
}

/// Deterministic pseudo-random parameters of any requested shape (for benchmarks and tests of the
/// machinery, never for features): uniform in ±1/√fan_in, layer-norm weights and weight-norm gains near 1.
#[derive(Debug, Clone)]
pub struct RandomTensors {
    rng: splitmix::SplitMix64,
    path: PathBuf,
}

impl RandomTensors {
    pub fn new(seed: u64) -> Self {
        let rng = splitmix::SplitMix64::new(seed ^ splitmix::GAMMA);
        Self { rng, path: PathBuf::from(format!("<random seed {seed}>")) }
    }

    /// Uniform in [−1, 1).
    fn next(&mut self) -> f32 {
        self.rng.symmetric_f32(1.0)
    }
}

impl TensorSource for RandomTensors {
    fn path(&self) -> &Path {
        &self.path
    }

    fn take(&mut self, name: &str, shape: &[usize]) -> Result<Vec<f32>> {
        let n: usize = shape.iter().product();
        let near_one = name.ends_with("norm.weight") || name.ends_with("weight_g");
        let scale =
            if shape.len() >= 2 { 1.0 / (shape[1..].iter().product::<usize>() as f32).sqrt() } else { 0.1 };
        Ok((0..n).map(|_| if near_one { 1.0 + 0.1 * self.next() } else { scale * self.next() }).collect())
    }

    fn take_optional(&mut self, name: &str, shape: &[usize]) -> Result<Option<Vec<f32>>> {
        self.take(name, shape).map(Some)
    }

    fn leftover(&self) -> Vec<String> {
        Vec::new()
    }
}

fn to_f32(dtype: Dtype, bytes: &[u8]) -> std::result::Result<Vec<f32>, String> {
    let words = |n: usize| bytes.chunks_exact(n);
    match dtype {
        Dtype::F32 => Ok(words(4).map(|b| f32::from_le_bytes([b[0], b[1], b[2], b[3]])).collect()),
        Dtype::BF16 => {
            Ok(words(2).map(|b| f32::from_bits((u16::from_le_bytes([b[0], b[1]]) as u32) << 16)).collect())
        }
        Dtype::F16 => Ok(words(2).map(|b| f16_to_f32(u16::from_le_bytes([b[0], b[1]]))).collect()),
        other => Err(format!("dtype {other:?} is not a float type")),
    }
}

/// IEEE half → single (subnormals, infinities and NaN included).
fn f16_to_f32(h: u16) -> f32 {
    let sign = ((h >> 15) as u32) << 31;
    let exp = ((h >> 10) & 0x1f) as u32;
    let frac = (h & 0x3ff) as u32;
    let bits = match (exp, frac) {
        (0, 0) => sign,
        (0, f) => {
            return f32::from_bits(sign) + (f as f32) * 2f32.powi(-24) * if sign != 0 { -1.0 } else { 1.0 }
        }
        (0x1f, f) => sign | 0x7f80_0000 | (f << 13),
        (e, f) => sign | ((e + 112) << 23) | (f << 13),
    };
    f32::from_bits(bits)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wavlm::NAMING;

    #[test]
    fn random_tensors_are_deterministic_and_scaled() {
        let a = RandomTensors::new(7).take("x.weight", &[4, 100]).unwrap();
        assert_eq!(a, RandomTensors::new(7).take("x.weight", &[4, 100]).unwrap());
        assert!(a.iter().all(|v| v.abs() <= 0.1) && a.iter().any(|v| v.abs() > 0.05));
        let ln = RandomTensors::new(7).take("a.layer_norm.weight", &[8]).unwrap();
        assert!(ln.iter().all(|v| (v - 1.0).abs() <= 0.1));
    }

    #[test]
    fn half_precision_converts() {
        assert_eq!(f16_to_f32(0x3c00), 1.0);
        assert_eq!(f16_to_f32(0xc000), -2.0);
        assert_eq!(f16_to_f32(0x0001), 2f32.powi(-24));
        assert!(f16_to_f32(0x7c00).is_infinite());
    }

    #[test]
    fn take_checks_names_and_shapes() {
        let t = Tensor { shape: vec![2], data: vec![1.0, 2.0] };
        let mut m =
            TensorMap::from_named(Path::new("w.safetensors"), [("mask_emb".to_string(), t)], NAMING).unwrap();
        assert!(m.take("masked_spec_embed", &[3]).unwrap_err().to_string().contains("shape [2]"));
        let mut m = TensorMap::from_named(
            Path::new("w.safetensors"),
            [("mask_emb".to_string(), Tensor { shape: vec![2], data: vec![1.0, 2.0] })],
            NAMING,
        )
        .unwrap();
        assert_eq!(m.take("masked_spec_embed", &[2]).unwrap(), vec![1.0, 2.0]);
        assert!(m.take("masked_spec_embed", &[2]).unwrap_err().to_string().contains("missing tensor"));
    }
}
