//! Start states of data generation (DESIGN §5): a cuboid of a split's size in one of its stable
//! poses (drawn by probability), at a random yaw and xy in the skill's region.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use shared_types::ObjectShape;
use shared_types::config::ObjectConfig;
use shared_types::messages::SkillKind;

use dataset::split::{Split, sample_size};

/// Where a skill's start states lie: centroid x, y ranges and the yaw range (rad, ±).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SkillRegion {
    /// Centroid x range (m).
    pub x_m: (f64, f64),
    /// Centroid y range (m).
    pub y_m: (f64, f64),
    /// Yaw drawn from [−yaw, yaw] (rad).
    pub yaw_rad: f64,
}

impl SkillRegion {
    /// The region of `skill` (DESIGN §5; left-arm pushes mirror the right arm's in y).
    pub fn of(skill: SkillKind) -> SkillRegion {
        use std::f64::consts::{FRAC_PI_2, FRAC_PI_6};
        match skill {
            SkillKind::PullRight | SkillKind::PullLeft => SkillRegion {
                x_m: (0.2, 0.55),
                y_m: (-0.4, 0.4),
                yaw_rad: FRAC_PI_2,
            },
            SkillKind::PushRight => SkillRegion {
                x_m: (0.2, 0.4),
                y_m: (-0.4, 0.0),
                yaw_rad: FRAC_PI_2,
            },
            SkillKind::PushLeft => SkillRegion {
                x_m: (0.2, 0.4),
                y_m: (0.0, 0.4),
                yaw_rad: FRAC_PI_2,
            },
            SkillKind::Grasp => SkillRegion {
                x_m: (0.375, 0.475),
                y_m: (-0.05, 0.05),
                yaw_rad: FRAC_PI_6,
            },
        }
    }

    /// The region with its xy ranges cut to `x_m` × `y_m` (e.g. a skill's precondition);
    /// `None` if nothing is left.
    pub fn within(&self, x_m: (f64, f64), y_m: (f64, f64)) -> Option<SkillRegion> {
        let x = (self.x_m.0.max(x_m.0), self.x_m.1.min(x_m.1));
        let y = (self.y_m.0.max(y_m.0), self.y_m.1.min(y_m.1));
        (x.0 < x.1 && y.0 < y.1).then_some(SkillRegion {
            x_m: x,
            y_m: y,
            yaw_rad: self.yaw_rad,
        })
    }

    /// A uniform point of the region (x, y).
    pub fn sample_xy<R: Rng + ?Sized>(&self, rng: &mut R) -> (f64, f64) {
        (
            rng.random_range(self.x_m.0..=self.x_m.1),
            rng.random_range(self.y_m.0..=self.y_m.1),
        )
    }
}

/// An object and where it is placed before settling.
#[derive(Debug, Clone, PartialEq)]
pub struct StartState {
    /// The cuboid.
    pub shape: ObjectShape,
    /// Its edges (m).
    pub dims: [f64; 3],
    /// The placement: a stable pose at the drawn yaw and xy, resting on z = 0.
    pub pose: Isometry3<f64>,
}

impl StartState {
    /// Draws a start state in `region` with a size of `split`; `None` if the configured edge
    /// range holds no size of the split.
    pub fn sample<R: Rng + ?Sized>(
        region: &SkillRegion,
        split: Split,
        object: &ObjectConfig,
        rng: &mut R,
    ) -> Option<StartState> {
        let dims = sample_size(split, object.min_edge_m, object.max_edge_m, rng)?;
        let shape = ObjectShape::Cuboid { dims };
        let poses = simulator::stable_poses(&shape);
        let mut pick = rng.random_range(0.0..1.0);
        let mut rest = poses.last()?.pose;
        for p in &poses {
            if pick < p.probability {
                rest = p.pose;
                break;
            }
            pick -= p.probability;
        }
        let yaw = rng.random_range(-region.yaw_rad..=region.yaw_rad);
        let (x, y) = region.sample_xy(rng);
        let pose = Translation3::new(x, y, 0.0)
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
            * rest;
        Some(StartState { shape, dims, pose })
    }
}
