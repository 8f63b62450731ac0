//! The robot as a tree of links, every link posed from both arms' joints: what the simulator
//! turns into physics bodies. Built from the same URDF parse as the arm chains
//! ([`crate::RobotModel`]); a test pins that both give the same link and tip poses.
//!
//! Poses follow the URDF convention: a child link's frame is `parent · (origin(xyz, rpy) ·
//! rot(axis, q))`, with `R(rpy) = Rz(yaw) · Ry(pitch) · Rx(roll)`. The tree keeps this exact
//! arithmetic (not the chain's) so that physics replays the same trajectories bit for bit.

use std::collections::HashMap;

use nalgebra::{Isometry3, Translation3, Unit, UnitQuaternion, Vector3};
use urdf_rs::{Geometry, JointType};

use crate::DOF;
use crate::arm::{Arm, RobotError};
use crate::chain::LinkShape;

/// Joint values of one arm (rad), in chain order, as plain numbers (the wire form).
pub type ArmJoints = [f64; DOF];

/// One collision primitive attached to a link.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkCollision {
    /// Pose of the primitive's centre in the link frame.
    pub origin: Isometry3<f64>,
    /// The primitive.
    pub shape: LinkShape,
}

/// A link of the model with the joint that attaches it to its parent.
#[derive(Debug, Clone, PartialEq)]
pub struct TreeLink {
    /// URDF link name.
    pub name: String,
    /// Index of the parent link (links are stored parents first); `None` for the root.
    pub parent: Option<usize>,
    /// Origin of the parent joint (identity for the root).
    pub joint_origin: Isometry3<f64>,
    /// Axis of the parent joint, in the joint frame.
    pub joint_axis: Unit<Vector3<f64>>,
    /// Which arm joint drives the parent joint; `None` for joints held fixed.
    pub dof: Option<(Arm, usize)>,
    /// Whether the link's pose depends on some arm joint.
    pub moves: bool,
    /// Collision primitives.
    pub collisions: Vec<LinkCollision>,
}

/// The robot's kinematic tree, parsed from URDF.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkTree {
    links: Vec<TreeLink>,
    palm: [usize; 2],
    tip: [usize; 2],
}

impl LinkTree {
    /// The tree of a parsed URDF. Joints other than the 14 arm joints are held at zero.
    pub fn from_urdf(robot: &urdf_rs::Robot) -> Result<LinkTree, RobotError> {
        let joint_by_name: HashMap<&str, &urdf_rs::Joint> =
            robot.joints.iter().map(|j| (j.name.as_str(), j)).collect();
        let link_by_name: HashMap<&str, &urdf_rs::Link> =
            robot.links.iter().map(|l| (l.name.as_str(), l)).collect();
        for j in &robot.joints {
            for end in [&j.parent.link, &j.child.link] {
                if !link_by_name.contains_key(end.as_str()) {
                    return Err(structure(format!(
                        "joint {:?} names unknown link {end:?}",
                        j.name
                    )));
                }
            }
        }
        let arms = ArmJointNames::find(&joint_by_name)?;
        let (parent_joint, root) = parent_joints(robot)?;

        // Breadth-first from the root, so parents come before children.
        let mut links: Vec<TreeLink> = Vec::with_capacity(robot.links.len());
        let mut index: HashMap<String, usize> = HashMap::new();
        let mut queue = std::collections::VecDeque::from([root]);
        while let Some(name) = queue.pop_front() {
            let link = tree_link(
                name,
                parent_joint.get(name).copied(),
                link_by_name[name],
                &arms.dof_of_joint,
                &links,
                &index,
            )?;
            index.insert(name.to_string(), links.len());
            links.push(link);
            queue.extend(
                robot
                    .joints
                    .iter()
                    .filter(|j| j.parent.link == name)
                    .map(|j| j.child.link.as_str()),
            );
        }
        // Every link has at most one parent joint, so a link missed here sits on a joint cycle.
        if links.len() != robot.links.len() {
            return Err(structure(format!(
                "{} links are not connected to the root {root:?}",
                robot.links.len() - links.len()
            )));
        }
        let palm = [index[&arms.palm[0]], index[&arms.palm[1]]];
        let tip = [index[&arms.tip[0]], index[&arms.tip[1]]];
        Ok(LinkTree { links, palm, tip })
    }

