//! One decoded draw turned into skill parameters, and what a job turns its draws with.

use nalgebra::{Isometry3, Point3};

use crate::candidate::Draw;
use crate::geometry::{ObjectFaces, PalmBoxes};

/// One draw turned into skill parameters, before the wire form.
pub(super) struct Proposal {
    /// The palms and the subgoal or mask.
    pub draw: Draw,
    /// Lower is better: how far the draw's own subgoal is from a given T (0 without one).
    pub disagreement: f64,
}

/// What one batch of draws is turned into proposals with: the sampler's palm boxes and
/// settings, the job's cloud (in the right arm's world) and its subgoal, if fixed.
pub(super) struct Proposer<'a> {
    /// Both palms' boxes.
    pub palms: &'a PalmBoxes,
    /// Least height of a palm box above the table at the start and the goal (m).
    pub clearance_m: f64,
    /// Points of a grasp mask.
    pub top_k: usize,
    /// The cloud.
    pub seen: &'a [Point3<f64>],
    /// Its faces, when grasp palms and masks are snapped onto them.
    pub faces: Option<&'a ObjectFaces>,
    /// The cloud's centroid as the decoder took it.
    pub centroid: [f32; 3],
    /// The same centroid as a point.
    pub c: Point3<f64>,
    /// The cloud's highest z (m).
    pub top_z: f64,
    /// The transformation to go (a skeleton's last step).
    pub to_go: Option<Isometry3<f64>>,
    /// Which points the transformation to go puts on the table.
    pub on_table: Option<&'a [bool]>,
    /// The model's length unit (m).
    pub length_scale_m: f32,
}
