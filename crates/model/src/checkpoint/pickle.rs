//! A small, safe unpickler for PyTorch state dicts.
//!
//! It interprets only the opcodes `torch.save` emits for a state dict and resolves only an allow-list of
//! globals (the tensor rebuilders, the storage types and `collections.OrderedDict`). Nothing in the
//! pickle is ever executed: any other global is an error naming it, before anything is called.

use std::collections::HashMap;

/// A storage reference (`BINPERSID` of `('storage', torch.FloatStorage, key, location, numel)`).
#[derive(Debug, Clone, PartialEq)]
pub struct StorageRef {
    /// Element type name, e.g. `FloatStorage`.
    pub kind: String,
    /// Name of the storage file under `data/` in the archive.
    pub key: String,
    /// Length in elements.
    pub numel: usize,
}

/// A tensor view into a storage, as `torch._utils._rebuild_tensor_v2` describes it (units: elements).
#[derive(Debug, Clone, PartialEq)]
pub struct TensorRef {
    pub storage: StorageRef,
    pub offset: usize,
    pub shape: Vec<usize>,
    pub stride: Vec<usize>,
}

/// The allowed callables.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Global {
    RebuildTensorV2,
    RebuildParameter,
    OrderedDict,
}

/// A pickled value. Only what a state dict contains.
#[derive(Debug, Clone, PartialEq)]
pub enum Value {
    None,
    Bool(bool),
    Int(i64),
    Float(f64),
    Str(String),
    Tuple(Vec<Value>),
    List(Vec<Value>),
    Dict(Vec<(Value, Value)>),
    Tensor(TensorRef),
    StorageType(String),
    Storage(StorageRef),
    Callable(GlobalValue),
}

impl Value {
    /// The number of values in `self` (itself and everything inside it), counted up to `limit`.
    fn count(&self, limit: usize) -> usize {
        let items: &[Value] = match self {
            Value::Tuple(v) | Value::List(v) => v,
            Value::Dict(pairs) => {
                return pairs
                    .iter()
                    .try_fold(1, |n: usize, (k, v)| {
                        (n < limit).then(|| n + k.count(limit - n) + v.count(limit - n))
                    })
                    .unwrap_or(limit);
            }
            _ => return 1,
        };
        items.iter().try_fold(1, |n: usize, v| (n < limit).then(|| n + v.count(limit - n))).unwrap_or(limit)
    }
}

/// An allowed global, opaque outside this module.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GlobalValue(Global);

/// Why a pickle was refused.
#[derive(Debug, PartialEq)]
pub enum PickleError {
    /// The pickle names a global outside the allow-list (`module.name`).
    Forbidden(String),
    /// Malformed, truncated or using an opcode a state dict never needs.
    Malformed(String),
}

type Res<T> = std::result::Result<T, PickleError>;

fn bad<T>(message: impl Into<String>) -> Res<T> {
    Err(PickleError::Malformed(message.into()))
}

const STORAGE_TYPES: [&str; 10] = [
    "FloatStorage",
    "DoubleStorage",
    "HalfStorage",
    "BFloat16Storage",
    "LongStorage",
    "IntStorage",
    "ShortStorage",
    "CharStorage",
    "ByteStorage",
    "BoolStorage",
];

