//! PyTorch `.pt` files in the zip format of `torch.save` (torch ≥ 1.6): `<name>/data.pkl` holds the
//! pickled state dict, `<name>/data/<key>` the raw little-endian storages, which tensors may share
//! (DSG's two `pe` buffers are one storage).

use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

use super::pickle::{self, PickleError, TensorRef, Value};
use crate::{Error, Result, Tensor, TensorMap};

/// Reads a state dict from a `.pt` file, never executing its pickle.
pub fn read_pt(path: &Path) -> Result<TensorMap> {
    let fmt = |message: String| Error::Format { path: path.to_path_buf(), message };
    let file = std::fs::File::open(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
    let mut zip = zip::ZipArchive::new(std::io::BufReader::new(file)).map_err(|e| {
        fmt(format!("not a torch.save zip archive ({e}); legacy pre-1.6 .pt files are not supported"))
    })?;
    let pkl_name = zip
        .file_names()
        .find(|n| *n == "data.pkl" || n.ends_with("/data.pkl"))
        .map(str::to_string)
        .ok_or_else(|| fmt("the archive has no data.pkl".into()))?;
    let prefix = pkl_name.strip_suffix("data.pkl").unwrap_or("").to_string();
    if let Ok(order) = read_entry(&mut zip, &format!("{prefix}byteorder")) {
        if order.trim_ascii() != b"little" {
            return Err(fmt(format!("byte order '{}' is not supported", String::from_utf8_lossy(&order))));
        }
    }
    let pkl = read_entry(&mut zip, &pkl_name).map_err(|e| fmt(format!("{pkl_name}: {e}")))?;
    let value = pickle::unpickle(&pkl).map_err(|e| match e {
        PickleError::Forbidden(global) => Error::UnsafePickle { path: path.to_path_buf(), global },
        PickleError::Malformed(m) => fmt(format!("{pkl_name}: {m}")),
    })?;
    let entries = state_dict_entries(value).map_err(fmt)?;
    let mut storages: HashMap<String, Vec<u8>> = HashMap::new();
    let mut out = TensorMap::new();
    for (name, t) in entries {
        if !storages.contains_key(&t.storage.key) {
            let entry = format!("{prefix}data/{}", t.storage.key);
            let bytes = read_entry(&mut zip, &entry).map_err(|e| fmt(format!("{entry}: {e}")))?;
            storages.insert(t.storage.key.clone(), bytes);
        }
        let tensor = materialise(&t, &storages[&t.storage.key]).map_err(|m| fmt(format!("{name}: {m}")))?;
        out.insert(name, tensor);
    }
    Ok(out)
}

fn read_entry<R: std::io::Read + std::io::Seek>(
    zip: &mut zip::ZipArchive<R>,
    name: &str,
) -> std::io::Result<Vec<u8>> {
    let mut f = zip.by_name(name).map_err(std::io::Error::other)?;
    let mut bytes = Vec::with_capacity(f.size() as usize);
    f.read_to_end(&mut bytes)?;
    Ok(bytes)
}

/// The (name, tensor) pairs of a state dict, or of the `state_dict` / `model` entry of a training
/// checkpoint dict.
fn state_dict_entries(value: Value) -> std::result::Result<Vec<(String, TensorRef)>, String> {
    let Value::Dict(items) = value else { return Err("the pickle is not a dict of tensors".into()) };
    let nested = items.iter().find_map(|(k, v)| match (k, v) {
        (Value::Str(k), Value::Dict(_)) if k == "state_dict" || k == "model" => Some(v.clone()),
        _ => None,
    });
    if let Some(inner) = nested {
        return state_dict_entries(inner);
    }
    items
        .into_iter()
        .map(|(k, v)| match (k, v) {
            (Value::Str(k), Value::Tensor(t)) => Ok((k, t)),
            (Value::Str(k), _) => Err(format!("entry '{k}' is not a tensor")),
            _ => Err("a state-dict key is not a string".into()),
        })
        .collect()
}

/// Copies a strided view out of a storage into a contiguous f32 tensor.
fn materialise(t: &TensorRef, bytes: &[u8]) -> std::result::Result<Tensor, String> {
    let width = match t.storage.kind.as_str() {
        "FloatStorage" => 4,
        "DoubleStorage" => 8,
        other => return Err(format!("storage type {other} is not supported (float32 or float64 expected)")),
    };
    if bytes.len() != t.storage.numel * width {
        return Err(format!("storage holds {} bytes, expected {} elements", bytes.len(), t.storage.numel));
    }
    let numel: usize = t.shape.iter().product();
    let last =
        t.offset + t.shape.iter().zip(&t.stride).map(|(&n, &s)| n.saturating_sub(1) * s).sum::<usize>();
    if numel > 0 && last >= t.storage.numel {
        return Err(format!(
            "view {:?}/{:?} at {} overruns a storage of {}",
            t.shape, t.stride, t.offset, t.storage.numel
        ));
    }
    let read = |i: usize| -> f32 {
        let b = &bytes[i * width..(i + 1) * width];
        match width {
            4 => f32::from_le_bytes(b.try_into().unwrap()),
            _ => f64::from_le_bytes(b.try_into().unwrap()) as f32,
        }
    };
    let contiguous = t
        .shape
        .iter()
        .zip(&t.stride)
        .rev()
        .try_fold(1usize, |want, (&n, &s)| (n == 1 || s == want).then_some(want * n));
    if contiguous.is_some() {
        return Ok(Tensor::new(t.shape.clone(), (t.offset..t.offset + numel).map(read).collect()));
    }
    let mut data = Vec::with_capacity(numel);
    let mut index = vec![0usize; t.shape.len()];
    for _ in 0..numel {
        let at = t.offset + index.iter().zip(&t.stride).map(|(i, s)| i * s).sum::<usize>();
        data.push(read(at));
        for d in (0..index.len()).rev() {
            index[d] += 1;
            if index[d] < t.shape[d] {
                break;
            }
            index[d] = 0;
        }
    }
    Ok(Tensor::new(t.shape.clone(), data))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::checkpoint::pickle::StorageRef;

    #[test]
    fn strided_views_are_gathered() {
        let bytes: Vec<u8> = (0..6).flat_map(|i| (i as f32).to_le_bytes()).collect();
        let storage = StorageRef { kind: "FloatStorage".into(), key: "0".into(), numel: 6 };
        let transposed =
            TensorRef { storage: storage.clone(), offset: 0, shape: vec![3, 2], stride: vec![1, 3] };
        assert_eq!(materialise(&transposed, &bytes).unwrap().data, vec![0., 3., 1., 4., 2., 5.]);
        let tail = TensorRef { storage: storage.clone(), offset: 4, shape: vec![2], stride: vec![1] };
        assert_eq!(materialise(&tail, &bytes).unwrap().data, vec![4., 5.]);
        let over = TensorRef { storage, offset: 5, shape: vec![2], stride: vec![1] };
        assert!(materialise(&over, &bytes).unwrap_err().contains("overruns"));
    }
}
