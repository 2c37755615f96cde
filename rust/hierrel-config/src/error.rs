use std::path::{Path, PathBuf};

/// A configuration, card or weights file that does not hold what it must: the file
/// (where there is one), the field and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    #[error("{path}: {message}")]
    File { path: PathBuf, message: String },
    #[error("{0}")]
    Invalid(String),
}

impl ConfigError {
    pub fn file(path: &Path, message: impl Into<String>) -> Self {
        ConfigError::File { path: path.to_path_buf(), message: message.into() }
    }
}
