//! The ATISS/DiffuScene preprocessed format: one folder per room with `boxes.npz`,
//! a top-level `dataset_stats.txt` (JSON) and the split CSV, both ways. The layout
//! follows what ATISS's and DiffuScene's `preprocess_data.py` write and what their
//! `CachedThreedFront` reads (see docs/data.md, "The ATISS/DiffuScene export").
//!
//! **Folder names and ids.** ATISS names a room's folder by its `scene_uid`,
//! `<json_path>_<scene_id>` (the house file's stem, then the room's instance id), and
//! its loader keeps the folders whose `name.split("_")[1]` is listed in the split
//! CSV (`scene_id,split` rows). A room id of 3D-FRONT's form, `<stem>_<instanceid>`
//! with both parts of letters, digits and `-` only (what `import-front` makes), is
//! written exactly so: `json_path` = stem, `scene_id` = instance id. Any other id
//! (synthetic rooms, ids with several `_` or other characters, an instance id that
//! another room of the set already uses) gets `json_path` = [`OWN_PREFIX`] and
//! `scene_id` = the id with every byte outside `[A-Za-z0-9-]` written `%XX`
//! ([`escape_key`]), so `scene_id` never holds `_` and the folder splits back at
//! its one `_`. Reading inverts it: `json_path` [`OWN_PREFIX`] → the unescaped
//! `scene_id`, else `scene_uid` (a real ATISS room comes back as
//! `<stem>_<instanceid>`, the id `import-front` gives it).
//!
//! `boxes.npz` keys written, with ATISS's dtypes: `uids`, `jids` (`<U`), `scene_id`,
//! `scene_uid`, `scene_type`, `json_path` (0-d `<U`), `room_layout` (256×256×1
//! `uint8` floor mask, 255 on the floor, covering ±3.1 m for bedrooms and ±6.2 m
//! otherwise — the FID render extent), `floor_plan_vertices` (V×3 `float64`, y = 0),
//! `floor_plan_faces` (F×3 `int64`), `floor_plan_centroid` (3 `float64`),
//! `class_labels` (N×(C+2) `float32` one-hot over the classes then "start", "end"),
//! `translations`, `sizes` (half-extents), `angles` (N×1, radians) and DiffuScene's
//! `objfeats_32` (N×32), all `float32`. What the format has no place for travels in
//! keys the loaders never read: `hierrel_floor_polygon_sizes` (the floor polygons'
//! vertex counts: `floor_plan_vertices` holds the polygons one after the other),
//! `hierrel_doors` (D×5: centre x, z, width, inward x, z), `hierrel_ceiling_height`
//! and `hierrel_feature_source` (JSON), so export → import gives the room back
//! field for field. Reading accepts any numeric dtype and needs only
//! `class_labels`, `translations`, `sizes`, `angles` and the floor plan.

use crate::dataset::Bounds;
use crate::npz::{read_npz, write_npz, NpyArray, NpyData};
use crate::DataError;
use glam::DVec2;
use hierrel_scene::render::{fill_polygon, Viewport};
use hierrel_scene::{Door, FeatureSource, FloorPlan, RoomType, Scene, SceneObject, SceneSet, Split};
use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};

pub const STATS_FILE: &str = "dataset_stats.txt";
pub const BOXES_FILE: &str = "boxes.npz";
/// The split CSV written beside the room folders (ATISS's `annotation_file`
/// format: `scene_id,split` rows, no header). Its name splits at `_` with a `.` in
/// the second part, which no room key holds, so ATISS's folder scan passes over it.
pub const SPLITS_FILE: &str = "dataset_splits.csv";
/// The `json_path` of rooms whose id is not of 3D-FRONT's `<stem>_<instanceid>` form.
pub const OWN_PREFIX: &str = "hierrel";
/// Longest folder name written, bytes (the usual file-name limit).
pub const MAX_FOLDER_NAME: usize = 255;

/// How one room is named in the ATISS layout: its folder is
/// `<json_path>_<scene_id>` (= `scene_uid`) and its split-CSV key is `scene_id`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct AtissName {
    pub json_path: String,
    pub scene_id: String,
}

impl AtissName {
    /// `<json_path>_<scene_id>`: ATISS's `scene_uid` and the room's folder name.
    pub fn scene_uid(&self) -> String {
        format!("{}_{}", self.json_path, self.scene_id)
    }
}

fn key_char(b: u8) -> bool {
    b.is_ascii_alphanumeric() || b == b'-'
}

/// The id with every byte outside `[A-Za-z0-9-]` written `%XX` (so no `_`, `.` or
/// path separator is left); [`unescape_key`] inverts it.
pub fn escape_key(id: &str) -> String {
    let mut out = String::with_capacity(id.len());
    for b in id.bytes() {
        if key_char(b) {
            out.push(b as char);
        } else {
            out.push_str(&format!("%{b:02X}"));
        }
    }
    out
}

