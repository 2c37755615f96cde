//! Running one generation request: the checks, the sampling and the output folder
//! (rooms, renders, `sheet.png`, `settle.json`), for `hierrel generate` and `hierrel serve`.

use crate::common::save_png;
use anyhow::{anyhow, bail, Context, Result};
use hierrel_config::request::{GenerateRequest, SamplerKind, TaskKind};
use hierrel_model::generate::{generate_reported, Request, SamplerChoice, Task};
use hierrel_model::guidance::GuidanceConfig;
use hierrel_model::model::{resolve_model, LayoutModel};
use hierrel_scene::io as sio;
use hierrel_scene::render::{self, ViewOptions};
use hierrel_scene::settle::SettleSummary;
use hierrel_scene::Scene;
use std::path::{Path, PathBuf};

/// Where a request came from, for its error messages: `FILE: ` for a request file,
/// and whether its fields were given as flags (`--count`) or as JSON fields (`count`).
pub struct RequestOrigin {
    /// `FILE: ` (or `request: `) before each message, or nothing.
    pub prefix: String,
    /// Fields are named as flags (`--count`) rather than as JSON fields (`count`).
    pub flags: bool,
}

impl RequestOrigin {
    fn field(&self, e: impl std::fmt::Display) -> anyhow::Error {
        anyhow!("{}{}{e}", self.prefix, if self.flags { "--" } else { "" })
    }
}

/// Loaded models kept by folder: `hierrel serve` loads each once, and again only when
/// its card or weights changed on disk (size or modification time).
pub struct ModelCache {
    device: tch::Device,
    models: std::collections::HashMap<PathBuf, (FolderStamp, LayoutModel)>,
}

/// The size and modification time of each file of a model folder, in name order.
type FolderStamp = Vec<(u64, Option<std::time::SystemTime>)>;

impl ModelCache {
    /// An empty cache that loads models onto `device`.
    pub fn new(device: tch::Device) -> Self {
        Self { device, models: Default::default() }
    }

    /// The size and modification time of every file of a model folder.
    fn stamp(dir: &Path) -> FolderStamp {
        let mut files: Vec<PathBuf> = std::fs::read_dir(dir)
            .map(|it| it.filter_map(|e| e.ok().map(|e| e.path())).filter(|p| p.is_file()).collect())
            .unwrap_or_default();
        files.sort();
        files.iter().filter_map(|p| std::fs::metadata(p).ok()).map(|m| (m.len(), m.modified().ok())).collect()
    }

    /// The model in `dir`, loaded now or earlier (then checked to be unchanged).
    pub fn get(&mut self, dir: &Path) -> Result<&LayoutModel> {
        let stamp = Self::stamp(dir);
        let fresh = self.models.get(dir).is_some_and(|(s, _)| *s == stamp);
        if !fresh {
            let model = LayoutModel::load(dir, self.device)?;
            self.models.insert(dir.to_path_buf(), (stamp, model));
        }
        self.models.get(dir).map(|(_, m)| m).ok_or_else(|| anyhow!("{}: model not loaded", dir.display()))
    }
}

/// What one request produced: the rooms, the settle reports and a one-line summary.
pub struct RequestOutcome {
    /// The generated rooms.
    pub scenes: Vec<Scene>,
    /// `settle.json`'s document, when the settle step ran.
    pub settle: Option<serde_json::Value>,
    /// The settle step's displacement over all rooms, when it ran.
    pub settle_summary: Option<SettleSummary>,
    /// How long the generation took, seconds.
    pub seconds: f64,
    /// The one-line summary `hierrel generate` prints.
    pub summary: String,
}

