//! `hierrel model curves`: quality against compute for training runs.
//!
//! A run's training time comes from its `log.jsonl` (the wall-clock seconds of each
//! step, summed up to a snapshot's step; or `log.jsonl.gz`, as `runs/` keeps it) and its samples seen from `train.batch`; its
//! quality from `eval/step-NNNNNNN/s<seed>/metrics.json` (mean and spread over seeds).

use crate::common::save_png;
use anyhow::{bail, Context, Result};
use hierrel_eval::report::EvalReport;
use hierrel_model::train::{parse_log, read_log, StepLog, TrainConfig, CONFIG_FILE, LOG_FILE};
use hierrel_scene::io as sio;
use hierrel_scene::plot::{LinePlot, Series, PALETTE};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// One scored snapshot of one run.
struct Point {
    step: u64,
    samples: f64,
    hours: f64,
    reports: Vec<EvalReport>,
}

/// A metric of the plots and table: name, getter, decimals.
type Metric = (&'static str, fn(&EvalReport) -> Option<f64>, usize);

const METRICS: [Metric; 7] = [
    ("FID", |r| r.fid, 2),
    ("KIDx1000", |r| r.kid_x1000, 2),
    ("SCA", |r| r.sca, 3),
    ("Col_obj", |r| Some(r.col_obj), 3),
    ("Col_scene", |r| Some(r.col_scene), 3),
    ("Col_depth_m", |r| r.col_depth_median_m, 3),
    ("D_obj", |r| Some(r.d_obj), 3),
];

/// Mean and sample standard deviation (0 for one value); `None` if no value.
fn mean_sd(v: &[f64]) -> Option<(f64, f64)> {
    if v.is_empty() {
        return None;
    }
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let sd = if v.len() > 1 { (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (n - 1.0)).sqrt() } else { 0.0 };
    Some((m, sd))
}

/// The run's step log: `log.jsonl`, else `log.jsonl.gz`; an error without either (the
/// snapshots' training hours would be unknown).
fn run_log(run: &Path) -> Result<Vec<StepLog>> {
    let plain = run.join(LOG_FILE);
    if plain.is_file() {
        return Ok(read_log(&plain)?);
    }
    let gz = run.join(format!("{LOG_FILE}.gz"));
    if gz.is_file() {
        use std::io::Read;
        let file = std::fs::File::open(&gz).with_context(|| gz.display().to_string())?;
        let mut text = String::new();
        flate2::read::GzDecoder::new(file)
            .read_to_string(&mut text)
            .with_context(|| format!("{}: not a gzip-compressed {LOG_FILE}", gz.display()))?;
        return Ok(parse_log(&text));
    }
    bail!("{}: no {LOG_FILE} (or {LOG_FILE}.gz), so the training hours of its snapshots are unknown", run.display())
}

fn run_points(run: &Path) -> Result<(String, usize, Vec<Point>)> {
    let cfg_path = run.join(CONFIG_FILE);
    if !cfg_path.is_file() {
        bail!("{}: not a training run folder (expected {CONFIG_FILE})", run.display());
    }
    let cfg = TrainConfig::load(&cfg_path)?;
    let log = run_log(run)?;
    let mut cumulative = BTreeMap::new();
    let mut acc = 0.0;
    for r in &log {
        acc += r.seconds;
        cumulative.insert(r.step, acc);
    }
    let mut by_step: BTreeMap<u64, Vec<EvalReport>> = BTreeMap::new();
    let eval = run.join("eval");
    if eval.is_dir() {
        for snap in std::fs::read_dir(&eval).with_context(|| eval.display().to_string())? {
            let snap = snap?.path();
            let Some(step) = snap
                .file_name()
                .and_then(|n| n.to_str())
                .and_then(|n| n.strip_prefix("step-"))
                .and_then(|n| n.parse::<u64>().ok())
            else {
                continue;
            };
            for seed in std::fs::read_dir(&snap).with_context(|| snap.display().to_string())? {
                let m = seed?.path().join("metrics.json");
                if m.is_file() {
                    let text = std::fs::read_to_string(&m).with_context(|| m.display().to_string())?;
                    let r: EvalReport =
                        serde_json::from_str(&text).with_context(|| format!("{}: not a metrics.json", m.display()))?;
                    by_step.entry(step).or_default().push(r);
                }
            }
        }
    }
    let points = by_step
        .into_iter()
        .map(|(step, reports)| Point {
            step,
            samples: (step as f64) * cfg.train.batch as f64,
            // The log's last step at or before the snapshot (a run's log starts at 1).
            hours: cumulative.range(..=step).next_back().map(|(_, s)| *s).unwrap_or(0.0) / 3600.0,
            reports,
        })
        .collect();
    Ok((cfg.name, cfg.train.threads, points))
}

/// Writes `<metric>_vs_hours.png`, `<metric>_vs_samples.png` and `curves.md` into `out`.
pub fn run(runs: &[PathBuf], out: &Path) -> Result<()> {
    let mut all = Vec::new();
    for run in runs {
        all.push(run_points(run)?);
    }
    if all.iter().all(|(_, _, p)| p.is_empty()) {
        bail!("no scored snapshots under <run>/eval/step-*/s*/metrics.json in {} run(s)", runs.len());
    }
    std::fs::create_dir_all(out).with_context(|| out.display().to_string())?;
    let mut md = String::from("| run | threads | step | samples (M) | training hours | seeds |");
    let mut rule = String::from("|---|---:|---:|---:|---:|---:|");
    for (name, _, _) in METRICS {
        md += &format!(" {name} |");
        rule += "---:|";
    }
    md = format!("{md}\n{rule}\n");
    for (run, threads, pts) in &all {
        for p in pts {
            md += &format!(
                "| {run} | {threads} | {} | {:.2} | {:.2} | {} |",
                p.step,
                p.samples / 1e6,
                p.hours,
                p.reports.len()
            );
            for (_, get, d) in METRICS {
                let v: Vec<f64> = p.reports.iter().filter_map(get).collect();
                md += &match mean_sd(&v) {
                    Some((m, sd)) if v.len() > 1 => format!(" {m:.d$} ± {sd:.d$} |"),
                    Some((m, _)) => format!(" {m:.d$} |"),
                    None => " – |".into(),
                };
            }
            md.push('\n');
        }
    }
    md += "\n± is the sample standard deviation over the seeds (docs/results.md's tables give max − min).\n";
    sio::atomic_write(&out.join("curves.md"), md.as_bytes())?;
    type Axis = (&'static str, &'static str, fn(&Point) -> f64);
    let axes: [Axis; 2] = [
        ("hours", "training hours (wall clock of the steps)", |p| p.hours),
        ("samples", "samples seen (millions)", |p| p.samples / 1e6),
    ];
    for (metric, get, _) in METRICS {
        for (axis, label, x) in axes {
            let series: Vec<Series> = all
                .iter()
                .enumerate()
                .map(|(k, (run, _, pts))| Series {
                    label: run.clone(),
                    color: PALETTE[k % PALETTE.len()],
                    points: pts
                        .iter()
                        .filter_map(|p| {
                            let v: Vec<f64> = p.reports.iter().filter_map(get).collect();
                            mean_sd(&v).map(|(m, _)| (x(p), m))
                        })
                        .collect(),
                })
                .collect();
            if series.iter().all(|s: &Series| s.points.is_empty()) {
                continue; // e.g. image metrics of geometric-only evaluations
            }
            let plot = LinePlot {
                title: format!("{metric} (raw sampling, mean over seeds)"),
                x_label: label.into(),
                y_label: metric.into(),
                series,
                log_y: false,
            };
            save_png(&plot.render(640, 400), &out.join(format!("{metric}_vs_{axis}.png")))?;
        }
    }
    println!("{} run(s) -> {}", all.len(), out.join("curves.md").display());
    Ok(())
}
