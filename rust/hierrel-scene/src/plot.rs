//! Line plots as images (training loss curves, the evaluation's KDE curves and
//! histograms) drawn with `plotters`: a title, axes with ticks and labelled units,
//! one line per series and a legend, every label in the bundled font.

use image::RgbImage;
use plotters::prelude::*;

/// One curve.
#[derive(Debug, Clone)]
pub struct Series {
    /// Its legend entry.
    pub label: String,
    /// Its colour (sRGB).
    pub color: [u8; 3],
    /// Its points, in drawing order; non-finite points are skipped.
    pub points: Vec<(f64, f64)>,
}

/// A plot of several curves over shared axes.
#[derive(Debug, Clone, Default)]
pub struct LinePlot {
    /// The title above the plot.
    pub title: String,
    /// The x axis's label, with its unit.
    pub x_label: String,
    /// The y axis's label, with its unit.
    pub y_label: String,
    /// The curves.
    pub series: Vec<Series>,
    /// Logarithmic y axis (values ≤ 0 are skipped).
    pub log_y: bool,
}

/// Colours for successive series: the colour-blind-safe Okabe–Ito order, then five of
/// Paul Tol's (wine, dark green, olive, grey, Okabe–Ito's yellow), so that a plot of
/// up to twelve runs has no two alike.
pub const PALETTE: [[u8; 3]; 12] = [
    [0, 114, 178],
    [213, 94, 0],
    [0, 158, 115],
    [204, 121, 167],
    [230, 159, 0],
    [86, 180, 233],
    [0, 0, 0],
    [136, 34, 85],
    [17, 119, 51],
    [153, 153, 51],
    [136, 136, 136],
    [240, 228, 66],
];

/// Text sizes in pixels: title, axis descriptions, tick labels and legend.
const TITLE_PX: f32 = 17.0;
const DESC_PX: f32 = 14.0;
const TICK_PX: f32 = 12.5;
/// Tick labels per axis (at most; plotters picks round values).
const X_TICKS: usize = 7;
const Y_TICKS: usize = 6;
const AXIS: [u8; 3] = [70, 70, 70];

/// The family the bundled font is registered under with plotters (its mesh code
/// measures its — here empty — tick labels through it).
const FAMILY: &str = "sans-serif";

fn register_font() -> Result<(), String> {
    static REGISTERED: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            plotters::style::register_font(FAMILY, FontStyle::Normal, crate::text::FONT_BYTES)
                .map_err(|_| "the bundled font cannot be registered with plotters".to_string())
        })
        .clone()
}

/// A label to set once plotters has drawn: pixel anchor, text, size, and how it
/// hangs from the anchor (fractions of its width and height to the left and up).
struct Label {
    at: (i32, i32),
    text: String,
    size: f32,
    hang: (f32, f32),
    color: [u8; 3],
}

/// A tick label: short and round (`0.25`, `1500`, `1e-4`).
fn tick_label(v: f64) -> String {
    let a = v.abs();
    if a < 1e-12 {
        "0".into()
    } else if !(1e-3..1e5).contains(&a) {
        format!("{v:.0e}")
    } else if a >= 100.0 {
        format!("{v:.0}")
    } else if a >= 1.0 {
        format!("{v:.2}").trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        format!("{v:.4}").trim_end_matches('0').to_string()
    }
}

/// Ticks of a log axis spanning `10^l0 .. 10^l1`: `(log10 v, v)` for v = 1, 2 and 5
/// times each power of ten inside, only the powers when that gives too many.
fn log_ticks(l0: f64, l1: f64) -> Vec<(f64, f64)> {
    let with = |mults: &[f64]| {
        let mut t = Vec::new();
        for k in (l0.floor() as i32)..=(l1.ceil() as i32) {
            for m in mults {
                let v = m * 10f64.powi(k);
                if (l0..=l1).contains(&v.log10()) {
                    t.push((v.log10(), v));
                }
            }
        }
        t
    };
    let fine = with(&[1.0, 2.0, 5.0]);
    if fine.len() <= 9 {
        return fine;
    }
    let decades = with(&[1.0]);
    if decades.len() >= 2 {
        decades
    } else {
        fine
    }
}

impl LinePlot {
    /// Renders the plot at `width × height` pixels (at least 160 × 120). Drawing
    /// into memory fails only if the bundled font does (a test parses it); the image
    /// then says so instead of showing a plot.
    pub fn render(&self, width: u32, height: u32) -> RgbImage {
        let (w, h) = (width.max(160), height.max(120));
        self.try_render(w, h).unwrap_or_else(|e| {
            let mut img = RgbImage::from_pixel(w, h, image::Rgb([255, 255, 255]));
            crate::text::draw_text(&mut img, 8, 8, &format!("plot failed: {e}"), TICK_PX, [160, 0, 0]);
            img
        })
    }

