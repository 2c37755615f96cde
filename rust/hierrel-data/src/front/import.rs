//! The import driver: house files in file-name order, rooms deduplicated by
//! `instanceid` over the whole batch, each room through the parse stage, the rules
//! and the object assembly; bad files and rejected rooms go to the report.

use super::assemble::build_room;
use super::library::FutureLibrary;
use super::rules::{check_room, max_objects, room_type_matches, MIN_OBJECTS};
use super::schema::{index_furniture, index_meshes, json_list, room_parts};
use super::{ImportReport, RejectKind, Rejected, SplitTable};
use crate::DataError;
use hierrel_scene::{FeatureSource, RoomType, Scene, SceneSet};
use serde_json::Value;
use std::collections::{HashMap, HashSet};
use std::path::{Path, PathBuf};

/// Reads a list of ids, one a line (ATISS's `invalid_threed_front_rooms.txt`,
/// room `instanceid`s, and `black_list.txt`, 3D-FUTURE model ids); blank lines and
/// surrounding spaces are ignored.
pub fn read_id_list(path: &Path) -> Result<HashSet<String>, DataError> {
    let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
    Ok(text.lines().map(str::trim).filter(|l| !l.is_empty()).map(String::from).collect())
}

/// The optional ATISS lists. Without them every room that passes the other rules is
/// kept and has no split (the CLI then draws one by `--test-fraction`).
#[derive(Debug, Clone, Default)]
pub struct ImportOptions {
    /// `--splits`: only the rooms it lists are kept, each in its split.
    pub splits: Option<SplitTable>,
    /// `--invalid-rooms`: room `instanceid`s (or full ids) to drop.
    pub invalid_rooms: Option<HashSet<String>>,
    /// `--blacklist`: model ids; a room using one is dropped.
    pub blacklist: Option<HashSet<String>>,
}

/// Imports the rooms of type `room` from one house file on its own (no other file
/// to deduplicate against, no lists).
pub fn import_scene_file(
    path: &Path,
    room: RoomType,
    lib: &mut FutureLibrary,
    report: &mut ImportReport,
) -> Result<Vec<Scene>, DataError> {
    let text = std::fs::read_to_string(path).map_err(|e| DataError::io(path, e))?;
    import_scene_text(path, &text, room, lib, report)
}

/// [`import_scene_file`] on the file's text; `path` names it in errors and gives the
/// room ids their stem.
pub fn import_scene_text(
    path: &Path,
    text: &str,
    room: RoomType,
    lib: &mut FutureLibrary,
    report: &mut ImportReport,
) -> Result<Vec<Scene>, DataError> {
    import_house(path, text, room, lib, &ImportOptions::default(), &mut HashMap::new(), report)
}

/// Imports one house file: every room is read (rooms of other types still take
/// their `instanceid` in `seen`), the rooms of type `room` are filtered and built.
fn import_house(
    path: &Path,
    text: &str,
    room: RoomType,
    lib: &mut FutureLibrary,
    opts: &ImportOptions,
    seen: &mut HashMap<String, PathBuf>,
    report: &mut ImportReport,
) -> Result<Vec<Scene>, DataError> {
    let doc: Value = serde_json::from_str(text)
        .map_err(|e| DataError::field(path, "(json)", &format!("a 3D-FRONT house in JSON ({e})")))?;
    let Value::Object(top) = &doc else {
        return Err(DataError::field(path, "(top level)", "a JSON object (a 3D-FRONT house)"));
    };
    let furniture_list = json_list(path, top.get("furniture"), "furniture")?;
    let mesh_list = json_list(path, top.get("mesh"), "mesh")?;
    let Some(tree @ Value::Object(_)) = top.get("scene") else {
        return Err(DataError::field(path, "scene", "an object holding the room list"));
    };
    let rooms = json_list(path, tree.get("room"), "scene.room")?;

    // Furniture by uid: ATISS keeps only entries with "valid": true.
    let (furniture, not_valid) = index_furniture(path, furniture_list, &mut report.warnings);
    let meshes = index_meshes(path, mesh_list, &mut report.warnings);

    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    // ATISS's json_path: the file name up to its first dot.
    let stem = name.split('.').next().filter(|s| !s.is_empty()).unwrap_or(&name).to_string();
    let mut out = Vec::new();
    for (ri, r) in rooms.iter().enumerate() {
        let Some(kind) = r.get("type").and_then(Value::as_str) else {
            report.warnings.push(format!(
                "{}: field 'scene.room[{ri}].type': expected a room type string; room left out",
                path.display()
            ));
            continue;
        };
        let wanted = room_type_matches(room, kind);
        let inst = r.get("instanceid").and_then(Value::as_str).filter(|s| !s.is_empty());
        let id = match inst {
            Some(i) => format!("{stem}_{i}"),
            None => format!("{stem}_scene.room[{ri}]"),
        };
        if wanted {
            report.rooms_seen += 1;
        }
        let outcome = (|| {
            let Some(inst) = inst else {
                return Err((
                    RejectKind::Malformed,
                    format!("field 'scene.room[{ri}].instanceid': expected a non-empty string"),
                ));
            };
            let parts = room_parts(ri, r, &furniture, &not_valid, &meshes)?;
            if wanted {
                report.objects_skipped += parts.skipped;
            }
            if parts.furniture.len() < 2 {
                return Err((
                    RejectKind::ObjectCount,
                    format!("{} objects, outside {MIN_OBJECTS}..={}", parts.furniture.len(), max_objects(room)),
                ));
            }
            if let Some(first) = seen.get(inst) {
                return Err((
                    RejectKind::Duplicate,
                    format!("instanceid '{inst}' was already read from {}", first.display()),
                ));
            }
            seen.insert(inst.to_string(), path.to_path_buf());
            if !wanted {
                return Ok(None);
            }
            let checked = check_room(&id, inst, &parts, room, lib, opts)?;
            build_room(&id, &parts, checked, room, lib, report).map(Some)
        })();
        match outcome {
            Ok(Some(s)) => out.push(s),
            Ok(None) => {}
            Err((kind, reason)) if wanted => {
                report.rejected.push(Rejected { file: path.to_path_buf(), room: id, kind, reason })
            }
            Err(_) => {}
        }
    }
    Ok(out)
}

