//! The placement engine: a room being furnished, the objects proposed for it and the
//! generic ways of placing them — against a wall, free on the floor, hung from the
//! ceiling — each accepted only when it lies on the floor, inside its zone, clear of
//! the reserved areas (door swing, wardrobe fronts, the foot of the bed) and of every
//! object already placed.

use super::{SizeSampler, MIN_OBJECTS};
use glam::DVec2;
use hierrel_scene::geometry::OrientedBox;
use hierrel_scene::{Door, FloorPlan, RoomType, SceneObject};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::FRAC_PI_2;

/// Distance kept between a wall and the back of an object placed against it: close
/// enough to read as "against the wall", far enough that the box never touches it.
pub(crate) const WALL_GAP_M: f64 = 0.02;

/// Lamps whose bottom is above this height do not block the floor or the door (a
/// person walks under them; every hung lamp's bottom is above [`LAMP_HEADROOM_M`]).
pub(crate) const HIGH_M: f64 = 1.9;

/// Tolerance of [`Zone::contains`], for boxes placed exactly on a zone's edge.
const ZONE_EPS_M: f64 = 1e-9;

/// Share of a floor object's footprint that must lie on the floor: all of it, up to
/// rounding.
const ON_FLOOR_MIN_FRACTION: f64 = 0.9999;

/// Overlap area with a reserved area that still counts as clear (rounding only).
const RESERVED_OVERLAP_EPS_M2: f64 = 1e-6;

/// How far an object's top may poke above the ceiling (rounding only).
const CEILING_EPS_M: f64 = 1e-6;

/// Overlap tolerance of the collision test between objects (rounding only).
const COLLISION_EPS_M: f64 = 1e-6;

/// Share of a front clearance that must lie on the floor: a clearance that runs off
/// the floor would put the object facing a wall or a corner.
pub(crate) const CLEARANCE_MIN_ON_FLOOR: f64 = 0.999;

/// How much longer than an object a wall must be to take it, so that it does not
/// fill a wall from corner to corner.
pub(crate) const WALL_SPARE_M: f64 = 0.1;

/// Gap kept between an object against a wall and the wall's ends (the corners).
pub(crate) const WALL_END_GAP_M: f64 = 0.03;

/// Positions tried along each wall by [`Room::add_against_wall`] before the next wall.
const WALL_SLOT_TRIES: usize = 6;

/// Headroom kept under a hung lamp: taller lamps are shortened to hang no lower
/// (above [`HIGH_M`], so they never block the floor).
const LAMP_HEADROOM_M: f64 = 2.0;

/// Lamp models tried by [`Room::hang_lamp`] before it gives up.
const LAMP_TRIES: usize = 6;

/// Random spots tried by [`add_free_standing`]: enough to find a free one in a room
/// that has one, few enough to stay fast in a full room.
const FREE_SPOT_TRIES: usize = 20;

/// Front clearance of the wall pieces [`top_up`] adds: room to open or reach them.
const TOP_UP_FRONT_CLEAR_M: f64 = 0.3;

/// A wall segment with its inward unit normal.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Wall {
    /// Start point.
    pub(crate) a: DVec2,
    /// End point.
    pub(crate) b: DVec2,
    /// Unit normal pointing into the room.
    pub(crate) inward: DVec2,
}

impl Wall {
    /// Length, metres.
    pub(crate) fn len(&self) -> f64 {
        (self.b - self.a).length()
    }
    /// Unit direction from `a` to `b`.
    pub(crate) fn dir(&self) -> DVec2 {
        (self.b - self.a) / self.len()
    }
    /// The yaw of an object whose front faces into the room from this wall.
    pub(crate) fn yaw_facing_in(&self) -> f64 {
        self.inward.x.atan2(self.inward.y)
    }
}

/// An axis-aligned part of the room a group must stay in.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Zone {
    /// Lower corner (x, z).
    pub(crate) lo: DVec2,
    /// Upper corner (x, z).
    pub(crate) hi: DVec2,
}

