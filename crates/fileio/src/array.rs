use crate::{Error, Result};
use npyz::WriterBuilder;
use std::fs::File;
use std::io::{BufReader, Read};
use std::path::{Path, PathBuf};

/// An n-dimensional array in C (row-major) order. `shape` is in elements, outermost first.
#[derive(Debug, Clone, PartialEq)]
pub struct Array<T> {
    pub shape: Vec<usize>,
    pub data: Vec<T>,
}

impl<T> Array<T> {
    pub fn new(shape: Vec<usize>, data: Vec<T>) -> Self {
        assert_eq!(shape.iter().product::<usize>(), data.len(), "shape {shape:?} does not fit the data");
        Self { shape, data }
    }

    /// Number of rows (the first axis); 1 for a 0-d scalar.
    pub fn rows(&self) -> usize {
        self.shape.first().copied().unwrap_or(1)
    }

    /// Elements per row (the product of all axes but the first).
    pub fn row_len(&self) -> usize {
        self.shape.iter().skip(1).product()
    }

    pub fn row(&self, i: usize) -> &[T] {
        let n = self.row_len();
        &self.data[i * n..(i + 1) * n]
    }
}

impl<T: Copy> Array<T> {
    /// The single value of a 0-d (or one-element) array.
    pub fn scalar(&self) -> T {
        assert_eq!(self.data.len(), 1, "array of shape {:?} is not a scalar", self.shape);
        self.data[0]
    }
}

/// Element types an [`Array`] can be read as. Numeric types convert from any stored numeric dtype
/// (as numpy's `astype` would); `bool` reads only `|b1`.
pub trait Element: Sized + Copy + 'static {
    const NAME: &'static str;
    fn convert(raw: Raw) -> Option<Vec<Self>>;
}

/// The data of an array as stored, before conversion.
#[derive(Debug)]
pub enum Raw {
    F32(Vec<f32>),
    F64(Vec<f64>),
    I64(Vec<i64>),
    I32(Vec<i32>),
    U32(Vec<u32>),
    U8(Vec<u8>),
    Bool(Vec<bool>),
}

macro_rules! numeric_element {
    ($t:ty, $name:expr) => {
        impl Element for $t {
            const NAME: &'static str = $name;
            fn convert(raw: Raw) -> Option<Vec<Self>> {
                Some(match raw {
                    Raw::F32(v) => v.into_iter().map(|x| x as $t).collect(),
                    Raw::F64(v) => v.into_iter().map(|x| x as $t).collect(),
                    Raw::I64(v) => v.into_iter().map(|x| x as $t).collect(),
                    Raw::I32(v) => v.into_iter().map(|x| x as $t).collect(),
                    Raw::U32(v) => v.into_iter().map(|x| x as $t).collect(),
                    Raw::U8(v) => v.into_iter().map(|x| x as $t).collect(),
                    Raw::Bool(v) => v.into_iter().map(|x| u8::from(x) as $t).collect(),
                })
            }
        }
    };
}
numeric_element!(f32, "f32");
numeric_element!(f64, "f64");
numeric_element!(i64, "i64");
numeric_element!(i32, "i32");
numeric_element!(u32, "u32");
numeric_element!(usize, "usize");

impl Element for bool {
    const NAME: &'static str = "bool";
    fn convert(raw: Raw) -> Option<Vec<Self>> {
        match raw {
            Raw::Bool(v) => Some(v),
            _ => None,
        }
    }
}

/// Decodes the bytes of a whole `.npy` (a file, or a member of an `.npz`). The header's shape is
/// checked against the bytes that follow it before anything is allocated for it.
fn decode(bytes: &[u8], path: &Path, member: &str) -> Result<(Vec<usize>, Raw, String)> {
    let fmt =
        |message: String| Error::Format { path: path.to_path_buf(), message: format!("{member}{message}") };
    let claimed = check_header(bytes).map_err(|m| fmt(format!(": {m}")))?;
    let npy = npyz::NpyFile::new(bytes).map_err(|e| fmt(format!(": {e}")))?;
    let width = npy.dtype().num_bytes().unwrap_or(usize::MAX) as u64;
    if claimed.is_some_and(|n| n.saturating_mul(width) > bytes.len() as u64) {
        let shape = npy.shape().to_vec();
        return Err(fmt(format!(
            ": the header's shape {shape:?} needs more than the file's {} bytes",
            bytes.len()
        )));
    }
    let fortran = npy.order() == npyz::Order::Fortran;
    let shape: Vec<usize> = npy.shape().iter().map(|&d| d as usize).collect();
    let descr = npy.dtype().descr();
    let io = |e: std::io::Error| fmt(format!(": {e}"));
    let raw = match descr.as_str() {
        "'<f4'" => Raw::F32(npy.into_vec().map_err(io)?),
        "'<f8'" => Raw::F64(npy.into_vec().map_err(io)?),
        "'<i8'" => Raw::I64(npy.into_vec().map_err(io)?),
        "'<i4'" => Raw::I32(npy.into_vec().map_err(io)?),
        "'<u4'" => Raw::U32(npy.into_vec().map_err(io)?),
        "'|u1'" => Raw::U8(npy.into_vec().map_err(io)?),
        "'|b1'" => Raw::Bool(npy.into_vec().map_err(io)?),
        other => return Err(fmt(format!(": unsupported dtype {other}"))),
    };
    let raw = if fortran { raw.fortran_to_c(&shape) } else { raw };
    Ok((shape, raw, descr))
}

