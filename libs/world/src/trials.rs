//! Seeded parallel trials. Trial `i` of a run is a pure function of its seed and `i`; trials
//! run on a pool of worker threads, and their results reach one consumer strictly in index
//! order, so what a run keeps does not depend on the number of threads. Data generation, the
//! fidelity bench and the single-step experiments run on it; an experiment's consumer appends
//! each result to its [`Journal`](crate::journal::Journal), so an interrupted run resumes.
//!
//! ```
//! use world::trials::{Flow, TrialError, TrialPool};
//! let pool = TrialPool::new(2).unwrap();
//! let mut squares = Vec::new();
//! let consumed = pool
//!     .run(100, || (), |_, i| i * i, |_, sq| {
//!         squares.push(sq);
//!         Ok::<_, TrialError>(if squares.len() == 10 { Flow::Enough } else { Flow::More })
//!     })
//!     .unwrap();
//! assert_eq!(consumed, 10);
//! assert_eq!(squares, (0..10).map(|i| i * i).collect::<Vec<u64>>());
//! ```

use std::collections::BTreeMap;
use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use thiserror::Error;

/// Whether a consumer wants more trials.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Flow {
    /// Go on.
    More,
    /// Stop: no trial after this one is consumed.
    Enough,
}

/// Why a trial pool could not run.
#[derive(Debug, Error)]
pub enum TrialError {
    /// The worker threads could not be started.
    #[error("starting {workers} worker threads: {source}")]
    Threads {
        /// Threads asked for.
        workers: usize,
        /// The cause.
        #[source]
        source: rayon::ThreadPoolBuildError,
    },
    /// A worker thread panicked (a bug); the results so far are lost.
    #[error("a trial worker thread panicked")]
    Panicked,
}

/// The worker count a command uses: `asked`, or one per core.
pub fn workers_or_cores(asked: Option<usize>) -> usize {
    asked
        .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()))
        .max(1)
}

/// A pool of worker threads that runs trials and hands their results over in index order.
pub struct TrialPool {
    pool: rayon::ThreadPool,
}

/// Results computed but not yet consumed, and the consumer's state.
struct Collector<T, C> {
    pending: BTreeMap<u64, T>,
    next: u64,
    consume: C,
    done: bool,
}

impl TrialPool {
    /// A pool of `workers` threads (at least one).
    pub fn new(workers: usize) -> Result<TrialPool, TrialError> {
        let workers = workers.max(1);
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(workers)
            .build()
            .map_err(|source| TrialError::Threads { workers, source })?;
        Ok(TrialPool { pool })
    }

    /// The number of worker threads.
    pub fn workers(&self) -> usize {
        self.pool.current_num_threads()
    }

    /// Runs trials `0..count`: each worker thread makes its state with `init` once, then takes
    /// the next index and runs `trial` on it; `consume` gets every result in index order until
    /// it answers [`Flow::Enough`] or fails (then no further trial starts, and its error is
    /// returned). Returns how many results were consumed.
    pub fn run<S, T, E>(
        &self,
        count: u64,
        init: impl Fn() -> S + Sync,
        trial: impl Fn(&mut S, u64) -> T + Sync,
        consume: impl FnMut(u64, T) -> Result<Flow, E> + Send,
    ) -> Result<u64, E>
    where
        T: Send,
        E: Send + From<TrialError>,
    {
        let next_index = AtomicU64::new(0);
        let stop = AtomicBool::new(count == 0);
        let failure: Mutex<Option<E>> = Mutex::new(None);
        let collector = Mutex::new(Collector {
            pending: BTreeMap::new(),
            next: 0,
            consume,
            done: count == 0,
        });
        // One loop per pool thread (a broadcast, so no loop waits behind another).
        self.pool.broadcast(|_| {
            let mut state = init();
            while !stop.load(Ordering::Relaxed) {
                let i = next_index.fetch_add(1, Ordering::Relaxed);
                if i >= count {
                    break;
                }
                let result = trial(&mut state, i);
                let Ok(mut c) = collector.lock() else { break };
                c.pending.insert(i, result);
                if let Err(e) = drain(&mut c, count) {
                    if let Ok(mut f) = failure.lock() {
                        f.get_or_insert(e);
                    }
                    c.done = true;
                }
                if c.done {
                    stop.store(true, Ordering::Relaxed);
                }
            }
        });
        if let Some(e) = failure.into_inner().map_err(|_| TrialError::Panicked)? {
            return Err(e);
        }
        let c = collector.into_inner().map_err(|_| TrialError::Panicked)?;
        Ok(c.next)
    }
}