impl Zone {
    /// Whether `b`'s bounding box lies inside the zone.
    fn contains(&self, b: &OrientedBox) -> bool {
        let (lo, hi) = b.aabb();
        lo.x >= self.lo.x - ZONE_EPS_M
            && lo.y >= self.lo.y - ZONE_EPS_M
            && hi.x <= self.hi.x + ZONE_EPS_M
            && hi.y <= self.hi.y + ZONE_EPS_M
    }
    /// The zone's centre.
    pub(crate) fn center(&self) -> DVec2 {
        (self.lo + self.hi) * 0.5
    }
    /// The zone's size (x, z).
    pub(crate) fn size(&self) -> DVec2 {
        self.hi - self.lo
    }
}

/// A room being furnished.
pub(crate) struct Room<'s> {
    /// The room type.
    pub(crate) kind: RoomType,
    /// The floor plan.
    pub(crate) floor: FloorPlan,
    /// The floor polygon's edges.
    pub(crate) walls: Vec<Wall>,
    /// Ceiling height, metres.
    pub(crate) height: f64,
    /// The room's door.
    pub(crate) door: Door,
    /// Areas floor objects must keep free (door swing, wardrobe fronts...).
    pub(crate) reserved: Vec<OrientedBox>,
    /// The objects placed so far.
    pub(crate) objects: Vec<SceneObject>,
    /// Where furniture sizes come from.
    pub(crate) sizes: &'s SizeSampler<'s>,
}

/// One object proposed for placement.
#[derive(Debug, Clone)]
pub(crate) struct Item {
    /// Object class.
    pub(crate) class: &'static str,
    /// Full extents.
    pub(crate) ext: [f64; 3],
    /// Footprint centre (x, z).
    pub(crate) center: DVec2,
    /// Rotation about the vertical axis.
    pub(crate) yaw: f64,
    /// Height of the box's bottom.
    pub(crate) base: f64,
}

impl Item {
    /// An item standing on the floor.
    pub(crate) fn on_floor(class: &'static str, ext: [f64; 3], center: DVec2, yaw: f64) -> Self {
        Self { class, ext, center, yaw, base: 0.0 }
    }
    /// The item's footprint on the floor.
    pub(crate) fn footprint(&self) -> OrientedBox {
        OrientedBox::new(self.center, DVec2::new(self.ext[0] * 0.5, self.ext[2] * 0.5), self.yaw)
    }
    /// The scene object the item becomes (zero feature, no model).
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
    /// The ATISS limit on objects per room of this type.
    fn max_objects(&self) -> usize {
        self.kind.max_objects()
    }

    /// Whether `extra` more objects would exceed [`Self::max_objects`].
    fn full(&self, extra: usize) -> bool {
        self.objects.len() + extra > self.max_objects()
    }

    /// True when `items` can all be added: on the floor, inside `zone`, clear of
    /// reserved areas and of every placed object and of each other.
    pub(crate) fn fits(&self, items: &[Item], zone: Option<&Zone>) -> bool {
        if self.full(items.len()) {
            return false;
        }
        let objs: Vec<SceneObject> = items.iter().map(Item::to_object).collect();
        for (k, (it, o)) in items.iter().zip(&objs).enumerate() {
            let fp = it.footprint();
            let high = it.base >= HIGH_M;
            if !high {
                if self.floor.inside_fraction(&fp) < ON_FLOOR_MIN_FRACTION {
                    return false;
                }
                if zone.is_some_and(|z| !z.contains(&fp)) {
                    return false;
                }
                if self
                    .reserved
                    .iter()
                    .any(|r| hierrel_scene::geometry::box_intersection_area(r, &fp) > RESERVED_OVERLAP_EPS_M2)
                {
                    return false;
                }
            } else if !self.floor.contains(fp.center) {
                return false;
            }
            if it.base + it.ext[1] > self.height + CEILING_EPS_M {
                return false;
            }
            if self.objects.iter().chain(&objs[..k]).any(|p| p.collides(o, COLLISION_EPS_M)) {
                return false;
            }
        }
        true
    }

    /// Adds `items` without checking them (see [`Self::fits`]).
    pub(crate) fn commit(&mut self, items: &[Item]) {
        self.objects.extend(items.iter().map(Item::to_object));
    }

    /// Tries `fits` then commits; returns whether the items were added.
    pub(crate) fn add(&mut self, items: &[Item], zone: Option<&Zone>) -> bool {
        if self.fits(items, zone) {
            self.commit(items);
            true
        } else {
            false
        }
    }

