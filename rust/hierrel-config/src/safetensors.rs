//! The header of a `.safetensors` file (model weights, Adam moments, training
//! weights), read and checked before libtorch is handed the file, so that a truncated,
//! padded or hostile file is refused with the tensor and field at fault.
//!
//! The format: an 8-byte little-endian header length `N`, `N` bytes of JSON (an object
//! of tensors `{"dtype", "shape", "data_offsets": [begin, end]}` and an optional
//! `"__metadata__"` object of strings, possibly padded with spaces), then the data.
//! Offsets count from the start of the data; the tensors must tile it exactly (sorted
//! by offset, no gap, no overlap, ending at the end of the file), and each tensor's
//! byte length must be its element count times its dtype's size.

use crate::ConfigError;
use std::collections::BTreeMap;
use std::io::Read;
use std::path::Path;

/// Largest header accepted (the `safetensors` crate's limit).
pub const MAX_HEADER_BYTES: u64 = 100_000_000;
/// Most dimensions of one tensor.
pub const MAX_RANK: usize = 16;

/// Element types and their sizes in bytes.
const DTYPES: [(&str, usize); 15] = [
    ("BOOL", 1),
    ("U8", 1),
    ("I8", 1),
    ("F8_E5M2", 1),
    ("F8_E4M3", 1),
    ("I16", 2),
    ("U16", 2),
    ("F16", 2),
    ("BF16", 2),
    ("I32", 4),
    ("U32", 4),
    ("F32", 4),
    ("I64", 8),
    ("U64", 8),
    ("F64", 8),
];

/// One tensor of the header.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TensorEntry {
    /// The tensor's name: its key in the header.
    pub name: String,
    /// The dtype as the file spells it (`F32`, `F16`, `BF16`, `I64`, ...).
    pub dtype: String,
    /// Its dimensions, outermost first (at most [`MAX_RANK`]; empty for a scalar).
    pub shape: Vec<usize>,
    /// First byte of its data, counted from the start of the data section.
    pub begin: u64,
    /// End of its data (exclusive), counted likewise: it holds bytes `begin..end`.
    pub end: u64,
}

impl TensorEntry {
    /// Whether the dtype is a floating-point type (weights must be).
    pub fn is_float(&self) -> bool {
        matches!(self.dtype.as_str(), "F16" | "BF16" | "F32" | "F64")
    }
}

/// A checked header: tensors sorted by name, and the metadata.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct Header {
    /// Every tensor of the file, sorted by name.
    pub tensors: Vec<TensorEntry>,
    /// The `__metadata__` strings by key; empty when the file has none.
    pub metadata: BTreeMap<String, String>,
    /// Byte offset of the data section in the file (`8 + N`).
    pub data_start: u64,
}

impl Header {
    /// The tensor called `name`, if the file has one.
    pub fn get(&self, name: &str) -> Option<&TensorEntry> {
        self.tensors.binary_search_by(|t| t.name.as_str().cmp(name)).ok().map(|i| &self.tensors[i])
    }
}

/// The header length `N` of a file starting with `prefix` (at least 8 bytes) of
/// `file_len` bytes, checked against the file.
pub fn header_len(prefix: &[u8], file_len: u64) -> Result<u64, String> {
    let Some(&first) = prefix.first_chunk::<8>() else {
        return Err(format!("expected at least 8 bytes (the header length), found {file_len}"));
    };
    let n = u64::from_le_bytes(first);
    let after = file_len.saturating_sub(8);
    if !(2..=MAX_HEADER_BYTES.min(after)).contains(&n) {
        return Err(format!(
            "header length: expected 2 to {} bytes within the file's {} bytes after the length, found {n} (not a safetensors file, or a truncated one)",
            MAX_HEADER_BYTES.min(after),
            after
        ));
    }
    Ok(n)
}

