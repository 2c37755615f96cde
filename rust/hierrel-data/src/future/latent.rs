//! DiffuScene's per-model 32-d latents (`raw_model_norm_pc_lat32.npz`).

use crate::npz;
use crate::DataError;
use std::path::{Path, PathBuf};

/// Reads DiffuScene's 32-d latent of a model (`raw_model_norm_pc_lat32.npz`, key
/// `latent`), when the file exists.
pub fn read_latent32(model_dir: &Path) -> Result<Option<[f32; 32]>, DataError> {
    let path: PathBuf = model_dir.join("raw_model_norm_pc_lat32.npz");
    if !path.is_file() {
        return Ok(None);
    }
    let arrays = npz::read_npz(&path)?;
    let Some(a) = arrays.get("latent") else {
        return Err(DataError::field(&path, "latent", "an array 'latent' of 32 numbers"));
    };
    let v = a.to_f32().map_err(|m| DataError::field(&path, "latent", &m))?;
    if v.len() != 32 || v.iter().any(|x| !x.is_finite()) {
        return Err(DataError::field(&path, "latent", &format!("32 finite numbers, found {}", v.len())));
    }
    let mut out = [0.0; 32];
    out.copy_from_slice(&v);
    Ok(Some(out))
}
