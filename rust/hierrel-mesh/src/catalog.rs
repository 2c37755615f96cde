//! The procedural furniture catalogue: several distinct variants per class, each a
//! set of solid parts with materials, in the unit box (see [`crate::shapes`]).
//! Proportions are relative: a model is scaled to the object's box on export,
//! so a part's share of the box is what the designer chooses here.

use crate::shapes::Shape;

/// Materials of the catalogue: name, base colour (linear RGBA), metallic, roughness.
pub const MATERIALS: [(&str, [f32; 4], f32, f32); 10] = [
    ("wood_light", [0.72, 0.55, 0.36, 1.0], 0.0, 0.6),
    ("wood_dark", [0.30, 0.19, 0.11, 1.0], 0.0, 0.55),
    ("fabric_grey", [0.45, 0.46, 0.48, 1.0], 0.0, 0.95),
    ("fabric_beige", [0.80, 0.72, 0.60, 1.0], 0.0, 0.95),
    ("fabric_blue", [0.20, 0.30, 0.50, 1.0], 0.0, 0.95),
    ("metal", [0.75, 0.75, 0.78, 1.0], 1.0, 0.3),
    ("white", [0.92, 0.92, 0.90, 1.0], 0.0, 0.5),
    ("black", [0.06, 0.06, 0.06, 1.0], 0.0, 0.4),
    ("glass", [0.80, 0.90, 0.95, 0.35], 0.0, 0.05),
    ("linen", [0.95, 0.94, 0.90, 1.0], 0.0, 0.9),
];

/// Index into [`MATERIALS`] of light wood.
pub const WOOD_L: usize = 0;
/// Index into [`MATERIALS`] of dark wood.
pub const WOOD_D: usize = 1;
/// Index into [`MATERIALS`] of grey fabric.
pub const GREY: usize = 2;
/// Index into [`MATERIALS`] of beige fabric.
pub const BEIGE: usize = 3;
/// Index into [`MATERIALS`] of blue fabric.
pub const BLUE: usize = 4;
/// Index into [`MATERIALS`] of metal (metallic 1).
pub const METAL: usize = 5;
/// Index into [`MATERIALS`] of white.
pub const WHITE: usize = 6;
/// Index into [`MATERIALS`] of black.
pub const BLACK: usize = 7;
/// Index into [`MATERIALS`] of translucent glass (alpha 0.35, exported with alpha blending).
pub const GLASS: usize = 8;
/// Index into [`MATERIALS`] of off-white linen (bedding).
pub const LINEN: usize = 9;

/// A part: a solid and its material index into [`MATERIALS`].
pub type Part = (Shape, usize);

fn c(min: [f32; 3], max: [f32; 3], m: usize) -> Part {
    (Shape::cuboid(min, max), m)
}

fn cyl(x: f32, y: f32, z: f32, h: f32, r0: f32, r1: f32, m: usize) -> Part {
    (Shape::cylinder([x, y, z], h, r0, r1), m)
}

/// Four square legs of width `w` from y = 0 to `h`, inset by `inset`.
fn legs(h: f32, w: f32, inset: f32, m: usize) -> Vec<Part> {
    let (a, b) = (-0.5 + inset, 0.5 - inset - w);
    [(a, a), (a, b), (b, a), (b, b)].iter().map(|&(x, z)| c([x, 0.0, z], [x + w, h, z + w], m)).collect()
}

fn bed(headboard: bool, footboard: bool, rails: bool, frame: usize, cover: usize) -> Vec<Part> {
    let mut p = vec![c([-0.5, 0.08, -0.5], [0.5, 0.32, 0.5], frame), c([-0.47, 0.32, -0.45], [0.47, 0.5, 0.48], cover)];
    p.extend(legs(0.08, 0.06, 0.0, frame));
    p.extend(bed_ends(headboard, footboard, rails, frame));
    p
}

/// An upholstered bed: a base down to the floor and a thick padded headboard.
fn bed_upholstered(cover: usize) -> Vec<Part> {
    let mut p = vec![c([-0.5, 0.0, -0.5], [0.5, 0.32, 0.5], GREY), c([-0.47, 0.32, -0.3], [0.47, 0.5, 0.48], cover)];
    p.push(c([-0.5, 0.0, -0.5], [0.5, 1.0, -0.3], GREY));
    p
}

