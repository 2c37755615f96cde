use std::path::{Path, PathBuf};

/// A configuration, card or weights file that does not hold what it must: the file
/// (where there is one), the field and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ConfigError {
    /// A problem with one file: it could not be read, or a field is wrong.
    #[error("{path}: {message}")]
    File {
        /// The file at fault.
        path: PathBuf,
        /// The field and what was expected, or the system's error reading the file.
        message: String,
    },
    /// A setting out of range where no file is at hand (settings built in code, such
    /// as a [`crate::model::ModelConfig`]): the field and what was expected.
    #[error("{0}")]
    Invalid(String),
}

/// The text of `path`, or an error naming it.
pub(crate) fn read_text(path: &Path) -> Result<String, ConfigError> {
    std::fs::read_to_string(path).map_err(|e| ConfigError::file(path, e.to_string()))
}

/// JSON text of `path` as a `T`; an error names the file and the field's path.
pub(crate) fn parse_json<T: serde::de::DeserializeOwned>(path: &Path, text: &str) -> Result<T, ConfigError> {
    let de = &mut serde_json::Deserializer::from_str(text);
    serde_path_to_error::deserialize(de)
        .map_err(|e| ConfigError::file(path, format!("field '{}': {}", e.path(), e.inner())))
}

/// An already parsed JSON value as a `T` (a request inside a `hierrel serve` message);
/// errors as [`parse_json`]'s.
pub(crate) fn from_json_value<T: serde::de::DeserializeOwned>(
    path: &Path,
    v: serde_json::Value,
) -> Result<T, ConfigError> {
    serde_path_to_error::deserialize(v)
        .map_err(|e| ConfigError::file(path, format!("field '{}': {}", e.path(), e.inner())))
}

impl ConfigError {
    /// A [`ConfigError::File`] naming `path`.
    pub(crate) fn file(path: &Path, message: impl Into<String>) -> Self {
        ConfigError::File { path: path.to_path_buf(), message: message.into() }
    }
}
