//! The whole evaluation of a generated set against a reference set, and its
//! written report: `metrics.json`, `metrics.md`, `kde.png` (pair-distance KDEs,
//! generated vs reference, per frequent pair), `angles.png` (orientation
//! distributions of the classes in frequent pairs), and `sheet.png` (generated
//! rooms with colliding objects outlined red and out-of-floor objects orange).

use crate::backbone::{Backbone, BackboneError};
use crate::image_metrics::{fid, kid, sca};
use hierrel_scene::io::atomic_write;
use hierrel_scene::metrics::{self, PairStats, DISTANCE_MAX};
use hierrel_scene::plot::{LinePlot, Series, PALETTE};
use hierrel_scene::render::{contact_sheet, render_fid, render_view, ViewOptions, SHEET_COLUMNS, SHEET_MAX_WIDTH};
use hierrel_scene::{RoomType, Scene};
use serde::{Deserialize, Serialize};
use std::path::Path;
use std::time::Instant;
use tch::Device;

/// Evaluation settings.
#[derive(Debug, Clone)]
pub struct EvalOptions {
    /// Report R_out (floor-conditioned generation).
    pub floor_conditioned: bool,
    /// Random train/test splits SCA averages over (at least 1; default 10).
    pub sca_runs: usize,
    /// Random subsets KID averages over (at least 1; default 100).
    pub kid_subsets: usize,
    /// Rooms per side in each KID subset, capped at the smaller set (default 1000).
    pub kid_subset_size: usize,
    /// Seed of the KID subsets and the SCA splits and initialisation.
    pub seed: u64,
    /// Where the backbone runs.
    pub device: Device,
    /// Renders per backbone forward pass (at least 1; default 64).
    pub batch: usize,
    /// Skip the image metrics (no backbone needed).
    pub geometric_only: bool,
    /// A folder where the reference set's features are cached (keyed by a hash of
    /// the reference rooms and the backbone's name), so scoring many generated sets
    /// against one data set renders and embeds the reference once.
    pub feature_cache: Option<std::path::PathBuf>,
}

impl Default for EvalOptions {
    fn default() -> Self {
        Self {
            floor_conditioned: false,
            sca_runs: 10,
            kid_subsets: 100,
            kid_subset_size: 1000,
            seed: 0,
            device: Device::Cpu,
            batch: 64,
            geometric_only: false,
            feature_cache: None,
        }
    }
}

/// Rows of the colliding-pairs-by-class table kept in a report.
pub const COLLIDING_PAIR_ROWS: usize = 12;

/// One frequent pair's row.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairRow {
    /// First class of the pair.
    pub a: String,
    /// Second class of the pair (equal to `a` for two instances of one class).
    pub b: String,
    /// The KDE expectation of the pair's distance; `None` (null) where that side has
    /// no instance of the pair (NaN would be written as null and not read back).
    pub expected_reference: Option<f64>,
    /// The same expectation over the generated rooms; `None` as for `expected_reference`.
    pub expected_generated: Option<f64>,
}

/// Seconds per stage.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    /// Rendering the FID-protocol images (0 without image metrics).
    pub render: f64,
    /// Running the backbone on the renders (0 without image metrics).
    pub features: f64,
    /// FID, KID and SCA from the features (0 without image metrics).
    pub image_metrics: f64,
    /// Collisions, R_out, D_obj and CKL.
    pub geometric_metrics: f64,
}

