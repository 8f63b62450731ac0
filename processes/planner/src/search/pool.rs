//! The threads the planner checks candidates on (`planner.check_threads`): one pool, built once
//! and reused for every job of every task, so a job pays no thread start-up.

use rayon::prelude::*;
use thiserror::Error;

/// Why the check threads could not be started.
#[derive(Debug, Error)]
#[error("cannot start {threads} check threads: {source}")]
pub struct CheckPoolError {
    /// The threads asked for.
    pub threads: usize,
    /// rayon's reason.
    #[source]
    pub source: rayon::ThreadPoolBuildError,
}

/// A pool of check threads. With one thread the checks run on the caller's thread, in order;
/// with more, each item is its own task (an idle thread takes the next one), and the results
/// come back in the items' order whatever thread ran them.
pub struct CheckPool {
    threads: usize,
    pool: Option<rayon::ThreadPool>,
}

impl CheckPool {
    /// A pool of `threads` threads; 0 means one per core of the host.
    pub fn new(threads: usize) -> Result<CheckPool, CheckPoolError> {
        let threads = match threads {
            0 => std::thread::available_parallelism().map_or(1, |n| n.get()),
            n => n,
        };
        let pool = if threads > 1 {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .thread_name(|i| format!("check-{i}"))
                .build()
                .map_err(|source| CheckPoolError { threads, source })?;
            Some(pool)
        } else {
            None
        };
        Ok(CheckPool { threads, pool })
    }

    /// The pool that checks on the caller's thread alone.
    pub fn single() -> CheckPool {
        CheckPool {
            threads: 1,
            pool: None,
        }
    }

    /// Threads the checks run on.
    pub fn threads(&self) -> usize {
        self.threads
    }

    /// `f` of every item, in the items' order, computed on the pool's threads.
    pub fn map<T: Send, R: Send>(&self, items: Vec<T>, f: impl Fn(T) -> R + Sync) -> Vec<R> {
        match &self.pool {
            Some(pool) if items.len() > 1 => {
                let f = &f;
                pool.install(|| items.into_par_iter().with_max_len(1).map(f).collect())
            }
            _ => items.into_iter().map(f).collect(),
        }
    }
}

impl std::fmt::Debug for CheckPool {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CheckPool")
            .field("threads", &self.threads)
            .finish()
    }
}
