//! One planning task's run: the tree search of [`crate::search`] fed by the worker pools.
//!
//! A [`TaskRun`] owns the per-task state — the search tree, the sampler jobs in flight, the
//! registration jobs in flight, the random stream and the [`TaskCounters`] — and has one
//! handler per event: [`TaskRun::on_sampler_result`] (in `sampling.rs`),
//! [`TaskRun::on_registration_results`] (in `registration.rs`) and [`TaskRun::upkeep`] (in
//! `upkeep.rs`, over the pools' one [`WorkerPools::refresh`]). [`TaskRun::run`] is the small
//! loop that waits in a WaitSet with a deadline, calls the handlers and checks the budget; it
//! ends with a plan, a [`StopReason`], or a [`TaskError`].

mod counters;
mod pools;
mod registration;
mod sampling;
mod stop;
mod upkeep;

#[cfg(test)]
mod tests;

use std::collections::HashMap;
use std::time::{Duration, Instant};

use iceoryx2::node::Node;
use iceoryx2::prelude::*;
use iceoryx2::waitset::{WaitSet, WaitSetAttachmentError, WaitSetCreateError, WaitSetRunResult};
use nalgebra::{Isometry3, Point3};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use shared_types::clock::monotonic_ns;
use shared_types::config::PlannerConfig;
use shared_types::ipc::IpcError;
use shared_types::messages::{PlanRequest, SamplerKind, SkillKind};
use shared_types::symmetry::Symmetry;
use thiserror::Error;

pub use counters::{HopStats, PoolCounters, TaskCounters, Wake};
pub use pools::{ResultInboxes, WorkerPools};
pub use stop::{RejectionCount, StopReason, TreeSummary, WantedWorker};

use crate::search::{
    CheckPool, GoalTolerance, Pending, PlannedStep, SampleJob, Search, SearchError,
};
use crate::skills::MotionPlanner;
use sampling::SampleQueue;

/// Longest single wait inside a task, so deadlines and budgets are checked often.
pub const TASK_TICK: Duration = Duration::from_millis(20);

