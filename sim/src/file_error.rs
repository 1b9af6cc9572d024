//! The one error of the simulation's input files (catalog, scenes, recordings): which file, and
//! what is wrong with it.

use std::path::PathBuf;

/// Why a file was refused.
#[derive(Debug, thiserror::Error)]
pub enum FileError {
    /// The file could not be read or written.
    #[error("{file}: cannot read: {source}")]
    Read {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is not what it should be.
    #[error("{file}: {message}")]
    Invalid {
        /// The file.
        file: PathBuf,
        /// What is wrong, naming the entry and key.
        message: String,
    },
}

impl FileError {
    /// An I/O error on `file`.
    pub fn io(file: &std::path::Path) -> impl FnOnce(std::io::Error) -> Self + use<> {
        let file = file.to_path_buf();
        move |source| Self::Read { file, source }
    }

    /// `message` about `file`.
    pub fn invalid(file: impl Into<PathBuf>, message: impl Into<String>) -> Self {
        Self::Invalid {
            file: file.into(),
            message: message.into(),
        }
    }
}
