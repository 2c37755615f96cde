//! The procedural room generator that stands in for 3D-FRONT.
//!
//! Deterministic by seed: room `i` of a set draws from its own ChaCha8 stream seeded
//! by `(seed, i)`, so a room does not change when the count does. Floor plans are
//! rectangles or L-shapes within the ATISS limits with one door whose clearance is
//! kept free. Furniture sizes are drawn from real 3D-FUTURE model extents
//! ([`crate::future::shipped_extent_table`]) and placed by functional groups: the bed
//! against a wall with nightstands flanking it, wardrobes against walls with their
//! doors' swing kept free, desk and chair, dressing table and chair, a sofa facing a
//! TV stand across a coffee table with armchairs and side tables around it, a dining
//! table with chairs evenly around it, sideboards against walls, lamps hung above
//! their group. No two floor objects interpenetrate and every footprint lies on the
//! floor.

use crate::future::ExtentTable;
use glam::DVec2;
use hierrel_scene::geometry::OrientedBox;
use hierrel_scene::{Door, FeatureSource, FloorPlan, RoomType, Scene, SceneObject, SceneSet};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{FRAC_PI_2, PI};

/// Distance kept between a wall and the back of an object placed against it.
const WALL_GAP: f64 = 0.02;
/// Lamps whose bottom is above this height do not block the floor or the door.
const HIGH: f64 = 1.9;

/// Parameters of a synthetic data set.
#[derive(Debug, Clone)]
pub struct SynthConfig {
    pub room: RoomType,
    pub count: usize,
    pub seed: u64,
    /// Share of rooms in the test split (the paper: 0.2).
    pub test_fraction: f64,
}

/// Most rooms one call generates (~250× the paper's largest set; a few GB of JSON).
pub const MAX_COUNT: usize = 1_000_000;

/// The paper's data-set size for a room type (3D-FRONT after the ATISS filters).
pub fn default_count(room: RoomType) -> usize {
    match room {
        RoomType::Bedroom => 4041,
        RoomType::LivingRoom => 813,
        RoomType::DiningRoom => 900,
    }
}

fn room_rng(seed: u64, index: u64) -> ChaCha8Rng {
    // SplitMix64 of the index, so neighbouring rooms get unrelated streams.
    let mut z = index.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    ChaCha8Rng::seed_from_u64(seed ^ z ^ (z >> 31))
}

/// Shape variants per class (model id, 32-d feature), e.g. the procedural mesh
/// library's: each generated object is built as one of its class's variants.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ShapeVariants {
    pub source: FeatureSource,
    pub by_class: std::collections::BTreeMap<String, Vec<(String, [f32; 32])>>,
}

/// Where [`procedural_variants`] is kept.
pub const PROCEDURAL_VARIANTS_FILE: &str = "assets/data/procedural_variants.json";

/// The procedural mesh library's shape variants (model id and occupancy feature of
/// every variant mesh), as `hierrel-mesh` computes them from its meshes. The table is
/// shipped so that the stages which only need the variants (the generator, training,
/// retrieval by class) do not depend on the mesh crate; a test there checks that it
/// is exactly what the meshes give (`HIERREL_BLESS=1` re-records it).
pub fn procedural_variants() -> &'static ShapeVariants {
    static TABLE: std::sync::OnceLock<ShapeVariants> = std::sync::OnceLock::new();
    TABLE.get_or_init(|| {
        // The table is written by a test from the meshes and parsed by another on every
        // build, so a broken file cannot ship.
        #[allow(clippy::expect_used)]
        serde_json::from_str(include_str!("../../../assets/data/procedural_variants.json"))
            .expect("assets/data/procedural_variants.json parses (checked by hierrel-mesh's tests)")
    })
}

/// Generates a whole set with zero features (see [`synthesize_with`]).
pub fn synthesize(cfg: &SynthConfig, table: &ExtentTable) -> Result<SceneSet, String> {
    synthesize_with(cfg, table, None)
}

/// Generates a whole set: `count` rooms, the last `test_fraction` of a seeded
/// shuffle marked as test, the rest as train. With `variants`, every object is
/// built as a variant of its class drawn from the room's stream — its `model_id`
/// and `feature` are the variant's — and the set records the variants' source;
/// without, features are zero (`FeatureSource::Zero`).
pub fn synthesize_with(
    cfg: &SynthConfig,
    table: &ExtentTable,
    variants: Option<&ShapeVariants>,
) -> Result<SceneSet, String> {
    if !(1..=MAX_COUNT).contains(&cfg.count) {
        return Err(format!("count: expected 1 to {MAX_COUNT} rooms, found {}", cfg.count));
    }
    let sizes = SizeSampler::new(table, cfg.room)?;
    if let Some(v) = variants {
        for c in cfg.room.classes() {
            if v.by_class.get(*c).is_none_or(|m| m.is_empty()) {
                return Err(format!("shape variants {:?} have no model of {} class '{c}'", v.source, cfg.room));
            }
        }
    }
    let mut scenes: Vec<Scene> =
        (0..cfg.count).map(|i| generate_room(cfg.room, cfg.seed, i as u64, &sizes, variants)).collect();
    crate::dataset::assign_splits(&mut scenes, cfg.test_fraction, cfg.seed);
    Ok(SceneSet {
        room_type: cfg.room,
        feature_source: variants.map(|v| v.source.clone()).unwrap_or_default(),
        provenance: format!("hierrel synth {} count={} seed={}", cfg.room, cfg.count, cfg.seed),
        scenes,
    })
}

/// Draws real furniture sizes (full extents, metres) per class.
pub struct SizeSampler<'a> {
    table: &'a std::collections::BTreeMap<String, Vec<[f32; 3]>>,
}

