//! `rpo soak`: many small planning requests against a process set that is already running
//! (`scripts/launch.sh --detach`), to find leaks and slow failures that one eval does not show.
//!
//! The scene is reset to one of a few single-pull problems every `--reset-every` requests (a
//! fresh cloud through the camera); every request plans that problem again with a small budget
//! and another seed, and every `--execute-every`-th plan is also executed in the simulator. A
//! progress line is printed at each tenth of the run (`soak: 10% ...`), which
//! `scripts/soak.sh` watches to sample the processes' memory.

use std::io::Write as _;
use std::time::{Duration, Instant};

use anyhow::{Result, bail};
use iceoryx2::prelude::ipc;
use shared_types::config::Config;
use shared_types::ipc::{IpcError, create_node};
use shared_types::messages::{PlanBudget, PlanRequest, PlanResultHeader, SamplerKind, Status};
use shared_types::services::ServiceNames;

use crate::input;
use process_set::launch::running;
use process_set::plan_client::PlanClient;
use process_set::world_client::WorldClient;
use world::problems::{self, Entry, GenerateSettings, ValidProblem};

/// Most requests one soak sends.
pub const MAX_REQUESTS: u64 = 10_000_000;

/// Arguments of `rpo soak`.
#[derive(Debug, Clone, clap::Args)]
pub struct SoakArgs {
    /// Planning requests to send.
    #[arg(long, default_value_t = 2000)]
    pub requests: u64,
    /// Planning budget of each request (s).
    #[arg(long, default_value_t = 0.5)]
    pub budget_s: f64,
    /// Reset the scene (a new cloud) every this many requests.
    #[arg(long, default_value_t = 10)]
    pub reset_every: u64,
    /// Execute every this many requests' plans in the simulator (0: never).
    #[arg(long, default_value_t = 20)]
    pub execute_every: u64,
    /// Sampler kind the requests ask for.
    #[arg(long, value_enum, default_value_t = SamplerKind::Uniform)]
    pub sampler: SamplerKind,
    /// Seed of the problems and the searches.
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
}

/// What the requests got back.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct SoakCounts {
    /// Requests sent.
    pub sent: u64,
    /// Answered with a plan.
    pub planned: u64,
    /// Answered without one (budget spent, infeasible).
    pub unplanned: u64,
    /// Plans executed in the simulator.
    pub executed: u64,
    /// Not answered in time, or refused (the set misbehaved).
    pub failed: u64,
    /// Scene resets that failed.
    pub failed_resets: u64,
}

/// Consecutive failures after which the set is taken for down and the soak stops.
const GIVE_UP_AFTER: u64 = 10;

impl SoakArgs {
    /// Checks the numbers (exit 2 with one line on a bad one).
    pub fn check(&self) -> Result<()> {
        if !(1..=MAX_REQUESTS).contains(&self.requests) {
            bail!(input(format!(
                "--requests {}: allowed 1..={MAX_REQUESTS}",
                self.requests
            )));
        }
        if !(self.budget_s.is_finite() && self.budget_s > 0.0 && self.budget_s <= 3600.0) {
            bail!(input(format!(
                "--budget-s {}: allowed (0, 3600]",
                self.budget_s
            )));
        }
        if self.reset_every == 0 {
            bail!(input("--reset-every 0: allowed 1 or more"));
        }
        Ok(())
    }
}

/// The soak's problems: single right-arm pulls on a few test cuboids.
fn soak_problems(seed: u64, config: &Config) -> Result<Vec<ValidProblem>> {
    let settings = GenerateSettings {
        skeleton: vec!["pull_right".into()],
        objects: 4,
        per_object: 2,
        seed,
    };
    let made = problems::generate(&settings, config)?;
    let text = serde_json::json!({ "problems": made }).to_string();
    let valid: Vec<ValidProblem> = problems::load(&text, config)?
        .into_iter()
        .filter_map(|e| match e {
            Entry::Valid(v) => Some(*v),
            Entry::Invalid { .. } => None,
        })
        .collect();
    if valid.is_empty() {
        bail!("no valid soak problem could be made");
    }
    Ok(valid)
}

/// An error unless the core processes run under `names`' prefix.
fn require_running_set(names: &ServiceNames) -> Result<()> {
    let core = ["simulator", "camera", "planner"];
    let missing: Vec<&str> = core
        .iter()
        .zip(running(names, &core))
        .filter_map(|(p, up)| (!up).then_some(*p))
        .collect();
    if !missing.is_empty() {
        bail!(
            "no running set under prefix {:?} ({} not running): start one with scripts/launch.sh --detach",
            names.prefix(),
            missing.join(", ")
        );
    }
    Ok(())
}

/// Prints the progress lines due after request `i` of `total` (one per tenth).
fn print_tenths(i: u64, total: u64, next_tenth: &mut u64, start: Instant) {
    while *next_tenth <= 10 && (i + 1) * 10 >= *next_tenth * total {
        println!(
            "soak: {}% ({} of {total} requests, {:.1} s)",
            *next_tenth * 10,
            i + 1,
            start.elapsed().as_secs_f64()
        );
        let _ = std::io::stdout().flush();
        *next_tenth += 1;
    }
}

