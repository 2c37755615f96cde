//! 3D-FUTURE: category strings → hierrel classes, model bounding boxes, the real
//! model-size tables, `model_info.json`, OBJ bounds and DiffuScene latents.

use crate::npz;
use crate::DataError;
use hierrel_scene::RoomType;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Normalises a 3D-FUTURE category: lower case, single spaces, `" / "` → `"/"`.
pub fn normalize_category(raw: &str) -> String {
    let lower = raw.trim().to_lowercase();
    let single: Vec<&str> = lower.split_whitespace().collect();
    single.join(" ").replace(" / ", "/").replace("/ ", "/").replace(" /", "/")
}

/// Spellings that differ between 3D-FUTURE releases, mapped to the ATISS key.
fn canonical_category(norm: &str) -> &str {
    match norm {
        "sideboard/side cabinet/console" => "sideboard/side cabinet/console table",
        "three-seat/multi-person sofa" => "three-seat/multi-seat sofa",
        "lounge chair/book-chair/computer chair" => "lounge chair/cafe chair/office chair",
        "two-seat sofa" => "loveseat sofa",
        other => other,
    }
}

/// Maps a raw 3D-FUTURE category to the room type's class (ATISS's tables, with the
/// spelling variants of [`canonical_category`]); `None` for categories the room type
/// does not use (they are dropped, as in ATISS).
pub fn category_to_class(room: RoomType, raw: &str) -> Option<&'static str> {
    let norm = normalize_category(raw);
    let key = canonical_category(&norm);
    let class = match room {
        RoomType::Bedroom => match key {
            "desk" => "desk",
            "nightstand" => "nightstand",
            "king-size bed" => "double_bed",
            "single bed" => "single_bed",
            "kids bed" => "kids_bed",
            "ceiling lamp" => "ceiling_lamp",
            "pendant lamp" => "pendant_lamp",
            "bookcase/jewelry armoire" => "bookshelf",
            "tv stand" => "tv_stand",
            "wardrobe" => "wardrobe",
            "lounge chair/cafe chair/office chair" | "dining chair" | "classic chinese chair" => "chair",
            "armchair" => "armchair",
            "dressing table" => "dressing_table",
            "dressing chair" => "dressing_chair",
            "corner/side table" | "dining table" | "round end table" => "table",
            "drawer chest/corner cabinet" | "sideboard/side cabinet/console table" => "cabinet",
            "children cabinet" => "children_cabinet",
            "shelf" => "shelf",
            "footstool/sofastool/bed end stool/stool" => "stool",
            "coffee table" => "coffee_table",
            "loveseat sofa" | "three-seat/multi-seat sofa" | "l-shaped sofa" | "lazy sofa" | "chaise longue sofa" => {
                "sofa"
            }
            _ => return None,
        },
        RoomType::LivingRoom | RoomType::DiningRoom => match key {
            "bookcase/jewelry armoire" => "bookshelf",
            "desk" => "desk",
            "pendant lamp" => "pendant_lamp",
            "ceiling lamp" => "ceiling_lamp",
            "lounge chair/cafe chair/office chair" => "lounge_chair",
            "dining chair" => "dining_chair",
            "dining table" => "dining_table",
            "corner/side table" => "corner_side_table",
            "classic chinese chair" => "chinese_chair",
            "armchair" => "armchair",
            "shelf" => "shelf",
            "sideboard/side cabinet/console table" => "console_table",
            "footstool/sofastool/bed end stool/stool" | "barstool" => "stool",
            "round end table" => "round_end_table",
            "loveseat sofa" => "loveseat_sofa",
            "drawer chest/corner cabinet" | "children cabinet" => "cabinet",
            "wardrobe" => "wardrobe",
            "three-seat/multi-seat sofa" => "multi_seat_sofa",
            "wine cabinet" => "wine_cabinet",
            "coffee table" => "coffee_table",
            "lazy sofa" => "lazy_sofa",
            "chaise longue sofa" => "chaise_longue_sofa",
            "l-shaped sofa" => "l_shaped_sofa",
            "tv stand" => "tv_stand",
            _ => return None,
        },
    };
    Some(class)
}