/// Parses and checks the header of a safetensors file whose first bytes are `bytes`
/// (at least the length and the header) and whose whole length is `file_len`.
pub fn parse(bytes: &[u8], file_len: u64) -> Result<Header, String> {
    let n = header_len(bytes, file_len)?;
    let Some(json) = bytes.get(8..8 + n as usize) else {
        return Err(format!("header: expected {n} bytes, found {}", bytes.len().saturating_sub(8)));
    };
    let text = std::str::from_utf8(json).map_err(|e| format!("header: not UTF-8 ({e})"))?;
    let value: serde_json::Value =
        serde_json::from_str(text.trim_end_matches(' ')).map_err(|e| format!("header: not JSON ({e})"))?;
    let serde_json::Value::Object(map) = value else {
        return Err("header: expected a JSON object of tensors".into());
    };
    let data_len = file_len - 8 - n;
    let mut header = Header { data_start: 8 + n, ..Header::default() };
    for (name, v) in map {
        if name == "__metadata__" {
            let serde_json::Value::Object(meta) = v else {
                return Err("header '__metadata__': expected an object of strings".into());
            };
            for (k, v) in meta {
                let serde_json::Value::String(s) = v else {
                    return Err(format!("header '__metadata__.{k}': expected a string"));
                };
                header.metadata.insert(k, s);
            }
            continue;
        }
        header.tensors.push(entry(&name, &v)?);
    }
    header.tensors.sort_by(|a, b| a.name.cmp(&b.name));
    let mut by_offset: Vec<&TensorEntry> = header.tensors.iter().collect();
    by_offset.sort_by_key(|t| (t.begin, t.end));
    let mut at = 0u64;
    for t in by_offset {
        if t.begin != at {
            return Err(format!(
                "tensor '{}': data_offsets must tile the data without gap or overlap: expected it to begin at byte {at}, found {}",
                t.name, t.begin
            ));
        }
        at = t.end;
    }
    if at != data_len {
        return Err(format!(
            "data: the tensors cover {at} bytes and the file holds {data_len} after the header (truncated, or bytes appended)"
        ));
    }
    Ok(header)
}

fn entry(name: &str, v: &serde_json::Value) -> Result<TensorEntry, String> {
    let field = |f: &str| v.get(f).ok_or_else(|| format!("tensor '{name}': missing field '{f}'"));
    let dtype = field("dtype")?
        .as_str()
        .ok_or_else(|| format!("tensor '{name}' field 'dtype': expected a string"))?
        .to_string();
    let Some(&(_, size)) = DTYPES.iter().find(|(d, _)| *d == dtype) else {
        let known: Vec<&str> = DTYPES.iter().map(|(d, _)| *d).collect();
        return Err(format!("tensor '{name}' field 'dtype': expected one of {}, found '{dtype}'", known.join(", ")));
    };
    let dims = field("shape")?.as_array().ok_or_else(|| format!("tensor '{name}' field 'shape': expected a list"))?;
    if dims.len() > MAX_RANK {
        return Err(format!(
            "tensor '{name}' field 'shape': expected at most {MAX_RANK} dimensions, found {}",
            dims.len()
        ));
    }
    let mut shape = Vec::with_capacity(dims.len());
    let mut count: u64 = 1;
    for d in dims {
        let d = d
            .as_u64()
            .ok_or_else(|| format!("tensor '{name}' field 'shape': expected non-negative integers, found {d}"))?;
        count = count
            .checked_mul(d)
            .ok_or_else(|| format!("tensor '{name}' field 'shape': the element count overflows"))?;
        shape.push(usize::try_from(d).map_err(|_| format!("tensor '{name}' field 'shape': {d} is too large"))?);
    }
    let offsets = field("data_offsets")?
        .as_array()
        .filter(|a| a.len() == 2)
        .and_then(|a| Some((a[0].as_u64()?, a[1].as_u64()?)))
        .ok_or_else(|| format!("tensor '{name}' field 'data_offsets': expected [begin, end], two byte offsets"))?;
    let (begin, end) = offsets;
    let bytes = count.checked_mul(size as u64);
    if end < begin || bytes != Some(end - begin) {
        return Err(format!(
            "tensor '{name}': a {dtype} tensor of shape {shape:?} takes {} bytes, its data_offsets [{begin}, {end}] hold {}",
            bytes.map_or("more than 2^64".to_string(), |b| b.to_string()),
            end as i128 - begin as i128
        ));
    }
    Ok(TensorEntry { name: name.to_string(), dtype, shape, begin, end })
}

