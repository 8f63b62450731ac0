//! The one trait every sampler kind implements.

use shared_types::messages::{Candidate, SamplerKind};

use crate::job::{SampleError, SampleJob};

/// A sampler of skill candidates: a job (cloud, skill, count, seed) in, candidates or a typed
/// error out. The same job and seed give the same candidates.
pub trait CandidateSampler: Send {
    /// Which kind this is (announced in the worker's hello).
    fn kind(&self) -> SamplerKind;

    /// Up to `job.n_candidates` candidates, each passing [`Candidate::validate`]; an error when
    /// the cloud gives none.
    fn sample(&self, job: &SampleJob) -> Result<Vec<Candidate>, SampleError>;
}
