use super::*;
use glam::DVec2;
use hierrel_scene::{FeatureSource, FloorPlan, RoomType, Scene, SceneObject};
use triplet::{max_angle_deg, triangle_area};

fn obj(class: &str, x: f32, z: f32, hx: f32, hy: f32, hz: f32, yaw: f32) -> SceneObject {
    SceneObject {
        class: class.into(),
        size: [hx, hy, hz],
        position: [x, hy, z],
        yaw,
        feature: [0.0; 32],
        model_id: None,
    }
}

fn room(objects: Vec<SceneObject>, half: f64) -> Scene {
    Scene {
        id: "test".into(),
        room_type: RoomType::Bedroom,
        floor: FloorPlan::from_polygon(&[
            DVec2::new(-half, -half),
            DVec2::new(half, -half),
            DVec2::new(half, half),
            DVec2::new(-half, half),
        ]),
        doors: vec![],
        ceiling_height: hierrel_scene::DEFAULT_CEILING_M,
        objects,
        feature_source: FeatureSource::Zero,
        split: None,
    }
}

/// The invariants every extraction must keep.
fn check(scene: &Scene, rt: &RoomTriplets, cfg: &TripletConfig) {
    let layout = Layout::from_scene(scene);
    for t in &rt.triplets {
        let tri = layout.triangle(t, &rt.regions);
        assert!(tri.iter().all(|p| p.is_finite()), "{}: non-finite {t:?}", scene.id);
        assert!(triangle_area(&tri) >= MIN_AREA, "{}: degenerate {t:?} {tri:?}", scene.id);
        assert!((t.region as usize) < rt.regions.len());
        match t.kind {
            Kind::O2R => assert!(max_angle_deg(&tri) <= cfg.max_o2r_angle_deg + 1e-9),
            Kind::C2C => {
                let owners: BTreeSet<u16> =
                    t.v.iter()
                        .map(|v| if let Vertex::Corner(o, _) = v { *o } else { panic!("C2C vertex {v:?}") })
                        .collect();
                assert!(owners.len() >= 2);
                let c = (tri[0] + tri[1] + tri[2]) / 3.0;
                for o in &owners {
                    let b = scene.objects[*o as usize].footprint();
                    let l = b.to_local(c);
                    assert!(!(l.x.abs() < b.half.x - 1e-6 && l.y.abs() < b.half.y - 1e-6), "C2C triangle inside a box");
                }
            }
            Kind::O2O => {}
        }
    }
    if cfg.o2o != O2oMethod::WeightedDelaunay {
        for r in &rt.regions {
            for m in &r.members {
                assert!(
                    rt.of_kind(Kind::O2O)
                        .any(|t| t.region as usize == rt.regions.iter().position(|x| x == r).unwrap_or(0)
                            && t.v.iter().any(|v| matches!(v, Vertex::Centroid(o) | Vertex::Corner(o, _) if o == m))),
                    "{}: object {m} of region {:?} has no O2O triangle",
                    scene.id,
                    r.members
                );
            }
        }
    }
    let in_regions: usize = rt.regions.iter().map(|r| r.members.len()).sum();
    assert_eq!(in_regions + rt.noise.len(), scene.objects.len());
}

#[test]
fn square_of_four_equal_objects() {
    let s = room(
        (0..4)
            .map(|i| {
                obj("stool", if i % 3 == 0 { -0.8 } else { 0.8 }, if i < 2 { -0.8 } else { 0.8 }, 0.2, 0.2, 0.2, 0.0)
            })
            .collect(),
        3.0,
    );
    let cfg = TripletConfig::default();
    let rt = extract(&s, &cfg);
    check(&s, &rt, &cfg);
    assert_eq!(rt.regions.len(), 1);
    assert_eq!(rt.regions[0].members, vec![0, 1, 2, 3]);
    assert_eq!(rt.regions[0].dominant, 0);
    // The dominant sits on a corner of the region rectangle: two of four O2R
    // triangles are degenerate and dropped.
    assert_eq!(rt.count(Kind::O2R), 2);
    assert_eq!(rt.counters.o2r_dropped, 2);
    assert_eq!(rt.count(Kind::O2O), 2);
    let layout = Layout::from_scene(&s);
    let area: f64 = rt.of_kind(Kind::O2O).map(|t| triangle_area(&layout.triangle(t, &rt.regions))).sum();
    assert!((area - 2.56).abs() < 1e-5);
    assert!(rt.count(Kind::C2C) > 0);
}

