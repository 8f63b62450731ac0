//! One serial arm chain: forward kinematics, the geometric Jacobian and a singularity measure.

use nalgebra::{Isometry3, Matrix6x1, SMatrix, Translation3, Unit, UnitQuaternion, Vector3};

use crate::{DOF, Joints};

/// A revolute joint of the chain.
#[derive(Debug, Clone, PartialEq)]
pub struct ChainJoint {
    /// URDF name.
    pub name: String,
    /// Pose of the joint frame in the parent link frame.
    pub origin: Isometry3<f64>,
    /// Rotation axis in the joint frame (unit).
    pub axis: Unit<Vector3<f64>>,
    /// Lower limit (rad).
    pub lower: f64,
    /// Upper limit (rad).
    pub upper: f64,
    /// Velocity limit (rad/s).
    pub velocity: f64,
}

/// A collision primitive in a link frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LinkShape {
    /// Capsule along local z: radius, half length of its segment.
    Capsule {
        /// Radius (m).
        radius: f64,
        /// Half the segment length (m).
        half_length: f64,
    },
    /// Box with half extents.
    Cuboid {
        /// Half extents (m).
        half_extents: Vector3<f64>,
    },
}

/// A collision primitive attached to a link of the chain.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkGeometry {
    /// URDF link name.
    pub link: String,
    /// Index of the link: `k` for the child of joint `k` (0..7); the palm is link 6 (fixed to it).
    pub link_index: usize,
    /// Pose of the primitive in the link frame.
    pub local: Isometry3<f64>,
    /// The primitive.
    pub shape: LinkShape,
    /// Whether this is the palm (contacts the object on purpose).
    pub is_palm: bool,
}

/// A 7-DOF arm from the body frame to its palm tip frame.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmChain {
    /// The revolute joints in chain order.
    pub joints: Vec<ChainJoint>,
    /// Tip frame (palm contact face centre) in the last link's frame.
    pub tip: Isometry3<f64>,
    /// Collision primitives of the arm's links (and palm).
    pub geometry: Vec<LinkGeometry>,
}

fn joint_rotation(j: &ChainJoint, q: f64) -> Isometry3<f64> {
    Isometry3::from_parts(
        Translation3::identity(),
        UnitQuaternion::from_axis_angle(&j.axis, q),
    )
}

impl ArmChain {
    /// Frames of every link (child of joint k, after its rotation) in the body frame.
    pub fn link_frames(&self, q: &Joints) -> [Isometry3<f64>; DOF] {
        let mut frames = [Isometry3::identity(); DOF];
        let mut t = Isometry3::identity();
        for (k, j) in self.joints.iter().enumerate() {
            t = t * j.origin * joint_rotation(j, q[k]);
            frames[k] = t;
        }
        frames
    }

    /// Pose of the palm tip frame in the body (world) frame.
    pub fn fk(&self, q: &Joints) -> Isometry3<f64> {
        let mut t = Isometry3::identity();
        for (k, j) in self.joints.iter().enumerate() {
            t = t * j.origin * joint_rotation(j, q[k]);
        }
        t * self.tip
    }

    /// Tip pose and the 6 × 7 geometric Jacobian at the tip (rows: linear velocity, angular
    /// velocity, world frame).
    pub fn fk_jacobian(&self, q: &Joints) -> (Isometry3<f64>, SMatrix<f64, 6, DOF>) {
        let mut t = Isometry3::identity();
        let mut axes = [Vector3::zeros(); DOF];
        let mut origins = [Vector3::zeros(); DOF];
        for (k, j) in self.joints.iter().enumerate() {
            t *= j.origin;
            axes[k] = t.rotation * j.axis.into_inner();
            origins[k] = t.translation.vector;
            t *= joint_rotation(j, q[k]);
        }
        let tip = t * self.tip;
        let p = tip.translation.vector;
        let mut jac = SMatrix::<f64, 6, DOF>::zeros();
        for k in 0..DOF {
            let lin = axes[k].cross(&(p - origins[k]));
            jac.set_column(
                k,
                &Matrix6x1::new(lin.x, lin.y, lin.z, axes[k].x, axes[k].y, axes[k].z),
            );
        }
        (tip, jac)
    }

    /// Smallest singular value of the Jacobian (→ 0 at a singularity).
    pub fn min_singular_value(&self, q: &Joints) -> f64 {
        let (_, jac) = self.fk_jacobian(q);
        // σ_min(J) = sqrt(λ_min(J Jᵀ)) for the 6 × 6 Gram matrix.
        let gram = jac * jac.transpose();
        let eig = gram.symmetric_eigenvalues();
        eig.iter()
            .cloned()
            .fold(f64::INFINITY, f64::min)
            .max(0.0)
            .sqrt()
    }

    /// `q` moved within the Jacobian's null space (the tip stays put to first order) by `gain`
    /// times the pull of every joint toward the middle of its range, as a share of its half
    /// range (the descent of Σ (q − mid)² / half, so joints near a limit pull hardest). The redundant arm's self-motion
    /// that keeps a followed path away from its joint limits.
    pub fn centred_in_null_space(&self, q: &Joints, gain: f64) -> Joints {
        let (_, jac) = self.fk_jacobian(q);
        let pull = Joints::from_fn(|k, _| {
            let j = &self.joints[k];
            let (mid, half) = (0.5 * (j.lower + j.upper), 0.5 * (j.upper - j.lower));
            if half <= 0.0 {
                0.0
            } else {
                -gain * (q[k] - mid) / half
            }
        });
        let gram = jac * jac.transpose() + SMatrix::<f64, 6, 6>::identity() * 1e-6;
        let Some(chol) = gram.cholesky() else {
            return *q;
        };
        let along = jac.transpose() * chol.solve(&(jac * pull));
        q + (pull - along)
    }

    /// Lower joint limits.
    pub fn lower(&self) -> Joints {
        Joints::from_fn(|k, _| self.joints[k].lower)
    }

    /// Upper joint limits.
    pub fn upper(&self) -> Joints {
        Joints::from_fn(|k, _| self.joints[k].upper)
    }

    /// Velocity limits.
    pub fn velocity_limits(&self) -> Joints {
        Joints::from_fn(|k, _| self.joints[k].velocity)
    }

    /// Index of the first joint outside its limits (with a small tolerance), if any.
    pub fn limit_violation(&self, q: &Joints) -> Option<usize> {
        (0..DOF).find(|&k| q[k] < self.joints[k].lower - 1e-9 || q[k] > self.joints[k].upper + 1e-9)
    }
}
