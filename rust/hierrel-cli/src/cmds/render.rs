//! `hierrel render`: top-down renders of scenes.

use crate::common::{progress, save_png};
use anyhow::{anyhow, Result};
use clap::Subcommand;
use hierrel_scene::io as sio;
use hierrel_scene::render::{self, ViewOptions};
use std::path::PathBuf;

/// The subcommands of `hierrel render`.
#[derive(Subcommand)]
pub enum RenderCmd {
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

/// `render topdown --style`.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum RenderStyle {
    /// 256², class colours on white, no floor: the FID/KID/SCA images.
    Fid,
    /// Floor, doors and a legend: for people.
    View,
}

/// Runs a `hierrel render` subcommand.
pub fn run(c: RenderCmd) -> Result<()> {
    let RenderCmd::Topdown { input, out, style, size, limit, sheet } = c;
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
        let stems =
            sio::file_stems(scenes.iter().map(|s| s.id.as_str())).map_err(|e| anyhow!("{}: {e}", input.display()))?;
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
            save_png(&render::contact_sheet(&kept, render::SHEET_COLUMNS, render::SHEET_MAX_WIDTH), p)?;
            println!("contact sheet -> {}", p.display());
        }
        println!("{} renders -> {}", scenes.len(), out.display());
    }
    Ok(())
}