/// Every number of one evaluation (`metrics.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// Room type of the reference rooms (else of the generated ones; bedroom when both are empty).
    pub room: RoomType,
    /// Number of generated rooms scored.
    pub n_generated: usize,
    /// Number of reference rooms scored against.
    pub n_reference: usize,
    /// The backbone's [`Backbone::name`]; `None` when the image metrics were skipped.
    pub backbone: Option<String>,
    /// FID of the backbone features, generated vs reference; `None` without image metrics.
    pub fid: Option<f64>,
    /// KID × 1000.
    pub kid_x1000: Option<f64>,
    /// SCA test accuracy in [0, 1], 0.5 ideal (NaN, written as null, for fewer than
    /// 5 rooms a side); `None` without image metrics.
    pub sca: Option<f64>,
    /// CKL × 100.
    pub ckl_x100: f64,
    /// Col_obj: share of generated objects colliding with another, in [0, 1].
    pub col_obj: f64,
    /// Col_scene: share of generated rooms with at least one collision, in [0, 1].
    pub col_scene: f64,
    /// How deep colliding footprints interpenetrate, metres: median over the
    /// colliding pairs (absent: no collision, or an older report).
    #[serde(default)]
    pub col_depth_median_m: Option<f64>,
    /// 90th percentile of the interpenetration depths, metres; `None` as for the median.
    #[serde(default)]
    pub col_depth_p90_m: Option<f64>,
    /// The colliding pairs by class pair, most frequent first (at most
    /// [`COLLIDING_PAIR_ROWS`]; empty for no collision or an older report).
    #[serde(default)]
    pub col_by_pair: Vec<metrics::CollidingClassPair>,
    /// Contacts: the nearest-neighbour gaps of the class pairs the reference rooms
    /// stand side by side, generated beside reference ([`metrics::contacts`]).
    #[serde(default)]
    pub contacts: Vec<metrics::ContactRow>,
    /// R_out: share of generated objects leaving the floor polygon, in [0, 1];
    /// `None` unless the evaluation is floor-conditioned.
    pub r_out: Option<f64>,
    /// Doors blocked: share of the generated rooms with a door in which a piece stands
    /// in a door's clearance ([`metrics::doors_blocked`]); `None` unless the evaluation
    /// is floor-conditioned (or no room has a door, or an older report).
    #[serde(default)]
    pub doors_blocked: Option<f64>,
    /// D_obj: mean absolute difference of the frequent pairs' expected normalised
    /// distances, generated vs reference (0 ideal, at most 2√2).
    pub d_obj: f64,
    /// Mean object count of a generated room (0 for no rooms).
    pub objects_per_room_generated: f64,
    /// Mean object count of a reference room (0 for no rooms).
    pub objects_per_room_reference: f64,
    /// One row per frequent pair of the reference rooms.
    pub pairs: Vec<PairRow>,
    /// Wall adherence per wall class (floor-conditioned evaluations).
    #[serde(default)]
    pub wall: Option<Vec<metrics::WallRow>>,
    /// Share of generated chairs facing their nearest table (within
    /// [`metrics::FACING_DEGREES`]); `None` when no chair stands in a room with a table.
    #[serde(default)]
    pub facing_generated: Option<f64>,
    /// The same share over the reference rooms.
    #[serde(default)]
    pub facing_reference: Option<f64>,
    /// What the settle step moved (from the generated folder's settle.json).
    #[serde(default)]
    pub settle: Option<SettleSummary>,
    /// Wall-clock seconds per stage.
    pub timings: Timings,
}

pub use hierrel_scene::settle::SettleSummary;

/// What the report pictures need beyond the numbers.
pub struct EvalDetails {
    /// Per frequent pair, the distance KDEs of both sides and their expectations.
    pub pairs: Vec<PairStats>,
    /// Per generated room, in input order: the indices of its colliding objects.
    pub colliding: Vec<Vec<usize>>,
    /// Per generated room, in input order: the indices of its objects leaving the
    /// floor polygon (computed whether or not the evaluation is floor-conditioned).
    pub out_of_floor: Vec<Vec<usize>>,
}

