//! The two baselines (`docs/architecture.md` §11), [`Uniform`] and [`Heuristic`], over the
//! shared geometry (`crate::geometry`): one draw loop per skill (`pull_push`, `grasp`, driven by
//! `sample`) and, where the two differ — which point, which face, which subgoal — a [`Rules`]
//! implementation decides.
//!
//! Within this layer: `setup`, `contact_frame` → `rules` → `pull_push`, `grasp` → `sample` →
//! `uniform`, `heuristic`.

mod contact_frame;
mod grasp;
mod heuristic;
mod pull_push;
mod rules;
mod sample;
mod setup;
mod uniform;

pub use heuristic::Heuristic;
pub use uniform::Uniform;
