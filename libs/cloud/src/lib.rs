//! Pointcloud geometry shared by the registration worker, the samplers, the planner and the
//! world: a kd-tree, normal estimation, plane RANSAC, point-to-point / point-to-plane ICP, the
//! mask-to-table registration that turns a table-contact mask into an object subgoal, and the
//! one boundary between our nalgebra f64 math and parry's glam f32 types (object shapes as parry
//! shapes). No IPC.
#![warn(missing_docs)]

pub mod convert;
pub mod icp;
pub mod kdtree;
pub mod normals;
pub mod plane;
pub mod shape;
pub mod synthetic;
pub mod table;
