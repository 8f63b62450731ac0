//! The camera library's error type.

use shared_types::validate::MessageError;
use thiserror::Error;

/// Why a camera rig, a scene or a point-cloud file was rejected.
#[derive(Debug, Error)]
pub enum CameraError {
    /// A camera setting is outside the range the renderer can use.
    #[error("camera config {key} = {value} is invalid: {allowed}")]
    Config {
        /// Dotted config key (`camera.vfov_deg`).
        key: &'static str,
        /// The value found.
        value: String,
        /// What is allowed.
        allowed: &'static str,
    },
    /// The scene message failed validation.
    #[error("invalid scene: {0}")]
    Scene(#[from] MessageError),
    /// A non-object body claims the object's segmentation id.
    #[error("scene body {index} uses the object's segmentation id {id}")]
    ReservedBodyId {
        /// Index of the body in the message.
        index: usize,
        /// The id it used.
        id: u32,
    },
    /// The object's shape cannot be turned into collision geometry (degenerate mesh).
    #[error("the object shape spans no volume")]
    DegenerateObject,
    /// A file could not be read or written.
    #[error("cannot access {path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The cause.
        #[source]
        source: std::io::Error,
    },
    /// A PLY file is malformed or uses a form this reader does not support.
    #[error("{path}: line {line}: {reason}")]
    Ply {
        /// The file.
        path: String,
        /// 1-based line number.
        line: usize,
        /// What is wrong.
        reason: String,
    },
}
