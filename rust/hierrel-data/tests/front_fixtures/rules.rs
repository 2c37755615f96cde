//! One test per ATISS import rule: which rooms are kept, which are dropped, and why.

use super::*;

#[test]
fn rule1_unmapped_or_null_category_drops_the_whole_room() {
    let root = setup("rule1");
    let mut f = all_furniture();
    f.push(furn("f-ghost", "not-in-model-info"));
    let with = |uid: &str| {
        let mut c = bedroom_children();
        c.push(put(uid, 9, [1.0, 0.0, 1.0]));
        c
    };
    house(
        &root.join("scenes"),
        "h.json",
        f,
        vec![
            room("MasterBedroom", "MasterBedroom-1", bedroom_children()),
            room("Bedroom", "Bedroom-2", with("f-lamp")),
            room("Bedroom", "Bedroom-3", with("f-nullcat")),
            room("Bedroom", "Bedroom-4", with("f-ghost")),
            // A sofa maps in bedrooms (to "sofa"), a coffee table too.
            room("Bedroom", "Bedroom-5", with("f-ct")),
        ],
    );
    let (set, report) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&set), ["h_Bedroom-5", "h_MasterBedroom-1"]);
    assert_eq!(
        dropped(&report),
        [
            ("h_Bedroom-2", RejectKind::UnmappedCategory),
            ("h_Bedroom-3", RejectKind::UnmappedCategory),
            ("h_Bedroom-4", RejectKind::UnmappedCategory)
        ]
    );
    let why = |id: &str| report.rejected.iter().find(|r| r.room == id).map(|r| r.reason.clone()).unwrap_or_default();
    assert!(why("h_Bedroom-2").contains("'Floor Lamp'"), "{}", why("h_Bedroom-2"));
    assert!(why("h_Bedroom-3").contains("null category"), "{}", why("h_Bedroom-3"));
    assert!(why("h_Bedroom-4").contains("model_info.json does not list"), "{}", why("h_Bedroom-4"));
    assert_eq!(report.counts(), [(RejectKind::UnmappedCategory, 3)]);
    // The kept rooms hold every valid item, none skipped.
    let r5 = set.scenes.iter().find(|s| s.id == "h_Bedroom-5").expect("kept");
    assert_eq!(r5.objects.len(), 5);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule1_scale_bounds_are_checked_over_every_valid_item() {
    let root = setup("rule1-scale");
    let scaled = |uid: &str, s: f64| json!({"ref": uid, "instanceid": "furniture/9", "pos": [1.0, 0.0, 1.0], "rot": [0, 0, 0, 1], "scale": [1.0, s, 1.0]});
    let mut f = all_furniture();
    f.push(json!({"uid": "f-lamp-invalid", "jid": "lamp", "valid": false}));
    let with = bedroom_children_and;
    house(
        &root.join("scenes"),
        "h.json",
        f,
        vec![
            // An unmapped valid item with a scale of 6: the scale check comes first.
            room("Bedroom", "Bedroom-1", with(scaled("f-lamp", 6.0))),
            // A mapped item scaled below 1e-5.
            room("Bedroom", "Bedroom-2", with(scaled("f-ns", 1e-6))),
            // An invalid item's scale is not looked at.
            room("Bedroom", "Bedroom-3", with(scaled("f-lamp-invalid", 6.0))),
            // The bounds themselves are allowed.
            room("Bedroom", "Bedroom-4", with(scaled("f-ns", 5.0))),
        ],
    );
    let (set, report) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&set), ["h_Bedroom-3", "h_Bedroom-4"]);
    assert_eq!(dropped(&report), [("h_Bedroom-1", RejectKind::Scale), ("h_Bedroom-2", RejectKind::Scale)]);
    assert!(report.rejected[0].reason.contains("f-lamp"), "{:?}", report.rejected);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule2_furniture_without_valid_true_is_skipped() {
    let root = setup("rule2");
    let f = vec![
        furn("f-bed", "bed"),
        furn("f-wd", "wd"),
        json!({"uid": "f-ns", "jid": "ns", "aid": []}), // no "valid": skipped
        json!({"uid": "f-ns-false", "jid": "ns", "valid": false}), // skipped
        json!({"uid": "f-ns-null", "jid": "ns", "valid": null}), // skipped
        furn("f-ns-ok", "ns"),
    ];
    let children = |ns: &[&str]| {
        let mut v = vec![put("f-bed", 0, [1.5, 0.0, 2.0]), put("f-wd", 1, [2.0, 0.0, 3.6])];
        v.extend(ns.iter().enumerate().map(|(k, u)| put(u, 2 + k, [0.3, 0.0, 0.5])));
        v
    };
    house(
        &root.join("scenes"),
        "h.json",
        f,
        vec![
            room("Bedroom", "Bedroom-1", children(&["f-ns-ok", "f-ns", "f-ns-false", "f-ns-null"])),
            // Only two valid objects are left: too few.
            room("Bedroom", "Bedroom-2", children(&["f-ns", "f-ns-false"])),
        ],
    );
    let (set, report) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&set), ["h_Bedroom-1"]);
    assert_eq!(set.scenes[0].objects.len(), 3);
    assert_eq!(dropped(&report), [("h_Bedroom-2", RejectKind::ObjectCount)]);
    assert_eq!(report.objects_skipped, 5);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule3_room_types_by_atiss_substring_rule() {
    let root = setup("rule3");
    let bed = ["Bedroom", "MasterBedroom", "SecondBedroom", "KidsRoom", "ElderlyRoom", "NannyRoom"];
    let living = ["LivingRoom", "LivingDiningRoom", "DiningRoom", "Library"];
    let mut rooms: Vec<serde_json::Value> =
        bed.iter().map(|k| room(k, &format!("{k}-1"), bedroom_children())).collect();
    rooms.extend(living.iter().map(|k| room(k, &format!("{k}-1"), living_children())));
    house(&root.join("scenes"), "h.json", all_furniture(), rooms);
    let (b, rb) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&b), ["h_Bedroom-1", "h_MasterBedroom-1", "h_SecondBedroom-1"]);
    assert_eq!(rb.rooms_seen, 3, "KidsRoom, ElderlyRoom and NannyRoom are no bedrooms");
    let (l, _) = run(&root, RoomType::LivingRoom, &ImportOptions::default());
    assert_eq!(kept(&l), ["h_LivingDiningRoom-1", "h_LivingRoom-1"]);
    let (d, _) = run(&root, RoomType::DiningRoom, &ImportOptions::default());
    assert_eq!(kept(&d), ["h_DiningRoom-1", "h_LivingDiningRoom-1"]);
    for (t, r, want) in [
        ("masterbedroom", RoomType::Bedroom, true),
        ("KidsRoom", RoomType::Bedroom, false),
        ("ElderlyRoom", RoomType::Bedroom, false),
        ("NannyRoom", RoomType::Bedroom, false),
        ("LivingDiningRoom", RoomType::LivingRoom, true),
        ("LivingDiningRoom", RoomType::DiningRoom, true),
        ("DiningRoom", RoomType::LivingRoom, false),
    ] {
        assert_eq!(front::room_type_matches(r, t), want, "{t} as {r}");
    }
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule4_rooms_deduplicated_by_instanceid_across_files() {
    let root = setup("rule4");
    let scenes = root.join("scenes");
    let one_object = vec![put("f-bed", 0, [1.5, 0.0, 2.0])];
    let no_bed =
        vec![put("f-ns", 0, [0.3, 0.0, 0.5]), put("f-ns", 1, [3.0, 0.0, 0.5]), put("f-wd", 2, [2.0, 0.0, 3.6])];
    // File names sort a < b < c: the first copy that is a room at all wins.
    house(
        &scenes,
        "a.json",
        all_furniture(),
        vec![
            room("MasterBedroom", "MasterBedroom-7", bedroom_children()),
            // One valid object: ATISS makes no room of it, so it takes no id.
            room("Bedroom", "Bedroom-8", one_object),
            // A room that fails a later filter still takes its id.
            room("SecondBedroom", "SecondBedroom-9", no_bed),
        ],
    );
    house(
        &scenes,
        "b.json",
        all_furniture(),
        vec![
            room("MasterBedroom", "MasterBedroom-7", bedroom_children()),
            room("Bedroom", "Bedroom-8", bedroom_children()),
            room("SecondBedroom", "SecondBedroom-9", bedroom_children()),
        ],
    );
    // The same instanceid in a room of another type takes the id too.
    house(&scenes, "c.json", all_furniture(), vec![room("LivingRoom", "LivingRoom-1", living_children())]);
    house(&scenes, "d.json", all_furniture(), vec![room("MasterBedroom", "LivingRoom-1", bedroom_children())]);
    let (set, report) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&set), ["a_MasterBedroom-7", "b_Bedroom-8"]);
    assert_eq!(
        dropped(&report),
        [
            ("a_Bedroom-8", RejectKind::ObjectCount),
            ("a_SecondBedroom-9", RejectKind::NoBed),
            ("b_MasterBedroom-7", RejectKind::Duplicate),
            ("b_SecondBedroom-9", RejectKind::Duplicate),
            ("d_LivingRoom-1", RejectKind::Duplicate)
        ]
    );
    let dup = report.rejected.iter().find(|r| r.room == "b_MasterBedroom-7").expect("dup");
    assert!(dup.reason.contains("a.json") && dup.file.ends_with("b.json"), "{dup:?}");
    assert_eq!(report.rooms_seen, 7);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule4_room_id_is_house_file_stem_and_instanceid() {
    let root = setup("rule4-id");
    // ATISS's json_path is the file name up to its first dot; the house's own "uid"
    // field is not used.
    house(
        &root.join("scenes"),
        "0003d406-5f27.v2.json",
        all_furniture(),
        vec![room("Bedroom", "Bedroom-17", bedroom_children())],
    );
    let (set, _) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&set), ["0003d406-5f27_Bedroom-17"]);
    let _ = fs::remove_dir_all(&root);
}