/// Scores `generated` against `reference`. `progress(stage, done, total)`.
pub fn evaluate(
    generated: &[Scene],
    reference: &[Scene],
    backbone: Option<&Backbone>,
    opts: &EvalOptions,
    mut progress: impl FnMut(&str, usize, usize),
) -> Result<(EvalReport, EvalDetails), BackboneError> {
    for (set, what) in [(generated, "generated"), (reference, "reference")] {
        if set.is_empty() {
            return Err(BackboneError::NoRooms(what));
        }
    }
    let room = reference.first().or(generated.first()).map_or(RoomType::Bedroom, |s| s.room_type);
    let mut timings = Timings::default();
    let (mut f, mut k, mut s) = (None, None, None);
    if let (Some(bb), false) = (backbone, opts.geometric_only) {
        let cache = opts.feature_cache.as_ref().map(|dir| {
            let mut key = bb.name().into_bytes();
            for sc in reference {
                // The floor too: the render is centred on it.
                key.extend(serde_json::to_vec(&(&sc.id, &sc.objects, &sc.floor)).unwrap_or_default());
            }
            dir.join(format!("features-{:016x}.npy", hierrel_scene::io::fnv1a64(&key)))
        });
        let cached = cache.as_ref().and_then(|p| read_features(p));
        let t0 = Instant::now();
        let render = |set: &[Scene]| set.iter().map(|s| render_fid(s, 256)).collect::<Vec<_>>();
        let gi = render(generated);
        let ri = if cached.is_some() { Vec::new() } else { render(reference) };
        timings.render = t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        let total = gi.len() + ri.len();
        let mut feats = Vec::new();
        let mut done = 0;
        for imgs in [&gi, &ri] {
            if imgs.is_empty() {
                continue;
            }
            let mut parts = Vec::new();
            for chunk in imgs.chunks(opts.batch.max(1) * 4) {
                parts.push(bb.features(chunk, opts.device, opts.batch)?);
                done += chunk.len();
                progress("features", done, total);
            }
            feats.push(tch::Tensor::cat(&parts, 0));
        }
        match cached {
            Some(c) => feats.push(c),
            None => {
                if let Some(p) = &cache {
                    // A failed cache write only costs time next run.
                    let _ = write_features(p, &feats[1]);
                }
            }
        }
        timings.features = t0.elapsed().as_secs_f64();
        let t0 = Instant::now();
        progress("FID/KID/SCA", 0, 1);
        f = Some(fid(&feats[0], &feats[1]));
        k = Some(kid(&feats[0], &feats[1], opts.kid_subsets, opts.kid_subset_size, opts.seed) * 1000.0);
        s = Some(sca(&feats[1], &feats[0], opts.sca_runs, opts.seed));
        progress("FID/KID/SCA", 1, 1);
        timings.image_metrics = t0.elapsed().as_secs_f64();
    }
    let t0 = Instant::now();
    let col = metrics::collisions(generated);
    let (r_out, out_of_floor) = metrics::out_of_floor(generated);
    let (d_obj, pairs) = metrics::d_obj(generated, reference, room);
    let ckl = metrics::ckl(generated, reference, room) * 100.0;
    timings.geometric_metrics = t0.elapsed().as_secs_f64();
    let per_room = |v: &[Scene]| v.iter().map(|s| s.objects.len()).sum::<usize>() as f64 / v.len().max(1) as f64;
    let report = EvalReport {
        room,
        n_generated: generated.len(),
        n_reference: reference.len(),
        backbone: backbone.filter(|_| !opts.geometric_only).map(|b| b.name()),
        fid: f,
        kid_x1000: k,
        sca: s,
        ckl_x100: ckl,
        col_obj: col.col_obj,
        col_scene: col.col_scene,
        col_depth_median_m: metrics::quantile(&col.depths_m, 0.5),
        col_depth_p90_m: metrics::quantile(&col.depths_m, 0.9),
        col_by_pair: col.by_class_pair.iter().take(COLLIDING_PAIR_ROWS).cloned().collect(),
        contacts: metrics::contacts(generated, reference),
        r_out: opts.floor_conditioned.then_some(r_out),
        doors_blocked: opts.floor_conditioned.then(|| metrics::doors_blocked(generated)).flatten(),
        d_obj,
        objects_per_room_generated: per_room(generated),
        objects_per_room_reference: per_room(reference),
        pairs: pairs
            .iter()
            .map(|p| PairRow {
                a: p.pair.0.clone(),
                b: p.pair.1.clone(),
                expected_reference: p.expected_reference.is_finite().then_some(p.expected_reference),
                expected_generated: p.expected_generated.is_finite().then_some(p.expected_generated),
            })
            .collect(),
        wall: opts.floor_conditioned.then(|| metrics::wall_adherence(generated, reference)),
        facing_generated: metrics::facing_share(generated),
        facing_reference: metrics::facing_share(reference),
        settle: None,
        timings,
    };
    Ok((report, EvalDetails { pairs, colliding: col.colliding, out_of_floor }))
}

fn read_features(path: &Path) -> Option<tch::Tensor> {
    let bytes = std::fs::read(path).ok()?;
    let a = hierrel_data::npz::parse_npy(&bytes, &path.display().to_string()).ok()?;
    let v = a.to_f32().ok()?;
    let shape: Vec<i64> = a.shape.iter().map(|d| *d as i64).collect();
    (shape.len() == 2).then(|| tch::Tensor::from_slice(&v).view(shape.as_slice()).to_kind(tch::Kind::Double))
}

fn write_features(path: &Path, f: &tch::Tensor) -> Result<(), Box<dyn std::error::Error>> {
    let f = f.to_kind(tch::Kind::Float).contiguous();
    let (n, d) = (f.size()[0] as usize, f.size()[1] as usize);
    let v: Vec<f32> = Vec::<f32>::try_from(f.flatten(0, -1))?;
    atomic_write(path, &hierrel_data::npz::write_npy(&hierrel_data::npz::NpyArray::f32(vec![n, d], v)))?;
    Ok(())
}