fn resolve_global(module: &str, name: &str) -> Res<Value> {
    match (module, name) {
        ("torch._utils", "_rebuild_tensor_v2") => Ok(Value::Callable(GlobalValue(Global::RebuildTensorV2))),
        ("torch._utils", "_rebuild_parameter") => Ok(Value::Callable(GlobalValue(Global::RebuildParameter))),
        ("collections", "OrderedDict") => Ok(Value::Callable(GlobalValue(Global::OrderedDict))),
        ("torch", n) if STORAGE_TYPES.contains(&n) => Ok(Value::StorageType(n.to_string())),
        _ => Err(PickleError::Forbidden(format!("{module}.{name}"))),
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    pos: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Res<&'a [u8]> {
        let end = self.pos.checked_add(n).filter(|&e| e <= self.bytes.len());
        let Some(end) = end else { return bad(format!("truncated at byte {}", self.pos)) };
        let s = &self.bytes[self.pos..end];
        self.pos = end;
        Ok(s)
    }
    fn u8(&mut self) -> Res<u8> {
        Ok(self.take(1)?[0])
    }
    fn u16(&mut self) -> Res<usize> {
        Ok(u16::from_le_bytes(self.take(2)?.try_into().unwrap()) as usize)
    }
    fn u32(&mut self) -> Res<usize> {
        Ok(u32::from_le_bytes(self.take(4)?.try_into().unwrap()) as usize)
    }
    fn i32(&mut self) -> Res<i64> {
        Ok(i32::from_le_bytes(self.take(4)?.try_into().unwrap()) as i64)
    }
    fn u64(&mut self) -> Res<usize> {
        Ok(u64::from_le_bytes(self.take(8)?.try_into().unwrap()) as usize)
    }
    fn line(&mut self) -> Res<&'a str> {
        let rest = &self.bytes[self.pos..];
        let Some(n) = rest.iter().position(|&b| b == b'\n') else { return bad("unterminated GLOBAL") };
        let s = std::str::from_utf8(&rest[..n]).or_else(|_| bad("GLOBAL name is not UTF-8"))?;
        self.pos += n + 1;
        Ok(s)
    }
    fn utf8(&mut self, n: usize) -> Res<String> {
        let b = self.take(n)?;
        String::from_utf8(b.to_vec()).or_else(|_| bad("string is not UTF-8"))
    }
}

/// Most values the stack may hold at once. `torch.save` batches SETITEMS by 1000 pairs, so a state
/// dict needs about 2000; the bound keeps nesting (and the recursion of dropping it) shallow.
const MAX_STACK: usize = 1 << 13;

/// Most values the memo may copy in all. The memo copies what it stores and what it fetches (a state
/// dict stores only scalars, strings and tensor views), so without a bound a pickle of a few hundred
/// bytes that fetches a list into itself could double it at every step.
const MAX_COPIED: usize = 1 << 22;

/// The interpreter state: the value stack, the mark stack and the memo.
#[derive(Default)]
struct Machine {
    stack: Vec<Value>,
    marks: Vec<usize>,
    memo: HashMap<usize, Value>,
    /// Values copied through the memo so far, against [`MAX_COPIED`].
    copied: usize,
}

impl Machine {
    fn pop(&mut self) -> Res<Value> {
        match self.stack.pop() {
            Some(v) => Ok(v),
            None => bad("stack underflow"),
        }
    }
    fn pop_mark(&mut self) -> Res<Vec<Value>> {
        let Some(m) = self.marks.pop() else { return bad("no MARK on the stack") };
        if m > self.stack.len() {
            return bad("MARK beyond the stack");
        }
        Ok(self.stack.split_off(m))
    }
    fn top(&mut self) -> Res<&mut Value> {
        match self.stack.last_mut() {
            Some(v) => Ok(v),
            None => bad("stack underflow"),
        }
    }
    fn push(&mut self, v: Value) -> Res<()> {
        if self.stack.len() >= MAX_STACK {
            return bad(format!("more than {MAX_STACK} values on the stack"));
        }
        self.stack.push(v);
        Ok(())
    }
    /// A copy of `v`, counted against [`MAX_COPIED`] before it is made.
    fn copy(copied: &mut usize, v: &Value) -> Res<Value> {
        *copied += v.count(MAX_COPIED - *copied + 1);
        if *copied > MAX_COPIED {
            return bad(format!("the memo copies more than {MAX_COPIED} values"));
        }
        Ok(v.clone())
    }
    fn memo_get(&mut self, i: usize) -> Res<()> {
        let Some(v) = self.memo.get(&i) else { return bad(format!("memo entry {i} is unset")) };
        let v = Self::copy(&mut self.copied, v)?;
        self.push(v)
    }
    fn memo_put(&mut self, i: usize) -> Res<()> {
        let Some(v) = self.stack.last() else { return bad("memoizing an empty stack") };
        let v = Self::copy(&mut self.copied, v)?;
        self.memo.insert(i, v);
        Ok(())
    }
    fn set_items(&mut self, items: Vec<Value>) -> Res<()> {
        if !items.len().is_multiple_of(2) {
            return bad("SETITEMS with an odd number of values");
        }
        let Value::Dict(d) = self.top()? else { return bad("SETITEM(S) on a non-dict") };
        let mut it = items.into_iter();
        while let (Some(k), Some(v)) = (it.next(), it.next()) {
            d.push((k, v));
        }
        Ok(())
    }
    fn tuple(&mut self, n: usize) -> Res<()> {
        if self.stack.len() < n {
            return bad("stack underflow in TUPLE");
        }
        let items = self.stack.split_off(self.stack.len() - n);
        self.push(Value::Tuple(items))
    }
}

