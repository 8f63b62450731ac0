//! The range checks every section's validation uses; each error names the key.

use super::ConfigError;

pub(super) fn range<T: PartialOrd + std::fmt::Display + Copy>(
    key: &str,
    v: T,
    lo: T,
    hi: T,
) -> Result<(), ConfigError> {
    if v >= lo && v <= hi {
        Ok(())
    } else {
        Err(ConfigError::Range {
            key: key.to_string(),
            value: v.to_string(),
            allowed: format!("allowed [{lo}, {hi}]"),
        })
    }
}

pub(super) fn positive(key: &str, v: f64, hi: f64) -> Result<(), ConfigError> {
    if v.is_finite() && v > 0.0 && v <= hi {
        Ok(())
    } else {
        Err(ConfigError::Range {
            key: key.to_string(),
            value: v.to_string(),
            allowed: format!("allowed (0, {hi}]"),
        })
    }
}

pub(super) fn finite(key: &str, vs: &[f64]) -> Result<(), ConfigError> {
    match vs.iter().find(|v| !v.is_finite()) {
        None => Ok(()),
        Some(v) => Err(ConfigError::Range {
            key: key.to_string(),
            value: v.to_string(),
            allowed: "finite".into(),
        }),
    }
}
