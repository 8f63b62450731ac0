//! The simulator library's error type.

use shared_types::config::ConfigError;
use shared_types::validate::MessageError;
use thiserror::Error;

/// Why the simulator refused or failed a request. Every variant prints as one line naming what
/// is wrong.
#[derive(Debug, Error)]
pub enum SimError {
    /// The robot description could not be read (e.g. `robot.urdf_path` names a missing file).
    #[error("cannot load the robot URDF: {source}")]
    UrdfRead {
        /// The cause.
        #[source]
        source: ConfigError,
    },
    /// The robot description does not describe the robot.
    #[error(transparent)]
    Robot(#[from] robot::RobotError),
    /// The scene would hold more bodies than a `SceneState` message carries.
    #[error("scene has {count} bodies, a SceneState carries at most {max}")]
    TooManyBodies {
        /// Bodies needed.
        count: usize,
        /// Capacity.
        max: usize,
    },
    /// The object shape is invalid.
    #[error("invalid object shape: {source}")]
    InvalidShape {
        /// Which check failed.
        #[source]
        source: MessageError,
    },
    /// A pose or joint vector contains NaN or infinity.
    #[error("{what} contains a non-finite number")]
    NonFinite {
        /// What was given.
        what: &'static str,
    },
    /// A duration is negative, non-finite or too long.
    #[error("{what} = {value} s is out of range: allowed [0, {max}] s")]
    BadDuration {
        /// Which duration.
        what: &'static str,
        /// The value given.
        value: f64,
        /// The largest allowed value.
        max: f64,
    },
    /// A trajectory has no waypoint.
    #[error("trajectory is empty")]
    EmptyTrajectory,
    /// A trajectory's waypoint contains NaN or infinity.
    #[error("trajectory waypoint {index} contains a non-finite time or joint value")]
    NonFiniteWaypoint {
        /// Index of the waypoint.
        index: usize,
    },
    /// A trajectory's times do not strictly increase.
    #[error(
        "trajectory waypoint {index} has time {t_s} s, not after the previous waypoint's {prev_s} s"
    )]
    NonIncreasingTime {
        /// Index of the waypoint.
        index: usize,
        /// Its time.
        t_s: f64,
        /// The previous waypoint's time.
        prev_s: f64,
    },
    /// A trajectory the robot must not run (joint limits, speeds, self-collision, a jump).
    #[error("unsafe trajectory, refused at waypoint {index}: {why}")]
    UnsafeMotion {
        /// The waypoint (or the segment ending at it) that fails.
        index: usize,
        /// What is wrong, naming the joint or the links.
        why: String,
    },
    /// An execution was requested with no object in the scene.
    #[error("no object in the scene: reset before executing")]
    NoObject,
    /// The physics produced a non-finite object state.
    #[error("physics diverged: the object's pose became non-finite at t = {t_s} s")]
    Diverged {
        /// Simulated time when it happened.
        t_s: f64,
    },
}

impl SimError {
    /// Whether the request was refused before anything moved (as opposed to failing while it
    /// ran): a bad request, not a bad outcome.
    pub fn is_refusal(&self) -> bool {
        !matches!(self, SimError::Diverged { .. })
    }
}