/// Splits one CSV line (RFC 4180 quotes, no embedded newlines).
pub fn split_csv_line(line: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut cur = String::new();
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                cur.push('"');
                chars.next();
            }
            '"' => quoted = !quoted,
            ',' if !quoted => out.push(std::mem::take(&mut cur)),
            _ => cur.push(c),
        }
    }
    out.push(cur);
    out
}

fn parse_triple(s: &str) -> Option<[f64; 3]> {
    let v: Vec<f64> = s.split(',').filter(|t| !t.trim().is_empty()).filter_map(|t| t.trim().parse().ok()).collect();
    (v.len() == 3 && v.iter().all(|x| x.is_finite())).then(|| [v[0], v[1], v[2]])
}

/// Full extents (x, y, z) in metres from a model's local bounding box. 3D-FUTURE
/// mixes units: a box whose largest extent is over 10 is in centimetres.
pub fn extents_in_metres(min: [f64; 3], max: [f64; 3]) -> [f64; 3] {
    let e = [max[0] - min[0], max[1] - min[1], max[2] - min[2]];
    let scale = if e.iter().cloned().fold(0.0, f64::max) > 10.0 { 0.01 } else { 1.0 };
    [e[0] * scale, e[1] * scale, e[2] * scale]
}

/// One row of the real 3D-FUTURE statistics tables.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelRecord {
    pub model_id: String,
    pub category: String,
    pub extents: [f64; 3],
}

/// Reads `ModelCategoryMapping.csv` and `Models.csv` (the 3D-FRONT-ToolBox tables)
/// and joins them by model id. Rows with unparsable boxes are skipped and counted.
pub fn read_model_tables(mapping_csv: &Path, models_csv: &Path) -> Result<(Vec<ModelRecord>, usize), DataError> {
    let read = |p: &Path| std::fs::read_to_string(p).map_err(|e| DataError::io(p, e));
    let mapping = read(mapping_csv)?;
    let mut category: BTreeMap<String, String> = BTreeMap::new();
    let mut lines = mapping.lines();
    let header = split_csv_line(lines.next().unwrap_or(""));
    let (Some(id_col), Some(cat_col)) =
        (header.iter().position(|h| h == "model_id"), header.iter().position(|h| h == "category"))
    else {
        return Err(DataError::field(mapping_csv, "header", "columns 'model_id' and 'category'"));
    };
    for line in lines.filter(|l| !l.trim().is_empty()) {
        let f = split_csv_line(line);
        if let (Some(id), Some(cat)) = (f.get(id_col), f.get(cat_col)) {
            category.insert(id.clone(), cat.clone());
        }
    }
    let models = read(models_csv)?;
    let mut lines = models.lines();
    let header = split_csv_line(lines.next().unwrap_or(""));
    let col = |name: &str| header.iter().position(|h| h == name);
    let (Some(id_col), Some(min_col), Some(max_col)) = (col("id"), col("minPoint"), col("maxPoint")) else {
        return Err(DataError::field(models_csv, "header", "columns 'id', 'minPoint' and 'maxPoint'"));
    };
    let mut out = Vec::new();
    let mut skipped = 0;
    for line in lines.filter(|l| !l.trim().is_empty()) {
        let f = split_csv_line(line);
        let rec = (|| {
            let id = f.get(id_col)?;
            let min = parse_triple(f.get(min_col)?)?;
            let max = parse_triple(f.get(max_col)?)?;
            let cat = category.get(id)?;
            Some(ModelRecord { model_id: id.clone(), category: cat.clone(), extents: extents_in_metres(min, max) })
        })();
        match rec {
            Some(r) => out.push(r),
            None => skipped += 1,
        }
    }
    Ok((out, skipped))
}

/// Real furniture sizes per room type and class: full extents (x, y, z) in metres of
/// 3D-FUTURE models, the synthetic generator's size distributions.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ExtentTable {
    pub source: String,
    /// room type name → class → extents.
    pub rooms: BTreeMap<String, BTreeMap<String, Vec<[f32; 3]>>>,
}

/// The table shipped in `assets/data/class_extents.json` (built by
/// `hierrel data size-table` from the real 3D-FUTURE tables).
pub fn shipped_extent_table() -> Result<ExtentTable, DataError> {
    let text = include_str!("../../../assets/data/class_extents.json");
    serde_json::from_str(text)
        .map_err(|e| DataError::field(Path::new("assets/data/class_extents.json"), "rooms", &e.to_string()))
}