    fn try_render(&self, w: u32, h: u32) -> Result<RgbImage, String> {
        register_font()?;
        let pts: Vec<(f64, f64)> = self.points().flat_map(|(_, p)| p).collect();
        let (mut x0, mut x1, mut y0, mut y1) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY), |(a, b, c, d), (x, y)| {
                (a.min(*x), b.max(*x), c.min(*y), d.max(*y))
            });
        if pts.is_empty() {
            (x0, x1, y0, y1) = if self.log_y { (0.0, 1.0, 0.1, 1.0) } else { (0.0, 1.0, 0.0, 1.0) };
        }
        if x1 - x0 < 1e-12 {
            x1 = x0 + 1.0;
        }
        let mut buf = vec![255u8; w as usize * h as usize * 3];
        let labels = {
            let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
            let labels = if self.log_y {
                // Drawn on log10 of the values, with ticks at 1, 2 and 5 times powers of ten.
                let (mut l0, mut l1) = (y0.log10(), y1.log10());
                if l1 - l0 < 1e-9 {
                    (l0, l1) = (l0 - 0.3, l1 + 0.3);
                }
                let pad = (l1 - l0) * 0.05;
                let (l0, l1) = (l0 - pad, l1 + pad);
                self.draw(&root, x0..x1, l0..l1, Some(log_ticks(l0, l1)))?
            } else {
                if y1 - y0 < 1e-12 {
                    (y0, y1) = (y0 - 0.5, y1 + 0.5);
                }
                let pad = (y1 - y0) * 0.05;
                self.draw(&root, x0..x1, (y0 - pad)..(y1 + pad), None)?
            };
            root.present().map_err(|e| e.to_string())?;
            labels
        };
        let mut img = RgbImage::from_raw(w, h, buf).ok_or_else(|| "plot buffer of the wrong size".to_string())?;
        for l in labels {
            let tw = crate::text::text_width(&l.text, l.size);
            let x = l.at.0 as f32 - l.hang.0 * tw;
            let y = l.at.1 as f32 - l.hang.1 * l.size * 1.3;
            crate::text::draw_text(&mut img, x.round() as i64, y.round() as i64, &l.text, l.size, l.color);
        }
        Ok(img)
    }

    /// Each series's drawable points (finite, and positive on a log axis).
    fn points(&self) -> impl Iterator<Item = (&Series, Vec<(f64, f64)>)> + '_ {
        self.series.iter().map(|s| {
            let p = s
                .points
                .iter()
                .copied()
                .filter(|(x, y)| x.is_finite() && y.is_finite() && (!self.log_y || *y > 0.0))
                .collect();
            (s, p)
        })
    }

    /// Draws grid, axes, ticks and curves through plotters and returns the labels to
    /// set over them in the bundled font (plotters' own glyph placement ignores each
    /// glyph's side bearing, which makes small text uneven).
    /// `log_ticks`: the y axis is log10 of the values, with ticks at these
    /// `(log10 v, v)`; otherwise linear with plotters' ticks.
    fn draw<DB: DrawingBackend>(
        &self,
        root: &DrawingArea<DB, plotters::coord::Shift>,
        x: std::ops::Range<f64>,
        y: std::ops::Range<f64>,
        log_ticks: Option<Vec<(f64, f64)>>,
    ) -> Result<Vec<Label>, String> {
        let err = |e: DrawingAreaErrorKind<DB::ErrorType>| e.to_string();
        root.fill(&WHITE).map_err(err)?;
        let (w, _) = root.dim_in_pixel();
        let top = (TITLE_PX * 1.9) as u32;
        let mut chart = ChartBuilder::on(root)
            .margin_top(top)
            .margin_right(16)
            .margin_left(8)
            .margin_bottom(8)
            .x_label_area_size((TICK_PX * 1.6 + DESC_PX * 1.6) as u32)
            .y_label_area_size((TICK_PX * 4.2 + DESC_PX * 1.6) as u32)
            .build_cartesian_2d(x, y)
            .map_err(err)?;
        let blank = |_: &f64| String::new();
        let mut mesh = chart.configure_mesh();
        mesh.set_all_tick_mark_size(4);
        if log_ticks.is_some() {
            mesh.disable_y_mesh().set_tick_mark_size(LabelAreaPosition::Left, 0);
        }
        mesh.x_labels(X_TICKS)
            .y_labels(Y_TICKS)
            .x_label_formatter(&blank)
            .y_label_formatter(&blank)
            .light_line_style(RGBColor(238, 238, 238))
            .bold_line_style(RGBColor(214, 214, 214))
            .axis_style(RGBColor(AXIS[0], AXIS[1], AXIS[2]))
            .label_style((FAMILY, 10))
            .draw()
            .map_err(err)?;
        let (xr, yr) = (chart.as_coord_spec().get_x_range(), chart.as_coord_spec().get_y_range());
        if let Some(ticks) = &log_ticks {
            let grid = ShapeStyle { color: RGBColor(214, 214, 214).to_rgba(), filled: false, stroke_width: 1 };
            for &(t, _) in ticks {
                chart.draw_series(LineSeries::new([(xr.start, t), (xr.end, t)], grid)).map_err(err)?;
            }
        }
        let ty = |v: f64| if log_ticks.is_some() { v.log10() } else { v };
        for (s, p) in self.points() {
            let p: Vec<(f64, f64)> = p.into_iter().map(|(a, b)| (a, ty(b))).collect();
            let color = RGBColor(s.color[0], s.color[1], s.color[2]);
            let style = ShapeStyle { color: color.to_rgba(), filled: true, stroke_width: 2 };
            if p.len() == 1 {
                chart.draw_series(p.iter().map(|&q| Circle::new(q, 3, style))).map_err(err)?;
            } else {
                chart.draw_series(LineSeries::new(p, style)).map_err(err)?;
            }
        }
        // Labels: ticks where plotters put them, descriptions centred on the plot area.
        let spec = chart.as_coord_spec();
        let xs = spec.x_spec().key_points(X_TICKS);
        let ys: Vec<(f64, f64)> = match &log_ticks {
            Some(t) => t.clone(),
            None => spec.y_spec().key_points(Y_TICKS).into_iter().map(|v| (v, v)).collect(),
        };
        let (xa, ya) = (chart.backend_coord(&(xr.start, yr.start)), chart.backend_coord(&(xr.end, yr.end)));
        let mut labels = Vec::new();
        let mut put = |at, text: String, size, hang, color| labels.push(Label { at, text, size, hang, color });
        for v in xs {
            let p = chart.backend_coord(&(v, yr.start));
            put((p.0, p.1 + 6), tick_label(v), TICK_PX, (0.5, 0.0), AXIS);
        }
        for (at, v) in ys {
            let p = chart.backend_coord(&(xr.start, at));
            if log_ticks.is_some() {
                root.draw(&PathElement::new(vec![(p.0 - 4, p.1), (p.0, p.1)], RGBColor(AXIS[0], AXIS[1], AXIS[2])))
                    .map_err(err)?;
            }
            put((p.0 - 7, p.1), tick_label(v), TICK_PX, (1.0, 0.5), AXIS);
        }
        put(((w / 2) as i32, (TITLE_PX * 0.4) as i32), self.title.clone(), TITLE_PX, (0.5, 0.0), [0, 0, 0]);
        put((((xa.0 + ya.0) / 2), xa.1 + (TICK_PX * 1.7) as i32 + 4), self.x_label.clone(), DESC_PX, (0.5, 0.0), AXIS);
        // The y description sits above the tick labels, left-aligned (text is not turned).
        put((8, ya.1 - (DESC_PX * 1.4) as i32), self.y_label.clone(), DESC_PX, (0.0, 0.0), AXIS);
        // Legend, top right inside the plot area.
        let named: Vec<&Series> = self.series.iter().filter(|s| !s.label.is_empty()).collect();
        if !named.is_empty() {
            let line_h = (TICK_PX * 1.45) as i32;
            let wmax = named.iter().map(|s| crate::text::text_width(&s.label, TICK_PX)).fold(0.0, f32::max) as i32;
            let (bx1, by0) = (ya.0 - 8, ya.1 + 8);
            let bx0 = bx1 - wmax - 40;
            let by1 = by0 + line_h * named.len() as i32 + 8;
            root.draw(&Rectangle::new([(bx0, by0), (bx1, by1)], WHITE.mix(0.9).filled())).map_err(err)?;
            root.draw(&Rectangle::new([(bx0, by0), (bx1, by1)], RGBColor(190, 190, 190))).map_err(err)?;
            for (i, s) in named.iter().enumerate() {
                let cy = by0 + 4 + line_h * i as i32 + line_h / 2;
                let color = RGBColor(s.color[0], s.color[1], s.color[2]);
                let style = ShapeStyle { color: color.to_rgba(), filled: true, stroke_width: 3 };
                root.draw(&PathElement::new(vec![(bx0 + 8, cy), (bx0 + 28, cy)], style)).map_err(err)?;
                put((bx0 + 34, cy), s.label.clone(), TICK_PX, (0.0, 0.5), [0, 0, 0]);
            }
        }
        Ok(labels)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Twelve runs on one plot: twelve different colours.
    #[test]
    fn palette_colours_are_distinct() {
        for (i, a) in PALETTE.iter().enumerate() {
            assert!(PALETTE[i + 1..].iter().all(|b| b != a), "colour {i} repeats");
        }
    }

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
        assert!(e.pixels().all(|p| p.0 != [160, 0, 0]), "no failure message");
        // Labels are set in the bundled font: grey anti-aliased pixels in the title row.
        let grey =
            (0..img.width()).filter(|&x| (1..=14).any(|y| (40..200).contains(&img.get_pixel(x, y).0[0]))).count();
        assert!(grey > 10, "{grey}");
        let mut ticks = log_ticks(-2.0, 0.0).into_iter().map(|(_, v)| v);
        assert!(ticks.any(|v| (v - 0.05).abs() < 1e-12));
        assert_eq!(tick_label(0.25), "0.25");
        assert_eq!(tick_label(1500.0), "1500");
    }
}
