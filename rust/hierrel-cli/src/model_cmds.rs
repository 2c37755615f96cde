//! `hierrel train`, `hierrel generate` and `hierrel model`.

use anyhow::{anyhow, bail, Context, Result};
use clap::{Args, Subcommand};
use hierrel_config::request::{FloorSpec, GenerateRequest, GuidanceOverrides, SamplerKind, TaskKind};
use hierrel_model::generate::{generate_reported, Request, SamplerChoice, Task};
use hierrel_model::guidance::{GuidanceConfig, GuidanceMode};
use hierrel_model::model::{resolve_model, LayoutModel, CARD_FILE};
use hierrel_model::train::{Trainer, CONFIG_FILE, CURVE_FILE, LOG_FILE};
use hierrel_scene::io as sio;
use hierrel_scene::render::{self, ViewOptions};
use hierrel_scene::settle::SettleSummary;
use hierrel_scene::{RoomType, Scene};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};

#[derive(Args)]
pub struct TrainArgs {
    /// The TOML training configuration.
    #[arg(long)]
    config: PathBuf,
    /// The run folder (default: out/train/<name>).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Continue the checkpoint in the run folder.
    #[arg(long)]
    resume: bool,
    /// Train on CPU even when a GPU is visible.
    #[arg(long)]
    cpu: bool,
    /// Only check the configuration (parse and validate) and exit.
    #[arg(long)]
    check: bool,
}

#[derive(Args)]
pub struct GenerateArgs {
    /// A request file (JSON, docs/schema/request.schema.json; `hierrel schema request`
    /// prints the schema): every setting below in one document. Flags given beside it
    /// override its fields.
    #[arg(long)]
    request: Option<PathBuf>,
    /// A model folder or the name of a shipped model (assets/models/NAME). Default:
    /// <room>-uncond, or <room>-floor with --floor.
    #[arg(long)]
    model: Option<String>,
    /// Room type (checked against the model's).
    #[arg(long)]
    room: Option<RoomType>,
    /// Rooms to generate [default: 1].
    #[arg(long)]
    count: Option<usize>,
    /// [default: 0]
    #[arg(long)]
    seed: Option<u64>,
    /// Floor plans: a scene file or folder; room i takes the floor of scene i mod N.
    #[arg(long)]
    floor: Option<PathBuf>,
    /// Rearrangement: re-place the objects of this scene file (its first room).
    #[arg(long, conflicts_with = "keep")]
    objects: Option<PathBuf>,
    /// Completion: keep the objects of this scene file (its first room), add the rest.
    #[arg(long)]
    keep: Option<PathBuf>,
    /// ddim, or ddpm (all steps, the paper's) [default: ddim].
    #[arg(long, value_enum)]
    sampler: Option<SamplerArg>,
    /// DDIM steps [default: 50].
    #[arg(long)]
    steps: Option<usize>,
    /// DDIM η: 0 deterministic, 1 ancestral on the respaced schedule (both are
    /// reproducible by seed) [default: 1].
    #[arg(long)]
    eta: Option<f64>,
    /// Rooms sampled together [default: 64].
    #[arg(long)]
    batch: Option<usize>,
    #[command(flatten)]
    guidance: GuidanceArgs,
    /// Output folder: one <id>.json and <id>.png per room, sheet.png, and
    /// settle.json (how far the settle step moved each room's objects).
    #[arg(long)]
    out: Option<PathBuf>,
    /// Skip the PNG renders.
    #[arg(long)]
    no_render: bool,
    /// Replace the rooms an earlier run left in --out (without it, such a folder is
    /// refused: old rooms would stay beside the new ones and be counted with them).
    #[arg(long)]
    overwrite: bool,
    /// Sample on CPU even when a GPU is visible.
    #[arg(long)]
    cpu: bool,
    /// libtorch threads [default: the cores not busy at start, from the load average].
    #[arg(long)]
    threads: Option<usize>,
}

/// `--sampler`.
#[derive(Clone, Copy, clap::ValueEnum)]
pub enum SamplerArg {
    Ddim,
    Ddpm,
}

