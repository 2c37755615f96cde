//! Top-down renders of scenes.
//!
//! * [`render_fid`]: the FID/KID/SCA protocol image — 256², orthographic from above,
//!   ±3.1 m (bedroom) or ±6.2 m (living/dining) around the floor centre, white
//!   background, no floor, every object filled with its class colour
//!   ([`crate::classes::class_color`]), higher tops drawn over lower ones.
//! * [`render_view`]: a picture for people — floor, outline, doors, objects with
//!   their fronts marked, optional highlights, and a legend of the classes present.
//!
//! Image axes: right is +x, down is +z (the scene's ground plane seen from above).

use crate::classes::class_color;
use crate::geometry::OrientedBox;
use crate::scene::Scene;
use glam::DVec2;
use image::{Rgb, RgbImage};

/// Maps ground-plane metres to pixel coordinates.
#[derive(Debug, Clone, Copy)]
pub struct Viewport {
    /// World point drawn at pixel (0, 0).
    pub origin: DVec2,
    /// Pixels per metre.
    pub scale: f64,
}

impl Viewport {
    /// Pixel position of the ground-plane point `p` (`(x, z)`, metres): x grows to
    /// the right, z downwards, in fractional pixels (pixel `(i, j)` covers
    /// `[i, i + 1) × [j, j + 1)`).
    pub fn to_px(&self, p: DVec2) -> DVec2 {
        (p - self.origin) * self.scale
    }
}

/// Fills a polygon given in pixel coordinates (even-odd rule, pixel centres).
pub fn fill_polygon(img: &mut RgbImage, poly: &[DVec2], color: [u8; 3]) {
    if poly.len() < 3 || poly.iter().any(|p| !p.is_finite()) {
        return;
    }
    let (w, h) = (img.width() as i64, img.height() as i64);
    let ymin = poly.iter().map(|p| p.y).fold(f64::INFINITY, f64::min).floor().max(0.0) as i64;
    let ymax = poly.iter().map(|p| p.y).fold(f64::NEG_INFINITY, f64::max).ceil().min(h as f64) as i64;
    let mut xs: Vec<f64> = Vec::new();
    for row in ymin..ymax {
        let yc = row as f64 + 0.5;
        xs.clear();
        for i in 0..poly.len() {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            if (a.y > yc) != (b.y > yc) {
                xs.push(a.x + (yc - a.y) * (b.x - a.x) / (b.y - a.y));
            }
        }
        xs.sort_by(f64::total_cmp);
        for pair in xs.chunks_exact(2) {
            let x0 = (pair[0] - 0.5).ceil().max(0.0) as i64;
            let x1 = ((pair[1] - 0.5).floor() as i64).min(w - 1);
            for x in x0..=x1 {
                img.put_pixel(x as u32, row as u32, Rgb(color));
            }
        }
    }
}

/// Draws a line of the given width (pixels) between two pixel positions.
pub fn draw_line(img: &mut RgbImage, a: DVec2, b: DVec2, width: f64, color: [u8; 3]) {
    let d = b - a;
    let len = d.length();
    if len < 1e-9 || !len.is_finite() {
        return;
    }
    let n = DVec2::new(-d.y, d.x) / len * (width * 0.5);
    fill_polygon(img, &[a + n, b + n, b - n, a - n], color);
}

pub use crate::text::draw_text;

fn floor_center(scene: &Scene) -> DVec2 {
    let (lo, hi) = scene.floor.bounds();
    (lo + hi) * 0.5
}

/// Objects in drawing order: lowest top first, so the view from above is right.
fn draw_order(scene: &Scene) -> Vec<usize> {
    let mut order: Vec<usize> = (0..scene.objects.len()).collect();
    order.sort_by(|&a, &b| {
        let ta = scene.objects[a].vertical_range().1;
        let tb = scene.objects[b].vertical_range().1;
        ta.total_cmp(&tb).then(a.cmp(&b))
    });
    order
}

fn box_px(vp: &Viewport, b: &OrientedBox) -> Vec<DVec2> {
    b.corners().iter().map(|c| vp.to_px(*c)).collect()
}

/// Image sizes a render takes, pixels a side (a 8192² image is 200 MB).
pub const IMAGE_SIZES: std::ops::RangeInclusive<u32> = 16..=8192;

/// `size` if a render can be made at it, else what was expected.
pub fn check_image_size(size: u32) -> Result<u32, String> {
    if IMAGE_SIZES.contains(&size) {
        Ok(size)
    } else {
        Err(format!("size: expected {} to {} pixels, found {size}", IMAGE_SIZES.start(), IMAGE_SIZES.end()))
    }
}