/// Runs the pickle and returns the value it builds. Only protocol ≤ 5 opcodes used by state dicts.
pub fn unpickle(bytes: &[u8]) -> Res<Value> {
    let mut r = Reader { bytes, pos: 0 };
    let mut m = Machine::default();
    loop {
        let at = r.pos;
        let op = r.u8()?;
        match op {
            0x80 => {
                r.u8()?; // PROTO
            }
            0x95 => {
                r.u64()?; // FRAME
            }
            b'.' => return m.pop(),
            b'(' => m.marks.push(m.stack.len()),
            b'c' => {
                let module = r.line()?.to_string();
                let name = r.line()?;
                m.push(resolve_global(&module, name)?)?;
            }
            0x93 => {
                let (Value::Str(name), Value::Str(module)) = (m.pop()?, m.pop()?) else {
                    return bad("STACK_GLOBAL needs two strings");
                };
                m.push(resolve_global(&module, &name)?)?;
            }
            b'q' => m.memo_put(r.u8()? as usize)?,
            b'r' => m.memo_put(r.u32()?)?,
            0x94 => m.memo_put(m.memo.len())?,
            b'h' => m.memo_get(r.u8()? as usize)?,
            b'j' => m.memo_get(r.u32()?)?,
            b')' => m.push(Value::Tuple(Vec::new()))?,
            b't' => {
                let items = m.pop_mark()?;
                m.push(Value::Tuple(items))?;
            }
            0x85 => m.tuple(1)?,
            0x86 => m.tuple(2)?,
            0x87 => m.tuple(3)?,
            b'}' => m.push(Value::Dict(Vec::new()))?,
            b']' => m.push(Value::List(Vec::new()))?,
            b'a' => {
                let v = m.pop()?;
                let Value::List(l) = m.top()? else { return bad("APPEND on a non-list") };
                l.push(v);
            }
            b'e' => {
                let items = m.pop_mark()?;
                let Value::List(l) = m.top()? else { return bad("APPENDS on a non-list") };
                l.extend(items);
            }
            b's' => {
                let v = m.pop()?;
                let k = m.pop()?;
                m.set_items(vec![k, v])?;
            }
            b'u' => {
                let items = m.pop_mark()?;
                m.set_items(items)?;
            }
            b'J' => m.push(Value::Int(r.i32()?))?,
            b'K' => m.push(Value::Int(r.u8()? as i64))?,
            b'M' => m.push(Value::Int(r.u16()? as i64))?,
            0x8a => {
                let n = r.u8()? as usize;
                let b = r.take(n)?;
                if n > 8 {
                    return bad("LONG1 wider than 64 bits");
                }
                let mut v: i64 = 0;
                for (i, &byte) in b.iter().enumerate() {
                    v |= (byte as i64) << (8 * i);
                }
                if n > 0 && n < 8 && b[n - 1] & 0x80 != 0 {
                    v -= 1i64 << (8 * n);
                }
                m.push(Value::Int(v))?;
            }
            b'G' => m.push(Value::Float(f64::from_be_bytes(r.take(8)?.try_into().unwrap())))?,
            b'X' => {
                let n = r.u32()?;
                m.push(Value::Str(r.utf8(n)?))?;
            }
            0x8c => {
                let n = r.u8()? as usize;
                m.push(Value::Str(r.utf8(n)?))?;
            }
            b'U' => {
                let n = r.u8()? as usize;
                m.push(Value::Str(r.utf8(n)?))?;
            }
            b'T' => {
                let n = r.u32()?;
                m.push(Value::Str(r.utf8(n)?))?;
            }
            0x88 => m.push(Value::Bool(true))?,
            0x89 => m.push(Value::Bool(false))?,
            b'N' => m.push(Value::None)?,
            b'Q' => {
                let pid = m.pop()?;
                m.push(persistent_load(pid)?)?;
            }
            b'R' => {
                let args = m.pop()?;
                let f = m.pop()?;
                m.push(reduce(f, args)?)?;
            }
            b'b' => {
                // BUILD: state for the object below. A state dict's `_metadata` and tensor state are
                // informational; anything else has no business in a state dict.
                let _state = m.pop()?;
                match m.top()? {
                    Value::Dict(_) | Value::Tensor(_) => {}
                    other => return bad(format!("BUILD on {}", kind(other))),
                }
            }
            _ => return bad(format!("unsupported pickle opcode 0x{op:02x} at byte {at}")),
        }
    }
}

