//! Padded rooms as libtorch tensors.
//!
//! A [`TensorDataset`] holds every training room encoded by
//! [`hierrel_data::dataset::SlotLayout`] (optionally in all four 90° rotations, the
//! DiffuScene augmentation) in one contiguous buffer, and cuts batches
//! `x: [B, slots, dim]` (f32) with `mask: [B, slots]` (bool, true for real objects).
//! The layout-decoding helpers ([`metric_boxes`], [`footprint_corners`]) turn a
//! layout tensor back into metres and footprints for the losses, the floor terms and
//! guidance alike.

use hierrel_data::dataset::{rotate_quarter, Bounds, SlotLayout};
use hierrel_scene::{FieldError, Scene};
use tch::{Device, Kind, Tensor};

/// Positions and half-extents of a layout tensor `[B, slots, dim]` in metres
/// (`[B, slots, 3]` each; half-extents at least 0.1 mm).
pub struct MetricBoxes {
    /// Box centres `[B, slots, 3]` (x, y, z), metres.
    pub position: Tensor,
    /// Half-extents `[B, slots, 3]` along the box's local x, y, z, metres (≥ 1e-4).
    pub half: Tensor,
}

/// Unit coordinates (`[-1, 1]` over `lo..hi`, as [`hierrel_data::dataset`] encodes)
/// → metres, for tensors.
pub fn unit_to_metres(u: &Tensor, lo: f64, hi: f64) -> Tensor {
    (u + 1.0) * (0.5 * (hi - lo)) + lo
}

/// Undoes the bounds normalisation of the box part of `x`.
pub fn metric_boxes(x: &Tensor, bounds: &Bounds) -> MetricBoxes {
    let un = |v: Tensor, lo: f32, hi: f32| unit_to_metres(&v, lo as f64, hi as f64);
    let (tb, sb) = (&bounds.translations, &bounds.sizes);
    let position =
        Tensor::stack(&(0..3).map(|k| un(x.select(-1, k), tb[k as usize], tb[k as usize + 3])).collect::<Vec<_>>(), -1);
    let half = Tensor::stack(
        &(0..3)
            .map(|k| un(x.select(-1, 3 + k), sb[k as usize], sb[k as usize + 3]).clamp_min(1e-4))
            .collect::<Vec<_>>(),
        -1,
    );
    MetricBoxes { position, half }
}

/// `x` (`[B, slots, dim]`, unit coordinates) with each real object's (`real [B,
/// slots]`) floor-plane position moved by `sigma_m` metres times `noise` (`[B, slots,
/// 2]`, standard normal: x then z), converted to unit coordinates by the bounds; the
/// height, the rest of the slot and the empty slots are unchanged
/// (`train.position_jitter_m`).
pub fn jitter_floor_positions(x: &Tensor, real: &Tensor, noise: &Tensor, sigma_m: f64, bounds: &Bounds) -> Tensor {
    let tb = &bounds.translations;
    let real = real.to_kind(x.kind());
    let moved = |axis: i64, k: i64| {
        // A unit is half the range: one metre is 2 / (hi − lo) units.
        let per_metre = 2.0 / (tb[axis as usize + 3] - tb[axis as usize]).max(1e-6) as f64;
        x.narrow(-1, axis, 1) + (noise.narrow(-1, k, 1) * (sigma_m * per_metre)) * real.unsqueeze(-1)
    };
    let d = x.size()[2];
    Tensor::cat(&[moved(0, 0), x.narrow(-1, 1, 1), moved(2, 1), x.narrow(-1, 3, d - 3)], -1)
}

/// The ground-plane footprint corners `[B, slots, 4, 2]` (x, z; metres) of a layout
/// tensor `x` whose boxes in metres are `m`: local x axis (c, −s), local z axis
/// (s, c) for the stored (cos, sin); corners (−,−), (+,−), (+,+), (−,+).
pub fn footprint_corners(x: &Tensor, m: &MetricBoxes) -> Tensor {
    let pxz = Tensor::stack(&[m.position.select(-1, 0), m.position.select(-1, 2)], -1);
    let half = Tensor::stack(&[m.half.select(-1, 0), m.half.select(-1, 2)], -1);
    let (c, sn) = (x.select(-1, 6), x.select(-1, 7));
    let norm = (&c * &c + &sn * &sn).sqrt().clamp_min(1e-6);
    corners_from_parts(&pxz, &half, &(&c / &norm), &(&sn / &norm))
}

/// Footprint corners `[..., 4, 2]` from ground-plane centres `pxz [..., 2]`, half-extents
/// `half [..., 2]` (local x, z) and the unit `(cos, sin)` of the yaw `[...]`: local x
/// axis (c, −s), local z axis (s, c); corners (−,−), (+,−), (+,+), (−,+), so
/// counter-clockwise.
pub fn corners_from_parts(pxz: &Tensor, half: &Tensor, c: &Tensor, sn: &Tensor) -> Tensor {
    let (px, pz) = (pxz.select(-1, 0), pxz.select(-1, 1));
    let (hx, hz) = (half.select(-1, 0), half.select(-1, 1));
    let corner = |sx: f64, sz: f64| {
        let wx = &px + c * &hx * sx + sn * &hz * sz;
        let wz = &pz - sn * &hx * sx + c * &hz * sz;
        Tensor::stack(&[wx, wz], -1)
    };
    Tensor::stack(&[corner(-1.0, -1.0), corner(1.0, -1.0), corner(1.0, 1.0), corner(-1.0, 1.0)], -2)
}

