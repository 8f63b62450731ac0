//! Loading the two arm chains and their collision geometry from the URDF.

use std::collections::HashMap;

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};

use crate::arm::{Arm, CHAIN_ORDER, RobotError};
use crate::chain::{ArmChain, ChainJoint, LinkGeometry, LinkShape};
use crate::link_tree::LinkTree;
use crate::{DOF, Joints};

/// The robot from its URDF: both arms as kinematic chains (FK, Jacobian, IK, collision
/// checking) and the whole link tree (the simulator's physics bodies), from one parse.
#[derive(Debug, Clone, PartialEq)]
pub struct RobotModel {
    /// Right arm.
    pub right: ArmChain,
    /// Left arm.
    pub left: ArmChain,
    /// Collision primitives fixed to the body (world frame).
    pub body: Vec<(Isometry3<f64>, LinkShape)>,
    tree: LinkTree,
}

fn origin_iso(o: &urdf_rs::Pose) -> Isometry3<f64> {
    let [r, p, y] = *o.rpy;
    Isometry3::from_parts(
        Translation3::new(o.xyz[0], o.xyz[1], o.xyz[2]),
        UnitQuaternion::from_euler_angles(r, p, y),
    )
}

fn shapes(link: &urdf_rs::Link) -> Vec<(Isometry3<f64>, LinkShape)> {
    link.collision
        .iter()
        .filter_map(|c| {
            let shape = match &c.geometry {
                urdf_rs::Geometry::Capsule { radius, length } => LinkShape::Capsule {
                    radius: *radius,
                    half_length: length / 2.0,
                },
                urdf_rs::Geometry::Box { size } => LinkShape::Cuboid {
                    half_extents: Vector3::new(size[0], size[1], size[2]) / 2.0,
                },
                urdf_rs::Geometry::Cylinder { radius, length } => {
                    // Conservative: a capsule enclosing the cylinder.
                    LinkShape::Capsule {
                        radius: *radius,
                        half_length: length / 2.0,
                    }
                }
                urdf_rs::Geometry::Sphere { radius } => LinkShape::Capsule {
                    radius: *radius,
                    half_length: 0.0,
                },
                urdf_rs::Geometry::Mesh { .. } => return None,
            };
            Some((origin_iso(&c.origin), shape))
        })
        .collect()
}

/// A parsed URDF's joints and links by name.
struct UrdfParts<'a> {
    joints: HashMap<&'a str, &'a urdf_rs::Joint>,
    links: HashMap<&'a str, &'a urdf_rs::Link>,
}

impl<'a> UrdfParts<'a> {
    /// Indexes `robot`'s joints and links.
    fn new(robot: &'a urdf_rs::Robot) -> UrdfParts<'a> {
        UrdfParts {
            joints: robot.joints.iter().map(|j| (j.name.as_str(), j)).collect(),
            links: robot.links.iter().map(|l| (l.name.as_str(), l)).collect(),
        }
    }

    /// The joint `name`.
    fn joint(&self, name: String) -> Result<&'a urdf_rs::Joint, RobotError> {
        self.joints
            .get(name.as_str())
            .copied()
            .ok_or(RobotError::Missing {
                kind: "joint",
                name,
            })
    }

