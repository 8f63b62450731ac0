//! Registration: point-to-point / point-to-plane ICP over kd-trees, plane RANSAC, and the
//! mask-to-table registration that turns a table-contact mask into an object subgoal transform.
#![warn(missing_docs)]

pub mod icp;
pub mod kdtree;
pub mod normals;
pub mod plane;
pub mod serve;
pub mod synthetic;
pub mod table;
