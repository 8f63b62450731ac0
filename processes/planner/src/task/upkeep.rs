//! Pool upkeep during a task run: joins, deaths, overdue jobs, and jobs starved of workers.

use iceoryx2::prelude::*;

use super::{StopReason, TaskError, TaskRun, WantedWorker};

impl<S: Service> TaskRun<'_, S>
where
    iceoryx2::port::listener::Listener<S>: SynchronousMultiplexing,
{
    /// Refreshes the pools (a gone worker's jobs go to others), sends queued and overdue jobs,
    /// and stops the task once its jobs have waited [`super::TaskSettings::worker_wait`] for a
    /// worker of their kind, or once its scene was replaced ([`TaskRun::abandoned_when`]).
    pub fn upkeep(&mut self) -> Result<Option<StopReason>, TaskError> {
        if let Some(scene) = self.abandoned.as_mut().and_then(|check| check()) {
            return Ok(Some(StopReason::Abandoned { scene }));
        }
        self.pools.refresh(self.node)?;
        self.pools.maintain(self.node);
        self.on_dropped_jobs();
        let wait = self.settings.worker_wait;
        let starved = |t: Option<std::time::Duration>| t.is_some_and(|t| t >= wait);
        let wanted = if starved(self.pools.samplers.starved_for()) {
            self.wanted_sampler()
        } else if starved(self.pools.registrations.starved_for()) {
            WantedWorker::Registration
        } else {
            return Ok(None);
        };
        Ok(Some(StopReason::NoWorker {
            wanted,
            waited_s: wait.as_secs_f64(),
        }))
    }

    /// Jobs the pools dropped as poison (sent `planner.job_attempts` times, never answered)
    /// count as failed for their node or candidate, and are noted in the counters.
    fn on_dropped_jobs(&mut self) {
        let sampler = self.pools.samplers.take_dropped();
        let registration = self.pools.registrations.take_dropped();
        for d in &sampler {
            if let Some(job) = self.queue.jobs.remove(&d.seq) {
                self.search.sampler_failed(job.node);
            }
        }
        for d in &registration {
            if let Some((job, _)) = self.register_jobs.remove(&d.seq) {
                self.search.registration_failed(&job);
            }
        }
        let named = sampler
            .iter()
            .map(|d| format!("sampler {d}"))
            .chain(registration.iter().map(|d| format!("registration {d}")));
        for why in named {
            tracing::warn!("{why}");
            self.counters.dropped_jobs += 1;
            self.counters.first_dropped.get_or_insert(why);
        }
    }
}