/// Why a task could not be served (its answer says so; the planner goes on).
#[derive(Debug, Error)]
pub enum TaskError {
    /// The camera's cloud for the task never came.
    #[error("no camera cloud for trace {trace_id:#x} within {timeout_s:.0} s")]
    NoCloud {
        /// The task's trace id.
        trace_id: u64,
        /// How long the planner waited (s).
        timeout_s: f64,
    },
    /// The process was asked to stop while the task waited for its cloud.
    #[error("interrupted")]
    Interrupted,
    /// The search cannot start on this skeleton and cloud.
    #[error(transparent)]
    Search(#[from] SearchError),
    /// Transport failure.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// The task's WaitSet could not be created.
    #[error("waitset: {0:?}")]
    WaitSetCreate(#[source] WaitSetCreateError),
    /// A result inbox could not be attached to the task's WaitSet.
    #[error("waitset: {0:?}")]
    WaitSetAttach(#[source] WaitSetAttachmentError),
    /// The simulator did not answer the execution request.
    #[error("simulator: {0}")]
    SimulatorSilent(#[source] IpcError),
    /// The simulator could not execute the plan.
    #[error("simulator: {reason}")]
    SimulatorFailed {
        /// The simulator's reason.
        reason: String,
    },
    /// The simulator's report has another number of contact samples than it says.
    #[error("simulator: contact sample count mismatch")]
    ContactCountMismatch,
}

/// What one task asks, from the `[planner]` config and the request's overrides.
#[derive(Debug, Clone, PartialEq)]
pub struct TaskSettings {
    /// The task's trace id (results of other tasks are ignored).
    pub trace_id: u64,
    /// Seed of the task's random stream (node choice, sampler seeds).
    pub seed: u64,
    /// Wall-clock budget.
    pub budget: Duration,
    /// Candidates evaluated at most.
    pub max_samples: u64,
    /// How long jobs may wait for a worker of their kind.
    pub worker_wait: Duration,
    /// Failed sampler jobs after which a node that never got a candidate is dropped.
    pub barren_after: u32,
    /// The sampler flavour asked for (any if `None`).
    pub flavour: Option<u32>,
    /// Candidates asked per sampler job.
    pub candidates_per_job: u32,
    /// The desired object transform.
    pub goal: Isometry3<f64>,
    /// The object's symmetry (world frame at the start): the goal is met modulo it.
    pub symmetry: Symmetry,
    /// The goal test's tolerances.
    pub tolerance: GoalTolerance,
}

impl TaskSettings {
    /// The settings of `request` under `config` (a request's zero budget or cap means the
    /// config's).
    pub fn new(config: &PlannerConfig, request: &PlanRequest) -> Self {
        TaskSettings {
            trace_id: request.header.trace_id,
            seed: request.seed,
            budget: Duration::from_secs_f64(if request.budget_s > 0.0 {
                request.budget_s
            } else {
                config.budget_s
            }),
            max_samples: if request.max_samples > 0 {
                request.max_samples
            } else {
                config.max_samples as u64
            },
            worker_wait: Duration::from_secs_f64(config.worker_wait_s),
            barren_after: config.barren_after_failed_jobs,
            flavour: (request.sampler_flavour != 0).then_some(request.sampler_flavour),
            candidates_per_job: config.candidates_per_job as u32,
            goal: request.goal_transform.to_isometry(),
            // A request is validated before it becomes a task.
            symmetry: request.symmetry().unwrap_or_else(|_| Symmetry::none()),
            tolerance: GoalTolerance {
                pos_m: config.goal_pos_tol_m,
                ori_rad: config.goal_ori_tol_deg.to_radians(),
            },
        }
    }
}

/// What a handler made of the results it was given.
#[derive(Debug)]
pub enum Handled {
    /// Nothing of this task's (a stale or duplicate answer, or none at all).
    Nothing,
    /// A result was checked; the search goes on.
    Read,
    /// A result completed a plan reaching the goal.
    Solved(Vec<PlannedStep>),
}

/// How a task run ended.
#[derive(Debug)]
pub enum TaskEnd {
    /// A plan reaching the goal, root first.
    Solved(Vec<PlannedStep>),
    /// No plan, and why.
    Stopped(StopReason),
}

/// What a task run hands back: how it ended and what it cost.
#[derive(Debug)]
pub struct TaskReport {
    /// The end, or the failure that cut the run short.
    pub end: Result<TaskEnd, TaskError>,
    /// Candidates evaluated.
    pub samples: u64,
    /// Nodes in the tree.
    pub nodes: usize,
    /// Its counters.
    pub counters: TaskCounters,
}

/// The ports a task run works through.
pub struct TaskPorts<'a, S: Service> {
    /// The planner's node.
    pub node: &'a Node<S>,
    /// The worker pools.
    pub pools: &'a mut WorkerPools<S>,
    /// The pools' result inboxes.
    pub results: &'a ResultInboxes<S>,
    /// The threads candidates are checked on (kept by the planner for all its tasks).
    pub checks: &'a CheckPool,
}

/// One planning task in progress.
pub struct TaskRun<'a, S: Service> {
    node: &'a Node<S>,
    pools: &'a mut WorkerPools<S>,
    results: &'a ResultInboxes<S>,
    checks: &'a CheckPool,
    settings: TaskSettings,
    started: Instant,
    search: Search<'a>,
    rng: ChaCha8Rng,
    queue: SampleQueue,
    register_jobs: HashMap<u64, (SampleJob, Pending)>,
    counters: TaskCounters,
    resent_before: u64,
    abandoned: Option<&'a mut dyn FnMut() -> Option<u64>>,
}

impl<'a, S: Service> TaskRun<'a, S>
where
    iceoryx2::port::listener::Listener<S>: SynchronousMultiplexing,
{
    /// A run of the search for `skeleton` from `cloud`, its budget counted from `started`.
    pub fn new(
        ports: TaskPorts<'a, S>,
        motion: &'a MotionPlanner,
        skeleton: &[SkillKind],
        cloud: Vec<Point3<f64>>,
        settings: TaskSettings,
        started: Instant,
    ) -> Result<Self, TaskError> {
        let search = Search::new(motion, skeleton, cloud, settings.goal, settings.tolerance)?
            .with_symmetry(settings.symmetry.clone())
            .with_barren_after(settings.barren_after);
        Ok(TaskRun {
            resent_before: ports.pools.resent(),
            node: ports.node,
            pools: ports.pools,
            results: ports.results,
            checks: ports.checks,
            rng: ChaCha8Rng::seed_from_u64(settings.seed),
            queue: SampleQueue::new(&settings),
            settings,
            started,
            search,
            register_jobs: HashMap::new(),
            counters: TaskCounters::default(),
            abandoned: None,
        })
    }

    /// Stops the run with [`StopReason::Abandoned`] once `check` names a scene that replaced
    /// the task's (asked on every round of the loop).
    pub fn abandoned_when(mut self, check: &'a mut dyn FnMut() -> Option<u64>) -> Self {
        self.abandoned = Some(check);
        self
    }

    /// Runs the task to its end; every job still in flight is then dropped.
    pub fn run(mut self) -> TaskReport {
        let end = self.drive();
        self.counters.resent_jobs = self.pools.resent() - self.resent_before;
        self.pools.cancel_all();
        TaskReport {
            end,
            samples: self.search.samples(),
            nodes: self.search.nodes(),
            counters: self.counters,
        }
    }

    /// The task loop: check the limits, keep the samplers busy, wait, handle what came.
    fn drive(&mut self) -> Result<TaskEnd, TaskError> {
        let results = self.results;
        let waitset = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::HandleTerminationRequests)
            .create::<S>()
            .map_err(TaskError::WaitSetCreate)?;
        let _candidates = waitset
            .attach_notification(&results.candidates.listener)
            .map_err(TaskError::WaitSetAttach)?;
        let _registered = waitset
            .attach_notification(&results.registered.listener)
            .map_err(TaskError::WaitSetAttach)?;
        let mut unread = false;
        loop {
            if let Some(stop) = self.limit_reached() {
                return Ok(TaskEnd::Stopped(stop));
            }
            self.top_up();
            if let Some(stop) = self.nothing_left() {
                return Ok(TaskEnd::Stopped(stop));
            }
            // Wait unless the last round left results unread (their wake-ups were consumed).
            let Some(wake) = self.wait(&waitset, unread) else {
                return Ok(TaskEnd::Stopped(StopReason::Interrupted));
            };
            // One sampler result a round, so registrations, pool upkeep and the budget are
            // seen to between batches however fast the samplers answer.
            unread = match self.read_sampler_result(wake)? {
                Handled::Solved(steps) => return Ok(TaskEnd::Solved(steps)),
                Handled::Read => true,
                Handled::Nothing => false,
            };
            if let Some(steps) = self.read_registration_results(wake)? {
                return Ok(TaskEnd::Solved(steps));
            }
            if let Some(stop) = self.upkeep()? {
                return Ok(TaskEnd::Stopped(stop));
            }
        }
    }

    /// Waits for a result (at most [`TASK_TICK`] and the budget left) unless `unread`; `None`
    /// when the process is asked to stop.
    fn wait(&self, waitset: &WaitSet<S>, unread: bool) -> Option<Wake> {
        let remaining = self.settings.budget.saturating_sub(self.started.elapsed());
        let began_ns = monotonic_ns();
        let woke = (!unread).then(|| {
            waitset.wait_and_process_once_with_timeout(
                |_| CallbackProgression::Continue,
                remaining.min(TASK_TICK),
            )
        });
        let woke_ns = monotonic_ns();
        if matches!(
            woke,
            Some(Ok(
                WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt
            ))
        ) || shared_types::stop::requested()
        {
            shared_types::stop::note();
            return None;
        }
        let _ = self.results.candidates.listener.try_wait(|_| {});
        let _ = self.results.registered.listener.try_wait(|_| {});
        Some(Wake { began_ns, woke_ns })
    }

    /// Whether the budget is spent.
    fn budget_spent(&self) -> bool {
        self.started.elapsed() >= self.settings.budget
    }

    /// The budget or the sample cap, if either is reached.
    fn limit_reached(&self) -> Option<StopReason> {
        if self.budget_spent() {
            return Some(StopReason::BudgetSpent {
                budget_s: self.settings.budget.as_secs_f64(),
                tree: TreeSummary::of(&self.search),
            });
        }
        let max_samples = self.settings.max_samples;
        (self.search.samples() >= max_samples).then(|| StopReason::SampleCap {
            max_samples,
            tree: TreeSummary::of(&self.search),
        })
    }

    /// Whether every node is barren and no job is left in flight.
    fn nothing_left(&self) -> Option<StopReason> {
        let idle =
            self.pools.samplers.outstanding() == 0 && self.pools.registrations.outstanding() == 0;
        (self.search.exhausted() && idle).then(|| StopReason::NoNodeLeft {
            barren: self.search.barren(),
            barren_after: self.settings.barren_after,
            tree: TreeSummary::of(&self.search),
        })
    }

    /// The sampler flavour the task wants, as a stop reason names it.
    fn wanted_sampler(&self) -> WantedWorker {
        WantedWorker::Sampler(self.settings.flavour.and_then(SamplerKind::from_code))
    }
}
