//! The dining room recipe: its floor sizes, the numbers of the shared living/dining
//! recipe that are its own, and the dining group — a table with chairs evenly around
//! it (round tables in a circle, long tables along both sides and maybe at the heads)
//! and a pendant lamp above.

use super::{wall_pieces, LivingDiningRecipe};
use crate::synth::floorplan::FloorRecipe;
use crate::synth::placement::{pick, Item, Room, Zone};
use glam::DVec2;
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::f64::consts::{FRAC_PI_2, PI};

/// Dining room floors, metres: from a small dining room to a large hall, within the
/// ATISS limit of 12 m a side; L-shapes are common.
pub(super) const FLOOR: FloorRecipe = FloorRecipe { width_m: 3.4..9.0, depth_m: 3.0..7.2, l_shape_p: 0.3 };

/// The dining room's numbers of the shared living/dining recipe.
pub(super) const RECIPE: LivingDiningRecipe = LivingDiningRecipe {
    // Many dining rooms also have a sofa corner.
    second_area_p: 0.6,
    // Wine cabinets are commoner than in a living room.
    wall_pieces: wall_pieces(0.28),
};

/// Table sizes and layouts tried for the group; after [`CROWDED_AFTER_TRIES`] of
/// them fewer chairs are tried.
const GROUP_TRIES: usize = 8;

/// Room the table leaves along the zone's long side, metres: a chair and a
/// passage at the ends.
const TABLE_LONG_SPARE_M: f64 = 1.4;

/// Room the table leaves across the zone's short side, metres: a chair on each side.
const TABLE_SHORT_SPARE_M: f64 = 1.2;

/// Tables whose width and depth differ by less than this, metres, are made round
/// (square tables get chairs in a circle).
const ROUND_TABLE_TOLERANCE_M: f64 = 0.12;

/// Room kept around the table for the chairs before it is shifted off the zone's
/// centre, metres.
const CHAIR_ROOM_M: f64 = 0.8;

/// Share of the remaining slack the table may shift off the zone's centre: a little.
const TABLE_SHIFT_FRACTION: f64 = 0.4;

/// Largest dining chair (width, depth), metres.
const CHAIR_MAX_M: (f64, f64) = (0.65, 0.7);

/// Gap between the table's edge and a chair's front, metres: chairs pushed in.
const CHAIR_GAP_M: std::ops::Range<f64> = 0.03..0.12;

/// How many chairs stand around a round table: mostly four.
const ROUND_TABLE_CHAIRS: [(usize, f64); 4] = [(4, 0.6), (3, 0.15), (2, 0.15), (6, 0.1)];

/// A round table with this many chairs has them square to the room (at 0°, 90°,
/// ...), as four chairs are usually set; other counts start at a random angle.
const SQUARE_CHAIR_COUNT: usize = 4;

/// Table length per chair along a side, metres: a place setting.
const CHAIR_PITCH_M: f64 = 0.62;

/// Most chairs along one long side.
const MAX_CHAIRS_PER_SIDE: usize = 4;

/// Tries after which a long table gets at most [`CROWDED_CHAIRS_PER_SIDE`] chairs a
/// side, so that a group fits a tight zone.
const CROWDED_AFTER_TRIES: usize = 3;

/// Most chairs a side once crowded.
const CROWDED_CHAIRS_PER_SIDE: usize = 2;

/// Chance that both long sides are fully set; else the second gets half the chairs.
const BOTH_SIDES_FULL_P: f64 = 0.75;

/// Tables longer than this, metres, may get a chair at each head.
const HEAD_CHAIRS_MIN_LENGTH_M: f64 = 1.5;

/// Chance of head chairs on a long enough table.
const HEAD_CHAIRS_P: f64 = 0.3;

/// Fewest chairs a table keeps, else the layout is tried again.
const MIN_CHAIRS: usize = 2;

/// Chance of a pendant lamp above the table (62 % of dining areas).
const PENDANT_LAMP_P: f64 = 0.62;

