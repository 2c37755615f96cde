//! NumPy `.npy` arrays and `.npz` archives (as written by `np.savez_compressed`),
//! for the ATISS/DiffuScene `boxes.npz` files and DiffuScene's latents.
//!
//! Supported dtypes: little-endian `f4`, `f8`, `i4`, `i8`, `u1`, `b1`, unicode `U<n>`
//! and bytes `S<n>`, C order. Object arrays (pickles) are refused with a clear error,
//! never unpickled.

use crate::DataError;
use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::path::Path;

/// The elements of an array, flattened in C order.
#[derive(Debug, Clone, PartialEq)]
pub enum NpyData {
    /// `<f4`.
    F32(Vec<f32>),
    /// `<f8`.
    F64(Vec<f64>),
    /// `<i4`.
    I32(Vec<i32>),
    /// `<i8`.
    I64(Vec<i64>),
    /// `|u1`.
    U8(Vec<u8>),
    /// `|b1`.
    Bool(Vec<bool>),
    /// `<U<n>` (UTF-32, each string up to its first NUL) or `|S<n>` (bytes as lossy
    /// UTF-8, trailing NULs dropped); written as `<U<n>`, `n` the longest length.
    Str(Vec<String>),
}

/// An n-dimensional array.
#[derive(Debug, Clone, PartialEq)]
pub struct NpyArray {
    /// The dimensions (empty for a 0-d array); their product is the element count.
    pub shape: Vec<usize>,
    /// The elements, flattened in C order.
    pub data: NpyData,
}

impl NpyArray {
    /// An `f32` array of this shape (`v` in C order, as many elements as the shape holds).
    pub fn f32(shape: Vec<usize>, v: Vec<f32>) -> Self {
        Self { shape, data: NpyData::F32(v) }
    }
    /// An `f64` array of this shape (`v` in C order, as many elements as the shape holds).
    pub fn f64(shape: Vec<usize>, v: Vec<f64>) -> Self {
        Self { shape, data: NpyData::F64(v) }
    }
    /// A 1-d string array.
    pub fn strings(v: Vec<String>) -> Self {
        Self { shape: vec![v.len()], data: NpyData::Str(v) }
    }
    /// A 0-d string array, as numpy stores a Python `str`.
    pub fn scalar_str(s: &str) -> Self {
        Self { shape: vec![], data: NpyData::Str(vec![s.to_string()]) }
    }

    /// Number of elements.
    pub fn len(&self) -> usize {
        match &self.data {
            NpyData::F32(v) => v.len(),
            NpyData::F64(v) => v.len(),
            NpyData::I32(v) => v.len(),
            NpyData::I64(v) => v.len(),
            NpyData::U8(v) => v.len(),
            NpyData::Bool(v) => v.len(),
            NpyData::Str(v) => v.len(),
        }
    }

    /// Whether the array has no elements.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The elements as `f32` (numeric dtypes only).
    pub fn to_f32(&self) -> Result<Vec<f32>, String> {
        Ok(match &self.data {
            NpyData::F32(v) => v.clone(),
            NpyData::F64(v) => v.iter().map(|x| *x as f32).collect(),
            NpyData::I32(v) => v.iter().map(|x| *x as f32).collect(),
            NpyData::I64(v) => v.iter().map(|x| *x as f32).collect(),
            NpyData::U8(v) => v.iter().map(|x| *x as f32).collect(),
            NpyData::Bool(v) => v.iter().map(|x| *x as u8 as f32).collect(),
            NpyData::Str(_) => return Err("a numeric array, found strings".into()),
        })
    }

    /// The elements as `f64` (numeric dtypes only).
    pub fn to_f64(&self) -> Result<Vec<f64>, String> {
        Ok(match &self.data {
            NpyData::F64(v) => v.clone(),
            NpyData::F32(v) => v.iter().map(|x| *x as f64).collect(),
            NpyData::I32(v) => v.iter().map(|x| *x as f64).collect(),
            NpyData::I64(v) => v.iter().map(|x| *x as f64).collect(),
            NpyData::U8(v) => v.iter().map(|x| *x as f64).collect(),
            NpyData::Bool(v) => v.iter().map(|x| *x as u8 as f64).collect(),
            NpyData::Str(_) => return Err("a numeric array, found strings".into()),
        })
    }

