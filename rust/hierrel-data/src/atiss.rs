//! The ATISS/DiffuScene preprocessed format: one folder per room with `boxes.npz`,
//! and a top-level `dataset_stats.txt` (JSON), both ways.
//!
//! `boxes.npz` keys written: `uids`, `jids`, `scene_id`, `scene_uid`, `scene_type`,
//! `json_path`, `room_layout` (256×256×1 `uint8` floor mask, 255 on the floor,
//! covering ±3.1 m for bedrooms and ±6.2 m otherwise — the FID render extent),
//! `floor_plan_vertices` (V×3, y = 0), `floor_plan_faces` (F×3), `floor_plan_centroid`,
//! `class_labels` (N×(C+2) one-hot over the classes then "start", "end"),
//! `translations`, `sizes` (half-extents), `angles` (N×1, radians) and DiffuScene's
//! `objfeats_32` (N×32). Reading accepts any numeric dtype and needs only
//! `class_labels`, `translations`, `sizes` and `angles`.

use crate::dataset::Bounds;
use crate::npz::{read_npz, write_npz, NpyArray, NpyData};
use crate::DataError;
use glam::DVec2;
use hierrel_scene::render::{fill_polygon, Viewport};
use hierrel_scene::{FeatureSource, FloorPlan, RoomType, Scene, SceneObject, SceneSet};
use serde_json::json;
use std::collections::BTreeMap;
use std::path::Path;

pub const STATS_FILE: &str = "dataset_stats.txt";
pub const BOXES_FILE: &str = "boxes.npz";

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

/// Writes `dataset_stats.txt` for `scenes` with the given bounds.
pub fn stats_json(room: RoomType, scenes: &[&Scene], b: &Bounds) -> serde_json::Value {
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
    let freq: serde_json::Map<String, serde_json::Value> =
        by_count.iter().map(|(k, v)| (k.to_string(), json!(*v as f64 / total))).collect();
    let cnt: serde_json::Map<String, serde_json::Value> =
        by_count.iter().map(|(k, v)| (k.to_string(), json!(v))).collect();
    let order: serde_json::Map<String, serde_json::Value> =
        by_count.iter().enumerate().map(|(i, (k, _))| (k.to_string(), json!(i))).collect();
    json!({
        "bounds_translations": b.translations,
        "bounds_sizes": b.sizes,
        "bounds_angles": b.angles,
        "bounds_objfeats_32": b.features,
        "class_labels": labels,
        "object_types": classes,
        "class_frequencies": freq,
        "class_order": order,
        "count_furniture": cnt,
    })
}

/// Writes a scene set in the ATISS/DiffuScene layout under `out`. The stats use
/// the train (+ val) rooms, or all rooms when none is marked.
pub fn export(set: &SceneSet, out: &Path) -> Result<usize, DataError> {
    let room = set.room_type;
    let train: Vec<&Scene> =
        set.scenes.iter().filter(|s| !matches!(s.split, Some(hierrel_scene::Split::Test))).collect();
    let basis = if train.is_empty() { set.scenes.iter().collect() } else { train };
    let b = Bounds::min_max(basis.iter().copied(), false)
        .ok_or_else(|| DataError::field(out, "scenes", "at least one room with objects"))?;
    let c = room.classes().len();
    // One folder per room, named by the id's safe file stem (the id itself is in
    // scene_id); two rooms that would share a folder are refused before any is written.
    let folders = hierrel_scene::io::file_stems(set.scenes.iter().map(|s| s.id.as_str()))
        .map_err(|e| DataError::field(out, "scenes", &format!("rooms with their own ids ({e})")))?;
    for (s, folder) in set.scenes.iter().zip(&folders) {
        let n = s.objects.len();
        let mut a: BTreeMap<String, NpyArray> = BTreeMap::new();
        a.insert("uids".into(), NpyArray::strings((0..n).map(|i| format!("{}-{i}", s.id)).collect()));
        a.insert(
            "jids".into(),
            NpyArray::strings(s.objects.iter().map(|o| o.model_id.clone().unwrap_or_default()).collect()),
        );
        for k in ["scene_id", "scene_uid", "json_path"] {
            a.insert(k.into(), NpyArray::scalar_str(&s.id));
        }
        a.insert("scene_type".into(), NpyArray::scalar_str(room.name()));
        a.insert(
            "room_layout".into(),
            NpyArray { shape: vec![256, 256, 1], data: NpyData::U8(room_layout_mask(s, 256)) },
        );
        let (verts, faces) = s.floor.triangulate();
        a.insert(
            "floor_plan_vertices".into(),
            NpyArray::f32(vec![verts.len(), 3], verts.iter().flat_map(|v| [v.x as f32, 0.0, v.y as f32]).collect()),
        );
        a.insert(
            "floor_plan_faces".into(),
            NpyArray {
                shape: vec![faces.len(), 3],
                data: NpyData::I32(faces.iter().flat_map(|f| f.map(|i| i as i32)).collect()),
            },
        );
        a.insert("floor_plan_centroid".into(), NpyArray::f32(vec![3], vec![0.0; 3]));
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
        write_npz(&out.join(folder).join(BOXES_FILE), &a)?;
    }
    let stats = stats_json(room, &basis, &b);
    hierrel_scene::io::atomic_write(
        &out.join(STATS_FILE),
        serde_json::to_string_pretty(&stats).unwrap_or_default().as_bytes(),
    )?;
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
    let a = read_npz(path)?;
    let get = |k: &str| a.get(k).ok_or_else(|| DataError::field(path, k, "this array in boxes.npz"));
    let id =
        a.get("scene_id").and_then(|v| v.to_strings().ok()).and_then(|v| v.into_iter().next()).unwrap_or_else(|| {
            path.parent().and_then(|p| p.file_name()).map(|n| n.to_string_lossy().into_owned()).unwrap_or_default()
        });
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
            let verts = v.rows_f32(3).map_err(|m| room_err("floor_plan_vertices", &m))?;
            let faces = f.to_f32().map_err(|m| room_err("floor_plan_faces", &m))?;
            let centroid = a
                .get("floor_plan_centroid")
                .and_then(|c| c.to_f32().ok())
                .filter(|c| c.len() == 3)
                .unwrap_or(vec![0.0; 3]);
            let mut polys = Vec::new();
            for t in faces.chunks_exact(3) {
                let mut poly = Vec::new();
                for &i in t {
                    let i = i as usize;
                    let p = verts
                        .get(i)
                        .ok_or_else(|| room_err("floor_plan_faces", &format!("indices below {}", verts.len())))?;
                    poly.push([p[0] - centroid[0], p[2] - centroid[2]]);
                }
                polys.push(poly);
            }
            FloorPlan { polygons: polys }
        }
        _ => return Err(room_err("floor_plan_vertices", "floor_plan_vertices and floor_plan_faces")),
    };
    let scene = Scene {
        id: id.clone(),
        room_type: room,
        floor,
        doors: vec![],
        ceiling_height: hierrel_scene::DEFAULT_CEILING_M,
        objects,
        feature_source: if feats.is_some() { FeatureSource::External } else { FeatureSource::Zero },
        split: None,
    };
    scene.validate().map_err(|e| DataError::room(path, &e.room, &e.field, &e.expected))?;
    Ok(scene)
}