/// Hands every result that is next in order to the consumer.
fn drain<T, E, C>(c: &mut Collector<T, C>, count: u64) -> Result<(), E>
where
    C: FnMut(u64, T) -> Result<Flow, E>,
{
    while !c.done {
        let n = c.next;
        let Some(result) = c.pending.remove(&n) else {
            break;
        };
        c.next += 1;
        let flow = (c.consume)(n, result)?;
        c.done = flow == Flow::Enough || c.next >= count;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Debug, PartialEq)]
    enum Fail {
        Trial(TrialError),
        At(u64),
    }

    impl From<TrialError> for Fail {
        fn from(e: TrialError) -> Fail {
            Fail::Trial(e)
        }
    }

    /// A trial whose time varies with its index, so threads finish out of order.
    fn slow_square(_: &mut (), i: u64) -> u64 {
        std::thread::sleep(std::time::Duration::from_micros((i * 7919) % 500));
        i * i
    }

    impl PartialEq for TrialError {
        fn eq(&self, other: &Self) -> bool {
            self.to_string() == other.to_string()
        }
    }

    #[test]
    fn results_are_consumed_in_index_order_whatever_the_thread_count() {
        for workers in [1, 2, 4] {
            let pool = TrialPool::new(workers).unwrap();
            let mut seen = Vec::new();
            let consumed = pool
                .run(
                    200,
                    || (),
                    slow_square,
                    |i, sq| {
                        seen.push((i, sq));
                        Ok::<_, Fail>(Flow::More)
                    },
                )
                .unwrap();
            assert_eq!(consumed, 200);
            assert_eq!(seen, (0..200).map(|i| (i, i * i)).collect::<Vec<_>>());
        }
    }

    #[test]
    fn enough_stops_the_run_at_the_same_trial_whatever_the_thread_count() {
        for workers in [1, 3] {
            let pool = TrialPool::new(workers).unwrap();
            let mut sum = 0;
            let consumed = pool
                .run(
                    1_000_000,
                    || (),
                    slow_square,
                    |_, sq| {
                        sum += sq;
                        Ok::<_, Fail>(if sum > 10_000 {
                            Flow::Enough
                        } else {
                            Flow::More
                        })
                    },
                )
                .unwrap();
            assert_eq!(consumed, 32, "0² + … + 31² is the first sum past 10 000");
        }
    }

    #[test]
    fn a_consumer_error_ends_the_run_and_is_returned() {
        let pool = TrialPool::new(2).unwrap();
        let r = pool.run(
            1000,
            || (),
            slow_square,
            |i, _| {
                if i == 17 {
                    Err(Fail::At(i))
                } else {
                    Ok(Flow::More)
                }
            },
        );
        assert_eq!(r, Err(Fail::At(17)));
    }

    #[test]
    fn each_thread_makes_its_state_once() {
        let made = AtomicU64::new(0);
        let pool = TrialPool::new(2).unwrap();
        pool.run(
            50,
            || made.fetch_add(1, Ordering::Relaxed),
            |_, i| i,
            |_, _| Ok::<_, Fail>(Flow::More),
        )
        .unwrap();
        assert!(made.load(Ordering::Relaxed) <= 2);
    }

    #[test]
    fn an_empty_run_consumes_nothing() {
        let pool = TrialPool::new(2).unwrap();
        let n = pool
            .run(0, || (), |_, i| i, |_, _| Ok::<_, Fail>(Flow::More))
            .unwrap();
        assert_eq!(n, 0);
    }
}