/// Runs one generation request, as `hierrel generate` and `hierrel serve` both do:
/// checked whole before the model samples; with `out` set, the rooms, their renders,
/// `sheet.png` and `settle.json` are written there (an earlier run's only replaced
/// with `overwrite`). `progress(done, total)` in rooms.
pub fn run_request(
    r: &GenerateRequest,
    origin: &RequestOrigin,
    models: &mut ModelCache,
    progress: &mut dyn FnMut(usize, usize),
) -> Result<RequestOutcome> {
    r.validate().map_err(|e| origin.field(e))?;
    let name = r.model_name().map_err(|e| origin.field(e))?;
    let dir = resolve_model(&name)?;
    let model = models.get(&dir)?;
    let room = model.card.room_type;
    if let Some(want) = r.room {
        if want != room {
            bail!("{}room {want}: the model '{}' ({}) generates {room}", origin.field(""), name, dir.display());
        }
    }
    for (i, o) in r.objects.iter().enumerate() {
        if room.class_index(&o.class).is_none() {
            bail!(
                "{}objects[{i}].class: '{}' is not a {room} class, and the model '{name}' generates {room}",
                origin.prefix,
                o.class
            );
        }
    }
    let sampler = match r.sampler {
        SamplerKind::Ddpm => SamplerChoice::Ddpm,
        SamplerKind::Ddim => SamplerChoice::Ddim { steps: r.steps, eta: r.eta },
    };
    let task = match r.task {
        TaskKind::Unconditional => Task::Unconditional,
        TaskKind::Rearrange => Task::Rearrange(r.objects.clone()),
        TaskKind::Complete => Task::Complete(r.objects.clone()),
    };
    let req = Request {
        count: r.count,
        seed: r.seed,
        sampler,
        floors: r.floors.iter().map(|f| f.floor.clone()).collect(),
        doors: r.floors.iter().map(|f| f.doors.clone()).collect(),
        task,
        guidance: r.guidance.apply(model.card.guidance.as_ref()),
        batch: r.batch,
        id_prefix: format!("{}_s{}", model.card.name, r.seed),
    };
    hierrel_model::generate::check_request(model, &req)?;
    // The folder is locked and checked only for a request that can run.
    let mut old = Vec::new();
    let _lock = match &r.out {
        Some(out) => {
            let lock = sio::FolderLock::acquire(out, "generate")?;
            old = generated_files(out);
            let old_rooms = old.iter().filter(|p| p.extension().is_some_and(|e| e == "json")).count();
            if old_rooms > 0 && !r.overwrite {
                bail!(
                    "{}: holds {} rooms of an earlier run: pass --overwrite to replace them, or choose another --out",
                    out.display(),
                    old_rooms
                );
            }
            Some(lock)
        }
        None => None,
    };
    let t0 = std::time::Instant::now();
    let generation = generate_reported(model, &req, progress)?;
    let dt = t0.elapsed().as_secs_f64();
    let scenes = generation.scenes;
    let (settle, settle_summary) = if generation.settle.is_empty() {
        (None, None)
    } else {
        let report = SettleFile::new(&req.guidance, &scenes, &generation.settle);
        (Some(serde_json::to_value(&report).context("writing settle.json")?), Some(report.summary))
    };
    if let Some(out) = &r.out {
        std::fs::create_dir_all(out).with_context(|| format!("creating {}", out.display()))?;
        // overwrite: the earlier run's rooms go only now that the new ones exist.
        for p in &old {
            std::fs::remove_file(p).with_context(|| format!("removing the earlier run's {}", p.display()))?;
        }
        if let Some(doc) = &settle {
            let text = serde_json::to_string_pretty(doc).context("writing settle.json")?;
            sio::atomic_write(&out.join(SETTLE_FILE), text.as_bytes())?;
        }
        let mut views = Vec::new();
        let stems = sio::file_stems(scenes.iter().map(|s| s.id.as_str())).map_err(|e| anyhow!("generate: {e}"))?;
        for (s, stem) in scenes.iter().zip(&stems) {
            sio::save_scene(&out.join(format!("{stem}.json")), s)?;
            if r.render {
                let img =
                    render::render_view(s, &ViewOptions { size: 420, title: Some(s.id.clone()), ..Default::default() });
                save_png(&img, &out.join(format!("{stem}.png")))?;
                views.push(img);
            }
        }
        if !views.is_empty() {
            save_png(
                &render::contact_sheet(&views, render::SHEET_COLUMNS, render::SHEET_MAX_WIDTH),
                &out.join("sheet.png"),
            )?;
        }
    }
    let objs: usize = scenes.iter().map(|s| s.objects.len()).sum();
    let summary = format!(
        "{} {room} rooms ({} objects) from {} with {}, guidance {}{} in {:.2} s ({:.3} s per room){}",
        scenes.len(),
        objs,
        model.card.name,
        match sampler {
            SamplerChoice::Ddpm => format!("DDPM-{}", model.schedule.steps()),
            SamplerChoice::Ddim { steps, eta } => format!("DDIM-{steps} (η {eta})"),
        },
        req.guidance.mode,
        if req.guidance.settles() { " + settle" } else { "" },
        dt,
        dt / scenes.len().max(1) as f64,
        r.out.as_ref().map(|o| format!(" -> {}", o.display())).unwrap_or_default()
    );
    Ok(RequestOutcome { scenes, settle, settle_summary, seconds: dt, summary })
}

/// Scene files (and their renders) a generate run left in `dir`.
fn generated_files(dir: &Path) -> Vec<PathBuf> {
    let Ok(entries) = std::fs::read_dir(dir) else { return Vec::new() };
    let mut out = Vec::new();
    for p in entries.filter_map(|e| e.ok().map(|e| e.path())) {
        let name = p.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
        if name == SETTLE_FILE || name == "sheet.png" {
            out.push(p);
        } else if p.extension().is_some_and(|e| e == "json") && sio::load_scene(&p).is_ok() {
            let png = p.with_extension("png");
            if png.is_file() {
                out.push(png);
            }
            out.push(p);
        }
    }
    out
}

/// `settle.json` of a generate output folder ([`sio::SETTLE_REPORT_FILE`]): the
/// settings and, per room, how far the settle step moved its objects and what it left.
const SETTLE_FILE: &str = sio::SETTLE_REPORT_FILE;

#[derive(serde::Serialize)]
struct SettleRoom<'a> {
    id: &'a str,
    #[serde(flatten)]
    report: &'a hierrel_scene::settle::SettleReport,
}

#[derive(serde::Serialize)]
struct SettleFile<'a> {
    format: &'static str,
    guidance: &'a GuidanceConfig,
    #[serde(flatten)]
    summary: SettleSummary,
    rooms: Vec<SettleRoom<'a>>,
}

impl<'a> SettleFile<'a> {
    fn new(g: &'a GuidanceConfig, scenes: &'a [Scene], reports: &'a [hierrel_scene::settle::SettleReport]) -> Self {
        Self {
            format: "hierrel.settle",
            guidance: g,
            summary: SettleSummary::of(reports),
            rooms: scenes.iter().zip(reports).map(|(s, r)| SettleRoom { id: &s.id, report: r }).collect(),
        }
    }
}
