//! The in-process world: the simulator, the camera rig, the planner's motion checks and the
//! samplers wired together in one process, without IPC (`docs/architecture.md` §7). Data
//! generation, problem construction, the physics fidelity bench and the single-step
//! experiments run on it; the process set (`process_set`) runs the same stages as processes.
//!
//! - [`world`]: the [`World`] of one skill: start states, settling, capture, planning,
//!   execution and judging of privileged draws or of a sampler's candidates.
//! - [`privileged`]: skill parameters drawn from the true object model.
//! - [`start_state`]: stable start poses in a skill's region.
//! - [`judge`]: an execution's outcome against its subgoal.
//! - [`problems`] and [`construct`]: the problems file and problems built by construction.
//! - [`tally`]: the counts behind a dataset.
//! - [`journal`]: an experiment's trial log (resume).
//! - [`sampler_quality`]: a sampler's feasible share on captured clouds.
#![warn(missing_docs)]

pub mod check_rate;
pub mod construct;
pub mod datagen;
pub mod faces;
pub mod families;
pub mod fidelity;
pub mod grasp_reach;
pub mod inspect;
pub mod journal;
pub mod judge;
pub mod privileged;
pub mod problems;
pub mod sampler_quality;
pub mod shape_cost;
pub mod single_step;
pub mod stack_timing;
pub mod start_state;
pub mod tally;
pub mod trials;
pub mod world;

pub use world::{Episode, Executed, Outcome, SampledTrial, World, WorldOptions, episode_rng};

#[cfg(test)]
mod tests;
