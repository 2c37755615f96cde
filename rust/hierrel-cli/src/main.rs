//! The `hierrel` command line.

use anyhow::{anyhow, bail, Context, Result};
use clap::{Parser, Subcommand};
use hierrel_data::{future, synth};
use hierrel_scene::io as sio;
use hierrel_scene::render::{self, ViewOptions};
use hierrel_scene::RoomType;
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};

mod curves;
mod eval_cmds;
mod model_cmds;
mod serve;

#[derive(Parser)]
#[command(
    name = "hierrel",
    version,
    about = "Furnished indoor rooms from a layout diffusion model with hierarchical relationship triplets"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

/// `hierrel schema WHAT`.
#[derive(Clone, Copy, clap::ValueEnum)]
enum SchemaKind {
    /// A generation request (`hierrel generate --request FILE`).
    Request,
}

#[derive(Subcommand)]
enum Cmd {
    /// Data sets: synthesise, import, export, statistics.
    #[command(subcommand)]
    Data(DataCmd),
    /// Top-down renders of scenes.
    #[command(subcommand)]
    Render(RenderCmd),
    /// Hierarchical relationship triplets: draw one room's, or `stats` / `extract` a data set's.
    Triplets(TripletsArgs),
    /// Furniture mesh libraries.
    #[command(subcommand)]
    Library(LibraryCmd),
    /// Train a layout diffusion model from a TOML configuration.
    Train(model_cmds::TrainArgs),
    /// Generate rooms with a trained model (unconditional, floor-conditioned,
    /// rearrangement with --objects, completion with --keep).
    Generate(model_cmds::GenerateArgs),
    /// The persistent engine: generation requests as JSON lines on stdin, answers on
    /// stdout, models kept loaded (docs/serve.md).
    Serve(serve::ServeArgs),
    /// JSON Schemas of the files hierrel reads: `schema request` (a generation request).
    Schema {
        /// Which schema: request.
        #[arg(value_enum)]
        what: SchemaKind,
        /// Write it here (atomically) instead of printing it.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Score generated rooms against a reference set with every metric of the paper.
    Eval(eval_cmds::EvalArgs),
    /// Backbone features of PNG images (as used by FID/KID/SCA), to a .npy file.
    Features(eval_cmds::FeaturesArgs),
    /// Trained models: inspect, pack a training run for shipping.
    #[command(subcommand)]
    Model(model_cmds::ModelCmd),
    /// Write a room as glTF 2.0 binary (.glb) with retrieved furniture meshes.
    Export {
        /// A scene file, scene-set file or data-set folder.
        scene: PathBuf,
        /// The .glb to write (for one room), or a folder (with --all).
        #[arg(long)]
        out: PathBuf,
        /// Which room of a set.
        #[arg(long, default_value_t = 0)]
        index: usize,
        /// Export every room of the input into the --out folder.
        #[arg(long)]
        all: bool,
        #[command(flatten)]
        lib: LibraryChoice,
        /// Retrieval: feature, size or feature-size.
        #[arg(long, default_value = "feature")]
        retrieval: hierrel_mesh::RetrievalMode,
    },
}

#[derive(Subcommand)]
enum LibraryCmd {
    /// Write the procedural library (models/*.glb + index.json).
    Build {
        #[arg(long, default_value = "assets/library")]
        out: PathBuf,
    },
    /// List a library's models per class.
    Info {
        #[command(flatten)]
        lib: LibraryChoice,
    },
}

/// Which furniture library to use.
#[derive(clap::Args)]
struct LibraryChoice {
    /// A library folder with index.json (default: the procedural library, built in memory).
    #[arg(long)]
    library: Option<PathBuf>,
    /// A real 3D-FUTURE folder (model_info.json + model folders) instead.
    #[arg(long, conflicts_with = "library")]
    future: Option<PathBuf>,
    /// Room type for the 3D-FUTURE category mapping.
    #[arg(long, default_value = "bedroom")]
    future_room: RoomType,
}

impl LibraryChoice {
    fn open(&self) -> Result<hierrel_mesh::Library> {
        let (lib, warnings) = match (&self.library, &self.future) {
            (Some(dir), _) => hierrel_mesh::Library::open(dir).map_err(anyhow::Error::msg)?,
            (None, Some(dir)) => {
                hierrel_mesh::Library::open_future(dir, self.future_room).map_err(anyhow::Error::msg)?
            }
            (None, None) => (hierrel_mesh::Library::procedural(), Vec::new()),
        };
        for w in &warnings {
            eprintln!("warning: {w}");
        }
        Ok(lib)
    }
}

#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
struct TripletsArgs {
    #[command(subcommand)]
    sub: Option<TripletsCmd>,
    /// A scene file, scene-set file or data-set folder.
    scene: Option<PathBuf>,
    /// The PNG to write.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Which room of a set (by position).
    #[arg(long, default_value_t = 0)]
    index: usize,
    /// Which triangles to draw (comma-separated).
    #[arg(long, value_enum, value_delimiter = ',', default_value = "all")]
    kind: Vec<TripletKindArg>,
    #[command(flatten)]
    params: TripletParams,
}

/// `triplets --kind`: which triangles to draw.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum TripletKindArg {
    All,
    O2r,
    O2o,
    C2c,
}

