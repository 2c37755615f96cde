//! The per-folder cache of model boxes (and mesh summaries), keyed by each
//! `raw_model.obj`'s size and modification time.

use super::{obj_bounds, ModelBox};
use crate::DataError;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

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
    /// Minimum corner of the triangles' axis-aligned box, in the OBJ's local frame.
    pub min: [f32; 3],
    /// Maximum corner of that box.
    pub max: [f32; 3],
    /// The 32-d shape feature (exactly 32 finite numbers in a valid summary).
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
