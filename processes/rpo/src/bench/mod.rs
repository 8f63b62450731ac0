//! Benchmarks of every stage: one transport hop (`latency`), the worker pool and a task's time
//! split (`pool`), kinematics, collision and skill planning (`robot`), and how often the
//! samplers' candidates are feasible (`sampler_quality`); the learned sampler's job time split
//! (`learned_job`); the planner's feasibility checks on 1 and 2 check threads (`check_threads`).

pub mod check_threads;
pub mod grasp_reach;
pub mod latency;
pub mod learned_job;
pub mod pool;
pub mod robot;
