//! The sizes of the denoiser networks (`model.denoiser` of a configuration or card)
//! and their presets; the networks themselves are `hierrel_model::denoiser`.

use serde::{Deserialize, Serialize};

/// Which network.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum DenoiserKind {
    /// DiffuScene's UNet-1D over the object slots (`unet`, the default).
    #[default]
    Unet,
    /// A DiT-style transformer over the slots, one token per slot (`transformer`).
    Transformer,
}

/// Network sizes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DenoiserConfig {
    /// The network (absent: the UNet).
    #[serde(default)]
    pub kind: DenoiserKind,
    /// Width of each part's embedding.
    pub part_dim: i64,
    /// UNet: channels of the first level. Transformer: the token width.
    pub base: i64,
    /// UNet: channel multiplier per level. Transformer: `[1]`.
    pub mults: Vec<i64>,
    /// UNet: ResNet blocks per level. Transformer: the number of layers.
    pub blocks: i64,
    /// Attention heads.
    pub heads: i64,
    /// Width of the time and slot embeddings.
    pub embed: i64,
    /// GroupNorm groups (UNet).
    pub groups: i64,
    /// UNet: full softmax attention on every level instead of linear attention
    /// (absent: linear, DiffuScene's).
    #[serde(default)]
    pub full_attention: bool,
    /// Transformer: every attention layer also reads the pair geometry of the slots
    /// (each other slot's offset in this slot's own frame, relative yaw, distance,
    /// from the input boxes) as a per-head bias on its logits and a term in its values
    /// (`hierrel_model::transformer`; absent: off). The UNet has no such layer.
    #[serde(default)]
    pub relative_geometry: bool,
}

impl DenoiserConfig {
    /// The preset names [`DenoiserConfig::preset`] knows.
    pub const PRESETS: [&'static str; 5] = ["small", "wide", "transformer", "relational", "paper"];

    /// DiffuScene's published size (~78 M parameters), for GPUs: four levels of
    /// equal width and two ResNet blocks each. Our blocks are leaner than DiffuScene's
    /// (two 1×1 layers and a FiLM), so the parameter count is matched with 880
    /// channels per level instead of its 512.
    pub fn paper() -> Self {
        Self {
            kind: DenoiserKind::Unet,
            part_dim: 512,
            base: 880,
            mults: vec![1, 1, 1, 1],
            blocks: 2,
            heads: 8,
            embed: 128,
            groups: 8,
            full_attention: false,
            relative_geometry: false,
        }
    }

    /// A CPU preset of the same shape (~1.6 M parameters), with full attention on
    /// every level: with at most 21 slots it costs little more than linear attention,
    /// and only softmax attention can single out one slot (a nightstand its bed).
    pub fn small() -> Self {
        Self { full_attention: true, ..Self::small_v2() }
    }

    /// `small` as version-2 models were trained: linear attention on the levels.
    pub fn small_v2() -> Self {
        Self {
            kind: DenoiserKind::Unet,
            part_dim: 64,
            base: 104,
            mults: vec![1, 2],
            blocks: 1,
            heads: 4,
            embed: 64,
            groups: 8,
            full_attention: false,
            relative_geometry: false,
        }
    }

    /// A wider and deeper UNet for CPUs (~5 M parameters).
    pub fn wide() -> Self {
        Self { base: 160, blocks: 2, ..Self::small() }
    }

    /// The transformer for CPUs: 6 layers of width 128, 4 heads (~2 M parameters).
    pub fn transformer() -> Self {
        Self {
            kind: DenoiserKind::Transformer,
            part_dim: 64,
            base: 128,
            mults: vec![1],
            blocks: 6,
            heads: 4,
            embed: 128,
            groups: 8,
            full_attention: true,
            relative_geometry: false,
        }
    }

    /// `transformer` whose attention reads the pair geometry of the slots
    /// (`relative_geometry`): where a nightstand sits in its bed's frame is an input
    /// of every layer instead of something the network must compute from absolute
    /// positions.
    pub fn relational() -> Self {
        Self { relative_geometry: true, ..Self::transformer() }
    }

    /// The sizes a network can be built with, checked before any tensor is made (a
    /// zero or a huge size would panic or abort in libtorch): the field and what was
    /// expected, else `Ok`.
    pub fn validate(&self) -> Result<(), String> {
        let f = |name: &str, v: i64, lo: i64, hi: i64| {
            if (lo..=hi).contains(&v) {
                Ok(())
            } else {
                Err(format!("field 'model.denoiser.{name}': expected {lo} to {hi}, found {v}"))
            }
        };
        f("part_dim", self.part_dim, 1, 4096)?;
        f("base", self.base, 1, 4096)?;
        f("blocks", self.blocks, 1, 64)?;
        f("heads", self.heads, 1, 64)?;
        f("embed", self.embed, 2, 4096)?;
        if self.embed % 2 != 0 {
            return Err(format!(
                "field 'model.denoiser.embed': expected an even width (sin and cos halves), found {}",
                self.embed
            ));
        }
        if self.kind == DenoiserKind::Transformer && self.mults != [1] {
            return Err(format!(
                "field 'model.denoiser.mults': the transformer has one width: expected [1], found {:?}",
                self.mults
            ));
        }
        if self.mults.is_empty() || self.mults.len() > 8 {
            return Err(format!("field 'model.denoiser.mults': expected 1 to 8 levels, found {}", self.mults.len()));
        }
        if self.kind == DenoiserKind::Unet {
            f("groups", self.groups, 1, 4096)?;
        }
        for &m in &self.mults {
            f("mults", m, 1, 16)?;
            let c = m * self.base;
            if c % self.heads != 0 {
                return Err(format!(
                    "field 'model.denoiser.heads': {} heads must divide every level's width, and {c} (base {} × {m}) is not a multiple",
                    self.heads, self.base
                ));
            }
            if self.kind == DenoiserKind::Unet && c % self.groups.min(c) != 0 {
                return Err(format!(
                    "field 'model.denoiser.groups': {} GroupNorm groups must divide every level's width, and {c} (base {} × {m}) is not a multiple",
                    self.groups, self.base
                ));
            }
        }
        Ok(())
    }

    /// The preset called `name` (one of [`DenoiserConfig::PRESETS`]); `None` for any
    /// other name.
    pub fn preset(name: &str) -> Option<Self> {
        match name {
            "paper" => Some(Self::paper()),
            "small" => Some(Self::small()),
            "wide" => Some(Self::wide()),
            "transformer" => Some(Self::transformer()),
            "relational" => Some(Self::relational()),
            _ => None,
        }
    }
}
