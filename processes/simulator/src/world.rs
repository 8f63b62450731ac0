//! The physical truth: a rapier world with the table, the robot (kinematic links driven by joint
//! trajectories) and at most one object.

use std::sync::Arc;

use cloud::convert::{iso_to_pose, pose_to_iso};
use nalgebra::{Isometry3, Vector3};
use rapier3d::parry::mass_properties::MassProperties;
use rapier3d::prelude::{
    CoefficientCombineRule, ColliderBuilder, ColliderHandle, CollisionPipeline, FrictionModel,
    IntegrationParameters, PhysicsPipeline, PhysicsWorld, RigidBodyBuilder, RigidBodyHandle,
    SharedShape, SpringCoefficients, Vector,
};
use shared_types::config::Config;
use shared_types::messages::{
    BodyDesc, BodyShapeKind, ContactSample, JointWaypoint, MAX_SCENE_BODIES, MeshWord, SceneState,
    ShapeDesc,
};
use shared_types::pose::pose_error;
use shared_types::validate::MessageError;
use shared_types::{ObjectShape, Pose7};

use crate::SimError;
use crate::guard::MotionGuard;
use crate::robot_bodies::{RobotBodySet, RobotMaterial};
use crate::trajectory::Trajectory;
use robot::{Arm, ArmJoints, LinkTree, RobotModel};

/// Natural frequency of contacts with fixed bodies (the table), Hz; see [`SimWorld::new`].
pub const TABLE_CONTACT_HZ: f32 = 120.0;

/// Longest settle time accepted by [`SimWorld::reset`] and [`SimWorld::execute`] (s).
pub const MAX_SETTLE_S: f64 = 60.0;

/// What happened while a freshly placed object settled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SettleReport {
    /// The pose the object was placed at.
    pub start: Isometry3<f64>,
    /// Its pose after settling.
    pub settled: Isometry3<f64>,
    /// Distance between the two positions (m).
    pub moved_m: f64,
    /// Rotation angle between the two orientations (rad).
    pub rotated_rad: f64,
}

/// The outcome of executing a trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct ExecutionReport {
    /// Object pose before the first step.
    pub start_pose: Isometry3<f64>,
    /// Object pose after the trajectory and the settle time.
    pub final_pose: Isometry3<f64>,
    /// One sample per physics step.
    pub samples: Vec<ContactSample>,
    /// Largest object speed seen (m/s).
    pub max_object_speed_mps: f64,
    /// Lowest height any point of the object reached over the steps (m; the bottom of its
    /// bounding box, exact for a cuboid): a few tenths of a millimetre below 0 is contact
    /// softness, centimetres below is tunnelling through the table.
    pub lowest_z_m: f64,
}

/// The object in the world and its rapier handles.
#[derive(Debug, Clone)]
struct ObjectBody {
    shape: ObjectShape,
    body: RigidBodyHandle,
    collider: ColliderHandle,
}

/// Material and mass of objects, from the config.
#[derive(Debug, Clone, Copy, PartialEq)]
struct ObjectMaterial {
    mass_kg: f64,
    friction: f64,
    restitution: f64,
}

/// The simulated scene: table, robot, object.
pub struct SimWorld {
    physics: PhysicsWorld,
    model: LinkTree,
    guard: Arc<MotionGuard>,
    robot: RobotBodySet,
    home: (ArmJoints, ArmJoints),
    q: (ArmJoints, ArmJoints),
    table: BodyDesc,
    object_material: ObjectMaterial,
    object: Option<ObjectBody>,
    dt_s: f64,
}

impl std::fmt::Debug for SimWorld {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SimWorld")
            .field("q", &self.q)
            .field(
                "object",
                &self.object.as_ref().map(|o| (&o.shape, self.object_pose())),
            )
            .finish_non_exhaustive()
    }
}