#[test]
fn bed_with_two_nightstands() {
    let s = room(
        vec![
            obj("double_bed", 0.0, -1.0, 0.9, 0.5, 1.05, 0.0),
            obj("nightstand", -1.25, -1.8, 0.25, 0.3, 0.2, 0.0),
            obj("nightstand", 1.25, -1.8, 0.25, 0.3, 0.2, 0.0),
        ],
        3.0,
    );
    let cfg = TripletConfig::default();
    let rt = extract(&s, &cfg);
    check(&s, &rt, &cfg);
    assert_eq!(rt.regions.len(), 1);
    assert_eq!(rt.regions[0].dominant, 0);
    let o2o: Vec<_> = rt.of_kind(Kind::O2O).collect();
    assert_eq!(o2o.len(), 1);
    let mut v = o2o[0].v.to_vec();
    v.sort();
    assert_eq!(v, vec![Vertex::Centroid(0), Vertex::Centroid(1), Vertex::Centroid(2)]);
    // The region spans x in [-1.25, 1.25], z in [-1.8, -1.0]; the bed is on its top
    // edge, so one O2R triangle is degenerate; the others are kept (angles < 160°).
    assert_eq!(rt.count(Kind::O2R), 3);
    // C2C between the bed and each nightstand, from corners of two objects.
    assert!(rt.count(Kind::C2C) >= 4);
    // Same triplets in every O2O variant but 2NN (three points: one triangle).
    for m in [O2oMethod::TwoNearest, O2oMethod::Delaunay, O2oMethod::WeightedDelaunay] {
        let c = TripletConfig { o2o: m, ..cfg.clone() };
        assert_eq!(extract(&s, &c).count(Kind::O2O), 1, "{m:?}");
    }
}

#[test]
fn two_objects_get_an_equilateral_virtual_node() {
    let s = room(
        vec![obj("desk", 0.0, 0.0, 0.6, 0.4, 0.3, 0.0), obj("chair", 0.0, 0.8, 0.25, 0.4, 0.25, std::f32::consts::PI)],
        3.0,
    );
    let cfg = TripletConfig::default();
    let rt = extract(&s, &cfg);
    check(&s, &rt, &cfg);
    let o2o: Vec<_> = rt.of_kind(Kind::O2O).collect();
    assert_eq!(o2o.len(), 1);
    let tri = Layout::from_scene(&s).triangle(o2o[0], &rt.regions);
    let sides: Vec<f64> = (0..3).map(|k| (tri[k] - tri[(k + 1) % 3]).length()).collect();
    assert!(sides.iter().all(|l| (l - 0.8).abs() < 1e-6), "{sides:?}");
    // The region's centroids are vertically aligned: padded along x.
    assert!(rt.regions[0].pad[0] > 0.0 && rt.regions[0].pad[1] == 0.0);
    assert_eq!(rt.count(Kind::C2C), 0);
}

#[test]
fn collinear_coincident_and_lonely_objects() {
    // Three chairs in a row: a chain of two virtual triangles.
    let s = room((0..3).map(|i| obj("chair", -1.0 + i as f32, 0.0, 0.25, 0.4, 0.25, 0.0)).collect(), 3.0);
    let cfg = TripletConfig::default();
    let rt = extract(&s, &cfg);
    check(&s, &rt, &cfg);
    assert_eq!(rt.count(Kind::O2O), 2);
    assert!(rt.counters.padded_regions == 1);
    // A lamp hung exactly above a bed: linked to the bed's back edge.
    let mut lamp = obj("pendant_lamp", 0.5, -0.5, 0.3, 0.3, 0.3, 0.0);
    lamp.position[1] = 2.4;
    let s = room(vec![obj("double_bed", 0.5, -0.5, 0.9, 0.5, 1.05, 0.3), lamp], 3.0);
    let rt = extract(&s, &cfg);
    check(&s, &rt, &cfg);
    assert_eq!(rt.count(Kind::O2O), 1);
    assert_eq!(rt.counters.o2o.coincident, 1);
    // One object, or objects far apart: no region, no triplet, no panic.
    for s in [
        room(vec![obj("wardrobe", 0.0, 0.0, 1.0, 1.1, 0.3, 0.0)], 3.0),
        room(vec![obj("chair", -50.0, 0.0, 0.2, 0.4, 0.2, 0.0), obj("chair", 50.0, 0.0, 0.2, 0.4, 0.2, 0.0)], 60.0),
    ] {
        let rt = extract(&s, &cfg);
        assert!(rt.triplets.is_empty() && rt.regions.is_empty());
        assert_eq!(rt.noise.len(), s.objects.len());
    }
    // Tiny objects (1 cm) and an empty room.
    let s = room(
        (0..5).map(|i| obj("stool", 0.01 * i as f32, 0.013 * (i * i) as f32, 0.005, 0.005, 0.005, 0.0)).collect(),
        1.0,
    );
    check(&s, &extract(&s, &cfg), &cfg);
    assert!(extract(&room(vec![], 2.0), &cfg).triplets.is_empty());
}

