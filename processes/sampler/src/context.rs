//! What the samplers read from config sections other than `[sampler]`: their own tunables are
//! `shared_types::config::SamplerConfig` itself.

use shared_types::config::{Config, RegionsConfig};

/// The values a sampler takes from the `[regions]`, `[skills]` and `[camera]` sections, built
/// from the whole config in one place, [`SamplerContext::of`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SamplerContext {
    /// Where pull and push subgoals may take the object (`[regions]`).
    pub regions: RegionsConfig,
    /// Turning radius of the push's Dubins path (`skills.dubins_radius_m`, m); heuristic push
    /// arcs turn no tighter.
    pub dubins_radius_m: f64,
    /// Points of every cloud, the learned models' input size (`camera.downsample_points`).
    pub cloud_points: usize,
}

impl SamplerContext {
    /// The context `config` gives.
    pub fn of(config: &Config) -> SamplerContext {
        SamplerContext {
            regions: config.regions,
            dubins_radius_m: config.skills.dubins_radius_m,
            cloud_points: config.camera.downsample_points,
        }
    }
}