/// A copy of the whole physical state (bodies, colliders, contacts, broad phase, islands) with
/// fresh solver workspaces (rapier keeps only scratch data in its pipelines): stepping the copy
/// does exactly what stepping the original would. Much cheaper than [`SimWorld::new`], which
/// parses the URDF.
impl Clone for SimWorld {
    fn clone(&self) -> Self {
        let p = &self.physics;
        SimWorld {
            physics: PhysicsWorld {
                gravity: p.gravity,
                integration_parameters: p.integration_parameters,
                physics_pipeline: PhysicsPipeline::new(),
                collision_pipeline: CollisionPipeline::new(),
                islands: p.islands.clone(),
                broad_phase: p.broad_phase.clone(),
                narrow_phase: p.narrow_phase.clone(),
                bodies: p.bodies.clone(),
                colliders: p.colliders.clone(),
                impulse_joints: p.impulse_joints.clone(),
                multibody_joints: p.multibody_joints.clone(),
                soft_bodies: p.soft_bodies.clone(),
                ccd_solver: p.ccd_solver.clone(),
            },
            model: self.model.clone(),
            guard: Arc::clone(&self.guard),
            robot: self.robot.clone(),
            home: self.home,
            q: self.q,
            table: self.table,
            object_material: self.object_material,
            object: self.object.clone(),
            dt_s: self.dt_s,
        }
    }
}

impl SimWorld {
    /// The table and the robot at its home configuration, no object.
    pub fn new(config: &Config) -> Result<SimWorld, SimError> {
        let urdf = config
            .robot_urdf()
            .map_err(|source| SimError::UrdfRead { source })?;
        let robot_model = RobotModel::from_urdf(&urdf)?;
        let model = robot_model.tree().clone();
        let guard = Arc::new(MotionGuard::new(robot_model));
        let home = (config.robot.home_right, config.robot.home_left);
        check_joints("robot home configuration", &home.0, &home.1)?;

        let p = &config.physics;
        let mut physics = PhysicsWorld {
            gravity: Vector::new(0.0, 0.0, -p.gravity_mps2 as f32),
            integration_parameters: IntegrationParameters {
                dt: p.dt_s as f32,
                num_solver_iterations: p.solver_iterations,
                // Our objects are a few centimetres: skipping contact updates for pairs that
                // drifted less than the default 5 cm would leave contacts stale.
                contact_recycling: false,
                // One friction constraint per contact point: the default simplified model let a
                // cylinder resting on its cap creep by millimetres.
                friction_model: FrictionModel::Coulomb,
                // Table contacts: a soft contact sinks by g / ω² at rest (69 µm at rapier's 60 Hz
                // default); on a narrow support (a cylinder's side facet) that sinking makes the
                // rest unstable. 120 Hz sinks 17 µm; stiffer contacts jitter at dt = 4 ms.
                static_contact_softness: SpringCoefficients::new(
                    TABLE_CONTACT_HZ,
                    SpringCoefficients::<f32>::contact_static_defaults().damping_ratio,
                ),
                ..IntegrationParameters::default()
            },
            ..PhysicsWorld::default()
        };

        let t = &config.table;
        let half = Vector3::new(
            t.size_xy_m[0] / 2.0,
            t.size_xy_m[1] / 2.0,
            t.thickness_m / 2.0,
        );
        let table_pose = Isometry3::translation(t.center_xy_m[0], t.center_xy_m[1], -half.z);
        physics.insert(
            RigidBodyBuilder::fixed().pose(iso_to_pose(&table_pose)),
            ColliderBuilder::cuboid(half.x as f32, half.y as f32, half.z as f32)
                .friction(t.friction as f32)
                .friction_combine_rule(CoefficientCombineRule::Multiply)
                .restitution(0.0),
        );
        let table = BodyDesc {
            body_id: SceneState::TABLE_ID,
            kind: BodyShapeKind::Cuboid as u32,
            params: [half.x, half.y, half.z],
            pose: Pose7::from_isometry(&table_pose),
        };

        let poses = model.link_poses(&home.0, &home.1);
        // Every robot surface shares the palm friction; only the palms are meant to touch.
        let material = RobotMaterial {
            palm_friction: config.robot.palm_friction,
            link_friction: config.robot.palm_friction,
        };
        let robot = RobotBodySet::insert(&mut physics, &model, &poses, material);
        let count = 1 + robot.collision_count();
        if count > MAX_SCENE_BODIES {
            return Err(SimError::TooManyBodies {
                count,
                max: MAX_SCENE_BODIES,
            });
        }
        let o = &config.object;
        Ok(SimWorld {
            physics,
            model,
            guard,
            robot,
            home,
            q: home,
            table,
            object_material: ObjectMaterial {
                mass_kg: o.mass_kg,
                friction: o.friction,
                restitution: o.restitution,
            },
            object: None,
            dt_s: p.dt_s,
        })
    }