    /// The links, parents before children.
    pub fn links(&self) -> &[TreeLink] {
        &self.links
    }

    /// Index of an arm's palm link (the link carrying the palm box).
    pub fn palm_link(&self, arm: Arm) -> usize {
        self.palm[arm as usize]
    }

    /// Index of an arm's tip link (the centre of the palm's contact face).
    pub fn tip_link(&self, arm: Arm) -> usize {
        self.tip[arm as usize]
    }

    /// World poses of every link (same order as [`Self::links`]) for the given arm joints.
    pub fn link_poses(&self, right: &ArmJoints, left: &ArmJoints) -> Vec<Isometry3<f64>> {
        let mut poses: Vec<Isometry3<f64>> = Vec::with_capacity(self.links.len());
        for link in &self.links {
            let q = match link.dof {
                Some((Arm::Right, k)) => right[k],
                Some((Arm::Left, k)) => left[k],
                None => 0.0,
            };
            let local = link.joint_origin * UnitQuaternion::from_axis_angle(&link.joint_axis, q);
            // Parents precede children, so the parent's pose is already there.
            let pose = match link.parent {
                Some(p) => poses[p] * local,
                None => local,
            };
            poses.push(pose);
        }
        poses
    }

    /// World pose of an arm's tip frame (palm contact face centre; its y axis is the face normal).
    pub fn tip_pose(&self, arm: Arm, right: &ArmJoints, left: &ArmJoints) -> Isometry3<f64> {
        self.link_poses(right, left)[self.tip_link(arm)]
    }
}

/// A structural error of the URDF.
fn structure(reason: String) -> RobotError {
    RobotError::Structure { reason }
}

/// The arms' joints found in a URDF: which arm joint each driving joint is, and the palm and
/// tip link of each arm.
struct ArmJointNames<'a> {
    dof_of_joint: HashMap<&'a str, (Arm, usize)>,
    palm: [String; 2],
    tip: [String; 2],
}

impl<'a> ArmJointNames<'a> {
    /// Checks the arm joints exist, are revolute, and are chained child → parent in order,
    /// ending in the palm and the tip joint.
    fn find(
        joint_by_name: &HashMap<&str, &'a urdf_rs::Joint>,
    ) -> Result<ArmJointNames<'a>, RobotError> {
        let mut dof_of_joint: HashMap<&str, (Arm, usize)> = HashMap::new();
        let mut palm_names = [String::new(), String::new()];
        let mut tip_names = [String::new(), String::new()];
        for arm in Arm::BOTH {
            let mut prev_child: Option<&str> = None;
            for k in 0..DOF {
                let name = arm.joint_name(k);
                let j = joint_by_name
                    .get(name.as_str())
                    .ok_or(RobotError::Missing {
                        kind: "joint",
                        name: name.clone(),
                    })?;
                if !matches!(j.joint_type, JointType::Revolute | JointType::Continuous) {
                    return Err(structure(format!(
                        "arm joint {name:?} is {:?}, expected revolute",
                        j.joint_type
                    )));
                }
                check_chain(&name, &j.parent.link, prev_child)?;
                prev_child = Some(j.child.link.as_str());
                dof_of_joint.insert(j.name.as_str(), (arm, k));
            }
            for (fixed, out) in [("palm", &mut palm_names), ("tip", &mut tip_names)] {
                let name = format!("yumi_{fixed}_joint_{}", arm.suffix());
                let j = joint_by_name
                    .get(name.as_str())
                    .ok_or(RobotError::Missing {
                        kind: "joint",
                        name: name.clone(),
                    })?;
                check_chain(&name, &j.parent.link, prev_child)?;
                prev_child = Some(j.child.link.as_str());
                out[arm as usize] = j.child.link.clone();
            }
        }
        Ok(ArmJointNames {
            dof_of_joint,
            palm: palm_names,
            tip: tip_names,
        })
    }
}

