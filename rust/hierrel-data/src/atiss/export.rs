//! Writing the ATISS/DiffuScene layout: `boxes.npz` per room, `dataset_stats.txt`
//! and the split CSV.

use super::names::{atiss_names, split_name, AtissName};
use super::{BOXES_FILE, SPLITS_FILE, STATS_FILE};
use crate::dataset::Bounds;
use crate::npz::{write_npz, NpyArray, NpyData};
use crate::DataError;
use glam::DVec2;
use hierrel_scene::render::{fill_polygon, Viewport};
use hierrel_scene::{RoomType, Scene, SceneSet, Split};
use std::collections::BTreeMap;
use std::path::Path;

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
