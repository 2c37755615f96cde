//! Line plots as PNG-ready images (training loss curves, KDE curves of the
//! evaluation), drawn with the render primitives: axes with tick labels, a title,
//! axis labels, one polyline per series and a legend.

use crate::render::{draw_line, draw_text};
use glam::DVec2;
use image::{Rgb, RgbImage};

/// One curve.
#[derive(Debug, Clone)]
pub struct Series {
    pub label: String,
    pub color: [u8; 3],
    pub points: Vec<(f64, f64)>,
}

/// A plot of several curves over shared axes.
#[derive(Debug, Clone, Default)]
pub struct LinePlot {
    pub title: String,
    pub x_label: String,
    pub y_label: String,
    pub series: Vec<Series>,
    /// Logarithmic y axis (values ≤ 0 are skipped).
    pub log_y: bool,
}

/// Colours for successive series (colour-blind-safe Okabe–Ito order).
pub const PALETTE: [[u8; 3]; 7] =
    [[0, 114, 178], [213, 94, 0], [0, 158, 115], [204, 121, 167], [230, 159, 0], [86, 180, 233], [0, 0, 0]];

fn tick_label(v: f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.0e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        format!("{v:.2}").trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.3}").trim_end_matches('0').to_string()
    }
}

impl LinePlot {
    /// Renders the plot at `width × height` pixels.
    pub fn render(&self, width: u32, height: u32) -> RgbImage {
        let mut img = RgbImage::from_pixel(width.max(120), height.max(100), Rgb([255, 255, 255]));
        let (w, h) = (img.width() as f64, img.height() as f64);
        let (left, right, top, bottom) = (64.0, 16.0, 28.0, 40.0);
        let ty = |v: f64| if self.log_y { v.log10() } else { v };
        let pts: Vec<(f64, f64)> = self
            .series
            .iter()
            .flat_map(|s| s.points.iter().copied())
            .filter(|(x, y)| x.is_finite() && y.is_finite() && (!self.log_y || *y > 0.0))
            .map(|(x, y)| (x, ty(y)))
            .collect();
        let (mut x0, mut x1, mut y0, mut y1) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY), |(a, b, c, d), (x, y)| {
                (a.min(*x), b.max(*x), c.min(*y), d.max(*y))
            });
        if pts.is_empty() {
            (x0, x1, y0, y1) = (0.0, 1.0, 0.0, 1.0);
        }
        if x1 - x0 < 1e-12 {
            x1 = x0 + 1.0;
        }
        if y1 - y0 < 1e-12 {
            y0 -= 0.5;
            y1 += 0.5;
        }
        let pad = (y1 - y0) * 0.05;
        let (y0, y1) = (y0 - pad, y1 + pad);
        let px = |x: f64, y: f64| {
            DVec2::new(
                left + (x - x0) / (x1 - x0) * (w - left - right),
                h - bottom - (y - y0) / (y1 - y0) * (h - top - bottom),
            )
        };
        let axis = [90, 90, 90];
        let grid = [230, 230, 230];
        for k in 0..=4 {
            let f = k as f64 / 4.0;
            let yv = y0 + f * (y1 - y0);
            let a = px(x0, yv);
            draw_line(&mut img, a, px(x1, yv), 1.0, grid);
            let label = tick_label(if self.log_y { 10f64.powf(yv) } else { yv });
            draw_text(&mut img, 4, a.y as i64 - 4, &label, 1, axis);
            let xv = x0 + f * (x1 - x0);
            let b = px(xv, y0);
            draw_line(&mut img, b, px(xv, y1), 1.0, grid);
            let label = tick_label(xv);
            draw_text(&mut img, b.x as i64 - 4 * label.len() as i64, (h - bottom) as i64 + 6, &label, 1, axis);
        }
        draw_line(&mut img, px(x0, y0), px(x1, y0), 1.5, axis);
        draw_line(&mut img, px(x0, y0), px(x0, y1), 1.5, axis);
        for s in &self.series {
            let line: Vec<DVec2> = s
                .points
                .iter()
                .filter(|(x, y)| x.is_finite() && y.is_finite() && (!self.log_y || *y > 0.0))
                .map(|(x, y)| px(*x, ty(*y)))
                .collect();
            for seg in line.windows(2) {
                draw_line(&mut img, seg[0], seg[1], 1.6, s.color);
            }
            if line.len() == 1 {
                draw_line(&mut img, line[0] - DVec2::X * 2.0, line[0] + DVec2::X * 2.0, 3.0, s.color);
            }
        }
        draw_text(&mut img, left as i64, 8, &self.title, 1, [0, 0, 0]);
        let xl = &self.x_label;
        draw_text(&mut img, (w / 2.0) as i64 - 4 * xl.len() as i64, (h - 14.0) as i64, xl, 1, axis);
        draw_text(&mut img, 4, 18, &self.y_label, 1, axis);
        for (i, s) in self.series.iter().enumerate() {
            let y = top + 6.0 + 12.0 * i as f64;
            let x = w - right - 10.0 - 8.0 * s.label.len() as f64;
            draw_line(&mut img, DVec2::new(x - 18.0, y + 4.0), DVec2::new(x - 4.0, y + 4.0), 2.0, s.color);
            draw_text(&mut img, x as i64, y as i64, &s.label, 1, [0, 0, 0]);
        }
        img
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn curves_are_drawn_in_their_colours() {
        let p = LinePlot {
            title: "loss".into(),
            x_label: "step".into(),
            y_label: "mse".into(),
            series: vec![
                Series {
                    label: "a".into(),
                    color: PALETTE[0],
                    points: (0..50).map(|i| (i as f64, 1.0 / (1.0 + i as f64))).collect(),
                },
                Series { label: "b".into(), color: PALETTE[1], points: vec![(0.0, 0.5), (49.0, 0.5)] },
            ],
            log_y: true,
        };
        let img = p.render(400, 300);
        let count = |c: [u8; 3]| img.pixels().filter(|px| px.0 == c).count();
        assert!(count(PALETTE[0]) > 200, "{}", count(PALETTE[0]));
        assert!(count(PALETTE[1]) > 200);
        // An empty plot still renders (axes only).
        let e = LinePlot::default().render(200, 150);
        assert_eq!(e.dimensions(), (200, 150));
        assert_eq!(tick_label(0.25), "0.25");
        assert_eq!(tick_label(1500.0), "1500");
    }
}
