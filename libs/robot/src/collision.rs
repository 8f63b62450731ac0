//! Collision checking of the robot against the table, the object, its body and between the arms,
//! with a safety margin, reporting which pair collided.

use cloud::convert::iso_to_pose;
use nalgebra::{Isometry3, Vector3};
use parry3d::math::Vector;
use parry3d::shape::{Capsule, SharedShape};

use crate::{Arm, Joints, LinkShape, RobotModel};

/// What a link hit.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Obstacle {
    /// The table.
    Table,
    /// The manipulated object.
    Object,
    /// The other arm.
    OtherArm,
    /// The robot's body.
    Body,
}

/// A detected collision: which arm's link hit what.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Collision {
    /// The arm.
    pub arm: Arm,
    /// Its link.
    pub link: String,
    /// What it hit.
    pub obstacle: Obstacle,
    /// The other arm's link, for arm–arm collisions.
    pub other_link: Option<String>,
}

impl std::fmt::Display for Collision {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match (&self.obstacle, &self.other_link) {
            (Obstacle::OtherArm, Some(o)) => write!(f, "{} collides with {}", self.link, o),
            (obstacle, _) => write!(
                f,
                "{} collides with the {}",
                self.link,
                format!("{obstacle:?}").to_lowercase()
            ),
        }
    }
}

/// The static surroundings of a check: the table and (optionally) the object.
#[derive(Clone)]
pub struct Environment {
    /// Table box (top at z = 0) and its pose.
    pub table: (SharedShape, Isometry3<f64>),
    /// The object's collision geometry (e.g. the convex hull of its cloud) and pose.
    pub object: Option<(SharedShape, Isometry3<f64>)>,
    /// Height of the table top (m): nothing of the table is above it.
    table_top_z: f64,
}

impl Environment {
    /// A table with its top at z = 0, centred at `center_xy`, of size `size_xy` and `thickness`.
    pub fn with_table(center_xy: [f64; 2], size_xy: [f64; 2], thickness: f64) -> Self {
        let shape = SharedShape::cuboid(
            size_xy[0] as f32 / 2.0,
            size_xy[1] as f32 / 2.0,
            thickness as f32 / 2.0,
        );
        let pose = Isometry3::translation(center_xy[0], center_xy[1], -thickness / 2.0);
        Environment {
            table: (shape, pose),
            object: None,
            table_top_z: 0.0,
        }
    }

    /// The same environment with an object.
    pub fn with_object(mut self, shape: SharedShape, pose: Isometry3<f64>) -> Self {
        self.object = Some((shape, pose));
        self
    }
}

/// Which palms may touch the object (the active palms of a skill).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PalmContact {
    /// The right palm may touch the object.
    pub right: bool,
    /// The left palm may touch the object.
    pub left: bool,
}

struct LinkCollider {
    link: String,
    link_index: usize,
    local: Isometry3<f64>,
    geometry: LinkShape,
    shape: SharedShape,
    sphere: Sphere,
    is_palm: bool,
}

impl LinkCollider {
    /// The height of the shape's lowest point at `pose` (its frame: capsules along z).
    fn lowest_z(&self, pose: &Isometry3<f64>) -> f64 {
        let r = pose.rotation.to_rotation_matrix();
        let m = r.matrix();
        match self.geometry {
            LinkShape::Capsule {
                radius,
                half_length,
            } => pose.translation.z - (m[(2, 2)] * half_length).abs() - radius,
            LinkShape::Cuboid { half_extents } => {
                pose.translation.z
                    - (0..3)
                        .map(|k| (m[(2, k)] * half_extents[k]).abs())
                        .sum::<f64>()
            }
        }
    }
}

/// Checks robot configurations for collisions.
pub struct CollisionChecker {
    right: Vec<LinkCollider>,
    left: Vec<LinkCollider>,
    body: Vec<(Isometry3<f64>, SharedShape, Sphere)>,
    model: RobotModel,
    margin: f32,
}

fn to_shape(s: &LinkShape) -> SharedShape {
    match s {
        LinkShape::Capsule {
            radius,
            half_length,
        } => SharedShape::new(Capsule::new(
            Vector::new(0.0, 0.0, -*half_length as f32),
            Vector::new(0.0, 0.0, *half_length as f32),
            *radius as f32,
        )),
        LinkShape::Cuboid { half_extents } => SharedShape::cuboid(
            half_extents.x as f32,
            half_extents.y as f32,
            half_extents.z as f32,
        ),
    }
}

