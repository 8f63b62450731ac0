//! Start states of data generation (`docs/architecture.md` §5): an object of a split (a cuboid of
//! the split's sizes, or a draw of another family) in one of its stable poses (drawn by
//! probability), at a random yaw and xy in the skill's region.

use nalgebra::{Isometry3, Translation3, UnitQuaternion, Vector3};
use rand::Rng;
use shapes::ObjectSource;
use shared_types::ObjectShape;
use shared_types::config::ObjectConfig;

use dataset::split::{Split, sample_size};

/// The region a skill starts in (`[regions]` of the config).
pub type SkillRegion = shared_types::config::Region;

/// A centroid drawn uniformly from the region's x and y ranges.
pub fn sample_xy<R: Rng + ?Sized>(region: &SkillRegion, rng: &mut R) -> (f64, f64) {
    (
        rng.random_range(region.x_m.0..=region.x_m.1),
        rng.random_range(region.y_m.0..=region.y_m.1),
    )
}

/// An object and where it is placed before settling.
#[derive(Debug, Clone, PartialEq)]
pub struct StartState {
    /// The object (a cuboid in data generation).
    pub shape: ObjectShape,
    /// Its edges, or its bounding box's for other shapes (m).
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
        let rest = pick_pose(&simulator::stable_poses(&shape), rng)?;
        Some(StartState::placed(shape, dims, &rest, region, rng))
    }

    /// Draws a start state of an object of `objects` (a family drawn uniformly) of `split`:
    /// cuboids alone are [`StartState::sample`]; another family is drawn until an object of the
    /// split comes (at most [`shapes::source::SPLIT_DRAWS`] draws; `None` if none does, e.g.
    /// training objects of a held-out family); a user's mesh is itself every time.
    pub fn sample_of<R: Rng + ?Sized>(
        objects: &ObjectSource,
        region: &SkillRegion,
        split: Split,
        object: &ObjectConfig,
        rng: &mut R,
    ) -> Option<StartState> {
        if objects.is_cuboids() {
            return StartState::sample(region, split, object, rng);
        }
        let index = rng.random_range(0..objects.len().max(1));
        let (_, shape) = objects.draw_from(index, split, rng)?;
        let rest = pick_pose(&simulator::stable_poses(&shape), rng)?;
        let dims = shapes::extents(&shape);
        Some(StartState::placed(shape, dims, &rest, region, rng))
    }

    /// `shape` (edges or bounding box `dims`) resting as `rest` (a stable pose at the origin),
    /// turned by a yaw drawn from the region's range and moved to an xy drawn from it.
    pub fn placed<R: Rng + ?Sized>(
        shape: ObjectShape,
        dims: [f64; 3],
        rest: &Isometry3<f64>,
        region: &SkillRegion,
        rng: &mut R,
    ) -> StartState {
        let yaw = rng.random_range(-region.yaw_rad..=region.yaw_rad);
        let (x, y) = sample_xy(region, rng);
        let pose = Translation3::new(x, y, 0.0)
            * UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
            * rest;
        StartState { shape, dims, pose }
    }
}

/// A stable pose drawn by its probability (the last one if rounding leaves some mass over).
fn pick_pose<R: Rng + ?Sized>(
    poses: &[simulator::StablePose],
    rng: &mut R,
) -> Option<Isometry3<f64>> {
    let mut pick = rng.random_range(0.0..1.0);
    for p in poses {
        if pick < p.probability {
            return Some(p.pose);
        }
        pick -= p.probability;
    }
    poses.last().map(|p| p.pose)
}