    /// Replaces the object by `shape` at `pose`, puts the arms at home and lets the object settle
    /// under gravity for `settle_s` seconds.
    pub fn reset(
        &mut self,
        shape: &ObjectShape,
        pose: &Isometry3<f64>,
        settle_s: f64,
    ) -> Result<SettleReport, SimError> {
        shape
            .validate()
            .map_err(|source| SimError::InvalidShape { source })?;
        check_pose("object pose", pose)?;
        check_duration("settle time", settle_s)?;
        let (collider_shape, local) =
            object_collider_shape(shape).ok_or_else(|| SimError::InvalidShape {
                source: MessageError::OutOfRange {
                    field: "object.vertices",
                    detail: "vertices span no volume".into(),
                },
            })?;

        if let Some(old) = self.object.take() {
            self.physics.remove_body(old.body);
        }
        self.set_arms_now(self.home.0, self.home.1);

        let m = self.object_material;
        let body = self.physics.insert_body(
            RigidBodyBuilder::dynamic()
                .pose(iso_to_pose(pose))
                .ccd_enabled(true)
                .can_sleep(false),
        );
        let builder = ColliderBuilder::new(collider_shape).position(local);
        // A decomposition's pieces overlap, so their mass properties are not the object's:
        // take a triangle mesh's own (centre of mass and inertia of the closed mesh).
        let builder = match mesh_mass_properties(shape, m.mass_kg) {
            Some(props) => builder.mass_properties(props),
            None => builder.mass(m.mass_kg as f32),
        };
        let collider = self.physics.insert_collider(
            builder
                .friction(m.friction as f32)
                .friction_combine_rule(CoefficientCombineRule::Multiply)
                .restitution(m.restitution as f32),
            Some(body),
        );
        self.object = Some(ObjectBody {
            shape: shape.clone(),
            body,
            collider,
        });

        let start = self.object_pose().unwrap_or(*pose);
        let steps = (settle_s / self.dt()).round() as usize;
        for k in 0..steps {
            self.step((k + 1) as f64 * self.dt())?;
        }
        let settled = self.object_pose().unwrap_or(start);
        let (moved_m, rotated_rad) = pose_error(&start, &settled);
        Ok(SettleReport {
            start,
            settled,
            moved_m,
            rotated_rad,
        })
    }

    /// Plays a joint trajectory with physics, then holds the last waypoint for `settle_after_s`.
    ///
    /// The trajectory must start where the arms are and pass the [`MotionGuard`]'s checks (joint
    /// limits, joint speeds, self-collision); otherwise nothing moves and the error says why
    /// ([`SimError::UnsafeMotion`]). Each physics step records a
    /// [`ContactSample`]: `t_s` is the time since the first waypoint, `step` and `expect_contact`
    /// come from the latest waypoint reached. The arms stay where the trajectory ends.
    pub fn execute(
        &mut self,
        trajectory: &[JointWaypoint],
        settle_after_s: f64,
    ) -> Result<ExecutionReport, SimError> {
        let trajectory = Trajectory::new(trajectory)?;
        self.guard.check_start(&trajectory, &self.q)?;
        self.play(trajectory, settle_after_s)
    }

    /// [`SimWorld::execute`] of a trajectory cut out of a plan (its part around contact): the
    /// arms are put at its first waypoint at once, without a sweep. Joint limits, speeds and
    /// self-collision are checked as for any trajectory. For in-process callers only; the
    /// execute service never jumps.
    pub fn execute_cut(
        &mut self,
        trajectory: &[JointWaypoint],
        settle_after_s: f64,
    ) -> Result<ExecutionReport, SimError> {
        self.play(Trajectory::new(trajectory)?, settle_after_s)
    }