    /// The child link of `joint`.
    fn child(&self, joint: &urdf_rs::Joint) -> Result<&'a urdf_rs::Link, RobotError> {
        self.links
            .get(joint.child.link.as_str())
            .copied()
            .ok_or(RobotError::Missing {
                kind: "link",
                name: joint.child.link.clone(),
            })
    }

    /// The chain of `arm`: its joints in chain order, the tip and the links' geometry (the
    /// palm's posed in the last link's frame).
    fn arm_chain(&self, arm: Arm) -> Result<ArmChain, RobotError> {
        let s = arm.suffix();
        let mut chain_joints = Vec::with_capacity(DOF);
        let mut geometry = Vec::new();
        for (k, id) in CHAIN_ORDER.iter().enumerate() {
            let j = self.joint(format!("yumi_joint_{id}_{s}"))?;
            chain_joints.push(chain_joint(j)?);
            let link = self.child(j)?;
            for (local, shape) in shapes(link) {
                geometry.push(LinkGeometry {
                    link: link.name.clone(),
                    link_index: k,
                    local,
                    shape,
                    is_palm: false,
                });
            }
        }
        let palm_joint = self.joint(format!("yumi_palm_joint_{s}"))?;
        let tip_joint = self.joint(format!("yumi_tip_joint_{s}"))?;
        let palm_origin = origin_iso(&palm_joint.origin);
        let palm = self.child(palm_joint)?;
        for (local, shape) in shapes(palm) {
            geometry.push(LinkGeometry {
                link: palm.name.clone(),
                link_index: DOF - 1,
                local: palm_origin * local,
                shape,
                is_palm: true,
            });
        }
        Ok(ArmChain {
            joints: chain_joints,
            tip: palm_origin * origin_iso(&tip_joint.origin),
            geometry,
        })
    }
}

/// The chain joint of URDF joint `j`, which must be revolute with a non-zero axis, ordered
/// limits and a positive velocity limit.
fn chain_joint(j: &urdf_rs::Joint) -> Result<ChainJoint, RobotError> {
    if !matches!(j.joint_type, urdf_rs::JointType::Revolute) {
        return Err(RobotError::BadJoint {
            name: j.name.clone(),
            reason: "expected revolute".into(),
        });
    }
    let axis = Vector3::new(j.axis.xyz[0], j.axis.xyz[1], j.axis.xyz[2]);
    let axis = Unit::try_new(axis, 1e-9).ok_or_else(|| RobotError::BadJoint {
        name: j.name.clone(),
        reason: "zero axis".into(),
    })?;
    let ordered = j.limit.lower.partial_cmp(&j.limit.upper) == Some(std::cmp::Ordering::Less);
    if !ordered || j.limit.velocity.is_nan() || j.limit.velocity <= 0.0 {
        return Err(RobotError::BadJoint {
            name: j.name.clone(),
            reason: "bad limits".into(),
        });
    }
    Ok(ChainJoint {
        name: j.name.clone(),
        origin: origin_iso(&j.origin),
        axis,
        lower: j.limit.lower,
        upper: j.limit.upper,
        velocity: j.limit.velocity,
    })
}

/// Largest length (m) a URDF origin or collision size may have, and largest joint limit (rad) or
/// axis component: numbers past these are typos, and near `f64::MAX` they overflow to infinity
/// in the forward kinematics.
const URDF_MAX_LENGTH: f64 = 100.0;

/// Checks that every number of `robot` the model uses is finite and within
/// ±[`URDF_MAX_LENGTH`], and every collision size non-negative: a `NaN` origin, an infinite limit
/// or a `1e308` offset would make every pose of the arm `NaN` or infinite.
fn check_numbers(robot: &urdf_rs::Robot) -> Result<(), RobotError> {
    let sane = |v: &[f64]| {
        v.iter()
            .all(|x| x.is_finite() && x.abs() <= URDF_MAX_LENGTH)
    };
    let pose = |o: &urdf_rs::Pose| sane(&o.xyz[..]) && o.rpy.iter().all(|x| x.is_finite());
    for j in &robot.joints {
        let bad = |field| RobotError::NotFinite {
            what: "joint",
            name: j.name.clone(),
            field,
            extra: "",
        };
        if !pose(&j.origin) {
            return Err(bad("origin"));
        }
        if !sane(&j.axis.xyz[..]) {
            return Err(bad("axis"));
        }
        if !sane(&[j.limit.lower, j.limit.upper, j.limit.velocity]) {
            return Err(bad("limit"));
        }
    }
    for l in &robot.links {
        for c in &l.collision {
            let bad = |field, extra| RobotError::NotFinite {
                what: "link",
                name: l.name.clone(),
                field,
                extra,
            };
            if !pose(&c.origin) {
                return Err(bad("origin", ""));
            }
            let sizes: Vec<f64> = match &c.geometry {
                urdf_rs::Geometry::Box { size } => size.to_vec(),
                urdf_rs::Geometry::Cylinder { radius, length }
                | urdf_rs::Geometry::Capsule { radius, length } => vec![*radius, *length],
                urdf_rs::Geometry::Sphere { radius } => vec![*radius],
                urdf_rs::Geometry::Mesh { .. } => Vec::new(),
            };
            if !(sane(&sizes) && sizes.iter().all(|v| *v >= 0.0)) {
                return Err(bad("geometry", " and non-negative"));
            }
        }
    }
    Ok(())
}