/// Each link's parent joint, and the root: the one link no joint has as its child.
fn parent_joints(
    robot: &urdf_rs::Robot,
) -> Result<(HashMap<&str, &urdf_rs::Joint>, &str), RobotError> {
    let mut parent_joint: HashMap<&str, &urdf_rs::Joint> = HashMap::new();
    for j in &robot.joints {
        if parent_joint.insert(j.child.link.as_str(), j).is_some() {
            return Err(structure(format!(
                "link {:?} is the child of two joints",
                j.child.link
            )));
        }
    }
    let roots: Vec<&str> = robot
        .links
        .iter()
        .map(|l| l.name.as_str())
        .filter(|n| !parent_joint.contains_key(n))
        .collect();
    let [root] = roots[..] else {
        return Err(structure(format!(
            "expected one root link, found {roots:?}"
        )));
    };
    Ok((parent_joint, root))
}

/// The tree link `name` (the URDF `link`) attached by `joint` (`None` for the root) to a parent
/// already in `links` at its place in `index`.
fn tree_link(
    name: &str,
    joint: Option<&urdf_rs::Joint>,
    link: &urdf_rs::Link,
    dof_of_joint: &HashMap<&str, (Arm, usize)>,
    links: &[TreeLink],
    index: &HashMap<String, usize>,
) -> Result<TreeLink, RobotError> {
    let (parent, joint_origin, joint_axis, dof, parent_moves) = match joint {
        None => (None, Isometry3::identity(), Vector3::z_axis(), None, false),
        Some(j) => {
            let p = index[j.parent.link.as_str()];
            let [ax, ay, az] = j.axis.xyz.0;
            let axis = Unit::try_new(Vector3::new(ax, ay, az), 1e-9)
                .ok_or_else(|| structure(format!("joint {:?} has a zero axis", j.name)))?;
            (
                Some(p),
                urdf_pose(&j.origin),
                axis,
                dof_of_joint.get(j.name.as_str()).copied(),
                links[p].moves,
            )
        }
    };
    let collisions = link
        .collision
        .iter()
        .map(|c| {
            Ok(LinkCollision {
                origin: urdf_pose(&c.origin),
                shape: collision_shape(name, &c.geometry)?,
            })
        })
        .collect::<Result<Vec<_>, RobotError>>()?;
    Ok(TreeLink {
        name: name.to_string(),
        parent,
        joint_origin,
        joint_axis,
        dof,
        moves: parent_moves || dof.is_some(),
        collisions,
    })
}

fn check_chain(joint: &str, parent: &str, expected: Option<&str>) -> Result<(), RobotError> {
    match expected {
        Some(e) if e != parent => Err(RobotError::Structure {
            reason: format!(
                "joint {joint:?} hangs from link {parent:?}, expected the previous joint's child {e:?}"
            ),
        }),
        _ => Ok(()),
    }
}

/// A URDF origin as an isometry: `R = Rz(yaw) · Ry(pitch) · Rx(roll)`.
fn urdf_pose(p: &urdf_rs::Pose) -> Isometry3<f64> {
    let [x, y, z] = p.xyz.0;
    let [roll, pitch, yaw] = p.rpy.0;
    let r = UnitQuaternion::from_axis_angle(&Vector3::z_axis(), yaw)
        * UnitQuaternion::from_axis_angle(&Vector3::y_axis(), pitch)
        * UnitQuaternion::from_axis_angle(&Vector3::x_axis(), roll);
    Isometry3::from_parts(Translation3::new(x, y, z), r)
}