/// The FID-protocol render (see the module docs). `size` is 256 in the protocol.
pub fn render_fid(scene: &Scene, size: u32) -> RgbImage {
    let half = scene.room_type.render_half_extent();
    let vp = Viewport { origin: floor_center(scene) - DVec2::splat(half), scale: size as f64 / (2.0 * half) };
    let mut img = RgbImage::from_pixel(size, size, Rgb([255, 255, 255]));
    for i in draw_order(scene) {
        let o = &scene.objects[i];
        fill_polygon(&mut img, &box_px(&vp, &o.footprint()), class_color(&o.class));
    }
    img
}

/// Options of [`render_view`].
#[derive(Debug, Clone)]
pub struct ViewOptions {
    /// Side of the square drawing area, pixels (the legend is added on the right).
    pub size: u32,
    /// Objects to outline in a colour (e.g. collisions in red), by index.
    pub highlight: Vec<(usize, [u8; 3])>,
    /// A title line drawn at the top left.
    pub title: Option<String>,
    /// Add a legend on the right: the room type, then each class present with its
    /// colour and count (the image grows by 296 pixels in width).
    pub legend: bool,
}

impl Default for ViewOptions {
    fn default() -> Self {
        Self { size: 512, highlight: Vec::new(), title: None, legend: true }
    }
}

fn darker(c: [u8; 3]) -> [u8; 3] {
    [c[0] / 2, c[1] / 2, c[2] / 2]
}

/// The viewport of the human view: the floor's bounding square plus 12 %, on
/// `size` pixels (also used by pictures drawn over that view).
pub fn view_viewport(scene: &Scene, size: u32) -> Viewport {
    let (lo, hi) = scene.floor.bounds();
    let extent = (hi - lo).max_element().max(1.0) * 1.12;
    Viewport { origin: (lo + hi) * 0.5 - DVec2::splat(extent * 0.5), scale: size as f64 / extent }
}

/// The human view (see the module docs).
pub fn render_view(scene: &Scene, opts: &ViewOptions) -> RgbImage {
    let size = opts.size.max(64);
    let vp = view_viewport(scene, size);
    let mut classes: Vec<&str> = scene.objects.iter().map(|o| o.class.as_str()).collect();
    classes.sort();
    classes.dedup();
    let legend_w = if opts.legend { 12 * 8 + 200 } else { 0 };
    let mut img = RgbImage::from_pixel(size + legend_w, size, Rgb([250, 250, 250]));
    for poly in scene.floor.polygons_f64() {
        let px: Vec<DVec2> = poly.iter().map(|p| vp.to_px(*p)).collect();
        fill_polygon(&mut img, &px, [222, 214, 200]);
    }
    let wall = (0.12 * vp.scale).max(2.0);
    for (a, b) in scene.floor.boundary_edges() {
        draw_line(&mut img, vp.to_px(a), vp.to_px(b), wall, [40, 40, 40]);
    }
    for d in &scene.doors {
        let c = DVec2::new(d.center[0] as f64, d.center[1] as f64);
        let n = DVec2::new(d.inward[0] as f64, d.inward[1] as f64).normalize_or_zero();
        let t = DVec2::new(-n.y, n.x) * (d.width as f64 * 0.5);
        draw_line(&mut img, vp.to_px(c - t), vp.to_px(c + t), wall + 2.0, [250, 250, 250]);
        // The door leaf, opened into the room, and its clearance outline.
        draw_line(&mut img, vp.to_px(c - t), vp.to_px(c - t + n * d.width as f64), 2.0, [150, 90, 40]);
        let cl = box_px(&vp, &d.clearance_zone());
        for i in 0..4 {
            draw_line(&mut img, cl[i], cl[(i + 1) % 4], 1.0, [190, 160, 130]);
        }
    }
    for i in draw_order(scene) {
        let o = &scene.objects[i];
        let fp = o.footprint();
        let px = box_px(&vp, &fp);
        let col = class_color(&o.class);
        fill_polygon(&mut img, &px, col);
        let edge = opts.highlight.iter().find(|(k, _)| *k == i).map(|(_, c)| *c);
        let (ew, ec) = match edge {
            Some(c) => (4.0, c),
            None => (1.5, darker(col)),
        };
        for k in 0..4 {
            draw_line(&mut img, px[k], px[(k + 1) % 4], ew, ec);
        }
        // Front marker: a short bar inside the front edge (local +z side).
        let f0 = vp.to_px(fp.to_world(DVec2::new(-fp.half.x * 0.6, fp.half.y * 0.8)));
        let f1 = vp.to_px(fp.to_world(DVec2::new(fp.half.x * 0.6, fp.half.y * 0.8)));
        draw_line(&mut img, f0, f1, 2.0, darker(col));
    }
    if let Some(t) = &opts.title {
        draw_text(&mut img, 6, 4, t, 14.0, [0, 0, 0]);
    }
    if opts.legend {
        let x = size as i64 + 10;
        draw_text(&mut img, x, 6, scene.room_type.name(), 20.0, [0, 0, 0]);
        for (k, c) in classes.iter().enumerate() {
            let y = 40 + k as i64 * 20;
            let col = class_color(c);
            for dy in 0..14 {
                for dx in 0..14 {
                    let (px, py) = ((x + dx) as u32, (y + dy) as u32);
                    if py < img.height() {
                        img.put_pixel(px, py, Rgb(col));
                    }
                }
            }
            let n = scene.objects.iter().filter(|o| o.class == *c).count();
            draw_text(&mut img, x + 20, y - 2, &format!("{c} ×{n}"), 13.0, [0, 0, 0]);
        }
    }
    img
}

