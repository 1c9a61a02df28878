//! Reading and checking YAML config files: the helpers every config type uses.

use std::path::Path;

use serde::de::DeserializeOwned;

use crate::error::{Error, Result};

/// `v` must be finite and > 0; else a config error naming `field`.
pub(crate) fn positive(src: &str, field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(Error::config(
            src,
            field,
            format!("must be a finite number > 0, got {v}"),
        ))
    }
}

/// `v` must be finite and >= 0; else a config error naming `field`.
pub(crate) fn non_negative(src: &str, field: &str, v: f64) -> Result<()> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(Error::config(
            src,
            field,
            format!("must be a finite number >= 0, got {v}"),
        ))
    }
}

/// Parse YAML (JSON is YAML too) into `T`, naming the failing field's dotted path.
pub fn parse_yaml<T: DeserializeOwned>(text: &str, source_name: &str) -> Result<T> {
    let de = serde_yaml::Deserializer::from_str(text);
    serde_path_to_error::deserialize(de).map_err(|e| {
        let path = e.path().to_string();
        Error::config(source_name, path, e.into_inner().to_string())
    })
}

/// `v` must be finite and in `(lo, hi]`; else a config error naming `field`.
pub(crate) fn in_range(src: &str, field: &str, v: f64, lo: f64, hi: f64) -> Result<()> {
    if v.is_finite() && v > lo && v <= hi {
        Ok(())
    } else {
        Err(Error::config(
            src,
            field,
            format!("must be in ({lo}, {hi}], got {v}"),
        ))
    }
}

/// `v` must be finite and in `[lo, hi]`; else a config error naming `field`, the range and
/// `why` (the unit and what it is for).
pub(crate) fn in_closed_range(
    src: &str,
    field: &str,
    v: f64,
    lo: f64,
    hi: f64,
    why: &str,
) -> Result<()> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(())
    } else {
        Err(Error::config(
            src,
            field,
            format!("must be in [{lo}, {hi}] ({why}), got {v}"),
        ))
    }
}

/// A text file's contents; an I/O error names the path.
pub(crate) fn read_file(path: &Path) -> Result<String> {
    std::fs::read_to_string(path).map_err(|e| Error::Io {
        path: path.display().to_string(),
        message: e.to_string(),
    })
}
