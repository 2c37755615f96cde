//! Triplets cached next to a data set (`<dataset>/triplets.json`), versioned and
//! invalidated when the data (hash of `scenes.json`) or the parameters change.

use crate::{RoomTriplets, TripletConfig};
use hierrel_scene::io::{atomic_write, fnv1a64, scene_set_from_json, IoError, SCENE_SET_FILE};
use hierrel_scene::Scene;
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// File name of the triplet cache in a data-set folder (beside `scenes.json`).
pub const TRIPLETS_FILE: &str = "triplets.json";
/// Value of a cache's `format` field; a file with any other is rebuilt.
pub const TRIPLETS_FORMAT: &str = "hierrel.triplets";
/// Bumped whenever the extraction's output changes for the same input.
/// 2: C2C keeps every inner-ring edge, split at crossing vertices.
pub const TRIPLETS_VERSION: u32 = 2;

/// The cached triplets of a data set.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TripletSet {
    /// The file kind, [`TRIPLETS_FORMAT`].
    pub format: String,
    /// [`TRIPLETS_VERSION`] of the build that wrote it; a cache of another version is
    /// rebuilt.
    pub version: u32,
    /// The parameters the triplets were extracted with; a cache made with others is
    /// rebuilt.
    pub config: TripletConfig,
    /// FNV-1a 64 of the data set's `scenes.json`, hex.
    pub data_hash: String,
    /// One entry per room, in the data set's order.
    pub rooms: Vec<RoomTriplets>,
}

/// What [`load_or_build`] did.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CacheStatus {
    /// The cache was current (same data, parameters and version) and was read.
    Hit,
    /// There was no cache (or it could not be read as text): extracted and written.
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
    let status = match cached(&cache, &hash, cfg) {
        Ok(set) => return Ok((set, CacheStatus::Hit)),
        Err(status) => status,
    };
    // Parse the bytes already read for the hash, not the file a second time.
    let text = std::str::from_utf8(&bytes)
        .map_err(|e| IoError::Syntax { path: data_path.clone(), msg: format!("not UTF-8 text: {e}") })?;
    let scenes = scene_set_from_json(&data_path, text)?.scenes;
    let set = build(&cache, hash, &scenes, cfg, &data_path)?;
    Ok((set, status))
}

/// The triplets of `rooms`, from the cache file `file` if it was built from exactly
/// these rooms (the hash of their JSON, in this order) with `cfg`, else extracted and
/// written there atomically. Training keeps its rooms' cache in the run folder: the
/// rooms it trains on are a data set's filtered, canonically ordered training split.
pub fn load_or_build_rooms(
    file: &Path,
    rooms: &[Scene],
    cfg: &TripletConfig,
) -> Result<(Vec<RoomTriplets>, CacheStatus), IoError> {
    let json = serde_json::to_vec(rooms).map_err(|e| IoError::Field {
        path: file.to_path_buf(),
        field: "rooms".into(),
        msg: e.to_string(),
    })?;
    let hash = format!("{:016x}", fnv1a64(&json));
    match cached(file, &hash, cfg) {
        Ok(set) => Ok((set.rooms, CacheStatus::Hit)),
        Err(status) => Ok((build(file, hash, rooms, cfg, file)?.rooms, status)),
    }
}

/// The cache at `file` if it is current for data `hash` and `cfg`; otherwise what
/// building it will be ([`CacheStatus::Built`] if there is none, else `Rebuilt`).
fn cached(file: &Path, hash: &str, cfg: &TripletConfig) -> Result<TripletSet, CacheStatus> {
    let Ok(text) = std::fs::read_to_string(file) else { return Err(CacheStatus::Built) };
    match serde_json::from_str::<TripletSet>(&text) {
        Ok(set)
            if set.format == TRIPLETS_FORMAT
                && set.version == TRIPLETS_VERSION
                && set.data_hash == hash
                && set.config == *cfg =>
        {
            Ok(set)
        }
        _ => Err(CacheStatus::Rebuilt),
    }
}

/// Extracts the triplets of `scenes` and writes them to `file` atomically; an
/// extraction error is reported against `data_path`.
fn build(
    file: &Path,
    hash: String,
    scenes: &[Scene],
    cfg: &TripletConfig,
    data_path: &Path,
) -> Result<TripletSet, IoError> {
    let set = TripletSet {
        format: TRIPLETS_FORMAT.into(),
        version: TRIPLETS_VERSION,
        config: cfg.clone(),
        data_hash: hash,
        rooms: extract_all(scenes, cfg).map_err(|msg| IoError::Field {
            path: data_path.to_path_buf(),
            field: "scenes".into(),
            msg,
        })?,
    };
    let json = serde_json::to_string(&set).map_err(|e| IoError::Field {
        path: file.to_path_buf(),
        field: "rooms".into(),
        msg: e.to_string(),
    })?;
    atomic_write(file, json.as_bytes())?;
    Ok(set)
}

#[cfg(test)]
mod tests {
    use super::*;
    use hierrel_data::synth::{synthesize, SynthConfig};
    use hierrel_scene::RoomType;

    #[test]
    fn a_room_cache_is_hit_only_for_the_same_rooms_and_settings() {
        let table = hierrel_data::future::shipped_extent_table().expect("table");
        let cfg_synth = SynthConfig { room: RoomType::LivingRoom, count: 6, seed: 2, test_fraction: 0.0 };
        let rooms = synthesize(&cfg_synth, &table).expect("synth").scenes;
        let dir = std::env::temp_dir().join(format!("hierrel-cache-{}", std::process::id()));
        std::fs::create_dir_all(&dir).expect("dir");
        let file = dir.join(TRIPLETS_FILE);
        let cfg = TripletConfig::default();
        let want: Vec<RoomTriplets> = rooms.iter().map(|s| crate::extract(s, &cfg)).collect();
        let (got, status) = load_or_build_rooms(&file, &rooms, &cfg).expect("build");
        assert_eq!((status, &got), (CacheStatus::Built, &want));
        let (got, status) = load_or_build_rooms(&file, &rooms, &cfg).expect("hit");
        assert_eq!((status, &got), (CacheStatus::Hit, &want), "the cached triplets are the extracted ones exactly");
        // Other settings, other rooms, or a broken file: extracted again.
        let eps = TripletConfig { eps: cfg.eps + 0.5, ..cfg.clone() };
        assert_eq!(load_or_build_rooms(&file, &rooms, &eps).expect("rebuilt").1, CacheStatus::Rebuilt);
        let mut moved = rooms.clone();
        moved[3].objects[0].position[0] += 0.01;
        let (got, status) = load_or_build_rooms(&file, &moved, &cfg).expect("rebuilt");
        assert_eq!(status, CacheStatus::Rebuilt);
        assert_eq!(got[3], crate::extract(&moved[3], &cfg));
        std::fs::write(&file, "{ not json").expect("write");
        assert_eq!(load_or_build_rooms(&file, &rooms, &cfg).expect("rebuilt").1, CacheStatus::Rebuilt);
        assert_eq!(load_or_build_rooms(&file, &rooms, &cfg).expect("hit").1, CacheStatus::Hit);
        // An unwritable place (under a file) is an error naming it.
        let e = load_or_build_rooms(&file.join("triplets.json"), &rooms, &cfg).expect_err("unwritable");
        assert!(e.to_string().contains(&*file.to_string_lossy()), "{e}");
        std::fs::remove_dir_all(dir).ok();
    }
}