#[test]
fn overlapping_and_touching_boxes() {
    let cfg = TripletConfig::default();
    let s = room(
        vec![
            obj("desk", 0.0, 0.0, 0.6, 0.4, 0.3, 0.0),
            obj("chair", 0.0, 0.3, 0.25, 0.4, 0.25, 0.0), // overlaps the desk
            obj("cabinet", 1.2, 0.0, 0.6, 0.4, 0.3, 0.0), // touches the desk
            obj("shelf", 0.6, 1.0, 0.3, 0.8, 0.2, 0.7),
        ],
        3.0,
    );
    let rt = extract(&s, &cfg);
    check(&s, &rt, &cfg);
    assert!(rt.counters.c2c_overlapping_triples >= 1);
}

#[test]
fn property_thousands_of_generated_rooms() {
    let table = hierrel_data_free_table();
    let cfg = TripletConfig::default();
    let mut rooms = 0;
    for s in &table {
        let rt = extract(s, &cfg);
        check(s, &rt, &cfg);
        assert_eq!(rt, extract(s, &cfg));
        rooms += 1;
        // Perturbed copies: duplicated positions (coincident), collinear rows.
        let mut d = s.clone();
        if d.objects.len() >= 3 {
            d.objects[1].position = d.objects[0].position;
            d.objects[2].position[0] = d.objects[0].position[0];
            check(&d, &extract(&d, &cfg), &cfg);
        }
    }
    for m in [O2oMethod::TwoNearest, O2oMethod::Delaunay, O2oMethod::WeightedDelaunay] {
        let c = TripletConfig { o2o: m, ..cfg.clone() };
        for s in table.iter().take(600) {
            check(s, &extract(s, &c), &c);
        }
    }
    assert!(rooms >= 3000);
}

/// Rooms for the property test: scenes written by the tests' own generator of
/// random furniture layouts (boxes of random size, position and yaw, some
/// overlapping, some touching), so this crate does not depend on hierrel-data.
fn hierrel_data_free_table() -> Vec<Scene> {
    let mut state: u64 = 0x1234_5678_9abc_def0;
    let mut rnd = move || {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state >> 11) as f64 / (1u64 << 53) as f64
    };
    (0..3200)
        .map(|i| {
            let n = 1 + (rnd() * 21.0) as usize;
            let half = 1.5 + rnd() * 4.5;
            let objects = (0..n)
                .map(|_| {
                    let yaw = if rnd() < 0.7 {
                        (rnd() * 4.0).floor() * std::f64::consts::FRAC_PI_2
                    } else {
                        rnd() * std::f64::consts::TAU
                    };
                    obj(
                        "stool",
                        ((rnd() * 2.0 - 1.0) * half * 0.8) as f32,
                        ((rnd() * 2.0 - 1.0) * half * 0.8) as f32,
                        (0.1 + rnd() * 0.9) as f32,
                        (0.1 + rnd() * 0.9) as f32,
                        (0.1 + rnd() * 0.9) as f32,
                        yaw as f32,
                    )
                })
                .collect();
            let mut s = room(objects, half);
            s.id = format!("random-{i}");
            s
        })
        .collect()
}