/// Inverse of [`escape_key`]; `None` for text it cannot have written.
pub fn unescape_key(key: &str) -> Option<String> {
    let b = key.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' {
            let hex = std::str::from_utf8(b.get(i + 1..i + 3)?).ok()?;
            out.push(u8::from_str_radix(hex, 16).ok()?);
            i += 3;
        } else if key_char(b[i]) {
            out.push(b[i]);
            i += 1;
        } else {
            return None;
        }
    }
    String::from_utf8(out).ok()
}

/// `(stem, instanceid)` when `id` has 3D-FRONT's form: one `_` between two
/// non-empty parts of `[A-Za-z0-9-]`, the stem not [`OWN_PREFIX`].
fn front_parts(id: &str) -> Option<(&str, &str)> {
    let (a, b) = id.split_once('_')?;
    let ok = |s: &str| !s.is_empty() && s.bytes().all(key_char);
    (ok(a) && ok(b) && a != OWN_PREFIX).then_some((a, b))
}

/// The ATISS names of a set's rooms (see the module docs): 3D-FRONT-form ids keep
/// their stem and instance id unless another room has the same key; every key is
/// unique, every folder name too (ignoring letter case) and fits
/// [`MAX_FOLDER_NAME`]. Else the message says which rooms clash.
pub fn atiss_names<'a>(ids: impl IntoIterator<Item = &'a str>) -> Result<Vec<AtissName>, String> {
    let ids: Vec<&str> = ids.into_iter().collect();
    let escaped: Vec<String> = ids.iter().map(|i| escape_key(i)).collect();
    let front: Vec<Option<(&str, &str)>> = ids.iter().map(|i| front_parts(i)).collect();
    let mut uses: HashMap<&str, usize> = HashMap::new();
    for (f, e) in front.iter().zip(&escaped) {
        *uses.entry(f.map_or(e.as_str(), |(_, b)| b)).or_default() += 1;
    }
    let mut seen: HashMap<String, usize> = HashMap::new();
    let mut out = Vec::with_capacity(ids.len());
    for (i, (f, e)) in front.iter().zip(&escaped).enumerate() {
        let name = match f {
            Some((a, b)) if uses[b] == 1 => AtissName { json_path: a.to_string(), scene_id: b.to_string() },
            _ => AtissName { json_path: OWN_PREFIX.into(), scene_id: e.clone() },
        };
        let folder = name.scene_uid();
        if folder.len() > MAX_FOLDER_NAME {
            return Err(format!(
                "room {i} ('{}'): its folder name would be {} bytes, over {MAX_FOLDER_NAME}: use a shorter id",
                ids[i],
                folder.len()
            ));
        }
        if let Some(j) = seen.insert(folder.to_ascii_lowercase(), i) {
            return Err(if ids[i] == ids[j] {
                format!("rooms {j} and {i} have the same id '{}': each room needs an id of its own", ids[i])
            } else {
                format!(
                    "rooms {j} ('{}') and {i} ('{}') would be written to one folder (ids that differ only in letter case): rename one",
                    ids[j], ids[i]
                )
            });
        }
        out.push(name);
    }
    Ok(out)
}

/// The room id that an exported room's names stand for (the inverse of
/// [`atiss_names`]); a real ATISS room gives its `scene_uid`.
pub fn id_from_names(json_path: Option<&str>, scene_id: Option<&str>, scene_uid: Option<&str>) -> Option<String> {
    if json_path == Some(OWN_PREFIX) {
        if let Some(id) = scene_id.and_then(unescape_key) {
            return Some(id);
        }
    }
    scene_uid.or(scene_id).map(str::to_string)
}

/// The CSV name of a room's split (a room without one is a training room).
fn split_name(s: Option<Split>) -> &'static str {
    crate::splits::split_name(s.unwrap_or(Split::Train))
}

pub use crate::splits::read_splits;

/// The floor mask ATISS calls `room_layout`.
pub fn room_layout_mask(scene: &Scene, size: u32) -> Vec<u8> {
    let half = scene.room_type.render_half_extent();
    let vp = Viewport { origin: DVec2::splat(-half), scale: size as f64 / (2.0 * half) };
    let mut img = image::RgbImage::new(size, size);
    for poly in scene.floor.polygons_f64() {
        let px: Vec<DVec2> = poly.iter().map(|p| vp.to_px(*p)).collect();
        fill_polygon(&mut img, &px, [255, 255, 255]);
    }
    img.pixels().map(|p| p.0[0]).collect()
}