/// Builds the extent table: every model of a mapped category, with implausible
/// boxes (an extent under 2 cm or over 5 m) and the 2 % most extreme volumes at each
/// end dropped, at most `per_class` models per class (evenly spread by volume).
pub fn build_extent_table(records: &[ModelRecord], per_class: usize, source: &str) -> ExtentTable {
    let mut rooms = BTreeMap::new();
    for room in RoomType::ALL {
        let mut classes: BTreeMap<String, Vec<[f64; 3]>> = BTreeMap::new();
        for r in records {
            if let Some(c) = category_to_class(room, &r.category) {
                if r.extents.iter().all(|e| (0.02..=5.0).contains(e)) {
                    classes.entry(c.to_string()).or_default().push(r.extents);
                }
            }
        }
        let mut table = BTreeMap::new();
        for (c, mut v) in classes {
            v.sort_by(|a, b| (a[0] * a[1] * a[2]).total_cmp(&(b[0] * b[1] * b[2])));
            let cut = v.len() / 50;
            let v = &v[cut..v.len() - cut];
            let step = (v.len() as f64 / per_class.max(1) as f64).max(1.0);
            let picked: Vec<[f32; 3]> = (0..v.len().min(per_class))
                .map(|k| v[((k as f64 * step) as usize).min(v.len() - 1)])
                .map(|e| {
                    [
                        (e[0] * 1000.0).round() as f32 / 1000.0,
                        (e[1] * 1000.0).round() as f32 / 1000.0,
                        (e[2] * 1000.0).round() as f32 / 1000.0,
                    ]
                })
                .collect();
            table.insert(c, picked);
        }
        rooms.insert(room.name().to_string(), table);
    }
    ExtentTable { source: source.to_string(), rooms }
}

/// One entry of 3D-FUTURE's `model_info.json`.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct ModelInfo {
    pub model_id: String,
    #[serde(rename = "super-category", default)]
    pub super_category: Option<String>,
    #[serde(default)]
    pub category: Option<String>,
    #[serde(default)]
    pub style: Option<String>,
    #[serde(default)]
    pub theme: Option<String>,
    #[serde(default)]
    pub material: Option<String>,
}

/// Reads `model_info.json` (a list of model entries; null values allowed).
pub fn read_model_info(path: &Path) -> Result<Vec<ModelInfo>, DataError> {
    let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
    parse_model_info(&text, path)
}

/// [`read_model_info`] on text already read; `path` names it in errors.
pub fn parse_model_info(text: &str, path: &Path) -> Result<Vec<ModelInfo>, DataError> {
    let v: serde_json::Value =
        serde_json::from_str(text).map_err(|e| DataError::field(path, "(json)", &e.to_string()))?;
    parse_model_list(path, v)
}

fn parse_model_list(path: &Path, v: serde_json::Value) -> Result<Vec<ModelInfo>, DataError> {
    let serde_json::Value::Array(items) = v else {
        return Err(DataError::field(path, "(top level)", "a JSON list of models"));
    };
    items
        .into_iter()
        .enumerate()
        .map(|(i, item)| {
            serde_json::from_value(item).map_err(|e| DataError::field(path, &format!("[{i}]"), &e.to_string()))
        })
        .collect()
}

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

/// File name of the box cache inside a 3D-FUTURE folder.
pub const BOX_CACHE_FILE: &str = ".hierrel-box-cache.json";
const BOX_CACHE_FORMAT: &str = "hierrel.box_cache";
const BOX_CACHE_VERSION: u32 = 1;

/// One cached `raw_model.obj`: the file's size and modification time when it was
/// read, and its box (or why it could not be read).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
struct CachedBox {
    size: u64,
    mtime_ns: i64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    min: Option<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    max: Option<[f64; 3]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    error: Option<String>,
    /// What the mesh library derived from the triangles (or why it could not).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    mesh: Option<Result<MeshSummary, String>>,
}

/// What `hierrel_mesh::Library::open_future` derives from a model's triangles, cached
/// beside its box so a second open reads no OBJ: the triangles' box and the 32-d
/// shape feature.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MeshSummary {
    pub min: [f32; 3],
    pub max: [f32; 3],
    pub feature: Vec<f32>,
}

