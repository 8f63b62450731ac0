//! What every baseline draw reads: the robot's palm boxes, `[sampler]` and the values from
//! other sections.

use nalgebra::Isometry3;
use robot::{PalmBox, RobotModel};
use shared_types::config::SamplerConfig;
use shared_types::messages::SkillKind;

use crate::context::SamplerContext;
use crate::geometry::PalmBoxes;
use crate::job::SampleError;

/// The part of a baseline sampler its rules do not decide: the palm boxes, the tunables and the
/// context.
#[derive(Debug, Clone)]
pub(crate) struct Setup {
    /// Both palms' boxes.
    pub palms: PalmBoxes,
    /// `[sampler]`.
    pub config: SamplerConfig,
    /// Regions and Dubins radius.
    pub context: SamplerContext,
}

impl Setup {
    /// The setup for the palms of `model`.
    pub fn new(
        model: &RobotModel,
        config: &SamplerConfig,
        context: SamplerContext,
    ) -> Result<Setup, SampleError> {
        Ok(Setup {
            palms: PalmBoxes::of(model).ok_or(SampleError::NoPalm)?,
            config: config.clone(),
            context,
        })
    }

    /// The box of the palm `skill` uses (a grasp's right one).
    pub fn palm_box(&self, skill: SkillKind) -> &PalmBox {
        match skill {
            SkillKind::PullRight | SkillKind::PushRight | SkillKind::Grasp => &self.palms.right,
            SkillKind::PullLeft | SkillKind::PushLeft => &self.palms.left,
        }
    }

    /// Whether `boxed` at `palm` clears the table at the start and after `t`.
    pub fn clear_both(&self, boxed: &PalmBox, palm: &Isometry3<f64>, t: &Isometry3<f64>) -> bool {
        let c = self.config.clearance_m;
        boxed.clear(palm, c) && boxed.clear(&(t * palm), c)
    }
}