impl<'a> SizeSampler<'a> {
    pub fn new(table: &'a ExtentTable, room: RoomType) -> Result<Self, String> {
        let t = table
            .rooms
            .get(room.name())
            .ok_or_else(|| format!("size table '{}' has no room type {}", table.source, room))?;
        for c in room.classes() {
            if t.get(*c).is_none_or(|v| v.is_empty()) {
                return Err(format!("size table '{}' has no sizes for {room} class '{c}'", table.source));
            }
        }
        Ok(Self { table: t })
    }

    /// A real model's extents for `class`, jittered by up to ±4 %.
    fn sample(&self, class: &str, rng: &mut ChaCha8Rng) -> [f64; 3] {
        let v = &self.table[class];
        let e = v[rng.gen_range(0..v.len())];
        let j = 1.0 + rng.gen_range(-0.04..0.04);
        [e[0] as f64 * j, e[1] as f64 * j, e[2] as f64 * j]
    }

    /// Like [`Self::sample`] but only among models whose footprint fits `max_w` (x)
    /// by `max_d` (z); falls back to the smallest model of the class.
    fn sample_fitting(&self, class: &str, max_w: f64, max_d: f64, rng: &mut ChaCha8Rng) -> [f64; 3] {
        for _ in 0..12 {
            let e = self.sample(class, rng);
            if e[0] <= max_w && e[2] <= max_d {
                return e;
            }
        }
        let v = &self.table[class];
        let e = v.iter().min_by(|a, b| (a[0] * a[2]).total_cmp(&(b[0] * b[2]))).copied().unwrap_or([0.5; 3]);
        [e[0] as f64, e[1] as f64, e[2] as f64]
    }
}

/// A wall segment with its inward unit normal.
#[derive(Debug, Clone, Copy)]
struct Wall {
    a: DVec2,
    b: DVec2,
    inward: DVec2,
}

impl Wall {
    fn len(&self) -> f64 {
        (self.b - self.a).length()
    }
    fn dir(&self) -> DVec2 {
        (self.b - self.a) / self.len()
    }
    fn yaw_facing_in(&self) -> f64 {
        self.inward.x.atan2(self.inward.y)
    }
}

/// An axis-aligned part of the room a group must stay in.
#[derive(Debug, Clone, Copy)]
struct Zone {
    lo: DVec2,
    hi: DVec2,
}

impl Zone {
    fn contains(&self, b: &OrientedBox) -> bool {
        let (lo, hi) = b.aabb();
        lo.x >= self.lo.x - 1e-9 && lo.y >= self.lo.y - 1e-9 && hi.x <= self.hi.x + 1e-9 && hi.y <= self.hi.y + 1e-9
    }
    fn center(&self) -> DVec2 {
        (self.lo + self.hi) * 0.5
    }
    fn size(&self) -> DVec2 {
        self.hi - self.lo
    }
}

/// A room being furnished.
struct Room<'s> {
    kind: RoomType,
    floor: FloorPlan,
    walls: Vec<Wall>,
    height: f64,
    door: Door,
    /// Areas floor objects must keep free (door swing, wardrobe fronts...).
    reserved: Vec<OrientedBox>,
    objects: Vec<SceneObject>,
    sizes: &'s SizeSampler<'s>,
}

/// One object proposed for placement.
#[derive(Debug, Clone)]
struct Item {
    class: &'static str,
    /// Full extents.
    ext: [f64; 3],
    center: DVec2,
    yaw: f64,
    /// Height of the box's bottom.
    base: f64,
}

impl Item {
    fn on_floor(class: &'static str, ext: [f64; 3], center: DVec2, yaw: f64) -> Self {
        Self { class, ext, center, yaw, base: 0.0 }
    }
    fn footprint(&self) -> OrientedBox {
        OrientedBox::new(self.center, DVec2::new(self.ext[0] * 0.5, self.ext[2] * 0.5), self.yaw)
    }
    fn to_object(&self) -> SceneObject {
        SceneObject {
            class: self.class.to_string(),
            size: [(self.ext[0] * 0.5) as f32, (self.ext[1] * 0.5) as f32, (self.ext[2] * 0.5) as f32],
            position: [self.center.x as f32, (self.base + self.ext[1] * 0.5) as f32, self.center.y as f32],
            yaw: hierrel_scene::geometry::wrap_angle(self.yaw) as f32,
            feature: [0.0; 32],
            model_id: None,
        }
    }
}

impl<'s> Room<'s> {
    fn max_objects(&self) -> usize {
        self.kind.max_objects()
    }

    fn full(&self, extra: usize) -> bool {
        self.objects.len() + extra > self.max_objects()
    }

    /// True when `items` can all be added: on the floor, inside `zone`, clear of
    /// reserved areas and of every placed object and of each other.
    fn fits(&self, items: &[Item], zone: Option<&Zone>) -> bool {
        if self.full(items.len()) {
            return false;
        }
        let objs: Vec<SceneObject> = items.iter().map(Item::to_object).collect();
        for (k, (it, o)) in items.iter().zip(&objs).enumerate() {
            let fp = it.footprint();
            let high = it.base >= HIGH;
            if !high {
                if self.floor.inside_fraction(&fp) < 0.9999 {
                    return false;
                }
                if zone.is_some_and(|z| !z.contains(&fp)) {
                    return false;
                }
                if self.reserved.iter().any(|r| hierrel_scene::geometry::box_intersection_area(r, &fp) > 1e-6) {
                    return false;
                }
            } else if !self.floor.contains(fp.center) {
                return false;
            }
            if it.base + it.ext[1] > self.height + 1e-6 {
                return false;
            }
            if self.objects.iter().chain(&objs[..k]).any(|p| p.collides(o, 1e-6)) {
                return false;
            }
        }
        true
    }

