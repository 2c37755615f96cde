//! Floor-plan conditioning: the room's floor polygon(s) as a 64×64 occupancy mask
//! (cell centres inside the floor are 1) over the FID-protocol square of the room
//! type (±3.1 m for bedrooms, ±6.2 m for living and dining rooms, centred on the
//! origin, where rooms are centred), and a small CNN that turns the mask into a
//! context vector added to the denoiser's time embedding (PhyScene/ATISS use a
//! ResNet-18; ours is four strided 3×3 convolutions, enough for a binary mask).

use hierrel_scene::geometry::point_in_polygon;
use hierrel_scene::{FloorPlan, RoomType};
use tch::nn::{self, Module};
use tch::Tensor;

/// Side of the floor mask, cells.
pub const FLOOR_RES: usize = 64;

/// The floor mask of `floor` (row-major, row 0 at −z), `FLOOR_RES²` bytes of 0/1.
pub fn floor_mask(floor: &FloorPlan, room: RoomType) -> Vec<u8> {
    let half = room.render_half_extent();
    let cell = 2.0 * half / FLOOR_RES as f64;
    let polys = floor.polygons_f64();
    let mut out = vec![0u8; FLOOR_RES * FLOOR_RES];
    for r in 0..FLOOR_RES {
        let z = -half + (r as f64 + 0.5) * cell;
        for c in 0..FLOOR_RES {
            let x = -half + (c as f64 + 0.5) * cell;
            let p = glam::DVec2::new(x, z);
            if polys.iter().any(|poly| point_in_polygon(p, poly)) {
                out[r * FLOOR_RES + c] = 1;
            }
        }
    }
    out
}

/// The CNN encoder: `[B, 1, 64, 64]` → `[B, out]`.
#[derive(Debug)]
pub struct FloorEncoder {
    net: nn::Sequential,
}

impl FloorEncoder {
    pub fn new(p: nn::Path, out: i64) -> Self {
        let conv = |i: i64, o: i64, name: &str| {
            nn::conv2d(&p / name, i, o, 3, nn::ConvConfig { stride: 2, padding: 1, ..Default::default() })
        };
        let net = nn::seq()
            .add(conv(1, 16, "c1"))
            .add_fn(|x| x.silu())
            .add(conv(16, 32, "c2"))
            .add_fn(|x| x.silu())
            .add(conv(32, 64, "c3"))
            .add_fn(|x| x.silu())
            .add(conv(64, 64, "c4"))
            .add_fn(|x| x.silu().flatten(1, -1))
            // Zero-initialised output (as ControlNet's zero convolutions): a new floor
            // encoder starts as "no context", so it can warm-start from an
            // unconditional model without disturbing it.
            .add(nn::linear(
                &p / "proj",
                64 * 4 * 4,
                out,
                nn::LinearConfig { ws_init: nn::Init::Const(0.0), bs_init: Some(nn::Init::Const(0.0)), bias: true },
            ));
        Self { net }
    }

    /// Masks `[B, 1, 64, 64]` (float 0/1) → context `[B, out]`.
    pub fn forward(&self, masks: &Tensor) -> Tensor {
        self.net.forward(&(masks * 2.0 - 1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec2;

    #[test]
    fn l_shaped_mask_has_the_floor_area() {
        // An L of 4 × 4 minus a 2 × 2 corner: 12 m² of the 6.2² m² square (cells cut by
        // the 16 m outline may go either way: ± half a cell along it).
        let l = [
            DVec2::new(-2.0, -2.0),
            DVec2::new(2.0, -2.0),
            DVec2::new(2.0, 0.0),
            DVec2::new(0.0, 0.0),
            DVec2::new(0.0, 2.0),
            DVec2::new(-2.0, 2.0),
        ];
        let m = floor_mask(&FloorPlan::from_polygon(&l), RoomType::Bedroom);
        let cell = (6.2 / FLOOR_RES as f64).powi(2);
        let area = m.iter().filter(|v| **v == 1).count() as f64 * cell;
        assert!((area - 12.0).abs() < 0.8, "{area}");
        // The missing corner (+x, +z) is empty, the opposite one is floor.
        let at = |x: f64, z: f64| {
            let c = ((x + 3.1) / 6.2 * FLOOR_RES as f64) as usize;
            let r = ((z + 3.1) / 6.2 * FLOOR_RES as f64) as usize;
            m[r * FLOOR_RES + c]
        };
        assert_eq!(at(1.0, 1.0), 0);
        assert_eq!(at(-1.0, -1.0), 1);
        let vs = nn::VarStore::new(tch::Device::Cpu);
        let enc = FloorEncoder::new(vs.root(), 24);
        let t = Tensor::from_slice(&m).to_kind(tch::Kind::Float).view([1, 1, 64, 64]);
        assert_eq!(enc.forward(&t).size(), vec![1, 24]);
    }
}