fn collision_shape(link: &str, g: &Geometry) -> Result<LinkShape, RobotError> {
    let unsupported = |kind| RobotError::UnsupportedGeometry {
        link: link.to_string(),
        kind,
    };
    let shape = match g {
        Geometry::Box { size } => {
            let [x, y, z] = size.0;
            LinkShape::Cuboid {
                half_extents: Vector3::new(x, y, z) / 2.0,
            }
        }
        Geometry::Capsule { radius, length } => LinkShape::Capsule {
            radius: *radius,
            half_length: length / 2.0,
        },
        Geometry::Sphere { radius } => LinkShape::Capsule {
            radius: *radius,
            half_length: 0.0,
        },
        Geometry::Cylinder { .. } => return Err(unsupported("cylinder")),
        Geometry::Mesh { .. } => return Err(unsupported("mesh")),
    };
    let ok = match shape {
        LinkShape::Cuboid { half_extents } => {
            half_extents.iter().all(|v| v.is_finite() && *v > 0.0)
        }
        LinkShape::Capsule {
            radius,
            half_length,
        } => radius.is_finite() && radius > 0.0 && half_length.is_finite() && half_length >= 0.0,
    };
    if !ok {
        return Err(RobotError::Structure {
            reason: format!("link {link:?} has a collision primitive of non-positive size"),
        });
    }
    Ok(shape)
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::config::Config;

    fn model() -> (LinkTree, Config) {
        let config = Config::default_config();
        let model = crate::RobotModel::from_urdf(&config.robot_urdf().unwrap()).unwrap();
        (model.tree().clone(), config)
    }

    #[test]
    fn the_tree_and_the_chains_agree_on_every_link_and_tip() {
        use rand::{Rng, SeedableRng};
        let model = crate::RobotModel::bundled().unwrap();
        let tree = model.tree();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        for _ in 0..200 {
            let mut q = [[0.0; DOF]; 2];
            for (arm, q) in Arm::BOTH.into_iter().zip(q.iter_mut()) {
                let chain = model.arm(arm);
                for (k, v) in q.iter_mut().enumerate() {
                    *v = rng.random_range(chain.joints[k].lower..=chain.joints[k].upper);
                }
            }
            let poses = tree.link_poses(&q[0], &q[1]);
            for (arm, qa) in Arm::BOTH.into_iter().zip(q.iter()) {
                let chain = model.arm(arm);
                let joints = crate::Joints::from_column_slice(qa);
                let near = |a: &Isometry3<f64>, b: &Isometry3<f64>| {
                    (a.translation.vector - b.translation.vector).norm() < 1e-12
                        && a.rotation.angle_to(&b.rotation) < 1e-12
                };
                let tip = tree.tip_pose(arm, &q[0], &q[1]);
                assert!(near(&tip, &chain.fk(&joints)), "{arm:?} tip");
                let frames = chain.link_frames(&joints);
                for (k, frame) in frames.iter().enumerate() {
                    let link = tree
                        .links()
                        .iter()
                        .position(|l| l.dof == Some((arm, k)))
                        .unwrap();
                    assert!(near(&poses[link], frame), "{arm:?} link {k}");
                }
            }
        }
    }

    #[test]
    fn rpy_follows_the_urdf_convention() {
        let p = urdf_rs::Pose {
            xyz: urdf_rs::Vec3([0.0; 3]),
            rpy: urdf_rs::Vec3([0.3, -0.5, 1.1]),
        };
        let r = urdf_pose(&p).rotation;
        let (roll, pitch, yaw) = r.euler_angles(); // nalgebra: Rz(yaw)·Ry(pitch)·Rx(roll)
        assert!(
            (roll - 0.3).abs() < 1e-12 && (pitch + 0.5).abs() < 1e-12 && (yaw - 1.1).abs() < 1e-12
        );
        // Rx(π/2) maps y onto z.
        let q = urdf_pose(&urdf_rs::Pose {
            xyz: urdf_rs::Vec3([0.0; 3]),
            rpy: urdf_rs::Vec3([std::f64::consts::FRAC_PI_2, 0.0, 0.0]),
        });
        assert!((q * Vector3::y() - Vector3::z()).norm() < 1e-12);
    }

    #[test]
    fn parses_both_chains_and_collisions() {
        let (m, _) = model();
        let dofs: Vec<_> = m.links().iter().filter_map(|l| l.dof).collect();
        assert_eq!(dofs.len(), 14);
        assert_eq!(m.links()[m.palm_link(Arm::Right)].name, "yumi_palm_r");
        assert_eq!(m.links()[m.tip_link(Arm::Left)].name, "yumi_tip_l");
        let palm = &m.links()[m.palm_link(Arm::Left)];
        assert!(palm.moves);
        assert!(matches!(
            palm.collisions[..],
            [LinkCollision {
                shape: LinkShape::Cuboid { .. },
                ..
            }]
        ));
        assert_eq!(m.links()[0].name, "yumi_body");
        assert!(!m.links()[0].moves);
        let n_collisions: usize = m.links().iter().map(|l| l.collisions.len()).sum();
        assert_eq!(n_collisions, 1 + 2 * (6 + 1));
    }

    #[test]
    fn home_tips_are_finite_in_front_of_the_body_and_above_the_table() {
        let (m, c) = model();
        let (qr, ql) = (c.robot.home_right, c.robot.home_left);
        let poses = m.link_poses(&qr, &ql);
        assert!(
            poses
                .iter()
                .all(|p| p.translation.vector.iter().all(|v| v.is_finite()))
        );
        for arm in Arm::BOTH {
            let tip = m.tip_pose(arm, &qr, &ql);
            let palm = poses[m.palm_link(arm)];
            println!(
                "{arm:?}: tip {:?} palm {:?}",
                tip.translation.vector, palm.translation.vector
            );
            assert!(
                tip.translation.x > 0.0 && tip.translation.z > 0.0,
                "{arm:?} tip at {:?}",
                tip.translation
            );
            assert!(
                palm.translation.x > 0.0 && palm.translation.z > 0.0,
                "{arm:?} palm at {:?}",
                palm.translation
            );
        }
        // The arms mirror each other about y = 0 (roughly: the numbers differ slightly).
        let (r, l) = (
            m.tip_pose(Arm::Right, &qr, &ql),
            m.tip_pose(Arm::Left, &qr, &ql),
        );
        assert!(
            r.translation.y < 0.0 && l.translation.y > 0.0,
            "{r:?} {l:?}"
        );
    }

    #[test]
    fn joint_moves_only_its_descendants() {
        let (m, c) = model();
        let (qr, ql) = (c.robot.home_right, c.robot.home_left);
        let mut qr2 = qr;
        qr2[4] += 0.5;
        let a = m.link_poses(&qr, &ql);
        let b = m.link_poses(&qr2, &ql);
        assert!(
            (a[m.tip_link(Arm::Left)].translation.vector
                - b[m.tip_link(Arm::Left)].translation.vector)
                .norm()
                < 1e-15
        );
        assert!(
            (a[m.tip_link(Arm::Right)].translation.vector
                - b[m.tip_link(Arm::Right)].translation.vector)
                .norm()
                > 1e-3
        );
    }

    #[test]
    fn bad_urdf_is_reported() {
        let e = crate::RobotModel::from_urdf("<robot name='x'><link name=").unwrap_err();
        assert!(matches!(e, RobotError::Urdf(_)), "{e}");
        let text =
            shared_types::config::DEFAULT_URDF.replace("yumi_joint_5_l", "yumi_joint_five_l");
        let e = crate::RobotModel::from_urdf(&text).unwrap_err();
        assert!(e.to_string().contains("yumi_joint_5_l"), "{e}");
        let text = shared_types::config::DEFAULT_URDF.replacen(
            "<geometry><box size=\"0.2 0.3 0.38\"/></geometry>",
            "<geometry><mesh filename=\"body.stl\"/></geometry>",
            1,
        );
        let e = crate::RobotModel::from_urdf(&text).unwrap_err();
        assert!(matches!(e, RobotError::UnsupportedGeometry { .. }), "{e}");
        assert!(!e.to_string().contains('\n'));
    }
}
