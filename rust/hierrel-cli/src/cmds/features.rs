//! `hierrel features`: backbone features of PNG images (as used by FID/KID/SCA), to
//! a .npy file.

use crate::common::BackboneChoice;
use anyhow::{bail, Context, Result};
use clap::Args;
use hierrel_scene::io as sio;
use std::path::PathBuf;

/// The arguments of `hierrel features`.
#[derive(Args)]
pub struct FeaturesArgs {
    /// PNG images (all the same size) or folders of them.
    images: Vec<PathBuf>,
    /// The .npy file to write (`[N, D]` float32, in the order the images were listed/sorted).
    #[arg(long)]
    out: PathBuf,
    #[command(flatten)]
    backbone: BackboneChoice,
}

/// Writes the backbone features of the images as one `[N, D]` .npy array.
pub fn run(a: FeaturesArgs) -> Result<()> {
    let mut files = Vec::new();
    for p in &a.images {
        if p.is_dir() {
            let mut v: Vec<PathBuf> = std::fs::read_dir(p)
                .with_context(|| format!("reading {}", p.display()))?
                .filter_map(|e| e.ok().map(|e| e.path()))
                .filter(|f| f.extension().is_some_and(|e| e == "png"))
                .collect();
            v.sort();
            files.extend(v);
        } else {
            files.push(p.clone());
        }
    }
    if files.is_empty() {
        bail!("no PNG images given");
    }
    let mut imgs = Vec::with_capacity(files.len());
    for f in &files {
        let img = image::open(f).with_context(|| format!("{}: not a readable image", f.display()))?.to_rgb8();
        if let Some(first) = imgs.first() {
            let first: &image::RgbImage = first;
            if first.dimensions() != img.dimensions() {
                bail!(
                    "{}: {:?} pixels, expected {:?} like the first image",
                    f.display(),
                    img.dimensions(),
                    first.dimensions()
                );
            }
        }
        imgs.push(img);
    }
    let dev = tch::Device::Cpu;
    let bb = a.backbone.open(dev)?;
    let f = bb.features(&imgs, dev, 32)?.to_kind(tch::Kind::Float).contiguous();
    let (n, d) = (f.size()[0] as usize, f.size()[1] as usize);
    let v: Vec<f32> = Vec::<f32>::try_from(f.flatten(0, -1))?;
    let npy = hierrel_data::npz::write_npy(&hierrel_data::npz::NpyArray::f32(vec![n, d], v));
    sio::atomic_write(&a.out, &npy)?;
    println!("{n} images × {d} features ({}) -> {}", bb.name(), a.out.display());
    Ok(())
}
