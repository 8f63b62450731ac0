//! What every binary shares on its command line (`--config`, `--set`) and its log setup.

use std::path::PathBuf;

use crate::config::{Config, ConfigError};

/// `--config FILE` and repeated `--set key=value`, flattened into every binary's arguments.
#[derive(Debug, Clone, Default, clap::Args)]
pub struct ConfigArgs {
    /// Configuration file (TOML); the bundled config/default.toml when omitted.
    #[arg(long, value_name = "FILE", global = true)]
    pub config: Option<PathBuf>,
    /// Override one configuration key, e.g. `--set camera.width_px=320` (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE", global = true)]
    pub overrides: Vec<String>,
}

impl ConfigArgs {
    /// Loads and validates the configuration these arguments name.
    pub fn load(&self) -> Result<Config, ConfigError> {
        Config::load(self.config.as_deref(), &self.overrides)
    }

    /// The same arguments as a command line, to pass on to child processes.
    pub fn to_args(&self) -> Vec<String> {
        let mut args = Vec::new();
        if let Some(c) = &self.config {
            args.push("--config".to_string());
            args.push(c.display().to_string());
        }
        for o in &self.overrides {
            args.push("--set".to_string());
            args.push(o.clone());
        }
        args
    }
}

/// Sets up logging to stderr: `info` for our crates by default, overridable with `RUST_LOG`.
pub fn init_tracing() {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info,iceoryx2=warn"));
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_target(false)
        .try_init();
}

/// A refusal to start over something the user gave (a file the configuration names, a model that
/// does not fit it): `process_main` ends with exit code 2 for it, like for an invalid config.
#[derive(Debug)]
pub struct BadInput(pub String);

impl std::fmt::Display for BadInput {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for BadInput {}

/// The body of a pipeline process's `main`: loads the configuration (exit code 2 with one line
/// if it is invalid), sets up logging, runs `body`, and maps its failure to exit code 1 with the
/// error and its causes on one line (exit code 2 where the chain holds a [`BadInput`]).
pub fn process_main(
    name: &str,
    config_args: &ConfigArgs,
    body: impl FnOnce(Config) -> anyhow::Result<()>,
) -> std::process::ExitCode {
    init_tracing();
    let config = match config_args.load() {
        Ok(c) => c,
        Err(e) => {
            eprintln!("error: {e}");
            return std::process::ExitCode::from(2);
        }
    };
    match body(config) {
        Ok(()) => {
            tracing::info!("{name} stopping");
            std::process::ExitCode::SUCCESS
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            let bad_input = e.chain().any(|c| c.downcast_ref::<BadInput>().is_some());
            std::process::ExitCode::from(if bad_input { 2 } else { 1 })
        }
    }
}

/// Tells whoever launched this process that all its ports are open (the line `ready` on stdout).
pub fn announce_ready(name: &str, prefix: &str) {
    println!("ready");
    tracing::info!("{name} ready under prefix {prefix:?}");
}
