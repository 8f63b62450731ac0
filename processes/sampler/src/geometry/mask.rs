//! Table-contact masks on the cloud: the subgoal a mask's plane estimates, and the points at
//! the cloud's extreme along a direction.

use cloud::normals::pca_normal;
use nalgebra::{Isometry3, Point3, Vector3};

use super::face_down::face_down_of;
use super::object_faces::ObjectFaces;

/// Points of the cloud within this of its extreme along a direction make a mask when RANSAC
/// found no face there (m).
const MASK_SLAB_M: f64 = 0.005;

/// [`super::face_down_transform`] for the plane fitted to the masked points (`None` if they
/// span no plane): a quick stand-in for mask registration.
pub fn mask_transform(faces: &ObjectFaces, mask: &[usize]) -> Option<Isometry3<f64>> {
    mask_transform_of(&faces.points, &faces.centroid, mask)
}

/// [`mask_transform`] of bare points about their centroid `c`.
pub fn mask_transform_of(
    points: &[Point3<f64>],
    c: &Point3<f64>,
    mask: &[usize],
) -> Option<Isometry3<f64>> {
    let pts: Vec<usize> = mask.iter().copied().filter(|i| *i < points.len()).collect();
    if pts.len() < 3 {
        return None;
    }
    let mean = pts
        .iter()
        .fold(Vector3::zeros(), |a, i| a + points[*i].coords)
        / pts.len() as f64;
    let mut n = pca_normal(points, pts.iter().copied()).into_inner();
    if n.dot(&(mean - c.coords)) < 0.0 {
        n = -n;
    }
    Some(face_down_of(points, c, &n))
}

/// The cloud points within 5 mm of the cloud's extreme along `dir`: a mask where RANSAC found
/// no face.
pub fn slab(faces: &ObjectFaces, dir: &Vector3<f64>) -> Vec<usize> {
    let top = faces
        .points
        .iter()
        .map(|p| dir.dot(&p.coords))
        .fold(f64::NEG_INFINITY, f64::max);
    (0..faces.points.len())
        .filter(|i| dir.dot(&faces.points[*i].coords) >= top - MASK_SLAB_M)
        .collect()
}
