//! Simulated depth cameras: ray-cast depth images of the scene, segmentation by body id,
//! back-projection of the object's pixels, fusion of all views into one world-frame object
//! cloud, optional depth noise, farthest-point downsampling and PLY export.
//!
//! The rig ([`CameraRig`]) is built from the `[camera]` config; each frame it takes a
//! [`SceneView`] (the object and the other bodies as parry shapes) and returns a [`Capture`].
//! [`serve`] is the process's event loop; every other module is free of IPC.
//! Only the rays that can hit the object are cast: those inside the projection of its
//! bounding box; the object is cast first (a triangle mesh is rasterised over that window
//! instead), then only the bodies that can stand in front of it. [`render_depth`] renders a
//! full depth + segmentation image for tests and debugging.
//!
//! View placement (the original's pybullet yaw–pitch convention) is documented at
//! [`PinholeCamera::from_view`]; image and depth conventions at [`pinhole_camera`].
//!
//! ```
//! use camera::{CameraRig, SceneView};
//! use nalgebra::Isometry3;
//! use shared_types::{ObjectShape, config::Config};
//!
//! let config = Config::load(None, &["camera.width_px=160".into(), "camera.height_px=120".into()])?;
//! let rig = CameraRig::new(&config.camera)?;
//! let scene = SceneView::new(ObjectShape::Cuboid { dims: [0.1, 0.06, 0.04] }, Isometry3::translation(0.4, 0.0, 0.02), vec![]);
//! let capture = rig.capture(&scene, 0);
//! assert_eq!(capture.per_view.len(), 4);
//! let sampled = rig.downsample(&capture.points);
//! assert_eq!(sampled.len(), 100);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![warn(missing_docs)]

pub mod camera_rig;
pub mod capture;
pub mod depth_image;
pub mod depth_noise;
pub mod error;
pub mod object_caster;
pub mod pinhole_camera;
pub mod ply;
pub mod render;
pub mod sampling;
pub mod scene_view;
pub mod serve;

pub use camera_rig::CameraRig;
pub use capture::Capture;
pub use depth_image::DepthImage;
pub use depth_noise::DepthNoise;
pub use error::CameraError;
pub use object_caster::ObjectCaster;
pub use pinhole_camera::PinholeCamera;
pub use ply::{read_ply, write_ply};
pub use render::{render_depth, render_object_points};
pub use sampling::{farthest_point_indices, farthest_point_sample};
pub use scene_view::{SceneBody, SceneView};
