//! Where the time of one learned job went, stage by stage.

use std::time::Duration;

/// Where the time of one job went.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct JobTiming {
    /// The cloud's faces, segmented once per grasp job to snap palms and masks onto them
    /// (RANSAC; zero when `snap_to_faces` is off or the skill is not a grasp).
    pub faces: Duration,
    /// The cloud's once-per-batch part: features, kNN graph, the decoder's geometry projection.
    pub graph: Duration,
    /// The decoder over the batch of draws.
    pub decoder: Duration,
    /// The masks: top-k of each draw's mask logits, and the agreement of draws with a given T.
    pub top_k: Duration,
    /// The palms: best-ranked proposals, world poses, T projection, table clearance.
    pub palms: Duration,
    /// Latent draws decoded.
    pub draws: usize,
}

impl JobTiming {
    /// All of it.
    pub fn total(&self) -> Duration {
        self.faces + self.graph + self.decoder + self.top_k + self.palms
    }
}