/// The deepest nesting of brackets an `.npy` header may have (a structured dtype's fields with shapes).
const MAX_HEADER_DEPTH: usize = 4;

/// Checks what npyz would trust in an `.npy` header (its declared length, its nesting, its shape's
/// product, which npyz multiplies unchecked) and returns the element count the shape claims; `None`
/// where the header is not one this can read (npyz then says what is wrong).
fn check_header(bytes: &[u8]) -> std::result::Result<Option<u64>, String> {
    let header = match (bytes.get(..6), bytes.get(6)) {
        (Some(b"\x93NUMPY"), Some(1)) => {
            bytes.get(8..10).map(|n| (10, u16::from_le_bytes([n[0], n[1]]) as usize))
        }
        (Some(b"\x93NUMPY"), Some(2 | 3)) => {
            bytes.get(8..12).map(|n| (12, u32::from_le_bytes([n[0], n[1], n[2], n[3]]) as usize))
        }
        _ => None,
    };
    let Some((start, len)): Option<(usize, usize)> = header else { return Ok(None) };
    // npyz allocates the declared header length before reading it.
    let Some(text) = start.checked_add(len).and_then(|end| bytes.get(start..end)) else {
        return Err(format!("the header claims {len} bytes but the file has {}", bytes.len()));
    };
    // npyz's parser of the header (a Python literal) backtracks exponentially in nested brackets: a
    // 175-byte header took over 10 s. numpy writes a flat dict; a structured dtype nests four deep.
    let depth = text.iter().try_fold((0usize, 0usize), |(now, most), &b| match b {
        b'(' | b'[' | b'{' => Some((now + 1, most.max(now + 1))),
        b')' | b']' | b'}' => Some((now.checked_sub(1)?, most)),
        _ => Some((now, most)),
    });
    match depth {
        Some((_, most)) if most > MAX_HEADER_DEPTH => {
            return Err(format!(
                "the header nests brackets {most} deep; numpy's nest at most {MAX_HEADER_DEPTH}"
            ));
        }
        None => return Err("the header closes a bracket it never opened".into()),
        Some(_) => {}
    }
    let text = String::from_utf8_lossy(text);
    let Some(after) = text.split_once("'shape'").map(|(_, rest)| rest) else { return Ok(None) };
    let Some(dims) = after.split_once('(').and_then(|(_, rest)| rest.split_once(')')).map(|(d, _)| d) else {
        return Ok(None);
    };
    let mut count = 1u64;
    for dim in dims.split(',').map(str::trim).filter(|d| !d.is_empty()) {
        let Ok(dim) = dim.parse::<u64>() else { return Ok(None) };
        count = count
            .checked_mul(dim)
            .ok_or_else(|| format!("the header's shape ({dims}) is beyond any file"))?;
    }
    Ok(Some(count))
}

impl Raw {
    /// The values of a Fortran-ordered (first axis fastest) array of `shape`, in C order.
    fn fortran_to_c(self, shape: &[usize]) -> Raw {
        fn permute<T: Copy>(file: Vec<T>, shape: &[usize]) -> Vec<T> {
            // Fortran stride of each axis; the C index is walked last axis fastest.
            let mut strides = Vec::with_capacity(shape.len());
            let mut step = 1;
            for &n in shape {
                strides.push(step);
                step *= n;
            }
            (0..file.len())
                .map(|c| {
                    let (mut rest, mut offset) = (c, 0);
                    for (&n, &stride) in shape.iter().zip(&strides).rev() {
                        offset += (rest % n) * stride;
                        rest /= n;
                    }
                    file[offset]
                })
                .collect()
        }
        match self {
            Raw::F32(v) => Raw::F32(permute(v, shape)),
            Raw::F64(v) => Raw::F64(permute(v, shape)),
            Raw::I64(v) => Raw::I64(permute(v, shape)),
            Raw::I32(v) => Raw::I32(permute(v, shape)),
            Raw::U32(v) => Raw::U32(permute(v, shape)),
            Raw::U8(v) => Raw::U8(permute(v, shape)),
            Raw::Bool(v) => Raw::Bool(permute(v, shape)),
        }
    }
}