/// A bounding sphere in a shape's frame.
struct Sphere {
    center: nalgebra::Point3<f64>,
    radius: f64,
}

fn sphere_of(shape: &SharedShape) -> Sphere {
    let s = shape.compute_local_bounding_sphere();
    Sphere {
        center: nalgebra::Point3::from(cloud::convert::glam_to_vec(s.center)),
        radius: s.radius as f64,
    }
}

/// First links of each arm, next to the body, skipped in arm–body checks (they always touch it).
const BODY_ADJACENT_LINKS: usize = 3;

impl CollisionChecker {
    /// A checker for `model` with a safety margin (m).
    pub fn new(model: &RobotModel, margin_m: f64) -> Self {
        let colliders = |arm: Arm| {
            model
                .arm(arm)
                .geometry
                .iter()
                .map(|g| {
                    let shape = to_shape(&g.shape);
                    LinkCollider {
                        link: g.link.clone(),
                        link_index: g.link_index,
                        local: g.local,
                        geometry: g.shape,
                        sphere: sphere_of(&shape),
                        shape,
                        is_palm: g.is_palm,
                    }
                })
                .collect()
        };
        CollisionChecker {
            right: colliders(Arm::Right),
            left: colliders(Arm::Left),
            body: model
                .body
                .iter()
                .map(|(p, s)| {
                    let shape = to_shape(s);
                    let sphere = sphere_of(&shape);
                    (*p, shape, sphere)
                })
                .collect(),
            model: model.clone(),
            margin: margin_m as f32,
        }
    }

    fn posed(&self, arm: Arm, q: &Joints) -> Vec<(&LinkCollider, Isometry3<f64>)> {
        let frames = self.model.arm(arm).link_frames(q);
        let colliders = match arm {
            Arm::Right => &self.right,
            Arm::Left => &self.left,
        };
        colliders
            .iter()
            .map(|c| (c, frames[c.link_index] * c.local))
            .collect()
    }

    /// Whether link `c` at `pose` is within the margin of the table: exact, with the distance
    /// query only for links whose lowest point is below the table top plus the margin.
    fn near_table(&self, c: &LinkCollider, pose: &Isometry3<f64>, env: &Environment) -> bool {
        if c.lowest_z(pose) > env.table_top_z + self.margin as f64 {
            return false;
        }
        parry3d::query::distance(
            &iso_to_pose(pose),
            c.shape.as_ref(),
            &iso_to_pose(&env.table.1),
            env.table.0.as_ref(),
        )
        .map(|d| d.distance <= self.margin)
        .unwrap_or(true)
    }

    /// Whether shapes `a` and `b` (with their local bounding spheres) at `pa` and `pb` are
    /// within the margin of each other.
    fn near_s(
        &self,
        a: &SharedShape,
        sa: &Sphere,
        pa: &Isometry3<f64>,
        b: &SharedShape,
        sb: &Sphere,
        pb: &Isometry3<f64>,
    ) -> bool {
        // Cheap reject on bounding spheres first.
        if (pa * sa.center - pb * sb.center).norm() > sa.radius + sb.radius + self.margin as f64 {
            return false;
        }
        parry3d::query::distance(&iso_to_pose(pa), a.as_ref(), &iso_to_pose(pb), b.as_ref())
            .map(|d| d.distance <= self.margin)
            .unwrap_or(true)
    }

    /// Whether the palm of `arm` at `q` is within the margin of the table.
    pub fn palm_hits_table(&self, arm: Arm, q: &Joints, env: &Environment) -> bool {
        self.posed(arm, q)
            .into_iter()
            .filter(|(c, _)| c.is_palm)
            .any(|(c, pose)| self.near_table(c, &pose, env))
    }

    /// The first collision of both arms at (`q_right`, `q_left`), if any. The palms named in
    /// `contact` may touch the object; palm–table contact is reported like any other.
    pub fn check(
        &self,
        q_right: &Joints,
        q_left: &Joints,
        env: &Environment,
        contact: PalmContact,
    ) -> Result<(), Collision> {
        let object = env
            .object
            .as_ref()
            .map(|(shape, pose)| (shape, pose, sphere_of(shape)));
        let right = self.posed(Arm::Right, q_right);
        let left = self.posed(Arm::Left, q_left);
        for (arm, links, palm_ok) in [
            (Arm::Right, &right, contact.right),
            (Arm::Left, &left, contact.left),
        ] {
            for (c, pose) in links.iter() {
                let hit = |obstacle| Collision {
                    arm,
                    link: c.link.clone(),
                    obstacle,
                    other_link: None,
                };
                if self.near_table(c, pose, env) {
                    return Err(hit(Obstacle::Table));
                }
                if let Some((shape, opose, osphere)) = &object
                    && !(c.is_palm && palm_ok)
                    && self.near_s(&c.shape, &c.sphere, pose, shape, osphere, opose)
                {
                    return Err(hit(Obstacle::Object));
                }
                if self.hits_body(c, pose) {
                    return Err(hit(Obstacle::Body));
                }
            }
        }
        self.arms_apart(&right, &left)
    }