fn kind(v: &Value) -> &'static str {
    match v {
        Value::None => "None",
        Value::Bool(_) => "a bool",
        Value::Int(_) => "an int",
        Value::Float(_) => "a float",
        Value::Str(_) => "a string",
        Value::Tuple(_) => "a tuple",
        Value::List(_) => "a list",
        Value::Dict(_) => "a dict",
        Value::Tensor(_) => "a tensor",
        Value::StorageType(_) => "a storage type",
        Value::Storage(_) => "a storage",
        Value::Callable(_) => "a callable",
    }
}

fn as_usize(v: &Value, what: &str) -> Res<usize> {
    match v {
        Value::Int(i) if *i >= 0 => Ok(*i as usize),
        other => bad(format!("{what}: expected a non-negative int, found {}", kind(other))),
    }
}

fn usize_tuple(v: &Value, what: &str) -> Res<Vec<usize>> {
    match v {
        Value::Tuple(items) => items.iter().map(|i| as_usize(i, what)).collect(),
        other => bad(format!("{what}: expected a tuple, found {}", kind(other))),
    }
}

fn persistent_load(pid: Value) -> Res<Value> {
    let Value::Tuple(items) = pid else { return bad("persistent id is not a tuple") };
    match items.as_slice() {
        [Value::Str(tag), Value::StorageType(kind), Value::Str(key), Value::Str(_location), numel]
            if tag == "storage" =>
        {
            Ok(Value::Storage(StorageRef {
                kind: kind.clone(),
                key: key.clone(),
                numel: as_usize(numel, "storage size")?,
            }))
        }
        _ => bad("persistent id is not ('storage', type, key, location, numel)"),
    }
}

