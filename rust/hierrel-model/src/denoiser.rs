//! The denoisers, two networks over the object set behind one [`Denoiser`]:
//!
//! * [`DenoiserKind::Unet`]: DiffuScene's UNet-1D over the object axis (every
//!   "convolution" is 1×1, so it acts per slot and objects exchange information
//!   through attention). A learned per-slot embedding and a sinusoidal time embedding
//!   (through an MLP) condition every ResNet block by FiLM. Each level has ResNet
//!   blocks with GroupNorm(8) and attention over the slots (linear, DiffuScene's, or
//!   full softmax with `full_attention`); the middle has full multi-head attention;
//!   the up path mirrors the down path with skip connections.
//! * [`DenoiserKind::Transformer`]: a DiT-style transformer over the slots (as
//!   MiDiffusion and InstructScene): every layer full self-attention across slots and
//!   an MLP, both conditioned on time (and the floor's global vector) by adaLN-zero.
//!
//! Both embed the box part `[translation | size | cos, sin]`, the class part and the
//! feature part of each slot by separate MLP encoders and map back with separate MLP
//! decoders.

pub use hierrel_config::denoiser::{DenoiserConfig, DenoiserKind};
use hierrel_data::dataset::SlotLayout;
use tch::nn::{self, Module};
use tch::{Kind, Tensor};

pub(crate) fn mlp(p: nn::Path, i: i64, h: i64, o: i64) -> nn::Sequential {
    nn::seq().add(nn::linear(&p / "0", i, h, Default::default())).add_fn(|x| x.silu()).add(nn::linear(
        &p / "1",
        h,
        o,
        Default::default(),
    ))
}

/// GroupNorm over the channel axis of `[B, S, C]`.
struct Norm {
    gn: nn::GroupNorm,
}

impl Norm {
    fn new(p: nn::Path, groups: i64, c: i64) -> Self {
        Self { gn: nn::group_norm(p, groups.min(c), c, Default::default()) }
    }
    fn forward(&self, x: &Tensor) -> Tensor {
        self.gn.forward(&x.transpose(1, 2)).transpose(1, 2)
    }
}

/// ResNet block with FiLM conditioning.
struct ResBlock {
    n1: Norm,
    l1: nn::Linear,
    film: nn::Linear,
    n2: Norm,
    l2: nn::Linear,
    skip: Option<nn::Linear>,
}

impl ResBlock {
    fn new(p: nn::Path, i: i64, o: i64, cond: i64, groups: i64) -> Self {
        Self {
            n1: Norm::new(&p / "n1", groups, i),
            l1: nn::linear(&p / "l1", i, o, Default::default()),
            film: nn::linear(&p / "film", cond, 2 * o, Default::default()),
            n2: Norm::new(&p / "n2", groups, o),
            l2: nn::linear(&p / "l2", o, o, Default::default()),
            skip: (i != o).then(|| nn::linear(&p / "skip", i, o, Default::default())),
        }
    }
    fn forward(&self, x: &Tensor, cond: &Tensor) -> Tensor {
        let h = self.l1.forward(&self.n1.forward(x).silu());
        let ss = self.film.forward(&cond.silu()).chunk(2, -1);
        let h = self.n2.forward(&h) * (ss[0].g_add_scalar(1.0)) + &ss[1];
        let h = self.l2.forward(&h.silu());
        h + self.skip.as_ref().map(|s| s.forward(x)).unwrap_or_else(|| x.shallow_clone())
    }
}

/// Self-attention over the slot axis: full (softmax over slots) or linear
/// (softmax over features for queries, over slots for keys).
struct Attention {
    norm: Norm,
    qkv: nn::Linear,
    out: nn::Linear,
    heads: i64,
    linear: bool,
}

impl Attention {
    fn new(p: nn::Path, c: i64, heads: i64, groups: i64, linear: bool) -> Self {
        Self {
            norm: Norm::new(&p / "norm", groups, c),
            qkv: nn::linear(&p / "qkv", c, 3 * c, Default::default()),
            out: nn::linear(&p / "out", c, c, Default::default()),
            heads,
            linear,
        }
    }
    fn forward(&self, x: &Tensor) -> Tensor {
        x + self.out.forward(&slot_attention(&self.qkv.forward(&self.norm.forward(x)), self.heads, self.linear))
    }
}

