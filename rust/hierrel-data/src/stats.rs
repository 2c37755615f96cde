//! Data-set statistics: class frequencies, objects per room, and the expected
//! pairwise distances of frequent class pairs in the form of the paper's Table 1.
//!
//! Normalisation (stated, since the paper does not spell it out): every centroid is
//! mapped per axis to [-1, 1] by the set's translation bounds (as the model sees it),
//! the distance is the 3-D Euclidean distance of those normalised centroids, and for
//! a class pair (a, b) every instance pair of one room counts (for a = b, each
//! unordered pair of distinct instances). A pair is frequent when it co-occurs in
//! more than `min_share` (the paper: 50 %) of the rooms. The expectation of a
//! Gaussian KDE equals the sample mean, so the expected distance is the mean.

use crate::dataset::Bounds;
use hierrel_scene::{RoomType, Scene};
use std::collections::{BTreeMap, BTreeSet};

/// The paper's Table 1 (real 3D-FRONT expectations), for side-by-side comparison.
pub fn paper_table1(room: RoomType) -> &'static [(&'static str, &'static str, f64)] {
    match room {
        RoomType::DiningRoom => &[
            ("cabinet", "dining_chair", 0.524),
            ("dining_chair", "dining_table", 0.176),
            ("corner_side_table", "dining_table", 0.745),
            ("coffee_table", "dining_table", 0.689),
            ("coffee_table", "corner_side_table", 0.397),
            ("console_table", "dining_chair", 0.475),
            ("dining_chair", "dining_chair", 0.244),
            ("dining_chair", "multi_seat_sofa", 0.734),
            ("armchair", "dining_chair", 0.832),
            ("coffee_table", "dining_chair", 0.720),
            ("dining_chair", "tv_stand", 0.779),
            ("coffee_table", "tv_stand", 0.371),
            ("dining_chair", "loveseat_sofa", 0.795),
            ("corner_side_table", "dining_chair", 0.774),
            ("bookshelf", "dining_chair", 0.541),
            ("dining_chair", "wine_cabinet", 0.459),
            ("dining_chair", "stool", 0.526),
        ],
        RoomType::Bedroom => &[
            ("double_bed", "wardrobe", 0.730),
            ("nightstand", "wardrobe", 0.882),
            ("double_bed", "nightstand", 0.571),
            ("nightstand", "nightstand", 0.907),
        ],
        RoomType::LivingRoom => &[
            ("coffee_table", "multi_seat_sofa", 0.256),
            ("corner_side_table", "multi_seat_sofa", 0.315),
            ("armchair", "coffee_table", 0.301),
            ("armchair", "corner_side_table", 0.418),
            ("coffee_table", "corner_side_table", 0.405),
            ("coffee_table", "dining_table", 0.689),
            ("dining_chair", "dining_table", 0.173),
            ("dining_chair", "dining_chair", 0.231),
            ("dining_chair", "loveseat_sofa", 0.784),
            ("coffee_table", "tv_stand", 0.366),
            ("corner_side_table", "tv_stand", 0.638),
            ("coffee_table", "dining_chair", 0.719),
            ("dining_table", "tv_stand", 0.723),
            ("corner_side_table", "dining_table", 0.735),
            ("dining_chair", "tv_stand", 0.757),
            ("corner_side_table", "dining_chair", 0.767),
            ("bookshelf", "dining_chair", 0.526),
            ("dining_chair", "multi_seat_sofa", 0.742),
            ("armchair", "dining_chair", 0.822),
            ("dining_chair", "wine_cabinet", 0.493),
            ("console_table", "dining_chair", 0.483),
            ("dining_chair", "stool", 0.571),
            ("cabinet", "dining_chair", 0.568),
            ("dining_chair", "lounge_chair", 0.797),
        ],
    }
}

fn ordered<'a>(a: &'a str, b: &'a str) -> (&'a str, &'a str) {
    if a <= b {
        (a, b)
    } else {
        (b, a)
    }
}

/// A class pair, names in order.
pub type ClassPair = (String, String);