fn typed<T: Element>(
    path: &Path,
    member: &str,
    (shape, raw, descr): (Vec<usize>, Raw, String),
) -> Result<Array<T>> {
    let data = T::convert(raw).ok_or_else(|| Error::DType {
        path: path.to_path_buf(),
        member: member.to_string(),
        found: descr,
        expected: T::NAME,
    })?;
    Ok(Array::new(shape, data))
}

fn open(path: &Path) -> Result<BufReader<File>> {
    File::open(path).map(BufReader::new).map_err(|source| Error::Io { path: path.to_path_buf(), source })
}

/// Reads a `.npy` file as element type `T` (converting numeric dtypes).
pub fn read_npy<T: Element>(path: &Path) -> Result<Array<T>> {
    let bytes = std::fs::read(path).map_err(|source| Error::Io { path: path.to_path_buf(), source })?;
    typed(path, "", decode(&bytes, path, "")?)
}

/// Writes `array` as a C-order `.npy` file, atomically.
pub fn write_npy<T>(path: &Path, array: &Array<T>) -> Result<()>
where
    T: npyz::Serialize + npyz::AutoSerialize + Copy,
{
    let shape: Vec<u64> = array.shape.iter().map(|&d| d as u64).collect();
    crate::write_atomic_with(path, |w| {
        let mut writer = npyz::WriteOptions::new().default_dtype().shape(&shape).writer(w).begin_nd()?;
        writer.extend(array.data.iter().copied())?;
        writer.finish()
    })
}

/// An open `.npz` archive (plain or deflated members).
pub struct Npz {
    path: PathBuf,
    archive: npyz::npz::NpzArchive<BufReader<File>>,
    /// The archive's size: no member's buffer starts larger, whatever its header declares.
    file_bytes: u64,
}

impl Npz {
    pub fn open(path: &Path) -> Result<Self> {
        let file = open(path)?;
        let io = |source| Error::Io { path: path.to_path_buf(), source };
        let file_bytes = file.get_ref().metadata().map_err(io)?.len();
        let archive = npyz::npz::NpzArchive::new(file)
            .map_err(|e| Error::Format { path: path.to_path_buf(), message: e.to_string() })?;
        Ok(Self { path: path.to_path_buf(), archive, file_bytes })
    }

    /// Names of the arrays in the archive.
    pub fn names(&self) -> Vec<String> {
        self.archive.array_names().map(str::to_string).collect()
    }

    pub fn contains(&self, name: &str) -> bool {
        self.archive.array_names().any(|n| n == name)
    }

    /// The member `name` as element type `T`.
    pub fn array<T: Element>(&mut self, name: &str) -> Result<Array<T>> {
        let member = format!(":{name}");
        if !self.contains(name) {
            return Err(Error::MissingMember {
                path: self.path.clone(),
                member: name.to_string(),
                available: self.names().join(", "),
            });
        }
        let fmt = |message: String| Error::Format { path: self.path.clone(), message };
        let file_name = npyz::npz::file_name_from_array_name(name);
        let mut entry =
            self.archive.zip_archive().by_name(&file_name).map_err(|e| fmt(format!("{member}: {e}")))?;
        // Deflate expands at most 1032-fold, so the compressed size bounds what a member can hold
        // whatever its header declares.
        let limit = entry.size().min(entry.compressed_size().saturating_mul(1032));
        let mut bytes = Vec::with_capacity(limit.min(self.file_bytes) as usize);
        entry.by_ref().take(limit).read_to_end(&mut bytes).map_err(|e| fmt(format!("{member}: {e}")))?;
        drop(entry);
        let decoded = decode(&bytes, &self.path, &member)?;
        typed(&self.path, &member, decoded)
    }
}

