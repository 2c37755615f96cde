//! The 3D-FUTURE box cache (rule 8) and the files that break mid-import.

use super::*;

/// A 3D-FUTURE folder of `n` box models `m<k>` and one house using every model.
fn many_models(root: &Path, n: usize) {
    let future = root.join("future");
    let mut info = Vec::new();
    for k in 0..n {
        let jid = format!("m{k:05}");
        model(&future, &jid, [0.5, 0.5, 0.4], None);
        info.push(json!({"model_id": jid, "category": "Nightstand"}));
    }
    fs::write(future.join("model_info.json"), serde_json::to_string(&info).expect("json")).expect("info");
}

fn bounds_of_all(root: &Path, n: usize) -> (Vec<ModelBox>, usize, usize) {
    let mut lib = front::FutureLibrary::open(&root.join("future")).expect("open");
    let b = (0..n).map(|k| lib.bounds(&format!("m{k:05}")).expect("box")).collect();
    lib.save_cache().expect("save");
    (b, lib.box_cache().reads, lib.box_cache().hits)
}

#[test]
fn rule8_box_cache_makes_the_second_open_read_no_obj() {
    let root = tmp("rule8");
    many_models(&root, 300);
    let (first, reads, hits) = bounds_of_all(&root, 300);
    assert_eq!((reads, hits), (300, 0));
    let cache = root.join("future").join(hierrel_data::future::BOX_CACHE_FILE);
    assert!(cache.is_file());
    let (second, reads, hits) = bounds_of_all(&root, 300);
    assert_eq!((reads, hits), (0, 300));
    assert_eq!(first, second);
    // The import reports it, and the rooms are the same.
    future_folder(&root.join("future"));
    house(&root.join("scenes"), "h.json", all_furniture(), vec![room("Bedroom", "Bedroom-1", bedroom_children())]);
    let (a, ra) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    let (b, rb) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!((ra.models_read, rb.models_read, rb.models_cached), (3, 0, 3));
    assert_eq!(rb.box_cache.as_deref(), Some(cache.as_path()));
    assert_eq!(a.scenes, b.scenes);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule8_box_cache_rereads_a_changed_obj() {
    let root = tmp("rule8-changed");
    many_models(&root, 3);
    let (first, _, _) = bounds_of_all(&root, 3);
    assert_eq!(first[1], ([-0.25, 0.0, -0.2], [0.25, 0.5, 0.2]));
    let obj = root.join("future").join("m00001").join("raw_model.obj");
    // A different size: read again.
    model(&root.join("future"), "m00001", [1.5, 0.5, 0.4], None);
    let (b, reads, hits) = bounds_of_all(&root, 3);
    assert_eq!((reads, hits), (1, 2));
    assert_eq!(b[1], ([-0.75, 0.0, -0.2], [0.75, 0.5, 0.2]));
    // The same size, another modification time: read again too.
    let before = fs::read_to_string(&obj).expect("read");
    let text = before.replace("v 0.75 ", "v 0.85 ");
    assert_eq!(text.len(), before.len());
    fs::write(&obj, &text).expect("write");
    let f = fs::File::options().write(true).open(&obj).expect("open");
    f.set_modified(std::time::SystemTime::UNIX_EPOCH + std::time::Duration::from_secs(1_000_000)).expect("mtime");
    drop(f);
    let (c, reads, _) = bounds_of_all(&root, 3);
    assert_eq!(reads, 1);
    assert_eq!(c[1].1[0], 0.85);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule8_a_corrupt_or_lying_box_cache_is_ignored_and_rebuilt() {
    let root = tmp("rule8-corrupt");
    many_models(&root, 3);
    let (good, _, _) = bounds_of_all(&root, 3);
    let cache = root.join("future").join(hierrel_data::future::BOX_CACHE_FILE);
    let text = fs::read_to_string(&cache).expect("cache");
    // Truncated: ignored, every OBJ read, the cache rewritten whole.
    fs::write(&cache, &text[..text.len() / 2]).expect("cut");
    let mut lib = front::FutureLibrary::open(&root.join("future")).expect("open");
    assert_eq!(lib.box_cache().ignored.len(), 1);
    assert_eq!(lib.bounds("m00000").expect("box"), good[0]);
    assert_eq!(lib.box_cache().reads, 1);
    lib.save_cache().expect("save");
    let v: serde_json::Value =
        serde_json::from_str(&fs::read_to_string(&cache).expect("cache")).expect("valid JSON again");
    assert_eq!(v["format"], "hierrel.box_cache");
    // An entry with the file's fingerprint but an impossible box is not trusted.
    let (_, _, _) = bounds_of_all(&root, 3);
    let mut v: serde_json::Value = serde_json::from_str(&fs::read_to_string(&cache).expect("cache")).expect("json");
    v["models"]["m00002"]["min"] = json!([9.0, 9.0, 9.0]);
    v["models"]["m00001"]["max"] = json!(null);
    fs::write(&cache, v.to_string()).expect("write");
    let (b, reads, hits) = bounds_of_all(&root, 3);
    assert_eq!((reads, hits), (2, 1));
    assert_eq!(b, good);
    let _ = fs::remove_dir_all(&root);
}

/// The full 3D-FUTURE size (16,563 models): the second open and lookup of every box
/// takes under 2 s. Slow to set up (16 k folders): `cargo test -- --ignored`.
#[test]
#[ignore]
fn rule8_full_size_folder_second_open_under_2_s() {
    let root = tmp("rule8-full");
    let n = 16_563;
    many_models(&root, n);
    let t = std::time::Instant::now();
    let (_, reads, _) = bounds_of_all(&root, n);
    let first = t.elapsed().as_secs_f64();
    let t = std::time::Instant::now();
    let (_, reads2, hits) = bounds_of_all(&root, n);
    let second = t.elapsed().as_secs_f64();
    eprintln!(
        "{n} models: first open {first:.2} s ({reads} OBJ read), second {second:.2} s ({reads2} read, {hits} cached)"
    );
    assert_eq!((reads2, hits), (0, n));
    assert!(second < 2.0, "second open took {second:.2} s");
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn rule9_obj_reader_takes_what_real_3d_future_files_hold() {
    // mtllib naming a missing file, runs of spaces and tabs, 1e-05 numbers, f a/b/c,
    // CRLF line ends, comments (also after the numbers), a byte-order mark.
    let obj = "\u{feff}# Blender v2.79 OBJ File\r\nmtllib model.mtl\r\no mesh0\r\nv  -0.5   0.0\t-1e-05\r\nv 0.5 1.25E+00 0.25 # corner\r\n\
               v 1e-05 0.5 -0.25\r\nvt 0.0 0.0\r\nvn 0 1 0\r\nusemtl material_0\r\ns off\r\nf 1/1/1 2/1/1 3/1/1\r\nf 1//1 2//1 3//1\r\n";
    let p = Path::new("raw_model.obj");
    let (lo, hi) = hierrel_data::future::parse_obj_bounds(obj, p).expect("bounds");
    assert_eq!(lo, [-0.5, 0.0, -0.25]);
    assert_eq!(hi, [0.5, 1.25, 0.25]);
    // Lone CR line ends (old exporters) are line ends too, not one long line.
    let cr = "v 0 0 0\rv 2 3 4\rf 1 2 1\r";
    assert_eq!(hierrel_data::future::parse_obj_bounds(cr, p).expect("cr"), ([0.0; 3], [2.0, 3.0, 4.0]));
    // A broken vertex names its line.
    let e = hierrel_data::future::parse_obj_bounds("v 0 0 0\r\nv 1 x 2\r\n", p).expect_err("bad").to_string();
    assert!(e.contains("line 2"), "{e}");
    // And through the importer's folder reader (the mtllib file is absent there).
    let root = tmp("rule9");
    let d = root.join("m1");
    fs::create_dir_all(&d).expect("mkdir");
    fs::write(d.join("raw_model.obj"), obj).expect("obj");
    fs::write(root.join("model_info.json"), r#"[{"model_id": "m1", "category": "Nightstand"}]"#).expect("info");
    let mut lib = front::FutureLibrary::open(&root).expect("open");
    assert_eq!(lib.bounds("m1").expect("box"), (lo, hi));
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn bad_input_a_malformed_entry_drops_only_its_room() {
    let root = setup("bad-entry");
    let mut f = all_furniture();
    f.push(json!({"uid": "f-valid-yes", "jid": "ns", "valid": "yes"}));
    f.push(json!({"uid": "f-jid-num", "jid": 42, "valid": true}));
    f.push(json!({"jid": "ns", "valid": true})); // no uid: no room can use it
    let with = bedroom_children_and;
    house(
        &root.join("scenes"),
        "h.json",
        f,
        vec![
            room("Bedroom", "Bedroom-1", bedroom_children()),
            // A child whose pos has two numbers (a fixed-size array failure that used to
            // fail the whole house file).
            room(
                "Bedroom",
                "Bedroom-2",
                with(
                    json!({"ref": "f-ns", "instanceid": "furniture/9", "pos": [1.0, 0.0], "rot": [0, 0, 0, 1], "scale": [1, 1, 1]}),
                ),
            ),
            room(
                "Bedroom",
                "Bedroom-3",
                with(
                    json!({"ref": "f-ns", "instanceid": "furniture/9", "pos": [1.0, 0.0, 1.0], "rot": [0, 0, 0, 1], "scale": "big"}),
                ),
            ),
            room("Bedroom", "Bedroom-4", with(json!({"instanceid": "furniture/9", "pos": [1.0, 0.0, 1.0]}))),
            room("Bedroom", "Bedroom-5", with(put("f-valid-yes", 9, [1.0, 0.0, 1.0]))),
            room("Bedroom", "Bedroom-6", with(put("f-jid-num", 9, [1.0, 0.0, 1.0]))),
            room("SecondBedroom", "SecondBedroom-7", bedroom_children()),
        ],
    );
    let (set, report) = run(&root, RoomType::Bedroom, &ImportOptions::default());
    assert_eq!(kept(&set), ["h_Bedroom-1", "h_SecondBedroom-7"]);
    assert!(report.bad_files.is_empty(), "{:?}", report.bad_files);
    assert_eq!(report.counts(), [(RejectKind::Malformed, 5)]);
    let why = |id: &str| {
        let r = report.rejected.iter().find(|r| r.room == id).expect(id);
        assert!(r.file.ends_with("h.json"));
        r.reason.clone()
    };
    for (id, field) in [
        ("h_Bedroom-2", "scene.room[1].children[5].pos"),
        ("h_Bedroom-3", "scene.room[2].children[5].scale"),
        ("h_Bedroom-4", "scene.room[3].children[5].ref"),
        ("h_Bedroom-5", "furniture[10].valid"),
        ("h_Bedroom-6", "furniture[11].jid"),
    ] {
        assert!(why(id).contains(field), "{id}: {}", why(id));
    }
    assert!(why("h_Bedroom-2").contains("3 finite numbers"), "{}", why("h_Bedroom-2"));
    assert!(report.warnings.iter().any(|w| w.contains("furniture[12].uid")), "{:?}", report.warnings);
    let _ = fs::remove_dir_all(&root);
}