/// A dining table with chairs evenly around it and a lamp above.
pub(super) fn add_dining_group(room: &mut Room, zone: &Zone, rng: &mut ChaCha8Rng) -> bool {
    let sizes = room.sizes;
    for attempt in 0..GROUP_TRIES {
        let zs = zone.size();
        let mut te = sizes.sample_fitting(
            "dining_table",
            (zs.x.max(zs.y) - TABLE_LONG_SPARE_M, zs.x.min(zs.y) - TABLE_SHORT_SPARE_M),
            rng,
        );
        let round = (te[0] - te[2]).abs() < ROUND_TABLE_TOLERANCE_M;
        if round {
            let r = te[0].max(te[2]);
            te[0] = r;
            te[2] = r;
        }
        // Long side along the zone's long axis.
        let yaw = if zs.x >= zs.y { 0.0 } else { FRAC_PI_2 } + if rng.gen_bool(0.5) { PI } else { 0.0 };
        let slack = ((zs - DVec2::new(te[0], te[2]).max(DVec2::splat(te[0].max(te[2])))) * 0.5
            - DVec2::splat(CHAIR_ROOM_M))
        .max(DVec2::ZERO);
        let c = zone.center()
            + DVec2::new(rng.gen_range(-1.0..=1.0) * slack.x, rng.gen_range(-1.0..=1.0) * slack.y)
                * TABLE_SHIFT_FRACTION;
        let table = Item::on_floor("dining_table", te, c, yaw);
        let fp = table.footprint();
        let ce = sizes.sample_fitting("dining_chair", CHAIR_MAX_M, rng);
        let gap = rng.gen_range(CHAIR_GAP_M);
        let mut chairs: Vec<Item> = Vec::new();
        let chair_at = |local: DVec2, out: DVec2| {
            let c = fp.to_world(local);
            let face = -(fp.axis_x() * out.x + fp.axis_z() * out.y);
            Item::on_floor("dining_chair", ce, c, face.x.atan2(face.y))
        };
        if round {
            let n = pick(rng, &ROUND_TABLE_CHAIRS);
            let r = fp.half.x + gap + ce[2] * 0.5;
            let off = rng.gen_range(0.0..1.0) * if n == SQUARE_CHAIR_COUNT { 0.0 } else { PI };
            for k in 0..n {
                let a = off + 2.0 * PI * k as f64 / n as f64;
                let out = DVec2::new(a.sin(), a.cos());
                chairs.push(chair_at(out * r, out));
            }
        } else {
            let per_side = ((te[0] / CHAIR_PITCH_M).floor() as usize).clamp(1, MAX_CHAIRS_PER_SIDE);
            let per_side = if attempt > CROWDED_AFTER_TRIES { per_side.min(CROWDED_CHAIRS_PER_SIDE) } else { per_side };
            let both_full = rng.gen_bool(BOTH_SIDES_FULL_P);
            for (sz, full) in [(1.0, true), (-1.0, both_full)] {
                let n = if full { per_side } else { per_side.div_ceil(2) };
                let spacing = te[0] / n as f64;
                for k in 0..n {
                    let x = -te[0] * 0.5 + spacing * (k as f64 + 0.5);
                    let out = DVec2::new(0.0, sz);
                    chairs.push(chair_at(DVec2::new(x, sz * (fp.half.y + gap + ce[2] * 0.5)), out));
                }
            }
            if te[0] > HEAD_CHAIRS_MIN_LENGTH_M && rng.gen_bool(HEAD_CHAIRS_P) {
                for sx in [1.0, -1.0] {
                    let out = DVec2::new(sx, 0.0);
                    chairs.push(chair_at(DVec2::new(sx * (fp.half.x + gap + ce[2] * 0.5), 0.0), out));
                }
            }
        }
        if !room.fits(std::slice::from_ref(&table), Some(zone)) {
            continue;
        }
        // Chairs that do not fit are left out; a table keeps at least MIN_CHAIRS.
        let mut group = vec![table.clone()];
        for ch in chairs {
            group.push(ch);
            if !room.fits(&group, Some(zone)) {
                group.pop();
            }
        }
        if group.len() < 1 + MIN_CHAIRS {
            continue;
        }
        room.commit(&group);
        if rng.gen_bool(PENDANT_LAMP_P) {
            room.hang_lamp("pendant_lamp", table.center, rng);
        }
        return true;
    }
    false
}
