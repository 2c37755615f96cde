//! The real schema with its quirks, DiffuScene latents, and the category mapping.

use super::*;

#[test]
fn imports_real_schema_with_quirks() {
    let root = tmp("quirks");
    let (scenes, future) = (root.join("scenes"), root.join("future"));
    fs::create_dir_all(&scenes).expect("mkdir");
    library(&future, false);
    scene_file(&scenes);
    let (set, report) = front::import(&scenes, &future, RoomType::Bedroom).expect("import");
    assert_eq!(report.files, 2);
    assert_eq!(report.rooms_seen, 3);
    assert_eq!(set.scenes.len(), 1, "{report:?}");
    assert_eq!(report.rejected.len(), 2);
    assert!(
        report.rejected.iter().any(|r| r.kind == RejectKind::ObjectCount && r.reason.contains("2 objects")),
        "{:?}",
        report.rejected
    );
    // A zero quaternion is no rotation: the room is rejected, not read as yaw 0.
    assert!(
        report.rejected.iter().any(|r| r.room.contains("Bedroom-4")
            && r.kind == RejectKind::Malformed
            && r.reason.contains("no rotation")
            && r.reason.contains("children[1].rot")),
        "{:?}",
        report.rejected
    );
    // The truncated file is reported.
    assert!(report
        .bad_files
        .iter()
        .any(|(p, e)| p.ends_with("scene-truncated.json") && e.contains("scene-truncated.json")));
    // Furniture that is not "valid": true (false, or no key at all) is skipped, so the
    // unmapped lamp, the unknown and the broken model are never looked at.
    assert_eq!(report.objects_skipped, 5);
    assert!(report.bad_files.iter().all(|(p, _)| !p.ends_with("broken-1")), "{:?}", report.bad_files);
    let s = &set.scenes[0];
    assert_eq!(s.id, "scene-a_MasterBedroom-1");
    assert_eq!(s.objects.len(), 4);
    let bed = &s.objects[0];
    assert_eq!(bed.class, "double_bed");
    assert_eq!(bed.model_id.as_deref(), Some("bed-1"));
    // Floor 4 x 4 from (0,0): centre (2, 2). Bed at (0.9, 2) → (-1.1, 0).
    assert!((bed.position[0] + 1.1).abs() < 1e-5 && bed.position[2].abs() < 1e-5);
    assert!((bed.position[1] - 0.5).abs() < 1e-5);
    assert_eq!(bed.size, [1.0, 0.5, 1.1]);
    assert!((bed.yaw as f64 - FRAC_PI_2).abs() < 1e-5);
    let wd = &s.objects[3];
    assert_eq!(wd.class, "wardrobe");
    assert!((wd.yaw.abs() as f64 - std::f64::consts::PI).abs() < 1e-5);
    assert!((s.floor.area() - 16.0).abs() < 1e-4);
    assert!(s.collisions(1e-4).is_empty());
    assert_eq!(set.feature_source, FeatureSource::Zero);
    assert_eq!(s.split, None);
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn reads_diffuscene_latents() {
    let root = tmp("latents");
    let (scenes, future) = (root.join("scenes"), root.join("future"));
    fs::create_dir_all(&scenes).expect("mkdir");
    library(&future, true);
    scene_file(&scenes);
    let (set, _) = front::import(&scenes, &future, RoomType::Bedroom).expect("import");
    assert_eq!(set.feature_source, FeatureSource::DiffusceneLatent);
    let s = &set.scenes[0];
    assert!(s.objects[0].feature.iter().all(|v| *v == 0.5));
    assert!(s.objects[1].feature.iter().all(|v| *v == -0.25));
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn missing_model_info_is_a_clear_error() {
    let root = tmp("noinfo");
    fs::create_dir_all(root.join("scenes")).expect("mkdir");
    let e = match front::import(&root.join("scenes"), &root.join("future"), RoomType::Bedroom) {
        Ok(_) => panic!("import without model_info.json succeeded"),
        Err(e) => e.to_string(),
    };
    assert!(e.contains("model_info.json"), "{e}");
    let _ = fs::remove_dir_all(&root);
}

#[test]
fn maps_every_real_category_string() {
    // Every category string of the real 3D-FUTURE table maps or is dropped on purpose.
    let csv = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../../shared/data/3d-future/ModelCategoryMapping.csv");
    let Ok(text) = fs::read_to_string(&csv) else {
        eprintln!("{} not present; skipping", csv.display());
        return;
    };
    let mut cats: Vec<String> =
        text.lines().skip(1).map(|l| hierrel_data::future::split_csv_line(l)[2].clone()).collect();
    cats.sort();
    cats.dedup();
    assert!(cats.len() >= 50);
    let dropped: Vec<&str> = cats
        .iter()
        .filter(|c| hierrel_data::future::category_to_class(RoomType::LivingRoom, c).is_none())
        .map(|c| c.as_str())
        .collect();
    let expected_dropped = [
        "",
        "Bar",
        "Bed Frame",
        "Bunk Bed",
        "Couch Bed",
        "Double Bed",
        "Dressing Chair",
        "Dressing Table",
        "Floor Lamp",
        "Folding chair",
        "Hanging Chair",
        "Kids Bed",
        "King-size Bed",
        "Nightstand",
        "Shoe Cabinet",
        "Single bed",
        "Tea Table",
        "U-shaped Sofa",
        "Wall Lamp",
        "Wine Cooler",
    ];
    let got: Vec<&str> = dropped.iter().copied().filter(|c| !expected_dropped.contains(c)).collect();
    assert!(got.is_empty(), "unexpectedly unmapped living categories: {got:?}");
    for c in [
        "Ceiling Lamp",
        "Pendant Lamp",
        "Sideboard / Side Cabinet / Console",
        "Three-Seat / Multi-person sofa",
        "armchair",
        "Lounge Chair / Book-chair / Computer Chair",
    ] {
        assert!(hierrel_data::future::category_to_class(RoomType::Bedroom, c).is_some(), "{c}");
    }
}
