//! The 3D-FUTURE side of an import: model categories, boxes and latents, each
//! read once per model.

use crate::future::{read_latent32, read_model_info, BoxCache, ModelBox};
use crate::DataError;
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// The 3D-FUTURE side: categories by model id, model folders, boxes (cached per
/// folder) and DiffuScene latents.
pub struct FutureLibrary {
    /// The 3D-FUTURE folder (one sub-folder per model id).
    pub(super) root: PathBuf,
    /// model id → raw category (`None`: null in `model_info.json`).
    models: HashMap<String, Option<String>>,
    /// The per-folder box cache of the models' `raw_model.obj` files.
    boxes: BoxCache,
    /// Boxes (or why there is none) already asked for, by model id.
    memo: HashMap<String, Result<ModelBox, String>>,
    /// DiffuScene latents already asked for, by model id (`None`: none readable).
    latents: HashMap<String, Option<[f32; 32]>>,
}

impl FutureLibrary {
    /// A library with no models (every valid furniture is then unmapped) and no
    /// box cache.
    pub fn empty(root: &Path) -> Self {
        Self {
            root: root.to_path_buf(),
            models: HashMap::new(),
            boxes: BoxCache::disabled(root),
            memo: HashMap::new(),
            latents: HashMap::new(),
        }
    }

    /// Opens a 3D-FUTURE folder holding `model_info.json` and one folder per model.
    /// Only `model_info.json` (and the box cache, if any) is read here; each model's
    /// `raw_model.obj` is read the first time a room needs its box.
    pub fn open(root: &Path) -> Result<Self, DataError> {
        let info = read_model_info(&root.join("model_info.json"))?;
        let models = info.into_iter().map(|m| (m.model_id, m.category)).collect();
        Ok(Self { models, boxes: BoxCache::open(root), ..Self::empty(root) })
    }

    /// The raw category of a model: `None` when `model_info.json` does not list it,
    /// `Some(None)` when its category is null.
    pub fn category(&self, jid: &str) -> Option<Option<&str>> {
        self.models.get(jid).map(|c| c.as_deref())
    }

    /// The local box of a model's `raw_model.obj` (in the OBJ's units, metres for
    /// 3D-FUTURE), read once per model; the error says why it has none.
    pub fn bounds(&mut self, jid: &str) -> Result<ModelBox, String> {
        if let Some(r) = self.memo.get(jid) {
            return r.clone();
        }
        let r = self.boxes.bounds(jid);
        self.memo.insert(jid.to_string(), r.clone());
        r
    }

    /// The box cache (reads, hits, where it was loaded from).
    pub fn box_cache(&self) -> &BoxCache {
        &self.boxes
    }

    /// Writes the box cache if it changed; returns the file written.
    pub fn save_cache(&mut self) -> Result<Option<PathBuf>, String> {
        self.boxes.save()
    }

    /// DiffuScene's 32-d latent of a model (`None` when its folder has no readable
    /// `raw_model_norm_pc_lat32.npz`), read once per model.
    pub(super) fn latent(&mut self, jid: &str) -> Option<[f32; 32]> {
        let root = &self.root;
        *self.latents.entry(jid.to_string()).or_insert_with(|| read_latent32(&root.join(jid)).ok().flatten())
    }
}
