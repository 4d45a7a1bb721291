//! safetensors files of f32 tensors (PyTorch names and layout), read whole and written atomically.
//!
//! Written files are byte-for-byte a function of their content: the `safetensors` crate serialises the
//! `__metadata__` map in `HashMap` order, which changes from one process to the next, so we write the
//! header ourselves with the metadata sorted by key and the tensors sorted by name (the order the crate
//! itself lays out tensors of one dtype, so the data section is the same as its own).

use safetensors::{Dtype, SafeTensors};
use std::collections::BTreeMap;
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

/// Writes `tensors` as F32 safetensors with string `metadata` (any map or list of pairs; a later
/// duplicate key wins), atomically. Equal content gives equal bytes.
pub fn write_safetensors<K, V>(
    path: &Path,
    tensors: &TensorMap,
    metadata: impl IntoIterator<Item = (K, V)>,
) -> Result<()>
where
    K: Into<String>,
    V: Into<String>,
{
    let metadata: BTreeMap<String, String> =
        metadata.into_iter().map(|(k, v)| (k.into(), v.into())).collect();
    let bytes = serialise(tensors, &metadata)
        .map_err(|message| Error::Format { path: path.to_path_buf(), message })?;
    fileio::write_atomic(path, &bytes)?;
    Ok(())
}

/// The bytes of a safetensors file: the header length (u64 LE), the JSON header padded with spaces to
/// a multiple of 8 bytes (as the crate pads it), then each tensor's f32 LE data in name order.
fn serialise(
    tensors: &TensorMap,
    metadata: &BTreeMap<String, String>,
) -> std::result::Result<Vec<u8>, String> {
    let mut header = String::from("{");
    let mut entries = Vec::with_capacity(tensors.len() + 1);
    if !metadata.is_empty() {
        entries.push(format!("\"__metadata__\":{}", json(metadata)?));
    }
    let mut offset = 0usize;
    for (name, t) in tensors {
        let expected: usize = t.shape.iter().product();
        if expected != t.data.len() {
            return Err(format!("tensor '{name}' has shape {:?} but {} values", t.shape, t.data.len()));
        }
        let end = offset + 4 * t.data.len();
        let info =
            format!("{{\"dtype\":\"F32\",\"shape\":{},\"data_offsets\":[{offset},{end}]}}", json(&t.shape)?);
        entries.push(format!("{}:{info}", json(name)?));
        offset = end;
    }
    header.push_str(&entries.join(","));
    header.push('}');
    while !header.len().is_multiple_of(8) {
        header.push(' ');
    }
    let mut out = Vec::with_capacity(8 + header.len() + offset);
    out.extend_from_slice(&(header.len() as u64).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for t in tensors.values() {
        out.extend(t.data.iter().flat_map(|x| x.to_le_bytes()));
    }
    Ok(out)
}

/// JSON text of a header value (names, shapes, the metadata map), with serde_json's escaping.
fn json<T: serde::Serialize + ?Sized>(value: &T) -> std::result::Result<String, String> {
    serde_json::to_string(value).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn sample() -> TensorMap {
        let mut m = TensorMap::new();
        m.insert("a.weight".into(), Tensor::new(vec![2, 2], vec![1.0, -2.0, 3.5, 0.0]));
        m.insert("b".into(), Tensor::new(vec![1], vec![7.0]));
        m.insert("c \"quoted\"".into(), Tensor::new(vec![0], vec![]));
        m
    }

    #[test]
    fn round_trip_and_errors_name_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("w.safetensors");
        let m = sample();
        write_safetensors(&path, &m, HashMap::from([("k".to_string(), "v".to_string())])).unwrap();
        assert_eq!(read_safetensors(&path).unwrap(), m);
        let bytes = std::fs::read(&path).unwrap();
        let (_, meta) = SafeTensors::read_metadata(&bytes).unwrap();
        assert_eq!(meta.metadata().as_ref().unwrap()["k"], "v");
        std::fs::write(&path, b"garbage").unwrap();
        let err = read_safetensors(&path).unwrap_err().to_string();
        assert!(err.contains("w.safetensors") && err.contains("safetensors"), "{err}");
    }

    #[test]
    fn bytes_do_not_depend_on_metadata_order() {
        let pairs: Vec<(String, String)> = (0..16).map(|i| (format!("key{i}"), format!("v{i}"))).collect();
        let forward = serialise(&sample(), &pairs.iter().cloned().collect()).unwrap();
        // Maps built in different orders (and HashMaps, whose order is random per process) agree.
        for _ in 0..4 {
            let hashed: HashMap<String, String> = pairs.iter().rev().cloned().collect();
            let dir = tempfile::tempdir().unwrap();
            let path = dir.path().join("w.safetensors");
            write_safetensors(&path, &sample(), hashed).unwrap();
            assert_eq!(std::fs::read(&path).unwrap(), forward);
        }
    }

    #[test]
    fn the_data_section_is_laid_out_as_the_crate_lays_it_out() {
        let m = sample();
        let raw: Vec<(String, Vec<u8>, Vec<usize>)> = m
            .iter()
            .map(|(k, t)| (k.clone(), t.data.iter().flat_map(|x| x.to_le_bytes()).collect(), t.shape.clone()))
            .collect();
        let views: Vec<_> = raw
            .iter()
            .map(|(k, b, s)| {
                (k.as_str(), safetensors::tensor::TensorView::new(Dtype::F32, s.clone(), b).unwrap())
            })
            .collect();
        let theirs = safetensors::serialize(views, None).unwrap();
        // Without metadata there is no map whose order could differ: the files are identical.
        assert_eq!(serialise(&m, &BTreeMap::new()).unwrap(), theirs);
    }

    #[test]
    fn a_shape_that_disagrees_with_the_data_is_an_error() {
        let mut m = TensorMap::new();
        m.insert("x".into(), Tensor { shape: vec![3], data: vec![1.0] });
        let err = serialise(&m, &BTreeMap::new()).unwrap_err();
        assert!(err.contains("'x'") && err.contains("[3]"), "{err}");
    }
}