    fn play(
        &mut self,
        trajectory: Trajectory,
        settle_after_s: f64,
    ) -> Result<ExecutionReport, SimError> {
        self.guard.check(&trajectory)?;
        check_duration("settle time after the trajectory", settle_after_s)?;
        let start_pose = self.object_pose().ok_or(SimError::NoObject)?;

        let first = trajectory.first();
        self.set_arms_now(first.q_right, first.q_left);

        let dt = self.dt();
        let steps = ((trajectory.duration_s() + settle_after_s) / dt - 1e-9)
            .ceil()
            .max(0.0) as usize;
        let mut samples = Vec::with_capacity(steps);
        let mut max_speed: f64 = 0.0;
        let mut lowest_z = self.object_bottom_z().unwrap_or(f64::INFINITY);
        for k in 1..=steps {
            let t_s = k as f64 * dt;
            let s = trajectory.sample(t_s);
            self.q = (s.q_right, s.q_left);
            let poses = self.model.link_poses(&s.q_right, &s.q_left);
            self.robot.drive(&mut self.physics, &poses);
            self.step(t_s)?;
            let (pos, speed) = self.object_state().ok_or(SimError::NoObject)?;
            max_speed = max_speed.max(speed);
            lowest_z = lowest_z.min(self.object_bottom_z().unwrap_or(f64::INFINITY));
            samples.push(ContactSample {
                t_s,
                force_right_n: self.palm_force_n(Arm::Right),
                force_left_n: self.palm_force_n(Arm::Left),
                object_pos: [pos.x, pos.y, pos.z],
                step: s.current.step,
                expect_contact: s.current.expect_contact,
            });
        }
        let final_pose = self.object_pose().ok_or(SimError::NoObject)?;
        Ok(ExecutionReport {
            start_pose,
            final_pose,
            samples,
            max_object_speed_mps: max_speed,
            lowest_z_m: lowest_z,
        })
    }

    /// The checks of [`SimWorld::execute`] that do not depend on where the arms are: a request
    /// that fails them is refused before a reset it asks for.
    pub fn check_motion(&self, trajectory: &[JointWaypoint]) -> Result<(), SimError> {
        self.guard.check(&Trajectory::new(trajectory)?)
    }

    /// The object's pose (world frame, origin at its centroid), if there is an object.
    pub fn object_pose(&self) -> Option<Isometry3<f64>> {
        let o = self.object.as_ref()?;
        self.physics
            .bodies
            .get(o.body)
            .map(|b| pose_to_iso(b.position()))
    }

    /// The object's shape, if there is an object.
    pub fn object_shape(&self) -> Option<&ObjectShape> {
        self.object.as_ref().map(|o| &o.shape)
    }

    /// Current joints of the (right, left) arms (rad, chain order).
    pub fn arm_joints(&self) -> ([f64; 7], [f64; 7]) {
        self.q
    }

    /// The robot's link tree (what its physics bodies follow).
    pub fn link_tree(&self) -> &LinkTree {
        &self.model
    }

    /// Writes the object's shape and pose and the bodies (table with id 0, then every robot
    /// collision primitive with ids from 2, at their current poses). The header is left as is;
    /// with no object the object fields are left as they are.
    pub fn scene_state(&self) -> (SceneState, Vec<MeshWord>) {
        let mut out = SceneState::default();
        let mut words = Vec::new();
        if let (Some(shape), Some(pose)) = (self.object_shape(), self.object_pose()) {
            (out.object_shape, words) = ShapeDesc::from_shape(shape);
            out.object_pose = Pose7::from_isometry(&pose);
        }
        let poses = self.model.link_poses(&self.q.0, &self.q.1);
        let robot = self
            .robot
            .body_descs(&self.model, &poses, SceneState::OBJECT_ID + 1);
        out.bodies[0] = self.table;
        // `new` checked that the table and the robot fit.
        let n = (1 + robot.len()).min(MAX_SCENE_BODIES);
        out.bodies[1..n].copy_from_slice(&robot[..n - 1]);
        out.n_bodies = n as u32;
        (out, words)
    }

    /// Physics time step (s).
    pub fn dt(&self) -> f64 {
        self.dt_s
    }

