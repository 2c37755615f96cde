//! `log.jsonl` (one line per step) and the loss curve drawn from it.

use super::{io, read_validation, CURVE_FILE, HELDOUT_CURVE_FILE, LOG_FILE, VALIDATION_FILE};
use crate::model::ModelError;
use hierrel_scene::io::atomic_write;
use hierrel_scene::plot::{LinePlot, Series, PALETTE};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// One step's numbers (one line of `log.jsonl`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StepLog {
    /// Steps done, this one included (1 for the first step of a run).
    pub step: u64,
    /// The weighted total.
    pub loss: f64,
    /// The diffusion term: mean squared error of the network output against its
    /// target, over all entries or summed per part (box, class, feature).
    pub diffusion: f64,
    /// Unweighted O2R triplet loss (0 when off).
    pub o2r: f64,
    /// Unweighted O2O triplet loss (0 when off).
    pub o2o: f64,
    /// Unweighted C2C triplet loss (0 when off).
    pub c2c: f64,
    /// Unweighted box-IoU collision term (0 when off).
    pub collision: f64,
    /// The out-of-floor term, metres (0 when off).
    #[serde(default)]
    pub floor: f64,
    /// The wall-contact term, metres (0 when off).
    #[serde(default)]
    pub wall: f64,
    /// Wall-clock seconds the step took.
    pub seconds: f64,
    /// Learning rate of the step (0 in logs written before it was recorded).
    #[serde(default)]
    pub lr: f64,
    /// The spike guard (`train.skip_loss_spikes`) did not apply this step: the
    /// weights, Adam's moments and the EMA are those of the step before. Written
    /// only when true.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub skipped: bool,
}

/// Reads `log.jsonl`; lines that do not parse (a line cut by a kill) are skipped.
pub fn read_log(path: &Path) -> Result<Vec<StepLog>, ModelError> {
    if !path.exists() {
        return Ok(Vec::new());
    }
    let text = std::fs::read_to_string(path).map_err(io(path))?;
    Ok(parse_log(&text))
}

/// The steps of a `log.jsonl` text (read from a file or decompressed from
/// `log.jsonl.gz`); lines that do not parse (a line cut by a kill) are skipped.
pub fn parse_log(text: &str) -> Vec<StepLog> {
    text.lines().filter_map(|l| serde_json::from_str(l).ok()).collect()
}

/// The text of `log.jsonl` at `path` with only the lines of steps up to `step`: the
/// log of the checkpoint at `step` (a killed run logs steps its checkpoint lacks).
pub fn log_up_to(path: &Path, step: u64) -> Result<String, ModelError> {
    Ok(lines_up_to(read_log(path)?, |r| r.step, step))
}

/// `records` as JSON lines, those of steps up to `step` only (a run's log and its
/// `validation.jsonl` are cut back to a checkpoint alike).
pub(super) fn lines_up_to<T: serde::Serialize>(records: Vec<T>, step_of: impl Fn(&T) -> u64, step: u64) -> String {
    records
        .into_iter()
        .filter(|r| step_of(r) <= step)
        .filter_map(|r| serde_json::to_string(&r).ok())
        .map(|l| l + "\n")
        .collect()
}

/// Keeps only the log lines of steps up to `step` (atomically); returns those steps.
pub(super) fn truncate_log(path: &Path, step: u64) -> Result<Vec<StepLog>, ModelError> {
    let kept: Vec<StepLog> = read_log(path)?.into_iter().filter(|r| r.step <= step).collect();
    atomic_write(path, lines_up_to(kept.clone(), |r| r.step, step).as_bytes())?;
    Ok(kept)
}

/// Exponential moving average of `(step, value)` points (smoothing 0.98 per step).
fn ema(points: impl Iterator<Item = (f64, f64)>) -> Vec<(f64, f64)> {
    let mut acc: Option<f64> = None;
    points
        .map(|(x, y)| {
            let a = acc.map_or(y, |a| 0.98 * a + 0.02 * y);
            acc = Some(a);
            (x, a)
        })
        .collect()
}

/// Draws `loss.png` from the run's `log.jsonl`: the diffusion loss and every
/// active triplet/collision loss (unweighted), smoothed, on a log scale, titled
/// `name` (the run's or the packed model's); with a `validation.jsonl`, the
/// held-out and training-room diffusion losses at fixed noise on a plot of their own
/// (`heldout.png`).
pub fn write_curve(dir: &Path, name: &str) -> Result<(), ModelError> {
    let log = read_log(&dir.join(LOG_FILE))?;
    let mut series = Vec::new();
    type Get = fn(&StepLog) -> f64;
    let parts: [(&str, Get); 7] = [
        ("diffusion", |r| r.diffusion),
        ("O2R", |r| r.o2r),
        ("O2O", |r| r.o2o),
        ("C2C", |r| r.c2c),
        ("collision", |r| r.collision),
        ("floor", |r| r.floor),
        ("wall", |r| r.wall),
    ];
    for (i, (name, get)) in parts.iter().enumerate() {
        if log.iter().any(|r| get(r) > 0.0) {
            series.push(Series {
                label: name.to_string(),
                color: PALETTE[i],
                points: ema(log.iter().map(|r| (r.step as f64, get(r)))),
            });
        }
    }
    let plot = LinePlot {
        title: format!("{name}: training losses (EMA 0.98, unweighted)"),
        x_label: "training step (batches)".into(),
        y_label: "loss (unitless, log scale)".into(),
        series,
        log_y: true,
    };
    write_png(&dir.join(CURVE_FILE), &plot)?;
    // The probes differ by a few per cent: on a linear scale of their own, not the
    // log scale of the terms above, where they would lie on one line.
    let val = read_validation(&dir.join(VALIDATION_FILE))?;
    if !val.is_empty() {
        type GetV = fn(&super::ValidationLog) -> f64;
        let probes: [(&str, GetV); 2] = [("held-out rooms", |r| r.held_out), ("training rooms", |r| r.training)];
        let plot = LinePlot {
            title: format!("{name}: diffusion loss at fixed noise, EMA weights"),
            x_label: "training step (batches)".into(),
            y_label: "loss".into(),
            series: probes
                .iter()
                .enumerate()
                .map(|(i, (label, get))| Series {
                    label: label.to_string(),
                    color: PALETTE[i],
                    points: val.iter().map(|r| (r.step as f64, get(r))).collect(),
                })
                .collect(),
            log_y: false,
        };
        write_png(&dir.join(HELDOUT_CURVE_FILE), &plot)?;
    }
    Ok(())
}

fn write_png(path: &Path, plot: &LinePlot) -> Result<(), ModelError> {
    let img = plot.render(720, 420);
    let mut bytes = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut bytes), image::ImageFormat::Png)
        .map_err(|e| ModelError::Invalid(e.to_string()))?;
    atomic_write(path, &bytes)?;
    Ok(())
}
