//! The user-facing driver `rpo`, by job: data generation (`datagen`), training the learned
//! samplers (`training`), evaluation (problems,
//! runs through the real processes, judging executions: `evaluation`), benchmarks of every
//! stage (`bench`), and launching and talking to the process set (`pipeline`, `world_client`).
#![warn(missing_docs)]

pub mod bench;
pub mod datagen;
pub mod evaluation;
pub mod experiment;
mod input_error;
pub mod pipeline;
pub mod shape_args;
pub mod soak;
pub mod supervisor;
pub mod training;
pub mod world_client;

pub use input_error::{InputError, input, is_input};