    /// The elements as strings (string dtypes only).
    pub fn to_strings(&self) -> Result<Vec<String>, String> {
        match &self.data {
            NpyData::Str(v) => Ok(v.clone()),
            _ => Err("a string array, found numbers".into()),
        }
    }

    /// Rows of a 2-d array with `cols` columns, as `f64`.
    pub fn rows_f64(&self, cols: usize) -> Result<Vec<Vec<f64>>, String> {
        if self.shape.len() != 2 || self.shape[1] != cols {
            return Err(format!("shape (N, {cols}), found {:?}", self.shape));
        }
        Ok(self.to_f64()?.chunks(cols).map(|c| c.to_vec()).collect())
    }

    /// Rows of a 2-d array with `cols` columns, as `f32`.
    pub fn rows_f32(&self, cols: usize) -> Result<Vec<Vec<f32>>, String> {
        if self.shape.len() != 2 || self.shape[1] != cols {
            return Err(format!("shape (N, {cols}), found {:?}", self.shape));
        }
        Ok(self.to_f32()?.chunks(cols).map(|c| c.to_vec()).collect())
    }
}

fn header_value<'a>(header: &'a str, key: &str) -> Option<&'a str> {
    let pat = format!("'{key}':");
    let start = header.find(&pat)? + pat.len();
    let rest = header[start..].trim_start();
    if let Some(r) = rest.strip_prefix('(') {
        return Some(&r[..r.find(')')?]);
    }
    let end = rest.find([',', '}']).unwrap_or(rest.len());
    Some(rest[..end].trim())
}

