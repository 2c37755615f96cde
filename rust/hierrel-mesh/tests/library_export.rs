//! The procedural library, 3D-FUTURE folders, retrieval, and glTF export read back
//! with the `gltf` crate.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test and bench code: a failed step is the failure

use hierrel_data::future::shipped_extent_table;
use hierrel_data::synth::{synthesize_with, SynthConfig};
use hierrel_mesh::export::export_glb;
use hierrel_mesh::glb::read_glb;
use hierrel_mesh::library::{build_procedural, procedural_models, Library};
use hierrel_mesh::RetrievalMode;
use hierrel_scene::{FeatureSource, RoomType};
use std::fs;
use std::path::PathBuf;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("hierrel-mesh-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).expect("mkdir");
    d
}

#[test]
fn every_class_has_distinct_variants() {
    let models = procedural_models();
    for c in hierrel_scene::classes::all_classes() {
        let v: Vec<_> = models.iter().filter(|m| m.class == c).collect();
        assert!(v.len() >= 2, "{c} has {} variants", v.len());
        for (i, a) in v.iter().enumerate() {
            let (lo, hi) = a
                .mesh
                .iter()
                .filter_map(|(t, _)| t.bounds())
                .fold((glam::Vec3::splat(9.0), glam::Vec3::splat(-9.0)), |(l, h), (a, b)| (l.min(a), h.max(b)));
            let unit_lo = glam::Vec3::new(-0.5, 0.0, -0.5);
            let unit_hi = glam::Vec3::new(0.5, 1.0, 0.5);
            assert!(
                (lo - unit_lo).abs().max_element() < 1e-5 && (hi - unit_hi).abs().max_element() < 1e-5,
                "{}",
                a.model_id
            );
            for b in &v[i + 1..] {
                let d: f32 = a.feature.iter().zip(b.feature).map(|(x, y)| (x - y).abs()).sum();
                assert!(d > 0.5, "{} and {} have near-identical features ({d})", a.model_id, b.model_id);
            }
        }
    }
    let again = procedural_models();
    assert!(models.iter().zip(&again).all(|(a, b)| a.model_id == b.model_id && a.feature == b.feature));
}

#[test]
fn built_library_loads_and_reports_broken_models() {
    let dir = tmp("lib");
    let index = build_procedural(&dir).expect("build");
    let (lib, warnings) = Library::open(&dir).expect("open");
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(lib.models.len(), index.models.len());
    let mem = Library::procedural();
    for k in 0..lib.models.len() {
        let (a, b) = (lib.mesh(k).expect("mesh"), mem.mesh(k).expect("mesh"));
        assert_eq!(a.len(), b.len());
        assert_eq!(a[0].0.positions, b[0].0.positions);
    }
    // Break one model and delete another: both reported, the rest loads.
    fs::write(dir.join(&index.models[0].file), b"glTF garbage").expect("write");
    fs::remove_file(dir.join(&index.models[5].file)).expect("rm");
    let (lib, warnings) = Library::open(&dir).expect("open");
    assert_eq!(lib.models.len(), index.models.len() - 2);
    assert_eq!(warnings.len(), 2);
    assert!(warnings.iter().any(|w| w.contains(&index.models[0].model_id)));
    assert!(Library::open(&dir.join("nowhere")).unwrap_err().contains("index.json"));
    let _ = fs::remove_dir_all(&dir);
}

#[test]
fn retrieval_finds_the_model_itself_and_handles_empty_classes() {
    let lib = Library::procedural();
    for (i, m) in lib.models.iter().enumerate() {
        assert_eq!(lib.retrieve(&m.class, &m.feature, [1.0; 3], RetrievalMode::Feature), Some(i), "{}", m.model_id);
    }
    assert_eq!(lib.retrieve("spaceship", &[0.0; 32], [1.0; 3], RetrievalMode::Feature), None);
    assert!(lib.retrieve("sofa", &[0.0; 32], [2.0, 0.8, 0.9], RetrievalMode::Size).is_some());
}