    /// Normal force between an arm's palm and the object during the last step (N): the sum of
    /// the contact normal impulses of the pair divided by the time step.
    pub fn palm_force_n(&self, arm: Arm) -> f64 {
        let Some(o) = &self.object else { return 0.0 };
        let impulse = self
            .physics
            .narrow_phase
            .contact_pair(self.robot.palm_collider(arm), o.collider)
            .map_or(0.0, |pair| pair.total_impulse_magnitude() as f64);
        impulse / self.dt()
    }

    /// Puts the arms at `right`, `left` at once (no sweep).
    fn set_arms_now(&mut self, right: ArmJoints, left: ArmJoints) {
        self.q = (right, left);
        let poses = self.model.link_poses(&right, &left);
        self.robot.teleport(&mut self.physics, &poses);
    }

    /// One physics step; fails if the object's state became non-finite.
    fn step(&mut self, t_s: f64) -> Result<(), SimError> {
        self.physics.step();
        match self.object_state() {
            Some((p, v)) if !(p.iter().all(|c| c.is_finite()) && v.is_finite()) => {
                Err(SimError::Diverged { t_s })
            }
            None if self.object.is_some() => Err(SimError::Diverged { t_s }),
            _ => Ok(()),
        }
    }

    /// The bottom of the object's bounding box (m).
    fn object_bottom_z(&self) -> Option<f64> {
        let o = self.object.as_ref()?;
        let c = self.physics.colliders.get(o.collider)?;
        Some(lowest_z(c.shape(), c.position()))
    }

    /// Object position and speed.
    fn object_state(&self) -> Option<(Vector3<f64>, f64)> {
        let o = self.object.as_ref()?;
        let b = self.physics.bodies.get(o.body)?;
        let t = b.translation();
        Some((
            Vector3::new(t.x as f64, t.y as f64, t.z as f64),
            b.linvel().length() as f64,
        ))
    }
}

/// The lowest height of `shape` at `pose`: exact for convex shapes and compounds of them (the
/// support point straight down), the bottom of the world AABB otherwise. A compound's AABB is
/// its local box turned with it, so for a cylinder lying on its side and rolled about its axis
/// it reaches up to 0.41 r below the cylinder (14 mm for r 3.5 cm), which read as the object
/// sinking into the table.
pub fn lowest_z(shape: &dyn rapier3d::parry::shape::Shape, pose: &rapier3d::math::Pose) -> f64 {
    if let Some(compound) = shape.as_compound() {
        return compound
            .shapes()
            .iter()
            .map(|(local, part)| lowest_z(&**part, &(*pose * *local)))
            .fold(f64::INFINITY, f64::min);
    }
    match shape.as_support_map() {
        Some(convex) => convex.support_point(pose, -Vector::Z).z as f64,
        None => shape.compute_aabb(pose).mins.z as f64,
    }
}

/// Most side facets of a cylinder's side prism (see [`object_collider_shape`]).
pub const CYLINDER_COLLIDER_MAX_SEGMENTS: usize = 64;

/// Narrowest half-width of a side facet of a cylinder's prism (m).
pub const CYLINDER_MIN_FACET_HALF_WIDTH_M: f64 = 0.0015;

/// Side facets of the prism of a cylinder of `radius`: as many as keep each facet at least
/// [`CYLINDER_MIN_FACET_HALF_WIDTH_M`] wide, a multiple of 4 in [16, 64].
pub fn cylinder_collider_segments(radius: f64) -> usize {
    let n = (std::f64::consts::PI * radius / CYLINDER_MIN_FACET_HALF_WIDTH_M / 4.0).floor()
        as usize
        * 4;
    n.clamp(16, CYLINDER_COLLIDER_MAX_SEGMENTS)
}

