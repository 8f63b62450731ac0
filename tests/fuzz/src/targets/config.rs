//! The config loader and the `--set` parser: mutated `config/default.toml` text, and the bundled
//! text with `key=value` overrides of real keys set to edge numbers, other types, or garbage. It
//! never panics; a config it accepts validates, and reads back equal from its own TOML.

use arbitrary::{Result as GenResult, Unstructured};
use shared_types::config::{Config, DEFAULT_TOML};

use super::{CaseError, FuzzTarget, TargetSpec, ensure};
use crate::mutate::{mutate_text, number_text};

pub(super) const SPEC: TargetSpec = TargetSpec {
    name: "config",
    about: "Config::parse on mutated default.toml and --set overrides of every key",
    build: || Box::new(ConfigTarget::new()),
    test_cases: 3000,
};

struct ConfigTarget {
    /// Every dotted leaf key of the bundled config.
    keys: Vec<String>,
}

impl ConfigTarget {
    fn new() -> Self {
        let mut keys = Vec::new();
        if let Ok(table) = DEFAULT_TOML.parse::<toml::Table>() {
            leaf_keys(&table, "", &mut keys);
        }
        ConfigTarget { keys }
    }

    fn value(&self, u: &mut Unstructured<'_>) -> GenResult<String> {
        Ok(match u.int_in_range(0..=7u8)? {
            0..=2 => number_text(u)?,
            3 => u
                .choose(&[
                    "true",
                    "\"\"",
                    "\"x\"",
                    "[]",
                    "[1, 2]",
                    "[[1]]",
                    "{a = 1}",
                    "\"//\"",
                    "\"a/b\"",
                    "1979-05-27",
                    "'''x'''",
                    "[0.1, \"a\"]",
                    "-",
                    "=",
                    "",
                ])?
                .to_string(),
            4 => u.arbitrary::<String>()?,
            5 => format!(
                "[{}, {}, {}]",
                number_text(u)?,
                number_text(u)?,
                number_text(u)?
            ),
            6 => format!("\"{}\"", u.arbitrary::<String>()?.replace('"', "")),
            _ => format!("[{}, {}]", number_text(u)?, number_text(u)?),
        })
    }

    fn key(&self, u: &mut Unstructured<'_>) -> GenResult<String> {
        let key = u.choose(&self.keys)?.clone();
        Ok(match u.int_in_range(0..=9u8)? {
            0 => mutate_text(u, &key)?,
            1 => format!("{key}.x"),
            2 => key
                .rsplit_once('.')
                .map_or(key.clone(), |(s, _)| s.to_string()),
            _ => key,
        })
    }
}

fn leaf_keys(table: &toml::Table, prefix: &str, out: &mut Vec<String>) {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            toml::Value::Table(t) => leaf_keys(t, &key, out),
            _ => out.push(key),
        }
    }
}

impl FuzzTarget for ConfigTarget {
    fn case(&mut self, u: &mut Unstructured<'_>) -> Result<(), CaseError> {
        let (text, overrides) = if u.ratio(1, 3)? {
            (mutate_text(u, DEFAULT_TOML)?, Vec::new())
        } else {
            let n = u.int_in_range(1..=4u8)?;
            let mut sets = Vec::new();
            for _ in 0..n {
                sets.push(if u.ratio(1, 16)? {
                    u.arbitrary::<String>()?
                } else {
                    format!("{}={}", self.key(u)?, self.value(u)?)
                });
            }
            (DEFAULT_TOML.to_string(), sets)
        };
        let Ok(config) = Config::parse(&text, "fuzz.toml", &overrides) else {
            return Ok(());
        };
        ensure(config.validate().is_ok(), || {
            format!("parse accepted a config that does not validate ({overrides:?})")
        })?;
        let back = toml::to_string(&config)
            .map_err(|e| e.to_string())
            .and_then(|t| Config::parse(&t, "round trip", &[]).map_err(|e| e.to_string()));
        ensure(back.as_ref().is_ok_and(|b| *b == config), || {
            format!("accepted config does not read back from its TOML: {back:?} ({overrides:?})")
        })
    }
}