#[test]
fn exported_room_reads_back_with_boxes_where_the_objects_are() {
    let table = shipped_extent_table().expect("table");
    let variants = hierrel_mesh::shape_variants();
    let cfg = SynthConfig { room: RoomType::LivingRoom, count: 12, seed: 3, test_fraction: 0.2 };
    let set = synthesize_with(&cfg, &table, Some(&variants)).expect("synth");
    assert!(matches!(set.feature_source, FeatureSource::MeshLibrary { .. }));
    let lib = Library::procedural();
    let scene = set.scenes.iter().max_by_key(|s| s.objects.len()).expect("a room");
    let (bytes, report) = export_glb(scene, &lib, RetrievalMode::Feature);
    assert!(report.warnings.is_empty());
    // The model used is the one the object was built with.
    for (o, m) in scene.objects.iter().zip(&report.models) {
        assert_eq!(o.model_id.as_ref(), m.as_ref());
    }
    let g = gltf::Gltf::from_slice(&bytes).expect("valid glb");
    let root = g.document.scenes().next().expect("scene").nodes().next().expect("root");
    let kids: Vec<_> = root.children().collect();
    assert_eq!(kids.len(), scene.objects.len() + 2);
    assert_eq!(kids[0].name(), Some("floor"));
    assert_eq!(kids[1].name(), Some("walls"));
    for (k, o) in kids[2..].iter().zip(&scene.objects) {
        let extras: serde_json::Value = serde_json::from_str(k.extras().as_ref().expect("extras").get()).expect("json");
        assert_eq!(extras["class"], o.class.as_str());
        assert_eq!(extras["feature"].as_array().expect("feature").len(), 32);
        // The node's mesh, in the object's frame, spans exactly the object's box.
        let (t, r, s) = k.transform().decomposed();
        let (q, tv, sv) = (glam::Quat::from_array(r), glam::Vec3::from(t), glam::Vec3::from(s));
        let mut lo = glam::Vec3::splat(f32::MAX);
        let mut hi = glam::Vec3::splat(f32::MIN);
        for p in k.mesh().expect("mesh").primitives() {
            let b = p.bounding_box();
            for corner in 0..8 {
                let c = glam::Vec3::new(
                    if corner & 1 == 0 { b.min[0] } else { b.max[0] },
                    if corner & 2 == 0 { b.min[1] } else { b.max[1] },
                    if corner & 4 == 0 { b.min[2] } else { b.max[2] },
                );
                let local = q.inverse() * (tv + q * (c * sv) - glam::Vec3::from(o.position));
                lo = lo.min(local);
                hi = hi.max(local);
            }
        }
        let size = glam::Vec3::from(o.size);
        assert!(
            (hi - size).abs().max_element() < 1e-3 && (lo + size).abs().max_element() < 1e-3,
            "{}: {lo} {hi} vs {size}",
            o.class
        );
    }
    assert!(read_glb(&bytes).expect("read").len() > scene.objects.len());
}

#[test]
fn future_folder_library() {
    let dir = tmp("future");
    let obj = "mtllib model.mtl\nv -1 0 -0.5\nv 1 0 -0.5\nv 1 1 -0.5\nv -1 1 -0.5\nv -1 0 0.5\nv 1 0 0.5\nv 1 1 0.5\nv -1 1 0.5\n\
               f 1/1/1 2/1/1 3/1/1 4/1/1\nf 5 8 7 6\nf 1 5 6 2\nf 4 3 7 8\nf 1 4 8 5\nf -7 -6 -2 -3\n";
    for id in ["sofa-a", "bed-a"] {
        fs::create_dir_all(dir.join(id)).expect("mkdir");
        fs::write(dir.join(id).join("raw_model.obj"), obj).expect("obj");
    }
    fs::create_dir_all(dir.join("broken")).expect("mkdir");
    fs::write(dir.join("broken").join("raw_model.obj"), "v 0 0 0\nf 1 2 3\n").expect("obj");
    let info = r#"[{"model_id": "sofa-a", "category": "Three-Seat / Multi-seat Sofa", "super-category": "Sofa", "style": null, "theme": null, "material": null},
                  {"model_id": "bed-a", "category": "King-size Bed"}, {"model_id": "broken", "category": "Wardrobe"},
                  {"model_id": "lamp", "category": "Floor Lamp"}, {"category": "Wardrobe"}]"#;
    fs::write(dir.join("model_info.json"), info).expect("info");
    let (lib, warnings) = Library::open_future(&dir, RoomType::Bedroom).expect("open");
    assert_eq!(lib.models.len(), 2);
    assert_eq!(warnings.len(), 2, "{warnings:?}");
    let sofa = &lib.models[lib.find("sofa-a").expect("sofa")];
    assert_eq!(sofa.class, "sofa");
    assert_eq!(sofa.extents, [2.0, 1.0, 1.0]);
    assert!(sofa.feature.iter().all(|v| *v > 0.99), "{:?}", sofa.feature);
    // Issue 17 item 8: a second open reads no OBJ. The sofa's file is overwritten with
    // garbage of the same size and modification time: the open still takes its box
    // and feature from the cache, and only exporting a room with it meets the broken
    // mesh (drawn as a box, with the reason).
    let path = dir.join("sofa-a").join("raw_model.obj");
    let mtime = fs::metadata(&path).and_then(|m| m.modified()).expect("mtime");
    fs::write(&path, "x".repeat(obj.len())).expect("garbage");
    fs::File::options().write(true).open(&path).and_then(|f| f.set_modified(mtime)).expect("keep mtime");
    let (again, warnings) = Library::open_future(&dir, RoomType::Bedroom).expect("open again");
    assert_eq!(warnings.len(), 2, "the broken model is remembered as broken: {warnings:?}");
    assert_eq!(again.models, lib.models);
    let k = again.find("sofa-a").expect("sofa");
    let e = again.mesh(k).expect_err("garbage");
    assert!(e.contains("raw_model.obj"), "{e}");
    assert!(again.mesh(again.find("bed-a").expect("bed")).is_ok());
    let _ = fs::remove_dir_all(&dir);
}

