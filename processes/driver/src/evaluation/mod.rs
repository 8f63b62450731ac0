//! Evaluation: planning problems (`problems`), running them through the real processes and
//! summarising (`runner`, `summary_table`, `commands` for `rpo problems / eval / demo`), judging a physics
//! execution against its plan (`execution`), and the fidelity of accepted plans in physics
//! (`fidelity`).

pub mod commands;
pub mod construct;
pub mod execution;
pub mod fidelity;
pub mod problems;
pub mod runner;
pub mod summary_table;