impl MeshSummary {
    fn valid(&self) -> bool {
        self.min.iter().chain(&self.max).chain(&self.feature).all(|v| v.is_finite())
            && (0..3).all(|k| self.min[k] <= self.max[k])
            && self.feature.len() == 32
    }
}

impl CachedBox {
    fn new(size: u64, mtime_ns: i64) -> Self {
        Self { size, mtime_ns, min: None, max: None, error: None, mesh: None }
    }

    /// Every part present is well formed, and at least one is.
    fn valid(&self) -> bool {
        let no_box = self.min.is_none() && self.max.is_none() && self.error.is_none();
        let mesh_ok = match &self.mesh {
            Some(Ok(m)) => m.valid(),
            _ => true,
        };
        (no_box || self.result().is_some()) && mesh_ok && !(no_box && self.mesh.is_none())
    }

    /// A box or an error, never both, finite and ordered: anything else read from a
    /// cache file is not trusted.
    fn result(&self) -> Option<Result<ModelBox, String>> {
        match (self.min, self.max, &self.error) {
            (Some(lo), Some(hi), None)
                if lo.iter().chain(&hi).all(|v| v.is_finite()) && (0..3).all(|k| lo[k] <= hi[k]) =>
            {
                Some(Ok((lo, hi)))
            }
            (None, None, Some(e)) => Some(Err(e.clone())),
            _ => None,
        }
    }
}

#[derive(Deserialize)]
struct BoxCacheFile {
    format: String,
    version: u32,
    models: BTreeMap<String, CachedBox>,
}

#[derive(Serialize)]
struct BoxCacheOut<'a> {
    format: &'a str,
    version: u32,
    models: &'a BTreeMap<String, CachedBox>,
}

/// `(size, modification time in ns since the epoch)` of a file.
fn fingerprint(meta: &std::fs::Metadata) -> (u64, i64) {
    let mtime = meta.modified().ok().map_or(0, |t| match t.duration_since(std::time::UNIX_EPOCH) {
        Ok(d) => i64::try_from(d.as_nanos()).unwrap_or(i64::MAX),
        Err(e) => -i64::try_from(e.duration().as_nanos()).unwrap_or(i64::MAX),
    });
    (meta.len(), mtime)
}

/// The boxes of a 3D-FUTURE folder's `<model id>/raw_model.obj` files, cached per
/// folder in [`BOX_CACHE_FILE`] (or, where the folder is not writable, in the user's
/// cache directory) and keyed by each OBJ's size and modification time: a model whose
/// file changed is read again, a cache file that does not parse or holds an entry
/// that is not a valid box is ignored and rebuilt, and the cache is written
/// atomically. Nothing is read at open; each model is read (or looked up) the first
/// time it is asked for.
#[derive(Debug)]
pub struct BoxCache {
    root: PathBuf,
    locations: Vec<PathBuf>,
    entries: BTreeMap<String, CachedBox>,
    dirty: bool,
    /// The cache file the entries came from, if one was read.
    pub loaded_from: Option<PathBuf>,
    /// Cache files that were present but ignored, with why.
    pub ignored: Vec<(PathBuf, String)>,
    /// OBJ files parsed since open.
    pub reads: usize,
    /// Boxes taken from the cache since open (their OBJ unchanged).
    pub hits: usize,
}

/// 64-bit FNV-1a, a stable name for a folder's cache file in the user cache.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| (h ^ *b as u64).wrapping_mul(0x0100_0000_01b3))
}

impl BoxCache {
    /// Where the cache of `root` is looked for and written, in order: the folder
    /// itself, then `$XDG_CACHE_HOME/hierrel` (or `~/.cache/hierrel`).
    pub fn locations(root: &Path) -> Vec<PathBuf> {
        let mut out = vec![root.join(BOX_CACHE_FILE)];
        let base = std::env::var_os("XDG_CACHE_HOME")
            .filter(|v| !v.is_empty())
            .map(PathBuf::from)
            .or_else(|| std::env::var_os("HOME").filter(|v| !v.is_empty()).map(|h| PathBuf::from(h).join(".cache")));
        if let Some(base) = base {
            let canon = std::fs::canonicalize(root).unwrap_or_else(|_| root.to_path_buf());
            let name = format!("boxes-{:016x}.json", fnv1a(canon.to_string_lossy().as_bytes()));
            out.push(base.join("hierrel").join(name));
        }
        out
    }