/// Imports every `*.json` house file under `scenes_dir` (ATISS's rules, no lists).
pub fn import(scenes_dir: &Path, future_dir: &Path, room: RoomType) -> Result<(SceneSet, ImportReport), DataError> {
    import_with(scenes_dir, future_dir, room, &ImportOptions::default())
}

/// Imports every `*.json` house file under `scenes_dir`, in file-name order, with the
/// lists of `opts`. Bad files and rejected rooms are reported; the good rooms are
/// kept. The 3D-FUTURE box cache is written back when it changed.
pub fn import_with(
    scenes_dir: &Path,
    future_dir: &Path,
    room: RoomType,
    opts: &ImportOptions,
) -> Result<(SceneSet, ImportReport), DataError> {
    let mut lib = FutureLibrary::open(future_dir)?;
    let mut files: Vec<(String, PathBuf)> = std::fs::read_dir(scenes_dir)
        .map_err(|e| DataError::io(scenes_dir, e))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "json"))
        .map(|p| (p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default(), p))
        .collect();
    files.sort();
    let mut report = ImportReport::default();
    let mut seen = HashMap::new();
    let mut scenes = Vec::new();
    for (_, f) in &files {
        report.files += 1;
        let r = std::fs::read_to_string(f)
            .map_err(|e| DataError::io(f, e))
            .and_then(|text| import_house(f, &text, room, &mut lib, opts, &mut seen, &mut report));
        match r {
            Ok(s) => scenes.extend(s),
            Err(e) => report.bad_files.push((f.clone(), e.to_string())),
        }
    }
    for (p, why) in &lib.box_cache().ignored {
        report.warnings.push(format!("{}: box cache ignored ({why}); rebuilt", p.display()));
    }
    report.models_read = lib.box_cache().reads;
    report.models_cached = lib.box_cache().hits;
    report.box_cache = match lib.save_cache() {
        Ok(Some(p)) => Some(p),
        Ok(None) => lib.box_cache().loaded_from.clone(),
        Err(e) => {
            report.warnings.push(e);
            None
        }
    };
    let fs = if !scenes.is_empty() && scenes.iter().all(|s| s.feature_source == FeatureSource::DiffusceneLatent) {
        FeatureSource::DiffusceneLatent
    } else {
        for s in &mut scenes {
            if s.feature_source != FeatureSource::DiffusceneLatent {
                continue;
            }
            // A mixed set cannot claim latents for some rooms only: zero them all.
            s.feature_source = FeatureSource::Zero;
            for o in &mut s.objects {
                o.feature = [0.0; 32];
            }
        }
        FeatureSource::Zero
    };
    for s in &mut scenes {
        s.feature_source = fs.clone();
    }
    Ok((
        SceneSet {
            room_type: room,
            feature_source: fs,
            provenance: format!("3D-FRONT {} + 3D-FUTURE {}", scenes_dir.display(), future_dir.display()),
            scenes,
        },
        report,
    ))
}