/// Multi-head self-attention over the slot axis from packed `[q | k | v]`
/// `[B, S, 3C]` → `[B, S, C]`: full (softmax over slots) or linear (softmax over
/// features for queries, over slots for keys).
pub(crate) fn slot_attention(qkv: &Tensor, heads: i64, linear: bool) -> Tensor {
    let (q, k, v) = split_heads(qkv, heads);
    let d = q.size().last().copied().unwrap_or(1) as f64;
    let o = if linear {
        let q = q.softmax(-1, Kind::Float) / d.sqrt();
        let k = k.softmax(-2, Kind::Float);
        let ctx = k.transpose(-2, -1).matmul(&v); // [B, H, d, d]
        q.matmul(&ctx)
    } else {
        (q.matmul(&k.transpose(-2, -1)) / d.sqrt()).softmax(-1, Kind::Float).matmul(&v)
    };
    merge_heads(&o)
}

/// Full attention over the slots with pair terms: `bias` `[B, H, S, S]` is added to
/// the logits, and each query `i` also gathers `Σ_j a_ij · values[i, j]` from
/// `values` `[B, S, S, C]` (relative terms in the values, Shaw et al.).
pub(crate) fn pair_attention(qkv: &Tensor, heads: i64, bias: &Tensor, values: &Tensor) -> Tensor {
    let (q, k, v) = split_heads(qkv, heads);
    let (b, h, s, d) = q.size4().unwrap_or((1, 1, 1, 1));
    let a = (q.matmul(&k.transpose(-2, -1)) / (d as f64).sqrt() + bias).softmax(-1, Kind::Float);
    let pv = values.view([b, s, s, h, d]).permute([0, 3, 1, 2, 4]); // [B, H, S, S, d]
    let o = a.matmul(&v) + a.unsqueeze(-2).matmul(&pv).squeeze_dim(-2);
    merge_heads(&o)
}

/// `[B, S, 3C]` → queries, keys and values `[B, H, S, C/H]`.
fn split_heads(qkv: &Tensor, heads: i64) -> (Tensor, Tensor, Tensor) {
    let (b, s, c3) = qkv.size3().unwrap_or((1, 1, 3));
    let c = c3 / 3;
    let qkv = qkv.view([b, s, 3, heads, c / heads]).permute([2, 0, 3, 1, 4]);
    (qkv.get(0), qkv.get(1), qkv.get(2))
}

/// `[B, H, S, d]` → `[B, S, H·d]`.
fn merge_heads(o: &Tensor) -> Tensor {
    let (b, h, s, d) = o.size4().unwrap_or((1, 1, 1, 1));
    o.permute([0, 2, 1, 3]).reshape([b, s, h * d])
}

/// Conditioning of the denoiser (the floor plan's, [`crate::floor::FloorEncoder`]).
pub struct Context {
    /// `[B, embed]`, added to the time embedding.
    pub global: Tensor,
    /// `[B, slots, base]`, added to every slot's input embedding.
    pub slots: Tensor,
}

/// The denoising network `ε_φ(x_t, t)` over `[B, slots, dim]`: a UNet-1D or a
/// transformer.
pub enum Denoiser {
    /// DiffuScene's UNet-1D ([`DenoiserKind::Unet`]).
    Unet(Box<Unet1d>),
    /// The DiT-style set transformer ([`DenoiserKind::Transformer`]).
    Transformer(Box<crate::transformer::SetTransformer>),
}

impl Denoiser {
    /// The network `cfg.kind` names, its parameters freshly initialised under `p`
    /// (names as in saved checkpoints), sized for `layout`'s slots and width.
    pub fn new(p: &nn::Path, layout: SlotLayout, cfg: &DenoiserConfig) -> Self {
        match cfg.kind {
            DenoiserKind::Unet => Denoiser::Unet(Box::new(Unet1d::new(p, layout, cfg))),
            DenoiserKind::Transformer => {
                Denoiser::Transformer(Box::new(crate::transformer::SetTransformer::new(p, layout, cfg)))
            }
        }
    }

    /// Widths of the [`Context`] parts [`Denoiser::forward`] accepts: (global, per slot).
    pub fn context_dims(&self) -> (i64, i64) {
        match self {
            Denoiser::Unet(n) => n.context_dims(),
            Denoiser::Transformer(n) => n.context_dims(),
        }
    }

    /// `x_t` `[B, slots, dim]`, steps `[B]` (int64) and an optional [`Context`] (the
    /// floor plan's) → network output of the same shape as `x_t`.
    pub fn forward(&self, x: &Tensor, t: &Tensor, context: Option<&Context>) -> Tensor {
        match self {
            Denoiser::Unet(n) => n.forward(x, t, context),
            Denoiser::Transformer(n) => n.forward(x, t, context),
        }
    }
}