fn fmt(v: Option<f64>, digits: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:.digits$}"),
        Some(_) => "n/a".into(),
        None => "–".into(),
    }
}

/// The markdown table of a report.
pub fn markdown(r: &EvalReport) -> String {
    let mut s = format!(
        "# Evaluation: {} generated {} rooms vs {} reference rooms\n\nBackbone: {}\n\n",
        r.n_generated,
        r.room,
        r.n_reference,
        r.backbone.as_deref().unwrap_or("none (geometric metrics only)")
    );
    s += "| FID ↓ | KID×1000 ↓ | SCA (0.5) | CKL×100 ↓ | Col_obj ↓ | Col_scene ↓ | R_out ↓ | D_obj ↓ |\n";
    s += "|---:|---:|---:|---:|---:|---:|---:|---:|\n";
    s += &format!(
        "| {} | {} | {} | {:.3} | {:.3} | {:.3} | {} | {:.3} |\n\n",
        fmt(r.fid, 2),
        fmt(r.kid_x1000, 3),
        fmt(r.sca, 3),
        r.ckl_x100,
        r.col_obj,
        r.col_scene,
        fmt(r.r_out, 3),
        r.d_obj
    );
    s += &format!(
        "Objects per room: generated {:.2}, reference {:.2}.\n\n",
        r.objects_per_room_generated, r.objects_per_room_reference
    );
    s += "## Frequent pairs (co-occurring in > 50 % of reference rooms)\n\n";
    s += "| pair | E[d] reference | E[d] generated | abs diff |\n|---|---:|---:|---:|\n";
    for p in &r.pairs {
        s += &format!(
            "| {} – {} | {} | {} | {} |\n",
            p.a,
            p.b,
            fmt(p.expected_reference, 3),
            fmt(p.expected_generated, 3),
            fmt(p.expected_generated.zip(p.expected_reference).map(|(g, r)| (g - r).abs()), 3)
        );
    }
    s += "\n## What a designer checks\n\n";
    if let (Some(m), Some(p90)) = (r.col_depth_median_m, r.col_depth_p90_m) {
        s += &format!(
            "Colliding pairs interpenetrate by {:.3} m (median), {:.3} m (90th percentile): the shortest move that parts two footprints.\n",
            m, p90
        );
    }
    if !r.col_by_pair.is_empty() {
        s += "\nColliding pairs by class pair (most frequent first):\n\n| pair | pairs | share | depth median (m) |\n|---|---:|---:|---:|\n";
        for p in &r.col_by_pair {
            s += &format!("| {} – {} | {} | {:.3} | {:.3} |\n", p.a, p.b, p.pairs, p.share, p.depth_median_m);
        }
        s += "\n";
    }
    if !r.contacts.is_empty() {
        s += "Contacts: each object's footprint gap to its nearest neighbour of the other class (m; negative: inside it), where the reference stands them side by side:\n\n";
        s += "| object – neighbour | set | n | p5 | p25 | median | p75 | p95 | IQR | overlapping |\n|---|---|---:|---:|---:|---:|---:|---:|---:|---:|\n";
        for c in &r.contacts {
            for (set, q) in [("reference", Some(&c.reference)), ("generated", c.generated.as_ref())] {
                match q {
                    Some(q) => {
                        s += &format!(
                            "| {} – {} | {set} | {} | {:+.3} | {:+.3} | {:+.3} | {:+.3} | {:+.3} | {:.3} | {:.3} |\n",
                            c.class,
                            c.neighbour,
                            q.n,
                            q.p5,
                            q.p25,
                            q.median,
                            q.p75,
                            q.p95,
                            q.iqr(),
                            q.overlapping
                        )
                    }
                    None => {
                        s += &format!("| {} – {} | {set} | 0 | – | – | – | – | – | – | – |\n", c.class, c.neighbour)
                    }
                }
            }
        }
        s += "\n";
    }
    s += &format!(
        "Chairs facing their nearest table (within {:.0}°): generated {}, reference {}.\n",
        metrics::FACING_DEGREES,
        fmt(r.facing_generated, 3),
        fmt(r.facing_reference, 3)
    );
    if let Some(d) = r.doors_blocked {
        s += &format!("Rooms with a piece in a door's clearance (1 m deep, below 2 m): {d:.3}.\n");
    }
    if let Some(st) = &r.settle {
        s += &format!(
            "Settle step: objects moved {:.3} m on average, at most {:.3} m; {} room(s) left with a conflict.\n",
            st.mean_moved_m, st.max_moved_m, st.unresolved_rooms
        );
    }
    if let Some(rows) = &r.wall {
        s += &format!(
            "\nWall adherence (back on the floor within {:.0} cm of a wall, at most {:.0} cm behind it; classes with ≥ {:.0} % of the data's instances so):\n\n",
            metrics::WALL_DISTANCE_M * 100.0,
            metrics::WALL_BEHIND_TOL_M * 100.0,
            metrics::WALL_CLASS_SHARE * 100.0
        );
        s += "| class | reference | generated | generated instances |\n|---|---:|---:|---:|\n";
        for w in rows {
            s += &format!("| {} | {:.3} | {} | {} |\n", w.class, w.reference, fmt(w.generated, 3), w.generated_count);
        }
    }
    let t = &r.timings;
    s += &format!(
        "\nTimings: render {:.1} s, features {:.1} s, image metrics {:.1} s, geometric metrics {:.1} s.\n",
        t.render, t.features, t.image_metrics, t.geometric_metrics
    );
    s += "\nDefinitions and tolerances: docs/evaluation.md.\n";
    s
}

