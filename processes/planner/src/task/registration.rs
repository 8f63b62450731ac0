//! The registration side of a task run: masks sent to the registration workers, and the
//! subgoals they send back finishing their candidates' checks.

use iceoryx2::prelude::*;
use shared_types::messages::{
    MaskedPoint, MsgHeader, RegisterRequestHeader, RegisterResult, Status,
};

use super::sampling::to_point3f;
use super::{Handled, TaskError, TaskRun, Wake};
use crate::search::{CandidateIn, Evaluation, Pending, PlannedStep, SampleJob};

impl<S: Service> TaskRun<'_, S>
where
    iceoryx2::port::listener::Listener<S>: SynchronousMultiplexing,
{
    /// Sends the mask of a candidate for `job` to a registration worker; its check finishes
    /// in [`TaskRun::on_registration_result`].
    pub(super) fn submit_registration(
        &mut self,
        job: &SampleJob,
        candidate: &CandidateIn,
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
            .map(|(p, m)| MaskedPoint {
                p: to_point3f(p),
                mask: *m as u32,
            })
            .collect();
        let seq =
            self.pools
                .registrations
                .submit(self.node, &self.pools.registry, header, payload, None);
        self.register_jobs.insert(seq, (job.clone(), pending));
    }

    /// Reads every registration result while the budget lasts; the plan if one completes it.
    pub(super) fn read_registration_results(
        &mut self,
        wake: Wake,
    ) -> Result<Option<Vec<PlannedStep>>, TaskError> {
        let results = self.results;
        while !self.budget_spent() {
            let Some(r) = results.registered.try_receive()?.map(|s| *s) else {
                break;
            };
            if let Handled::Solved(steps) = self.on_registration_result(&r, wake) {
                return Ok(Some(steps));
            }
        }
        Ok(None)
    }

    /// Handles one registration result read after `wake`: counts it and finishes its
    /// candidate's check with the registered subgoal (a failed registration rejects it).
    /// Another task's result, or one already answered, is [`Handled::Nothing`].
    pub fn on_registration_result(&mut self, r: &RegisterResult, wake: Wake) -> Handled {
        if r.header.trace_id != self.settings.trace_id {
            return Handled::Nothing;
        }
        let Some(done) = self.pools.registrations.complete(r.header.seq) else {
            return Handled::Nothing;
        };
        let Some((job, pending)) = self.register_jobs.remove(&r.header.seq) else {
            return Handled::Nothing;
        };
        self.counters.registration.record(
            &done,
            r.header.t_send_ns,
            r.job_idle_ns,
            r.compute_ns,
            wake,
        );
        if r.status != Status::Ok as u32 || r.transform.validate("register").is_err() {
            self.search.registration_failed(&job);
            return Handled::Read;
        }
        let search = &mut self.search;
        let e = self
            .counters
            .feasibility(|| search.evaluate_registered(&job, pending, r.transform.to_isometry()));
        match e {
            Evaluation::Goal(_) => self
                .search
                .solution()
                .map_or(Handled::Read, Handled::Solved),
            _ => Handled::Read,
        }
    }
}
