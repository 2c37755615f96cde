//! `hierrel data`: data sets (synthesise, import, export, mirror, statistics, the
//! palette and the size table).

use crate::common::{check_fraction, SplitChoice};
use anyhow::{bail, Result};
use clap::Subcommand;
use hierrel_data::{front, future, synth};
use hierrel_scene::io as sio;
use hierrel_scene::{RoomType, Split};
use std::path::{Path, PathBuf};

/// `data synth --features`: where the generated objects' shape features come from.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum FeatureArg {
    /// The procedural mesh library's variants.
    Library,
    /// All zero.
    Zero,
}

/// The subcommands of `hierrel data`.
#[derive(Subcommand)]
pub enum DataCmd {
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
    /// Write a data set's rooms mirrored in x = 0 — x → −x, yaw → −yaw, the floor's
    /// rings reversed, the doors mirrored, ids with the suffix `~mirrored` — into
    /// <out>/scenes.json: the rooms the trainer's `data.mirrors` adds, to check that
    /// mirror images are rooms of the data's distribution (runs/mirror-check/) or to
    /// train on a mirrored set.
    Mirror {
        /// A data-set folder (scenes.json) or scene file(s).
        dir: PathBuf,
        /// Which rooms (their splits are kept).
        #[arg(long, value_enum, default_value = "all")]
        split: SplitChoice,
        /// Each room followed by its mirror image (the training rooms of
        /// `data.mirrors`) instead of the mirror images alone.
        #[arg(long)]
        with_originals: bool,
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
pub struct ImportTarget {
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

/// Runs a `hierrel data` subcommand.
pub fn run(c: DataCmd) -> Result<()> {
    match c {
        DataCmd::Synth { room, count, seed, test_fraction, features, out } => {
            synth(room, count, seed, test_fraction, features, &out)
        }
        DataCmd::Stats { dir, out } => stats(&dir, out.as_deref()),
        DataCmd::ImportFront { scenes, future, splits, invalid_rooms, blacklist, target } => {
            let files = FrontFiles { splits, invalid_rooms, blacklist };
            import_front(&scenes, &future, &files, &target)
        }
        DataCmd::ImportAtiss { dir, splits, target } => import_atiss(&dir, splits.as_deref(), &target),
        DataCmd::ExportAtiss { dir, out } => export_atiss(&dir, &out),
        DataCmd::Mirror { dir, split, with_originals, out } => mirror(&dir, split, with_originals, &out),
        DataCmd::Palette { out } => palette(&out),
        DataCmd::SizeTable { future_csv, per_class, out } => size_table(&future_csv, per_class, &out),
    }
}

/// `data synth`.
fn synth(
    room: RoomType,
    count: Option<usize>,
    seed: u64,
    test_fraction: f64,
    features: FeatureArg,
    out: &Path,
) -> Result<()> {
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
    Ok(())
}

/// `data mirror`.
fn mirror(dir: &Path, split: SplitChoice, with_originals: bool, out: &Path) -> Result<()> {
    let rooms: Vec<_> = sio::load_scenes(dir)?.into_iter().filter(|s| split.keeps(s.split)).collect();
    let Some(first) = rooms.first() else { bail!("{}: no rooms in split '{}'", dir.display(), split.name()) };
    let (room, feature_source) = (first.room_type, first.feature_source.clone());
    if let Some(s) = rooms.iter().find(|s| s.room_type != room) {
        bail!(
            "{}: room '{}' is a {}, the first room a {room}: a mirrored set holds one room type",
            dir.display(),
            s.id,
            s.room_type
        );
    }
    let n = rooms.len();
    let scenes = if with_originals {
        hierrel_data::dataset::with_mirrors(rooms, true)
    } else {
        rooms.iter().map(hierrel_data::dataset::mirror_x).collect()
    };
    let provenance = format!(
        "{} rooms of {} (split {}) mirrored in x = 0 by hierrel data mirror{}",
        n,
        dir.display(),
        split.name(),
        if with_originals { ", each after its original" } else { "" }
    );
    let set = hierrel_scene::SceneSet { room_type: room, feature_source, provenance, scenes };
    let path = out.join(sio::SCENE_SET_FILE);
    sio::save_scene_set(&path, &set)?;
    println!("{} {room} rooms ({n} mirrored) -> {}", set.scenes.len(), path.display());
    Ok(())
}

/// `data stats`: the report on the non-test rooms.
fn stats(dir: &Path, out: Option<&Path>) -> Result<()> {
    let scenes = sio::load_scenes(dir)?;
    let Some(room) = scenes.first().map(|s| s.room_type) else { bail!("{}: no rooms", dir.display()) };
    let train: Vec<_> = scenes.iter().filter(|s| SplitChoice::Train.keeps(s.split)).cloned().collect();
    let text = hierrel_data::stats::report(&train, room);
    print!("{text}");
    if let Some(o) = out {
        sio::atomic_write(o, text.as_bytes())?;
    }
    Ok(())
}

/// The ATISS list files `data import-front` takes.
struct FrontFiles {
    splits: Option<PathBuf>,
    invalid_rooms: Option<PathBuf>,
    blacklist: Option<PathBuf>,
}

/// `data import-front`.
fn import_front(scenes: &Path, future: &Path, files: &FrontFiles, target: &ImportTarget) -> Result<()> {
    check_fraction(target.test_fraction)?;
    let opts = front::ImportOptions {
        splits: files.splits.as_deref().map(front::read_splits).transpose()?,
        invalid_rooms: files.invalid_rooms.as_deref().map(front::read_id_list).transpose()?,
        blacklist: files.blacklist.as_deref().map(front::read_id_list).transpose()?,
    };
    if let (Some(t), Some(p)) = (&opts.splits, &files.splits) {
        if t.ignored_lines > 0 {
            eprintln!("{}: {} lines without a train, val or test split ignored", p.display(), t.ignored_lines);
        }
    }
    let (mut set, report) = front::import_with(scenes, future, target.room, &opts)?;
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
    let per_split: Vec<String> = [(Split::Train, "train"), (Split::Val, "val"), (Split::Test, "test")]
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
    Ok(())
}

/// `data import-atiss`.
fn import_atiss(dir: &Path, splits: Option<&Path>, target: &ImportTarget) -> Result<()> {
    check_fraction(target.test_fraction)?;
    let (mut set, errors) = hierrel_data::atiss::import_with_splits(dir, target.room, splits)?;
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
    Ok(())
}

/// `data export-atiss`.
fn export_atiss(dir: &Path, out: &Path) -> Result<()> {
    let scenes = sio::load_scenes(dir)?;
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
    let n = hierrel_data::atiss::export(&set, out)?;
    println!("{n} rooms -> {}", out.display());
    Ok(())
}

/// `data palette`: the class lists, colours and room facts as JSON.
fn palette(out: &Path) -> Result<()> {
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
    sio::atomic_write(out, serde_json::to_string_pretty(&doc)?.as_bytes())?;
    println!("{} class colours -> {}", colors.len(), out.display());
    Ok(())
}

/// `data size-table`.
fn size_table(future_csv: &Path, per_class: usize, out: &Path) -> Result<()> {
    let (recs, skipped) =
        future::read_model_tables(&future_csv.join("ModelCategoryMapping.csv"), &future_csv.join("Models.csv"))?;
    let t = future::build_extent_table(
        &recs,
        per_class,
        "3D-FUTURE Models.csv + ModelCategoryMapping.csv (3D-FRONT-ToolBox)",
    );
    sio::atomic_write(out, serde_json::to_string(&t)?.as_bytes())?;
    println!("{} models read, {} rows skipped -> {}", recs.len(), skipped, out.display());
    Ok(())
}