fn bed_ends(headboard: bool, footboard: bool, rails: bool, frame: usize) -> Vec<Part> {
    let mut p = Vec::new();
    if headboard {
        p.push(c([-0.5, 0.0, -0.5], [0.5, 1.0, -0.45], frame));
    }
    if footboard {
        p.push(c([-0.5, 0.0, 0.4], [0.5, if rails { 1.0 } else { 0.62 }, 0.5], frame));
    }
    if rails {
        p.push(c([-0.5, 0.5, -0.2], [-0.46, 0.75, 0.45], frame));
        p.push(c([0.46, 0.5, -0.2], [0.5, 0.75, 0.45], frame));
    }
    p.push(c([-0.4, 0.5, -0.44], [-0.05, 0.58, -0.3], LINEN));
    p.push(c([0.05, 0.5, -0.44], [0.4, 0.58, -0.3], LINEN));
    p
}

/// A seat: legs or a block base, a seat, an optional back of relative height, arms.
fn seat(back: f32, arms: bool, block: bool, frame: usize, cushion: usize) -> Vec<Part> {
    let seat_y = 0.45;
    let mut p = if block {
        vec![c([-0.5, 0.0, -0.5], [0.5, seat_y - 0.08, 0.5], frame)]
    } else {
        legs(seat_y - 0.06, 0.08, 0.02, frame)
    };
    p.push(c([-0.5, seat_y - 0.08, -0.5], [0.5, seat_y, 0.5], cushion));
    if back > 0.0 {
        p.push(c([-0.5, seat_y, -0.5], [0.5, (seat_y + back).min(1.0), -0.38], cushion));
    }
    if arms {
        p.push(c([-0.5, seat_y, -0.5], [-0.4, 0.7, 0.5], frame));
        p.push(c([0.4, seat_y, -0.5], [0.5, 0.7, 0.5], frame));
    }
    p
}

fn sofa(arms: bool, l_shape: bool, chaise: bool, fabric: usize) -> Vec<Part> {
    sofa_back(arms, l_shape, chaise, 1.0, fabric)
}

fn sofa_back(arms: bool, l_shape: bool, chaise: bool, back: f32, fabric: usize) -> Vec<Part> {
    let mut p = vec![c([-0.5, 0.0, -0.5], [0.5, 0.12, 0.5], BLACK), c([-0.5, 0.12, -0.5], [0.5, 0.45, 0.5], fabric)];
    p.push(c([-0.5, 0.45, -0.5], [0.5, back, -0.25], fabric));
    if arms {
        p.push(c([-0.5, 0.45, -0.25], [-0.42, 0.72, 0.5], fabric));
        p.push(c([0.42, 0.45, -0.25], [0.5, 0.72, 0.5], fabric));
    }
    if l_shape {
        // The chaise wing: seat extends along +z on one side; the rest of the front is lower.
        p[1] = c([-0.5, 0.12, -0.5], [0.5, 0.45, 0.0], fabric);
        p.push(c([0.05, 0.12, 0.0], [0.5, 0.45, 0.5], fabric));
    }
    if chaise {
        p.push(c([-0.5, 0.45, -0.25], [-0.3, 0.85, 0.2], fabric));
    }
    for k in 0..3 {
        let x0 = -0.42 + k as f32 * 0.28;
        p.push(c([x0, 0.45, -0.25], [x0 + 0.26, 0.52, 0.4], fabric));
    }
    p
}

