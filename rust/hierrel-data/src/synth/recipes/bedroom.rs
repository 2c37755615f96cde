//! The bedroom recipe: the bed against a wall with nightstands flanking its head and
//! its foot kept walkable, a lamp, wardrobes with their doors' swing kept free, a TV
//! stand facing the bed, desk and dressing table with their seats, storage against
//! walls and a few loose pieces.

use super::{add_desk_like, add_reading_corner, Lamp};
use crate::synth::floorplan::FloorRecipe;
use crate::synth::placement::{
    add_loose_pieces, add_wall_pieces, front_zone, pick, top_up, Item, Room, Wall, CLEARANCE_MIN_ON_FLOOR, WALL_SPARE_M,
};
use hierrel_scene::geometry::OrientedBox;
use rand::Rng;
use rand_chacha::ChaCha8Rng;

/// Bedroom floors, metres: just under the ATISS limit of 6 m a side, and at least
/// 2.9 m so a double bed and its clearance fit; L-shapes are rarer than in living
/// rooms.
pub(super) const FLOOR: FloorRecipe = FloorRecipe { width_m: 3.0..5.9, depth_m: 2.9..5.6, l_shape_p: 0.2 };

/// The bed: mostly a double bed, as in 3D-FRONT.
const BEDS: [(&str, f64); 3] = [("double_bed", 0.8), ("single_bed", 0.12), ("kids_bed", 0.08)];

/// Nightstands beside a double bed: usually a pair.
const DOUBLE_BED_NIGHTSTANDS: [(usize, f64); 3] = [(2, 0.7), (1, 0.2), (0, 0.1)];

/// Nightstands beside a single or kids bed: at most one.
const SINGLE_BED_NIGHTSTANDS: [(usize, f64); 2] = [(1, 0.55), (0, 0.45)];

/// Bed sizes (each with its nightstands) tried before the room goes without a bed
/// (and is drawn again).
const BED_SIZE_TRIES: usize = 4;

/// Positions tried along each wall for the bed.
const BED_SLOT_TRIES: usize = 4;

/// Largest nightstand (width, depth), metres.
const NIGHTSTAND_MAX_M: (f64, f64) = (0.65, 0.55);

/// Wall length reserved per nightstand besides its width, metres: its gap to the bed
/// ([`NIGHTSTAND_GAP_M`]) and a little more.
const NIGHTSTAND_SPAN_GAP_M: f64 = 0.06;

/// Gap kept between the bed group and the wall's ends when shifting it off the
/// wall's middle, metres.
const BED_CORNER_GAP_M: f64 = 0.05;

/// Share of the slack the bed may shift off the wall's middle: beds are mostly
/// centred on their wall.
const BED_SHIFT_FRACTION: f64 = 0.6;

/// Gap between the bed and a nightstand, metres.
const NIGHTSTAND_GAP_M: std::ops::Range<f64> = 0.02..0.08;

/// Depth kept walkable at the foot of the bed, metres.
const BED_FOOT_CLEAR_M: f64 = 0.45;

/// Chance of a stool at the end of a double bed.
const BED_END_STOOL_P: f64 = 0.12;

/// Widest bed-end stool, as a fraction of the bed's width.
const BED_END_STOOL_MAX_WIDTH_FRACTION: f64 = 0.8;

/// Deepest bed-end stool, metres.
const BED_END_STOOL_MAX_DEPTH_M: f64 = 0.6;

/// Gap between the foot of the bed and its stool, metres.
const BED_END_STOOL_GAP_M: f64 = 0.08;

/// The bedroom's lamp: a pendant above the bed, a ceiling lamp at the room centre,
/// or none (pendant lamps are 0.61 a room in 3D-FRONT bedrooms).
const LAMPS: [(Lamp, f64); 3] = [(Lamp::Pendant, 0.6), (Lamp::Ceiling, 0.25), (Lamp::None, 0.15)];

/// How many wardrobes (0.77 a room in 3D-FRONT bedrooms).
const WARDROBE_COUNTS: [(usize, f64); 3] = [(1, 0.62), (2, 0.08), (0, 0.3)];

/// Largest wardrobe (width, depth), metres.
const WARDROBE_MAX_M: (f64, f64) = (2.6, 0.7);

