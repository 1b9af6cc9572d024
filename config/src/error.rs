//! Configuration errors: each names the file and, where there is one, the key and what is allowed.

use std::path::PathBuf;

/// Why a configuration could not be loaded.
#[derive(Debug, thiserror::Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("{file}: cannot read: {source}")]
    Read {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not valid TOML, has an unknown key, or a value of the wrong type.
    #[error("{file}: {message}")]
    Parse {
        /// The file.
        file: PathBuf,
        /// What the TOML reader said, with the line or the key path.
        message: String,
    },
    /// A value is outside its allowed range.
    #[error("{file}: `{key}` = {value} is outside the allowed range {allowed}")]
    OutOfRange {
        /// The file.
        file: PathBuf,
        /// Dotted key, with the element index for arrays (`controller.stiffness_nm_per_rad[4]`).
        key: String,
        /// The value found.
        value: String,
        /// The allowed range, e.g. `[1, 6]`.
        allowed: String,
    },
    /// Values that are each in range but contradict each other.
    #[error("{file}: `{key}`: {why}")]
    Inconsistent {
        /// The file.
        file: PathBuf,
        /// Dotted key.
        key: String,
        /// What is contradictory.
        why: String,
    },
}
