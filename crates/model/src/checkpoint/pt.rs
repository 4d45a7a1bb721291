//! PyTorch `.pt` files in the zip format of `torch.save` (torch ≥ 1.6): `<name>/data.pkl` holds the
//! pickled state dict, `<name>/data/<key>` the raw little-endian storages, which tensors may share
//! (DSG's two `pe` buffers are one storage).

use std::collections::HashMap;
use std::io::Read;
use std::path::Path;

use super::pickle::{self, PickleError, TensorRef, Value};
use crate::{Error, Result, Tensor, TensorMap};

/// What a `.pt` file holds: its state dict, and the other entries of a training checkpoint's dict.
#[derive(Debug, Clone, PartialEq)]
pub struct PtFile {
    pub tensors: TensorMap,
    /// The top-level entries beside the state dict (for example unilm WavLM's `cfg`), in file order;
    /// empty for a bare state dict.
    pub extras: Vec<(String, Value)>,
}

/// Reads a state dict from a `.pt` file, never executing its pickle.
pub fn read_pt(path: &Path) -> Result<TensorMap> {
    Ok(read_pt_file(path)?.tensors)
}

/// Reads a `.pt` file's state dict and the entries beside it, never executing its pickle.
pub fn read_pt_file(path: &Path) -> Result<PtFile> {
    let fmt = |message: String| Error::Format { path: path.to_path_buf(), message };
    let file = std::fs::File::open(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
    let file_bytes = file.metadata().map_err(|source| Error::Io { path: path.to_path_buf(), source })?.len();
    let mut zip = zip::ZipArchive::new(std::io::BufReader::new(file)).map_err(|e| {
        fmt(format!("not a torch.save zip archive ({e}); legacy pre-1.6 .pt files are not supported"))
    })?;
    let pkl_name = zip
        .file_names()
        .find(|n| *n == "data.pkl" || n.ends_with("/data.pkl"))
        .map(str::to_string)
        .ok_or_else(|| fmt("the archive has no data.pkl".into()))?;
    let prefix = pkl_name.strip_suffix("data.pkl").unwrap_or("").to_string();
    if let Ok(order) = read_entry(&mut zip, &format!("{prefix}byteorder"), None, 16) {
        if order.trim_ascii() != b"little" {
            return Err(fmt(format!("byte order '{}' is not supported", String::from_utf8_lossy(&order))));
        }
    }
    let pkl =
        read_entry(&mut zip, &pkl_name, None, file_bytes).map_err(|e| fmt(format!("{pkl_name}: {e}")))?;
    let value = pickle::unpickle(&pkl).map_err(|e| match e {
        PickleError::Forbidden(global) => Error::UnsafePickle { path: path.to_path_buf(), global },
        PickleError::Malformed(m) => fmt(format!("{pkl_name}: {m}")),
    })?;
    let (entries, extras) = split_checkpoint(value).map_err(fmt)?;
    let mut storages: HashMap<String, Vec<u8>> = HashMap::new();
    let mut tensors = TensorMap::new();
    for (name, t) in entries {
        if !storages.contains_key(&t.storage.key) {
            let entry = format!("{prefix}data/{}", t.storage.key);
            let size = storage_bytes(&t).map_err(|m| fmt(format!("{name}: {m}")))?;
            let bytes = read_entry(&mut zip, &entry, Some(size), file_bytes)
                .map_err(|e| fmt(format!("{entry}: {e}")))?;
            storages.insert(t.storage.key.clone(), bytes);
        }
        let tensor = materialise(&t, &storages[&t.storage.key]).map_err(|m| fmt(format!("{name}: {m}")))?;
        tensors.insert(name, tensor);
    }
    Ok(PtFile { tensors, extras })
}

/// The bytes of the storage behind `t`, as its element type and length say.
fn storage_bytes(t: &TensorRef) -> std::result::Result<u64, String> {
    let width = element_width(&t.storage.kind)?;
    (t.storage.numel as u64)
        .checked_mul(width as u64)
        .ok_or_else(|| format!("a storage of {} elements is beyond any file", t.storage.numel))
}

/// An archive member's bytes, at most `max_bytes` of them (what the caller can use, or the whole
/// file's size). With `expected`, a member of another size is refused before it is read. The sizes a
/// zip header declares are never trusted for an allocation: the buffer starts at most as large as the
/// archive itself, and a compressed member cannot expand past the size it declares.
fn read_entry<R: std::io::Read + std::io::Seek>(
    zip: &mut zip::ZipArchive<R>,
    name: &str,
    expected: Option<u64>,
    max_bytes: u64,
) -> std::io::Result<Vec<u8>> {
    let f = zip.by_name(name).map_err(std::io::Error::other)?;
    let declared = f.size();
    if let Some(want) = expected.filter(|&want| want != declared) {
        return Err(std::io::Error::other(format!("the member holds {declared} bytes, expected {want}")));
    }
    let limit = expected.unwrap_or(declared);
    let mut bytes = Vec::with_capacity(limit.min(max_bytes) as usize);
    f.take(limit).read_to_end(&mut bytes)?;
    if (bytes.len() as u64) < declared {
        return Err(std::io::Error::other(format!("truncated: {} of {declared} bytes", bytes.len())));
    }
    Ok(bytes)
}

type Entries = (Vec<(String, TensorRef)>, Vec<(String, Value)>);

/// A state dict's (name, tensor) pairs. For a training checkpoint (a dict with a `state_dict` or
/// `model` dict) those of that entry, and the checkpoint's other entries beside them.
fn split_checkpoint(value: Value) -> std::result::Result<Entries, String> {
    let Value::Dict(items) = value else { return Err("the pickle is not a dict of tensors".into()) };
    let is_state = |k: &Value, v: &Value| matches!((k, v), (Value::Str(k), Value::Dict(_)) if k == "state_dict" || k == "model");
    let Some(at) = items.iter().position(|(k, v)| is_state(k, v)) else {
        return Ok((state_dict_entries(items)?, Vec::new()));
    };
    let mut extras = Vec::new();
    let mut state = Vec::new();
    for (i, (k, v)) in items.into_iter().enumerate() {
        match (i == at, k, v) {
            (true, _, Value::Dict(inner)) => state = inner,
            (_, Value::Str(k), v) => extras.push((k, v)),
            _ => return Err("a checkpoint key is not a string".into()),
        }
    }
    Ok((state_dict_entries(state)?, extras))
}

/// The (name, tensor) pairs of a state dict's items.
fn state_dict_entries(items: Vec<(Value, Value)>) -> std::result::Result<Vec<(String, TensorRef)>, String> {
    items
        .into_iter()
        .map(|(k, v)| match (k, v) {
            (Value::Str(k), Value::Tensor(t)) => Ok((k, t)),
            (Value::Str(k), _) => Err(format!("entry '{k}' is not a tensor")),
            _ => Err("a state-dict key is not a string".into()),
        })
        .collect()
}

/// Bytes per element of a storage type this reader converts.
fn element_width(kind: &str) -> std::result::Result<usize, String> {
    match kind {
        "FloatStorage" => Ok(4),
        "DoubleStorage" => Ok(8),
        other => Err(format!("storage type {other} is not supported (float32 or float64 expected)")),
    }
}

/// Copies a strided view out of a storage into a contiguous f32 tensor.
fn materialise(t: &TensorRef, bytes: &[u8]) -> std::result::Result<Tensor, String> {
    let width = element_width(&t.storage.kind)?;
    if storage_bytes(t)? != bytes.len() as u64 {
        return Err(format!("storage holds {} bytes, expected {} elements", bytes.len(), t.storage.numel));
    }
    let overrun = || {
        format!("view {:?}/{:?} at {} overruns a storage of {}", t.shape, t.stride, t.offset, t.storage.numel)
    };
    let numel = t.shape.iter().try_fold(1usize, |n, &d| n.checked_mul(d)).ok_or_else(overrun)?;
    let last = t.shape.iter().zip(&t.stride).try_fold(t.offset, |end, (&n, &s)| {
        n.saturating_sub(1).checked_mul(s).and_then(|span| end.checked_add(span))
    });
    if numel > 0 && last.is_none_or(|last| last >= t.storage.numel) {
        return Err(overrun());
    }
    // Only a view that repeats elements (a zero stride) can be larger than its storage; state dicts
    // hold none, and refusing them keeps every allocation within the file's own size.
    if numel > t.storage.numel {
        return Err(format!(
            "a view of {numel} elements over a storage of {} repeats elements",
            t.storage.numel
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

    /// Views a hostile pickle could describe: none may allocate beyond the storage or overflow.
    #[test]
    fn views_larger_than_their_storage_are_refused() {
        let bytes: Vec<u8> = (0..6).flat_map(|i| (i as f32).to_le_bytes()).collect();
        let storage = StorageRef { kind: "FloatStorage".into(), key: "0".into(), numel: 6 };
        let view = |shape: Vec<usize>, stride: Vec<usize>| TensorRef {
            storage: storage.clone(),
            offset: 0,
            shape,
            stride,
        };
        let repeated = view(vec![1 << 30, 1 << 30], vec![0, 0]);
        assert!(materialise(&repeated, &bytes).unwrap_err().contains("repeats elements"));
        let overflowing = view(vec![usize::MAX, 3], vec![1, 1]);
        assert!(materialise(&overflowing, &bytes).unwrap_err().contains("overruns"));
        let huge_stride = view(vec![2], vec![usize::MAX]);
        assert!(materialise(&huge_stride, &bytes).unwrap_err().contains("overruns"));
        let huge_storage = StorageRef { numel: usize::MAX, ..storage.clone() };
        let t = TensorRef { storage: huge_storage, offset: 0, shape: vec![2], stride: vec![1] };
        assert!(storage_bytes(&t).unwrap_err().contains("beyond any file"));
    }
}
