//! The timing counters of one task run, kept apart from its handlers (as rapier keeps its
//! pipeline's timers in `counters`): per pool the jobs answered, their round trips, the
//! workers' compute and the transport; the planner's own feasibility checks; the re-sent jobs.

use std::time::Instant;

use shared_types::messages::PlanTimings;
use shared_types::pool::Completed;

/// One wait of the task loop: when it began and when it woke (`CLOCK_MONOTONIC` ns), so a
/// result's hop can be told from its time spent waiting for a busy planner.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Wake {
    /// When the wait began.
    pub began_ns: u64,
    /// When it ended.
    pub woke_ns: u64,
}

/// Transport time of one pool's jobs. A result's one-way hop is measured when it arrived while
/// the planner waited for it (sent during the wait: hop = wake-up − send); results that arrived
/// while the planner was busy checking feasibility waited for the planner, not for the
/// transport. Jobs travel the same publish + notify path the other way, so every job's round
/// trip is taken as twice the mean measured hop ([`HopStats::total_ns`]). The part the planner
/// waited for is, per wait, the hop of the result that ended it plus the time its worker sat
/// idle while that job was on its way ([`shared_types::pool::IdleClock`]): a job that was
/// already queued when the worker got to it cost the wait nothing on the way out
/// ([`HopStats::waited_ns`]).
#[derive(Debug, Default, Clone, PartialEq)]
pub struct HopStats {
    jobs: u64,
    measured_ns: u64,
    measured: u64,
    /// Waited-for transport of every finished wait, summed.
    waited_ns: u64,
    /// The latest wait with a fresh result: (wait began, woke, the first result's send and its
    /// job's idle time).
    wait: Option<(u64, u64, u64, u64)>,
}

impl HopStats {
    /// Counts one result sent at `result_sent_ns` whose job waited `job_idle_ns` at its
    /// worker, read after the wait `wake`.
    pub fn add(&mut self, result_sent_ns: u64, job_idle_ns: u64, wake: Wake) {
        let Wake { began_ns, woke_ns } = wake;
        self.jobs += 1;
        if !(began_ns..=woke_ns).contains(&result_sent_ns) {
            return;
        }
        self.measured_ns += woke_ns - result_sent_ns;
        self.measured += 1;
        match &mut self.wait {
            Some((began, _, first, idle)) if *began == began_ns => {
                if result_sent_ns < *first {
                    (*first, *idle) = (result_sent_ns, job_idle_ns);
                }
            }
            _ => {
                self.waited_ns += self.pending_ns();
                self.wait = Some((began_ns, woke_ns, result_sent_ns, job_idle_ns));
            }
        }
    }

    fn pending_ns(&self) -> u64 {
        self.wait
            .map_or(0, |(_, woke, first, idle)| woke - first + idle)
    }

    /// Every job's round-trip transport: twice the mean measured hop, per job.
    pub fn total_ns(&self) -> u64 {
        let mean = self.measured_ns.checked_div(self.measured).unwrap_or(0);
        2 * mean * self.jobs
    }

    /// The transport the planner waited for, over all waits.
    pub fn waited_ns(&self) -> u64 {
        self.waited_ns + self.pending_ns()
    }
}

/// What one pool's answered jobs cost.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct PoolCounters {
    /// Jobs answered.
    pub jobs: u64,
    /// Sum of their round trips (last send → answer read).
    pub round_trip_ns: u64,
    /// Sum of the workers' own compute time.
    pub compute_ns: u64,
    /// Their transport.
    pub hops: HopStats,
}

impl PoolCounters {
    /// Counts the answer to `done`, sent at `sent_ns` by a worker that computed `compute_ns`
    /// after its job waited `job_idle_ns`, read after the wait `wake`.
    pub fn record(
        &mut self,
        done: &Completed,
        sent_ns: u64,
        job_idle_ns: u64,
        compute_ns: u64,
        wake: Wake,
    ) {
        self.jobs += 1;
        self.round_trip_ns += done.sent_at.elapsed().as_nanos() as u64;
        self.hops.add(sent_ns, job_idle_ns, wake);
        self.compute_ns += compute_ns;
    }
}

/// The counters of one task run.
#[derive(Debug, Default, Clone, PartialEq)]
pub struct TaskCounters {
    /// The sampler pool's jobs.
    pub sampler: PoolCounters,
    /// The registration pool's jobs.
    pub registration: PoolCounters,
    /// Wall time of the planner's feasibility checks (motion planning, on the check threads)
    /// and of growing the tree from their verdicts.
    pub feasibility_ns: u64,
    /// Jobs re-sent to another worker during the task (deadline missed or worker gone).
    pub resent_jobs: u64,
    /// Jobs dropped during the task after `planner.job_attempts` sends without an answer.
    pub dropped_jobs: u64,
    /// What happened to the first dropped job, for the task's result.
    pub first_dropped: Option<String>,
}

impl TaskCounters {
    /// Runs the feasibility checks of one batch, adding their wall time to
    /// [`TaskCounters::feasibility_ns`].
    pub fn feasibility<R>(&mut self, check: impl FnOnce() -> R) -> R {
        let clock = Instant::now();
        let r = check();
        self.feasibility_ns += clock.elapsed().as_nanos() as u64;
        r
    }

    /// Writes the counters into a plan result's timings (the other fields are left alone).
    pub fn write_to(&self, t: &mut PlanTimings) {
        t.sampler_jobs = self.sampler.jobs;
        t.sampler_round_trip_ns = self.sampler.round_trip_ns;
        t.sampler_compute_ns = self.sampler.compute_ns;
        t.sampler_transport_ns = self.sampler.hops.total_ns();
        t.sampler_waited_transport_ns = self.sampler.hops.waited_ns();
        t.registration_jobs = self.registration.jobs;
        t.registration_round_trip_ns = self.registration.round_trip_ns;
        t.registration_compute_ns = self.registration.compute_ns;
        t.registration_transport_ns = self.registration.hops.total_ns();
        t.registration_waited_transport_ns = self.registration.hops.waited_ns();
        t.feasibility_ns = self.feasibility_ns;
        t.resent_jobs = self.resent_jobs;
        t.dropped_jobs = self.dropped_jobs;
    }
}

#[cfg(test)]
mod tests {
    use super::{HopStats, Wake};

    fn wake(began_ns: u64, woke_ns: u64) -> Wake {
        Wake { began_ns, woke_ns }
    }

    #[test]
    fn hops_count_fresh_results_and_each_wait_once() {
        let mut h = HopStats::default();
        // Wait 100..150: results sent at 130 (its worker idled 4 for the job) and 120 (idled
        // 7) -> hops 20 and 30; the wait's first result is the one sent at 120: 30 + 7.
        h.add(130, 4, wake(100, 150));
        h.add(120, 7, wake(100, 150));
        // A result that waited for the busy planner (sent before the wait began): no hop.
        h.add(90, 0, wake(200, 260));
        // Wait 300..310: one result sent at 305, its job queued at the worker (idle 0).
        h.add(305, 0, wake(300, 310));
        assert_eq!(h.jobs, 4);
        assert_eq!(h.measured, 3);
        // Mean hop (20 + 30 + 5) / 3 = 18 (integer ns), twice for every job's round trip.
        assert_eq!(h.total_ns(), 2 * 18 * 4);
        // Waited for: each wait's first hop and its job's idle time.
        assert_eq!(h.waited_ns(), (30 + 7) + 5);
    }
}