/// Physical guidance and the settle step (defaults: the model card's `guidance`,
/// else guidance `all` with the settle step).
#[derive(Args, Clone, Default)]
pub struct GuidanceArgs {
    /// none (raw samples, bit for bit as without guidance), collision, floor
    /// (out-of-floor and doors; floor-conditioned models) or all.
    #[arg(long)]
    pub guidance: Option<GuidanceMode>,
    /// Weight of the collision penalty (the penalties are all m²; weights trade them
    /// off where several act on one object; 0 switches one off; default 1).
    #[arg(long)]
    pub collision_weight: Option<f64>,
    /// Weight of the out-of-floor penalty.
    #[arg(long)]
    pub floor_weight: Option<f64>,
    /// Weight of the door-clearance penalty.
    #[arg(long)]
    pub door_weight: Option<f64>,
    /// Guide the angles too (radians per m² per radian; 0: translations only).
    #[arg(long)]
    pub angle_weight: Option<f64>,
    /// Guided steps at the end of sampling (default: a fifth of the sampler's steps).
    #[arg(long)]
    pub guidance_steps: Option<usize>,
    /// Largest move per guided step along x and z, metres (default 2 m / steps: 0.2 m for DDIM-50).
    #[arg(long)]
    pub guidance_clip: Option<f64>,
    /// The settle step after sampling: true or false (default: on unless --guidance none).
    #[arg(long)]
    pub settle: Option<bool>,
    /// In the settle step, turn every near-axis yaw (within 10°) square to the axis
    /// where that adds no conflict (default: the card's setting, else false).
    #[arg(long)]
    pub square_up: Option<bool>,
}

impl GuidanceArgs {
    /// The changes these flags ask for.
    fn overrides(&self) -> GuidanceOverrides {
        GuidanceOverrides {
            mode: self.guidance,
            collision_weight: self.collision_weight,
            floor_weight: self.floor_weight,
            door_weight: self.door_weight,
            angle_weight: self.angle_weight,
            last_steps: self.guidance_steps,
            clip_m: self.guidance_clip,
            settle: self.settle,
            square_up: self.square_up,
        }
    }
}

impl GenerateArgs {
    /// The request these flags (on top of `--request`'s file, if any) make. Scene files
    /// named by --floor, --objects and --keep are read into it.
    fn request(&self) -> Result<GenerateRequest> {
        let mut r = match &self.request {
            Some(p) => GenerateRequest::load(p)?,
            None => GenerateRequest::default(),
        };
        if self.model.is_some() {
            r.model = self.model.clone();
        }
        if self.room.is_some() {
            r.room = self.room;
        }
        if let Some(v) = self.count {
            r.count = v;
        }
        if let Some(v) = self.seed {
            r.seed = v;
        }
        if let Some(v) = self.sampler {
            r.sampler = match v {
                SamplerArg::Ddim => SamplerKind::Ddim,
                SamplerArg::Ddpm => SamplerKind::Ddpm,
            };
        }
        if let Some(v) = self.steps {
            r.steps = v;
        }
        if let Some(v) = self.eta {
            r.eta = v;
        }
        if let Some(v) = self.batch {
            r.batch = v;
        }
        r.guidance = self.guidance.overrides().over(&r.guidance);
        if let Some(p) = &self.floor {
            let s = sio::load_scenes(p)?;
            if s.is_empty() {
                bail!("{}: no rooms to take a floor plan from", p.display());
            }
            r.floors = s.into_iter().map(|s| FloorSpec { floor: s.floor, doors: s.doors }).collect();
        }
        for (path, task) in [(&self.objects, TaskKind::Rearrange), (&self.keep, TaskKind::Complete)] {
            if let Some(p) = path {
                let scenes = sio::load_scenes(p)?;
                let Some(s) = scenes.into_iter().next() else { bail!("{}: no rooms", p.display()) };
                if let Some(room) = r.room {
                    if s.room_type != room {
                        bail!("{}: room '{}' is a {}, the request is for {room}", p.display(), s.id, s.room_type);
                    }
                }
                r.task = task;
                r.objects = s.objects;
                if r.room.is_none() && r.model.is_none() {
                    r.room = Some(s.room_type);
                }
            }
        }
        if self.out.is_some() {
            r.out = self.out.clone();
        }
        if self.no_render {
            r.render = false;
        }
        if self.overwrite {
            r.overwrite = true;
        }
        Ok(r)
    }
}