/// Shorthand for one member of an `.npz` file.
pub fn read_npz_member<T: Element>(path: &Path, name: &str) -> Result<Array<T>> {
    Npz::open(path)?.array(name)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_round_trip_and_conversion() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("a.npy");
        let a = Array::new(vec![2, 3], vec![1.5f32, -2.0, 0.0, 3.25, 1e-7, 9.0]);
        write_npy(&path, &a).unwrap();
        let back: Array<f32> = read_npy(&path).unwrap();
        assert_eq!(back, a);
        let wide: Array<f64> = read_npy(&path).unwrap();
        assert_eq!(wide.shape, vec![2, 3]);
        assert_eq!(wide.row(1)[0], 3.25);
        let err = read_npy::<bool>(&path).unwrap_err().to_string();
        assert!(err.contains("a.npy") && err.contains("bool"), "{err}");
    }

    /// numpy saves permuted tensors in Fortran order; they read back in C order.
    #[test]
    fn fortran_order_reads_as_c_order() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("f.npy");
        let mut file = std::io::BufWriter::new(File::create(&path).unwrap());
        let mut w = npyz::WriteOptions::new()
            .default_dtype()
            .shape(&[2, 3, 2])
            .order(npyz::Order::Fortran)
            .writer(&mut file)
            .begin_nd()
            .unwrap();
        // Element (i, j, k) = 100i + 10j + k, pushed first axis fastest.
        for k in 0..2 {
            for j in 0..3 {
                for i in 0..2 {
                    w.push(&((100 * i + 10 * j + k) as f32)).unwrap();
                }
            }
        }
        w.finish().unwrap();
        drop(file);
        let a: Array<f32> = read_npy(&path).unwrap();
        assert_eq!(a.shape, vec![2, 3, 2]);
        let want: Vec<f32> = [0, 1, 10, 11, 20, 21, 100, 101, 110, 111, 120, 121].map(|v| v as f32).to_vec();
        assert_eq!(a.data, want);
    }

    #[test]
    fn garbage_is_a_format_error_naming_the_file() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("bad.npy");
        std::fs::write(&path, b"not an array").unwrap();
        let err = read_npy::<f32>(&path).unwrap_err().to_string();
        assert!(err.contains("bad.npy"), "{err}");
    }

    /// A version-1 `.npy` with `header` (padded as numpy pads it) and `data` after it.
    fn npy_with_header(header: &str, data: &[u8]) -> Vec<u8> {
        let mut text = header.to_string();
        while !(10 + text.len() + 1).is_multiple_of(64) {
            text.push(' ');
        }
        text.push('\n');
        let mut bytes = b"\x93NUMPY\x01\x00".to_vec();
        bytes.extend((text.len() as u16).to_le_bytes());
        bytes.extend(text.as_bytes());
        bytes.extend(data);
        bytes
    }

    #[test]
    fn a_header_claiming_more_than_the_file_is_refused_before_reading() {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join("huge.npy");
        for (shape, expected) in [
            ("(1000000000000,)", "needs more than the file's"),
            ("(4294967296, 4294967296, 16)", "is beyond any file"),
        ] {
            let header = format!("{{'descr': '<f4', 'fortran_order': False, 'shape': {shape}, }}");
            std::fs::write(&path, npy_with_header(&header, &[0; 16])).unwrap();
            let err = read_npy::<f32>(&path).unwrap_err().to_string();
            assert!(err.contains("huge.npy") && err.contains(expected), "{err}");
        }
        // Found by `fuzz/npy_read`: a version-2 header length of 1.4 GB, which npyz allocates first.
        let mut v2 = b"\x93NUMPY\x02\x00".to_vec();
        v2.extend(1_417_347_190u32.to_le_bytes());
        v2.extend(b"{'descr': '<f4'");
        std::fs::write(&path, v2).unwrap();
        let err = read_npy::<f32>(&path).unwrap_err().to_string();
        assert!(err.contains("the header claims 1417347190 bytes"), "{err}");
        // Found by `fuzz/npy_read`: nested brackets that npyz's header parser takes seconds over.
        let header = format!(
            "{{'descr': '<f4', 'fortran_order': False, 'shape': {}(3,){}, }}",
            "[".repeat(16),
            "]".repeat(16)
        );
        std::fs::write(&path, npy_with_header(&header, &[0; 16])).unwrap();
        let err = read_npy::<f32>(&path).unwrap_err().to_string();
        assert!(err.contains("nests brackets 18 deep"), "{err}");
    }

    #[test]
    #[cfg_attr(not(fixtures), ignore = "needs OHGESTURE_FIXTURES")]
    fn golden_npz_members_read() {
        let Some(path) = crate::fixture("golden/diffusion_cosine_schedule_T1000.npz") else { return };
        let mut npz = Npz::open(&path).unwrap();
        let betas: Array<f64> = npz.array("betas").unwrap();
        assert_eq!(betas.shape, vec![1000]);
        assert!((betas.data[999] - 0.999).abs() < 1e-12);
        let err = npz.array::<f64>("nope").unwrap_err().to_string();
        assert!(err.contains("nope") && err.contains("betas"), "{err}");
    }
}