fn reduce(f: Value, args: Value) -> Res<Value> {
    let Value::Callable(GlobalValue(g)) = f else { return bad(format!("REDUCE calls {}", kind(&f))) };
    let Value::Tuple(args) = args else { return bad("REDUCE arguments are not a tuple") };
    match g {
        Global::OrderedDict if args.is_empty() => Ok(Value::Dict(Vec::new())),
        Global::OrderedDict => bad("OrderedDict with arguments"),
        Global::RebuildTensorV2 => {
            let [Value::Storage(storage), offset, shape, stride, ..] = args.as_slice() else {
                return bad("_rebuild_tensor_v2(storage, offset, size, stride, ...) expected");
            };
            let shape = usize_tuple(shape, "tensor size")?;
            let stride = usize_tuple(stride, "tensor stride")?;
            if shape.len() != stride.len() {
                return bad("tensor size and stride differ in length");
            }
            let offset = as_usize(offset, "storage offset")?;
            Ok(Value::Tensor(TensorRef { storage: storage.clone(), offset, shape, stride }))
        }
        Global::RebuildParameter => match args.into_iter().next() {
            Some(t @ Value::Tensor(_)) => Ok(t),
            _ => bad("_rebuild_parameter without a tensor"),
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A protocol-2 pickle of `OrderedDict([('w', <tensor of storage '0', shape (2,3), stride (3,1)>)])`.
    fn state_dict_pickle() -> Vec<u8> {
        let mut p = vec![0x80, 2];
        p.extend(b"ccollections\nOrderedDict\nq\x00)R(");
        p.extend(b"X\x01\x00\x00\x00w");
        p.extend(b"ctorch._utils\n_rebuild_tensor_v2\n((X\x07\x00\x00\x00storage");
        p.extend(b"ctorch\nFloatStorage\nX\x01\x00\x00\x000X\x03\x00\x00\x00cpuK\x06tQ");
        p.extend(b"K\x00K\x02K\x03\x86K\x03K\x01\x86\x89h\x00)Rtq\x01R");
        p.extend(b"u}b.");
        p
    }

    /// A list fetched from the memo and appended to itself doubles at every step.
    #[test]
    fn a_self_doubling_pickle_is_refused() {
        let mut p = vec![0x80, 2, b']'];
        for _ in 0..64 {
            p.extend(b"q\x00h\x00a");
        }
        p.push(b'.');
        let Err(PickleError::Malformed(m)) = unpickle(&p) else { panic!("accepted") };
        assert!(m.contains("copies more than"), "{m}");
    }

    /// Lists nested as deep as the stack allows stay within the bound.
    #[test]
    fn a_deeply_nested_pickle_is_refused() {
        let mut p = vec![0x80, 2];
        p.extend(std::iter::repeat_n(b']', 100_000));
        p.extend(std::iter::repeat_n(b'a', 99_999));
        p.push(b'.');
        let Err(PickleError::Malformed(m)) = unpickle(&p) else { panic!("accepted") };
        assert!(m.contains("on the stack"), "{m}");
    }

    #[test]
    fn reads_a_state_dict() {
        let Value::Dict(items) = unpickle(&state_dict_pickle()).unwrap() else { panic!("not a dict") };
        assert_eq!(items.len(), 1);
        let (Value::Str(k), Value::Tensor(t)) = &items[0] else { panic!("{items:?}") };
        assert_eq!(k, "w");
        assert_eq!(t.shape, vec![2, 3]);
        assert_eq!(t.stride, vec![3, 1]);
        assert_eq!(t.storage, StorageRef { kind: "FloatStorage".into(), key: "0".into(), numel: 6 });
    }

    #[test]
    fn refuses_any_other_callable_before_calling_it() {
        // `os.system('echo pwned')`, protocol 0 style, and `builtins.eval` via STACK_GLOBAL (protocol 4).
        let os_system = b"\x80\x02cos\nsystem\nX\x0a\x00\x00\x00echo pwned\x85R.".to_vec();
        assert_eq!(unpickle(&os_system), Err(PickleError::Forbidden("os.system".into())));
        let eval = b"\x80\x04\x8c\x08builtins\x94\x8c\x04eval\x94\x93\x8c\x041+1\x85R.".to_vec();
        assert_eq!(unpickle(&eval), Err(PickleError::Forbidden("builtins.eval".into())));
        // A tensor whose storage type is not a torch storage.
        let mut sneaky = state_dict_pickle();
        let at = sneaky.windows(12).position(|w| w == b"FloatStorage").unwrap();
        sneaky.splice(at - 6..at + 12, b"subprocess\nPopen".iter().copied());
        assert_eq!(unpickle(&sneaky), Err(PickleError::Forbidden("subprocess.Popen".into())));
    }

    #[test]
    fn malformed_pickles_are_errors_not_panics() {
        let good = state_dict_pickle();
        for cut in 0..good.len() {
            assert!(unpickle(&good[..cut]).is_err(), "truncated at {cut}");
        }
        let err = unpickle(b"\x80\x02\x00.").unwrap_err();
        assert!(matches!(err, PickleError::Malformed(ref m) if m.contains("0x00")), "{err:?}");
    }
}