    fn commit(&mut self, items: &[Item]) {
        self.objects.extend(items.iter().map(Item::to_object));
    }

    /// Tries `fits` then commits; returns whether the items were added.
    fn add(&mut self, items: &[Item], zone: Option<&Zone>) -> bool {
        if self.fits(items, zone) {
            self.commit(items);
            true
        } else {
            false
        }
    }

    /// Walls in random order, weighted towards longer ones, optionally only walls at
    /// least `min_len` long.
    fn walls_shuffled(&self, rng: &mut ChaCha8Rng, min_len: f64) -> Vec<Wall> {
        let mut w: Vec<(f64, Wall)> = self
            .walls
            .iter()
            .filter(|w| w.len() >= min_len)
            .map(|w| (rng.gen::<f64>().powf(1.0 / w.len()), *w))
            .collect();
        w.sort_by(|a, b| b.0.total_cmp(&a.0));
        w.into_iter().map(|(_, w)| w).collect()
    }

    /// An item with its back against `wall` at arc position `t` (metres from `a`).
    fn against(&self, class: &'static str, ext: [f64; 3], wall: &Wall, t: f64) -> Item {
        let c = wall.a + wall.dir() * t + wall.inward * (ext[2] * 0.5 + WALL_GAP);
        Item::on_floor(class, ext, c, wall.yaw_facing_in())
    }

    /// Places one object against some wall; `front_clear` keeps that depth free in
    /// front of it (reserved). Returns the placed item.
    fn add_against_wall(
        &mut self,
        class: &'static str,
        ext: [f64; 3],
        front_clear: f64,
        zone: Option<&Zone>,
        rng: &mut ChaCha8Rng,
    ) -> Option<Item> {
        for wall in self.walls_shuffled(rng, ext[0] + 0.1) {
            for _ in 0..6 {
                let t = rng.gen_range(ext[0] * 0.5 + 0.03..=wall.len() - ext[0] * 0.5 - 0.03);
                let it = self.against(class, ext, &wall, t);
                let clear = front_zone(&it, front_clear);
                if clear.as_ref().is_some_and(|c| self.floor.inside_fraction(c) < 0.999) {
                    continue;
                }
                if self.add(std::slice::from_ref(&it), zone) {
                    if let Some(c) = clear {
                        self.reserved.push(c);
                    }
                    return Some(it);
                }
            }
        }
        None
    }

    /// Hangs a lamp of `class` from the ceiling above `at`.
    fn hang_lamp(&mut self, class: &'static str, at: DVec2, rng: &mut ChaCha8Rng) -> bool {
        let max_drop = self.height - 2.0;
        for _ in 0..6 {
            let mut ext = self.sizes.sample(class, rng);
            if ext[1] > max_drop {
                let s = max_drop / ext[1];
                ext[1] *= s;
            }
            let it = Item { class, ext, center: at, yaw: 0.0, base: self.height - ext[1] };
            if self.add(&[it], None) {
                return true;
            }
        }
        false
    }
}

/// The free area in front of an item, `depth` deep.
fn front_zone(it: &Item, depth: f64) -> Option<OrientedBox> {
    (depth > 0.0).then(|| {
        let fp = it.footprint();
        OrientedBox::new(
            fp.center + fp.axis_z() * (fp.half.y + depth * 0.5),
            DVec2::new(fp.half.x, depth * 0.5),
            fp.yaw,
        )
    })
}

/// A floor plan: a rectangle or an L-shape centred on its bounding box.
fn make_floor(kind: RoomType, rng: &mut ChaCha8Rng) -> (Vec<DVec2>, f64, f64) {
    let (w, d) = match kind {
        RoomType::Bedroom => (rng.gen_range(3.0..5.9), rng.gen_range(2.9..5.6)),
        RoomType::LivingRoom => (rng.gen_range(4.2..10.5), rng.gen_range(3.6..8.0)),
        RoomType::DiningRoom => (rng.gen_range(3.4..9.0), rng.gen_range(3.0..7.2)),
    };
    let (hw, hd) = (w * 0.5, d * 0.5);
    let rect = vec![DVec2::new(-hw, -hd), DVec2::new(hw, -hd), DVec2::new(hw, hd), DVec2::new(-hw, hd)];
    let l_prob = if kind == RoomType::Bedroom { 0.2 } else { 0.3 };
    if rng.gen_bool(l_prob) {
        // Remove a corner notch; rotate the vertex list so the notch is at a random corner.
        let nw = w * rng.gen_range(0.25..0.42);
        let nd = d * rng.gen_range(0.25..0.42);
        let corner = rng.gen_range(0..4);
        let sx = if corner == 1 || corner == 2 { 1.0 } else { -1.0 };
        let sz = if corner >= 2 { 1.0 } else { -1.0 };
        let c = DVec2::new(sx * hw, sz * hd);
        let mut poly = Vec::new();
        for (i, p) in rect.iter().enumerate() {
            if i == corner {
                // Replace the corner by three vertices, keeping counter-clockwise order.
                let prev = rect[(i + 3) % 4];
                let to_prev = (prev - c).normalize();
                let next = rect[(i + 1) % 4];
                let to_next = (next - c).normalize();
                let len_prev = if to_prev.x.abs() > 0.5 { nw } else { nd };
                let len_next = if to_next.x.abs() > 0.5 { nw } else { nd };
                poly.push(c + to_prev * len_prev);
                poly.push(c + to_prev * len_prev + to_next * len_next);
                poly.push(c + to_next * len_next);
            } else {
                poly.push(*p);
            }
        }
        (poly, w, d)
    } else {
        (rect, w, d)
    }
}