    /// The first collision of the arms at (`q_right`, `q_left`) with the robot's body or with
    /// each other, if any: what the robot can hit with nothing around it.
    pub fn self_collision(&self, q_right: &Joints, q_left: &Joints) -> Result<(), Collision> {
        let right = self.posed(Arm::Right, q_right);
        let left = self.posed(Arm::Left, q_left);
        self.self_collision_of(&right, &left)
    }

    fn self_collision_of(
        &self,
        right: &[(&LinkCollider, Isometry3<f64>)],
        left: &[(&LinkCollider, Isometry3<f64>)],
    ) -> Result<(), Collision> {
        for (arm, links) in [(Arm::Right, right), (Arm::Left, left)] {
            if let Some((c, _)) = links.iter().find(|(c, pose)| self.hits_body(c, pose)) {
                return Err(Collision {
                    arm,
                    link: c.link.clone(),
                    obstacle: Obstacle::Body,
                    other_link: None,
                });
            }
        }
        self.arms_apart(right, left)
    }

    /// Whether link `c` at `pose` is within the margin of the robot's body (the links next to
    /// the body always touch it and are skipped).
    fn hits_body(&self, c: &LinkCollider, pose: &Isometry3<f64>) -> bool {
        c.link_index >= BODY_ADJACENT_LINKS
            && self.body.iter().any(|(bpose, bshape, bsphere)| {
                self.near_s(&c.shape, &c.sphere, pose, bshape, bsphere, bpose)
            })
    }

    /// The first pair of right and left links within the margin of each other, if any.
    fn arms_apart(
        &self,
        right: &[(&LinkCollider, Isometry3<f64>)],
        left: &[(&LinkCollider, Isometry3<f64>)],
    ) -> Result<(), Collision> {
        for (rc, rpose) in right {
            for (lc, lpose) in left {
                if self.near_s(&rc.shape, &rc.sphere, rpose, &lc.shape, &lc.sphere, lpose) {
                    return Err(Collision {
                        arm: Arm::Right,
                        link: rc.link.clone(),
                        obstacle: Obstacle::OtherArm,
                        other_link: Some(lc.link.clone()),
                    });
                }
            }
        }
        Ok(())
    }

    /// The margin (m).
    pub fn margin_m(&self) -> f64 {
        self.margin as f64
    }
}

