//! Adam with its moments held as named tensors (checkpointed beside the model), and
//! the named-tensor file helpers the checkpoints use.

use crate::model::{LayoutModel, ModelError};
use std::path::Path;
use tch::{Device, Kind, Tensor};

/// Adam with its moments held as named tensors, so they can be checkpointed.
pub(super) struct Adam {
    pub(super) names: Vec<String>,
    pub(super) params: Vec<Tensor>,
    pub(super) m: Vec<Tensor>,
    pub(super) v: Vec<Tensor>,
    pub(super) t: i64,
    pub(super) lr: f64,
    /// Per tensor, the factor of `lr` it trains at (0: frozen, no gradient kept).
    pub(super) lr_scales: Vec<f64>,
}

impl Adam {
    pub(super) fn new(model: &LayoutModel, lr: f64) -> Self {
        let mut named: Vec<(String, Tensor)> = model.vs.variables().into_iter().collect();
        named.sort_by(|a, b| a.0.cmp(&b.0));
        let m = named.iter().map(|(_, p)| p.zeros_like()).collect();
        let v = named.iter().map(|(_, p)| p.zeros_like()).collect();
        let (names, params): (Vec<String>, Vec<Tensor>) = named.into_iter().unzip();
        let lr_scales = vec![1.0; names.len()];
        Self { names, params, m, v, t: 0, lr, lr_scales }
    }

    /// Trains the tensors whose names do not start with `prefix` at `lr · scale`; with
    /// `scale` 0 they are frozen (no gradient is computed for them).
    pub(super) fn scale_outside(&mut self, prefix: &str, scale: f64) {
        for ((n, p), s) in self.names.iter().zip(self.params.iter_mut()).zip(self.lr_scales.iter_mut()) {
            if !n.starts_with(prefix) {
                *s = scale;
                if scale == 0.0 {
                    let _ = p.set_requires_grad(false);
                }
            }
        }
    }

    pub(super) fn zero_grad(&mut self) {
        for p in &mut self.params {
            let mut g = p.grad();
            if g.defined() {
                let _ = g.zero_();
            }
        }
    }

    /// Clips the global gradient norm to `clip`, then one Adam step (β 0.9/0.999).
    pub(super) fn step(&mut self, clip: f64) {
        let (b1, b2, eps): (f64, f64, f64) = (0.9, 0.999, 1e-8);
        tch::no_grad(|| {
            let grads: Vec<Tensor> = self.params.iter().map(|p| p.grad()).collect();
            let sq: f64 =
                grads.iter().filter(|g| g.defined()).map(|g| g.square().sum(Kind::Double).double_value(&[])).sum();
            let norm = sq.sqrt();
            let scale = if clip > 0.0 && norm > clip { clip / (norm + 1e-6) } else { 1.0 };
            self.t += 1;
            let (c1, c2) = (1.0 - b1.powi(self.t as i32), 1.0 - b2.powi(self.t as i32));
            let moments = self.m.iter_mut().zip(self.v.iter_mut());
            for (((p, g), (m, v)), s) in self.params.iter_mut().zip(&grads).zip(moments).zip(&self.lr_scales) {
                if !g.defined() || *s == 0.0 {
                    continue;
                }
                let g = g * scale;
                let _ = m.g_mul_scalar_(b1).g_add_(&(&g * (1.0 - b1)));
                let _ = v.g_mul_scalar_(b2).g_add_(&(g.square() * (1.0 - b2)));
                let upd = (&*m / c1) / ((&*v / c2).sqrt() + eps) * (self.lr * s);
                let _ = p.g_sub_(&upd);
            }
        });
    }

    /// Writes the moments (as bfloat16 with `compact`: its float32 exponent range
    /// keeps the tiny second moments that float16 would flush to zero).
    pub(super) fn save(&self, path: &Path, compact: bool) -> Result<(), ModelError> {
        let mut named: Vec<(String, Tensor)> = Vec::with_capacity(2 * self.names.len() + 1);
        let kind = if compact { Kind::BFloat16 } else { Kind::Float };
        for (n, (m, v)) in self.names.iter().zip(self.m.iter().zip(&self.v)) {
            named.push((format!("m.{n}"), m.to_device(Device::Cpu).to_kind(kind)));
            named.push((format!("v.{n}"), v.to_device(Device::Cpu).to_kind(kind)));
        }
        named.push(("t".into(), Tensor::from_slice(&[self.t])));
        Tensor::write_safetensors(&named, path)?;
        Ok(())
    }

    /// Overwrites the parameters with the tensors of the same names in `path`.
    pub(super) fn load_params(&mut self, path: &Path) -> Result<(), ModelError> {
        let map = read_named(path)?;
        for (n, p) in self.names.iter().zip(self.params.iter_mut()) {
            let t = named_like(&map, path, n, p)?;
            tch::no_grad(|| p.copy_(&t));
        }
        Ok(())
    }

    pub(super) fn load(&mut self, path: &Path) -> Result<(), ModelError> {
        let map = read_named(path)?;
        for i in 0..self.names.len() {
            self.m[i] = named_like(&map, path, &format!("m.{}", self.names[i]), &self.params[i])?;
            self.v[i] = named_like(&map, path, &format!("v.{}", self.names[i]), &self.params[i])?;
        }
        self.t =
            map.get("t").map(|t| t.int64_value(&[0])).ok_or_else(|| ModelError::file(path, "missing tensor 't'"))?;
        Ok(())
    }
}

/// The tensors of a safetensors file by name.
pub(super) fn read_named(path: &Path) -> Result<std::collections::HashMap<String, Tensor>, ModelError> {
    Ok(crate::tensors::read_safetensors(path, false)?.into_iter().collect())
}

/// Tensor `key` of `map` (read from `path`), checked to have the shape of `like` and
/// moved to its device.
pub(super) fn named_like(
    map: &std::collections::HashMap<String, Tensor>,
    path: &Path,
    key: &str,
    like: &Tensor,
) -> Result<Tensor, ModelError> {
    let t = map.get(key).ok_or_else(|| ModelError::file(path, format!("missing tensor '{key}'")))?;
    if t.size() != like.size() {
        return Err(ModelError::file(path, format!("tensor '{key}': expected shape {:?}", like.size())));
    }
    Ok(t.to_device(like.device()).to_kind(like.kind()))
}

/// Copies `src` into `dst`, tensor by tensor, outside autograd.
pub(super) fn copy_all(dst: &mut [Tensor], src: &[Tensor]) {
    tch::no_grad(|| {
        for (d, s) in dst.iter_mut().zip(src) {
            d.copy_(s);
        }
    });
}