    /// Walls in random order, weighted towards longer ones, optionally only walls at
    /// least `min_len` long.
    pub(crate) fn walls_shuffled(&self, rng: &mut ChaCha8Rng, min_len: f64) -> Vec<Wall> {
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
    pub(crate) fn against(&self, class: &'static str, ext: [f64; 3], wall: &Wall, t: f64) -> Item {
        let c = wall.a + wall.dir() * t + wall.inward * (ext[2] * 0.5 + WALL_GAP_M);
        Item::on_floor(class, ext, c, wall.yaw_facing_in())
    }

    /// Places one object against some wall; `front_clear` keeps that depth free in
    /// front of it (reserved). Returns the placed item.
    pub(crate) fn add_against_wall(
        &mut self,
        class: &'static str,
        ext: [f64; 3],
        front_clear: f64,
        zone: Option<&Zone>,
        rng: &mut ChaCha8Rng,
    ) -> Option<Item> {
        for wall in self.walls_shuffled(rng, ext[0] + WALL_SPARE_M) {
            for _ in 0..WALL_SLOT_TRIES {
                let t = rng.gen_range(ext[0] * 0.5 + WALL_END_GAP_M..=wall.len() - ext[0] * 0.5 - WALL_END_GAP_M);
                let it = self.against(class, ext, &wall, t);
                let clear = front_zone(&it, front_clear);
                if clear.as_ref().is_some_and(|c| self.floor.inside_fraction(c) < CLEARANCE_MIN_ON_FLOOR) {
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
    pub(crate) fn hang_lamp(&mut self, class: &'static str, at: DVec2, rng: &mut ChaCha8Rng) -> bool {
        let max_drop = self.height - LAMP_HEADROOM_M;
        for _ in 0..LAMP_TRIES {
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
pub(crate) fn front_zone(it: &Item, depth: f64) -> Option<OrientedBox> {
    (depth > 0.0).then(|| {
        let fp = it.footprint();
        OrientedBox::new(
            fp.center + fp.axis_z() * (fp.half.y + depth * 0.5),
            DVec2::new(fp.half.x, depth * 0.5),
            fp.yaw,
        )
    })
}

/// One of `choices` drawn with its weight (weights need not sum to one).
pub(crate) fn pick<T: Copy>(rng: &mut ChaCha8Rng, choices: &[(T, f64)]) -> T {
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

/// Places an object at a random free spot, facing the room centre; returns it.
pub(crate) fn add_free_standing(
    room: &mut Room,
    class: &'static str,
    ext: [f64; 3],
    zone: Option<&Zone>,
    rng: &mut ChaCha8Rng,
) -> Option<Item> {
    let (lo, hi) = room.floor.bounds();
    let center = (lo + hi) * 0.5;
    for _ in 0..FREE_SPOT_TRIES {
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

/// Each `(class, probability, front clearance)` against a wall, drawn with its
/// probability, sizes limited to `max` (width, depth).
pub(crate) fn add_wall_pieces(
    room: &mut Room,
    pieces: &[(&'static str, f64, f64)],
    max: (f64, f64),
    rng: &mut ChaCha8Rng,
) {
    for &(class, p, clear) in pieces {
        if rng.gen_bool(p) {
            let e = room.sizes.sample_fitting(class, max, rng);
            room.add_against_wall(class, e, clear, None, rng);
        }
    }
}

/// Each `(class, probability)` free-standing somewhere free, sizes limited to `max`
/// (width, depth).
pub(crate) fn add_loose_pieces(room: &mut Room, pieces: &[(&'static str, f64)], max: (f64, f64), rng: &mut ChaCha8Rng) {
    for &(class, p) in pieces {
        if rng.gen_bool(p) {
            let e = room.sizes.sample_fitting(class, max, rng);
            add_free_standing(room, class, e, None, rng);
        }
    }
}

/// Tops a tiny room up to [`MIN_OBJECTS`] with wall pieces of `classes`, in order.
pub(crate) fn top_up(room: &mut Room, classes: &[&'static str], max: (f64, f64), rng: &mut ChaCha8Rng) {
    for &class in classes {
        if room.objects.len() >= MIN_OBJECTS {
            break;
        }
        let e = room.sizes.sample_fitting(class, max, rng);
        room.add_against_wall(class, e, TOP_UP_FRONT_CLEAR_M, None, rng);
    }
}