/// Reads and checks the header of the safetensors file `path` (only the header is
/// read, whatever the file's size).
pub fn read_header(path: &Path) -> Result<Header, ConfigError> {
    let err = |m: String| ConfigError::file(path, m);
    let mut f = std::fs::File::open(path).map_err(|e| err(e.to_string()))?;
    let file_len = f.metadata().map_err(|e| err(e.to_string()))?.len();
    let mut prefix = [0u8; 8];
    f.read_exact(&mut prefix)
        .map_err(|_| err(format!("expected at least 8 bytes (the header length), found {file_len}")))?;
    let n = header_len(&prefix, file_len).map_err(err)?;
    let mut bytes = prefix.to_vec();
    bytes.resize(8 + n as usize, 0);
    f.read_exact(&mut bytes[8..]).map_err(|e| err(format!("header: {e}")))?;
    parse(&bytes, file_len).map_err(err)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A file of the given header JSON and data length.
    fn file(header: &str, data: usize) -> Vec<u8> {
        let mut out = (header.len() as u64).to_le_bytes().to_vec();
        out.extend_from_slice(header.as_bytes());
        out.extend(std::iter::repeat_n(0u8, data));
        out
    }

    #[test]
    fn a_well_formed_header_parses() {
        let h = r#"{"b":{"dtype":"F16","shape":[3],"data_offsets":[8,14]},"a":{"dtype":"F32","shape":[2,1],"data_offsets":[0,8]},"__metadata__":{"k":"v"}}  "#;
        let f = file(h, 14);
        let hd = parse(&f, f.len() as u64).expect("valid header");
        assert_eq!(hd.tensors.iter().map(|t| t.name.as_str()).collect::<Vec<_>>(), ["a", "b"]);
        assert_eq!(hd.get("b").expect("b").shape, [3]);
        assert_eq!(hd.metadata["k"], "v");
        assert_eq!(hd.data_start, 8 + h.len() as u64);
    }

    #[test]
    fn bad_headers_name_the_tensor_and_field() {
        let case = |h: &str, data: usize, want: &str| {
            let f = file(h, data);
            let e = parse(&f, f.len() as u64).expect_err(h);
            assert!(e.contains(want), "{h}: {e}");
        };
        case(r#"{"w":{"dtype":"F32","shape":[4],"data_offsets":[0,8]}}"#, 8, "takes 16 bytes");
        case(r#"{"w":{"dtype":"Q4","shape":[1],"data_offsets":[0,1]}}"#, 1, "field 'dtype'");
        case(r#"{"w":{"dtype":"F32","shape":[-1],"data_offsets":[0,4]}}"#, 4, "field 'shape'");
        case(r#"{"w":{"dtype":"F32","shape":[1],"data_offsets":[0,4]}}"#, 9, "bytes appended");
        case(r#"{"w":{"dtype":"F32","shape":[1],"data_offsets":[4,8]}}"#, 8, "begin at byte 0");
        case(r#"{"w":{"dtype":"F32","shape":[1]}}"#, 4, "missing field 'data_offsets'");
        case(r#"{"w":{"dtype":"U8","shape":[4294967296,4294967296],"data_offsets":[0,1]}}"#, 1, "overflows");
        case(r#"{"w":{"dtype":"F32","shape":[4611686018427387904],"data_offsets":[0,1]}}"#, 1, "more than 2^64");
        case(r#"[1,2]"#, 0, "JSON object");
        case(r#"{"__metadata__":{"k":1}}"#, 0, "__metadata__.k");
        // A header length beyond the file.
        let mut f = file("{}", 0);
        f[..8].copy_from_slice(&1000u64.to_le_bytes());
        assert!(parse(&f, f.len() as u64).expect_err("long").contains("header length"));
        assert!(parse(&f[..5], 5).expect_err("short").contains("at least 8 bytes"));
    }

    #[test]
    fn read_header_reads_only_the_header_of_a_file() {
        let dir = std::env::temp_dir().join(format!("hierrel-st-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("temp dir");
        let p = dir.join("w.safetensors");
        std::fs::write(&p, file(r#"{"w":{"dtype":"I64","shape":[],"data_offsets":[0,8]}}"#, 8)).expect("write");
        let h = read_header(&p).expect("valid file");
        assert_eq!(h.get("w").expect("w").shape, Vec::<usize>::new());
        std::fs::write(&p, b"nope").expect("write");
        let e = read_header(&p).expect_err("short file").to_string();
        assert!(e.contains("w.safetensors") && e.contains("at least 8 bytes"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
