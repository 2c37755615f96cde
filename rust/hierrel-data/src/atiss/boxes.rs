//! Reading one room's `boxes.npz` back into a scene.

use super::names::id_from_names;
use crate::npz::read_npz;
use crate::DataError;
use hierrel_scene::{Door, FeatureSource, FloorPlan, RoomType, Scene, SceneObject};
use std::path::Path;

/// Reads one `boxes.npz` into a scene of type `room`; `labels` are the class-label
/// columns (default: the room type's classes, then "start", "end").
pub fn read_room(path: &Path, room: RoomType, labels: &[String]) -> Result<Scene, DataError> {
    read_room_keyed(path, room, labels).map(|(s, _)| s)
}

/// [`read_room`], with the room's split-CSV key: its `scene_id`, else what ATISS's
/// loader takes from the folder name (`name.split("_")[1]`).
pub(super) fn read_room_keyed(path: &Path, room: RoomType, labels: &[String]) -> Result<(Scene, String), DataError> {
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
