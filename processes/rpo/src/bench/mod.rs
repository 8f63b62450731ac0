//! Benchmarks through the process set and their tables: one transport hop (`latency`), the
//! worker pool and a task's time split (`pool`), the learned sampler's job time split
//! (`learned_job`), the planner's feasibility checks on 1 and 2 check threads (`check_threads`),
//! and the grasp reach (`grasp_reach`). In-process measurements live in the `world` library
//! (fidelity, grasp reach, check rates, the robot stack's timings).

pub mod check_threads;
pub mod grasp_reach;
pub mod latency;
pub mod learned_job;
pub mod pool;
