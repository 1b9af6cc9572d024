//! Range checks that name the key they fail on.

use crate::error::ConfigError;
use std::fmt::Display;
use std::path::Path;

/// An allowed range.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Interval<T> {
    /// `[min, max]`.
    Closed(T, T),
    /// `(min, max]`.
    AboveUpTo(T, T),
}

impl<T: PartialOrd + Display + Copy> Interval<T> {
    /// False for NaN.
    fn contains(self, v: T) -> bool {
        match self {
            Interval::Closed(min, max) => v >= min && v <= max,
            Interval::AboveUpTo(min, max) => v > min && v <= max,
        }
    }

    fn describe(self) -> String {
        match self {
            Interval::Closed(min, max) => format!("[{min}, {max}]"),
            Interval::AboveUpTo(min, max) => format!("({min}, {max}]"),
        }
    }
}

/// Checks values of one file; the first failure is returned.
pub(crate) struct Checker<'a> {
    file: &'a Path,
}

impl<'a> Checker<'a> {
    pub(crate) fn new(file: &'a Path) -> Self {
        Self { file }
    }

    fn check<T: PartialOrd + Display + Copy>(
        &self,
        key: &str,
        value: T,
        allowed: Interval<T>,
    ) -> Result<(), ConfigError> {
        if allowed.contains(value) {
            return Ok(());
        }
        Err(ConfigError::OutOfRange {
            file: self.file.to_path_buf(),
            key: key.to_owned(),
            value: value.to_string(),
            allowed: allowed.describe(),
        })
    }

    /// `min <= value <= max`.
    pub(crate) fn range<T: PartialOrd + Display + Copy>(
        &self,
        key: &str,
        value: T,
        min: T,
        max: T,
    ) -> Result<(), ConfigError> {
        self.check(key, value, Interval::Closed(min, max))
    }

    /// `min < value <= max`.
    pub(crate) fn above<T: PartialOrd + Display + Copy>(
        &self,
        key: &str,
        value: T,
        min: T,
        max: T,
    ) -> Result<(), ConfigError> {
        self.check(key, value, Interval::AboveUpTo(min, max))
    }

    /// Every element in `allowed`; the key names the element (`key[i]`).
    pub(crate) fn each<T: PartialOrd + Display + Copy>(
        &self,
        key: &str,
        values: &[T],
        allowed: Interval<T>,
    ) -> Result<(), ConfigError> {
        values
            .iter()
            .enumerate()
            .try_for_each(|(i, &v)| self.check(&format!("{key}[{i}]"), v, allowed))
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
            file: self.file.to_path_buf(),
            key: key.to_owned(),
            why: why(),
        })
    }
}
