//! Test and benchmark support: scenes written in the 3D-FRONT schema with a matching
//! 3D-FUTURE folder, for the importer at real sizes. Included by `tests/synth_full.rs`
//! and `benches/data.rs` (`#[path]`), so it is not part of the library.

use hierrel_scene::{RoomType, Scene};
use std::path::Path;

/// Writes scenes in the 3D-FRONT schema with a matching 3D-FUTURE folder, for
/// tests and benchmarks of the importer at real sizes: one house file per room
/// (its room's `instanceid` `<RoomType>-<n>`, n counting from 1, so no two collide),
/// one unit-box model per class (`raw_model.obj` naming a missing `model.mtl`),
/// objects scaled to their boxes, and every room shifted by `offset` in world
/// coordinates (the importer must re-centre it).
pub fn write_fixture(scenes: &[Scene], scenes_dir: &Path, future_dir: &Path, offset: [f64; 2]) -> Result<(), String> {
    use serde_json::json;
    let write = |p: &Path, bytes: &[u8]| hierrel_scene::io::atomic_write(p, bytes).map_err(|e| e.to_string());
    let mut classes: Vec<&str> = scenes.iter().flat_map(|s| s.objects.iter().map(|o| o.class.as_str())).collect();
    classes.sort();
    classes.dedup();
    let mut info = Vec::new();
    for c in &classes {
        let jid = format!("unit-{c}");
        let mut obj = String::from("mtllib model.mtl\n");
        for (x, y, z) in [
            (-0.5, 0.0, -0.5),
            (0.5, 0.0, -0.5),
            (0.5, 1.0, -0.5),
            (-0.5, 1.0, -0.5),
            (-0.5, 0.0, 0.5),
            (0.5, 0.0, 0.5),
            (0.5, 1.0, 0.5),
            (-0.5, 1.0, 0.5),
        ] {
            obj.push_str(&format!("v {x} {y} {z}\n"));
        }
        obj.push_str("f 1 2 3 4\nf 5 6 7 8\n");
        write(&future_dir.join(&jid).join("raw_model.obj"), obj.as_bytes())?;
        let category = front_category(c);
        info.push(json!({"model_id": jid, "super-category": null, "category": category, "style": null, "theme": null, "material": null}));
    }
    write(&future_dir.join("model_info.json"), serde_json::to_string(&info).unwrap_or_default().as_bytes())?;
    let stems = hierrel_scene::io::file_stems(scenes.iter().map(|s| s.id.as_str()))
        .map_err(|e| format!("{}: rooms with their own ids ({e})", scenes_dir.display()))?;
    for (n, (s, stem)) in scenes.iter().zip(&stems).enumerate() {
        let (verts, faces) = s.floor.triangulate();
        let xyz: Vec<f64> = verts.iter().flat_map(|v| [v.x + offset[0], 0.0, v.y + offset[1]]).collect();
        let flat: Vec<usize> = faces.iter().flatten().copied().collect();
        let mut furniture = Vec::new();
        let mut children = vec![
            json!({"ref": "floor-0", "instanceid": "mesh/0", "pos": [0, 0, 0], "rot": [0, 0, 0, 1], "scale": [1, 1, 1]}),
        ];
        for (i, o) in s.objects.iter().enumerate() {
            let uid = format!("furn-{i}");
            furniture.push(json!({"uid": uid, "jid": format!("unit-{}", o.class), "aid": [], "valid": true}));
            let half = o.yaw as f64 * 0.5;
            children.push(json!({
                "ref": uid, "instanceid": format!("furniture/{i}"),
                "pos": [o.position[0] as f64 + offset[0], (o.position[1] - o.size[1]) as f64, o.position[2] as f64 + offset[1]],
                "rot": [0.0, half.sin(), 0.0, half.cos()],
                "scale": [2.0 * o.size[0] as f64, 2.0 * o.size[1] as f64, 2.0 * o.size[2] as f64],
            }));
        }
        let kind = match s.room_type {
            RoomType::Bedroom => "MasterBedroom",
            RoomType::LivingRoom => "LivingRoom",
            RoomType::DiningRoom => "DiningRoom",
        };
        let doc = json!({
            "uid": s.id, "furniture": furniture,
            "mesh": [{"uid": "floor-0", "jid": "", "type": "Floor", "xyz": xyz, "faces": flat, "normal": [], "uv": [], "material": ""}],
            "material": [],
            "scene": {"ref": "-1", "pos": [0, 0, 0], "rot": [0, 0, 0, 1], "scale": [1, 1, 1],
                      "room": [{"type": kind, "instanceid": format!("{kind}-{}", n + 1), "children": children}]},
        });
        write(&scenes_dir.join(format!("{stem}.json")), serde_json::to_string(&doc).unwrap_or_default().as_bytes())?;
    }
    Ok(())
}

/// A real 3D-FUTURE category string that maps to `class` (for fixtures).
pub fn front_category(class: &str) -> &'static str {
    match class {
        "double_bed" => "King-size Bed",
        "single_bed" => "Single bed",
        "kids_bed" => "Kids Bed",
        "bookshelf" => "Bookcase / jewelry Armoire",
        "chair" | "lounge_chair" => "Lounge Chair / Cafe Chair / Office Chair",
        "table" | "corner_side_table" => "Corner/Side Table",
        "cabinet" => "Drawer Chest / Corner cabinet",
        "children_cabinet" => "Children Cabinet",
        "stool" => "Footstool / Sofastool / Bed End Stool / Stool",
        "sofa" | "multi_seat_sofa" => "Three-Seat / Multi-seat Sofa",
        "console_table" => "Sideboard / Side Cabinet / Console Table",
        "chinese_chair" => "Classic Chinese Chair",
        "loveseat_sofa" => "Loveseat Sofa",
        "l_shaped_sofa" => "L-shaped Sofa",
        "lazy_sofa" => "Lazy Sofa",
        "chaise_longue_sofa" => "Chaise Longue Sofa",
        "round_end_table" => "Round End Table",
        "wine_cabinet" => "Wine Cabinet",
        "dining_chair" => "Dining Chair",
        "dining_table" => "Dining Table",
        "armchair" => "armchair",
        "ceiling_lamp" => "Ceiling Lamp",
        "pendant_lamp" => "Pendant Lamp",
        "coffee_table" => "Coffee Table",
        "desk" => "Desk",
        "dressing_chair" => "Dressing Chair",
        "dressing_table" => "Dressing Table",
        "nightstand" => "Nightstand",
        "shelf" => "Shelf",
        "tv_stand" => "TV Stand",
        "wardrobe" => "Wardrobe",
        _ => "Others",
    }
}