/// DiffuScene's feature bounds `[std, min, max]` over every value of every object's
/// feature (population std, as numpy's `std()`). A set whose values are all equal
/// (zero features) gets `min − 1`, `max + 1`, so the loader's
/// `(x − min) / (max − min)` stays finite and maps them to 0.
pub fn feature_bounds(scenes: &[&Scene]) -> [f64; 3] {
    let vals = || scenes.iter().flat_map(|s| &s.objects).flat_map(|o| o.feature.iter().map(|v| *v as f64));
    let n = vals().count().max(1) as f64;
    let mean = vals().sum::<f64>() / n;
    let std = (vals().map(|v| (v - mean) * (v - mean)).sum::<f64>() / n).sqrt();
    let (mut lo, mut hi) = vals().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), v| (a.min(v), b.max(v)));
    if lo >= hi || !lo.is_finite() || !hi.is_finite() {
        let c = if lo.is_finite() { lo } else { 0.0 };
        (lo, hi) = (c - 1.0, c + 1.0);
    }
    [std, lo, hi]
}

fn json<T: serde::Serialize + ?Sized>(v: &T) -> String {
    serde_json::to_string(v).unwrap_or_else(|_| "null".into())
}

/// A JSON object with its keys in the given order (ATISS's dicts are ordered by
/// count; `serde_json`'s map would sort them by name).
fn ordered_object(pairs: &[(String, String)]) -> String {
    let body: Vec<String> = pairs.iter().map(|(k, v)| format!("{}: {v}", json(k))).collect();
    format!("{{{}}}", body.join(", "))
}

/// The text of `dataset_stats.txt` for `scenes` (the train + val rooms) with the
/// given bounds: ATISS's keys in ATISS's order — `bounds_translations` (min xyz,
/// max xyz), `bounds_sizes`, `bounds_angles` ([min, max]), `class_labels` (the
/// classes, then "start", "end"), `object_types`, `class_frequencies`,
/// `class_order` and `count_furniture` (by count, most frequent first) — then
/// DiffuScene's `bounds_objfeats_32` as `[std, min, max]` ([`feature_bounds`]).
/// `object_types` is the room type's whole class list (ATISS lists the classes the
/// train rooms hold: the same 21 or 24 on 3D-FRONT), so the one-hot width is fixed.
pub fn stats_text(room: RoomType, scenes: &[&Scene], b: &Bounds) -> String {
    let classes = room.classes();
    let mut count: BTreeMap<&str, usize> = classes.iter().map(|c| (*c, 0)).collect();
    for s in scenes {
        for o in &s.objects {
            *count.entry(o.class.as_str()).or_default() += 1;
        }
    }
    let total = count.values().sum::<usize>().max(1) as f64;
    let mut by_count: Vec<(&str, usize)> = count.iter().map(|(k, v)| (*k, *v)).collect();
    by_count.sort_by(|a, b| b.1.cmp(&a.1).then(a.0.cmp(b.0)));
    let mut labels: Vec<&str> = classes.to_vec();
    labels.extend(["start", "end"]);
    let dict = |f: &dyn Fn(usize, usize) -> String| {
        ordered_object(&by_count.iter().enumerate().map(|(i, (k, v))| (k.to_string(), f(i, *v))).collect::<Vec<_>>())
    };
    let pairs = [
        ("bounds_translations", json(&b.translations)),
        ("bounds_sizes", json(&b.sizes)),
        ("bounds_angles", json(&b.angles)),
        ("class_labels", json(&labels)),
        ("object_types", json(classes)),
        ("class_frequencies", dict(&|_, v| json(&(v as f64 / total)))),
        ("class_order", dict(&|i, _| i.to_string())),
        ("count_furniture", dict(&|_, v| v.to_string())),
        ("bounds_objfeats_32", json(&feature_bounds(scenes))),
    ];
    ordered_object(&pairs.map(|(k, v)| (k.to_string(), v)))
}

/// Refuses to write into a folder that holds entries other than this export's
/// (ATISS's loader reads every entry's name as a room folder).
fn check_out_folder(out: &Path, folders: &[String]) -> Result<(), DataError> {
    let Ok(entries) = std::fs::read_dir(out) else { return Ok(()) };
    let ours: std::collections::HashSet<&str> =
        folders.iter().map(String::as_str).chain([STATS_FILE, SPLITS_FILE]).collect();
    let mut foreign: Vec<String> = entries
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| !n.starts_with('.') && !ours.contains(n.as_str()))
        .collect();
    if foreign.is_empty() {
        return Ok(());
    }
    foreign.sort();
    let more = if foreign.len() > 3 { format!(" and {} more", foreign.len() - 3) } else { String::new() };
    foreign.truncate(3);
    Err(DataError::field(
        out,
        "(folder)",
        &format!(
            "an empty folder or one holding this export only (the ATISS loader takes every entry for a room); found {}{more}",
            foreign.join(", ")
        ),
    ))
}