/// The per-slot part encoders and decoders both networks share: box
/// `[translation | size | cos, sin]`, class (with the empty class) and feature.
pub(crate) struct PartCodec {
    layout: SlotLayout,
    box_enc: nn::Sequential,
    class_enc: nn::Sequential,
    feat_enc: nn::Sequential,
    box_dec: nn::Sequential,
    class_dec: nn::Sequential,
    feat_dec: nn::Sequential,
}

impl PartCodec {
    /// Encoders to `3·part_dim` (concatenated), decoders from `width`.
    pub(crate) fn new(p: &nn::Path, layout: SlotLayout, part_dim: i64, width: i64) -> Self {
        let pd = part_dim;
        let nc = layout.n_classes() as i64 + 1;
        Self {
            layout,
            box_enc: mlp(p / "box_enc", 8, pd, pd),
            class_enc: mlp(p / "class_enc", nc, pd, pd),
            feat_enc: mlp(p / "feat_enc", 32, pd, pd),
            box_dec: mlp(p / "box_dec", width, pd, 8),
            class_dec: mlp(p / "class_dec", width, pd, nc),
            feat_dec: mlp(p / "feat_dec", width, pd, 32),
        }
    }

    /// `[B, S, dim]` → `[B, S, 3·part_dim]`.
    pub(crate) fn encode(&self, x: &Tensor) -> Tensor {
        let cr = self.layout.class_range();
        let fr = self.layout.feature_range();
        Tensor::cat(
            &[
                self.box_enc.forward(&x.narrow(-1, 0, 8)),
                self.class_enc.forward(&x.narrow(-1, cr.start as i64, cr.len() as i64)),
                self.feat_enc.forward(&x.narrow(-1, fr.start as i64, fr.len() as i64)),
            ],
            -1,
        )
    }

    /// `[B, S, width]` → `[B, S, dim]`.
    pub(crate) fn decode(&self, h: &Tensor) -> Tensor {
        Tensor::cat(&[self.box_dec.forward(h), self.class_dec.forward(h), self.feat_dec.forward(h)], -1)
    }
}

/// DiffuScene's UNet-1D over the slots.
pub struct Unet1d {
    parts: PartCodec,
    slot_emb: Tensor,
    time_mlp: nn::Sequential,
    embed: i64,
    base: i64,
    inp: nn::Linear,
    down: Vec<(Vec<ResBlock>, Attention)>,
    mid: (ResBlock, Attention, ResBlock),
    up: Vec<(Vec<ResBlock>, Attention)>,
    out_norm: Norm,
}

/// Sinusoidal embedding of integer steps `[B]` → `[B, dim]`.
pub fn timestep_embedding(t: &Tensor, dim: i64) -> Tensor {
    let half = dim / 2;
    let freqs = (Tensor::arange(half, (Kind::Float, t.device())) * (-(10000f64.ln()) / half as f64)).exp();
    let args = t.to_kind(Kind::Float).unsqueeze(-1) * freqs.unsqueeze(0);
    Tensor::cat(&[args.sin(), args.cos()], -1)
}

impl Unet1d {
    /// The UNet with its parameters freshly initialised under `p`: one level per
    /// `cfg.mults` entry (width `mult × base`), `cfg.blocks` ResNet blocks a level.
    pub fn new(p: &nn::Path, layout: SlotLayout, cfg: &DenoiserConfig) -> Self {
        let (pd, e, g) = (cfg.part_dim, cfg.embed, cfg.groups);
        let cond = 2 * e;
        let linear = !cfg.full_attention;
        let chans: Vec<i64> = cfg.mults.iter().map(|m| m * cfg.base).collect();
        let mut down = Vec::new();
        let mut c_in = chans[0];
        let mut skips = Vec::new();
        for (l, &c) in chans.iter().enumerate() {
            let blocks = (0..cfg.blocks)
                .map(|k| ResBlock::new(p / format!("down{l}_{k}"), if k == 0 { c_in } else { c }, c, cond, g))
                .collect();
            down.push((blocks, Attention::new(p / format!("down{l}_attn"), c, cfg.heads, g, linear)));
            skips.push(c);
            c_in = c;
        }
        let cm = *chans.last().unwrap_or(&cfg.base);
        let mid = (
            ResBlock::new(p / "mid1", cm, cm, cond, g),
            Attention::new(p / "mid_attn", cm, cfg.heads, g, false),
            ResBlock::new(p / "mid2", cm, cm, cond, g),
        );
        let mut up = Vec::new();
        let mut c_cur = cm;
        for (l, &c) in chans.iter().enumerate().rev() {
            let skip = skips[l];
            let blocks = (0..cfg.blocks)
                .map(|k| ResBlock::new(p / format!("up{l}_{k}"), if k == 0 { c_cur + skip } else { c }, c, cond, g))
                .collect();
            up.push((blocks, Attention::new(p / format!("up{l}_attn"), c, cfg.heads, g, linear)));
            c_cur = c;
        }
        Self {
            parts: PartCodec::new(p, layout, pd, chans[0]),
            slot_emb: p.randn("slot_emb", &[layout.slots as i64, e], 0.0, 0.02),
            time_mlp: mlp(p / "time_mlp", e, 4 * e, e),
            embed: e,
            base: chans[0],
            inp: nn::linear(p / "inp", 3 * pd, chans[0], Default::default()),
            down,
            mid,
            up,
            out_norm: Norm::new(p / "out_norm", g, chans[0]),
        }
    }

