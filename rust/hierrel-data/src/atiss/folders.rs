//! Reading a preprocessed folder: `dataset_stats.txt`'s class labels, every room
//! folder's `boxes.npz`, and the split CSV.

use super::boxes::read_room_keyed;
use super::{read_splits, BOXES_FILE, SPLITS_FILE, STATS_FILE};
use crate::DataError;
use hierrel_scene::{FeatureSource, RoomType, SceneSet};
use std::path::{Path, PathBuf};

/// Class names from `dataset_stats.txt` (`class_labels`, incl. "start"/"end").
fn read_stats_labels(dir: &Path) -> Result<Option<Vec<String>>, DataError> {
    let p = dir.join(STATS_FILE);
    if !p.is_file() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(&p).map_err(|e| DataError::io(&p, e))?;
    let v: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| DataError::field(&p, "(json)", &format!("JSON: {e}")))?;
    let labels = v
        .get("class_labels")
        .and_then(|l| l.as_array())
        .ok_or_else(|| DataError::field(&p, "class_labels", "a list of class names"))?;
    labels
        .iter()
        .map(|l| l.as_str().map(str::to_string).ok_or_else(|| DataError::field(&p, "class_labels", "strings")))
        .collect::<Result<Vec<_>, _>>()
        .map(Some)
}

/// Reads every room folder under `dir` (each folder not hidden is one room), with
/// the splits of `dir/`[`SPLITS_FILE`] when there is one ([`import_with_splits`]).
pub fn import(dir: &Path, room: RoomType) -> Result<(SceneSet, Vec<DataError>), DataError> {
    import_with_splits(dir, room, None)
}

/// Reads every room folder under `dir` (each folder not hidden is one room). Bad rooms
/// are reported and skipped: one without a readable `boxes.npz` file counts as bad.
/// With a split CSV — `splits`, else `dir/`[`SPLITS_FILE`] if present — each room
/// takes its split from the row of its key (`scene_id`, as ATISS; or its full id),
/// and a room with no
/// train/val/test row is reported and skipped, as ATISS's loader never sees it;
/// without one, no room has a split.
pub fn import_with_splits(
    dir: &Path,
    room: RoomType,
    splits: Option<&Path>,
) -> Result<(SceneSet, Vec<DataError>), DataError> {
    let labels = read_stats_labels(dir)?.unwrap_or_else(|| {
        let mut l: Vec<String> = room.classes().iter().map(|c| c.to_string()).collect();
        l.extend(["start".to_string(), "end".to_string()]);
        l
    });
    let csv: Option<PathBuf> = match splits {
        Some(p) => Some(p.to_path_buf()),
        None => Some(dir.join(SPLITS_FILE)).filter(|p| p.is_file()),
    };
    let split_of = csv.as_deref().map(read_splits).transpose()?;
    let mut folders: Vec<_> = std::fs::read_dir(dir)
        .map_err(|e| DataError::io(dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.is_dir() && !p.file_name().is_some_and(|n| n.to_string_lossy().starts_with('.')))
        .collect();
    folders.sort();
    let mut scenes = Vec::new();
    let mut errors = Vec::new();
    for f in folders {
        let boxes = f.join(BOXES_FILE);
        if !boxes.is_file() {
            let what = if boxes.exists() { "a file (this is a folder)" } else { "this file in the room folder" };
            errors.push(DataError::field(&boxes, BOXES_FILE, what));
            continue;
        }
        match read_room_keyed(&boxes, room, &labels) {
            Ok((mut s, key)) => match (&split_of, &csv) {
                (Some(table), Some(csv)) => match table.get(&key, &s.id) {
                    Some(split) => {
                        s.split = Some(split);
                        scenes.push(s);
                    }
                    None => errors.push(DataError::room(
                        &boxes,
                        &s.id,
                        "split",
                        &format!("a train, val or test row for '{key}' in {}", csv.display()),
                    )),
                },
                _ => scenes.push(s),
            },
            Err(e) => errors.push(e),
        }
    }
    let feature_source = match scenes.first() {
        Some(s) if scenes.iter().all(|o| o.feature_source == s.feature_source) => s.feature_source.clone(),
        _ => FeatureSource::Zero,
    };
    Ok((
        SceneSet {
            room_type: room,
            feature_source,
            provenance: format!("ATISS/DiffuScene folder {}", dir.display()),
            scenes,
        },
        errors,
    ))
}
