//! Triplets cached next to a data set (`<dataset>/triplets.json`), versioned and
//! invalidated when the data (hash of `scenes.json`) or the parameters change.

use crate::{RoomTriplets, TripletConfig};
use hierrel_scene::io::{atomic_write, fnv1a64, scene_set_from_json, IoError, SCENE_SET_FILE};
use hierrel_scene::Scene;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

pub const TRIPLETS_FILE: &str = "triplets.json";
pub const TRIPLETS_FORMAT: &str = "hierrel.triplets";
/// Bumped whenever the extraction's output changes for the same input.
/// 2: C2C keeps every inner-ring edge, split at crossing vertices.
pub const TRIPLETS_VERSION: u32 = 2;

/// The cached triplets of a data set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TripletSet {
    pub format: String,
    pub version: u32,
    pub config: TripletConfig,
    /// FNV-1a 64 of the data set's `scenes.json`, hex.
    pub data_hash: String,
    /// One entry per room, in the data set's order.
    pub rooms: Vec<RoomTriplets>,
}

/// What [`load_or_build`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CacheStatus {
    Hit,
    Built,
    /// A cache existed but was stale (other data, parameters or version).
    Rebuilt,
}

/// Extracts the triplets of every room ([`crate::try_extract`]: the first room or
/// setting it cannot take is the error).
pub fn extract_all(scenes: &[Scene], cfg: &TripletConfig) -> Result<Vec<RoomTriplets>, String> {
    scenes.iter().map(|s| crate::try_extract(s, cfg)).collect()
}

/// Loads `<dir>/triplets.json` if it matches the data and `cfg`, else extracts and
/// writes it atomically.
pub fn load_or_build(dir: &Path, cfg: &TripletConfig) -> Result<(TripletSet, CacheStatus), IoError> {
    let data_path = dir.join(SCENE_SET_FILE);
    let bytes = std::fs::read(&data_path).map_err(|source| IoError::Io { path: data_path.clone(), source })?;
    let hash = format!("{:016x}", fnv1a64(&bytes));
    let cache: PathBuf = dir.join(TRIPLETS_FILE);
    let mut status = CacheStatus::Built;
    if let Ok(text) = std::fs::read_to_string(&cache) {
        status = CacheStatus::Rebuilt;
        if let Ok(set) = serde_json::from_str::<TripletSet>(&text) {
            if set.format == TRIPLETS_FORMAT
                && set.version == TRIPLETS_VERSION
                && set.data_hash == hash
                && set.config == *cfg
            {
                return Ok((set, CacheStatus::Hit));
            }
        }
    }
    // Parse the bytes already read for the hash, not the file a second time.
    let text = std::str::from_utf8(&bytes)
        .map_err(|e| IoError::Syntax { path: data_path.clone(), msg: format!("not UTF-8 text: {e}") })?;
    let scenes = scene_set_from_json(&data_path, text)?.scenes;
    let set = TripletSet {
        format: TRIPLETS_FORMAT.into(),
        version: TRIPLETS_VERSION,
        config: cfg.clone(),
        data_hash: hash,
        rooms: extract_all(&scenes, cfg).map_err(|msg| IoError::Field {
            path: data_path.clone(),
            field: "scenes".into(),
            msg,
        })?,
    };
    atomic_write(&cache, serde_json::to_string(&set).unwrap_or_default().as_bytes())?;
    Ok((set, status))
}