fn walls_of(poly: &[DVec2]) -> Vec<Wall> {
    let ccw = hierrel_scene::geometry::signed_area(poly) > 0.0;
    (0..poly.len())
        .map(|i| {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            let d = (b - a).normalize();
            // For a counter-clockwise polygon the interior is on the left.
            let inward = if ccw { DVec2::new(-d.y, d.x) } else { DVec2::new(d.y, -d.x) };
            Wall { a, b, inward }
        })
        .collect()
}

/// Generates room `index` of a set with `seed`. Rooms that would fail the ATISS
/// filters — fewer than three objects, or a bedroom whose bed did not fit (rare,
/// tiny rooms) — are drawn again from the same stream.
pub fn generate_room(
    kind: RoomType,
    seed: u64,
    index: u64,
    sizes: &SizeSampler,
    variants: Option<&ShapeVariants>,
) -> Scene {
    let mut rng = room_rng(seed, index);
    let prefix = match kind {
        RoomType::Bedroom => "Bedroom",
        RoomType::LivingRoom => "LivingRoom",
        RoomType::DiningRoom => "DiningRoom",
    };
    loop {
        let room = furnish(kind, &mut rng, sizes);
        let has_bed = room.objects.iter().any(|o| matches!(o.class.as_str(), "double_bed" | "single_bed" | "kids_bed"));
        if room.objects.len() >= 3 && (kind != RoomType::Bedroom || has_bed) {
            let mut objects = room.objects;
            if let Some(v) = variants {
                for o in &mut objects {
                    if let Some(models) = v.by_class.get(&o.class).filter(|m| !m.is_empty()) {
                        let (id, f) = &models[rng.gen_range(0..models.len())];
                        o.model_id = Some(id.clone());
                        o.feature = *f;
                    }
                }
            }
            return Scene {
                id: format!("{prefix}-synth-{seed}-{index:05}"),
                room_type: kind,
                floor: room.floor,
                doors: vec![room.door],
                ceiling_height: room.height as f32,
                objects,
                feature_source: variants.map(|v| v.source.clone()).unwrap_or_default(),
                split: None,
            };
        }
    }
}

fn furnish<'s>(kind: RoomType, rng: &mut ChaCha8Rng, sizes: &'s SizeSampler<'s>) -> Room<'s> {
    let (poly, w, d) = make_floor(kind, rng);
    let walls = walls_of(&poly);
    let height = rng.gen_range(2.6..3.0);
    // The door: on a wall long enough, away from the corners.
    let door_w = rng.gen_range(0.8..0.95);
    let candidates: Vec<&Wall> = walls.iter().filter(|w| w.len() >= door_w + 0.5).collect();
    let wall = candidates[rng.gen_range(0..candidates.len())];
    let t = rng.gen_range(door_w * 0.5 + 0.2..=wall.len() - door_w * 0.5 - 0.2);
    let c = wall.a + wall.dir() * t;
    let door = Door {
        center: [c.x as f32, c.y as f32],
        width: door_w as f32,
        inward: [wall.inward.x as f32, wall.inward.y as f32],
    };
    let mut room = Room {
        kind,
        floor: FloorPlan::from_polygon(&poly),
        walls,
        height,
        reserved: vec![door.clearance_zone()],
        door,
        objects: Vec::new(),
        sizes,
    };
    match kind {
        RoomType::Bedroom => furnish_bedroom(&mut room, rng),
        RoomType::LivingRoom | RoomType::DiningRoom => furnish_living_dining(&mut room, w, d, rng),
    }
    room
}

fn pick<T: Copy>(rng: &mut ChaCha8Rng, choices: &[(T, f64)]) -> T {
    let total: f64 = choices.iter().map(|c| c.1).sum();
    let mut x = rng.gen::<f64>() * total;
    for (v, p) in choices {
        if x < *p {
            return *v;
        }
        x -= p;
    }
    choices[choices.len() - 1].0
}