/// Helper for tests and callers: an axis-aligned box object.
pub fn box_object(half_extents: Vector3<f64>) -> SharedShape {
    SharedShape::cuboid(
        half_extents.x as f32,
        half_extents.y as f32,
        half_extents.z as f32,
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn home() -> (Joints, Joints) {
        (
            Joints::from_column_slice(&[0.413, -1.325, -1.040, -0.053, -0.484, 0.841, -1.546]),
            Joints::from_column_slice(&[-0.473, -1.450, 1.091, 0.031, 0.513, 0.77, -1.669]),
        )
    }

    #[test]
    fn home_is_collision_free_and_an_object_on_the_palm_is_not() {
        let model = RobotModel::bundled().unwrap();
        let checker = CollisionChecker::new(&model, 0.005);
        let env = Environment::with_table([0.5, 0.0], [1.0, 1.2], 0.05);
        let (r, l) = home();
        assert_eq!(checker.check(&r, &l, &env, PalmContact::default()), Ok(()));
        // Put a box right at the right palm tip: collides unless the right palm may touch it.
        let tip = model.right.fk(&r);
        let env = env.with_object(
            box_object(Vector3::new(0.02, 0.02, 0.02)),
            Isometry3::translation(tip.translation.x, tip.translation.y, tip.translation.z),
        );
        let err = checker
            .check(&r, &l, &env, PalmContact::default())
            .unwrap_err();
        assert_eq!(err.obstacle, Obstacle::Object);
        assert!(err.to_string().contains("yumi_palm_r"), "{err}");
        assert_eq!(
            checker.check(
                &r,
                &l,
                &env,
                PalmContact {
                    right: true,
                    left: false
                }
            ),
            Ok(())
        );
    }

    #[test]
    fn arm_through_the_table_is_reported() {
        use crate::{IkOptions, IkSolver};
        use rand::SeedableRng;
        let model = RobotModel::bundled().unwrap();
        let checker = CollisionChecker::new(&model, 0.005);
        let env = Environment::with_table([0.5, 0.0], [1.0, 1.2], 0.05);
        let (r, l) = home();
        // The palm 1 cm below the table top, facing down (tip y axis up).
        let mut target = model.right.fk(&r);
        target.translation.vector = Vector3::new(0.4, -0.15, -0.01);
        target.rotation = nalgebra::UnitQuaternion::rotation_between(
            &(target.rotation * Vector3::y()),
            &Vector3::z(),
        )
        .unwrap()
            * target.rotation;
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let q = IkSolver::new(&model.right, IkOptions::default())
            .solve(&target, &r, None, &mut rng)
            .unwrap()
            .q;
        let err = checker
            .check(&q, &l, &env, PalmContact::default())
            .unwrap_err();
        assert_eq!(err.obstacle, Obstacle::Table, "{err}");
        assert!(checker.palm_hits_table(Arm::Right, &q, &env));
        assert!(!checker.palm_hits_table(Arm::Right, &r, &env));
    }

    #[test]
    fn table_early_out_agrees_with_the_distance_query() {
        use rand::{Rng, SeedableRng};
        let model = RobotModel::bundled().unwrap();
        let checker = CollisionChecker::new(&model, 0.005);
        let env = Environment::with_table([0.5, 0.0], [1.0, 1.2], 0.05);
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
        let mut near = 0;
        for c in checker.right.iter().chain(&checker.left) {
            for _ in 0..400 {
                let axis = Vector3::new(
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                    rng.random_range(-1.0..1.0),
                );
                let pose = Isometry3::new(
                    Vector3::new(
                        rng.random_range(0.0..1.0),
                        rng.random_range(-0.6..0.6),
                        rng.random_range(-0.02..0.12),
                    ),
                    axis.normalize() * rng.random_range(0.0..3.1),
                );
                let exact = parry3d::query::distance(
                    &iso_to_pose(&pose),
                    c.shape.as_ref(),
                    &iso_to_pose(&env.table.1),
                    env.table.0.as_ref(),
                )
                .unwrap()
                .distance
                    <= checker.margin;
                assert_eq!(
                    checker.near_table(c, &pose, &env),
                    exact,
                    "{} at {pose}",
                    c.link
                );
                near += exact as usize;
                let lowest = c
                    .shape
                    .as_support_map()
                    .unwrap()
                    .support_point(&iso_to_pose(&pose), -Vector::Z);
                assert!(
                    (c.lowest_z(&pose) - lowest.z as f64).abs() < 1e-5,
                    "{}: lowest z {} vs support point {}",
                    c.link,
                    c.lowest_z(&pose),
                    lowest.z
                );
            }
        }
        assert!(near > 100, "only {near} poses near the table");
    }

    #[test]
    fn self_collision_is_the_body_and_arm_part_of_the_full_check() {
        use rand::{Rng, SeedableRng};
        let model = RobotModel::bundled().unwrap();
        let checker = CollisionChecker::new(&model, 0.0);
        // A table far away: the full check sees only the body and the other arm.
        let env = Environment::with_table([100.0, 100.0], [0.1, 0.1], 0.05);
        let (r, l) = home();
        assert_eq!(checker.self_collision(&r, &l), Ok(()));
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut random = |arm: &crate::ArmChain| {
            let (lo, hi) = (arm.lower(), arm.upper());
            Joints::from_fn(|k, _| rng.random_range(lo[k]..hi[k]))
        };
        let (mut hits, mut arm_hits) = (0, 0);
        for _ in 0..400 {
            let (qr, ql) = (random(&model.right), random(&model.left));
            let own = checker.self_collision(&qr, &ql);
            assert_eq!(own, checker.check(&qr, &ql, &env, PalmContact::default()));
            if let Err(c) = own {
                hits += 1;
                arm_hits += (c.obstacle == Obstacle::OtherArm) as usize;
            }
        }
        assert!(
            hits > 20 && arm_hits > 0,
            "{hits} collisions, {arm_hits} between the arms"
        );
    }
}
