//! The learned sampler (`docs/architecture.md` §8): the `model` crate's CVAE decoders, one model
//! per skill family from `[sampler.learned]`.
//!
//! Per job: the cloud's graph and features once, the job's latent draws as one batch
//! ([`model::Cvae::infer_timed`]); a grasp candidate's mask is the top-k mask logits of a draw
//! (registration makes T, as for the baselines) or, for a `direct_t` model, the draw's T itself;
//! the palms are the proposals of the points ranked best for each palm. Pull and push carry the
//! draw's T projected onto SE(2) about the centroid and one palm. The left arm's pull and push
//! mirror the cloud in y, run the right arm's model and mirror its palm and T back.
//!
//! On a skeleton's last step T is the transformation to go. A `conditional` model's palm decoder
//! takes the subgoal as input, so it is fed that T (a `direct_t` model) or the points T puts on
//! the table (a `mask` model): palms proposed for that very T. A `joint` model's palms come with
//! their own subgoal, so `agreement_draws` draws per wanted candidate are made and those whose
//! subgoal agrees best with T are kept (mask: the share of the top-k points T puts on the table;
//! direct T: position error over the model's length unit plus the angle). An `independent`
//! model's palms ignore the subgoal: its draws are taken as they come.
//!
//! A grasp's palms are put flat onto a pair of the cloud's segmented side faces
//! (`snap_to_faces`), levelled, and must face each other; the mask is snapped onto a face the
//! grasp can turn down. Every candidate keeps the palm boxes clear of the table at the start
//! and at the goal (T, or for a mask the face-down estimate the baselines use), a grasp's palms
//! turned about its axis if need be; draws that do not are dropped and refilled by at most
//! [`REFILL_ROUNDS`] more batches. Skills without a model are refused here; `sampler::new_sampler` gives them to the configured fallback
//! baseline, so that this layer, like the baselines, uses only the shared geometry
//! (`crate::geometry`).
//!
//! Within it: `pose`, `mirror`, `placement`, `proposal` → `grasp`, `single` → `sampler`.

mod error;
mod grasp;
mod job_timing;
mod learned_model;
mod mirror;
mod placement;
mod pose;
mod proposal;
mod sampler;
mod single;

pub use error::LearnedError;
pub use job_timing::{JobStage, JobTiming};
pub use learned_model::LearnedModel;
pub use sampler::{Learned, REFILL_DRAWS, REFILL_ROUNDS};

#[cfg(test)]
mod tests;