    /// Widths of the [`Context`] parts [`Denoiser::forward`] accepts: (global, per slot).
    pub fn context_dims(&self) -> (i64, i64) {
        (self.embed, self.base)
    }

    /// `x_t` `[B, slots, dim]`, steps `[B]` (int64) and an optional [`Context`] (the
    /// floor plan's) → network output of the same shape as `x_t`.
    pub fn forward(&self, x: &Tensor, t: &Tensor, context: Option<&Context>) -> Tensor {
        let (b, s, _) = x.size3().unwrap_or((1, 1, 1));
        let h = self.parts.encode(x);
        let mut temb = self.time_mlp.forward(&timestep_embedding(t, self.embed));
        if let Some(c) = context {
            temb += &c.global;
        }
        let temb = temb.unsqueeze(1).expand([b, s, self.embed], false);
        let semb = self.slot_emb.narrow(0, 0, s).unsqueeze(0).expand([b, s, self.embed], false);
        let cond = Tensor::cat(&[temb, semb], -1);
        let mut h = self.inp.forward(&h);
        if let Some(c) = context {
            h += &c.slots;
        }
        let mut skips = Vec::new();
        for (blocks, attn) in &self.down {
            for blk in blocks {
                h = blk.forward(&h, &cond);
            }
            h = attn.forward(&h);
            skips.push(h.shallow_clone());
        }
        h = self.mid.0.forward(&h, &cond);
        h = self.mid.1.forward(&h);
        h = self.mid.2.forward(&h, &cond);
        for (blocks, attn) in &self.up {
            let skip = skips.pop().unwrap_or_else(|| h.zeros_like());
            h = Tensor::cat(&[h, skip], -1);
            for blk in blocks {
                h = blk.forward(&h, &cond);
            }
            h = attn.forward(&h);
        }
        let h = self.out_norm.forward(&h).silu();
        self.parts.decode(&h)
    }
}

/// Number of trainable parameters in a var store.
pub fn parameter_count(vs: &nn::VarStore) -> i64 {
    vs.trainable_variables().iter().map(|t| t.numel() as i64).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use hierrel_scene::RoomType;
    use tch::Device;

    #[test]
    fn shapes_and_parameter_counts() {
        for (room, preset, lo, hi) in [
            (RoomType::Bedroom, DenoiserConfig::small(), 1.2e6, 2.4e6),
            (RoomType::Bedroom, DenoiserConfig::small_v2(), 1.2e6, 2.4e6),
            (RoomType::Bedroom, DenoiserConfig::wide(), 3.0e6, 8.0e6),
            (RoomType::LivingRoom, DenoiserConfig::paper(), 60e6, 95e6),
        ] {
            let vs = nn::VarStore::new(Device::Cpu);
            let lay = SlotLayout::new(room);
            let net = Denoiser::new(&vs.root(), lay, &preset);
            let n = parameter_count(&vs) as f64;
            eprintln!("{room} {preset:?}: {n} parameters");
            assert!((lo..hi).contains(&n), "{room} {preset:?}: {n} parameters");
            if preset.base == DenoiserConfig::small().base {
                let x = Tensor::randn([3, lay.slots as i64, lay.dim() as i64], (Kind::Float, Device::Cpu));
                let t = Tensor::from_slice(&[0i64, 500, 999]);
                let y = net.forward(&x, &t, None);
                assert_eq!(y.size(), x.size());
                assert!(y.isfinite().all().int64_value(&[]) == 1);
                // Slots talk to each other through attention: changing one slot changes the others' outputs.
                let x2 = x.copy();
                let _ = x2.get(0).get(0).fill_(3.0);
                let y2 = net.forward(&x2, &t, None);
                let d = (y2.get(0).get(1) - y.get(0).get(1)).abs().max().double_value(&[]);
                assert!(d > 0.0);
            }
        }
    }
}
