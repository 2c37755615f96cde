//! What goes into each room type: the recipes that furnish an empty room by
//! functional groups, with their tuning numbers in named tables.
//!
//! [`furnish`] draws the floor and dispatches on the room type: bedrooms to
//! `bedroom`; living and dining rooms share [`furnish_living_dining`] (a main group,
//! maybe a second area of the other kind, then storage and loose pieces), with the
//! living group in `livingroom`, the dining group in `diningroom` and the numbers
//! that differ between the two in each one's [`LivingDiningRecipe`]. The pieces both
//! bedrooms and living/dining rooms use (desk with a seat, reading corner) are here.

mod bedroom;
mod diningroom;
mod livingroom;

use super::floorplan::{self, FloorRecipe};
use super::placement::{
    add_free_standing, add_loose_pieces, add_wall_pieces, pick, top_up, Item, Room, Zone, WALL_END_GAP_M, WALL_SPARE_M,
};
use super::SizeSampler;
use glam::DVec2;
use hierrel_scene::RoomType;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// Which lamp, if any, hangs above a group.
#[derive(Debug, Clone, Copy)]
enum Lamp {
    /// A pendant lamp above the group's centrepiece.
    Pendant,
    /// A ceiling lamp at the centre of the room or zone.
    Ceiling,
    /// No lamp.
    None,
}

// --- Desk-like pieces (desk, dressing table) with a seat. ---

/// Largest desk or dressing table (width, depth), metres: a large desk.
const DESK_MAX_M: (f64, f64) = (1.8, 0.9);

/// Positions tried along each wall for a desk and its seat.
const DESK_SLOT_TRIES: usize = 5;

/// Widest seat, as a fraction of its desk's width, so it tucks in front of it.
const SEAT_MAX_WIDTH_FRACTION: f64 = 0.9;

/// Deepest seat, metres: a desk chair, not an armchair.
const SEAT_MAX_DEPTH_M: f64 = 0.75;

/// Gap between a desk's front and its seat, metres: pulled up, not pushed in.
const SEAT_GAP_M: std::ops::Range<f64> = 0.03..0.15;

/// Most the seat sits off the desk's middle, as a fraction of the desk's half-width.
const SEAT_SHIFT_FRACTION: f64 = 0.1;

/// Most the seat is turned away from facing the desk, radians (~9°), as if used.
const SEAT_YAW_JITTER_RAD: f64 = 0.15;

// --- Reading corner: an armchair with a small table. ---

/// The reading chair of a living or dining room (a bedroom's is an armchair).
const READING_CHAIRS: [(&str, f64); 2] = [("armchair", 0.5), ("lounge_chair", 0.5)];

/// Largest reading chair (width, depth), metres: a single seat.
const READING_CHAIR_MAX_M: (f64, f64) = (1.0, 1.0);

/// Spots tried for the reading chair.
const READING_CORNER_TRIES: usize = 6;

/// Chance of a small table beside the reading chair.
const READING_TABLE_P: f64 = 0.5;

/// Largest table beside the reading chair (width, depth), metres: a side table.
const READING_TABLE_MAX_M: (f64, f64) = (0.6, 0.6);

/// Gap between the reading chair and its table, metres: within arm's reach.
const READING_TABLE_GAP_M: f64 = 0.05;

// --- Living and dining rooms (shared; per-room numbers are in LivingDiningRecipe). ---

/// Long side, metres, a living/dining floor needs to be split into two areas: each
/// half must hold a sofa group or a dining table with its chairs.
const SPLIT_MIN_LONG_M: f64 = 5.6;

/// Where the split falls along the long side, as a fraction from its low end: near
/// the middle, the main area a little larger on average.
const SPLIT_FRACTION: std::ops::Range<f64> = 0.48..0.6;

/// Largest storage piece against a wall (width, depth), metres: a long sideboard.
const WALL_PIECE_MAX_M: (f64, f64) = (2.4, 0.7);

/// Chance of a desk in a living or dining room: a study corner is uncommon.
const DESK_P: f64 = 0.1;

