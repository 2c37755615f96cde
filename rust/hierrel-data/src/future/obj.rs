//! OBJ bounds: the vertex lines of a `raw_model.obj` and their axis-aligned box.

use crate::DataError;
use std::path::Path;

/// The lines of an OBJ file with their 1-based numbers: LF, CRLF and lone CR line
/// ends, a leading UTF-8 byte-order mark dropped.
pub fn obj_lines(text: &str) -> ObjLines<'_> {
    ObjLines { rest: text.strip_prefix('\u{feff}').unwrap_or(text), line: 0 }
}

/// Iterator of [`obj_lines`].
pub struct ObjLines<'a> {
    rest: &'a str,
    line: usize,
}

impl<'a> Iterator for ObjLines<'a> {
    type Item = (usize, &'a str);
    fn next(&mut self) -> Option<(usize, &'a str)> {
        if self.rest.is_empty() {
            return None;
        }
        self.line += 1;
        let bytes = self.rest.as_bytes();
        let (seg, skip) = match bytes.iter().position(|&b| b == b'\n' || b == b'\r') {
            Some(p) if bytes[p] == b'\r' && bytes.get(p + 1) == Some(&b'\n') => (p, 2),
            Some(p) => (p, 1),
            None => (bytes.len(), 0),
        };
        let line = &self.rest[..seg];
        self.rest = &self.rest[seg + skip..];
        Some((self.line, line))
    }
}

/// The coordinates of an OBJ `v` line (`v x y z [w | r g b]`), `None` for any other
/// statement; an error names what is wrong with a `v` line.
pub fn obj_vertex(line: &str) -> Option<Result<[f64; 3], &'static str>> {
    let mut it = line.split_whitespace();
    if it.next() != Some("v") {
        return None;
    }
    let mut c = [0.0; 3];
    for x in &mut c {
        match it.next().map(str::parse::<f64>) {
            Some(Ok(v)) if v.is_finite() => *x = v,
            _ => return Some(Err("a vertex 'v x y z' of finite numbers")),
        }
    }
    Some(Ok(c))
}

/// Axis-aligned bounds of the `v` lines of an OBJ file. Everything else — `mtllib`
/// naming a file that is missing, `vt`/`vn`, `f a/b/c` faces, groups, comments — is
/// ignored; fields may be separated by runs of spaces or tabs, numbers may be written
/// `1e-05`, lines may end in LF, CRLF or CR. A file without vertices is an error.
pub fn obj_bounds(path: &Path) -> Result<([f64; 3], [f64; 3]), DataError> {
    let bytes = std::fs::read(path).map_err(|e| DataError::io(path, e))?;
    parse_obj_bounds(&String::from_utf8_lossy(&bytes), path)
}

/// [`obj_bounds`] on text already read; `path` names it in errors.
pub fn parse_obj_bounds(text: &str, path: &Path) -> Result<([f64; 3], [f64; 3]), DataError> {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    let mut n = 0usize;
    for (k, line) in obj_lines(text) {
        let Some(v) = obj_vertex(line) else { continue };
        let c = v.map_err(|e| DataError::field(path, &format!("line {k}"), e))?;
        for a in 0..3 {
            lo[a] = lo[a].min(c[a]);
            hi[a] = hi[a].max(c[a]);
        }
        n += 1;
    }
    if n == 0 {
        return Err(DataError::field(path, "v", "at least one vertex"));
    }
    Ok((lo, hi))
}

/// A model's local axis-aligned box `(min, max)`.
pub type ModelBox = ([f64; 3], [f64; 3]);
