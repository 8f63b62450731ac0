//! `rpo experiment`: the paper's experiments on this system (`docs/architecture.md` §12) —
//! single-step grasp ablations (Fig. 4), multi-step planning against the baselines (Table I)
//! and grasps of cylinders (Fig. 5). Each writes JSON, a markdown table and PNG charts into its
//! output folder, shows progress, keeps every finished trial and continues with `--resume`.

pub mod arms;
pub mod multi_step;
pub mod single_step;

use anyhow::Result;
use shared_types::cli::ConfigArgs;
use shared_types::config::Config;

/// The experiments.
#[derive(Debug, clap::Subcommand)]
pub enum ExperimentCommand {
    /// Fig. 4: one skill (grasp by default) on test-split cuboids, every sampler and model
    /// variant on the same start states: planning success within 15 samples, mask placement,
    /// execution success and the executed errors.
    SingleStep(single_step::SingleStepArgs),
    /// Table I: learned vs uniform vs heuristic on a problem file (PG, GP, PGP) through the real
    /// processes (`rpo eval` per sampler), at several budgets and a sample cap, with
    /// success-vs-time and success-vs-samples charts.
    MultiStep(multi_step::MultiStepArgs),
    /// Fig. 5: the single-step grasp experiment on upright cylinders of several radii and
    /// heights (never trained on).
    Cylinders(single_step::CylinderArgs),
}

/// Runs an experiment.
pub fn run(command: &ExperimentCommand, config_args: &ConfigArgs, config: &Config) -> Result<()> {
    match command {
        ExperimentCommand::SingleStep(a) => single_step::single_step(a, config).map(drop),
        ExperimentCommand::MultiStep(a) => multi_step::run(a, config_args, config),
        ExperimentCommand::Cylinders(a) => single_step::cylinders(a, config).map(drop),
    }
}