/// Reads every room folder under `dir` (each folder not hidden is one room). Bad rooms
/// are reported and skipped: one without a readable `boxes.npz` file counts as bad.
pub fn import(dir: &Path, room: RoomType) -> Result<(SceneSet, Vec<DataError>), DataError> {
    let labels = read_stats_labels(dir)?.unwrap_or_else(|| {
        let mut l: Vec<String> = room.classes().iter().map(|c| c.to_string()).collect();
        l.extend(["start".to_string(), "end".to_string()]);
        l
    });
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
        match read_room(&boxes, room, &labels) {
            Ok(s) => scenes.push(s),
            Err(e) => errors.push(e),
        }
    }
    let feature_source = if scenes.iter().all(|s| s.feature_source == FeatureSource::External) && !scenes.is_empty() {
        FeatureSource::External
    } else {
        FeatureSource::Zero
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

    #[test]
    fn export_import_round_trip() {
        let table = shipped_extent_table().expect("table");
        let set =
            synthesize(&SynthConfig { room: RoomType::DiningRoom, count: 6, seed: 9, test_fraction: 0.2 }, &table)
                .expect("synth");
        let dir = std::env::temp_dir().join(format!("hierrel-atiss-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        assert_eq!(export(&set, &dir).expect("export"), 6);
        let stats: serde_json::Value =
            serde_json::from_str(&std::fs::read_to_string(dir.join(STATS_FILE)).expect("stats")).expect("json");
        assert_eq!(stats["class_labels"].as_array().expect("labels").len(), 26);
        assert_eq!(stats["bounds_translations"].as_array().expect("b").len(), 6);
        // Corrupt one room: it is reported, the others load.
        let bad = dir.join(hierrel_scene::io::file_stem(&set.scenes[2].id)).join(BOXES_FILE);
        let bytes = std::fs::read(&bad).expect("read");
        std::fs::write(&bad, &bytes[..bytes.len() / 2]).expect("write");
        // A room folder without boxes.npz, and one whose boxes.npz is a folder, are
        // counted as bad rooms, not passed over; hidden folders are not rooms.
        std::fs::create_dir_all(dir.join("EmptyRoom-1")).expect("mkdir");
        std::fs::create_dir_all(dir.join("OddRoom-2").join(BOXES_FILE)).expect("mkdir");
        std::fs::create_dir_all(dir.join(".cache")).expect("mkdir");
        let (back, errors) = import(&dir, RoomType::DiningRoom).expect("import");
        assert_eq!(back.scenes.len(), 5);
        assert_eq!(errors.len(), 3, "{errors:?}");
        let text: Vec<String> = errors.iter().map(|e| e.to_string()).collect();
        assert!(text.iter().all(|t| t.contains("boxes.npz")), "{text:?}");
        assert!(text.iter().any(|t| t.contains("EmptyRoom-1") && t.contains("in the room folder")), "{text:?}");
        assert!(text.iter().any(|t| t.contains("OddRoom-2") && t.contains("this is a folder")), "{text:?}");
        for s in &back.scenes {
            let orig = set.scenes.iter().find(|o| o.id == s.id).expect("same id");
            assert_eq!(s.objects.len(), orig.objects.len());
            for (a, b) in s.objects.iter().zip(&orig.objects) {
                assert_eq!(a.class, b.class);
                assert_eq!(a.position, b.position);
                assert_eq!(a.yaw, b.yaw);
            }
            assert!((s.floor.area() - orig.floor.area()).abs() < 1e-3);
            let mask = room_layout_mask(s, 256);
            let on = mask.iter().filter(|m| **m == 255).count() as f64;
            let expect = s.floor.area() / (12.4f64 * 12.4) * 65536.0;
            assert!((on - expect).abs() / expect < 0.05, "{on} vs {expect}");
        }
        let _ = std::fs::remove_dir_all(&dir);
    }
}