fn furnish_bedroom(room: &mut Room, rng: &mut ChaCha8Rng) {
    let sizes = room.sizes;
    // 1. The bed against a wall, nightstands flanking its head.
    let bed_class = pick(rng, &[("double_bed", 0.8), ("single_bed", 0.12), ("kids_bed", 0.08)]);
    let n_night = match bed_class {
        "double_bed" => pick(rng, &[(2usize, 0.7), (1, 0.2), (0, 0.1)]),
        _ => pick(rng, &[(1usize, 0.55), (0, 0.45)]),
    };
    let mut bed: Option<Item> = None;
    let mut foot: Option<OrientedBox> = None;
    'bed: for _ in 0..4 {
        let ext = sizes.sample(bed_class, rng);
        let ns: Vec<[f64; 3]> = (0..n_night).map(|_| sizes.sample_fitting("nightstand", 0.65, 0.55, rng)).collect();
        let span = ext[0] + ns.iter().map(|e| e[0] + 0.06).sum::<f64>();
        for wall in room.walls_shuffled(rng, span + 0.1) {
            for _ in 0..4 {
                let mid = wall.len() * 0.5;
                let slack = (wall.len() - span) * 0.5 - 0.05;
                let t = mid + if slack > 0.0 { rng.gen_range(-slack..=slack) * 0.6 } else { 0.0 };
                let b = room.against(bed_class, ext, &wall, t);
                let mut group = vec![b.clone()];
                let gap = rng.gen_range(0.02..0.08);
                let first_side = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
                for (k, e) in ns.iter().enumerate() {
                    let side = if k == 0 { first_side } else { -first_side };
                    let tt = t + side * (ext[0] * 0.5 + gap + e[0] * 0.5);
                    group.push(room.against("nightstand", *e, &wall, tt));
                }
                // Keep the foot of the bed walkable.
                let f = front_zone(&b, 0.45);
                if f.as_ref().is_some_and(|f| room.floor.inside_fraction(f) < 0.999) {
                    continue;
                }
                // With the nightstands, else without them if they do not fit.
                if room.add(&group, None) || room.add(&group[..1], None) {
                    foot = f;
                    bed = Some(b);
                    break 'bed;
                }
            }
        }
    }
    if let Some(b) = &bed {
        // A bed-end stool may stand in the foot clearance.
        if b.class == "double_bed" && rng.gen_bool(0.12) {
            let e = sizes.sample_fitting("stool", b.ext[0] * 0.8, 0.6, rng);
            let fp = b.footprint();
            let c = fp.center + fp.axis_z() * (fp.half.y + 0.08 + e[2] * 0.5);
            room.add(&[Item::on_floor("stool", e, c, b.yaw)], None);
        }
        room.reserved.extend(foot);
        // 2. Lamp above the bed or at the room centre.
        match pick(rng, &[(0, 0.6), (1, 0.25), (2, 0.15)]) {
            0 => {
                room.hang_lamp("pendant_lamp", b.center, rng);
            }
            1 => {
                let (lo, hi) = room.floor.bounds();
                room.hang_lamp("ceiling_lamp", (lo + hi) * 0.5, rng);
            }
            _ => {}
        }
    }
    // 3. Wardrobes against walls, doors' swing kept free.
    let n_wardrobe = pick(rng, &[(1usize, 0.62), (2, 0.08), (0, 0.3)]);
    for _ in 0..n_wardrobe {
        let e = sizes.sample_fitting("wardrobe", 2.6, 0.7, rng);
        room.add_against_wall("wardrobe", e, 0.55, None, rng);
    }
    // 4. TV stand facing the bed.
    if let (Some(b), true) = (&bed, rng.gen_bool(0.28)) {
        let e = sizes.sample_fitting("tv_stand", 2.0, 0.5, rng);
        let facing: Vec<Wall> =
            room.walls.iter().filter(|w| w.inward.dot(b.footprint().axis_z()) < -0.99).copied().collect();
        let mut placed = false;
        for wall in facing {
            let t = (b.center - wall.a).dot(wall.dir());
            if t - e[0] * 0.5 > 0.02 && t + e[0] * 0.5 < wall.len() - 0.02 {
                let it = room.against("tv_stand", e, &wall, t);
                if room.add(&[it], None) {
                    placed = true;
                    break;
                }
            }
        }
        if !placed {
            room.add_against_wall("tv_stand", e, 0.0, None, rng);
        }
    }
    // 5. Desk with a chair pulled up to it.
    if rng.gen_bool(0.3) {
        add_desk_like(room, "desk", Some("chair"), rng);
    }
    // 6. Dressing table with a dressing chair or stool.
    if rng.gen_bool(0.24) {
        let seat = pick(rng, &[(Some("dressing_chair"), 0.6), (Some("stool"), 0.25), (None, 0.15)]);
        add_desk_like(room, "dressing_table", seat, rng);
    }
    // 7. Cabinets and shelves against walls, and a few loose pieces.
    let kids = bed.as_ref().is_some_and(|b| b.class == "kids_bed");
    let extras: [(&'static str, f64, f64); 7] = [
        ("children_cabinet", if kids { 0.55 } else { 0.04 }, 0.4),
        ("cabinet", 0.22, 0.4),
        ("bookshelf", 0.12, 0.4),
        ("shelf", 0.12, 0.3),
        ("sofa", 0.05, 0.5),
        ("table", 0.07, 0.0),
        ("chair", 0.06, 0.0),
    ];
    add_wall_pieces(room, &extras, (2.2, 0.9), rng);
    if rng.gen_bool(0.1) {
        add_reading_corner(room, rng);
    }
    // 8. Loose stool or coffee table somewhere free.
    add_loose_pieces(room, &[("stool", 0.05), ("coffee_table", 0.03)], (1.2, 0.8), rng);
    // 9. Top up tiny rooms to three objects.
    top_up(room, &["nightstand", "cabinet", "wardrobe", "shelf"], (1.2, 0.6), rng);
}

/// A desk-like object against a wall with a seat in front, facing it.
fn add_desk_like(room: &mut Room, table: &'static str, seat: Option<&'static str>, rng: &mut ChaCha8Rng) -> bool {
    let sizes = room.sizes;
    let e = sizes.sample_fitting(table, 1.8, 0.9, rng);
    for wall in room.walls_shuffled(rng, e[0] + 0.1) {
        for _ in 0..5 {
            let t = rng.gen_range(e[0] * 0.5 + 0.03..=wall.len() - e[0] * 0.5 - 0.03);
            let d = room.against(table, e, &wall, t);
            let mut group = vec![d.clone()];
            if let Some(s) = seat {
                let se = sizes.sample_fitting(s, e[0] * 0.9, 0.75, rng);
                let fp = d.footprint();
                let c = fp.center
                    + fp.axis_z() * (fp.half.y + rng.gen_range(0.03..0.15) + se[2] * 0.5)
                    + fp.axis_x() * rng.gen_range(-0.1..0.1) * fp.half.x;
                group.push(Item::on_floor(s, se, c, d.yaw + PI + rng.gen_range(-0.15..0.15)));
            }
            if room.add(&group, None) {
                return true;
            }
        }
    }
    false
}

