//! Text on images: every label of the renders, contact sheets, triplet drawings and
//! plots, rasterised anti-aliased from the bundled Open Sans
//! (`assets/fonts/OpenSans-Regular.ttf`, Apache 2.0) with `ab_glyph`.

use ab_glyph::{point, Font, FontRef, GlyphId, PxScale, ScaleFont};
use image::RgbImage;

/// The bundled font's bytes.
pub const FONT_BYTES: &[u8] = include_bytes!("../../../assets/fonts/OpenSans-Regular.ttf");

/// The bundled font, parsed once.
pub fn font() -> &'static FontRef<'static> {
    static FONT: std::sync::OnceLock<FontRef<'static>> = std::sync::OnceLock::new();
    // The font is compiled in; a test parses it, so this cannot fail at run time.
    #[allow(clippy::expect_used)]
    FONT.get_or_init(|| FontRef::try_from_slice(FONT_BYTES).expect("the bundled font parses"))
}

/// Where each glyph of `text` set at `size` pixels starts along the line, the pen
/// starting at `start` (advances and kerning), and where the pen ends.
fn layout(text: &str, size: f32, start: f32) -> (Vec<(GlyphId, f32)>, f32) {
    let f = font().as_scaled(PxScale::from(size));
    let mut pen = start;
    let mut prev = None;
    let mut glyphs = Vec::with_capacity(text.len());
    for ch in text.chars() {
        let id = f.glyph_id(ch);
        if let Some(p) = prev {
            pen += f.kern(p, id);
        }
        glyphs.push((id, pen));
        pen += f.h_advance(id);
        prev = Some(id);
    }
    (glyphs, pen)
}

/// The width in pixels of `text` set at `size` pixels (the em height).
pub fn text_width(text: &str, size: f32) -> f32 {
    layout(text, size, 0.0).1
}

/// Writes `text` at `size` pixels with its line box's top-left corner at pixel
/// `(x, y)`, blending each glyph's coverage over what is there.
pub fn draw_text(img: &mut RgbImage, x: i64, y: i64, text: &str, size: f32, color: [u8; 3]) {
    let baseline = y as f32 + font().as_scaled(PxScale::from(size)).ascent();
    let (w, h) = (img.width() as i64, img.height() as i64);
    for (id, pen) in layout(text, size, x as f32).0 {
        let glyph = id.with_scale_and_position(PxScale::from(size), point(pen, baseline));
        let Some(outlined) = font().outline_glyph(glyph) else { continue };
        let b = outlined.px_bounds();
        outlined.draw(|gx, gy, coverage| {
            let (px, py) = (b.min.x as i64 + gx as i64, b.min.y as i64 + gy as i64);
            if px < 0 || py < 0 || px >= w || py >= h {
                return;
            }
            let a = coverage.clamp(0.0, 1.0);
            let dst = img.get_pixel_mut(px as u32, py as u32);
            for (d, c) in dst.0.iter_mut().zip(color) {
                *d = (*d as f32 * (1.0 - a) + c as f32 * a).round() as u8;
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_is_anti_aliased_and_measured() {
        assert!(FontRef::try_from_slice(FONT_BYTES).is_ok(), "the bundled font parses");
        let mut img = RgbImage::from_pixel(200, 40, image::Rgb([255, 255, 255]));
        draw_text(&mut img, 4, 4, "Bedroom x2", 18.0, [0, 0, 0]);
        let ink: Vec<u8> = img.pixels().map(|p| p.0[0]).filter(|v| *v < 255).collect();
        assert!(ink.contains(&0), "solid strokes");
        assert!(ink.iter().any(|v| (40..215).contains(v)), "and grey edge pixels: anti-aliased");
        let w = text_width("Bedroom x2", 18.0);
        assert!((70.0..110.0).contains(&w), "{w}");
        assert!(text_width("ii", 12.0) < text_width("WW", 12.0), "proportional");
        // Off-image text is clipped without panicking.
        draw_text(&mut img, -50, 30, "clipped", 30.0, [0, 0, 0]);
        draw_text(&mut img, 190, -10, "clipped", 30.0, [0, 0, 0]);
    }
}
