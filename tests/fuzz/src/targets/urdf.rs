//! The URDF reader on the bundled robot with mutated text (numbers swapped for edge numbers,
//! tags cut, repeated or spliced). It never panics; a robot it accepts has two seven-joint arms
//! whose tips are finite at the joints' mid-range, and finite collision geometry.

use arbitrary::Unstructured;
use robot::{Joints, LinkShape, RobotModel};
use shared_types::config::DEFAULT_URDF;

use super::{CaseError, FuzzTarget, TargetSpec, ensure};
use crate::mutate::mutate_text;

pub(super) const SPEC: TargetSpec = TargetSpec {
    name: "urdf",
    about: "robot::RobotModel::from_urdf on the mutated bundled URDF",
    build: || Box::new(Urdf),
    test_cases: 1500,
};

struct Urdf;

fn finite_shape(shape: &LinkShape) -> bool {
    match shape {
        LinkShape::Capsule {
            radius,
            half_length,
        } => radius.is_finite() && half_length.is_finite(),
        LinkShape::Cuboid { half_extents } => half_extents.iter().all(|v| v.is_finite()),
    }
}

impl FuzzTarget for Urdf {
    fn case(&mut self, u: &mut Unstructured<'_>) -> Result<(), CaseError> {
        let text = mutate_text(u, DEFAULT_URDF)?;
        let Ok(model) = RobotModel::from_urdf(&text) else {
            return Ok(());
        };
        for arm in [&model.right, &model.left] {
            ensure(arm.joints.len() == 7, || {
                format!("accepted an arm of {} joints", arm.joints.len())
            })?;
            let mid =
                Joints::from_iterator(arm.joints.iter().map(|j| j.lower / 2.0 + j.upper / 2.0));
            let tip = arm.fk(&mid);
            ensure(
                tip.translation.vector.iter().all(|v| v.is_finite())
                    && tip.rotation.coords.iter().all(|v| v.is_finite()),
                || "accepted a robot whose tip is not finite".into(),
            )?;
            ensure(
                arm.geometry.iter().all(|g| {
                    finite_shape(&g.shape)
                        && g.local.translation.vector.iter().all(|v| v.is_finite())
                }),
                || "accepted non-finite collision geometry".into(),
            )?;
        }
        Ok(())
    }
}
