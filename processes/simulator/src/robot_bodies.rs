//! The robot's links as rapier bodies: one kinematic position-based body per moving link with
//! collision geometry (a fixed body for links that never move), posed from forward kinematics.

use cloud::convert::iso_to_pose;
use nalgebra::{Isometry3, Vector3};
use rapier3d::prelude::{
    CoefficientCombineRule, ColliderBuilder, ColliderHandle, PhysicsWorld, RigidBodyBuilder,
    RigidBodyHandle,
};
use shared_types::Pose7;
use shared_types::messages::{BodyDesc, BodyShapeKind};

use robot::{Arm, LinkShape, LinkTree};

/// Surface material of the robot's colliders.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RobotMaterial {
    /// Friction of the palms (combined by multiplication).
    pub palm_friction: f64,
    /// Friction of every other link.
    pub link_friction: f64,
}

/// A link with collision geometry and its rapier handles.
#[derive(Debug, Clone)]
struct LinkBody {
    link: usize,
    body: RigidBodyHandle,
    moves: bool,
}

/// The rapier side of the robot: bodies, colliders and the palm colliders.
#[derive(Debug, Clone)]
pub struct RobotBodySet {
    bodies: Vec<LinkBody>,
    palms: [ColliderHandle; 2],
    n_collisions: usize,
}

impl RobotBodySet {
    /// Inserts the robot into `world`, posed by `link_poses` (from [`LinkTree::link_poses`]).
    pub fn insert(
        world: &mut PhysicsWorld,
        model: &LinkTree,
        link_poses: &[Isometry3<f64>],
        material: RobotMaterial,
    ) -> RobotBodySet {
        let mut bodies = Vec::new();
        let mut palms = [ColliderHandle::invalid(); 2];
        let mut n_collisions = 0;
        for (i, link) in model.links().iter().enumerate() {
            if link.collisions.is_empty() {
                continue;
            }
            let builder = if link.moves {
                RigidBodyBuilder::kinematic_position_based()
            } else {
                RigidBodyBuilder::fixed()
            };
            let body = world.insert_body(builder.pose(iso_to_pose(&link_poses[i])));
            let palm_of = Arm::BOTH.into_iter().find(|a| model.palm_link(*a) == i);
            let friction = if palm_of.is_some() {
                material.palm_friction
            } else {
                material.link_friction
            };
            for c in &link.collisions {
                let builder = match c.shape {
                    LinkShape::Capsule {
                        radius,
                        half_length,
                    } => ColliderBuilder::capsule_z(half_length as f32, radius as f32),
                    LinkShape::Cuboid { half_extents: h } => {
                        ColliderBuilder::cuboid(h.x as f32, h.y as f32, h.z as f32)
                    }
                };
                let handle = world.insert_collider(
                    builder
                        .position(iso_to_pose(&c.origin))
                        .friction(friction as f32)
                        .friction_combine_rule(CoefficientCombineRule::Multiply)
                        .restitution(0.0),
                    Some(body),
                );
                if let Some(arm) = palm_of {
                    // The palm is one box; if a URDF gives it several, the first one counts.
                    if palms[arm as usize] == ColliderHandle::invalid() {
                        palms[arm as usize] = handle;
                    }
                }
                n_collisions += 1;
            }
            bodies.push(LinkBody {
                link: i,
                body,
                moves: link.moves,
            });
        }
        RobotBodySet {
            bodies,
            palms,
            n_collisions,
        }
    }

    /// Collision primitives of the robot (bodies in a `SceneState`).
    pub fn collision_count(&self) -> usize {
        self.n_collisions
    }

    /// The palm collider of an arm (`ColliderHandle::invalid()` if its palm link has no geometry).
    pub fn palm_collider(&self, arm: Arm) -> ColliderHandle {
        self.palms[arm as usize]
    }

    /// Moves every link to `link_poses` at once, without sweeping through what lies between.
    pub fn teleport(&self, world: &mut PhysicsWorld, link_poses: &[Isometry3<f64>]) {
        for b in self.bodies.iter().filter(|b| b.moves) {
            if let Some(rb) = world.bodies.get_mut(b.body) {
                rb.set_position(iso_to_pose(&link_poses[b.link]), true);
            }
        }
    }

    /// Sets where every moving link must be at the end of the next physics step.
    pub fn drive(&self, world: &mut PhysicsWorld, link_poses: &[Isometry3<f64>]) {
        for b in self.bodies.iter().filter(|b| b.moves) {
            if let Some(rb) = world.bodies.get_mut(b.body) {
                rb.set_next_kinematic_position(iso_to_pose(&link_poses[b.link]));
            }
        }
    }

    /// Scene descriptions of every collision primitive at `link_poses`, ids from `first_id` on,
    /// in the model's link order.
    pub fn body_descs(
        &self,
        model: &LinkTree,
        link_poses: &[Isometry3<f64>],
        first_id: u32,
    ) -> Vec<BodyDesc> {
        let mut out = Vec::with_capacity(self.n_collisions);
        for b in &self.bodies {
            for c in &model.links()[b.link].collisions {
                let (kind, params) = match c.shape {
                    LinkShape::Capsule {
                        radius,
                        half_length,
                    } => (
                        BodyShapeKind::Capsule,
                        Vector3::new(radius, half_length, 0.0),
                    ),
                    LinkShape::Cuboid { half_extents } => (BodyShapeKind::Cuboid, half_extents),
                };
                out.push(BodyDesc {
                    body_id: first_id + out.len() as u32,
                    kind: kind as u32,
                    params: [params.x, params.y, params.z],
                    pose: Pose7::from_isometry(&(link_poses[b.link] * c.origin)),
                });
            }
        }
        out
    }
}