/// The seat pulled up to a living/dining room's desk.
const DESK_CHAIRS: [(&str, f64); 3] = [("lounge_chair", 0.6), ("chinese_chair", 0.2), ("dining_chair", 0.2)];

/// Chance of a reading corner.
const READING_CORNER_P: f64 = 0.12;

/// Loose pieces `(class, probability)` placed free somewhere, each rare.
const LOOSE_PIECES: [(&str, f64); 4] =
    [("stool", 0.1), ("lazy_sofa", 0.06), ("chinese_chair", 0.05), ("lounge_chair", 0.08)];

/// Largest loose piece (width, depth), metres: a lazy sofa.
const LOOSE_PIECE_MAX_M: (f64, f64) = (1.4, 1.2);

/// Chance of a ceiling lamp at the room's centre (besides the groups' lamps).
const CEILING_LAMP_P: f64 = 0.25;

/// Wall pieces that top up a tiny living/dining room to three objects, in order.
const TOP_UP_CLASSES: [&str; 4] = ["console_table", "cabinet", "shelf", "bookshelf"];

/// Largest top-up piece (width, depth), metres: small enough for a tiny room.
const TOP_UP_MAX_M: (f64, f64) = (1.5, 0.6);

/// The numbers that differ between living and dining rooms, both furnished by
/// [`furnish_living_dining`].
struct LivingDiningRecipe {
    /// Chance of a second area with the other room type's group.
    second_area_p: f64,
    /// Storage against walls, `(class, probability, front clearance m)`, drawn in
    /// this order with sizes up to [`WALL_PIECE_MAX_M`] ([`wall_pieces`]).
    wall_pieces: [(&'static str, f64, f64); 9],
}

/// The storage pieces living and dining rooms place against walls, in the order
/// they are drawn: the same in both but for the wine cabinet's chance.
const fn wall_pieces(wine_cabinet_p: f64) -> [(&'static str, f64, f64); 9] {
    [
        ("console_table", 0.3, 0.3),
        ("cabinet", 0.22, 0.4),
        ("wine_cabinet", wine_cabinet_p, 0.4),
        ("bookshelf", 0.2, 0.4),
        ("shelf", 0.15, 0.3),
        // Wardrobes need their doors' swing kept free.
        ("wardrobe", 0.05, 0.55),
        ("cabinet", 0.08, 0.4),
        ("console_table", 0.08, 0.3),
        ("shelf", 0.06, 0.3),
    ]
}

/// The floor sizes of `kind`, from its recipe.
fn floor_recipe(kind: RoomType) -> FloorRecipe {
    match kind {
        RoomType::Bedroom => bedroom::FLOOR,
        RoomType::LivingRoom => livingroom::FLOOR,
        RoomType::DiningRoom => diningroom::FLOOR,
    }
}

/// An empty room of `kind` furnished by its recipe.
pub(crate) fn furnish<'s>(kind: RoomType, rng: &mut ChaCha8Rng, sizes: &'s SizeSampler<'s>) -> Room<'s> {
    let (mut room, w, d) = floorplan::empty_room(kind, floor_recipe(kind), rng, sizes);
    match kind {
        RoomType::Bedroom => bedroom::furnish_bedroom(&mut room, rng),
        RoomType::LivingRoom => furnish_living_dining(&mut room, w, d, &livingroom::RECIPE, rng),
        RoomType::DiningRoom => furnish_living_dining(&mut room, w, d, &diningroom::RECIPE, rng),
    }
    room
}

/// A desk-like object against a wall with a seat in front, facing it.
fn add_desk_like(room: &mut Room, table: &'static str, seat: Option<&'static str>, rng: &mut ChaCha8Rng) -> bool {
    let sizes = room.sizes;
    let e = sizes.sample_fitting(table, DESK_MAX_M, rng);
    for wall in room.walls_shuffled(rng, e[0] + WALL_SPARE_M) {
        for _ in 0..DESK_SLOT_TRIES {
            let t = rng.gen_range(e[0] * 0.5 + WALL_END_GAP_M..=wall.len() - e[0] * 0.5 - WALL_END_GAP_M);
            let d = room.against(table, e, &wall, t);
            let mut group = vec![d.clone()];
            if let Some(s) = seat {
                let se = sizes.sample_fitting(s, (e[0] * SEAT_MAX_WIDTH_FRACTION, SEAT_MAX_DEPTH_M), rng);
                let fp = d.footprint();
                let c = fp.center
                    + fp.axis_z() * (fp.half.y + rng.gen_range(SEAT_GAP_M) + se[2] * 0.5)
                    + fp.axis_x() * rng.gen_range(-SEAT_SHIFT_FRACTION..SEAT_SHIFT_FRACTION) * fp.half.x;
                group.push(Item::on_floor(
                    s,
                    se,
                    c,
                    d.yaw + PI + rng.gen_range(-SEAT_YAW_JITTER_RAD..SEAT_YAW_JITTER_RAD),
                ));
            }
            if room.add(&group, None) {
                return true;
            }
        }
    }
    false
}

/// An armchair in a corner angled to the room, with a small table beside it.
fn add_reading_corner(room: &mut Room, rng: &mut ChaCha8Rng) {
    let sizes = room.sizes;
    let chair_class = if room.kind == RoomType::Bedroom { "armchair" } else { pick(rng, &READING_CHAIRS) };
    let e = sizes.sample_fitting(chair_class, READING_CHAIR_MAX_M, rng);
    let table_class = if room.kind == RoomType::Bedroom { "table" } else { "corner_side_table" };
    for _ in 0..READING_CORNER_TRIES {
        let Some(it) = add_free_standing(room, chair_class, e, None, rng) else { continue };
        if rng.gen_bool(READING_TABLE_P) {
            let te = sizes.sample_fitting(table_class, READING_TABLE_MAX_M, rng);
            let fp = it.footprint();
            let side = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
            let c = fp.center + fp.axis_x() * side * (fp.half.x + READING_TABLE_GAP_M + te[0] * 0.5);
            room.add(&[Item::on_floor(table_class, te, c, it.yaw)], None);
        }
        return;
    }
}

/// A living or dining room (`w` × `d` bounding box): its main group, maybe a second
/// area with the other kind's group, then storage against walls and loose pieces.
fn furnish_living_dining(room: &mut Room, w: f64, d: f64, recipe: &LivingDiningRecipe, rng: &mut ChaCha8Rng) {
    let (lo, hi) = room.floor.bounds();
    let living_main = room.kind == RoomType::LivingRoom;
    let second = rng.gen_bool(recipe.second_area_p);
    // Split along the long axis when both a living and a dining area are wanted.
    let long_x = w >= d;
    let long = if long_x { w } else { d };
    let whole = Zone { lo, hi };
    let (zone_a, zone_b) = if second && long >= SPLIT_MIN_LONG_M {
        let f = rng.gen_range(SPLIT_FRACTION);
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
        livingroom::add_living_group(room, &zone_a, rng);
        if let Some(z) = zone_b {
            diningroom::add_dining_group(room, &z, rng);
        }
    } else {
        diningroom::add_dining_group(room, &zone_a, rng);
        if let Some(z) = zone_b {
            livingroom::add_living_group(room, &z, rng);
        }
    }
    // Sideboards and storage against walls, then loose pieces.
    add_wall_pieces(room, &recipe.wall_pieces, WALL_PIECE_MAX_M, rng);
    if rng.gen_bool(DESK_P) {
        let chair = pick(rng, &DESK_CHAIRS);
        add_desk_like(room, "desk", Some(chair), rng);
    }
    if rng.gen_bool(READING_CORNER_P) {
        add_reading_corner(room, rng);
    }
    add_loose_pieces(room, &LOOSE_PIECES, LOOSE_PIECE_MAX_M, rng);
    if rng.gen_bool(CEILING_LAMP_P) {
        room.hang_lamp("ceiling_lamp", whole.center(), rng);
    }
    top_up(room, &TOP_UP_CLASSES, TOP_UP_MAX_M, rng);
}
