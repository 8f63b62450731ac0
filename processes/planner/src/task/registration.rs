//! The registration side of a task run: masks sent to the registration workers, and the
//! subgoals they send back finishing their candidates' checks.

use iceoryx2::identifiers::UniqueNodeId;
use iceoryx2::prelude::*;
use shared_types::messages::{
    MaskedPoint, MsgHeader, Point3f, RegisterRequestHeader, RegisterResult, Status,
};

use super::{Handled, TaskError, TaskRun, Wake};
use crate::search::{Evaluation, Pending, PlannedStep, Registered, SampleJob};
use crate::skills::SkillCandidate;

impl<S: Service> TaskRun<'_, S>
where
    iceoryx2::port::listener::Listener<S>: SynchronousMultiplexing,
{
    /// Sends the mask of a candidate for `job` to a registration worker; its check finishes
    /// in [`TaskRun::on_registration_results`].
    pub(super) fn submit_registration(
        &mut self,
        job: &SampleJob,
        candidate: &SkillCandidate,
        pending: Pending,
    ) {
        let header = RegisterRequestHeader {
            header: MsgHeader::new(self.settings.trace_id, 0),
            target_worker: 0,
            n_points: job.cloud.len() as u32,
            reserved: 0,
        };
        let payload = job
            .cloud
            .iter()
            .zip(&candidate.mask)
            .map(|(p, m)| MaskedPoint::new(Point3f::from(p), *m))
            .collect();
        let seq =
            self.pools
                .registrations
                .submit(self.node, &self.pools.registry, header, payload, None);
        self.register_jobs.insert(seq, (job.clone(), pending));
    }

    /// Reads every registration result while the budget lasts, then finishes their
    /// candidates' checks together on the check threads; the plan if one completes it.
    pub(super) fn read_registration_results(
        &mut self,
        wake: Wake,
    ) -> Result<Option<Vec<PlannedStep>>, TaskError> {
        let results = self.results;
        let mut read = Vec::new();
        while !self.budget_spent() {
            let Some(r) = results
                .registered
                .try_receive()?
                .map(|s| (*s, s.header().node_id()))
            else {
                break;
            };
            read.push(r);
        }
        Ok(match self.on_registration_results(&read, wake) {
            Handled::Solved(steps) => Some(steps),
            _ => None,
        })
    }

    /// Handles registration results read after `wake`: counts each of this task's and
    /// finishes its candidate's check with the registered subgoal (a failed registration
    /// rejects it), all the checks at once on the check threads, applied in the results'
    /// order. Other tasks' results, those already answered, and those from a node the job never
    /// went to, are skipped; none left is [`Handled::Nothing`].
    pub fn on_registration_results(
        &mut self,
        results: &[(RegisterResult, UniqueNodeId)],
        wake: Wake,
    ) -> Handled {
        let mut registered: Vec<Registered> = Vec::new();
        let mut read = false;
        for (r, from) in results {
            if r.header.trace_id != self.settings.trace_id {
                continue;
            }
            let Some(done) = self.pools.registrations.complete(r.header.seq, from) else {
                continue;
            };
            let Some((job, pending)) = self.register_jobs.remove(&r.header.seq) else {
                continue;
            };
            read = true;
            self.counters.registration.record(
                &done,
                r.header.t_send_ns,
                r.job_idle_ns,
                r.compute_ns,
                wake,
            );
            if r.status != Status::Ok as u32 || r.transform.validate("register").is_err() {
                self.search.registration_failed(&job);
                continue;
            }
            registered.push((job, pending, r.transform.to_isometry()));
        }
        if !read {
            return Handled::Nothing;
        }
        let (started, budget) = (self.started, self.settings.budget);
        let (search, checks) = (&mut self.search, self.checks);
        let evaluations = self.counters.feasibility(|| {
            search.evaluate_registered_batch(checks, registered, || started.elapsed() < budget)
        });
        if evaluations.iter().any(|e| matches!(e, Evaluation::Goal(_))) {
            return self
                .search
                .solution()
                .map_or(Handled::Read, Handled::Solved);
        }
        Handled::Read
    }
}