    /// Opens the cache of `root`: the first of [`BoxCache::locations`] that parses.
    pub fn open(root: &Path) -> Self {
        let mut c = Self::with_locations(root, Self::locations(root));
        for loc in c.locations.clone() {
            let Ok(text) = std::fs::read_to_string(&loc) else { continue };
            match serde_json::from_str::<BoxCacheFile>(&text) {
                Ok(f) if f.format == BOX_CACHE_FORMAT && f.version == BOX_CACHE_VERSION => {
                    let n = f.models.len();
                    let models: BTreeMap<String, CachedBox> = f.models.into_iter().filter(|(_, e)| e.valid()).collect();
                    if models.len() < n {
                        c.ignored.push((loc.clone(), format!("{} invalid entries left out", n - models.len())));
                        c.dirty = true;
                    }
                    c.entries = models;
                    c.loaded_from = Some(loc);
                    break;
                }
                Ok(f) => c.ignored.push((
                    loc,
                    format!("format '{}' version {}, not {BOX_CACHE_FORMAT} {BOX_CACHE_VERSION}", f.format, f.version),
                )),
                Err(e) => c.ignored.push((loc, format!("not a box cache ({e})"))),
            }
        }
        c
    }

    /// A cache of `root` that reads no file and writes none (every box is read).
    pub fn disabled(root: &Path) -> Self {
        Self::with_locations(root, Vec::new())
    }

    fn with_locations(root: &Path, locations: Vec<PathBuf>) -> Self {
        Self {
            root: root.to_path_buf(),
            locations,
            entries: BTreeMap::new(),
            dirty: false,
            loaded_from: None,
            ignored: Vec::new(),
            reads: 0,
            hits: 0,
        }
    }

    /// The box of model `jid`: from the cache when its `raw_model.obj` has the size
    /// and modification time recorded, else read from the file (and recorded).
    pub fn bounds(&mut self, jid: &str) -> Result<ModelBox, String> {
        let (path, size, mtime_ns) = self.obj_file(jid)?;
        if let Some(e) = self.entries.get(jid).filter(|e| e.size == size && e.mtime_ns == mtime_ns) {
            if let Some(r) = e.result() {
                self.hits += 1;
                return r;
            }
        }
        self.reads += 1;
        let r = obj_bounds(&path).map_err(|e| e.to_string());
        let entry = self.entry(jid, size, mtime_ns);
        (entry.min, entry.max, entry.error) = match &r {
            Ok((lo, hi)) => (Some(*lo), Some(*hi), None),
            Err(e) => (None, None, Some(e.clone())),
        };
        self.dirty = true;
        r
    }

    /// Model `jid`'s `raw_model.obj` with its size and modification time (the cache key);
    /// an id that is not a plain folder name is refused.
    fn obj_file(&self, jid: &str) -> Result<(PathBuf, u64, i64), String> {
        if jid.is_empty() || jid == "." || jid == ".." || jid.contains(['/', '\\']) {
            return Err(format!("model id '{jid}' is not a folder name"));
        }
        let path = self.root.join(jid).join("raw_model.obj");
        let meta = std::fs::metadata(&path).map_err(|e| DataError::io(&path, e).to_string())?;
        let (size, mtime_ns) = fingerprint(&meta);
        Ok((path, size, mtime_ns))
    }

    /// The entry of `jid` for a file of this size and time: the cached one when they
    /// match, else a new empty one in its place.
    fn entry(&mut self, jid: &str, size: u64, mtime_ns: i64) -> &mut CachedBox {
        let e = self.entries.entry(jid.to_string()).or_insert_with(|| CachedBox::new(size, mtime_ns));
        if (e.size, e.mtime_ns) != (size, mtime_ns) {
            *e = CachedBox::new(size, mtime_ns);
        }
        e
    }

