//! The configuration of the pipeline: one type, loaded from the bundled `config/default.toml` (or
//! a user file), overridden key by key with `--set key=value`, and validated with errors that name
//! the key and its allowed range.
//!
//! Raw TOML → [`Config`] (serde, `deny_unknown_fields`) → [`Config::validate`]; processes only
//! ever see a validated `Config`.

mod check;
mod sections;
mod skills;
mod units;

use std::path::Path;

use thiserror::Error;

pub use sections::*;
pub use skills::*;
pub use units::Degrees;

/// The bundled default configuration.
pub const DEFAULT_TOML: &str = include_str!("../../../config/default.toml");

/// The bundled robot description (YuMi-like dual arm with flat palms).
pub const DEFAULT_URDF: &str = include_str!("../../../config/robot/yumi_palms.urdf");

/// Why a configuration was rejected.
#[derive(Debug, Error)]
pub enum ConfigError {
    /// The file could not be read.
    #[error("cannot read config {path}: {source}")]
    Read {
        /// The file.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// The TOML is malformed, has an unknown key or a value of the wrong type.
    #[error("invalid config{origin}: {message}")]
    Parse {
        /// Where it came from (file name), if known.
        origin: String,
        /// toml's one-line message.
        message: String,
    },
    /// A `--set` override is malformed or names an unknown key.
    #[error("invalid --set {arg:?}: {reason}")]
    Override {
        /// The override as given.
        arg: String,
        /// What is wrong.
        reason: String,
    },
    /// A value is outside its allowed range.
    #[error("config key {key} = {value} is out of range: {allowed}")]
    Range {
        /// Dotted key.
        key: String,
        /// The value found.
        value: String,
        /// The allowed range.
        allowed: String,
    },
}

impl Config {
    /// Loads the bundled defaults (or `path`), applies the `key=value` overrides, validates.
    pub fn load(path: Option<&Path>, overrides: &[String]) -> Result<Config, ConfigError> {
        match path {
            Some(p) => {
                let text = std::fs::read_to_string(p).map_err(|source| ConfigError::Read {
                    path: p.display().to_string(),
                    source,
                })?;
                Config::parse(&text, &p.display().to_string(), overrides)
            }
            None => Config::parse(DEFAULT_TOML, "", overrides),
        }
    }

    /// Parses configuration text (`origin`, a file name or empty, names it in errors), applies
    /// the `key=value` overrides, validates.
    pub fn parse(text: &str, origin: &str, overrides: &[String]) -> Result<Config, ConfigError> {
        let origin = if origin.is_empty() {
            String::new()
        } else {
            format!(" {origin}")
        };
        let mut table: toml::Table = toml::from_str(text).map_err(|e| ConfigError::Parse {
            origin: origin.clone(),
            message: one_line(&e.to_string()),
        })?;
        for arg in overrides {
            apply_override(&mut table, arg)?;
        }
        let config: Config =
            toml::Value::Table(table)
                .try_into()
                .map_err(|e: toml::de::Error| ConfigError::Parse {
                    origin,
                    message: one_line(&e.to_string()),
                })?;
        config.validate()?;
        Ok(config)
    }

    /// The bundled defaults, validated.
    pub fn default_config() -> Config {
        // The bundled file is validated by a unit test, so this cannot fail at run time.
        Config::load(None, &[])
            .unwrap_or_else(|e| panic!("bundled config/default.toml is invalid: {e}"))
    }

