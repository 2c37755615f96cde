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
                        .flat_map(|v| match v {
                            Vertex::Corner(o, _) => vec![*o],
                            Vertex::Crossing { a, b } => vec![a[0].0, a[1].0, b[0].0, b[1].0],
                            _ => panic!("C2C vertex {v:?}"),
                        })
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

/// A small deterministic generator for the C2C coverage test (SplitMix64).
struct Mix(u64);
impl Mix {
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.unit()
    }
}

fn in_triangle(p: DVec2, t: &[DVec2; 3]) -> bool {
    let d = [0, 1, 2].map(|i| hierrel_scene::geometry::cross(t[i], t[(i + 1) % 3], p));
    d.iter().all(|&v| v > 0.0) || d.iter().all(|&v| v < 0.0)
}

/// Issue 17 item 13: on random triples of boxes (free and axis-aligned, some
/// nearly touching), the C2C triangles tile the outer hull minus the boxes minus the
/// inner-ring polygon (even-odd) exactly: every sample point of that region lies in
/// one triangle, every other point in none. Points within 0.1 mm of a ring or box
/// edge are skipped, where the two sides meet.
#[test]
fn c2c_tiles_the_region_between_the_rings() {
    use hierrel_scene::geometry::{convex_hull, point_in_polygon, point_segment_distance};
    let mut rng = Mix(17);
    let (mut triples, mut crossings, mut points_in, mut refused) = (0, 0, 0, 0);
    while triples < 1000 {
        let aligned = triples % 2 == 0;
        let objs: Vec<SceneObject> = (0..3)
            .map(|_| {
                let snap = |v: f64| if aligned { (v * 20.0).round() / 20.0 } else { v };
                let yaw = if aligned {
                    (rng.range(0.0, 4.0).floor()) * std::f64::consts::FRAC_PI_2
                } else {
                    rng.range(-3.1, 3.1)
                };
                obj(
                    "box",
                    snap(rng.range(-1.5, 1.5)) as f32,
                    snap(rng.range(-1.5, 1.5)) as f32,
                    snap(rng.range(0.1, 0.9)) as f32,
                    0.4,
                    snap(rng.range(0.1, 0.9)) as f32,
                    yaw as f32,
                )
            })
            .collect();
        let boxes: Vec<_> = objs.iter().map(|o| o.footprint()).collect();
        let layout = Layout::from_objects(&objs);
        let Some(c2c) = c2c::triple_c2c([0, 1, 2], &boxes, &layout, 0) else { continue };
        triples += 1;
        crossings += c2c.crossings;
        refused += c2c.refused_constraints;
        // The region, from the definition.
        // On the 1 µm grid the tessellation is decided on (boxes that touch, touch).
        let grid = |p: DVec2| (p * 1e6).round() / 1e6;
        let corners: Vec<DVec2> = layout.corners.iter().flatten().map(|p| grid(*p)).collect();
        let hull = convex_hull(&corners);
        let centre = grid((boxes[0].center + boxes[1].center + boxes[2].center) / 3.0);
        let mut ring: Vec<DVec2> = corners.iter().copied().filter(|c| !hull.contains(c)).collect();
        ring.sort_by(|x, y| (*x - centre).y.atan2((*x - centre).x).total_cmp(&(*y - centre).y.atan2((*y - centre).x)));
        let mut edges: Vec<[DVec2; 2]> = Vec::new();
        for poly in [&hull, &ring] {
            for i in 0..poly.len() {
                edges.push([poly[i], poly[(i + 1) % poly.len()]]);
            }
        }
        for c in &layout.corners {
            for k in 0..4 {
                edges.push([c[k], c[(k + 1) % 4]]);
            }
        }
        let tris: Vec<[DVec2; 3]> = c2c.triplets.iter().map(|t| layout.triangle(t, &[])).collect();
        let (lo, hi) = hierrel_scene::geometry::bounds(&hull);
        let n = 48;
        for i in 0..n {
            for j in 0..n {
                let p = DVec2::new(
                    lo.x + (hi.x - lo.x) * (i as f64 + 0.37) / n as f64,
                    lo.y + (hi.y - lo.y) * (j as f64 + 0.61) / n as f64,
                );
                if edges.iter().any(|e| point_segment_distance(p, e[0], e[1]) < 1e-4) {
                    continue;
                }
                let inside_box = boxes.iter().any(|b| {
                    let l = b.to_local(p);
                    l.x.abs() < b.half.x && l.y.abs() < b.half.y
                });
                let region =
                    point_in_polygon(p, &hull) && !inside_box && !(ring.len() >= 3 && point_in_polygon(p, &ring));
                let covered = tris.iter().filter(|t| in_triangle(p, t)).count();
                assert_eq!(covered, region as usize, "triple {triples} ({objs:?}): point {p} covered {covered} times");
                points_in += region as usize;
            }
        }
    }
    assert!(crossings > 100, "the random triples must exercise crossing vertices ({crossings})");
    assert!(points_in > 10_000);
    assert_eq!(refused, 0);
}
