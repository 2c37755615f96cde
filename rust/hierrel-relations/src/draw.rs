//! Pictures of the hierarchy (`hierrel triplets SCENE --out PNG`): the room's human
//! view with each region's rectangle tinted, and the O2R (orange), O2O (blue) and
//! C2C (green) triangles outlined, like the paper's region / O2R / O2O / C2C figures.

use crate::triplet::{Kind, Layout};
use crate::RoomTriplets;
use glam::DVec2;
use hierrel_scene::render::{draw_line, draw_text, fill_polygon, render_view, view_viewport, ViewOptions};
use hierrel_scene::Scene;
use image::RgbImage;

/// Region tints, cycled.
const REGION_TINTS: [[u8; 3]; 6] =
    [[255, 200, 80], [120, 200, 255], [180, 240, 140], [250, 150, 200], [200, 170, 255], [150, 230, 220]];

/// Outline colour of a kind's triangles and legend line: O2R orange, O2O blue, C2C
/// green.
pub(crate) fn kind_color(k: Kind) -> [u8; 3] {
    match k {
        Kind::O2R => [235, 120, 0],
        Kind::O2O => [20, 60, 220],
        Kind::C2C => [0, 150, 60],
    }
}

/// Draws `rt` over the room. `kinds` selects which triangles appear.
pub fn draw(scene: &Scene, rt: &RoomTriplets, kinds: &[Kind], size: u32) -> RgbImage {
    let mut img =
        render_view(scene, &ViewOptions { size, title: Some(scene.id.clone()), legend: false, ..Default::default() });
    let vp = view_viewport(scene, size.max(64));
    let layout = Layout::from_scene(scene);
    // Region rectangles, tinted with 45 % opacity.
    for (i, r) in rt.regions.iter().enumerate() {
        let (a, b) = layout.region_rect(r);
        let rect = [a, DVec2::new(b.x, a.y), b, DVec2::new(a.x, b.y)].map(|p| vp.to_px(p));
        let mut layer = RgbImage::from_pixel(img.width(), img.height(), image::Rgb([0, 0, 0]));
        fill_polygon(&mut layer, &rect, [255, 255, 255]);
        let tint = REGION_TINTS[i % REGION_TINTS.len()];
        for (p, m) in img.pixels_mut().zip(layer.pixels()) {
            if m.0[0] == 255 {
                for (v, t) in p.0.iter_mut().zip(tint) {
                    *v = (*v as f64 * 0.55 + t as f64 * 0.45) as u8;
                }
            }
        }
        for k in 0..4 {
            draw_line(&mut img, rect[k], rect[(k + 1) % 4], 2.0, [tint[0] / 2, tint[1] / 2, tint[2] / 2]);
        }
    }
    for kind in [Kind::C2C, Kind::O2R, Kind::O2O] {
        if !kinds.contains(&kind) {
            continue;
        }
        for t in rt.of_kind(kind) {
            let tri = layout.triangle(t, &rt.regions).map(|p| vp.to_px(p));
            for k in 0..3 {
                draw_line(
                    &mut img,
                    tri[k],
                    tri[(k + 1) % 3],
                    if kind == Kind::C2C { 1.0 } else { 2.0 },
                    kind_color(kind),
                );
            }
        }
    }
    // Legend, on a white panel so it reads over the room.
    let lines = [Kind::O2R, Kind::O2O, Kind::C2C].iter().filter(|k| kinds.contains(k)).count() as f64 + 1.0;
    let (lx, ly) = (size as f64 - 116.0, 4.0);
    fill_polygon(
        &mut img,
        &[
            DVec2::new(lx, ly),
            DVec2::new(lx + 112.0, ly),
            DVec2::new(lx + 112.0, ly + 8.0 + 17.0 * lines),
            DVec2::new(lx, ly + 8.0 + 17.0 * lines),
        ],
        [255, 255, 255],
    );
    let mut y = 8;
    for kind in [Kind::O2R, Kind::O2O, Kind::C2C] {
        if kinds.contains(&kind) {
            let label = format!("{kind:?} {}", rt.count(kind));
            draw_text(&mut img, size as i64 - 110, y, &label, 13.0, kind_color(kind));
            y += 17;
        }
    }
    draw_text(&mut img, size as i64 - 110, y, &format!("regions {}", rt.regions.len()), 13.0, [0, 0, 0]);
    img
}