/// Depth kept free in front of a wardrobe for its doors' swing, metres.
const WARDROBE_SWING_M: f64 = 0.55;

/// Chance of a TV stand.
const TV_STAND_P: f64 = 0.28;

/// Largest TV stand (width, depth), metres.
const TV_STAND_MAX_M: (f64, f64) = (2.0, 0.5);

/// A wall faces the bed when its inward normal and the bed's facing direction have
/// a cosine below this: opposite, up to rounding.
const FACING_WALL_MAX_COS: f64 = -0.99;

/// Gap the TV stand keeps from the ends of the wall facing the bed, metres.
const TV_STAND_END_GAP_M: f64 = 0.02;

/// Chance of a desk with a chair.
const DESK_P: f64 = 0.3;

/// Chance of a dressing table.
const DRESSING_TABLE_P: f64 = 0.24;

/// The seat at a dressing table, if any.
const DRESSING_SEATS: [(Option<&str>, f64); 3] = [(Some("dressing_chair"), 0.6), (Some("stool"), 0.25), (None, 0.15)];

/// Chance of a children's cabinet beside a kids bed ...
const KIDS_CHILDREN_CABINET_P: f64 = 0.55;

/// ... and beside any other bed (or none).
const CHILDREN_CABINET_P: f64 = 0.04;

/// Front clearance of a children's cabinet, metres: room to open it.
const CHILDREN_CABINET_CLEAR_M: f64 = 0.4;

/// Storage and small pieces against walls, `(class, probability, front clearance
/// m)`, drawn in this order after the children's cabinet.
const WALL_PIECES: [(&str, f64, f64); 6] = [
    ("cabinet", 0.22, 0.4),
    ("bookshelf", 0.12, 0.4),
    ("shelf", 0.12, 0.3),
    ("sofa", 0.05, 0.5),
    ("table", 0.07, 0.0),
    ("chair", 0.06, 0.0),
];

/// Largest wall piece (width, depth), metres.
const WALL_PIECE_MAX_M: (f64, f64) = (2.2, 0.9);

/// Chance of a reading corner.
const READING_CORNER_P: f64 = 0.1;

/// Loose pieces `(class, probability)` placed free somewhere, both rare.
const LOOSE_PIECES: [(&str, f64); 2] = [("stool", 0.05), ("coffee_table", 0.03)];

/// Largest loose piece (width, depth), metres.
const LOOSE_PIECE_MAX_M: (f64, f64) = (1.2, 0.8);

/// Wall pieces that top up a tiny bedroom to three objects, in order.
const TOP_UP_CLASSES: [&str; 4] = ["nightstand", "cabinet", "wardrobe", "shelf"];

/// Largest top-up piece (width, depth), metres: small enough for a tiny room.
const TOP_UP_MAX_M: (f64, f64) = (1.2, 0.6);

