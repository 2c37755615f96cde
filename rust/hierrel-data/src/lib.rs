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
    /// A file or folder could not be read or written.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file or folder.
        path: PathBuf,
        /// The operating system's error.
        source: std::io::Error,
    },
    /// A field of a file does not hold what it should.
    #[error("{}: field '{field}': expected {expected}", path.display())]
    Field {
        /// The file.
        path: PathBuf,
        /// The field, key, column or line (e.g. `"line 3"`, `"(json)"` for the whole text).
        field: String,
        /// What was expected there, often with what was found.
        expected: String,
    },
    /// A field of one room in a file does not hold what it should.
    #[error("{}: room '{room}': field '{field}': expected {expected}", path.display())]
    Room {
        /// The file.
        path: PathBuf,
        /// The room's id.
        room: String,
        /// The field of the room.
        field: String,
        /// What was expected there, often with what was found.
        expected: String,
    },
    /// An error of the scene files (reading, writing or checking a scene or set).
    #[error(transparent)]
    Scene(#[from] hierrel_scene::io::IoError),
    /// Settings that cannot give rooms (the generator's, or a source without rooms).
    #[error("{0}")]
    Invalid(String),
}

impl DataError {
    /// [`DataError::Io`] for `path`.
    pub fn io(path: &Path, source: std::io::Error) -> Self {
        DataError::Io { path: path.to_path_buf(), source }
    }
    /// [`DataError::Field`]: `field` of `path` should hold `expected`.
    pub fn field(path: &Path, field: &str, expected: &str) -> Self {
        DataError::Field { path: path.to_path_buf(), field: field.into(), expected: expected.into() }
    }
    /// [`DataError::Room`]: `field` of room `room` in `path` should hold `expected`.
    pub fn room(path: &Path, room: &str, field: &str, expected: &str) -> Self {
        DataError::Room { path: path.to_path_buf(), room: room.into(), field: field.into(), expected: expected.into() }
    }
}
