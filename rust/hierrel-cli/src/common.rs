//! Helpers the command modules share: the libtorch device and threads, progress
//! bars, PNG output, argument checks, error reports, and the flag groups that
//! choose a furniture library or a feature backbone.

use anyhow::{bail, Context, Result};
use hierrel_eval::backbone::Backbone;
use hierrel_scene::io as sio;
use hierrel_scene::{RoomType, Scene};
use indicatif::{ProgressBar, ProgressStyle};
use std::path::{Path, PathBuf};

/// A progress bar over `n` items, labelled `what`.
pub fn progress(n: usize, what: &str) -> ProgressBar {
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
pub fn device(cpu: bool) -> tch::Device {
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
pub fn set_threads(n: Option<usize>) -> Result<()> {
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

/// Writes `img` as a PNG file (atomically).
pub fn save_png(img: &image::RgbImage, path: &Path) -> Result<()> {
    let mut buf = std::io::Cursor::new(Vec::new());
    img.write_to(&mut buf, image::ImageFormat::Png).context("encoding PNG")?;
    sio::atomic_write(path, buf.get_ref())?;
    Ok(())
}

/// Checks `--test-fraction`: a share in [0, 1].
pub fn check_fraction(f: f64) -> Result<()> {
    if !(0.0..=1.0).contains(&f) {
        bail!("--test-fraction: expected a share in [0, 1], found {f}");
    }
    Ok(())
}

/// Room `index` of the rooms read from `path` (`--index`).
pub fn room_at<'a>(scenes: &'a [Scene], index: usize, path: &Path) -> Result<&'a Scene> {
    match scenes.get(index) {
        Some(s) => Ok(s),
        None => bail!("{}: --index {index}: expected a room index below {}", path.display(), scenes.len()),
    }
}

/// An error and its causes on one line, each said once: our error types already
/// write their cause into their message, so a cause the line holds is left out.
pub fn error_report(e: &anyhow::Error) -> String {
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

/// Which furniture library to use.
#[derive(clap::Args)]
pub struct LibraryChoice {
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
    /// Opens the chosen library, its warnings printed to stderr.
    pub fn open(&self) -> Result<hierrel_mesh::Library> {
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

/// Which feature network the image metrics use.
#[derive(clap::Args)]
pub struct BackboneChoice {
    /// Feature backbone: efficientnet-lite0 or torchscript:FILE[@SIZE].
    #[arg(long, default_value = "efficientnet-lite0")]
    backbone: String,
    /// Weights of the EfficientNet-Lite0 backbone (default: the converted file from setup).
    #[arg(long)]
    weights: Option<PathBuf>,
}

impl BackboneChoice {
    /// Loads the chosen backbone onto `device`.
    pub fn open(&self, device: tch::Device) -> Result<Backbone> {
        Ok(Backbone::open(&self.backbone, self.weights.as_deref(), device)?)
    }
}

/// `--split` / `--reference-split`: which rooms of a data set a command reads.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum SplitChoice {
    /// Every non-test room (the paper's train + val).
    Train,
    /// The test rooms.
    Test,
    /// Every room.
    All,
}

impl SplitChoice {
    /// Whether a room of split `s` is chosen.
    pub fn keeps(self, s: Option<hierrel_scene::Split>) -> bool {
        match self {
            Self::Train => s != Some(hierrel_scene::Split::Test),
            Self::Test => s == Some(hierrel_scene::Split::Test),
            Self::All => true,
        }
    }

    /// The name the command line gives it.
    pub fn name(self) -> String {
        clap::ValueEnum::to_possible_value(&self).map(|v| v.get_name().to_string()).unwrap_or_default()
    }
}