/// The tensors of the safetensors file `path`, by name. The header is checked first
/// ([`hierrel_config::safetensors::read_header`]: a dtype, shape and byte range for
/// every tensor, tiling the file exactly), so libtorch is only handed sound files;
/// `float_only` also refuses non-float tensors (model weights).
pub fn read_safetensors(
    path: &std::path::Path,
    float_only: bool,
) -> Result<Vec<(String, Tensor)>, crate::model::ModelError> {
    use crate::model::ModelError;
    let header = hierrel_config::safetensors::read_header(path)?;
    if let Some(t) = header.tensors.iter().find(|t| float_only && !t.is_float()) {
        return Err(ModelError::file(
            path,
            format!("tensor '{}' field 'dtype': expected F16, BF16, F32 or F64 weights, found {}", t.name, t.dtype),
        ));
    }
    Tensor::read_safetensors(path).map_err(|e| ModelError::file(path, e.to_string()))
}

/// CUDA when a GPU is visible, else CPU.
pub fn default_device() -> Device {
    Device::cuda_if_available()
}

/// One batch of rooms.
#[derive(Debug)]
pub struct RoomBatch {
    /// Encoded rooms `[B, slots, dim]` (f32, the [`SlotLayout`] encoding: unit
    /// coordinates in `[-1, 1]`, empty slots carrying the empty class).
    pub x: Tensor,
    /// `[B, slots]` bool, true where a slot holds a real object.
    pub mask: Tensor,
}

/// Encoded rooms ready for batching.
#[derive(Debug, Clone)]
pub struct TensorDataset {
    /// The slot layout every room is encoded with (slots per room, width `dim`).
    pub layout: SlotLayout,
    /// The normalisation bounds mapping metres to the unit coordinates of `x`.
    pub bounds: Bounds,
    data: Vec<f32>,
    mask: Vec<bool>,
    /// Room id of each entry (repeated per rotation when augmented).
    pub ids: Vec<String>,
    /// Entries per room: 4 with rotation augmentation (entry `i·4 + k` is room `i`
    /// turned by `k` quarter turns), else 1.
    pub turns: usize,
}

impl TensorDataset {
    /// Encodes `scenes`; with `rotations`, every room also in its 90°, 180° and 270°
    /// turns. Fails on the first room that cannot be encoded (naming it and the field).
    pub fn from_scenes(
        scenes: &[&Scene],
        layout: SlotLayout,
        bounds: Bounds,
        rotations: bool,
    ) -> Result<Self, FieldError> {
        let turns = if rotations { 4 } else { 1 };
        let mut data = Vec::with_capacity(scenes.len() * turns * layout.slots * layout.dim());
        let mut mask = Vec::with_capacity(scenes.len() * turns * layout.slots);
        let mut ids = Vec::with_capacity(scenes.len() * turns);
        for s in scenes {
            for k in 0..turns as i32 {
                let r = if k == 0 { (*s).clone() } else { rotate_quarter(s, k) };
                let (v, m) = layout.encode(&r, &bounds)?;
                data.extend(v);
                mask.extend(m);
                ids.push(s.id.clone());
            }
        }
        Ok(Self { layout, bounds, data, mask, ids, turns })
    }

    /// Number of entries: rooms × [`TensorDataset::turns`].
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// True when the dataset holds no room.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// The mean and the standard deviation of each slot channel over every entry and
    /// slot (empty slots included: they are diffused too), `dim` values each; zeros
    /// when empty.
    pub fn channel_moments(&self) -> (Vec<f64>, Vec<f64>) {
        let d = self.layout.dim();
        let (mut sum, mut sq) = (vec![0.0f64; d], vec![0.0f64; d]);
        for row in self.data.chunks_exact(d) {
            for ((s, q), v) in sum.iter_mut().zip(sq.iter_mut()).zip(row) {
                *s += *v as f64;
                *q += (*v as f64) * (*v as f64);
            }
        }
        let n = (self.data.len() / d.max(1)).max(1) as f64;
        let mean: Vec<f64> = sum.iter().map(|s| s / n).collect();
        let sd = sq.iter().zip(&mean).map(|(q, m)| (q / n - m * m).max(0.0).sqrt()).collect();
        (mean, sd)
    }

    /// The rooms at `indices` as a batch on `device`; out-of-range indices wrap.
    pub fn batch(&self, indices: &[usize], device: Device) -> RoomBatch {
        let (s, d) = (self.layout.slots, self.layout.dim());
        let n = self.len().max(1);
        let mut x = Vec::with_capacity(indices.len() * s * d);
        let mut m = Vec::with_capacity(indices.len() * s);
        for &i in indices {
            let i = i % n;
            x.extend_from_slice(&self.data[i * s * d..(i + 1) * s * d]);
            m.extend(self.mask[i * s..(i + 1) * s].iter().map(|b| *b as u8));
        }
        let b = indices.len() as i64;
        RoomBatch {
            x: Tensor::from_slice(&x).view([b, s as i64, d as i64]).to_device(device),
            mask: Tensor::from_slice(&m).view([b, s as i64]).to_kind(Kind::Bool).to_device(device),
        }
    }