impl SoakCounts {
    /// Counts the planner's answer to request `i`; whether it was an answer at all.
    fn count(&mut self, i: u64, answer: Result<PlanResultHeader, IpcError>) -> bool {
        match answer {
            Ok(result) if result.status == Status::Ok as u32 => {
                if result.planned() {
                    self.planned += 1;
                } else {
                    self.unplanned += 1;
                }
                self.executed += u64::from(result.executed());
                true
            }
            Ok(result) => {
                self.failed += 1;
                tracing::warn!(
                    "soak request {i}: planner status {} ({})",
                    result.status,
                    result.reason.as_str()
                );
                false
            }
            Err(e) => {
                self.failed += 1;
                tracing::warn!("soak request {i}: no answer: {e}");
                false
            }
        }
    }
}

/// Runs `rpo soak`.
pub fn run(args: &SoakArgs, config: &Config) -> Result<()> {
    args.check()?;
    let names = ServiceNames::new(&config.ipc.service_prefix);
    require_running_set(&names)?;
    let problems = soak_problems(args.seed, config)?;
    let node =
        create_node::<ipc::Service>(&names.node_name(&format!("rpo-soak-{}", std::process::id())))?;
    let mut world = WorldClient::open(&node, &names, config)?;
    let mut planner = PlanClient::open(&node, &names, config)?;
    let start = Instant::now();
    let mut counts = SoakCounts::default();
    let mut captured = None;
    let mut in_a_row = 0u64;
    let mut next_tenth = 1u64;
    for i in 0..args.requests {
        let problem = &problems[((i / args.reset_every) as usize) % problems.len()];
        let p = &problem.problem;
        if i % args.reset_every == 0 || captured.is_none() {
            captured = match world.reset_and_capture(&p.object, &p.start, config.physics.settle_s) {
                Ok(c) => Some(c),
                Err(e) => {
                    counts.failed_resets += 1;
                    in_a_row += 1;
                    tracing::warn!("soak request {i}: scene reset failed: {e}");
                    if in_a_row >= GIVE_UP_AFTER {
                        bail!(
                            "{in_a_row} requests in a row failed (last: scene reset: {e}); is the set still running?"
                        );
                    }
                    continue;
                }
            };
        }
        let Some(c) = &captured else { continue };
        let execute = args.execute_every > 0 && i % args.execute_every == 0;
        let budget = PlanBudget {
            budget_s: args.budget_s,
            ..Default::default()
        };
        let request = PlanRequest::for_problem(
            c.trace_id,
            &c.settled,
            &p.goal.to_isometry(),
            &problem.skills,
            Some(args.sampler),
            budget,
            args.seed.wrapping_add(i),
        )
        .with_execution(execute);
        let timeout = Duration::from_secs_f64(args.budget_s)
            + config.request_timeout() * 2
            + if execute {
                Duration::from_secs(30 * problem.skills.len() as u64)
            } else {
                Duration::ZERO
            };
        counts.sent += 1;
        let answer = planner.plan(request, timeout).map(|(result, _)| result);
        in_a_row = if counts.count(i, answer) {
            0
        } else {
            in_a_row + 1
        };
        if in_a_row >= GIVE_UP_AFTER {
            bail!("{in_a_row} requests in a row got no plan answer; is the set still running?");
        }
        print_tenths(i, args.requests, &mut next_tenth, start);
    }
    let s = start.elapsed().as_secs_f64();
    println!(
        "soak: {} requests in {s:.1} s ({:.1}/s): {} planned, {} without a plan, {} executed, {} failed, {} failed resets",
        counts.sent,
        counts.sent as f64 / s.max(1e-9),
        counts.planned,
        counts.unplanned,
        counts.executed,
        counts.failed,
        counts.failed_resets
    );
    if counts.failed + counts.failed_resets > 0 {
        bail!(
            "{} of {} requests failed",
            counts.failed + counts.failed_resets,
            counts.sent
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn args() -> SoakArgs {
        SoakArgs {
            requests: 10,
            budget_s: 0.5,
            reset_every: 10,
            execute_every: 0,
            sampler: SamplerKind::Uniform,
            seed: 0,
        }
    }

    #[test]
    fn bad_numbers_are_input_errors_naming_the_flag() {
        for (bad, flag) in [
            (
                SoakArgs {
                    requests: 0,
                    ..args()
                },
                "--requests",
            ),
            (
                SoakArgs {
                    budget_s: f64::NAN,
                    ..args()
                },
                "--budget-s",
            ),
            (
                SoakArgs {
                    budget_s: -1.0,
                    ..args()
                },
                "--budget-s",
            ),
            (
                SoakArgs {
                    reset_every: 0,
                    ..args()
                },
                "--reset-every",
            ),
        ] {
            let e = bad.check().unwrap_err();
            assert!(crate::is_input(&e), "{e}");
            assert!(e.to_string().contains(flag), "{e}");
        }
        assert!(args().check().is_ok());
    }

    #[test]
    fn the_soak_problems_are_valid_single_pulls() {
        let problems = soak_problems(0, &Config::default_config()).unwrap();
        assert!(problems.len() >= 4);
        assert!(problems.iter().all(|p| p.skeleton_name == "p"));
    }
}
