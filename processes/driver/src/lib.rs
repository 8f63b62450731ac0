//! The user-facing driver `rpo`: scene tools, cloud capture through the real processes, data
//! generation, planning problems, evaluation, and benchmarks of every stage.
#![warn(missing_docs)]

pub mod datagen;
pub mod eval;
pub mod eval_cmd;
pub mod execution;
pub mod fidelity;
pub mod latency;
pub mod pipeline;
pub mod pool_bench;
pub mod problems;
pub mod robot_bench;
pub mod sampler_quality;
pub mod shape_args;
pub mod world_client;
