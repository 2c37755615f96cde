//! The living room recipe: its floor sizes, the numbers of the shared living/dining
//! recipe that are its own, and the living group — a sofa facing a TV stand across a
//! coffee table, with side tables at the sofa's ends, armchairs turned towards the
//! coffee table and a lamp above.

use super::{wall_pieces, Lamp, LivingDiningRecipe};
use crate::synth::floorplan::FloorRecipe;
use crate::synth::placement::{add_free_standing, pick, Item, Room, Zone, WALL_GAP_M};
use glam::DVec2;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// Living room floors, metres: up to 10.5 m, within the ATISS limit of 12 m a side,
/// and at least 3.6 m deep so a sofa faces a TV across the room; L-shapes are common.
pub(super) const FLOOR: FloorRecipe = FloorRecipe { width_m: 4.2..10.5, depth_m: 3.6..8.0, l_shape_p: 0.3 };

/// The living room's numbers of the shared living/dining recipe.
pub(super) const RECIPE: LivingDiningRecipe = LivingDiningRecipe {
    // Most 3D-FRONT living rooms are LivingDiningRooms, so a dining area is likely.
    second_area_p: 0.62,
    // Wine cabinets are rarer than in a dining room.
    wall_pieces: wall_pieces(0.12),
};

/// The sofa of the group: mostly a multi-seat sofa.
const SOFAS: [(&str, f64); 4] =
    [("multi_seat_sofa", 0.6), ("l_shaped_sofa", 0.16), ("loveseat_sofa", 0.15), ("chaise_longue_sofa", 0.09)];

/// Chance of a TV stand facing the sofa.
const TV_STAND_P: f64 = 0.78;

/// Chance of a coffee table in front of the sofa.
const COFFEE_TABLE_P: f64 = 0.86;

/// Tolerance for a zone side lying on the room's bounding box (rounding only).
const ON_WALL_EPS_M: f64 = 1e-6;

/// Layouts (facing direction and sizes) tried for the group.
const GROUP_TRIES: usize = 8;

/// Width the sofa and the TV stand leave free across the zone, metres, so neither
/// runs into the side walls.
const SIDE_SPARE_M: f64 = 0.3;

/// Deepest sofa, metres: a chaise longue or L-shaped sofa's long leg.
const SOFA_MAX_DEPTH_M: f64 = 2.0;

/// Deepest TV stand, metres: a low media unit.
const TV_STAND_MAX_DEPTH_M: f64 = 0.55;

/// Room kept free beside each end of the sofa when shifting the group sideways,
/// metres (for a side table).
const SOFA_END_MARGIN_M: f64 = 0.2;

/// Share of the remaining sideways slack the group may shift off the zone's middle.
const LATERAL_SHIFT_FRACTION: f64 = 0.5;

/// Distance from the TV stand's front to the sofa's back, metres, minus the sofa's
/// depth: a comfortable viewing distance.
const VIEWING_GAP_M: std::ops::Range<f64> = 2.1..3.3;

/// Least room, metres, behind the sofa (besides the wall gap) before it is pushed
/// back against the zone's near side instead: less would be an awkward sliver.
const SOFA_BACK_MIN_ROOM_M: f64 = 0.6;

/// Widest coffee table, as a fraction of the sofa's width.
const COFFEE_TABLE_MAX_WIDTH_FRACTION: f64 = 0.8;

/// Deepest coffee table, metres.
const COFFEE_TABLE_MAX_DEPTH_M: f64 = 1.2;

/// Gap between the sofa's front and the coffee table, metres: legroom.
const COFFEE_TABLE_GAP_M: std::ops::Range<f64> = 0.3..0.5;

/// How many side tables stand at the sofa's ends.
const SIDE_TABLE_COUNTS: [(usize, f64); 3] = [(0, 0.35), (1, 0.35), (2, 0.3)];

/// Chance that a side table is a corner side table rather than a round end table.
const CORNER_SIDE_TABLE_P: f64 = 0.75;

/// Largest side table (width, depth), metres.
const SIDE_TABLE_MAX_M: (f64, f64) = (0.7, 0.7);

/// Gap between the sofa's end and a side table, metres.
const SIDE_TABLE_GAP_M: f64 = 0.05;

/// Without a coffee table the armchairs gather around a point this far in front of
/// the sofa, metres: where the coffee table would stand.
const NO_TABLE_ANCHOR_M: f64 = 0.8;

/// Half-width of that missing coffee table, metres, which sets how far apart the
/// armchairs stand.
const NO_TABLE_HALF_WIDTH_M: f64 = 0.4;

/// How many armchairs stand beside the coffee table.
const ARMCHAIR_COUNTS: [(usize, f64); 3] = [(0, 0.42), (1, 0.33), (2, 0.25)];

/// The class of each armchair.
const ARMCHAIRS: [(&str, f64); 3] = [("armchair", 0.65), ("lounge_chair", 0.25), ("loveseat_sofa", 0.1)];

/// Largest armchair (width, depth), metres: a loveseat at most.
const ARMCHAIR_MAX_M: (f64, f64) = (1.8, 1.0);

/// Gap between the coffee table's side and an armchair's front, metres.
const ARMCHAIR_GAP_M: std::ops::Range<f64> = 0.35..0.6;

/// Chance of a stool somewhere in the zone.
const STOOL_P: f64 = 0.1;

/// Largest stool (width, depth), metres.
const STOOL_MAX_M: (f64, f64) = (0.6, 0.6);

/// The lamp of the group: a pendant above the coffee table, a ceiling lamp at the
/// zone's centre, or none.
const LAMPS: [(Lamp, f64); 3] = [(Lamp::Pendant, 0.35), (Lamp::Ceiling, 0.4), (Lamp::None, 0.25)];