/// The collision shape of an object and its pose in the object frame.
///
/// Cuboids and meshes use parry's shape as is. A cylinder is a compound of parry's round
/// cylinder and a prism of [`cylinder_collider_segments`] side facets circumscribing it, with
/// facet centres on the object's ±x and ±y directions (so the side pose of
/// [`crate::stable_poses()`] rests on a facet) and its ends recessed by
/// [`CYLINDER_PRISM_RECESS_M`] (so an upright cylinder stands on its round cap). Either shape
/// alone fails at rest: on the round cylinder a cylinder lying on its side rolls away by itself
/// (parry reuses contact points that drift off the lowest line, and nothing resists rolling:
/// 13 cm in 2 s); on the prism, caps drift (parry reads only 4 vertices of a polygonal face) and
/// thin sides rock. The facet edges stand out of the true cylinder by `r·(1/cos(π/n) − 1)`:
/// 95 µm at r = 1.5 cm (n = 28), 41 µm at 3 cm (n = 60), 90 µm at 7.5 cm (n = 64).
pub fn object_collider_shape(shape: &ObjectShape) -> Option<(SharedShape, rapier3d::math::Pose)> {
    match shape {
        ObjectShape::Cylinder { radius, height } => {
            let (cylinder, local) = cloud::shape::parry_shape(shape)?;
            let n = cylinder_collider_segments(*radius);
            // Circumscribed: facet centres touch the cylinder; the ends are recessed so that only
            // the round caps carry a cylinder standing upright.
            let rv = radius / (std::f64::consts::PI / n as f64).cos();
            let hz = height / 2.0 - CYLINDER_PRISM_RECESS_M;
            let mut points = Vec::with_capacity(2 * n);
            for i in 0..n {
                let a = (i as f64 + 0.5) / n as f64 * std::f64::consts::TAU;
                for z in [-hz, hz] {
                    points.push(Vector::new(
                        (rv * a.cos()) as f32,
                        (rv * a.sin()) as f32,
                        z as f32,
                    ));
                }
            }
            let prism = SharedShape::convex_hull(&points)?;
            Some((
                SharedShape::compound(vec![
                    (local, cylinder),
                    (rapier3d::math::Pose::identity(), prism),
                ]),
                rapier3d::math::Pose::identity(),
            ))
        }
        ObjectShape::TriMesh { .. } => cloud::shape::decomposition(shape)
            .map(|compound| (compound, rapier3d::math::Pose::identity())),
        _ => cloud::shape::parry_shape(shape),
    }
}

/// The mass properties of a triangle mesh of `mass_kg` (uniform density; its own, not those of
/// its convex pieces); `None` for other shapes.
pub fn mesh_mass_properties(shape: &ObjectShape, mass_kg: f64) -> Option<MassProperties> {
    let ObjectShape::TriMesh {
        vertices,
        triangles,
    } = shape
    else {
        return None;
    };
    let points: Vec<Vector> = cloud::shape::parry_points(vertices);
    // At unit density the mass is the volume.
    let volume = MassProperties::from_trimesh(1.0, &points, triangles).mass();
    (volume > 0.0)
        .then(|| MassProperties::from_trimesh(mass_kg as f32 / volume, &points, triangles))
}

/// How many convex pieces physics uses for `shape`: one for a convex shape, the decomposition's
/// count for a triangle mesh.
pub fn convex_pieces(shape: &ObjectShape) -> Option<usize> {
    if shape.is_convex() {
        return Some(1);
    }
    let (collider, _) = object_collider_shape(shape)?;
    Some(collider.as_compound().map_or(1, |c| c.shapes().len()))
}

/// How far the ends of a cylinder's side prism stay inside its caps (m).
pub const CYLINDER_PRISM_RECESS_M: f64 = 0.0005;

fn check_pose(what: &'static str, pose: &Isometry3<f64>) -> Result<(), SimError> {
    let q = pose.rotation.quaternion();
    let finite = pose
        .translation
        .vector
        .iter()
        .chain(q.coords.iter())
        .all(|v| v.is_finite());
    if finite {
        Ok(())
    } else {
        Err(SimError::NonFinite { what })
    }
}

fn check_joints(what: &'static str, right: &ArmJoints, left: &ArmJoints) -> Result<(), SimError> {
    if right.iter().chain(left.iter()).all(|v| v.is_finite()) {
        Ok(())
    } else {
        Err(SimError::NonFinite { what })
    }
}

fn check_duration(what: &'static str, value: f64) -> Result<(), SimError> {
    if value.is_finite() && (0.0..=MAX_SETTLE_S).contains(&value) {
        Ok(())
    } else {
        Err(SimError::BadDuration {
            what,
            value,
            max: MAX_SETTLE_S,
        })
    }
}

#[cfg(test)]
mod tests;
