//! `hierrel triplets`: draw one room's hierarchical relationship triplets, or
//! `stats` / `extract` a data set's.

use crate::common::{room_at, save_png};
use anyhow::{anyhow, bail, Result};
use clap::Subcommand;
use hierrel_relations::{cache, draw, stats, triplet::Kind};
use hierrel_scene::io as sio;
use std::path::PathBuf;

/// The arguments of `hierrel triplets`: a room to draw, or a subcommand.
#[derive(clap::Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct TripletsArgs {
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

/// The triplet extraction settings.
#[derive(clap::Args, Clone)]
pub struct TripletParams {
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
    /// The extraction configuration these flags give.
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

/// The subcommands of `hierrel triplets`.
#[derive(Subcommand)]
pub enum TripletsCmd {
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

/// Runs `hierrel triplets`: its subcommand, else the drawing of one room.
pub fn run(args: TripletsArgs) -> Result<()> {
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
        None => draw_room(args)?,
    }
    Ok(())
}

/// `hierrel triplets SCENE --out PNG`: one room's triangles.
fn draw_room(args: TripletsArgs) -> Result<()> {
    let Some(path) = args.scene else { bail!("give a SCENE to draw, or a subcommand (stats, extract)") };
    let Some(out) = args.out else { bail!("--out: expected the PNG to write") };
    let scenes = sio::load_scenes(&path)?;
    let scene = room_at(&scenes, args.index, &path)?;
    let mut kinds = Vec::new();
    for k in &args.kind {
        match k {
            TripletKindArg::All => kinds.extend([Kind::O2R, Kind::O2O, Kind::C2C]),
            TripletKindArg::O2r => kinds.push(Kind::O2R),
            TripletKindArg::O2o => kinds.push(Kind::O2O),
            TripletKindArg::C2c => kinds.push(Kind::C2C),
        }
    }
    let rt =
        hierrel_relations::try_extract(scene, &args.params.config()).map_err(|e| anyhow!("{}: {e}", path.display()))?;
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
    Ok(())
}
