//! One module per `rpo` command group.

pub mod bench;
pub mod camera;
pub mod robot;
pub mod scene;
pub mod status;
