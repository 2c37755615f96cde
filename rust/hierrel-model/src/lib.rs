//! # hierrel-model
//!
//! The libtorch side of hierrel (via `tch`): device selection and the training
//! tensors built from the data-set pipeline of `hierrel-data`.

pub mod tensors;

pub use tensors::{default_device, RoomBatch, TensorDataset};