#[test]
fn obj_reader_takes_what_real_3d_future_files_hold() {
    // Issue 17 item 9: mtllib naming a missing file, runs of spaces and tabs, 1e-05
    // numbers, `f a/b/c` faces, CRLF line ends, comments, a byte-order mark.
    let obj = "\u{feff}# Blender v2.79 OBJ File\r\nmtllib model.mtl\r\no mesh0\r\nv  -0.5   0.0\t-1e-05\r\nv 0.5 1.25E+00 0.25 # corner\r\n\
               v 1e-05 0.5 -0.25\r\nv 0 1 1\r\nvt 0.0 0.0\r\nvn 0 1 0\r\nusemtl material_0\r\ns off\r\nf 1/1/1 2/1/1 3/1/1\r\nf  1//1\t3//1  4//1 \r\nf -4/1 -3/1 -1/1\r\n";
    let p = std::path::Path::new("raw_model.obj");
    let m = hierrel_mesh::library::parse_obj(obj, p).expect("parse");
    assert_eq!(m.indices.len(), 9);
    let (lo, hi) = m.bounds().expect("bounds");
    assert_eq!(lo.to_array(), [-0.5, 0.0, -0.25]);
    assert_eq!(hi.to_array(), [0.5, 1.25, 1.0]);
    // Lone CR line ends.
    let cr = hierrel_mesh::library::parse_obj("v 0 0 0\rv 1 0 0\rv 0 1 0\rf 1 2 3\r", p).expect("cr");
    assert_eq!(cr.indices.len(), 3);
    // Errors name the line (counted across CRLF ends).
    let e = hierrel_mesh::library::parse_obj("v 0 0 0\r\nv 0 0 0\r\nf 1 2 7\r\n", p).expect_err("index");
    assert!(e.contains("line 3"), "{e}");
    // A whole folder with such a file, its model.mtl absent, opens.
    let dir = tmp("future-real-obj");
    fs::create_dir_all(dir.join("m1")).expect("mkdir");
    fs::write(dir.join("m1").join("raw_model.obj"), obj).expect("obj");
    fs::write(dir.join("model_info.json"), r#"[{"model_id": "m1", "category": "Nightstand"}]"#).expect("info");
    let (lib, warnings) = Library::open_future(&dir, RoomType::Bedroom).expect("open");
    assert!(warnings.is_empty(), "{warnings:?}");
    assert_eq!(lib.models[0].extents, [1.0, 1.25, 1.25]);
    let _ = fs::remove_dir_all(&dir);
}

/// Issue 17 item 8 for the mesh library: a 3D-FUTURE folder of the full size (16,563
/// models) opens a second time from the cache, reading no OBJ, in under 2 s. Slow to
/// set up (16 k folders): `cargo test --release -p hierrel-mesh -- --ignored`.
#[test]
#[ignore]
fn full_size_future_folder_opens_again_from_the_cache_under_2_s() {
    let dir = tmp("future-full");
    let n = 16_563;
    let obj = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nv 0 0 1\nv 1 0 1\nv 1 1 1\nv 0 1 1\n\
               f 1 2 3 4\nf 5 8 7 6\nf 1 5 6 2\nf 4 3 7 8\nf 1 4 8 5\nf 2 6 7 3\n";
    let mut info = Vec::with_capacity(n);
    for i in 0..n {
        let id = format!("m{i:05}");
        fs::create_dir_all(dir.join(&id)).expect("mkdir");
        fs::write(dir.join(&id).join("raw_model.obj"), obj).expect("obj");
        info.push(format!(r#"{{"model_id": "{id}", "category": "Nightstand"}}"#));
    }
    fs::write(dir.join("model_info.json"), format!("[{}]", info.join(","))).expect("info");
    let t = std::time::Instant::now();
    let (lib, warnings) = Library::open_future(&dir, RoomType::Bedroom).expect("open");
    let first = t.elapsed().as_secs_f64();
    assert!(warnings.is_empty() && lib.models.len() == n, "{warnings:?}");
    let t = std::time::Instant::now();
    let (again, _) = Library::open_future(&dir, RoomType::Bedroom).expect("open again");
    let second = t.elapsed().as_secs_f64();
    eprintln!("{n} models: first open {first:.2} s, second {second:.2} s");
    assert_eq!(again.models, lib.models);
    assert!(second < 2.0, "second open took {second:.2} s");
    let _ = fs::remove_dir_all(&dir);
}

#[test]
fn a_default_node_is_a_grouping_node_with_the_identity_transform() {
    let mut b = hierrel_mesh::glb::GlbBuilder::new();
    let leaf = b.add_node(&hierrel_mesh::glb::Node { name: "leaf".into(), ..Default::default() });
    let root = b.add_node(&hierrel_mesh::glb::Node { children: vec![leaf], ..Default::default() });
    let g = gltf::Gltf::from_slice(&b.finish(&[root])).expect("valid glb");
    for n in g.document.nodes() {
        let (t, r, s) = n.transform().decomposed();
        assert_eq!((t, r, s), ([0.0; 3], [0.0, 0.0, 0.0, 1.0], [1.0; 3]), "node {:?}", n.name());
        assert!(n.mesh().is_none());
    }
}
