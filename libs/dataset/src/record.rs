//! One training record: a successful skill execution seen through the camera.

use nalgebra::{Isometry3, Point3};
use shared_types::Pose7;
use shared_types::messages::{Point3f, SkillKind};

/// Height below which a point counts as touching the table after the subgoal (m).
pub const MASK_HEIGHT_M: f64 = 0.01;

/// One record (`docs/architecture.md` §7), every pose in the world frame.
#[derive(Debug, Clone, PartialEq)]
pub struct Record {
    /// The skill.
    pub skill: SkillKind,
    /// The downsampled object cloud at the start (farthest-point sampled).
    pub points: Vec<Point3f>,
    /// The full fused object cloud at the start.
    pub full_points: Vec<Point3f>,
    /// Per point of `points`: whether it ends within [`MASK_HEIGHT_M`] of the table after `transform`.
    pub mask: Vec<bool>,
    /// Right palm contact pose at the start (`None` when the skill does not use it).
    pub palm_right: Option<Pose7>,
    /// Left palm contact pose at the start (`None` when the skill does not use it).
    pub palm_left: Option<Pose7>,
    /// The subgoal transform T (object_end = T · object_start).
    pub transform: Pose7,
    /// Cuboid edges along the object's x, y, z axes (m).
    pub dims: [f64; 3],
    /// The object's settled start pose (origin at its centroid).
    pub start_pose: Pose7,
    /// Index of the start state (records sharing it share the clouds).
    pub start_id: u64,
}

/// The table-contact mask of `points` after the world-frame transform `t`: `z(T·p) < height_m`.
pub fn table_mask(points: &[Point3f], t: &Isometry3<f64>, height_m: f64) -> Vec<bool> {
    points
        .iter()
        .map(|p| (t * Point3::from(p)).z < height_m)
        .collect()
}

/// A palm's seven numbers (`[x, y, z, qx, qy, qz, qw]`, see [`Pose7`]), zeros for an unused
/// palm.
pub fn palm_to_7(palm: &Option<Pose7>) -> [f64; 7] {
    palm.map_or([0.0; 7], <[f64; 7]>::from)
}

/// The palm of seven numbers: `None` for all zeros.
pub fn palm_from_7(v: &[f64; 7]) -> Option<Pose7> {
    if v.iter().all(|x| *x == 0.0) {
        None
    } else {
        Some(Pose7::from(*v))
    }
}

impl Record {
    /// The mask recomputed from `transform` and `points`.
    pub fn recomputed_mask(&self) -> Vec<bool> {
        table_mask(&self.points, &self.transform.to_isometry(), MASK_HEIGHT_M)
    }

    /// The palm poses the skill uses, `(right, left)`.
    pub fn expected_palms(skill: SkillKind) -> (bool, bool) {
        match skill {
            SkillKind::PullRight | SkillKind::PushRight => (true, false),
            SkillKind::PullLeft | SkillKind::PushLeft => (false, true),
            SkillKind::Grasp => (true, true),
        }
    }
}