/// Parses one `.npy` file's bytes; `what` names it in errors (e.g. `file.npz:key`).
pub fn parse_npy(bytes: &[u8], what: &str) -> Result<NpyArray, String> {
    let err = |m: &str| format!("{what}: {m}");
    if bytes.len() < 10 || &bytes[..6] != b"\x93NUMPY" {
        return Err(err("not an .npy array (bad magic)"));
    }
    let (hlen, hstart) = match bytes[6] {
        1 => (u16::from_le_bytes([bytes[8], bytes[9]]) as usize, 10usize),
        2 | 3 if bytes.len() >= 12 => (u32::from_le_bytes([bytes[8], bytes[9], bytes[10], bytes[11]]) as usize, 12),
        v => return Err(err(&format!("unsupported .npy version {v}"))),
    };
    let body_start = hstart.checked_add(hlen).filter(|e| *e <= bytes.len()).ok_or_else(|| err("truncated header"))?;
    let header = std::str::from_utf8(&bytes[hstart..body_start]).map_err(|_| err("header is not text"))?;
    let descr = header_value(header, "descr").ok_or_else(|| err("header has no 'descr'"))?.trim_matches(['\'', '"']);
    if header_value(header, "fortran_order").is_some_and(|v| v == "True") {
        return Err(err("Fortran-order arrays are not supported (save with C order)"));
    }
    let shape_txt = header_value(header, "shape").ok_or_else(|| err("header has no 'shape'"))?;
    let shape: Vec<usize> = shape_txt
        .split(',')
        .map(str::trim)
        .filter(|t| !t.is_empty())
        .map(|t| t.trim_end_matches('L').parse::<usize>().map_err(|_| err(&format!("bad shape '{shape_txt}'"))))
        .collect::<Result<_, _>>()?;
    let count = shape.iter().try_fold(1usize, |a, &d| a.checked_mul(d)).ok_or_else(|| err("shape overflows"))?;
    let body = &bytes[body_start..];
    let (kind, width) = descr.split_at(descr.len().min(2));
    let width: usize = width.parse().map_err(|_| err(&format!("unsupported dtype '{descr}'")))?;
    let need = count.checked_mul(width).ok_or_else(|| err("shape overflows"))?;
    let need = if kind.ends_with('U') { need.checked_mul(4).ok_or_else(|| err("shape overflows"))? } else { need };
    if body.len() < need {
        return Err(err(&format!("truncated data: {} bytes for {count} elements of '{descr}'", body.len())));
    }
    let body = &body[..need];
    let chunks = |n: usize| body.chunks_exact(n);
    let data = match (kind, width) {
        ("<f", 4) => NpyData::F32(chunks(4).map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()),
        ("<f", 8) => NpyData::F64(chunks(8).map(|c| f64::from_le_bytes(c.try_into().unwrap_or([0; 8]))).collect()),
        ("<i", 4) => NpyData::I32(chunks(4).map(|c| i32::from_le_bytes([c[0], c[1], c[2], c[3]])).collect()),
        ("<i", 8) => NpyData::I64(chunks(8).map(|c| i64::from_le_bytes(c.try_into().unwrap_or([0; 8]))).collect()),
        ("|u", 1) => NpyData::U8(body.to_vec()),
        ("|b", 1) => NpyData::Bool(body.iter().map(|b| *b != 0).collect()),
        ("<U", n) if n > 0 => NpyData::Str(
            chunks(4 * n)
                .map(|c| {
                    c.chunks_exact(4)
                        .map(|u| u32::from_le_bytes([u[0], u[1], u[2], u[3]]))
                        .take_while(|u| *u != 0)
                        .map(|u| char::from_u32(u).unwrap_or('\u{fffd}'))
                        .collect()
                })
                .collect(),
        ),
        ("|S", n) if n > 0 => {
            NpyData::Str(chunks(n).map(|c| String::from_utf8_lossy(c).trim_end_matches('\0').to_string()).collect())
        }
        ("|O", _) => return Err(err("object (pickled) arrays are not read; store strings as '<U' arrays")),
        _ => return Err(err(&format!("unsupported dtype '{descr}'"))),
    };
    Ok(NpyArray { shape, data })
}

/// Serialises an array as `.npy` version 1.0.
pub fn write_npy(a: &NpyArray) -> Vec<u8> {
    let (descr, body): (String, Vec<u8>) = match &a.data {
        NpyData::F32(v) => ("<f4".into(), v.iter().flat_map(|x| x.to_le_bytes()).collect()),
        NpyData::F64(v) => ("<f8".into(), v.iter().flat_map(|x| x.to_le_bytes()).collect()),
        NpyData::I32(v) => ("<i4".into(), v.iter().flat_map(|x| x.to_le_bytes()).collect()),
        NpyData::I64(v) => ("<i8".into(), v.iter().flat_map(|x| x.to_le_bytes()).collect()),
        NpyData::U8(v) => ("|u1".into(), v.clone()),
        NpyData::Bool(v) => ("|b1".into(), v.iter().map(|b| *b as u8).collect()),
        NpyData::Str(v) => {
            let n = v.iter().map(|s| s.chars().count()).max().unwrap_or(0).max(1);
            let mut body = Vec::with_capacity(v.len() * n * 4);
            for s in v {
                let mut k = 0;
                for c in s.chars() {
                    body.extend((c as u32).to_le_bytes());
                    k += 1;
                }
                body.resize(body.len() + (n - k) * 4, 0);
            }
            (format!("<U{n}"), body)
        }
    };
    let shape = match a.shape.len() {
        0 => "()".to_string(),
        1 => format!("({},)", a.shape[0]),
        _ => format!("({})", a.shape.iter().map(|d| d.to_string()).collect::<Vec<_>>().join(", ")),
    };
    let mut header = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape}, }}");
    let total = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - total % 64) % 64));
    header.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((header.len() as u16).to_le_bytes());
    out.extend(header.as_bytes());
    out.extend(body);
    out
}