#[derive(Subcommand)]
pub enum ModelCmd {
    /// Print a model's card: room, classes, size, training.
    Info { model: String },
    /// Copy a training run's final checkpoint into a model folder (float16 weights,
    /// card, config, log and loss curve), as the shipped models are made.
    Pack {
        run: PathBuf,
        #[arg(long)]
        out: PathBuf,
        /// Keep float32 weights.
        #[arg(long)]
        full: bool,
        /// The packed model's name (its card's `name`, which prefixes the ids of the
        /// rooms it generates) [default: the run's name].
        #[arg(long)]
        name: Option<String>,
    },
    /// Quality against compute for training runs: each run's scored snapshots
    /// (`<run>/eval/step-NNNNNNN/s<seed>/metrics.json`, from examples/study.sh) against
    /// training hours and samples seen, as PNG plots and a markdown table.
    Curves {
        /// Run folders.
        #[arg(required = true)]
        runs: Vec<PathBuf>,
        #[arg(long)]
        out: PathBuf,
    },
}

pub fn train(a: TrainArgs) -> Result<()> {
    let cfg = hierrel_model::train::TrainConfig::load(&a.config)?;
    if a.check {
        for w in hierrel_model::train::check_sources(&cfg, a.config.parent().unwrap_or(Path::new(".")))? {
            eprintln!("warning: {w}");
        }
        let l = &cfg.losses;
        println!(
            "{}: ok ({} {}, {} steps at batch {}, losses O2R {} O2O {} C2C {} form {:?} iou {:?}, O2O {:?})",
            a.config.display(),
            cfg.name,
            cfg.data.room,
            cfg.train.steps,
            cfg.train.batch,
            l.o2r,
            l.o2o,
            l.c2c,
            l.form,
            l.iou,
            cfg.triplets.o2o
        );
        return Ok(());
    }
    let dir = a.out.unwrap_or_else(|| PathBuf::from("out/train").join(&cfg.name));
    let dev = crate::device(a.cpu);
    let _lock = sio::FolderLock::acquire(&dir, "train")?;
    let mut tr = Trainer::open(&a.config, &dir, a.resume, dev)?;
    let total = tr.cfg.train.steps;
    let turns = if tr.cfg.data.rotations { 4 } else { 1 };
    println!(
        "{}: {} {} rooms ×{} rotations = {} entries, {} parameters, {:?}, {} threads, run folder {}",
        tr.cfg.name,
        tr.entries() / turns,
        tr.cfg.data.room,
        turns,
        tr.entries(),
        tr.model.card.parameters,
        dev,
        tch::get_num_threads(),
        dir.display()
    );
    if tr.step > 0 {
        println!("resuming at step {}", tr.step);
    }
    let pb = ProgressBar::new(total);
    pb.set_style(
        ProgressStyle::with_template("train [{bar:40}] {pos}/{len} {msg} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_position(tr.step);
    let mut rate = 0.0f64;
    tr.run(|r| {
        rate = if rate == 0.0 { r.seconds } else { 0.95 * rate + 0.05 * r.seconds };
        pb.set_position(r.step);
        pb.set_message(format!("loss {:.4} (diff {:.4}) {:.2} steps/s", r.loss, r.diffusion, 1.0 / rate.max(1e-9)));
    })?;
    pb.finish_and_clear();
    let last = hierrel_model::train::read_log(&dir.join(LOG_FILE))?;
    let tail: Vec<_> = last.iter().rev().take(100).collect();
    let mean = tail.iter().map(|r| r.diffusion).sum::<f64>() / tail.len().max(1) as f64;
    println!(
        "done: {} steps, mean diffusion loss of the last {} steps {:.4}; checkpoint {}, curve {}",
        tr.step,
        tail.len(),
        mean,
        dir.join("checkpoint").display(),
        dir.join(CURVE_FILE).display()
    );
    Ok(())
}

/// The first room of a scene file, for --objects / --keep.
/// `FILE: ` when the request came from a file (its errors then name it).
fn request_origin(a: &GenerateArgs) -> String {
    a.request.as_ref().map(|p| format!("{}: ", p.display())).unwrap_or_default()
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

pub fn generate_cmd(a: GenerateArgs) -> Result<()> {
    // The request first: nothing is loaded or locked for one that cannot run.
    let r = a.request()?;
    let origin = RequestOrigin { prefix: request_origin(&a), flags: a.request.is_none() };
    if r.out.is_none() {
        bail!("{}--out: expected an output folder", origin.prefix);
    }
    crate::set_threads(a.threads)?;
    let mut models = ModelCache::new(crate::device(a.cpu));
    let mut pb: Option<ProgressBar> = None;
    let done = run_request(&r, &origin, &mut models, &mut |done, total| {
        pb.get_or_insert_with(|| crate::progress(total, "generate")).set_position(done as u64)
    })?;
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    if let Some(sum) = &done.settle_summary {
        println!(
            "settle: moved objects {:.3} m on average, at most {:.3} m; {} of {} rooms left with a conflict",
            sum.mean_moved_m,
            sum.max_moved_m,
            sum.unresolved_rooms,
            done.scenes.len()
        );
    }
    println!("{}", done.summary);
    Ok(())
}

/// Where a request came from, for its error messages: `FILE: ` for a request file,
/// and whether its fields were given as flags (`--count`) or as JSON fields (`count`).
pub struct RequestOrigin {
    pub prefix: String,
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
    pub scenes: Vec<Scene>,
    /// `settle.json`'s document, when the settle step ran.
    pub settle: Option<serde_json::Value>,
    pub settle_summary: Option<SettleSummary>,
    pub seconds: f64,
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
                crate::save_png(&img, &out.join(format!("{stem}.png")))?;
                views.push(img);
            }
        }
        if !views.is_empty() {
            crate::save_png(&render::contact_sheet(&views, 5, 2100), &out.join("sheet.png"))?;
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

pub fn model_cmd(c: ModelCmd) -> Result<()> {
    match c {
        ModelCmd::Info { model } => {
            let dir = resolve_model(&model)?;
            let m = LayoutModel::load(&dir, tch::Device::Cpu)?;
            let c = &m.card;
            println!("{} ({})", c.name, dir.display());
            println!("  room: {}, {} classes, {} slots × {} numbers", c.room_type, c.classes.len(), c.slots, c.dim);
            println!(
                "  network: {} parameters, preset {}, {:?}-prediction, {}",
                c.parameters,
                c.model.preset,
                c.model.prediction,
                if m.floor_conditioned() { "floor-conditioned" } else { "unconditional" }
            );
            println!("  trained: {} steps", c.step);
            println!("  features: {:?}", c.feature_source);
        }
        ModelCmd::Curves { runs, out } => crate::curves::curves(&runs, &out)?,
        ModelCmd::Pack { run, out, full, name } => {
            let mut m = LayoutModel::load(&run, tch::Device::Cpu)?;
            if let Some(n) = name {
                if n.trim().is_empty() {
                    bail!("--name: expected a model name, found an empty one");
                }
                m.card.name = n;
            }
            m.save(&out, !full)?;
            for f in [CONFIG_FILE, LOG_FILE, CURVE_FILE] {
                let src = run.join(f);
                if src.is_file() {
                    let bytes = std::fs::read(&src).with_context(|| format!("reading {}", src.display()))?;
                    sio::atomic_write(&out.join(f), &bytes)?;
                }
            }
            println!("{} (step {}) -> {} ({})", m.card.name, m.card.step, out.display(), out.join(CARD_FILE).display());
        }
    }
    Ok(())
}