/// Furnishes a bedroom.
pub(super) fn furnish_bedroom(room: &mut Room, rng: &mut ChaCha8Rng) {
    let sizes = room.sizes;
    // 1. The bed against a wall, nightstands flanking its head.
    let bed_class = pick(rng, &BEDS);
    let n_night = match bed_class {
        "double_bed" => pick(rng, &DOUBLE_BED_NIGHTSTANDS),
        _ => pick(rng, &SINGLE_BED_NIGHTSTANDS),
    };
    let mut bed: Option<Item> = None;
    let mut foot: Option<OrientedBox> = None;
    'bed: for _ in 0..BED_SIZE_TRIES {
        let ext = sizes.sample(bed_class, rng);
        let ns: Vec<[f64; 3]> =
            (0..n_night).map(|_| sizes.sample_fitting("nightstand", NIGHTSTAND_MAX_M, rng)).collect();
        let span = ext[0] + ns.iter().map(|e| e[0] + NIGHTSTAND_SPAN_GAP_M).sum::<f64>();
        for wall in room.walls_shuffled(rng, span + WALL_SPARE_M) {
            for _ in 0..BED_SLOT_TRIES {
                let mid = wall.len() * 0.5;
                let slack = (wall.len() - span) * 0.5 - BED_CORNER_GAP_M;
                let t = mid + if slack > 0.0 { rng.gen_range(-slack..=slack) * BED_SHIFT_FRACTION } else { 0.0 };
                let b = room.against(bed_class, ext, &wall, t);
                let mut group = vec![b.clone()];
                let gap = rng.gen_range(NIGHTSTAND_GAP_M);
                let first_side = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
                for (k, e) in ns.iter().enumerate() {
                    let side = if k == 0 { first_side } else { -first_side };
                    let tt = t + side * (ext[0] * 0.5 + gap + e[0] * 0.5);
                    group.push(room.against("nightstand", *e, &wall, tt));
                }
                // Keep the foot of the bed walkable.
                let f = front_zone(&b, BED_FOOT_CLEAR_M);
                if f.as_ref().is_some_and(|f| room.floor.inside_fraction(f) < CLEARANCE_MIN_ON_FLOOR) {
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
        if b.class == "double_bed" && rng.gen_bool(BED_END_STOOL_P) {
            let e = sizes.sample_fitting(
                "stool",
                (b.ext[0] * BED_END_STOOL_MAX_WIDTH_FRACTION, BED_END_STOOL_MAX_DEPTH_M),
                rng,
            );
            let fp = b.footprint();
            let c = fp.center + fp.axis_z() * (fp.half.y + BED_END_STOOL_GAP_M + e[2] * 0.5);
            room.add(&[Item::on_floor("stool", e, c, b.yaw)], None);
        }
        room.reserved.extend(foot);
        // 2. Lamp above the bed or at the room centre.
        match pick(rng, &LAMPS) {
            Lamp::Pendant => {
                room.hang_lamp("pendant_lamp", b.center, rng);
            }
            Lamp::Ceiling => {
                let (lo, hi) = room.floor.bounds();
                room.hang_lamp("ceiling_lamp", (lo + hi) * 0.5, rng);
            }
            Lamp::None => {}
        }
    }
    // 3. Wardrobes against walls, doors' swing kept free.
    let n_wardrobe = pick(rng, &WARDROBE_COUNTS);
    for _ in 0..n_wardrobe {
        let e = sizes.sample_fitting("wardrobe", WARDROBE_MAX_M, rng);
        room.add_against_wall("wardrobe", e, WARDROBE_SWING_M, None, rng);
    }
    // 4. TV stand facing the bed.
    if let (Some(b), true) = (&bed, rng.gen_bool(TV_STAND_P)) {
        let e = sizes.sample_fitting("tv_stand", TV_STAND_MAX_M, rng);
        let facing: Vec<Wall> =
            room.walls.iter().filter(|w| w.inward.dot(b.footprint().axis_z()) < FACING_WALL_MAX_COS).copied().collect();
        let mut placed = false;
        for wall in facing {
            let t = (b.center - wall.a).dot(wall.dir());
            if t - e[0] * 0.5 > TV_STAND_END_GAP_M && t + e[0] * 0.5 < wall.len() - TV_STAND_END_GAP_M {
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
    if rng.gen_bool(DESK_P) {
        add_desk_like(room, "desk", Some("chair"), rng);
    }
    // 6. Dressing table with a dressing chair or stool.
    if rng.gen_bool(DRESSING_TABLE_P) {
        let seat = pick(rng, &DRESSING_SEATS);
        add_desk_like(room, "dressing_table", seat, rng);
    }
    // 7. Cabinets and shelves against walls (a children's cabinet first, likely
    // beside a kids bed), and a few loose pieces.
    let kids = bed.as_ref().is_some_and(|b| b.class == "kids_bed");
    let children_p = if kids { KIDS_CHILDREN_CABINET_P } else { CHILDREN_CABINET_P };
    add_wall_pieces(room, &[("children_cabinet", children_p, CHILDREN_CABINET_CLEAR_M)], WALL_PIECE_MAX_M, rng);
    add_wall_pieces(room, &WALL_PIECES, WALL_PIECE_MAX_M, rng);
    if rng.gen_bool(READING_CORNER_P) {
        add_reading_corner(room, rng);
    }
    // 8. Loose stool or coffee table somewhere free.
    add_loose_pieces(room, &LOOSE_PIECES, LOOSE_PIECE_MAX_M, rng);
    // 9. Top up tiny rooms to three objects.
    top_up(room, &TOP_UP_CLASSES, TOP_UP_MAX_M, rng);
}