impl RobotModel {
    /// Builds the model from URDF text.
    pub fn from_urdf(text: &str) -> Result<RobotModel, RobotError> {
        let robot = urdf_rs::read_from_string(text).map_err(|e| RobotError::Urdf(e.to_string()))?;
        check_numbers(&robot)?;
        let tree = LinkTree::from_urdf(&robot)?;
        let parts = UrdfParts::new(&robot);
        let body = parts
            .links
            .get("yumi_body")
            .map(|l| shapes(l))
            .unwrap_or_default();
        Ok(RobotModel {
            right: parts.arm_chain(Arm::Right)?,
            left: parts.arm_chain(Arm::Left)?,
            body,
            tree,
        })
    }

    /// The bundled robot.
    pub fn bundled() -> Result<RobotModel, RobotError> {
        RobotModel::from_urdf(shared_types::config::DEFAULT_URDF)
    }

    /// The whole link tree (every link posed from both arms' joints).
    pub fn tree(&self) -> &LinkTree {
        &self.tree
    }

    /// One arm's chain.
    pub fn arm(&self, arm: Arm) -> &ArmChain {
        match arm {
            Arm::Right => &self.right,
            Arm::Left => &self.left,
        }
    }
}

/// Parses a joint vector from a slice, checking length and finiteness.
pub fn joints_from_slice(values: &[f64]) -> Result<Joints, String> {
    if values.len() != DOF {
        return Err(format!("expected {DOF} joint values, got {}", values.len()));
    }
    if values.iter().any(|v| !v.is_finite()) {
        return Err("joint values must be finite".into());
    }
    Ok(Joints::from_column_slice(values))
}

#[cfg(test)]
mod tests {
    use super::*;

    pub(crate) fn home(arm: Arm) -> Joints {
        match arm {
            Arm::Right => {
                Joints::from_column_slice(&[0.413, -1.325, -1.040, -0.053, -0.484, 0.841, -1.546])
            }
            Arm::Left => {
                Joints::from_column_slice(&[-0.473, -1.450, 1.091, 0.031, 0.513, 0.77, -1.669])
            }
        }
    }

    #[test]
    fn bundled_urdf_loads_both_arms() {
        let m = RobotModel::bundled().unwrap();
        for arm in [Arm::Right, Arm::Left] {
            let c = m.arm(arm);
            assert_eq!(c.joints.len(), DOF);
            assert!(c.geometry.iter().any(|g| g.is_palm));
            assert_eq!(c.joints[2].name, format!("yumi_joint_7_{}", arm.suffix()));
        }
        assert!(!m.body.is_empty());
    }

    #[test]
    fn fk_at_home_matches_hand_composition() {
        // Hand-composed: base origin, then each joint origin and rotation about z, then the palm
        // tip offset, written out from the published kinematic numbers independently of the URDF parser.
        let m = RobotModel::bundled().unwrap();
        let q = home(Arm::Right);
        let e = |x: f64, y: f64, z: f64, r: f64, p: f64, yaw: f64| {
            Isometry3::from_parts(
                Translation3::new(x, y, z),
                UnitQuaternion::from_euler_angles(r, p, yaw),
            )
        };
        let rz = |a: f64| {
            Isometry3::from_parts(
                Translation3::identity(),
                UnitQuaternion::from_euler_angles(0.0, 0.0, a),
            )
        };
        use std::f64::consts::FRAC_PI_2 as H;
        let origins = [
            e(0.05355, -0.0725, 0.41492, -0.9795, -0.5682, -2.3155),
            e(0.03, 0.0, 0.1, H, 0.0, 0.0),
            e(-0.03, 0.17283, 0.0, -H, 0.0, 0.0),
            e(-0.04188, 0.0, 0.07873, H, -H, 0.0),
            e(0.0405, 0.16461, 0.0, -H, 0.0, 0.0),
            e(-0.027, 0.0, 0.10039, H, 0.0, 0.0),
            e(0.027, 0.029, 0.0, -H, 0.0, 0.0),
        ];
        let mut t = Isometry3::identity();
        for k in 0..DOF {
            t = t * origins[k] * rz(q[k]);
        }
        t *= e(0.0, -0.0714, 0.1434, 0.0, 0.0, 0.0);
        let fk = m.right.fk(&q);
        assert!((fk.translation.vector - t.translation.vector).norm() < 1e-9);
        assert!(fk.rotation.angle_to(&t.rotation) < 1e-9);
        // The palm at home is in front of the body and above the table.
        assert!(
            fk.translation.x > 0.0 && fk.translation.z > 0.0,
            "{:?}",
            fk.translation
        );
    }

