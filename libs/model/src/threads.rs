//! How many CPU threads the model's ops use in a process.
//!
//! candle runs large ops on its own pool of workers that spin at a barrier until every part is
//! done, one worker per physical core unless `CANDLE_NUM_THREADS` or `RAYON_NUM_THREADS` says
//! otherwise, and it asks for the core count on every op when neither is set. A process that
//! shares the cores with other busy processes or threads (a sampler worker beside the planner
//! and the simulator, an experiment's worker threads) loses more spinning for a descheduled
//! partner than the split gains: the pool scales by workers instead. Measured on 2 cores with
//! tiny models (`rpo-fuzz --target sampler_learned --cases 3000`, another run busy beside it):
//! 157 jobs/s with the default, 249 jobs/s with one thread.

/// The variables that set the threads of candle's and rayon's pools.
pub const THREAD_VARS: [&str; 2] = ["CANDLE_NUM_THREADS", "RAYON_NUM_THREADS"];

/// Sets [`THREAD_VARS`] to one thread, each one the environment does not set already (a user's
/// `RAYON_NUM_THREADS=4` is kept).
///
/// # Safety
///
/// Changes the process's environment: call it before the process starts any other thread (the
/// first thing in `main`), when nothing can read the environment concurrently.
pub unsafe fn one_thread_unless_set() {
    for var in THREAD_VARS {
        if std::env::var_os(var).is_none() {
            // SAFETY: the caller guarantees that no other thread exists yet.
            unsafe { std::env::set_var(var, "1") };
        }
    }
}
