//! The sampler side of a task run: keeping the sampler workers busy with jobs for the search's
//! next nodes, and checking the candidates they send back.

use std::collections::HashMap;

use iceoryx2::identifiers::UniqueNodeId;
use iceoryx2::prelude::*;
use rand::Rng;
use shared_types::messages::{
    Candidate, CandidatesHeader, MsgHeader, Point3f, SampleRequestHeader, Status, WorkerKind,
};

use super::{Handled, TaskError, TaskRun, TaskSettings, Wake};
use crate::search::{Evaluation, PlannedStep, SampleJob};
use crate::skills::SkillCandidate;

/// Sampler jobs kept in flight per worker.
const JOBS_PER_WORKER: usize = 2;

/// The sampler jobs of one task in flight, by sequence number, and what every new one asks.
pub(super) struct SampleQueue {
    pub(super) jobs: HashMap<u64, SampleJob>,
    trace: u64,
    n_candidates: u32,
    flavour: Option<u32>,
}

impl SampleQueue {
    pub(super) fn new(settings: &TaskSettings) -> Self {
        SampleQueue {
            jobs: HashMap::new(),
            trace: settings.trace_id,
            n_candidates: settings.candidates_per_job,
            flavour: settings.flavour,
        }
    }
}

impl<S: Service> TaskRun<'_, S>
where
    iceoryx2::port::listener::Listener<S>: SynchronousMultiplexing,
{
    /// Sends jobs for the search's next nodes until every live sampler worker of the wanted
    /// flavour has [`JOBS_PER_WORKER`] in hand (one worker's worth while none is known yet),
    /// so a result is waiting whenever the planner has checked the last one.
    pub(super) fn top_up(&mut self) {
        let flavour = self.queue.flavour;
        let workers = self
            .pools
            .registry
            .alive(WorkerKind::Sampler)
            .filter(|w| flavour.is_none_or(|f| f == w.flavour))
            .count();
        while self.pools.samplers.outstanding() < JOBS_PER_WORKER * workers.max(1) {
            let Some(job) = self.search.next_job(&mut self.rng) else {
                return;
            };
            let mut header = SampleRequestHeader {
                header: MsgHeader::new(self.queue.trace, 0),
                target_worker: 0,
                skill: job.skill as u32,
                n_candidates: self.queue.n_candidates,
                n_points: job.cloud.len() as u32,
                seed: self.rng.random(),
                ..Default::default()
            };
            header.set_transform_to_go(job.transform_to_go.as_ref());
            let payload = job.cloud.iter().map(Point3f::from).collect();
            let seq = self.pools.samplers.submit(
                self.node,
                &self.pools.registry,
                header,
                payload,
                flavour,
            );
            self.queue.jobs.insert(seq, job);
        }
    }

    /// Reads sampler results until one of this task's is handled.
    pub(super) fn read_sampler_result(&mut self, wake: Wake) -> Result<Handled, TaskError> {
        let results = self.results;
        while let Some(sample) = results.candidates.try_receive()? {
            let header = *sample.user_header();
            let from = sample.header().node_id();
            let candidates = sample.payload().to_vec();
            drop(sample);
            match self.on_sampler_result(&header, &from, &candidates, wake) {
                Handled::Nothing => continue,
                handled => return Ok(handled),
            }
        }
        Ok(Handled::Nothing)
    }

    /// Handles one sampler result read after `wake`: counts it, notes whether its node got
    /// candidates, hands the workers their next jobs, then checks the candidates (sending
    /// masks to registration). Another task's result, one already answered, or one that node
    /// `from` sent though the job never went to a worker of it, is [`Handled::Nothing`].
    pub fn on_sampler_result(
        &mut self,
        h: &CandidatesHeader,
        from: &UniqueNodeId,
        candidates: &[Candidate],
        wake: Wake,
    ) -> Handled {
        if h.header.trace_id != self.settings.trace_id {
            return Handled::Nothing;
        }
        let Some(done) = self.pools.samplers.complete(h.header.seq, from) else {
            return Handled::Nothing;
        };
        let Some(job) = self.queue.jobs.remove(&h.header.seq) else {
            return Handled::Nothing;
        };
        self.counters
            .sampler
            .record(&done, h.header.t_send_ns, h.job_idle_ns, h.compute_ns, wake);
        let failed = h.status != Status::Ok as u32 || candidates.len() != h.n_candidates as usize;
        if failed {
            self.search.sampler_failed(job.node);
        } else {
            self.search.sampler_answered(job.node);
        }
        // Hand the worker its next job before checking these candidates, so it samples while
        // the planner checks.
        self.top_up();
        if failed {
            return Handled::Read;
        }
        match self.check_candidates(&job, candidates) {
            Some(steps) => Handled::Solved(steps),
            None => Handled::Read,
        }
    }

    /// Checks the candidates of `job` on the check threads while the budget lasts, then grows
    /// the tree from them in candidate order (sending masks to registration); the plan if one
    /// reaches the goal.
    fn check_candidates(
        &mut self,
        job: &SampleJob,
        candidates: &[Candidate],
    ) -> Option<Vec<PlannedStep>> {
        let n = job.cloud.len();
        let candidates: Vec<Result<SkillCandidate, &'static str>> = candidates
            .iter()
            .map(|c| match c.validate(n) {
                Ok(()) => Ok(SkillCandidate::from_wire(job.skill, c, n)),
                Err(_) => Err("bad_candidate"),
            })
            .collect();
        let (started, budget) = (self.started, self.settings.budget);
        let (search, checks) = (&mut self.search, self.checks);
        let evaluations = self.counters.feasibility(|| {
            search.evaluate_batch(checks, job, &candidates, || started.elapsed() < budget)
        });
        for (candidate, e) in candidates.iter().zip(evaluations) {
            match (candidate, e) {
                (_, Evaluation::Goal(_)) => return self.search.solution(),
                (Ok(candidate), Evaluation::NeedsRegistration(pending)) => {
                    self.submit_registration(job, candidate, pending);
                }
                _ => {}
            }
        }
        None
    }
}