/// Writes a scene set in the ATISS/DiffuScene layout under `out`: one folder per
/// room, `dataset_stats.txt` and the split CSV [`SPLITS_FILE`] (rooms without a
/// split are listed as train). The stats use the train (+ val) rooms, or all rooms
/// when every room is test.
pub fn export(set: &SceneSet, out: &Path) -> Result<usize, DataError> {
    let room = set.room_type;
    let train: Vec<&Scene> = set.scenes.iter().filter(|s| !matches!(s.split, Some(Split::Test))).collect();
    let basis = if train.is_empty() { set.scenes.iter().collect() } else { train };
    let b = Bounds::min_max(basis.iter().copied(), false)
        .ok_or_else(|| DataError::field(out, "scenes", "at least one room with objects"))?;
    let c = room.classes().len();
    let names = atiss_names(set.scenes.iter().map(|s| s.id.as_str()))
        .map_err(|e| DataError::field(out, "scenes", &format!("rooms with ids of their own ({e})")))?;
    let folders: Vec<String> = names.iter().map(AtissName::scene_uid).collect();
    check_out_folder(out, &folders)?;
    let mut csv = String::new();
    for ((s, name), folder) in set.scenes.iter().zip(&names).zip(&folders) {
        let n = s.objects.len();
        let mut a: BTreeMap<String, NpyArray> = BTreeMap::new();
        a.insert("uids".into(), NpyArray::strings((0..n).map(|i| format!("{}-{i}", s.id)).collect()));
        a.insert(
            "jids".into(),
            NpyArray::strings(s.objects.iter().map(|o| o.model_id.clone().unwrap_or_default()).collect()),
        );
        a.insert("scene_id".into(), NpyArray::scalar_str(&name.scene_id));
        a.insert("scene_uid".into(), NpyArray::scalar_str(folder));
        a.insert("json_path".into(), NpyArray::scalar_str(&name.json_path));
        a.insert("scene_type".into(), NpyArray::scalar_str(room.name()));
        a.insert(
            "room_layout".into(),
            NpyArray { shape: vec![256, 256, 1], data: NpyData::U8(room_layout_mask(s, 256)) },
        );
        // Triangulation keeps each polygon's vertices, in order, one polygon after
        // the other: the sizes give the polygons back.
        let (verts, faces) = s.floor.triangulate();
        a.insert(
            "floor_plan_vertices".into(),
            NpyArray::f64(vec![verts.len(), 3], verts.iter().flat_map(|v| [v.x, 0.0, v.y]).collect()),
        );
        a.insert(
            "floor_plan_faces".into(),
            NpyArray {
                shape: vec![faces.len(), 3],
                data: NpyData::I64(faces.iter().flat_map(|f| f.map(|i| i as i64)).collect()),
            },
        );
        a.insert("floor_plan_centroid".into(), NpyArray::f64(vec![3], vec![0.0; 3]));
        let mut labels = vec![0.0f32; n * (c + 2)];
        for (i, o) in s.objects.iter().enumerate() {
            if let Some(k) = room.class_index(&o.class) {
                labels[i * (c + 2) + k] = 1.0;
            }
        }
        a.insert("class_labels".into(), NpyArray::f32(vec![n, c + 2], labels));
        a.insert("translations".into(), NpyArray::f32(vec![n, 3], s.objects.iter().flat_map(|o| o.position).collect()));
        a.insert("sizes".into(), NpyArray::f32(vec![n, 3], s.objects.iter().flat_map(|o| o.size).collect()));
        a.insert("angles".into(), NpyArray::f32(vec![n, 1], s.objects.iter().map(|o| o.yaw).collect()));
        a.insert("objfeats_32".into(), NpyArray::f32(vec![n, 32], s.objects.iter().flat_map(|o| o.feature).collect()));
        a.insert(
            "hierrel_floor_polygon_sizes".into(),
            NpyArray {
                shape: vec![s.floor.polygons.len()],
                data: NpyData::I64(s.floor.polygons.iter().map(|p| p.len() as i64).collect()),
            },
        );
        a.insert(
            "hierrel_doors".into(),
            NpyArray::f32(
                vec![s.doors.len(), 5],
                s.doors.iter().flat_map(|d| [d.center[0], d.center[1], d.width, d.inward[0], d.inward[1]]).collect(),
            ),
        );
        a.insert("hierrel_ceiling_height".into(), NpyArray::f32(vec![], vec![s.ceiling_height]));
        a.insert("hierrel_feature_source".into(), NpyArray::scalar_str(&json(&s.feature_source)));
        write_npz(&out.join(folder).join(BOXES_FILE), &a)?;
        csv.push_str(&format!("{},{}\n", name.scene_id, split_name(s.split)));
    }
    hierrel_scene::io::atomic_write(&out.join(STATS_FILE), stats_text(room, &basis, &b).as_bytes())?;
    hierrel_scene::io::atomic_write(&out.join(SPLITS_FILE), csv.as_bytes())?;
    Ok(set.scenes.len())
}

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

