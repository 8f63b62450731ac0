//! Where the time of one learned job went, stage by stage.

use shared_types::counters::{Counters, Stage};

/// The stages of a learned job.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JobStage {
    /// The cloud's faces, segmented once per grasp job to snap palms and masks onto them
    /// (RANSAC; zero when `snap_to_faces` is off or the skill is not a grasp).
    Faces,
    /// The cloud's once-per-batch part: features, kNN graph, the decoder's geometry projection.
    Graph,
    /// The decoder over the batch of draws.
    Decoder,
    /// The masks: top-k of each draw's mask logits, and the agreement of draws with a given T.
    TopK,
    /// The palms: best-ranked proposals, world poses, T projection, table clearance.
    Palms,
}

impl Stage for JobStage {
    const ALL: &'static [JobStage] = &[
        JobStage::Faces,
        JobStage::Graph,
        JobStage::Decoder,
        JobStage::TopK,
        JobStage::Palms,
    ];
    fn name(self) -> &'static str {
        match self {
            JobStage::Faces => "faces",
            JobStage::Graph => "graph",
            JobStage::Decoder => "decoder",
            JobStage::TopK => "top_k",
            JobStage::Palms => "palms",
        }
    }
}

/// Where the time of one job went, and how many latent draws it decoded.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct JobTiming {
    /// Wall time per stage.
    pub stages: Counters<JobStage>,
    /// Latent draws decoded.
    pub draws: usize,
}