    #[test]
    fn jacobian_matches_finite_differences() {
        let m = RobotModel::bundled().unwrap();
        for arm in [Arm::Right, Arm::Left] {
            let c = m.arm(arm);
            let q = home(arm) + Joints::from_element(0.1);
            let (tip, jac) = c.fk_jacobian(&q);
            let h = 1e-7;
            for k in 0..DOF {
                let mut dq = q;
                dq[k] += h;
                let t2 = c.fk(&dq);
                let dp = (t2.translation.vector - tip.translation.vector) / h;
                let dr = (t2.rotation * tip.rotation.inverse()).scaled_axis() / h;
                for r in 0..3 {
                    assert!(
                        (jac[(r, k)] - dp[r]).abs() < 1e-6,
                        "lin {arm:?} j{k} r{r}: {} vs {}",
                        jac[(r, k)],
                        dp[r]
                    );
                    assert!((jac[(r + 3, k)] - dr[r]).abs() < 1e-6, "ang {arm:?} j{k}");
                }
            }
            assert!(c.min_singular_value(&q) > 1e-3);
        }
    }

    #[test]
    fn joint_vectors_are_checked() {
        assert!(joints_from_slice(&[0.0; 6]).is_err());
        assert!(joints_from_slice(&[0.0, 0.0, 0.0, f64::NAN, 0.0, 0.0, 0.0]).is_err());
        assert!(joints_from_slice(&[0.0; 7]).is_ok());
        assert!(RobotModel::from_urdf("<robot name='x'></robot>").is_err());
    }

    /// Issue 14 (found by the `urdf` fuzz target): a NaN origin, an infinite limit, a NaN
    /// capsule or a 1.8e308 m offset loaded, and every tip pose of the arm was NaN or infinite.
    #[test]
    fn non_finite_numbers_and_negative_sizes_are_refused_naming_the_joint_or_link() {
        let urdf = shared_types::config::DEFAULT_URDF;
        for (from, to, names) in [
            (
                r#"xyz="0.05355 -0.0725 0.41492""#,
                r#"xyz="NaN -0.0725 0.41492""#,
                "joint \"yumi_joint_1_r\": origin",
            ),
            (
                r#"lower="-2.94" upper="2.94""#,
                r#"lower="-inf" upper="inf""#,
                "limit",
            ),
            (
                r#"<capsule radius="0.045" length="0.104403"/>"#,
                r#"<capsule radius="NaN" length="0.104403"/>"#,
                "geometry must be finite, within ±100 and non-negative",
            ),
            (
                r#"<capsule radius="0.045" length="0.104403"/>"#,
                r#"<capsule radius="-0.045" length="0.104403"/>"#,
                "geometry",
            ),
            (
                r#"xyz="0.05355 -0.0725 0.41492""#,
                r#"xyz="1.7976931348623157e308 -0.0725 0.41492""#,
                "origin must be finite, within ±100",
            ),
        ] {
            let bad = urdf.replacen(from, to, 1);
            assert_ne!(bad, urdf, "{from}");
            let e = RobotModel::from_urdf(&bad).unwrap_err().to_string();
            assert!(e.contains(names), "{to}: {e}");
        }
    }
}