/// Tables: a top, and four legs, a pedestal, or side panels.
fn table(round: bool, support: u8, top_m: usize, leg_m: usize) -> Vec<Part> {
    let mut p = Vec::new();
    if round {
        p.push(cyl(0.0, 0.93, 0.0, 0.07, 0.5, 0.5, top_m));
    } else {
        p.push(c([-0.5, 0.93, -0.5], [0.5, 1.0, 0.5], top_m));
    }
    match support {
        0 => p.extend(legs(0.93, 0.07, if round { 0.18 } else { 0.03 }, leg_m)),
        1 => {
            p.push(cyl(0.0, 0.0, 0.0, 0.05, 0.3, 0.3, leg_m));
            p.push(cyl(0.0, 0.05, 0.0, 0.88, 0.07, 0.07, leg_m));
        }
        _ => {
            p.push(c([-0.5, 0.0, -0.45], [-0.44, 0.93, 0.45], leg_m));
            p.push(c([0.44, 0.0, -0.45], [0.5, 0.93, 0.45], leg_m));
        }
    }
    p
}

/// Storage: a carcass with `cols` door or drawer fronts, optional legs, open shelves
/// (no front) or glass doors.
fn storage(cols: usize, rows: usize, legged: bool, open: bool, glass: bool, body: usize, front: usize) -> Vec<Part> {
    let y0 = if legged { 0.12 } else { 0.0 };
    let mut p = if legged { legs(y0, 0.05, 0.03, METAL) } else { Vec::new() };
    if open {
        p.push(c([-0.5, y0, -0.5], [0.5, y0 + 0.03, 0.5], body));
        p.push(c([-0.5, 0.97, -0.5], [0.5, 1.0, 0.5], body));
        p.push(c([-0.5, y0, -0.5], [-0.47, 1.0, 0.5], body));
        p.push(c([0.47, y0, -0.5], [0.5, 1.0, 0.5], body));
        p.push(c([-0.5, y0, -0.5], [0.5, 1.0, -0.46], body));
        for r in 1..rows {
            let y = y0 + (1.0 - y0) * r as f32 / rows as f32;
            p.push(c([-0.47, y - 0.015, -0.46], [0.47, y + 0.015, 0.5], body));
        }
        return p;
    }
    p.push(c([-0.5, y0, -0.5], [0.5, 1.0, 0.44], body));
    let fm = if glass { GLASS } else { front };
    for i in 0..cols {
        for r in 0..rows {
            let (x0, x1) = (-0.49 + i as f32 / cols as f32 * 0.98, -0.49 + (i + 1) as f32 / cols as f32 * 0.98 - 0.01);
            let (ya, yb) = (
                y0 + 0.01 + (1.0 - y0) * r as f32 / rows as f32,
                y0 + (1.0 - y0) * (r + 1) as f32 / rows as f32 - 0.01,
            );
            p.push(c([x0, ya, 0.44], [x1, yb, 0.5], fm));
        }
    }
    p
}

/// A pendant: cord, canopy and a shade — 0 wide cone, 1 drum, 2 bowl opening upwards.
fn pendant(shade: u8, m: usize) -> Vec<Part> {
    let mut p = vec![cyl(0.0, 0.6, 0.0, 0.4, 0.02, 0.02, BLACK), cyl(0.0, 0.95, 0.0, 0.05, 0.15, 0.15, BLACK)];
    match shade {
        0 => p.push(cyl(0.0, 0.25, 0.0, 0.35, 0.5, 0.12, m)),
        1 => p.push(cyl(0.0, 0.2, 0.0, 0.4, 0.32, 0.32, m)),
        _ => {
            p.push(cyl(0.0, 0.0, 0.0, 0.6, 0.12, 0.5, m));
            p[0] = cyl(0.0, 0.6, 0.0, 0.4, 0.02, 0.02, BLACK);
        }
    }
    if shade < 2 {
        p.push(cyl(0.0, 0.0, 0.0, 0.25, 0.06, 0.02, WHITE));
    }
    p
}

/// A leaning ladder shelf: side rails and boards that get shallower with height.
fn ladder_shelf(m: usize) -> Vec<Part> {
    let mut p = vec![c([-0.5, 0.0, -0.5], [-0.45, 1.0, 0.5], m), c([0.45, 0.0, -0.5], [0.5, 1.0, 0.5], m)];
    for k in 0..5 {
        let y = k as f32 * 0.22;
        let depth = 1.0 - k as f32 * 0.2;
        p.push(c([-0.45, y, -0.5], [0.45, y + 0.03, -0.5 + depth], m));
    }
    p
}

