//! The object as the samplers see it: its cloud, centroid and the planar faces RANSAC finds.

use nalgebra::{Point3, Vector3};
use rand::Rng;

use cloud::kdtree::PointTree;
use cloud::normals::estimate_normals;
use cloud::plane::{Plane, segment_planes};
use shared_types::config::SamplerConfig;

use super::face::Face;

/// Two faces are antipodal when their normals' dot product is below this (the grasp skill's
/// own test is −0.9).
pub const ANTIPODAL_COS: f64 = -0.95;

/// Settings of the face search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaceOptions {
    /// Inlier distance (m).
    pub threshold_m: f64,
    /// RANSAC tries per plane.
    pub iterations: usize,
    /// Fewest points of a face.
    pub min_inliers: usize,
    /// Most faces.
    pub max_faces: usize,
    /// Neighbours of a point's normal estimate.
    pub normal_neighbours: usize,
    /// A point belongs to a face only if its normal is within `acos` of this of the face's.
    pub normal_min_cos: f64,
}

impl FaceOptions {
    /// The face search `[sampler]` configures.
    pub fn of(config: &SamplerConfig) -> FaceOptions {
        FaceOptions {
            threshold_m: config.ransac_threshold_m,
            iterations: config.ransac_iterations,
            min_inliers: config.min_face_points,
            max_faces: config.max_faces,
            normal_neighbours: config.normal_neighbours,
            normal_min_cos: config.normal_min_cos,
        }
    }
}

/// The object's cloud and its planar faces.
#[derive(Debug, Clone, PartialEq)]
pub struct ObjectFaces {
    /// The cloud (world frame).
    pub points: Vec<Point3<f64>>,
    /// Its centroid.
    pub centroid: Point3<f64>,
    /// Faces, largest first.
    pub faces: Vec<Face>,
    /// Lowest z of the cloud.
    pub min_z: f64,
}

impl ObjectFaces {
    /// Segments the faces of `points` (`None` for an empty cloud).
    pub fn new<R: Rng>(
        points: Vec<Point3<f64>>,
        options: &FaceOptions,
        rng: &mut R,
    ) -> Option<ObjectFaces> {
        if points.is_empty() {
            return None;
        }
        let centroid = Point3::from(
            points.iter().fold(Vector3::zeros(), |a, p| a + p.coords) / points.len() as f64,
        );
        let tree = PointTree::new(&points).ok()?;
        let normals = estimate_normals(&points, &tree, options.normal_neighbours);
        // Sequential RANSAC claims points for the first planes it finds, so a small face whose
        // points went to a plane across an edge is missed: the points no face kept are
        // segmented again until no new face turns up.
        let mut planes: Vec<Plane> = Vec::new();
        let mut free: Vec<usize> = (0..points.len()).collect();
        while planes.len() < options.max_faces {
            let subset: Vec<Point3<f64>> = free.iter().map(|i| points[*i]).collect();
            let mut found = segment_planes(
                &subset,
                options.threshold_m,
                options.min_inliers,
                options.max_faces - planes.len(),
                rng,
            );
            // A face keeps only the points whose own normal agrees with it: the points of an
            // edge go to neither of its faces rather than to the first one found.
            for plane in &mut found {
                let n = plane.normal;
                plane.inliers = plane
                    .inliers
                    .iter()
                    .map(|k| free[*k])
                    .filter(|i| normals[*i].dot(&n).abs() >= options.normal_min_cos)
                    .collect();
            }
            found.retain(|p| p.inliers.len() >= options.min_inliers.max(3));
            if found.is_empty() {
                break;
            }
            let claimed: std::collections::HashSet<usize> = found
                .iter()
                .flat_map(|p| p.inliers.iter().copied())
                .collect();
            free.retain(|i| !claimed.contains(i));
            planes.extend(found);
        }
        let mut faces: Vec<Face> = planes
            .iter()
            .map(|p| Face::from_plane(p, &points, &centroid))
            .collect();
        faces.sort_by_key(|f| std::cmp::Reverse(f.inliers.len()));
        let min_z = points.iter().map(|p| p.z).fold(f64::INFINITY, f64::min);
        if !faces.iter().any(Face::is_top) {
            // A face too small for RANSAC to find first: the highest points whose normals look
            // up, on a horizontal plane (an object rests on the table, so its top is level).
            let max_z = points.iter().map(|p| p.z).fold(f64::NEG_INFINITY, f64::max);
            let inliers: Vec<usize> = (0..points.len())
                .filter(|i| {
                    points[*i].z >= max_z - 2.0 * options.threshold_m
                        && normals[*i].z.abs() >= options.normal_min_cos
                })
                .collect();
            if inliers.len() >= options.min_inliers.max(3) {
                let z = inliers.iter().map(|i| points[*i].z).sum::<f64>() / inliers.len() as f64;
                let plane = Plane {
                    normal: Vector3::z_axis(),
                    offset: z,
                    inliers,
                };
                faces.push(Face::from_plane(&plane, &points, &centroid));
            }
        }
        Some(ObjectFaces {
            points,
            centroid,
            faces,
            min_z,
        })
    }

    /// The top face: the upward face highest above the table.
    pub fn top(&self) -> Option<&Face> {
        self.faces
            .iter()
            .filter(|f| f.is_top())
            .max_by(|a, b| a.centre.z.total_cmp(&b.centre.z))
    }

    /// The faces with a horizontal normal.
    pub fn sides(&self) -> Vec<&Face> {
        self.faces.iter().filter(|f| f.is_side()).collect()
    }

    /// Antipodal pairs of side faces `(a, b)` with `a`'s normal towards −y (the right palm's
    /// side).
    pub fn antipodal_pairs(&self) -> Vec<(&Face, &Face)> {
        let sides = self.sides();
        let mut pairs = Vec::new();
        for (i, a) in sides.iter().enumerate() {
            for b in &sides[i + 1..] {
                if a.normal.dot(&b.normal) < ANTIPODAL_COS {
                    pairs.push(if a.normal.y <= b.normal.y {
                        (*a, *b)
                    } else {
                        (*b, *a)
                    });
                }
            }
        }
        pairs
    }

    /// Indices of the `k` points nearest the plane of `face` (its own points first).
    pub fn nearest_to_plane(&self, face: &Face, k: usize) -> Vec<usize> {
        let mut idx: Vec<usize> = (0..self.points.len()).collect();
        idx.sort_by(|a, b| {
            let da = (face.normal.dot(&self.points[*a].coords) - face.offset).abs();
            let db = (face.normal.dot(&self.points[*b].coords) - face.offset).abs();
            da.total_cmp(&db)
        });
        idx.truncate(k);
        idx
    }

    /// The cloud point of `face` nearest `p`, projected onto the face's plane.
    pub fn snap(&self, face: &Face, p: &Point3<f64>) -> Point3<f64> {
        let near = face
            .inliers
            .iter()
            .map(|i| self.points[*i])
            .min_by(|a, b| (a - p).norm_squared().total_cmp(&(b - p).norm_squared()))
            .unwrap_or(*p);
        face.project(&near)
    }
}
