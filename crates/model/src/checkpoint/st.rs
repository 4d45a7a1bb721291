//! safetensors files of f32 tensors (PyTorch names and layout), read whole and written atomically.

use safetensors::{tensor::TensorView, Dtype, SafeTensors};
use std::collections::HashMap;
use std::path::Path;

use crate::{Error, Result, Tensor, TensorMap};

/// Reads every tensor of a safetensors file as f32 (F64 is narrowed; other dtypes are an error).
pub fn read_safetensors(path: &Path) -> Result<TensorMap> {
    let fmt = |message: String| Error::Format { path: path.to_path_buf(), message };
    let bytes = std::fs::read(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
    let st = SafeTensors::deserialize(&bytes).map_err(|e| fmt(format!("not a safetensors file: {e}")))?;
    let mut out = TensorMap::new();
    for (name, view) in st.tensors() {
        let raw = view.data();
        let data: Vec<f32> = match view.dtype() {
            Dtype::F32 => raw.chunks_exact(4).map(|b| f32::from_le_bytes(b.try_into().unwrap())).collect(),
            Dtype::F64 => {
                raw.chunks_exact(8).map(|b| f64::from_le_bytes(b.try_into().unwrap()) as f32).collect()
            }
            other => return Err(fmt(format!("tensor '{name}' has dtype {other:?}; F32 or F64 expected"))),
        };
        out.insert(name, Tensor::new(view.shape().to_vec(), data));
    }
    Ok(out)
}

/// Writes `tensors` as F32 safetensors with string `metadata`, atomically.
pub fn write_safetensors(path: &Path, tensors: &TensorMap, metadata: HashMap<String, String>) -> Result<()> {
    let bytes: Vec<(String, Vec<u8>, Vec<usize>)> = tensors
        .iter()
        .map(|(k, t)| (k.clone(), t.data.iter().flat_map(|x| x.to_le_bytes()).collect(), t.shape.clone()))
        .collect();
    let views = bytes
        .iter()
        .map(|(k, b, shape)| Ok((k.as_str(), TensorView::new(Dtype::F32, shape.clone(), b)?)))
        .collect::<std::result::Result<Vec<_>, safetensors::SafeTensorError>>();
    let fmt =
        |e: safetensors::SafeTensorError| Error::Format { path: path.to_path_buf(), message: e.to_string() };
    let serialised = safetensors::serialize(views.map_err(fmt)?, Some(metadata)).map_err(fmt)?;
    fileio::write_atomic(path, &serialised)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn round_trip_and_errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("w.safetensors");
        let mut m = TensorMap::new();
        m.insert("a.weight".into(), Tensor::new(vec![2, 2], vec![1.0, -2.0, 3.5, 0.0]));
        m.insert("b".into(), Tensor::new(vec![1], vec![7.0]));
        write_safetensors(&path, &m, HashMap::from([("k".into(), "v".into())])).unwrap();
        assert_eq!(read_safetensors(&path).unwrap(), m);
        std::fs::write(&path, b"garbage").unwrap();
        let err = read_safetensors(&path).unwrap_err().to_string();
        assert!(err.contains("w.safetensors") && err.contains("safetensors"), "{err}");
    }
}