    /// Decodes one room of a `[B, slots, dim]` tensor back into objects.
    pub fn decode(&self, x: &Tensor, index: i64) -> Result<Vec<hierrel_scene::SceneObject>, tch::TchError> {
        let row = x.f_get(index)?.to_device(Device::Cpu).to_kind(Kind::Float).contiguous();
        let v: Vec<f32> = Vec::<f32>::try_from(row.flatten(0, -1))?;
        Ok(self.layout.decode(&v, &self.bounds))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use hierrel_data::future::shipped_extent_table;
    use hierrel_data::synth::{synthesize, SynthConfig};
    use hierrel_scene::RoomType;

    /// `count` synthetic bedrooms of `seed` (a quarter held out) and their tensors,
    /// in the four rotations or not.
    fn bedrooms(count: usize, seed: u64, rotations: bool) -> (hierrel_scene::SceneSet, TensorDataset) {
        let table = shipped_extent_table().expect("table");
        let set = synthesize(&SynthConfig { room: RoomType::Bedroom, count, seed, test_fraction: 0.25 }, &table)
            .expect("synth");
        let scenes: Vec<&Scene> = set.scenes.iter().collect();
        let bounds = Bounds::from_scenes(scenes.iter().copied(), true).expect("bounds");
        let ds =
            TensorDataset::from_scenes(&scenes, SlotLayout::new(RoomType::Bedroom), bounds, rotations).expect("encode");
        (set, ds)
    }

    #[test]
    fn batches_have_the_layout_shape_and_decode_back() {
        let (set, ds) = bedrooms(8, 5, true);
        assert_eq!(ds.len(), 32);
        let b = ds.batch(&[0, 5, 31], Device::Cpu);
        assert_eq!(b.x.size(), vec![3, 12, 62]);
        assert_eq!(b.mask.size(), vec![3, 12]);
        let objs = ds.decode(&b.x, 0).expect("decode");
        assert_eq!(objs.len(), set.scenes[0].objects.len());
        assert_eq!(objs[0].class, set.scenes[0].objects[0].class);
        let real = b.mask.to_kind(Kind::Int64).sum(Kind::Int64).int64_value(&[]);
        let expect: usize = [0usize, 1, 7].iter().map(|i| set.scenes[*i].objects.len()).sum();
        assert_eq!(real as usize, expect);
        // Empty slots carry the empty class (+1, the other classes −1) and zeros elsewhere.
        let empty = ds.layout.empty_index() as i64;
        let last = b.x.get(0).get(11);
        if set.scenes[0].objects.len() < 12 {
            let cr = ds.layout.class_range();
            assert_eq!(last.get(empty).double_value(&[]), 1.0);
            let classes = last.narrow(0, cr.start as i64, cr.len() as i64);
            assert_eq!(classes.sum(Kind::Float).double_value(&[]), 2.0 - cr.len() as f64);
            assert_eq!(last.abs().sum(Kind::Float).double_value(&[]), cr.len() as f64);
        }
    }

    #[test]
    fn jitter_moves_real_objects_on_the_floor_plane_by_metres() {
        let (_, ds) = bedrooms(64, 3, false);
        let b = ds.batch(&(0..64).collect::<Vec<_>>(), Device::Cpu);
        let noise = crate::diffusion::NoiseSource::new(9).randn(&[64, 12, 2], Device::Cpu);
        let j = jitter_floor_positions(&b.x, &b.mask, &noise, 0.1, &ds.bounds);
        let moved = metric_boxes(&j, &ds.bounds).position - metric_boxes(&b.x, &ds.bounds).position;
        let real = b.mask.to_kind(Kind::Float);
        let n = real.sum(Kind::Float).double_value(&[]);
        for (axis, k) in [(0, 0), (2, 1)] {
            let d = moved.select(-1, axis);
            // Metres: the noise times 0.1 on the real objects (to float rounding) ...
            let err = (&d - noise.select(-1, k) * 0.1 * &real).abs().max().double_value(&[]);
            assert!(err < 1e-5, "axis {axis}: {err}");
            let sd = ((&d * &d * &real).sum(Kind::Float).double_value(&[]) / n).sqrt();
            assert!((sd - 0.1).abs() < 0.01, "axis {axis}: {sd}");
        }
        // ... nothing on the height, the rest of the slot or the empty slots.
        assert_eq!(moved.select(-1, 1).abs().max().double_value(&[]), 0.0);
        assert!(j.narrow(-1, 3, 59).equal(&b.x.narrow(-1, 3, 59)));
        let empty = real.logical_not().unsqueeze(-1);
        assert!(j.masked_select(&empty).equal(&b.x.masked_select(&empty)));
    }
}
