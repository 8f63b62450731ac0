//! The user-facing driver `rpo`: its commands (data generation, problems, evaluation through
//! the real processes, the demo, the paper's experiments, benchmarks of every stage, soak).
//! What they run on lives in libraries: the in-process world (`world`), the process set
//! (`process_set`), training (`training`) and the reports (`report`).
#![warn(missing_docs)]

pub mod bench;
pub mod datagen;
pub mod evaluation;
pub mod experiment;
mod input_error;
pub mod soak;

pub use input_error::{input, is_input, one_line};