fn png(img: &image::RgbImage, path: &Path) -> Result<(), hierrel_scene::io::IoError> {
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .map_err(|e| hierrel_scene::io::IoError::Io { path: path.to_path_buf(), source: std::io::Error::other(e) })?;
    atomic_write(path, &bytes)
}

/// Writes the report files into `dir`.
pub fn write(
    dir: &Path,
    r: &EvalReport,
    d: &EvalDetails,
    generated: &[Scene],
    reference: &[Scene],
) -> Result<(), hierrel_scene::io::IoError> {
    let json = serde_json::to_string_pretty(r).unwrap_or_default();
    atomic_write(&dir.join("metrics.json"), json.as_bytes())?;
    atomic_write(&dir.join("metrics.md"), markdown(r).as_bytes())?;
    // KDE plots: generated vs reference per frequent pair.
    let plots: Vec<image::RgbImage> = d
        .pairs
        .iter()
        .map(|p| {
            let mut series = Vec::new();
            for (label, kde, color) in
                [("reference", &p.reference, PALETTE[6]), ("generated", &p.generated, PALETTE[1])]
            {
                if let Some(k) = kde {
                    series.push(Series { label: label.into(), color, points: k.curve(0.0, DISTANCE_MAX, 200) });
                }
            }
            LinePlot {
                title: format!("{} - {}", p.pair.0, p.pair.1),
                x_label: "normalised centroid distance".into(),
                y_label: "density".into(),
                series,
                log_y: false,
            }
            .render(440, 260)
        })
        .collect();
    if !plots.is_empty() {
        png(&contact_sheet(&plots, PLOTS_PER_ROW, PLOT_SHEET_MAX_WIDTH), &dir.join("kde.png"))?;
    }
    // Orientation distributions of the classes in frequent pairs (degrees, 10° bins).
    let mut classes: Vec<&str> = d.pairs.iter().flat_map(|p| [p.pair.0.as_str(), p.pair.1.as_str()]).collect();
    classes.sort();
    classes.dedup();
    let hist = |v: &[f64]| {
        let mut bins = [0.0f64; 36];
        for a in v {
            let deg = a.to_degrees().rem_euclid(360.0);
            bins[((deg / 10.0) as usize).min(35)] += 1.0;
        }
        let n = v.len().max(1) as f64;
        bins.iter().enumerate().map(|(i, c)| (i as f64 * 10.0 + 5.0, c / n)).collect::<Vec<_>>()
    };
    let angle_plots: Vec<image::RgbImage> = classes
        .iter()
        .map(|c| {
            LinePlot {
                title: format!("{c}: orientation"),
                x_label: "yaw (deg)".into(),
                y_label: "share".into(),
                series: vec![
                    Series {
                        label: "reference".into(),
                        color: PALETTE[6],
                        points: hist(&metrics::angles_of(reference, c)),
                    },
                    Series {
                        label: "generated".into(),
                        color: PALETTE[1],
                        points: hist(&metrics::angles_of(generated, c)),
                    },
                ],
                log_y: false,
            }
            .render(440, 260)
        })
        .collect();
    if !angle_plots.is_empty() {
        png(&contact_sheet(&angle_plots, PLOTS_PER_ROW, PLOT_SHEET_MAX_WIDTH), &dir.join("angles.png"))?;
    }
    // Contact sheet of generated rooms with problems marked.
    let views: Vec<image::RgbImage> = generated
        .iter()
        .zip(d.colliding.iter().zip(&d.out_of_floor))
        .take(20)
        .map(|(s, (col, out))| {
            let mut highlight: Vec<(usize, [u8; 3])> = out.iter().map(|i| (*i, [255, 140, 0])).collect();
            highlight.extend(col.iter().map(|i| (*i, [230, 0, 0])));
            render_view(
                s,
                &ViewOptions {
                    size: 360,
                    // The room's number only: the view's title line is as wide as its drawing.
                    title: Some(format!(
                        "{}: {} coll., {} out",
                        s.id.rsplit('_').next().unwrap_or(&s.id),
                        col.len(),
                        out.len()
                    )),
                    highlight,
                    ..Default::default()
                },
            )
        })
        .collect();
    if !views.is_empty() {
        png(&contact_sheet(&views, SHEET_COLUMNS, SHEET_MAX_WIDTH), &dir.join("sheet.png"))?;
    }
    Ok(())
}

