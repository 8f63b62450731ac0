//! Vocabulary shared by every process of the pipeline: the zero-copy messages, service names,
//! clocks, poses and shapes, the world configuration, and thin iceoryx2 channel helpers.
#![warn(missing_docs)]

pub mod cli;
pub mod clock;
pub mod config;
pub mod counters;
pub mod input;
pub mod ipc;
pub mod messages;
pub mod output;
pub mod peer;
pub mod pool;
pub mod pool_worker;
pub mod pose;
pub mod progress;
pub mod services;
pub mod shape;
pub mod stop;
pub mod symmetry;
pub mod throttle;
pub mod validate;

pub use input::InputError;
pub use pose::Pose7;
pub use shape::ObjectShape;
