//! Fuzz and property targets on stable Rust: every reader of outside input (problem files, the
//! config and its `--set` overrides, `.npy`/`.npz`, PLY, URDF), every message `validate()`, and
//! the samplers on arbitrary finite clouds.
//!
//! A target turns bytes into a structured input with [`arbitrary::Unstructured`] (mostly by
//! mutating a valid example, so the cases reach past the first check) and states a property: it
//! never panics, never asks for unbounded memory, and what it accepts is sound. Case `i` of a
//! run with seed `s` is made from its own ChaCha stream, so any finding replays alone
//! (`rpo-fuzz --target NAME --seed S --case I`). The default test run does a few thousand cases
//! per target; `scripts/fuzz.sh` runs a million.
#![warn(missing_docs)]

pub mod alloc_limit;
pub mod mutate;
pub mod runner;
pub mod targets;

pub use runner::{Finding, Report, RunSettings, run_target};
pub use targets::{FuzzTarget, TARGETS, target};

/// Every binary of this crate (the fuzz runner, its tests) refuses oversized allocations.
#[global_allocator]
static ALLOCATOR: alloc_limit::LimitedAlloc = alloc_limit::LimitedAlloc;
