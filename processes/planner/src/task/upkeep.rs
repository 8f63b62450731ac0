//! Pool upkeep during a task run: joins, deaths, overdue jobs, and jobs starved of workers.

use iceoryx2::prelude::*;

use super::{StopReason, TaskError, TaskRun, WantedWorker};

impl<S: Service> TaskRun<'_, S>
where
    iceoryx2::port::listener::Listener<S>: SynchronousMultiplexing,
{
    /// Refreshes the pools (a gone worker's jobs go to others), sends queued and overdue jobs,
    /// and stops the task once its jobs have waited [`super::TaskSettings::worker_wait`] for a
    /// worker of their kind.
    pub fn upkeep(&mut self) -> Result<Option<StopReason>, TaskError> {
        self.pools.refresh(self.node)?;
        self.pools.maintain(self.node);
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
}
