//! Range checks that name the key they fail on.

use crate::error::ConfigError;
use std::fmt::Display;
use std::path::{Path, PathBuf};

/// Checks values of one file; the first failure is returned.
pub(crate) struct Checker<'a> {
    file: &'a Path,
}

impl<'a> Checker<'a> {
    pub(crate) fn new(file: &'a Path) -> Self {
        Self { file }
    }

    fn file(&self) -> PathBuf {
        self.file.to_path_buf()
    }

    /// `min <= value <= max` (false for NaN).
    pub(crate) fn range<T: PartialOrd + Display + Copy>(
        &self,
        key: &str,
        value: T,
        min: T,
        max: T,
    ) -> Result<(), ConfigError> {
        if value >= min && value <= max {
            return Ok(());
        }
        Err(ConfigError::OutOfRange {
            file: self.file(),
            key: key.to_owned(),
            value: value.to_string(),
            allowed: format!("[{min}, {max}]"),
        })
    }

    /// `min < value <= max` (false for NaN).
    pub(crate) fn above<T: PartialOrd + Display + Copy>(
        &self,
        key: &str,
        value: T,
        min: T,
        max: T,
    ) -> Result<(), ConfigError> {
        if value > min && value <= max {
            return Ok(());
        }
        Err(ConfigError::OutOfRange {
            file: self.file(),
            key: key.to_owned(),
            value: value.to_string(),
            allowed: format!("({min}, {max}]"),
        })
    }

    /// Every element in `[min, max]`.
    pub(crate) fn each<T: PartialOrd + Display + Copy>(
        &self,
        key: &str,
        values: &[T],
        min: T,
        max: T,
    ) -> Result<(), ConfigError> {
        for (i, &v) in values.iter().enumerate() {
            self.range(&format!("{key}[{i}]"), v, min, max)?;
        }
        Ok(())
    }

    /// Every element in `(min, max]`.
    pub(crate) fn each_above<T: PartialOrd + Display + Copy>(
        &self,
        key: &str,
        values: &[T],
        min: T,
        max: T,
    ) -> Result<(), ConfigError> {
        for (i, &v) in values.iter().enumerate() {
            self.above(&format!("{key}[{i}]"), v, min, max)?;
        }
        Ok(())
    }

    /// Fails with `why` unless `ok`.
    pub(crate) fn holds(
        &self,
        key: &str,
        ok: bool,
        why: impl FnOnce() -> String,
    ) -> Result<(), ConfigError> {
        if ok {
            return Ok(());
        }
        Err(ConfigError::Inconsistent {
            file: self.file(),
            key: key.to_owned(),
            why: why(),
        })
    }
}