/// Reads every array of an `.npz` archive, keyed by name without `.npy`.
pub fn read_npz(path: &Path) -> Result<BTreeMap<String, NpyArray>, DataError> {
    let bytes = std::fs::read(path).map_err(|e| DataError::io(path, e))?;
    read_npz_bytes(&bytes, path)
}

/// [`read_npz`] on bytes in memory; `path` names the archive in errors.
pub fn read_npz_bytes(bytes: &[u8], path: &Path) -> Result<BTreeMap<String, NpyArray>, DataError> {
    let mut zip = zip::ZipArchive::new(std::io::Cursor::new(bytes))
        .map_err(|e| DataError::field(path, "(archive)", &format!("a zip (.npz) archive: {e}")))?;
    let mut out = BTreeMap::new();
    for i in 0..zip.len() {
        let mut f = zip.by_index(i).map_err(|e| DataError::field(path, "(archive)", &e.to_string()))?;
        let name = f.name().trim_end_matches(".npy").to_string();
        let mut buf = Vec::new();
        f.read_to_end(&mut buf).map_err(|e| DataError::field(path, &name, &format!("readable data: {e}")))?;
        let arr = parse_npy(&buf, &name).map_err(|m| DataError::field(path, &name, &m))?;
        out.insert(name, arr);
    }
    Ok(out)
}

/// Writes arrays as a compressed `.npz` (deflate, like `np.savez_compressed`),
/// atomically.
pub fn write_npz(path: &Path, arrays: &BTreeMap<String, NpyArray>) -> Result<(), DataError> {
    let mut buf = std::io::Cursor::new(Vec::new());
    {
        let mut zip = zip::ZipWriter::new(&mut buf);
        let opts = zip::write::SimpleFileOptions::default().compression_method(zip::CompressionMethod::Deflated);
        for (name, a) in arrays {
            zip.start_file(format!("{name}.npy"), opts)
                .and_then(|_| zip.write_all(&write_npy(a)).map_err(Into::into))
                .map_err(|e| DataError::field(path, name, &format!("writable: {e}")))?;
        }
        zip.finish().map_err(|e| DataError::field(path, "(archive)", &e.to_string()))?;
    }
    hierrel_scene::io::atomic_write(path, buf.get_ref()).map_err(DataError::from)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn npy_round_trip_all_dtypes() {
        let arrays = [
            NpyArray::f32(vec![2, 3], vec![1.0, 2.0, 3.0, 4.0, 5.0, f32::MIN_POSITIVE]),
            NpyArray { shape: vec![2], data: NpyData::F64(vec![0.5, -1e300]) },
            NpyArray { shape: vec![1], data: NpyData::I64(vec![-7]) },
            NpyArray { shape: vec![3], data: NpyData::Bool(vec![true, false, true]) },
            NpyArray::strings(vec!["a".into(), "uid-ü".into(), String::new()]),
            NpyArray::scalar_str("bedroom"),
        ];
        for a in arrays {
            let bytes = write_npy(&a);
            assert_eq!((10 + u16::from_le_bytes([bytes[8], bytes[9]]) as usize) % 64, 0);
            assert_eq!(parse_npy(&bytes, "x").expect("parse"), a);
        }
    }

    #[test]
    fn bad_npy_is_an_error() {
        let good = write_npy(&NpyArray::f32(vec![4], vec![1.0; 4]));
        assert!(parse_npy(&good[..good.len() - 3], "k").unwrap_err().contains("truncated"));
        assert!(parse_npy(b"hello world!", "k").unwrap_err().contains("magic"));
        let obj = String::from_utf8_lossy(&good).replace("<f4", "|O8");
        assert!(parse_npy(obj.as_bytes(), "k").is_err());
        let huge = String::from_utf8_lossy(&good).replace("(4,)", "(99999999999999999999,)");
        assert!(parse_npy(huge.as_bytes(), "k").is_err());
    }
}
