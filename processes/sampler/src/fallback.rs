//! The learned sampler with a baseline serving the skills it has no model for
//! (`sampler.learned.fallback`): composed above both layers, so that neither knows the other.

use shared_types::messages::{Candidate, SamplerKind};

use crate::candidate_sampler::CandidateSampler;
use crate::job::{SampleError, SampleJob};
use crate::learned::Learned;

/// A learned sampler whose skills without a model go to `fallback` (when there is one).
pub(crate) struct WithFallback {
    /// Serves the skills with a model.
    pub learned: Learned,
    /// Serves the others (`None`: their jobs fail with [`SampleError::NoModel`]).
    pub fallback: Option<Box<dyn CandidateSampler>>,
}

impl CandidateSampler for WithFallback {
    fn kind(&self) -> SamplerKind {
        SamplerKind::Learned
    }

    fn sample(&self, job: &SampleJob) -> Result<Vec<Candidate>, SampleError> {
        match &self.fallback {
            Some(baseline) if self.learned.model(job.skill).is_none() => baseline.sample(job),
            _ => self.learned.sample(job),
        }
    }
}