/// Distances of every instance pair per class pair, over all rooms (normalised as
/// in the module docs, so unitless), and the number of rooms each pair co-occurs in.
pub fn pair_distances(scenes: &[Scene], b: &Bounds) -> (BTreeMap<ClassPair, Vec<f64>>, BTreeMap<ClassPair, usize>) {
    let mut dist: BTreeMap<(String, String), Vec<f64>> = BTreeMap::new();
    let mut rooms: BTreeMap<(String, String), usize> = BTreeMap::new();
    let norm = |p: [f32; 3]| -> [f64; 3] {
        let mut o = [0.0; 3];
        for k in 0..3 {
            let (lo, hi) = (b.translations[k] as f64, b.translations[k + 3] as f64);
            o[k] = if hi - lo <= 1e-9 { 0.0 } else { 2.0 * (p[k] as f64 - lo) / (hi - lo) - 1.0 };
        }
        o
    };
    for s in scenes {
        let pts: Vec<[f64; 3]> = s.objects.iter().map(|o| norm(o.position)).collect();
        let mut seen: BTreeSet<(String, String)> = BTreeSet::new();
        for i in 0..s.objects.len() {
            for j in i + 1..s.objects.len() {
                let (a, c) = ordered(&s.objects[i].class, &s.objects[j].class);
                let key = (a.to_string(), c.to_string());
                let d = (0..3).map(|k| (pts[i][k] - pts[j][k]).powi(2)).sum::<f64>().sqrt();
                dist.entry(key.clone()).or_default().push(d);
                seen.insert(key);
            }
        }
        for k in seen {
            *rooms.entry(k).or_default() += 1;
        }
    }
    (dist, rooms)
}

/// One row of the Table-1 comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct PairRow {
    /// The first class of the pair (the lesser name).
    pub a: String,
    /// The second class of the pair (equal to `a` for instance pairs of one class).
    pub b: String,
    /// Share of rooms holding both classes.
    pub share: f64,
    /// Expected (mean) normalised distance of the pair in these rooms.
    pub ours: f64,
    /// The paper's Table-1 value for the pair (`None`: not in its table).
    pub paper: Option<f64>,
}

/// The frequent pairs of `scenes` with their expected distances, and every pair of
/// the paper's table for the room type whether frequent here or not.
pub fn table1(scenes: &[Scene], b: &Bounds, room: RoomType, min_share: f64) -> Vec<PairRow> {
    let (dist, rooms) = pair_distances(scenes, b);
    let n = scenes.len().max(1) as f64;
    let paper: BTreeMap<(String, String), f64> = paper_table1(room)
        .iter()
        .map(|(a, c, v)| {
            let (a, c) = ordered(a, c);
            ((a.to_string(), c.to_string()), *v)
        })
        .collect();
    let mut rows = Vec::new();
    for (key, d) in &dist {
        let share = rooms.get(key).copied().unwrap_or(0) as f64 / n;
        if share > min_share || paper.contains_key(key) {
            rows.push(PairRow {
                a: key.0.clone(),
                b: key.1.clone(),
                share,
                ours: d.iter().sum::<f64>() / d.len() as f64,
                paper: paper.get(key).copied(),
            });
        }
    }
    rows.sort_by(|x, y| y.share.total_cmp(&x.share));
    rows
}