    /// The robot URDF text: the file named by `robot.urdf_path`, or the bundled one.
    pub fn robot_urdf(&self) -> Result<String, ConfigError> {
        if self.robot.urdf_path.is_empty() {
            Ok(DEFAULT_URDF.to_string())
        } else {
            std::fs::read_to_string(&self.robot.urdf_path).map_err(|source| ConfigError::Read {
                path: self.robot.urdf_path.clone(),
                source,
            })
        }
    }
}

fn one_line(s: &str) -> String {
    s.split_whitespace().collect::<Vec<_>>().join(" ")
}

fn apply_override(table: &mut toml::Table, arg: &str) -> Result<(), ConfigError> {
    let bad = |reason: &str| ConfigError::Override {
        arg: arg.to_string(),
        reason: reason.to_string(),
    };
    let (key, raw) = arg
        .split_once('=')
        .ok_or_else(|| bad("expected key=value"))?;
    let key = key.trim();
    let raw = raw.trim();
    let value = match toml::from_str::<toml::Table>(&format!("v = {raw}")) {
        Ok(mut t) => t.remove("v").ok_or_else(|| bad("empty value"))?,
        Err(_) => toml::Value::String(raw.to_string()),
    };
    let parts: Vec<&str> = key.split('.').collect();
    if parts.iter().any(|p| p.is_empty()) {
        return Err(bad("empty key segment"));
    }
    let mut node = table;
    for part in &parts[..parts.len() - 1] {
        node = match node.get_mut(*part) {
            Some(toml::Value::Table(t)) => t,
            _ => return Err(bad(&format!("unknown section {part:?}"))),
        };
    }
    let last = parts[parts.len() - 1];
    if !node.contains_key(last) {
        return Err(bad(&format!("unknown key {key:?}")));
    }
    node.insert(last.to_string(), value);
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bundled_defaults_are_valid() {
        let c = Config::load(None, &[]).unwrap();
        assert_eq!(c.camera.views.len(), 4);
        assert_eq!(c.camera.downsample_points, 100);
        assert!(!c.robot_urdf().unwrap().is_empty());
    }

    #[test]
    fn overrides_apply_and_unknown_keys_are_rejected() {
        let c = Config::load(
            None,
            &[
                "camera.width_px=320".into(),
                "ipc.service_prefix=abc".into(),
            ],
        )
        .unwrap();
        assert_eq!(c.camera.width_px, 320);
        assert_eq!(c.ipc.service_prefix, "abc");
        let e = Config::load(None, &["camera.widht_px=320".into()]).unwrap_err();
        assert!(e.to_string().contains("widht_px"), "{e}");
        let e = Config::load(None, &["nosuch.key=1".into()]).unwrap_err();
        assert!(matches!(e, ConfigError::Override { .. }));
        assert!(Config::load(None, &["camera.width_px".into()]).is_err());
    }

    #[test]
    fn out_of_range_names_the_key_and_range() {
        let e = Config::load(None, &["physics.dt_s=-1.0".into()]).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.contains("physics.dt_s") && msg.contains("allowed"),
            "{msg}"
        );
        let e = Config::load(None, &["camera.width_px=\"wide\"".into()]).unwrap_err();
        assert!(matches!(e, ConfigError::Parse { .. }), "{e}");
        let e = Config::load(None, &["object.min_edge_m=0.5".into()]).unwrap_err();
        assert!(e.to_string().contains("object.min_edge_m"), "{e}");
    }

    #[test]
    fn malformed_file_and_unknown_key_in_file() {
        let dir = std::env::temp_dir().join(format!("rpo_cfg_{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let bad = dir.join("bad.toml");
        std::fs::write(&bad, "[ipc\nservice_prefix = 1").unwrap();
        assert!(matches!(
            Config::load(Some(&bad), &[]).unwrap_err(),
            ConfigError::Parse { .. }
        ));
        let unknown = dir.join("unknown.toml");
        std::fs::write(
            &unknown,
            DEFAULT_TOML.replace("[table]", "[table]\ncolour = \"red\""),
        )
        .unwrap();
        let e = Config::load(Some(&unknown), &[]).unwrap_err();
        assert!(e.to_string().contains("colour"), "{e}");
        assert!(matches!(
            Config::load(Some(&dir.join("missing.toml")), &[]),
            Err(ConfigError::Read { .. })
        ));
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// Values that parsed but made processes misbehave are refused: a 1 ns physics step ran
    /// 1e9 steps and ignored SIGTERM, a 1 ns job deadline re-sent every job, `//` became the
    /// empty prefix.
    #[test]
    fn values_without_sane_bounds_are_refused() {
        let long = format!("ipc.service_prefix={}", "a".repeat(MAX_PREFIX_LEN + 1));
        for (set, key) in [
            ("physics.dt_s=1e-9", "physics.dt_s"),
            ("planner.job_deadline_s=1e-9", "planner.job_deadline_s"),
            ("planner.worker_timeout_s=1e-9", "planner.worker_timeout_s"),
            ("planner.job_attempts=0", "planner.job_attempts"),
            ("planner.job_attempts=100", "planner.job_attempts"),
            ("ipc.service_prefix=\"//\"", "ipc.service_prefix"),
            ("ipc.service_prefix=\"a//b\"", "ipc.service_prefix"),
            ("ipc.service_prefix=\"a/\"", "ipc.service_prefix"),
            (long.as_str(), "ipc.service_prefix"),
        ] {
            let e = Config::load(None, &[set.to_string()])
                .unwrap_err()
                .to_string();
            assert!(e.contains(key), "{set}: {e}");
        }
        let ok = Config::load(None, &["ipc.service_prefix=\"lab/run-1\"".into()]).unwrap();
        assert_eq!(ok.ipc.service_prefix, "lab/run-1");
        assert_eq!(
            ok.planner.job_attempts, 2,
            "the default of planner.job_attempts"
        );
    }
}