/// Reads one `boxes.npz` into a scene of type `room`; `labels` are the class-label
/// columns (default: the room type's classes, then "start", "end").
pub fn read_room(path: &Path, room: RoomType, labels: &[String]) -> Result<Scene, DataError> {
    read_room_keyed(path, room, labels).map(|(s, _)| s)
}

/// [`read_room`], with the room's split-CSV key: its `scene_id`, else what ATISS's
/// loader takes from the folder name (`name.split("_")[1]`).
fn read_room_keyed(path: &Path, room: RoomType, labels: &[String]) -> Result<(Scene, String), DataError> {
    let a = read_npz(path)?;
    let get = |k: &str| a.get(k).ok_or_else(|| DataError::field(path, k, "this array in boxes.npz"));
    let text = |k: &str| a.get(k).and_then(|v| v.to_strings().ok()).and_then(|v| v.into_iter().next());
    let folder =
        path.parent().and_then(|p| p.file_name()).map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    let (json_path, scene_id, scene_uid) = (text("json_path"), text("scene_id"), text("scene_uid"));
    let id = id_from_names(json_path.as_deref(), scene_id.as_deref(), scene_uid.as_deref())
        .unwrap_or_else(|| folder.clone());
    let key = scene_id.unwrap_or_else(|| folder.split('_').nth(1).unwrap_or(&folder).to_string());
    let room_err = |field: &str, expected: &str| DataError::room(path, &id, field, expected);
    let cl = get("class_labels")?;
    let w = labels.len();
    let rows = cl.rows_f32(w).map_err(|m| room_err("class_labels", &m))?;
    let n = rows.len();
    let tr = get("translations")?.rows_f32(3).map_err(|m| room_err("translations", &m))?;
    let sz = get("sizes")?.rows_f32(3).map_err(|m| room_err("sizes", &m))?;
    let an = get("angles")?.to_f32().map_err(|m| room_err("angles", &m))?;
    if tr.len() != n || sz.len() != n || an.len() != n {
        return Err(room_err("translations/sizes/angles", &format!("{n} rows each, like class_labels")));
    }
    let feats = match a.get("objfeats_32") {
        Some(f) => Some(f.rows_f32(32).map_err(|m| room_err("objfeats_32", &m))?),
        None => None,
    };
    if feats.as_ref().is_some_and(|f| f.len() != n) {
        return Err(room_err("objfeats_32", &format!("{n} rows")));
    }
    let jids = a.get("jids").and_then(|j| j.to_strings().ok()).unwrap_or_default();
    let mut objects = Vec::with_capacity(n);
    for i in 0..n {
        let (k, v) =
            rows[i].iter().enumerate().fold((0, f32::NEG_INFINITY), |m, (k, v)| if *v > m.1 { (k, *v) } else { m });
        if v <= 0.0 {
            return Err(room_err(&format!("class_labels[{i}]"), "a one-hot row"));
        }
        let name = &labels[k];
        let class = room
            .classes()
            .iter()
            .find(|c| *c == name)
            .ok_or_else(|| room_err(&format!("class_labels[{i}]"), &format!("a {room} class, found '{name}'")))?;
        let mut feature = [0.0; 32];
        if let Some(f) = &feats {
            feature.copy_from_slice(&f[i]);
        }
        objects.push(SceneObject {
            class: class.to_string(),
            size: [sz[i][0], sz[i][1], sz[i][2]],
            position: [tr[i][0], tr[i][1], tr[i][2]],
            yaw: an[i],
            feature,
            model_id: jids.get(i).filter(|j| !j.is_empty()).cloned(),
        });
    }
    let floor = match (a.get("floor_plan_vertices"), a.get("floor_plan_faces")) {
        (Some(v), Some(f)) => {
            let verts = v.rows_f64(3).map_err(|m| room_err("floor_plan_vertices", &m))?;
            let faces = f.to_f64().map_err(|m| room_err("floor_plan_faces", &m))?;
            let centroid = a
                .get("floor_plan_centroid")
                .and_then(|c| c.to_f64().ok())
                .filter(|c| c.len() == 3)
                .unwrap_or(vec![0.0; 3]);
            let xz = |p: &[f64]| [(p[0] - centroid[0]) as f32, (p[2] - centroid[2]) as f32];
            // hierrel's own export: the polygons, one after the other.
            let sizes = a
                .get("hierrel_floor_polygon_sizes")
                .and_then(|s| s.to_f64().ok())
                .filter(|s| s.iter().all(|k| *k >= 3.0) && s.iter().sum::<f64>() == verts.len() as f64);
            match sizes {
                Some(sizes) => {
                    let mut at = 0;
                    let mut polys = Vec::new();
                    for k in sizes {
                        let k = k as usize;
                        polys.push(verts[at..at + k].iter().map(|p| xz(p)).collect());
                        at += k;
                    }
                    FloorPlan { polygons: polys }
                }
                None => {
                    let mut polys = Vec::new();
                    for t in faces.chunks_exact(3) {
                        let mut poly = Vec::new();
                        for &i in t {
                            let p = (i >= 0.0).then(|| verts.get(i as usize)).flatten().ok_or_else(|| {
                                room_err("floor_plan_faces", &format!("indices below {}", verts.len()))
                            })?;
                            poly.push(xz(p));
                        }
                        polys.push(poly);
                    }
                    FloorPlan { polygons: polys }
                }
            }
        }
        _ => return Err(room_err("floor_plan_vertices", "floor_plan_vertices and floor_plan_faces")),
    };
    let doors = match a.get("hierrel_doors") {
        Some(d) => d
            .rows_f32(5)
            .map_err(|m| room_err("hierrel_doors", &m))?
            .into_iter()
            .map(|r| Door { center: [r[0], r[1]], width: r[2], inward: [r[3], r[4]] })
            .collect(),
        None => vec![],
    };
    let ceiling_height = match a.get("hierrel_ceiling_height") {
        Some(c) => match c.to_f32().map_err(|m| room_err("hierrel_ceiling_height", &m))?[..] {
            [h] => h,
            _ => return Err(room_err("hierrel_ceiling_height", "one number")),
        },
        None => hierrel_scene::DEFAULT_CEILING_M,
    };
    let feature_source = match text("hierrel_feature_source") {
        Some(t) => serde_json::from_str(&t)
            .map_err(|e| room_err("hierrel_feature_source", &format!("a feature source as JSON ({e})")))?,
        None if feats.is_some() => FeatureSource::External,
        None => FeatureSource::Zero,
    };
    let scene =
        Scene { id: id.clone(), room_type: room, floor, doors, ceiling_height, objects, feature_source, split: None };
    scene.validate().map_err(|e| DataError::room(path, &e.room, &e.field, &e.expected))?;
    Ok((scene, key))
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::future::shipped_extent_table;
    use crate::synth::{synthesize, SynthConfig};

    fn temp(tag: &str) -> PathBuf {
        let dir = std::env::temp_dir().join(format!("hierrel-atiss-{tag}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        dir
    }

    fn synth(room: RoomType, count: usize, seed: u64) -> SceneSet {
        let table = shipped_extent_table().expect("table");
        synthesize(&SynthConfig { room, count, seed, test_fraction: 0.2 }, &table).expect("synth")
    }

    #[test]
    fn names_split_back_at_one_underscore_and_invert() {
        let ids = [
            "0003d406-5f27-4bbf-94cd-1cff7c310ba1_MasterBedroom-2679",
            "bedroom-synth-0-00012",
            "bedroom-synth_0_00012",
            "a_b_c",
            "../../x",
            "hierrel_X",
            "other-house_MasterBedroom-2679x",
            "%41",
            "A",
            "été_1",
            "",
        ];
        let names = atiss_names(ids).expect("names");
        assert_eq!(
            names[0],
            AtissName {
                json_path: "0003d406-5f27-4bbf-94cd-1cff7c310ba1".into(),
                scene_id: "MasterBedroom-2679".into()
            }
        );
        assert_eq!(names[0].scene_uid(), ids[0], "a 3D-FRONT id is its own folder, as in ATISS");
        assert_eq!(names[1].scene_uid(), "hierrel_bedroom-synth-0-00012");
        assert_eq!(names[2].scene_id, "bedroom-synth%5F0%5F00012");
        let mut keys = std::collections::HashSet::new();
        for (id, n) in ids.iter().zip(&names) {
            let folder = n.scene_uid();
            assert_eq!(folder.split('_').nth(1), Some(n.scene_id.as_str()), "{id}: ATISS's oi.split(\"_\")[1]");
            assert_eq!(folder.matches('_').count(), 1, "{folder}");
            assert!(folder.bytes().all(|b| b.is_ascii_alphanumeric() || b"-_%".contains(&b)), "{folder}");
            assert!(keys.insert(n.scene_id.clone()), "{id}: keys are unique");
            let back = id_from_names(Some(&n.json_path), Some(&n.scene_id), Some(&folder));
            assert_eq!(back.as_deref(), Some(*id));
        }
        // Two 3D-FRONT ids with one instance id: both fall back to the escaped form.
        let names = atiss_names(["h1_Bedroom-5", "h2_Bedroom-5", "Bedroom-5"]).expect("names");
        assert!(names.iter().all(|n| n.json_path == OWN_PREFIX), "{names:?}");
        let keys: std::collections::HashSet<_> = names.iter().map(|n| &n.scene_id).collect();
        assert_eq!(keys.len(), 3);
        // A real ATISS room reads back as <stem>_<instanceid>.
        assert_eq!(id_from_names(Some("h1"), Some("Bedroom-5"), Some("h1_Bedroom-5")).as_deref(), Some("h1_Bedroom-5"));
        assert!(atiss_names(["a", "a"]).unwrap_err().contains("same id"));
        assert!(atiss_names(["x_Bed", "X_Bed"]).unwrap_err().contains("letter case"));
        assert!(atiss_names([&*"é".repeat(60)]).unwrap_err().contains("shorter id"));
        assert_eq!(unescape_key("a_b"), None);
        assert_eq!(unescape_key("%zz"), None);
        assert_eq!(unescape_key("%C3%A9").as_deref(), Some("é"));
    }

    #[test]
    fn export_import_keeps_every_room_field_for_field() {
        let mut set = synth(RoomType::Bedroom, 12, 4);
        // Fields the ATISS arrays have no place for, and a multi-polygon floor.
        set.scenes[0].split = Some(Split::Val);
        set.scenes[1].ceiling_height = 3.1;
        set.scenes[1].id = "house-a_Bedroom-17".into();
        set.scenes[2].id = "odd_id_with/slash".into();
        set.scenes[3].feature_source = FeatureSource::MeshLibrary { library: "lib v1".into() };
        let mut floor = set.scenes[4].floor.clone();
        floor.polygons.push(vec![[9.0, 9.0], [9.5, 9.0], [9.5, 9.5]]);
        set.scenes[4].floor = floor;
        set.scenes[5].objects[0].model_id = Some("jid-1".into());
        set.scenes[5].objects[1].feature[7] = -0.25;
        assert!(set.scenes.iter().any(|s| !s.doors.is_empty()), "the synthetic rooms have doors");
        let dir = temp("round");
        assert_eq!(export(&set, &dir).expect("export"), 12);
        // Again into the same folder: it holds this export only.
        assert_eq!(export(&set, &dir).expect("export again"), 12);
        let (back, errors) = import(&dir, RoomType::Bedroom).expect("import");
        assert!(errors.is_empty(), "{errors:?}");
        let mut want = set.scenes.clone();
        want.sort_by_key(|s| atiss_names([s.id.as_str()]).expect("name")[0].scene_uid());
        assert_eq!(back.scenes.len(), want.len());
        for (a, b) in back.scenes.iter().zip(&want) {
            assert_eq!(a, b, "room {}", b.id);
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn stats_hold_atiss_keys_in_order_and_diffuscene_feature_bounds() {
        let mut set = synth(RoomType::LivingRoom, 8, 2);
        for (i, o) in set.scenes.iter_mut().flat_map(|s| &mut s.objects).enumerate() {
            o.feature = std::array::from_fn(|k| ((i * 32 + k) % 7) as f32 * 0.5 - 1.0);
        }
        let dir = temp("stats");
        export(&set, &dir).expect("export");
        let text = std::fs::read_to_string(dir.join(STATS_FILE)).expect("stats");
        let v: serde_json::Value = serde_json::from_str(&text).expect("json");
        let order = [
            "bounds_translations",
            "bounds_sizes",
            "bounds_angles",
            "class_labels",
            "object_types",
            "class_frequencies",
            "class_order",
            "count_furniture",
            "bounds_objfeats_32",
        ];
        let at: Vec<usize> = order.iter().map(|k| text.find(&format!("\"{k}\"")).expect(k)).collect();
        assert!(at.windows(2).all(|w| w[0] < w[1]), "{at:?}");
        assert!(v.get("bounds_objfeats").is_none(), "no 64-d features");
        let f: Vec<f64> = serde_json::from_value(v["bounds_objfeats_32"].clone()).expect("3 numbers");
        let basis: Vec<&Scene> = set.scenes.iter().filter(|s| s.split != Some(Split::Test)).collect();
        let vals: Vec<f64> = basis.iter().flat_map(|s| &s.objects).flat_map(|o| o.feature).map(f64::from).collect();
        let mean = vals.iter().sum::<f64>() / vals.len() as f64;
        let std = (vals.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / vals.len() as f64).sqrt();
        assert_eq!(f.len(), 3);
        assert!((f[0] - std).abs() < 1e-9 && f[1] == -1.0 && f[2] == 2.0, "{f:?}");
        assert_eq!(v["class_labels"].as_array().expect("labels").len(), 26);
        assert_eq!(v["bounds_translations"].as_array().expect("b").len(), 6);
        assert_eq!(v["bounds_angles"].as_array().expect("b").len(), 2);
        // Most frequent first, as ATISS's Counter ordering.
        let counts: Vec<u64> = text[text.find("\"count_furniture\"").expect("key")..]
            .split(", \"")
            .take(24)
            .filter_map(|kv| kv.rsplit(": ").next().and_then(|n| n.trim_end_matches('}').parse().ok()))
            .collect();
        assert_eq!(counts.len(), 24, "{counts:?}");
        assert!(counts.windows(2).all(|w| w[0] >= w[1]), "{counts:?}");
        // Zero features: a finite range around 0.
        assert_eq!(feature_bounds(&[&synth(RoomType::Bedroom, 2, 1).scenes[0]]), [0.0, -1.0, 1.0]);
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn split_csv_decides_membership_and_bad_rows_are_named() {
        let set = synth(RoomType::DiningRoom, 5, 3);
        let dir = temp("splits");
        export(&set, &dir).expect("export");
        let csv = std::fs::read_to_string(dir.join(SPLITS_FILE)).expect("csv");
        assert_eq!(csv.lines().count(), 5);
        for (line, s) in csv.lines().zip(&set.scenes) {
            let want = format!("{},{}", escape_key(&s.id), split_name(s.split));
            assert_eq!(line, want);
        }
        // Another CSV: one room moves to val, one is not listed (skipped, named).
        let other = dir.join(".other.csv");
        let rows: Vec<String> = csv.lines().skip(1).collect::<Vec<_>>().iter().map(|l| l.to_string()).collect();
        let first = rows[0].split(',').next().expect("key").to_string();
        let text = format!("room id,split\n{first},val\n{}\nX,overfit\n", rows[1..].join("\r\n"));
        std::fs::write(&other, text).expect("write");
        let (back, errors) = import_with_splits(&dir, RoomType::DiningRoom, Some(&other)).expect("import");
        assert_eq!(back.scenes.len(), 4);
        assert_eq!(errors.len(), 1, "{errors:?}");
        assert!(errors[0].to_string().contains(&set.scenes[0].id) && errors[0].to_string().contains("split"));
        let moved = back.scenes.iter().find(|s| escape_key(&s.id) == first).expect("room");
        assert_eq!(moved.split, Some(Split::Val));
        std::fs::write(&other, "a,train\nb\n").expect("write");
        let e = import_with_splits(&dir, RoomType::DiningRoom, Some(&other)).unwrap_err().to_string();
        assert!(e.contains("line 2") && e.contains("two fields"), "{e}");
        std::fs::write(&other, "a,train\na,test\n").expect("write");
        let e = import_with_splits(&dir, RoomType::DiningRoom, Some(&other)).unwrap_err().to_string();
        assert!(e.contains("one split per room"), "{e}");
        // A folder with other entries is refused before anything is written.
        std::fs::write(dir.join("notes.txt"), "x").expect("write");
        let e = export(&set, &dir).unwrap_err().to_string();
        assert!(e.contains("notes.txt"), "{e}");
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn bad_rooms_are_reported_and_the_rest_load() {
        let set = synth(RoomType::DiningRoom, 6, 9);
        let dir = temp("bad");
        assert_eq!(export(&set, &dir).expect("export"), 6);
        let stats: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join(STATS_FILE)).expect("stats")).expect("json");
        assert_eq!(stats["class_labels"].as_array().expect("labels").len(), 26);
        // Corrupt one room: it is reported, the others load.
        let folder = atiss_names([set.scenes[2].id.as_str()]).expect("name")[0].scene_uid();
        let bad = dir.join(folder).join(BOXES_FILE);
        let bytes = std::fs::read(&bad).expect("read");
        std::fs::write(&bad, &bytes[..bytes.len() / 2]).expect("write");
        // A room folder without boxes.npz, and one whose boxes.npz is a folder, are
        // counted as bad rooms, not passed over; hidden folders are not rooms.
        std::fs::create_dir_all(dir.join("EmptyRoom-1")).expect("mkdir");
        std::fs::create_dir_all(dir.join("OddRoom-2").join(BOXES_FILE)).expect("mkdir");
        std::fs::create_dir_all(dir.join(".cache")).expect("mkdir");
        std::fs::remove_file(dir.join(SPLITS_FILE)).expect("rm");
        let (back, errors) = import(&dir, RoomType::DiningRoom).expect("import");
        assert_eq!(back.scenes.len(), 5);
        assert!(back.scenes.iter().all(|s| s.split.is_none()), "no CSV, no splits");
        assert_eq!(errors.len(), 3, "{errors:?}");
        let text: Vec<String> = errors.iter().map(|e| e.to_string()).collect();
        assert!(text.iter().all(|t| t.contains("boxes.npz")), "{text:?}");
        assert!(text.iter().any(|t| t.contains("EmptyRoom-1") && t.contains("in the room folder")), "{text:?}");
        assert!(text.iter().any(|t| t.contains("OddRoom-2") && t.contains("this is a folder")), "{text:?}");
        for s in &back.scenes {
            let orig = set.scenes.iter().find(|o| o.id == s.id).expect("same id");
            assert_eq!(s.objects, orig.objects);
            assert!((s.floor.area() - orig.floor.area()).abs() < 1e-3);
            let mask = room_layout_mask(s, 256);
            let on = mask.iter().filter(|m| **m == 255).count() as f64;
            let expect = s.floor.area() / (12.4f64 * 12.4) * 65536.0;
            assert!((on - expect).abs() / expect < 0.05, "{on} vs {expect}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
