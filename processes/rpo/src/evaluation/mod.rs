//! Evaluation through the real processes: running problems and summarising them (`runner`,
//! `summary_table`, `commands` for `rpo problems / eval / demo`), and the physics fidelity of
//! feasible plans in the in-process world (`fidelity`).

pub mod commands;
pub mod fidelity;
pub mod runner;
pub mod summary_table;