/// Human-readable statistics report (markdown).
pub fn report(scenes: &[Scene], room: RoomType) -> String {
    use std::fmt::Write;
    let mut out = String::new();
    let n = scenes.len();
    let _ = writeln!(out, "# {room}: {n} rooms\n");
    let mut counts: BTreeMap<&str, usize> = room.classes().iter().map(|c| (*c, 0)).collect();
    let mut per_room: BTreeMap<usize, usize> = BTreeMap::new();
    for s in scenes {
        for o in &s.objects {
            *counts.entry(o.class.as_str()).or_default() += 1;
        }
        *per_room.entry(s.objects.len()).or_default() += 1;
    }
    let total: usize = counts.values().sum();
    let _ = writeln!(out, "## Class frequencies\n\n| class | objects | share | per room |\n|---|---:|---:|---:|");
    let mut cs: Vec<_> = counts.iter().collect();
    cs.sort_by(|a, b| b.1.cmp(a.1).then(a.0.cmp(b.0)));
    for (c, k) in cs {
        let _ = writeln!(
            out,
            "| {c} | {k} | {:.3} | {:.2} |",
            *k as f64 / total.max(1) as f64,
            *k as f64 / n.max(1) as f64
        );
    }
    let mean = total as f64 / n.max(1) as f64;
    let _ = writeln!(out, "\n## Objects per room (mean {mean:.2})\n\n| objects | rooms |\n|---:|---:|");
    for (k, v) in &per_room {
        let _ = writeln!(out, "| {k} | {v} |");
    }
    if let Some(b) = Bounds::min_max(scenes, false) {
        let _ = writeln!(
            out,
            "\n## Expected pairwise distances (Table 1 form)\n\nCentroids normalised per axis to [-1, 1] by this set's translation bounds \
             (x {:.2}..{:.2} m, y {:.2}..{:.2} m, z {:.2}..{:.2} m); 3-D distance; every instance pair of a room; \
             pairs co-occurring in > 50 % of rooms, plus every pair of the paper's table.\n",
            b.translations[0], b.translations[3], b.translations[1], b.translations[4], b.translations[2], b.translations[5]
        );
        let _ = writeln!(out, "| pair | rooms with both | ours | paper (3D-FRONT) |\n|---|---:|---:|---:|");
        let rows = table1(scenes, &b, room, 0.5);
        for r in &rows {
            let paper = r.paper.map(|p| format!("{p:.3}")).unwrap_or_else(|| "–".into());
            let _ = writeln!(out, "| {} - {} | {:.0} % | {:.3} | {} |", r.a, r.b, r.share * 100.0, r.ours, paper);
        }
        let missing: Vec<String> = paper_table1(room)
            .iter()
            .filter(|(a, c, _)| {
                let (a, c) = ordered(a, c);
                !rows.iter().any(|r| r.a == a && r.b == c)
            })
            .map(|(a, c, _)| format!("{a} - {c}"))
            .collect();
        if !missing.is_empty() {
            let _ = writeln!(out, "\nPairs of the paper's table that never co-occur here: {}", missing.join(", "));
        }
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use hierrel_scene::{FeatureSource, FloorPlan, SceneObject};

    fn obj(class: &str, x: f32, z: f32) -> SceneObject {
        SceneObject {
            class: class.into(),
            size: [0.3; 3],
            position: [x, 0.3, z],
            yaw: 0.0,
            feature: [0.0; 32],
            model_id: None,
        }
    }

    #[test]
    fn known_distances() {
        let floor = FloorPlan::from_polygon(&[
            glam::DVec2::new(-2.0, -2.0),
            glam::DVec2::new(2.0, -2.0),
            glam::DVec2::new(2.0, 2.0),
            glam::DVec2::new(-2.0, 2.0),
        ]);
        let s = Scene {
            id: "r".into(),
            room_type: RoomType::Bedroom,
            floor,
            doors: vec![],
            ceiling_height: hierrel_scene::DEFAULT_CEILING_M,
            objects: vec![
                obj("double_bed", 0.0, -1.0),
                obj("nightstand", -1.0, -1.0),
                obj("nightstand", 1.0, -1.0),
                obj("wardrobe", 0.0, 1.0),
            ],
            feature_source: FeatureSource::Zero,
            split: None,
        };
        let b = Bounds::min_max([&s], false).expect("bounds");
        // x spans [-1, 1] m → unit scale; z spans [-1, 1] m → unit scale; y constant.
        let (d, rooms) = pair_distances(std::slice::from_ref(&s), &b);
        let nn = &d[&("nightstand".to_string(), "nightstand".to_string())];
        assert_eq!(nn.len(), 1);
        assert!((nn[0] - 2.0).abs() < 1e-9);
        let bn = &d[&("double_bed".to_string(), "nightstand".to_string())];
        assert_eq!(bn.len(), 2);
        assert!(bn.iter().all(|v| (v - 1.0).abs() < 1e-9));
        assert_eq!(rooms[&("double_bed".to_string(), "wardrobe".to_string())], 1);
        let rows = table1(std::slice::from_ref(&s), &b, RoomType::Bedroom, 0.5);
        let r = rows.iter().find(|r| r.a == "double_bed" && r.b == "nightstand").expect("row");
        assert_eq!(r.paper, Some(0.571));
        assert!(report(std::slice::from_ref(&s), RoomType::Bedroom).contains("| nightstand | 2 |"));
    }
}