fn ceiling_lamp(square: bool, m: usize) -> Vec<Part> {
    if square {
        vec![c([-0.5, 0.0, -0.5], [0.5, 0.7, 0.5], m), c([-0.3, 0.7, -0.3], [0.3, 1.0, 0.3], METAL)]
    } else {
        vec![cyl(0.0, 0.0, 0.0, 0.7, 0.4, 0.5, m), cyl(0.0, 0.7, 0.0, 0.3, 0.2, 0.2, METAL)]
    }
}

fn stool(round: bool, m: usize) -> Vec<Part> {
    if round {
        vec![
            cyl(0.0, 0.85, 0.0, 0.15, 0.5, 0.5, m),
            cyl(0.0, 0.0, 0.0, 0.85, 0.1, 0.1, METAL),
            cyl(0.0, 0.0, 0.0, 0.04, 0.4, 0.4, METAL),
        ]
    } else {
        let mut p = legs(0.8, 0.1, 0.0, WOOD_D);
        p.push(c([-0.5, 0.8, -0.5], [0.5, 1.0, 0.5], m));
        p
    }
}

fn desk(drawers: bool, m: usize) -> Vec<Part> {
    let mut p = table(false, if drawers { 2 } else { 0 }, m, m);
    if drawers {
        p.push(c([0.15, 0.55, -0.45], [0.44, 0.93, 0.5], m));
        p.push(c([0.16, 0.57, 0.5], [0.43, 0.91, 0.51], WHITE));
    }
    p
}

fn dressing_table(mirror: bool) -> Vec<Part> {
    let mut p = vec![c([-0.5, 0.0, -0.5], [0.5, 0.55, 0.5], WHITE), c([-0.48, 0.3, 0.5], [0.48, 0.53, 0.51], WOOD_L)];
    if mirror {
        p.push(c([-0.35, 0.55, -0.5], [0.35, 1.0, -0.42], GLASS));
    } else {
        p.push(c([-0.5, 0.55, -0.5], [0.5, 0.7, -0.3], WHITE));
    }
    p
}

fn tv_stand(legged: bool, m: usize) -> Vec<Part> {
    let mut p = storage(3, 1, legged, false, false, m, if m == WHITE { WOOD_L } else { WHITE });
    p.push(c([-0.3, 0.98, -0.1], [0.3, 1.0, 0.1], BLACK));
    p
}

