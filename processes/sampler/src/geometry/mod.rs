//! The geometry every sampler shares, below the baselines and the learned sampler alike: the
//! cloud's planar faces, the palm boxes and contact poses, the face-down and mask subgoals, the
//! SE(2) subgoals of pull and push.

mod face;
mod face_down;
mod mask;
mod object_faces;
mod palm_box;
mod planar;

pub use face::Face;
pub use face_down::{MASK_AXIS_COS, face_down_of, face_down_transform, turn_axis};
pub use mask::{mask_transform, mask_transform_of, slab};
pub use object_faces::{FaceOptions, ObjectFaces};
pub use palm_box::{CONTACT_EDGE_M, PalmBoxes, palm_pose, rise_to_clear};
pub use planar::{planar, push_arc, se2_about};
