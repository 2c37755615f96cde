//! Tests of the ATISS/DiffuScene format: names, export → import, stats, splits,
//! bad rooms.

use super::names::split_name;
use super::*;
use crate::future::shipped_extent_table;
use crate::synth::{synthesize, SynthConfig};
use hierrel_scene::{FeatureSource, RoomType, Scene, SceneSet, Split};
use std::path::PathBuf;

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
        AtissName { json_path: "0003d406-5f27-4bbf-94cd-1cff7c310ba1".into(), scene_id: "MasterBedroom-2679".into() }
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
