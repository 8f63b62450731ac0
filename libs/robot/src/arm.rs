//! The arms by name, their joint order, and why a robot model could not be built: the bottom
//! of the crate, used by the chains, the link tree and the model.

use thiserror::Error;

use crate::DOF;

/// Which arm.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Arm {
    /// The right arm (y < 0 side, URDF suffix `_r`).
    Right = 0,
    /// The left arm (y > 0 side, URDF suffix `_l`).
    Left = 1,
}

impl Arm {
    /// Both arms, right first.
    pub const BOTH: [Arm; 2] = [Arm::Right, Arm::Left];

    /// URDF name of the `k`-th joint of the chain (0-based chain position).
    pub fn joint_name(self, k: usize) -> String {
        format!("yumi_joint_{}_{}", CHAIN_ORDER[k], self.suffix())
    }

    /// The URDF name suffix.
    pub fn suffix(self) -> &'static str {
        match self {
            Arm::Right => "r",
            Arm::Left => "l",
        }
    }

    /// Parses `right` / `left`.
    pub fn from_name(name: &str) -> Option<Arm> {
        match name {
            "right" => Some(Arm::Right),
            "left" => Some(Arm::Left),
            _ => None,
        }
    }

    /// The other arm.
    pub fn other(self) -> Arm {
        match self {
            Arm::Right => Arm::Left,
            Arm::Left => Arm::Right,
        }
    }
}

/// Why the robot model could not be built.
#[derive(Debug, Error)]
pub enum RobotError {
    /// The URDF does not parse.
    #[error("invalid URDF: {0}")]
    Urdf(String),
    /// A link or joint the model needs is missing.
    #[error("URDF has no {kind} named {name:?}")]
    Missing {
        /// "joint" or "link".
        kind: &'static str,
        /// The name.
        name: String,
    },
    /// A joint is not of the expected type or has bad limits.
    #[error("URDF joint {name:?}: {reason}")]
    BadJoint {
        /// The joint.
        name: String,
        /// What is wrong.
        reason: String,
    },
    /// The URDF parses but its links and joints do not form the robot expected.
    #[error("bad robot URDF: {reason}")]
    Structure {
        /// What is wrong, naming the joint or link.
        reason: String,
    },
    /// A number the model uses is not finite, is beyond ±100 (m or rad), or is a negative size.
    #[error("URDF {what} {name:?}: {field} must be finite, within ±100{extra}")]
    NotFinite {
        /// "joint" or "link".
        what: &'static str,
        /// Its name.
        name: String,
        /// The attribute (`origin`, `axis`, `limit`, `geometry`).
        field: &'static str,
        /// `" and non-negative"` for sizes, else empty.
        extra: &'static str,
    },
    /// A link's collision geometry is of a kind the model cannot represent.
    #[error(
        "robot link {link:?}: {kind} collision geometry is not supported (use capsules or boxes)"
    )]
    UnsupportedGeometry {
        /// The link.
        link: String,
        /// The geometry kind.
        kind: &'static str,
    },
}

/// The joint names of one arm in chain order.
pub const CHAIN_ORDER: [&str; DOF] = ["1", "2", "7", "3", "4", "5", "6"];