/// `data synth --features`: where the generated objects' shape features come from.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum FeatureArg {
    /// The procedural mesh library's variants.
    Library,
    /// All zero.
    Zero,
}

/// `render topdown --style`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
enum RenderStyle {
    /// 256², class colours on white, no floor: the FID/KID/SCA images.
    Fid,
    /// Floor, doors and a legend: for people.
    View,
}

#[derive(clap::Args, Clone)]
struct TripletParams {
    /// O2O construction: 2nn, dt, wdt or point-links.
    #[arg(long, default_value = "point-links")]
    o2o: hierrel_relations::O2oMethod,
    /// DBSCAN radius.
    #[arg(long, default_value_t = 1.8)]
    eps: f64,
    /// DBSCAN minimum samples.
    #[arg(long, default_value_t = 2)]
    min_samples: usize,
    /// GIoU weight in the DBSCAN metric.
    #[arg(long, default_value_t = 0.02)]
    lambda_giou: f64,
}

impl TripletParams {
    fn config(&self) -> hierrel_relations::TripletConfig {
        hierrel_relations::TripletConfig {
            o2o: self.o2o,
            eps: self.eps,
            min_samples: self.min_samples,
            lambda_giou: self.lambda_giou,
            ..Default::default()
        }
    }
}

#[derive(Subcommand)]
enum TripletsCmd {
    /// Triplets per room by kind, unconnected objects before/after point links, degenerate cases.
    Stats {
        /// A data-set folder (its triplets.json cache is used or built) or scene file(s).
        dir: PathBuf,
        #[command(flatten)]
        params: TripletParams,
        /// Also write the report (markdown) here.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Extract and cache the triplets of a data set (<dir>/triplets.json).
    Extract {
        dir: PathBuf,
        #[command(flatten)]
        params: TripletParams,
    },
}

#[derive(Subcommand)]
enum DataCmd {
    /// Generate a procedural data set (the stand-in for 3D-FRONT).
    Synth {
        #[arg(long)]
        room: RoomType,
        /// Number of rooms (default: the paper's size for the room type).
        #[arg(long)]
        count: Option<usize>,
        #[arg(long, default_value_t = 0)]
        seed: u64,
        #[arg(long, default_value_t = 0.2)]
        test_fraction: f64,
        /// Object features.
        #[arg(long, value_enum, default_value = "library")]
        features: FeatureArg,
        #[arg(long)]
        out: PathBuf,
    },
    /// Print class frequencies, objects per room and the Table-1 pair distances.
    Stats {
        /// A data-set folder (scenes.json) or scene file(s).
        dir: PathBuf,
        /// Also write the report (markdown) here.
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Import 3D-FRONT scenes with their 3D-FUTURE models, keeping ATISS's room set
    /// (its filters, deduplication by instanceid, ids `<house file stem>_<instanceid>`).
    /// See docs/data.md for the rules.
    ImportFront {
        /// Folder of 3D-FRONT house JSON files.
        #[arg(long)]
        scenes: PathBuf,
        /// 3D-FUTURE folder with model_info.json and one folder per model (its OBJ
        /// boxes are cached there in .hierrel-box-cache.json, or in ~/.cache/hierrel).
        #[arg(long)]
        future: PathBuf,
        /// ATISS/DiffuScene split CSV (`<instanceid>,<train|val|test>`): only the
        /// rooms it lists are kept, each in its split (--test-fraction and --seed are
        /// then not used).
        #[arg(long)]
        splits: Option<PathBuf>,
        /// ATISS's invalid_threed_front_rooms.txt: room instanceids to drop.
        #[arg(long)]
        invalid_rooms: Option<PathBuf>,
        /// ATISS's black_list.txt: 3D-FUTURE model ids; a room using one is dropped.
        #[arg(long)]
        blacklist: Option<PathBuf>,
        #[command(flatten)]
        target: ImportTarget,
    },
    /// Read an ATISS/DiffuScene preprocessed folder (room folders with boxes.npz).
    /// The splits come from the split CSV (--splits, else DIR/dataset_splits.csv
    /// when present; rooms it does not list are skipped), else from --test-fraction.
    ImportAtiss {
        dir: PathBuf,
        /// ATISS/DiffuScene split CSV (`room id,split` rows).
        #[arg(long)]
        splits: Option<PathBuf>,
        #[command(flatten)]
        target: ImportTarget,
    },
    /// Write a data set in the ATISS/DiffuScene layout (boxes.npz + dataset_stats.txt
    /// + dataset_splits.csv) into an empty folder (or one holding an earlier export).
    ExportAtiss {
        dir: PathBuf,
        #[arg(long)]
        out: PathBuf,
    },
    /// Write the class lists and the class colours of the renders as JSON (the
    /// Blender add-on and render script ship a copy, blender_addon/class_colors.json).
    Palette {
        #[arg(long)]
        out: PathBuf,
    },
    /// Build the per-class real size table from the 3D-FUTURE CSV tables.
    SizeTable {
        /// Folder with ModelCategoryMapping.csv and Models.csv.
        #[arg(long)]
        future_csv: PathBuf,
        #[arg(long, default_value_t = 160)]
        per_class: usize,
        #[arg(long)]
        out: PathBuf,
    },
}

/// Where and how an importer writes its data set.
#[derive(clap::Args)]
struct ImportTarget {
    #[arg(long)]
    room: RoomType,
    /// Share of rooms marked as test (seeded shuffle).
    #[arg(long, default_value_t = 0.2)]
    test_fraction: f64,
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Output data-set folder (scenes.json).
    #[arg(long)]
    out: PathBuf,
}

impl ImportTarget {
    /// Splits and writes an imported set; returns the file written. An import that
    /// kept no room writes nothing (a data set already in --out stays as it was).
    fn save(&self, set: &mut hierrel_scene::SceneSet) -> Result<PathBuf> {
        let path = self.out.join(sio::SCENE_SET_FILE);
        if set.scenes.is_empty() {
            bail!(
                "{}: the import kept no {} room, so nothing is written{}",
                self.out.display(),
                self.room,
                if path.exists() { " (the data set already there is left as it was)" } else { "" }
            );
        }
        hierrel_data::dataset::assign_splits(&mut set.scenes, self.test_fraction, self.seed);
        sio::save_scene_set(&path, set)?;
        Ok(path)
    }
}

#[derive(Subcommand)]
enum RenderCmd {
    /// Render scenes from above: the FID protocol image or the human view.
    Topdown {
        /// A scene file, a scene-set file or a folder of them.
        input: PathBuf,
        /// A PNG file for one scene, or a folder for many.
        #[arg(long)]
        out: PathBuf,
        #[arg(long, value_enum, default_value = "fid")]
        style: RenderStyle,
        /// Image size in pixels.
        #[arg(long)]
        size: Option<u32>,
        /// Render only the first N scenes.
        #[arg(long)]
        limit: Option<usize>,
        /// Also write all renders tiled into one contact sheet PNG.
        #[arg(long)]
        sheet: Option<PathBuf>,
    },
}

fn progress(n: usize, what: &str) -> ProgressBar {
    let pb = ProgressBar::new(n as u64);
    pb.set_style(
        ProgressStyle::with_template("{msg:>12} [{bar:40}] {pos}/{len} {per_sec} eta {eta}")
            .unwrap_or_else(|_| ProgressStyle::default_bar())
            .progress_chars("=> "),
    );
    pb.set_message(what.to_string());
    pb
}

/// The libtorch device: CUDA when a GPU is visible, unless `cpu` forces the CPU.
fn device(cpu: bool) -> tch::Device {
    if cpu {
        tch::Device::Cpu
    } else {
        hierrel_model::default_device()
    }
}

/// Most libtorch threads `--threads` takes.
const MAX_THREADS: usize = 1024;

/// libtorch's threads for the commands that run the network: `n`, else the cores
/// not busy now (the core count less the 1-minute load average, at least one), so
/// several engines started on one machine (a render-farm node) do not oversubscribe it.
pub(crate) fn set_threads(n: Option<usize>) -> Result<()> {
    let n = match n {
        Some(n) if (1..=MAX_THREADS).contains(&n) => n,
        Some(n) => bail!("--threads: expected 1 to {MAX_THREADS}, found {n}"),
        None => idle_cores(),
    };
    tch::set_num_threads(n as i32);
    Ok(())
}

/// The cores not busy now, from /proc/loadavg (all of them where it cannot be read).
fn idle_cores() -> usize {
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let load = std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().and_then(|v| v.parse::<f64>().ok()))
        .unwrap_or(0.0);
    let free = (cores as f64 - load).round();
    if free.is_finite() && free >= 1.0 {
        (free as usize).min(cores)
    } else {
        1
    }
}

fn save_png(img: &image::RgbImage, path: &Path) -> Result<()> {
    let mut buf = std::io::Cursor::new(Vec::new());
    img.write_to(&mut buf, image::ImageFormat::Png).context("encoding PNG")?;
    sio::atomic_write(path, buf.get_ref())?;
    Ok(())
}

fn triplets(args: TripletsArgs) -> Result<()> {
    use hierrel_relations::{cache, draw, stats, triplet::Kind};
    match args.sub {
        Some(TripletsCmd::Stats { dir, params, out }) => {
            let cfg = params.config();
            let rooms = if dir.join(sio::SCENE_SET_FILE).is_file() {
                let (set, status) = cache::load_or_build(&dir, &cfg)?;
                eprintln!("triplets cache {}: {:?}", dir.join(cache::TRIPLETS_FILE).display(), status);
                set.rooms
            } else {
                cache::extract_all(&sio::load_scenes(&dir)?, &cfg).map_err(|e| anyhow!("{}: {e}", dir.display()))?
            };
            let text = stats::report(&rooms);
            print!("{text}");
            if let Some(o) = out {
                sio::atomic_write(&o, text.as_bytes())?;
            }
        }
        Some(TripletsCmd::Extract { dir, params }) => {
            let t = std::time::Instant::now();
            let (set, status) = cache::load_or_build(&dir, &params.config())?;
            println!(
                "{} rooms, {} triplets ({status:?}, {:.2} s) -> {}",
                set.rooms.len(),
                set.rooms.iter().map(|r| r.triplets.len()).sum::<usize>(),
                t.elapsed().as_secs_f64(),
                dir.join(cache::TRIPLETS_FILE).display()
            );
        }
        None => {
            let Some(path) = args.scene else { bail!("give a SCENE to draw, or a subcommand (stats, extract)") };
            let Some(out) = args.out else { bail!("--out: expected the PNG to write") };
            let scenes = sio::load_scenes(&path)?;
            let Some(scene) = scenes.get(args.index) else {
                bail!("{}: --index {}: expected a room index below {}", path.display(), args.index, scenes.len())
            };
            let mut kinds = Vec::new();
            for k in &args.kind {
                match k {
                    TripletKindArg::All => kinds.extend([Kind::O2R, Kind::O2O, Kind::C2C]),
                    TripletKindArg::O2r => kinds.push(Kind::O2R),
                    TripletKindArg::O2o => kinds.push(Kind::O2O),
                    TripletKindArg::C2c => kinds.push(Kind::C2C),
                }
            }
            let rt = hierrel_relations::try_extract(scene, &args.params.config())
                .map_err(|e| anyhow!("{}: {e}", path.display()))?;
            save_png(&draw::draw(scene, &rt, &kinds, 640), &out)?;
            println!(
                "{}: {} regions, O2R {}, O2O {}, C2C {} -> {}",
                scene.id,
                rt.regions.len(),
                rt.count(Kind::O2R),
                rt.count(Kind::O2O),
                rt.count(Kind::C2C),
                out.display()
            );
        }
    }
    Ok(())
}

fn check_fraction(f: f64) -> Result<()> {
    if !(0.0..=1.0).contains(&f) {
        bail!("--test-fraction: expected a share in [0, 1], found {f}");
    }
    Ok(())
}

fn main() {
    if let Err(e) = run(Cli::parse()) {
        eprintln!("error: {}", error_report(&e));
        std::process::exit(1);
    }
}

/// An error and its causes on one line, each said once: our error types already
/// write their cause into their message, so a cause the line holds is left out.
pub(crate) fn error_report(e: &anyhow::Error) -> String {
    let mut out = String::new();
    for cause in e.chain() {
        let s = cause.to_string();
        if !out.contains(&s) {
            if !out.is_empty() {
                out.push_str(": ");
            }
            out.push_str(&s);
        }
    }
    out
}

fn run(cli: Cli) -> Result<()> {
    match cli.cmd {
        Cmd::Data(DataCmd::Synth { room, count, seed, test_fraction, features, out }) => {
            check_fraction(test_fraction)?;
            let count = count.unwrap_or_else(|| synth::default_count(room));
            if !(1..=synth::MAX_COUNT).contains(&count) {
                bail!("--count: expected 1 to {} rooms, found {count}", synth::MAX_COUNT);
            }
            let t0 = std::time::Instant::now();
            let source = hierrel_data::DataSource::generator(
                synth::SynthConfig { room, count, seed, test_fraction },
                features == FeatureArg::Library,
            );
            let set = source.load()?;
            let dt = t0.elapsed().as_secs_f64();
            let path = out.join(sio::SCENE_SET_FILE);
            sio::save_scene_set(&path, &set)?;
            println!(
                "{} {} rooms in {:.2} s ({:.0} rooms/s) -> {}",
                set.scenes.len(),
                room,
                dt,
                set.scenes.len() as f64 / dt.max(1e-9),
                path.display()
            );
        }
        Cmd::Data(DataCmd::Stats { dir, out }) => {
            let scenes = sio::load_scenes(&dir)?;
            let Some(room) = scenes.first().map(|s| s.room_type) else { bail!("{}: no rooms", dir.display()) };
            let train: Vec<_> =
                scenes.iter().filter(|s| s.split != Some(hierrel_scene::Split::Test)).cloned().collect();
            let text = hierrel_data::stats::report(&train, room);
            print!("{text}");
            if let Some(o) = out {
                sio::atomic_write(&o, text.as_bytes())?;
            }
        }
        Cmd::Data(DataCmd::ImportFront { scenes, future, splits, invalid_rooms, blacklist, target }) => {
            use hierrel_data::front;
            check_fraction(target.test_fraction)?;
            let opts = front::ImportOptions {
                splits: splits.as_deref().map(front::read_splits).transpose()?,
                invalid_rooms: invalid_rooms.as_deref().map(front::read_id_list).transpose()?,
                blacklist: blacklist.as_deref().map(front::read_id_list).transpose()?,
            };
            if let (Some(t), Some(p)) = (&opts.splits, &splits) {
                if t.ignored_lines > 0 {
                    eprintln!("{}: {} lines without a train, val or test split ignored", p.display(), t.ignored_lines);
                }
            }
            let (mut set, report) = front::import_with(&scenes, &future, target.room, &opts)?;
            for (f, e) in &report.bad_files {
                eprintln!("skipped {}: {e}", f.display());
            }
            for w in &report.warnings {
                eprintln!("warning: {w}");
            }
            for r in &report.rejected {
                eprintln!("rejected room {} ({}): {}: {}", r.room, r.file.display(), r.kind, r.reason);
            }
            let over = set.scenes.iter().filter(|s| s.objects.len() > target.room.max_objects()).count();
            if over > 0 {
                let largest = set.scenes.iter().map(|s| s.objects.len()).max().unwrap_or(0);
                eprintln!(
                    "note: {over} kept {} rooms hold more objects than the {} slots of its default layout (ATISS keeps up to {}): a model trained on them gets {largest} slots",
                    target.room,
                    target.room.max_objects(),
                    front::max_objects(target.room)
                );
            }
            // A split CSV gave every kept room its split: keep them.
            let path = if opts.splits.is_some() && !set.scenes.is_empty() {
                let path = target.out.join(sio::SCENE_SET_FILE);
                sio::save_scene_set(&path, &set)?;
                path
            } else {
                target.save(&mut set)?
            };
            println!(
                "{} scene files, {} {} rooms seen: {} kept, {} rejected; {} objects skipped, {} bad files -> {}",
                report.files,
                report.rooms_seen,
                target.room,
                set.scenes.len(),
                report.rejected.len(),
                report.objects_skipped,
                report.bad_files.len(),
                path.display()
            );
            let counts: Vec<String> = report.counts().iter().map(|(k, n)| format!("{k} {n}")).collect();
            println!("rejected by reason: {}", if counts.is_empty() { "none".into() } else { counts.join(", ") });
            let per_split: Vec<String> = [
                (hierrel_scene::Split::Train, "train"),
                (hierrel_scene::Split::Val, "val"),
                (hierrel_scene::Split::Test, "test"),
            ]
            .iter()
            .map(|(k, name)| (name, set.scenes.iter().filter(|s| s.split == Some(*k)).count()))
            .filter(|(_, n)| *n > 0)
            .map(|(name, n)| format!("{name} {n}"))
            .collect();
            println!(
                "splits{}: {}; 3D-FUTURE boxes: {} read, {} from the cache{}",
                if opts.splits.is_some() { " (from the split file)" } else { "" },
                per_split.join(", "),
                report.models_read,
                report.models_cached,
                report.box_cache.as_ref().map(|p| format!(" ({})", p.display())).unwrap_or_default()
            );
        }
        Cmd::Data(DataCmd::ImportAtiss { dir, splits, target }) => {
            check_fraction(target.test_fraction)?;
            let (mut set, errors) = hierrel_data::atiss::import_with_splits(&dir, target.room, splits.as_deref())?;
            for e in &errors {
                eprintln!("skipped: {e}");
            }
            // A split CSV gave every room its split: keep them.
            let path = if !set.scenes.is_empty() && set.scenes.iter().all(|s| s.split.is_some()) {
                let path = target.out.join(sio::SCENE_SET_FILE);
                sio::save_scene_set(&path, &set)?;
                path
            } else {
                target.save(&mut set)?
            };
            println!("{} rooms kept, {} skipped -> {}", set.scenes.len(), errors.len(), path.display());
        }
        Cmd::Data(DataCmd::ExportAtiss { dir, out }) => {
            let scenes = sio::load_scenes(&dir)?;
            let Some(room) = scenes.first().map(|s| s.room_type) else { bail!("{}: no rooms", dir.display()) };
            if let Some(s) = scenes.iter().find(|s| s.room_type != room) {
                bail!("{}: room '{}' is a {}, expected {room} like the first", dir.display(), s.id, s.room_type);
            }
            let set = hierrel_scene::SceneSet {
                room_type: room,
                feature_source: scenes[0].feature_source.clone(),
                provenance: String::new(),
                scenes,
            };
            let n = hierrel_data::atiss::export(&set, &out)?;
            println!("{n} rooms -> {}", out.display());
        }
        Cmd::Data(DataCmd::Palette { out }) => {
            let colors: serde_json::Map<String, serde_json::Value> = hierrel_scene::classes::all_classes()
                .into_iter()
                .map(|c| (c.to_string(), serde_json::json!(hierrel_scene::classes::class_color(c))))
                .collect();
            let rooms: serde_json::Map<String, serde_json::Value> =
                RoomType::ALL.iter().map(|r| (r.name().to_string(), serde_json::json!(r.classes()))).collect();
            // What the Blender add-on shows and the render farm frames, per room type, so
            // neither keeps a copy of these facts.
            let room_info: serde_json::Map<String, serde_json::Value> = RoomType::ALL
                .iter()
                .enumerate()
                .map(|(order, r)| {
                    let info = serde_json::json!({
                        "order": order,
                        "label": r.label(),
                        "max_objects": r.max_objects(),
                        "render_half_extent": r.render_half_extent(),
                    });
                    (r.name().to_string(), info)
                })
                .collect();
            let doc = serde_json::json!({
                "format": "hierrel.palette", "version": 1, "colors": colors, "rooms": rooms, "room_info": room_info,
            });
            sio::atomic_write(&out, serde_json::to_string_pretty(&doc)?.as_bytes())?;
            println!("{} class colours -> {}", colors.len(), out.display());
        }
        Cmd::Data(DataCmd::SizeTable { future_csv, per_class, out }) => {
            let (recs, skipped) = future::read_model_tables(
                &future_csv.join("ModelCategoryMapping.csv"),
                &future_csv.join("Models.csv"),
            )?;
            let t = future::build_extent_table(
                &recs,
                per_class,
                "3D-FUTURE Models.csv + ModelCategoryMapping.csv (3D-FRONT-ToolBox)",
            );
            sio::atomic_write(&out, serde_json::to_string(&t)?.as_bytes())?;
            println!("{} models read, {} rows skipped -> {}", recs.len(), skipped, out.display());
        }
        Cmd::Triplets(args) => triplets(args)?,
        Cmd::Train(a) => model_cmds::train(a)?,
        Cmd::Generate(a) => model_cmds::generate_cmd(a)?,
        Cmd::Serve(a) => serve::serve(a)?,
        Cmd::Schema { what: SchemaKind::Request, out } => {
            let text = hierrel_config::request::request_schema();
            match out {
                Some(p) => sio::atomic_write(&p, text.as_bytes())?,
                None => print!("{text}"),
            }
        }
        Cmd::Model(c) => model_cmds::model_cmd(c)?,
        Cmd::Eval(a) => eval_cmds::eval(a)?,
        Cmd::Features(a) => eval_cmds::features(a)?,
        Cmd::Library(LibraryCmd::Build { out }) => {
            let t = std::time::Instant::now();
            let index = hierrel_mesh::library::build_procedural(&out).map_err(anyhow::Error::msg)?;
            println!("{} models -> {} ({:.2} s)", index.models.len(), out.display(), t.elapsed().as_secs_f64());
        }
        Cmd::Library(LibraryCmd::Info { lib }) => {
            let lib = lib.open()?;
            println!("{}: {} models", lib.name, lib.models.len());
            for c in hierrel_scene::classes::all_classes() {
                let ids: Vec<&str> = lib.class_models(c).iter().map(|&i| lib.models[i].model_id.as_str()).collect();
                println!("  {c:20} {:3}  {}", ids.len(), ids.join(" "));
            }
        }
        Cmd::Export { scene, out, index, all, lib, retrieval } => {
            let lib = lib.open()?;
            let scenes = sio::load_scenes(&scene)?;
            let chosen: Vec<&hierrel_scene::Scene> = if all {
                scenes.iter().collect()
            } else {
                match scenes.get(index) {
                    Some(s) => vec![s],
                    None => bail!("{}: --index {index}: expected a room index below {}", scene.display(), scenes.len()),
                }
            };
            let stems = sio::file_stems(chosen.iter().map(|s| s.id.as_str()))
                .map_err(|e| anyhow!("{}: {e}", scene.display()))?;
            let pb = progress(chosen.len(), "export");
            for (s, stem) in chosen.iter().zip(&stems) {
                let (bytes, report) = hierrel_mesh::export::export_glb(s, &lib, retrieval);
                for w in &report.warnings {
                    pb.suspend(|| eprintln!("warning: {}: {w}", s.id));
                }
                let path = if all { out.join(format!("{stem}.glb")) } else { out.clone() };
                sio::atomic_write(&path, &bytes)?;
                pb.inc(1);
                if !all {
                    pb.suspend(|| {
                        println!("{}: {} objects -> {} ({} bytes)", s.id, s.objects.len(), path.display(), bytes.len())
                    });
                }
            }
            pb.finish_and_clear();
            if all {
                println!("{} rooms -> {}", chosen.len(), out.display());
            }
        }
        Cmd::Render(RenderCmd::Topdown { input, out, style, size, limit, sheet }) => {
            if let Some(s) = size {
                render::check_image_size(s).map_err(|e| anyhow!("--{e}"))?;
            }
            let mut scenes = sio::load_scenes(&input)?;
            if let Some(l) = limit {
                scenes.truncate(l);
            }
            let draw = |s: &hierrel_scene::Scene| -> Result<image::RgbImage> {
                Ok(match style {
                    RenderStyle::Fid => render::render_fid(s, size.unwrap_or(256)),
                    RenderStyle::View => render::render_view(
                        s,
                        &ViewOptions { size: size.unwrap_or(512), title: Some(s.id.clone()), ..Default::default() },
                    ),
                })
            };
            let single = scenes.len() == 1 && out.extension().is_some_and(|e| e == "png");
            if single {
                save_png(&draw(&scenes[0])?, &out)?;
                println!("1 render -> {}", out.display());
            } else {
                let stems = sio::file_stems(scenes.iter().map(|s| s.id.as_str()))
                    .map_err(|e| anyhow!("{}: {e}", input.display()))?;
                let pb = progress(scenes.len(), "render");
                let mut kept = Vec::new();
                for (s, stem) in scenes.iter().zip(&stems) {
                    let img = draw(s)?;
                    save_png(&img, &out.join(format!("{stem}.png")))?;
                    if sheet.is_some() {
                        kept.push(img);
                    }
                    pb.inc(1);
                }
                pb.finish();
                if let Some(p) = &sheet {
                    save_png(&render::contact_sheet(&kept, 5, 2400), p)?;
                    println!("contact sheet -> {}", p.display());
                }
                println!("{} renders -> {}", scenes.len(), out.display());
            }
        }
    }
    Ok(())
}
