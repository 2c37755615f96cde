//! Floor plans: a rectangle or an L-shape centred on its bounding box, its walls, the
//! ceiling height and the one door, which together make the empty room the recipes
//! furnish. The room type's sizes come from its recipe ([`FloorRecipe`]).

use super::placement::{Room, Wall};
use super::SizeSampler;
use glam::DVec2;
use hierrel_scene::{Door, FloorPlan, RoomType};
use rand::Rng;
use rand_chacha::ChaCha8Rng;
use std::ops::Range;

/// Size of the notch cut out of an L-shaped floor, as a fraction of the floor's
/// width (and, drawn separately, depth): a quarter is a clear L, over ~40 % would
/// leave too thin a leg to furnish.
const NOTCH_FRACTION: Range<f64> = 0.25..0.42;

/// Ceiling height, metres: the usual range of residential ceilings.
const CEILING_HEIGHT_M: Range<f64> = 2.6..3.0;

/// Door width, metres: single interior doors.
const DOOR_WIDTH_M: Range<f64> = 0.8..0.95;

/// How much longer than the door its wall must be: room for [`DOOR_CORNER_GAP_M`]
/// on both sides with some play.
const DOOR_WALL_SPARE_M: f64 = 0.5;

/// Least distance between the door and a corner, so its frame fits.
const DOOR_CORNER_GAP_M: f64 = 0.2;

/// The floor sizes of a room type.
pub(crate) struct FloorRecipe {
    /// Width along x, metres.
    pub(crate) width_m: Range<f64>,
    /// Depth along z, metres.
    pub(crate) depth_m: Range<f64>,
    /// Chance that the floor is an L-shape rather than a rectangle.
    pub(crate) l_shape_p: f64,
}

/// A floor plan: a rectangle or an L-shape centred on its bounding box; also returns
/// the bounding box's width and depth.
fn make_floor(recipe: FloorRecipe, rng: &mut ChaCha8Rng) -> (Vec<DVec2>, f64, f64) {
    let (w, d) = (rng.gen_range(recipe.width_m), rng.gen_range(recipe.depth_m));
    let (hw, hd) = (w * 0.5, d * 0.5);
    let rect = vec![DVec2::new(-hw, -hd), DVec2::new(hw, -hd), DVec2::new(hw, hd), DVec2::new(-hw, hd)];
    if rng.gen_bool(recipe.l_shape_p) {
        // Remove a corner notch; rotate the vertex list so the notch is at a random corner.
        let nw = w * rng.gen_range(NOTCH_FRACTION);
        let nd = d * rng.gen_range(NOTCH_FRACTION);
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

/// The polygon's edges as walls, each with its inward normal.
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

/// An empty room of `kind` with a floor drawn from `recipe`, a ceiling height and
/// one door (on a wall long enough, away from the corners) whose clearance is
/// reserved; also returns the floor's bounding-box width and depth.
pub(crate) fn empty_room<'s>(
    kind: RoomType,
    recipe: FloorRecipe,
    rng: &mut ChaCha8Rng,
    sizes: &'s SizeSampler<'s>,
) -> (Room<'s>, f64, f64) {
    let (poly, w, d) = make_floor(recipe, rng);
    let walls = walls_of(&poly);
    let height = rng.gen_range(CEILING_HEIGHT_M);
    let door_w = rng.gen_range(DOOR_WIDTH_M);
    let candidates: Vec<&Wall> = walls.iter().filter(|w| w.len() >= door_w + DOOR_WALL_SPARE_M).collect();
    let wall = candidates[rng.gen_range(0..candidates.len())];
    let t = rng.gen_range(door_w * 0.5 + DOOR_CORNER_GAP_M..=wall.len() - door_w * 0.5 - DOOR_CORNER_GAP_M);
    let c = wall.a + wall.dir() * t;
    let door = Door {
        center: [c.x as f32, c.y as f32],
        width: door_w as f32,
        inward: [wall.inward.x as f32, wall.inward.y as f32],
    };
    let room = Room {
        kind,
        floor: FloorPlan::from_polygon(&poly),
        walls,
        height,
        reserved: vec![door.clearance_zone()],
        door,
        objects: Vec::new(),
        sizes,
    };
    (room, w, d)
}
