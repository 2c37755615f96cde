//! # hierrel-data
//!
//! Training data for hierrel, without libtorch: the procedural room generator that
//! stands in for 3D-FRONT ([`synth`]), the 3D-FRONT/3D-FUTURE importer ([`front`],
//! [`future`]), the ATISS/DiffuScene preprocessed format ([`atiss`], [`npz`]), the
//! data-set pipeline — normalisation bounds, padded slots, 90° augmentation, splits
//! ([`dataset`]) — and data-set statistics in the form of the paper's Table 1
//! ([`stats`]); [`DataSource`] is where every stage's rooms come from.

pub mod atiss;
pub mod dataset;
pub mod front;
pub mod future;
pub mod npz;
pub mod source;
pub mod splits;
pub mod stats;
pub mod synth;

pub use source::DataSource;

use std::path::{Path, PathBuf};

/// Errors of the data layer; each names the file and, where known, room and field.
#[derive(Debug, thiserror::Error)]
pub enum DataError {
    #[error("{}: {source}", path.display())]
    Io { path: PathBuf, source: std::io::Error },
    #[error("{}: field '{field}': expected {expected}", path.display())]
    Field { path: PathBuf, field: String, expected: String },
    #[error("{}: room '{room}': field '{field}': expected {expected}", path.display())]
    Room { path: PathBuf, room: String, field: String, expected: String },
    #[error(transparent)]
    Scene(#[from] hierrel_scene::io::IoError),
    /// Settings that cannot give rooms (the generator's, or a source without rooms).
    #[error("{0}")]
    Invalid(String),
}

impl DataError {
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        DataError::Io { path: path.to_path_buf(), source }
    }
    pub fn field(path: &Path, field: &str, expected: &str) -> Self {
        DataError::Field { path: path.to_path_buf(), field: field.into(), expected: expected.into() }
    }
    pub fn room(path: &Path, room: &str, field: &str, expected: &str) -> Self {
        DataError::Room { path: path.to_path_buf(), room: room.into(), field: field.into(), expected: expected.into() }
    }
}