/// Sofa facing a TV stand across a coffee table, with armchairs and side tables.
pub(super) fn add_living_group(room: &mut Room, zone: &Zone, rng: &mut ChaCha8Rng) -> bool {
    let sizes = room.sizes;
    let sofa_class = pick(rng, &SOFAS);
    let with_tv = rng.gen_bool(TV_STAND_P);
    let with_ct = rng.gen_bool(COFFEE_TABLE_P);
    // The sofa faces along `n`; the TV stands against the zone side it faces, which
    // must be a wall of the room (not the line between a living and a dining area).
    let (flo, fhi) = room.floor.bounds();
    let facing: Vec<DVec2> = [DVec2::X, -DVec2::X, DVec2::Y, -DVec2::Y]
        .into_iter()
        .filter(|n| {
            let far = (zone.center() + *n * (zone.size().dot(n.abs()) * 0.5)).dot(*n);
            let wall = if n.x + n.y > 0.0 { fhi.dot(*n) } else { flo.dot(*n) };
            (far - wall).abs() < ON_WALL_EPS_M
        })
        .collect();
    for _ in 0..GROUP_TRIES {
        let n = facing[rng.gen_range(0..facing.len())];
        let lateral = DVec2::new(-n.y, n.x);
        let zsize = zone.size();
        let depth_avail = if n.x.abs() > 0.5 { zsize.x } else { zsize.y };
        let width_avail = if n.x.abs() > 0.5 { zsize.y } else { zsize.x };
        let sofa_e = sizes.sample_fitting(sofa_class, (width_avail - SIDE_SPARE_M, SOFA_MAX_DEPTH_M), rng);
        let tv_e = sizes.sample_fitting("tv_stand", (width_avail - SIDE_SPARE_M, TV_STAND_MAX_DEPTH_M), rng);
        let yaw = n.x.atan2(n.y);
        let far = zone.center() + n * (depth_avail * 0.5);
        let near = zone.center() - n * (depth_avail * 0.5);
        let lat_slack = ((width_avail - sofa_e[0]) * 0.5 - SOFA_END_MARGIN_M).max(0.0);
        let lat = lateral * rng.gen_range(-lat_slack..=lat_slack) * LATERAL_SHIFT_FRACTION;
        let tv_c = far - n * (tv_e[2] * 0.5 + WALL_GAP_M) + lat;
        let tv_front = far - n * (tv_e[2] + WALL_GAP_M);
        let gap = rng.gen_range(VIEWING_GAP_M);
        let sofa_back_max = (tv_front - near).dot(n) - gap - sofa_e[2];
        let sofa_c = if sofa_back_max <= WALL_GAP_M + SOFA_BACK_MIN_ROOM_M {
            near + n * (sofa_e[2] * 0.5 + WALL_GAP_M) + lat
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
            let ct_e = sizes.sample_fitting(
                "coffee_table",
                (sofa_e[0] * COFFEE_TABLE_MAX_WIDTH_FRACTION, COFFEE_TABLE_MAX_DEPTH_M),
                rng,
            );
            let c = sofa_front + n * (rng.gen_range(COFFEE_TABLE_GAP_M) + ct_e[2] * 0.5);
            let it = Item::on_floor("coffee_table", ct_e, c, yaw);
            group.push(it.clone());
            ct = Some(it);
        }
        if !room.fits(&group, Some(zone)) {
            continue;
        }
        room.commit(&group);
        // Side tables at the sofa's ends.
        let n_side = pick(rng, &SIDE_TABLE_COUNTS);
        for k in 0..n_side {
            let class = if rng.gen_bool(CORNER_SIDE_TABLE_P) { "corner_side_table" } else { "round_end_table" };
            let e = sizes.sample_fitting(class, SIDE_TABLE_MAX_M, rng);
            let side = if k == 0 { 1.0 } else { -1.0 };
            let c = sofa_c + lateral * side * (sofa_e[0] * 0.5 + SIDE_TABLE_GAP_M + e[0] * 0.5)
                - n * (sofa_e[2] * 0.5 - e[2] * 0.5);
            room.add(&[Item::on_floor(class, e, c, yaw)], Some(zone));
        }
        // Armchairs beside the coffee table, turned towards it.
        let anchor = ct
            .as_ref()
            .map(|c| (c.center, c.ext[0] * 0.5))
            .unwrap_or((sofa_front + n * NO_TABLE_ANCHOR_M, NO_TABLE_HALF_WIDTH_M));
        let n_arm = pick(rng, &ARMCHAIR_COUNTS);
        let first_side = if rng.gen_bool(0.5) { 1.0 } else { -1.0 };
        for k in 0..n_arm {
            let class = pick(rng, &ARMCHAIRS);
            let e = sizes.sample_fitting(class, ARMCHAIR_MAX_M, rng);
            let side = if k == 0 { first_side } else { -first_side };
            let c = anchor.0 + lateral * side * (anchor.1 + rng.gen_range(ARMCHAIR_GAP_M) + e[2] * 0.5);
            let face = -lateral * side;
            room.add(&[Item::on_floor(class, e, c, face.x.atan2(face.y))], Some(zone));
        }
        if rng.gen_bool(STOOL_P) {
            let e = sizes.sample_fitting("stool", STOOL_MAX_M, rng);
            add_free_standing(room, "stool", e, Some(zone), rng);
        }
        match pick(rng, &LAMPS) {
            Lamp::Pendant => {
                room.hang_lamp("pendant_lamp", anchor.0, rng);
            }
            Lamp::Ceiling => {
                room.hang_lamp("ceiling_lamp", zone.center(), rng);
            }
            Lamp::None => {}
        }
        return true;
    }
    false
}