/// Four bedrooms in one house, for the list rules.
fn four_bedrooms(root: &Path) {
    let mut f = all_furniture();
    f.push(furn("f-kbed", "kbed"));
    let kids =
        vec![put("f-kbed", 0, [1.0, 0.0, 2.0]), put("f-ns", 1, [0.3, 0.0, 0.5]), put("f-wd", 2, [2.0, 0.0, 3.6])];
    house(
        &root.join("scenes"),
        "h.json",
        f,
        vec![
            room("MasterBedroom", "MasterBedroom-1", bedroom_children()),
            room("Bedroom", "Bedroom-2", bedroom_children()),
            room("SecondBedroom", "SecondBedroom-3", bedroom_children()),
            room("Bedroom", "Bedroom-4", kids),
        ],
    );
}

#[test]
fn rule5_split_csv_decides_rooms_and_their_splits() {
    let root = setup("rule5-splits");
    four_bedrooms(&root);
    let csv = root.join("bedroom_threed_front_splits.csv");
    // ATISS's file: `instanceid,split`, no header; a full room id is taken too; a
    // line with another split value is ignored.
    fs::write(&csv, "MasterBedroom-1,train\nBedroom-2,val\r\nh_SecondBedroom-3,test\nid,split\nBedroom-9,train\n\n")
        .expect("csv");
    let splits = front::read_splits(&csv).expect("splits");
    assert_eq!((splits.len(), splits.ignored_lines), (4, 1));
    let opts = ImportOptions { splits: Some(splits), ..Default::default() };
    let (set, report) = run(&root, RoomType::Bedroom, &opts);
    assert_eq!(kept(&set), ["h_Bedroom-2", "h_MasterBedroom-1", "h_SecondBedroom-3"]);
    assert_eq!(dropped(&report), [("h_Bedroom-4", RejectKind::NotInSplit)]);
    let split = |id: &str| set.scenes.iter().find(|s| s.id == id).and_then(|s| s.split);
    assert_eq!(split("h_MasterBedroom-1"), Some(Split::Train));
    assert_eq!(split("h_Bedroom-2"), Some(Split::Val));
    assert_eq!(split("h_SecondBedroom-3"), Some(Split::Test));
    // A room in two splits is an error naming both lines.
    fs::write(&csv, "Bedroom-2,train\nBedroom-2,test\n").expect("csv");
    let e = front::read_splits(&csv).expect_err("conflict").to_string();
    assert!(e.contains("line 2") && e.contains("line 1") && e.contains("Bedroom-2"), "{e}");
    fs::write(&csv, "a\tb\n").expect("csv");
    assert!(front::read_splits(&csv).is_err());
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule5_invalid_rooms_list_drops_its_rooms() {
    let root = setup("rule5-invalid");
    four_bedrooms(&root);
    let txt = root.join("invalid_threed_front_rooms.txt");
    fs::write(&txt, "SecondBedroom-6080\nBedroom-2\n\n  MasterBedroom-1  \n").expect("txt");
    let opts = ImportOptions { invalid_rooms: Some(front::read_id_list(&txt).expect("list")), ..Default::default() };
    let (set, report) = run(&root, RoomType::Bedroom, &opts);
    assert_eq!(kept(&set), ["h_Bedroom-4", "h_SecondBedroom-3"]);
    assert_eq!(
        dropped(&report),
        [("h_Bedroom-2", RejectKind::InvalidRoom), ("h_MasterBedroom-1", RejectKind::InvalidRoom)]
    );
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule5_blacklist_drops_rooms_using_a_listed_model() {
    let root = setup("rule5-black");
    four_bedrooms(&root);
    let txt = root.join("black_list.txt");
    fs::write(&txt, "04bb0dd5-b86a-42bf-93c9-b5710faa9e57\nkbed\n").expect("txt");
    let opts = ImportOptions { blacklist: Some(front::read_id_list(&txt).expect("list")), ..Default::default() };
    let (set, report) = run(&root, RoomType::Bedroom, &opts);
    assert_eq!(kept(&set), ["h_Bedroom-2", "h_MasterBedroom-1", "h_SecondBedroom-3"]);
    assert_eq!(dropped(&report), [("h_Bedroom-4", RejectKind::Blacklisted)]);
    assert!(report.rejected[0].reason.contains("'kbed'"), "{:?}", report.rejected);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule5_without_lists_every_room_is_kept_with_no_split() {
    let root = setup("rule5-none");
    four_bedrooms(&root);
    let (set, report) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(set.scenes.len(), 4, "{report:?}");
    assert!(set.scenes.iter().all(|s| s.split.is_none()));
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule6_height_filter_on_box_corners() {
    let root = setup("rule6-height");
    let at = |y: f64| {
        let mut c = bedroom_children();
        // The wardrobe (2.2 m tall, base at y = 0 in its model) placed at height y.
        c[3] = put("f-wd", 3, [2.0, y, 3.6]);
        c
    };
    house(
        &root.join("scenes"),
        "h.json",
        all_furniture(),
        vec![
            room("Bedroom", "Bedroom-1", at(0.0)),
            room("Bedroom", "Bedroom-2", at(-0.004)), // bottom corner within -0.005
            room("Bedroom", "Bedroom-3", at(-0.01)),  // centre well inside, bottom below
            room("Bedroom", "Bedroom-4", at(1.79)),   // top at 3.99 m
            room("Bedroom", "Bedroom-5", at(1.81)),   // top at 4.01 m
        ],
    );
    let (set, report) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&set), ["h_Bedroom-1", "h_Bedroom-2", "h_Bedroom-4"]);
    assert_eq!(dropped(&report), [("h_Bedroom-3", RejectKind::Height), ("h_Bedroom-5", RejectKind::Height)]);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule6_up_to_13_objects_in_bedrooms_and_21_in_living_rooms() {
    let root = setup("rule6-count");
    let bedroom = |n: usize| {
        let mut c = vec![put("f-bed", 0, [1.5, 0.0, 2.0])];
        c.extend((1..n).map(|k| put("f-ns", k, [0.3, 0.0, 0.5])));
        c
    };
    let living = |n: usize| (0..n).map(|k| put("f-ct", k, [2.0, 0.0, 2.0])).collect::<Vec<_>>();
    house(
        &root.join("scenes"),
        "h.json",
        all_furniture(),
        vec![
            room("Bedroom", "Bedroom-3", bedroom(3)),
            room("Bedroom", "Bedroom-13", bedroom(13)),
            room("Bedroom", "Bedroom-14", bedroom(14)),
            room("Bedroom", "Bedroom-2", bedroom(2)),
            room("LivingRoom", "LivingRoom-21", living(21)),
            room("LivingRoom", "LivingRoom-22", living(22)),
        ],
    );
    let (set, report) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&set), ["h_Bedroom-13", "h_Bedroom-3"]);
    assert_eq!(dropped(&report), [("h_Bedroom-14", RejectKind::ObjectCount), ("h_Bedroom-2", RejectKind::ObjectCount)]);
    let (set, report) = run(&root, RoomType::LivingRoom, &ImportOptions::default());
    assert_eq!(kept(&set), ["h_LivingRoom-21"]);
    assert_eq!(dropped(&report), [("h_LivingRoom-22", RejectKind::ObjectCount)]);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule6_translations_recentred_on_the_floor_centre_in_y_too() {
    let root = setup("rule6-centre");
    let scenes = root.join("scenes");
    let mut c = bedroom_children();
    c[0] = put("f-bed", 0, [1.5, 0.5, 2.0]);
    house(&scenes, "h.json", all_furniture(), vec![room("Bedroom", "Bedroom-1", c)]);
    // Raise the floor mesh to y = 0.5 (a floor slab on a raised level).
    let path = scenes.join("h.json");
    let mut doc: serde_json::Value = serde_json::from_str(&fs::read_to_string(&path).expect("read")).expect("json");
    for (k, v) in doc["mesh"][0]["xyz"].as_array_mut().expect("xyz").iter_mut().enumerate() {
        if k % 3 == 1 {
            *v = json!(0.5);
        }
    }
    fs::write(&path, doc.to_string()).expect("write");
    let (set, report) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&set), ["h_Bedroom-1"], "{report:?}");
    let bed = &set.scenes[0].objects[0];
    // Bed box y 0.5..1.5 in the world, the floor at 0.5: centre 0.5 above the floor.
    assert!((bed.position[1] - 0.5).abs() < 1e-6, "{:?}", bed.position);
    // x, z as before: centre of the 4 × 4 floor is (2, 2).
    assert!((bed.position[0] + 0.5).abs() < 1e-6 && bed.position[2].abs() < 1e-6, "{:?}", bed.position);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule7_missing_raw_model_drops_its_room_and_is_reported() {
    let root = setup("rule7");
    let mut c = bedroom_children();
    c[3] = put("f-noobj", 3, [2.0, 0.0, 3.6]);
    let mut c2 = c.clone();
    c2[3] = put("f-noobj", 3, [1.0, 0.0, 3.6]);
    house(
        &root.join("scenes"),
        "h.json",
        all_furniture(),
        vec![
            room("Bedroom", "Bedroom-1", c),
            room("Bedroom", "Bedroom-2", c2),
            room("Bedroom", "Bedroom-3", bedroom_children()),
        ],
    );
    let (set, report) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&set), ["h_Bedroom-3"]);
    assert_eq!(
        dropped(&report),
        [("h_Bedroom-1", RejectKind::MissingModel), ("h_Bedroom-2", RejectKind::MissingModel)]
    );
    assert!(report.rejected[0].reason.contains("raw_model.obj"), "{:?}", report.rejected);
    // The model folder is reported once, though two rooms use it.
    let bad: Vec<_> = report.bad_files.iter().filter(|(p, _)| p.ends_with("noobj")).collect();
    assert_eq!(bad.len(), 1, "{:?}", report.bad_files);
    let _ = fs::remove_dir_all(&root);
}