/// Generated/data pairs per row of `side_by_side.png`.
const SIDE_BY_SIDE_PAIRS: usize = 4;
/// Plots per row of `kde.png` and `angles.png`, and the widest those sheets get
/// (three 440-pixel plots: no scaling, so their labels stay at full size).
const PLOTS_PER_ROW: usize = 3;
const PLOT_SHEET_MAX_WIDTH: u32 = 1320;

/// `side_by_side.png`: each generated room beside a data room (`partners[i]`, for a
/// floor-conditioned run the data room of the same floor), collisions outlined red
/// and out-of-floor objects orange in both, four pairs a row.
pub fn write_side_by_side(
    dir: &Path,
    generated: &[Scene],
    partners: &[&Scene],
    floor_conditioned: bool,
) -> Result<(), hierrel_scene::io::IoError> {
    let marked = |s: &Scene, label: String| {
        let one = std::slice::from_ref(s);
        let col = metrics::collisions(one).colliding.remove(0);
        let out = if floor_conditioned { metrics::out_of_floor(one).1.remove(0) } else { Vec::new() };
        let mut highlight: Vec<(usize, [u8; 3])> = out.iter().map(|i| (*i, [255, 140, 0])).collect();
        highlight.extend(col.iter().map(|i| (*i, [230, 0, 0])));
        let title = Some(format!("{label}: {} coll., {} out", col.len(), out.len()));
        render_view(s, &ViewOptions { size: 300, title, highlight, legend: false })
    };
    let mut views = Vec::new();
    for (k, (g, d)) in generated.iter().zip(partners).take(20).enumerate() {
        views.push(marked(g, format!("gen {k}")));
        views.push(marked(d, "data".into()));
    }
    if !views.is_empty() {
        png(&contact_sheet(&views, 2 * SIDE_BY_SIDE_PAIRS, SHEET_MAX_WIDTH), &dir.join("side_by_side.png"))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::{evaluate, EvalOptions, PairRow};

    /// An empty set is an error naming it, not a panic.
    #[test]
    fn empty_sets_are_refused() {
        let table = hierrel_data::future::shipped_extent_table().expect("table");
        let cfg = hierrel_data::synth::SynthConfig {
            room: hierrel_scene::RoomType::Bedroom,
            count: 2,
            seed: 1,
            test_fraction: 0.0,
        };
        let rooms = hierrel_data::synth::synthesize(&cfg, &table).expect("synth").scenes;
        let opts = EvalOptions::default();
        let e = evaluate(&[], &rooms, None, &opts, |_, _, _| {}).err().expect("refused");
        assert!(e.to_string().contains("no generated rooms"), "{e}");
        let e = evaluate(&rooms, &[], None, &opts, |_, _, _| {}).err().expect("refused");
        assert!(e.to_string().contains("no reference rooms"), "{e}");
    }

    /// A pair that the generated rooms never hold has no expectation: it is written as
    /// null and must read back (NaN in an f64 field made metrics.json unreadable).
    #[test]
    fn a_pair_missing_from_one_side_reads_back() {
        let row = PairRow {
            a: "double_bed".into(),
            b: "nightstand".into(),
            expected_reference: Some(0.63),
            expected_generated: None,
        };
        let text = serde_json::to_string(&row).expect("serialises");
        assert!(text.contains("\"expected_generated\":null"), "{text}");
        let back: PairRow = serde_json::from_str(&text).expect("reads back");
        assert_eq!(back, row);
    }
}
