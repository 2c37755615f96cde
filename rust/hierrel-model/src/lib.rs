//! # hierrel-model
//!
//! The libtorch side of hierrel (via `tch`): device selection, the training tensors
//! built from the data-set pipeline of `hierrel-data` ([`tensors`]), noise schedules
//! and samplers kept apart from any network ([`diffusion`]), and differentiable
//! triangle rasterisation with soft IoU for the triplet losses ([`raster`]).

pub mod denoiser;
pub mod diffusion;
pub mod exact_iou;
pub mod floor;
pub mod generate;
pub mod guidance;
pub mod model;
pub mod pipeline;
pub mod raster;
pub mod relation_loss;
pub mod tensors;
pub mod train;
pub mod transformer;

pub use tensors::{default_device, RoomBatch, TensorDataset};