/// Variant names and parts of a class; empty for an unknown class.
pub fn variants(class: &str) -> Vec<(&'static str, Vec<Part>)> {
    match class {
        "double_bed" => vec![
            ("headboard-wood", bed(true, false, false, WOOD_L, LINEN)),
            ("upholstered", bed_upholstered(BEIGE)),
            ("frame-only", bed(false, false, false, WOOD_D, LINEN)),
            ("head-and-foot", bed(true, true, false, WOOD_D, BLUE)),
        ],
        "single_bed" => vec![
            ("headboard", bed(true, false, false, WOOD_L, BEIGE)),
            ("plain", bed(false, false, false, WHITE, BLUE)),
            ("head-and-foot", bed(true, true, false, METAL, LINEN)),
        ],
        "kids_bed" => {
            vec![("rails", bed(true, false, true, WHITE, BLUE)), ("house-frame", bed(true, true, true, WOOD_L, BEIGE))]
        }
        "nightstand" => vec![
            ("two-drawers", storage(1, 2, false, false, false, WOOD_L, WHITE)),
            ("legged", storage(1, 2, true, false, false, WHITE, WOOD_L)),
            ("open-shelf", storage(1, 2, false, true, false, WOOD_D, WOOD_D)),
        ],
        "wardrobe" => vec![
            ("two-doors", storage(2, 1, false, false, false, WHITE, WHITE)),
            ("three-doors-legged", storage(3, 1, true, false, false, WOOD_L, WOOD_L)),
            ("open-frame", storage(2, 3, false, true, false, WOOD_D, WOOD_D)),
        ],
        "children_cabinet" | "cabinet" => vec![
            ("drawers", storage(2, 4, false, false, false, WHITE, WOOD_L)),
            ("doors-legged", storage(2, 1, true, false, false, WOOD_L, WHITE)),
            ("open", storage(2, 3, false, true, false, WOOD_D, WOOD_D)),
        ],
        "bookshelf" | "shelf" => vec![
            ("open-five", storage(1, 5, false, true, false, WOOD_L, WOOD_L)),
            ("ladder", ladder_shelf(WHITE)),
            ("glass-doors", storage(2, 1, false, false, true, WOOD_D, WOOD_D)),
        ],
        "wine_cabinet" => vec![
            ("glass", storage(2, 1, false, false, true, WOOD_D, WOOD_D)),
            ("open-racks", storage(2, 6, false, true, false, WOOD_L, WOOD_L)),
        ],
        "tv_stand" => vec![
            ("low-legged", tv_stand(true, WOOD_L)),
            ("block", tv_stand(false, WHITE)),
            ("open", storage(3, 2, false, true, false, WOOD_D, WOOD_D)),
        ],
        "console_table" => vec![
            ("doors", storage(3, 1, true, false, false, WOOD_L, WHITE)),
            ("table", table(false, 2, WOOD_D, WOOD_D)),
        ],
        "chair" | "dining_chair" | "dressing_chair" | "chinese_chair" | "lounge_chair" => vec![
            ("high-back", seat(0.55, false, false, WOOD_D, BEIGE)),
            ("low-back", seat(0.3, false, false, METAL, GREY)),
            ("arms", seat(0.45, true, false, WOOD_L, BLUE)),
        ],
        "armchair" | "lazy_sofa" => vec![
            ("block-arms", seat(0.5, true, true, GREY, GREY)),
            ("legged-arms", seat(0.45, true, false, WOOD_D, BEIGE)),
            ("pouf-back", seat(0.25, false, true, BLUE, BLUE)),
        ],
        "sofa" | "multi_seat_sofa" | "loveseat_sofa" => vec![
            ("straight-arms", sofa(true, false, false, GREY)),
            ("straight-armless", sofa(false, false, false, BEIGE)),
            ("low-back", sofa_back(true, false, false, 0.72, BLUE)),
        ],
        "l_shaped_sofa" => {
            vec![("l-arms", sofa(true, true, false, GREY)), ("l-armless", sofa(false, true, false, BEIGE))]
        }
        "chaise_longue_sofa" => {
            vec![("chaise", sofa(false, false, true, BEIGE)), ("chaise-grey", sofa(true, false, true, GREY))]
        }
        "dining_table" | "table" => vec![
            ("rect-legs", table(false, 0, WOOD_L, WOOD_L)),
            ("round-pedestal", table(true, 1, WOOD_D, BLACK)),
            ("rect-panels", table(false, 2, WHITE, WHITE)),
            ("round-legs", table(true, 0, WOOD_L, WOOD_D)),
        ],
        "coffee_table" | "corner_side_table" | "round_end_table" => vec![
            ("rect-legs", table(false, 0, WOOD_L, WOOD_D)),
            ("round-pedestal", table(true, 1, GLASS, METAL)),
            ("block", storage(1, 1, false, false, false, WOOD_D, WOOD_D)),
        ],
        "desk" => vec![
            ("drawers", desk(true, WOOD_L)),
            ("plain", desk(false, WHITE)),
            ("pedestal", table(false, 2, WOOD_D, WOOD_D)),
        ],
        "dressing_table" => vec![("mirror", dressing_table(true)), ("plain", dressing_table(false))],
        "stool" => vec![
            ("round-metal", stool(true, BLACK)),
            ("square-wood", stool(false, BEIGE)),
            ("pouf", vec![cyl(0.0, 0.0, 0.0, 1.0, 0.5, 0.45, GREY)]),
        ],
        "pendant_lamp" => {
            vec![("wide-shade", pendant(0, WHITE)), ("drum", pendant(1, BEIGE)), ("bowl", pendant(2, BLACK))]
        }
        "ceiling_lamp" => vec![("round", ceiling_lamp(false, WHITE)), ("square", ceiling_lamp(true, WHITE))],
        _ => Vec::new(),
    }
}
