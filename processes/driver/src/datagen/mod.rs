//! Data generation by rejection sampling with privileged object knowledge (DESIGN §7).
//! (Under construction.)

/// Arguments of `rpo datagen`.
#[derive(Debug, Clone, clap::Args)]
pub struct DatagenArgs {}

/// Runs `rpo datagen`.
pub fn run(_args: &DatagenArgs, _config: &shared_types::config::Config) -> anyhow::Result<()> {
    anyhow::bail!("rpo datagen is not built yet")
}