/// Rooms per row of a contact sheet of rooms (`generate`, `render topdown --sheet`,
/// the evaluation's `sheet.png`).
pub const SHEET_COLUMNS: usize = 5;
/// The widest a contact sheet of rooms gets, in pixels (tiles are scaled down to fit).
pub const SHEET_MAX_WIDTH: u32 = 2400;

/// Tiles images into one sheet, `cols` per row, each scaled down by an integer
/// factor so the sheet is at most `max_width` pixels wide. Scaling averages each
/// `factor × factor` block (a box filter), so edges and text stay smooth.
pub fn contact_sheet(images: &[RgbImage], cols: usize, max_width: u32) -> RgbImage {
    let cols = cols.max(1);
    let (w, h) = images.iter().fold((1, 1), |(w, h), i| (w.max(i.width()), h.max(i.height())));
    let factor = (w * cols as u32).div_ceil(max_width.max(1)).max(1);
    let (tw, th) = (w / factor, h / factor);
    let rows = images.len().div_ceil(cols).max(1);
    let mut sheet = RgbImage::from_pixel(tw * cols as u32, th * rows as u32, Rgb([255, 255, 255]));
    let area = factor * factor;
    for (k, img) in images.iter().enumerate() {
        let (ox, oy) = ((k % cols) as u32 * tw, (k / cols) as u32 * th);
        for y in 0..img.height() / factor {
            for x in 0..img.width() / factor {
                let mut sum = [0u32; 3];
                for dy in 0..factor {
                    for dx in 0..factor {
                        let p = img.get_pixel(x * factor + dx, y * factor + dy).0;
                        (0..3).for_each(|c| sum[c] += p[c] as u32);
                    }
                }
                let mean = sum.map(|v| ((v + area / 2) / area) as u8);
                sheet.put_pixel(ox + x, oy + y, Rgb(mean));
            }
        }
    }
    sheet
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fill_covers_expected_pixels() {
        let mut img = RgbImage::from_pixel(10, 10, Rgb([255, 255, 255]));
        let sq = [DVec2::new(2.0, 2.0), DVec2::new(6.0, 2.0), DVec2::new(6.0, 5.0), DVec2::new(2.0, 5.0)];
        fill_polygon(&mut img, &sq, [0, 0, 0]);
        let n = img.pixels().filter(|p| p.0 == [0, 0, 0]).count();
        assert_eq!(n, 12);
        // Off-image and non-finite polygons are ignored without panicking.
        fill_polygon(&mut img, &[DVec2::splat(-50.0), DVec2::new(-40.0, -50.0), DVec2::splat(-40.0)], [1, 1, 1]);
        fill_polygon(&mut img, &[DVec2::splat(f64::NAN); 3], [1, 1, 1]);
        draw_text(&mut img, 8, 8, "abc", 24.0, [0, 0, 0]);
    }

    #[test]
    fn sheets_average_what_they_scale_down() {
        // A 1-pixel checkerboard halved becomes an even grey, not one of its colours.
        let checker =
            RgbImage::from_fn(40, 20, |x, y| if (x + y) % 2 == 0 { Rgb([0, 0, 0]) } else { Rgb([255, 255, 255]) });
        let sheet = contact_sheet(&[checker.clone(), checker], 2, 40);
        assert_eq!(sheet.dimensions(), (40, 10));
        assert!(sheet.pixels().all(|p| p.0 == [128, 128, 128]), "{:?}", sheet.get_pixel(0, 0));
    }
}