    /// The mesh summary of model `jid`: from the cache when its `raw_model.obj` has the
    /// size and modification time recorded, else `read` from that file (and recorded,
    /// failures too, so a broken model is not parsed again until it changes).
    pub fn mesh_summary(
        &mut self,
        jid: &str,
        read: impl FnOnce(&Path) -> Result<MeshSummary, String>,
    ) -> Result<MeshSummary, String> {
        let (path, size, mtime_ns) = self.obj_file(jid)?;
        if let Some(m) =
            self.entries.get(jid).filter(|e| e.size == size && e.mtime_ns == mtime_ns).and_then(|e| e.mesh.clone())
        {
            self.hits += 1;
            return m;
        }
        self.reads += 1;
        let r = read(&path).and_then(|m| {
            if m.valid() {
                Ok(m)
            } else {
                Err(format!("{}: no finite box and 32-d feature", path.display()))
            }
        });
        self.entry(jid, size, mtime_ns).mesh = Some(r.clone());
        self.dirty = true;
        r
    }

    /// Writes the cache if it changed since open: to the first location that takes
    /// it. Returns the file written (`None` when nothing changed).
    pub fn save(&mut self) -> Result<Option<PathBuf>, String> {
        if !self.dirty || self.locations.is_empty() {
            return Ok(None);
        }
        let file = BoxCacheOut { format: BOX_CACHE_FORMAT, version: BOX_CACHE_VERSION, models: &self.entries };
        let text = serde_json::to_string(&file).map_err(|e| e.to_string())?;
        let mut errors = Vec::new();
        for loc in &self.locations {
            match hierrel_scene::io::atomic_write(loc, text.as_bytes()) {
                Ok(()) => {
                    self.dirty = false;
                    return Ok(Some(loc.clone()));
                }
                Err(e) => errors.push(e.to_string()),
            }
        }
        Err(format!("3D-FUTURE box cache not written: {}", errors.join("; ")))
    }
}

/// Reads DiffuScene's 32-d latent of a model (`raw_model_norm_pc_lat32.npz`, key
/// `latent`), when the file exists.
pub fn read_latent32(model_dir: &Path) -> Result<Option<[f32; 32]>, DataError> {
    let path: PathBuf = model_dir.join("raw_model_norm_pc_lat32.npz");
    if !path.is_file() {
        return Ok(None);
    }
    let arrays = npz::read_npz(&path)?;
    let Some(a) = arrays.get("latent") else {
        return Err(DataError::field(&path, "latent", "an array 'latent' of 32 numbers"));
    };
    let v = a.to_f32().map_err(|m| DataError::field(&path, "latent", &m))?;
    if v.len() != 32 || v.iter().any(|x| !x.is_finite()) {
        return Err(DataError::field(&path, "latent", &format!("32 finite numbers, found {}", v.len())));
    }
    let mut out = [0.0; 32];
    out.copy_from_slice(&v);
    Ok(Some(out))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn normalises_spellings() {
        assert_eq!(
            normalize_category("Lounge Chair / Cafe Chair / Office Chair"),
            "lounge chair/cafe chair/office chair"
        );
        assert_eq!(normalize_category("  King-size   Bed "), "king-size bed");
        assert_eq!(category_to_class(RoomType::Bedroom, "King-size Bed"), Some("double_bed"));
        assert_eq!(category_to_class(RoomType::Bedroom, "armchair"), Some("armchair"));
        assert_eq!(
            category_to_class(RoomType::LivingRoom, "Sideboard / Side Cabinet / Console"),
            Some("console_table")
        );
        assert_eq!(category_to_class(RoomType::LivingRoom, "Barstool"), Some("stool"));
        assert_eq!(category_to_class(RoomType::Bedroom, "Barstool"), None);
        assert_eq!(category_to_class(RoomType::LivingRoom, "Floor Lamp"), None);
    }

    #[test]
    fn csv_quotes_and_units() {
        let f = split_csv_line(r#"abc,"0, 0, 1",0,"-1.5,0.,-2","1.5,1,2""#);
        assert_eq!(f.len(), 5);
        assert_eq!(f[1], "0, 0, 1");
        let e = extents_in_metres(parse_triple(&f[3]).expect("min"), parse_triple(&f[4]).expect("max"));
        assert_eq!(e, [3.0, 1.0, 4.0]);
        let cm = extents_in_metres([-100.0, 0.0, -50.0], [100.0, 80.0, 50.0]);
        assert_eq!(cm, [2.0, 0.8, 1.0]);
        assert!(parse_triple(",13.283,190.1016,13.283").is_some());
    }
}
