//! The default data sets at the paper's sizes: every room passes the ATISS filters,
//! lies on its floor, keeps its door free and has no interpenetrating objects; the
//! 3D-FRONT importer reads them back exactly from the 3D-FRONT schema.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test and bench code: a failed step is the failure

#[path = "support/front_fixture.rs"]
mod front_fixture;

use hierrel_data::future::shipped_extent_table;
use hierrel_data::synth::{default_count, synthesize, SynthConfig};
use hierrel_scene::geometry::box_intersection_area;
use hierrel_scene::RoomType;

#[test]
fn default_sets_pass_the_filters() {
    let table = shipped_extent_table().expect("table");
    for room in RoomType::ALL {
        let set = synthesize(&SynthConfig { room, count: default_count(room), seed: 0, test_fraction: 0.2 }, &table)
            .expect("synth");
        assert_eq!(set.scenes.len(), default_count(room));
        let mut classes = std::collections::BTreeSet::new();
        for s in &set.scenes {
            s.validate().expect("valid");
            assert!((3..=room.max_objects()).contains(&s.objects.len()), "{}", s.id);
            assert!(s.collisions(1e-4).is_empty(), "{}: {:?}", s.id, s.collisions(1e-4));
            let door = s.doors[0].clearance_zone();
            for o in &s.objects {
                classes.insert(o.class.clone());
                if o.vertical_range().0 < 1.9 {
                    assert!(s.floor.inside_fraction(&o.footprint()) > 0.999, "{}: {}", s.id, o.class);
                    assert!(box_intersection_area(&door, &o.footprint()) < 1e-4, "{}: {} at the door", s.id, o.class);
                }
            }
        }
        // Every class of the room type occurs somewhere.
        let missing: Vec<_> = room.classes().iter().filter(|c| !classes.contains(**c)).collect();
        assert!(missing.is_empty(), "{room}: classes never generated: {missing:?}");
    }
}

#[test]
fn front_round_trip_at_real_size() {
    let table = shipped_extent_table().expect("table");
    let set = synthesize(&SynthConfig { room: RoomType::LivingRoom, count: 120, seed: 4, test_fraction: 0.2 }, &table)
        .expect("synth");
    let dir = std::env::temp_dir().join(format!("hierrel-front-rt-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    front_fixture::write_fixture(&set.scenes, &dir.join("scenes"), &dir.join("future"), [13.5, -7.25])
        .expect("fixture");
    let (back, report) =
        hierrel_data::front::import(&dir.join("scenes"), &dir.join("future"), RoomType::LivingRoom).expect("import");
    assert!(report.rejected.is_empty() && report.bad_files.is_empty(), "{report:?}");
    assert_eq!(back.scenes.len(), set.scenes.len());
    for (a, b) in back.scenes.iter().zip(&set.scenes) {
        assert_eq!(a.objects.len(), b.objects.len());
        for (x, y) in a.objects.iter().zip(&b.objects) {
            assert_eq!(x.class, y.class);
            for k in 0..3 {
                assert!(
                    (x.position[k] - y.position[k]).abs() < 1e-3,
                    "{} {}: {:?} vs {:?}",
                    b.id,
                    y.class,
                    x.position,
                    y.position
                );
                assert!((x.size[k] - y.size[k]).abs() < 1e-4);
            }
            assert!(hierrel_scene::geometry::wrap_angle((x.yaw - y.yaw) as f64).abs() < 1e-4);
        }
        assert!((a.floor.area() - b.floor.area()).abs() < 1e-3);
    }
    let _ = std::fs::remove_dir_all(&dir);
}