/// Each `(class, probability, front clearance)` against a wall, drawn with its
/// probability, sizes limited to `max` (width, depth).
fn add_wall_pieces(room: &mut Room, pieces: &[(&'static str, f64, f64)], max: (f64, f64), rng: &mut ChaCha8Rng) {
    for &(class, p, clear) in pieces {
        if rng.gen_bool(p) {
            let e = room.sizes.sample_fitting(class, max.0, max.1, rng);
            room.add_against_wall(class, e, clear, None, rng);
        }
    }
}

/// Each `(class, probability)` free-standing somewhere free.
fn add_loose_pieces(room: &mut Room, pieces: &[(&'static str, f64)], max: (f64, f64), rng: &mut ChaCha8Rng) {
    for &(class, p) in pieces {
        if rng.gen_bool(p) {
            let e = room.sizes.sample_fitting(class, max.0, max.1, rng);
            add_free_standing(room, class, e, None, rng);
        }
    }
}

/// Tops a tiny room up to three objects with wall pieces of `classes`, in order.
fn top_up(room: &mut Room, classes: &[&'static str], max: (f64, f64), rng: &mut ChaCha8Rng) {
    for &class in classes {
        if room.objects.len() >= 3 {
            break;
        }
        let e = room.sizes.sample_fitting(class, max.0, max.1, rng);
        room.add_against_wall(class, e, 0.3, None, rng);
    }
}

/// An armchair in a corner angled to the room, with a small table beside it.
fn add_reading_corner(room: &mut Room, rng: &mut ChaCha8Rng) {
    let sizes = room.sizes;
    let chair_class = if room.kind == RoomType::Bedroom {
        "armchair"
    } else {
        pick(rng, &[("armchair", 0.5), ("lounge_chair", 0.5)])
    };
    let e = sizes.sample_fitting(chair_class, 1.0, 1.0, rng);
    let table_class = if room.kind == RoomType::Bedroom { "table" } else { "corner_side_table" };
    for _ in 0..6 {
        let Some(it) = add_free_standing(room, chair_class, e, None, rng) else { continue };
        if rng.gen_bool(0.5) {
            let te = sizes.sample_fitting(table_class, 0.6, 0.6, rng);
            let fp = it.footprint();
            let side = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
            let c = fp.center + fp.axis_x() * side * (fp.half.x + 0.05 + te[0] * 0.5);
            room.add(&[Item::on_floor(table_class, te, c, it.yaw)], None);
        }
        return;
    }
}

/// Places an object at a random free spot, facing the room centre; returns it.
fn add_free_standing(
    room: &mut Room,
    class: &'static str,
    ext: [f64; 3],
    zone: Option<&Zone>,
    rng: &mut ChaCha8Rng,
) -> Option<Item> {
    let (lo, hi) = room.floor.bounds();
    let center = (lo + hi) * 0.5;
    for _ in 0..20 {
        let c = DVec2::new(rng.gen_range(lo.x..hi.x), rng.gen_range(lo.y..hi.y));
        let to_center = center - c;
        let yaw = (to_center.x.atan2(to_center.y) / FRAC_PI_2).round() * FRAC_PI_2;
        let it = Item::on_floor(class, ext, c, yaw);
        if room.add(std::slice::from_ref(&it), zone) {
            return Some(it);
        }
    }
    None
}

fn furnish_living_dining(room: &mut Room, w: f64, d: f64, rng: &mut ChaCha8Rng) {
    let (lo, hi) = room.floor.bounds();
    let living_main = room.kind == RoomType::LivingRoom;
    let second = if living_main { rng.gen_bool(0.62) } else { rng.gen_bool(0.6) };
    // Split along the long axis when both a living and a dining area are wanted.
    let long_x = w >= d;
    let long = if long_x { w } else { d };
    let whole = Zone { lo, hi };
    let (zone_a, zone_b) = if second && long >= 5.6 {
        let f = rng.gen_range(0.48..0.6);
        let cut = if long_x { lo.x + w * f } else { lo.y + d * f };
        let (a, b) = if long_x {
            (Zone { lo, hi: DVec2::new(cut, hi.y) }, Zone { lo: DVec2::new(cut, lo.y), hi })
        } else {
            (Zone { lo, hi: DVec2::new(hi.x, cut) }, Zone { lo: DVec2::new(lo.x, cut), hi })
        };
        if rng.gen_bool(0.5) {
            (a, Some(b))
        } else {
            (b, Some(a))
        }
    } else {
        (whole, None)
    };
    if living_main {
        add_living_group(room, &zone_a, rng);
        if let Some(z) = zone_b {
            add_dining_group(room, &z, rng);
        }
    } else {
        add_dining_group(room, &zone_a, rng);
        if let Some(z) = zone_b {
            add_living_group(room, &z, rng);
        }
    }
    // Sideboards and storage against walls, then loose pieces.
    let extras: [(&'static str, f64, f64); 9] = [
        ("console_table", 0.3, 0.3),
        ("cabinet", 0.22, 0.4),
        ("wine_cabinet", if living_main { 0.12 } else { 0.28 }, 0.4),
        ("bookshelf", 0.2, 0.4),
        ("shelf", 0.15, 0.3),
        ("wardrobe", 0.05, 0.55),
        ("cabinet", 0.08, 0.4),
        ("console_table", 0.08, 0.3),
        ("shelf", 0.06, 0.3),
    ];
    add_wall_pieces(room, &extras, (2.4, 0.7), rng);
    if rng.gen_bool(0.1) {
        let chair = pick(rng, &[("lounge_chair", 0.6), ("chinese_chair", 0.2), ("dining_chair", 0.2)]);
        add_desk_like(room, "desk", Some(chair), rng);
    }
    if rng.gen_bool(0.12) {
        add_reading_corner(room, rng);
    }
    add_loose_pieces(
        room,
        &[("stool", 0.1), ("lazy_sofa", 0.06), ("chinese_chair", 0.05), ("lounge_chair", 0.08)],
        (1.4, 1.2),
        rng,
    );
    if rng.gen_bool(0.25) {
        room.hang_lamp("ceiling_lamp", whole.center(), rng);
    }
    top_up(room, &["console_table", "cabinet", "shelf", "bookshelf"], (1.5, 0.6), rng);
}

/// Sofa facing a TV stand across a coffee table, with armchairs and side tables.
fn add_living_group(room: &mut Room, zone: &Zone, rng: &mut ChaCha8Rng) -> bool {
    let sizes = room.sizes;
    let sofa_class = pick(
        rng,
        &[("multi_seat_sofa", 0.6), ("l_shaped_sofa", 0.16), ("loveseat_sofa", 0.15), ("chaise_longue_sofa", 0.09)],
    );
    let with_tv = rng.gen_bool(0.78);
    let with_ct = rng.gen_bool(0.86);
    // The sofa faces along `n`; the TV stands against the zone side it faces, which
    // must be a wall of the room (not the line between a living and a dining area).
    let (flo, fhi) = room.floor.bounds();
    let facing: Vec<DVec2> = [DVec2::X, -DVec2::X, DVec2::Y, -DVec2::Y]
        .into_iter()
        .filter(|n| {
            let far = (zone.center() + *n * (zone.size().dot(n.abs()) * 0.5)).dot(*n);
            let wall = if n.x + n.y > 0.0 { fhi.dot(*n) } else { flo.dot(*n) };
            (far - wall).abs() < 1e-6
        })
        .collect();
    for _ in 0..8 {
        let n = facing[rng.gen_range(0..facing.len())];
        let lateral = DVec2::new(-n.y, n.x);
        let zsize = zone.size();
        let depth_avail = if n.x.abs() > 0.5 { zsize.x } else { zsize.y };
        let width_avail = if n.x.abs() > 0.5 { zsize.y } else { zsize.x };
        let sofa_e = sizes.sample_fitting(sofa_class, width_avail - 0.3, 2.0, rng);
        let tv_e = sizes.sample_fitting("tv_stand", width_avail - 0.3, 0.55, rng);
        let yaw = n.x.atan2(n.y);
        let far = zone.center() + n * (depth_avail * 0.5);
        let near = zone.center() - n * (depth_avail * 0.5);
        let lat_slack = ((width_avail - sofa_e[0]) * 0.5 - 0.2).max(0.0);
        let lat = lateral * rng.gen_range(-lat_slack..=lat_slack) * 0.5;
        let tv_c = far - n * (tv_e[2] * 0.5 + WALL_GAP) + lat;
        let tv_front = far - n * (tv_e[2] + WALL_GAP);
        let gap = rng.gen_range(2.1..3.3);
        let sofa_back_max = (tv_front - near).dot(n) - gap - sofa_e[2];
        let sofa_c = if sofa_back_max <= WALL_GAP + 0.6 {
            near + n * (sofa_e[2] * 0.5 + WALL_GAP) + lat
        } else {
            tv_front - n * (gap + sofa_e[2] * 0.5) + lat
        };
        let sofa = Item::on_floor(sofa_class, sofa_e, sofa_c, yaw);
        let mut group = vec![sofa.clone()];
        if with_tv {
            group.push(Item::on_floor("tv_stand", tv_e, tv_c, yaw + PI));
        }
        let sofa_front = sofa_c + n * (sofa_e[2] * 0.5);
        let mut ct: Option<Item> = None;
        if with_ct {
            let ct_e = sizes.sample_fitting("coffee_table", sofa_e[0] * 0.8, 1.2, rng);
            let c = sofa_front + n * (rng.gen_range(0.3..0.5) + ct_e[2] * 0.5);
            let it = Item::on_floor("coffee_table", ct_e, c, yaw);
            group.push(it.clone());
            ct = Some(it);
        }
        if !room.fits(&group, Some(zone)) {
            continue;
        }
        room.commit(&group);
        // Side tables at the sofa's ends.
        let n_side = pick(rng, &[(0usize, 0.35), (1, 0.35), (2, 0.3)]);
        for k in 0..n_side {
            let class = if rng.gen_bool(0.75) { "corner_side_table" } else { "round_end_table" };
            let e = sizes.sample_fitting(class, 0.7, 0.7, rng);
            let side = if k == 0 { 1.0 } else { -1.0 };
            let c =
                sofa_c + lateral * side * (sofa_e[0] * 0.5 + 0.05 + e[0] * 0.5) - n * (sofa_e[2] * 0.5 - e[2] * 0.5);
            room.add(&[Item::on_floor(class, e, c, yaw)], Some(zone));
        }
        // Armchairs beside the coffee table, turned towards it.
        let anchor = ct.as_ref().map(|c| (c.center, c.ext[0] * 0.5)).unwrap_or((sofa_front + n * 0.8, 0.4));
        let n_arm = pick(rng, &[(0usize, 0.42), (1, 0.33), (2, 0.25)]);
        let first_side = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
        for k in 0..n_arm {
            let class = pick(rng, &[("armchair", 0.65), ("lounge_chair", 0.25), ("loveseat_sofa", 0.1)]);
            let e = sizes.sample_fitting(class, 1.8, 1.0, rng);
            let side = if k == 0 { first_side } else { -first_side };
            let c = anchor.0 + lateral * side * (anchor.1 + rng.gen_range(0.35..0.6) + e[2] * 0.5);
            let face = -lateral * side;
            room.add(&[Item::on_floor(class, e, c, face.x.atan2(face.y))], Some(zone));
        }
        if rng.gen_bool(0.1) {
            let e = sizes.sample_fitting("stool", 0.6, 0.6, rng);
            add_free_standing(room, "stool", e, Some(zone), rng);
        }
        match pick(rng, &[(0, 0.35), (1, 0.4), (2, 0.25)]) {
            0 => {
                room.hang_lamp("pendant_lamp", anchor.0, rng);
            }
            1 => {
                room.hang_lamp("ceiling_lamp", zone.center(), rng);
            }
            _ => {}
        }
        return true;
    }
    false
}

/// A dining table with chairs evenly around it and a lamp above.
fn add_dining_group(room: &mut Room, zone: &Zone, rng: &mut ChaCha8Rng) -> bool {
    let sizes = room.sizes;
    for attempt in 0..8 {
        let zs = zone.size();
        let mut te = sizes.sample_fitting("dining_table", zs.x.max(zs.y) - 1.4, zs.x.min(zs.y) - 1.2, rng);
        let round = (te[0] - te[2]).abs() < 0.12;
        if round {
            let r = te[0].max(te[2]);
            te[0] = r;
            te[2] = r;
        }
        // Long side along the zone's long axis.
        let yaw = if zs.x >= zs.y { 0.0 } else { FRAC_PI_2 } + if rng.gen_bool(0.5) { PI } else { 0.0 };
        let slack = ((zs - DVec2::new(te[0], te[2]).max(DVec2::splat(te[0].max(te[2])))) * 0.5 - DVec2::splat(0.8))
            .max(DVec2::ZERO);
        let c =
            zone.center() + DVec2::new(rng.gen_range(-1.0..=1.0) * slack.x, rng.gen_range(-1.0..=1.0) * slack.y) * 0.4;
        let table = Item::on_floor("dining_table", te, c, yaw);
        let fp = table.footprint();
        let ce = sizes.sample_fitting("dining_chair", 0.65, 0.7, rng);
        let gap = rng.gen_range(0.03..0.12);
        let mut chairs: Vec<Item> = Vec::new();
        let chair_at = |local: DVec2, out: DVec2| {
            let c = fp.to_world(local);
            let face = -(fp.axis_x() * out.x + fp.axis_z() * out.y);
            Item::on_floor("dining_chair", ce, c, face.x.atan2(face.y))
        };
        if round {
            let n = pick(rng, &[(4usize, 0.6), (3, 0.15), (2, 0.15), (6, 0.1)]);
            let r = fp.half.x + gap + ce[2] * 0.5;
            let off = rng.gen_range(0.0..1.0) * if n == 4 { 0.0 } else { PI };
            for k in 0..n {
                let a = off + 2.0 * PI * k as f64 / n as f64;
                let out = DVec2::new(a.sin(), a.cos());
                chairs.push(chair_at(out * r, out));
            }
        } else {
            let per_side = ((te[0] / 0.62).floor() as usize).clamp(1, 4);
            let per_side = if attempt > 3 { per_side.min(2) } else { per_side };
            let both_full = rng.gen_bool(0.75);
            for (sz, full) in [(1.0, true), (-1.0, both_full)] {
                let n = if full { per_side } else { per_side.div_ceil(2) };
                let spacing = te[0] / n as f64;
                for k in 0..n {
                    let x = -te[0] * 0.5 + spacing * (k as f64 + 0.5);
                    let out = DVec2::new(0.0, sz);
                    chairs.push(chair_at(DVec2::new(x, sz * (fp.half.y + gap + ce[2] * 0.5)), out));
                }
            }
            if te[0] > 1.5 && rng.gen_bool(0.3) {
                for sx in [1.0, -1.0] {
                    let out = DVec2::new(sx, 0.0);
                    chairs.push(chair_at(DVec2::new(sx * (fp.half.x + gap + ce[2] * 0.5), 0.0), out));
                }
            }
        }
        if !room.fits(std::slice::from_ref(&table), Some(zone)) {
            continue;
        }
        // Chairs that do not fit are left out; a table keeps at least two.
        let mut group = vec![table.clone()];
        for ch in chairs {
            group.push(ch);
            if !room.fits(&group, Some(zone)) {
                group.pop();
            }
        }
        if group.len() < 3 {
            continue;
        }
        room.commit(&group);
        if rng.gen_bool(0.62) {
            room.hang_lamp("pendant_lamp", table.center, rng);
        }
        return true;
    }
    false
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::future::shipped_extent_table;

    #[test]
    fn rooms_are_valid_and_deterministic() {
        let table = shipped_extent_table().expect("table");
        for room in RoomType::ALL {
            let cfg = SynthConfig { room, count: 60, seed: 7, test_fraction: 0.2 };
            let a = synthesize(&cfg, &table).expect("synth");
            let b = synthesize(&cfg, &table).expect("synth");
            assert_eq!(a, b);
            assert_eq!(a.split(hierrel_scene::Split::Test).count(), 12);
            for s in &a.scenes {
                s.validate().expect("valid");
                let n = s.objects.len();
                assert!((3..=room.max_objects()).contains(&n), "{} has {n} objects", s.id);
                if room == RoomType::Bedroom {
                    assert!(s.objects.iter().any(|o| o.class.ends_with("_bed")), "{} has no bed", s.id);
                }
                let (lo, hi) = s.floor.bounds();
                assert!((hi - lo).max_element() <= room.max_floor_extent());
                assert!(s.collisions(1e-4).is_empty(), "{} has collisions", s.id);
                for o in &s.objects {
                    let fp = o.footprint();
                    if o.vertical_range().0 < HIGH {
                        assert!(s.floor.inside_fraction(&fp) > 0.999, "{}: {} off the floor", s.id, o.class);
                        let door = s.doors[0].clearance_zone();
                        assert!(
                            hierrel_scene::geometry::box_intersection_area(&door, &fp) < 1e-4,
                            "{}: {} blocks the door",
                            s.id,
                            o.class
                        );
                    }
                    assert!(o.vertical_range().1 <= s.ceiling_height as f64 + 1e-4);
                }
            }
        }
    }
}
