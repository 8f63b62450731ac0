//! The object as the samplers see it: its cloud, centroid and the planar faces RANSAC finds.

use nalgebra::{Point3, Vector3};
use rand::Rng;

use cloud::kdtree::PointTree;
use cloud::normals::estimate_normals;
use cloud::plane::{Plane, segment_planes};

/// A face normal within this of vertical (|n_z| above it) is a top face.
pub const TOP_NORMAL_Z: f64 = 0.9;
/// A face normal within this of horizontal (|n_z| below it) is a side face.
pub const SIDE_NORMAL_Z: f64 = 0.3;
/// Two faces are antipodal when their normals' dot product is below this (the grasp skill's
/// own test is −0.9).
pub const ANTIPODAL_COS: f64 = -0.95;

/// One planar face of the cloud.
#[derive(Debug, Clone, PartialEq)]
pub struct Face {
    /// Outward unit normal (away from the cloud's centroid).
    pub normal: Vector3<f64>,
    /// `normal · p = offset` on the face.
    pub offset: f64,
    /// Indices of the face's points in the cloud.
    pub inliers: Vec<usize>,
    /// Centre of the face's extent (on the plane).
    pub centre: Point3<f64>,
    /// Unit tangents spanning the face (principal axes of its points).
    pub tangents: [Vector3<f64>; 2],
    /// Half extents of the face's points along the tangents (m).
    pub half: [f64; 2],
    /// Highest z of the face's points (m).
    pub top_z: f64,
}

impl Face {
    fn from_plane(plane: &Plane, points: &[Point3<f64>], centroid: &Point3<f64>) -> Face {
        let mut normal = plane.normal.into_inner();
        let mut offset = plane.offset;
        let n = plane.inliers.len().max(1) as f64;
        let mean = plane
            .inliers
            .iter()
            .fold(Vector3::zeros(), |a, i| a + points[*i].coords)
            / n;
        if normal.dot(&(mean - centroid.coords)) < 0.0 {
            normal = -normal;
            offset = -offset;
        }
        // Principal axes of the points within the plane.
        let mut cov = nalgebra::Matrix3::zeros();
        for i in &plane.inliers {
            let d = points[*i].coords - mean;
            let d = d - normal * normal.dot(&d);
            cov += d * d.transpose();
        }
        let eig = nalgebra::SymmetricEigen::new(cov);
        let k = eig.eigenvalues.imax();
        let mut t0 = eig.eigenvectors.column(k).into_owned();
        t0 -= normal * normal.dot(&t0);
        let t0 = t0
            .try_normalize(1e-9)
            .unwrap_or_else(|| any_perpendicular(&normal));
        let t1 = normal.cross(&t0);
        let (mut lo, mut hi) = ([f64::INFINITY; 2], [f64::NEG_INFINITY; 2]);
        for i in &plane.inliers {
            let d = points[*i].coords - mean;
            for (k, t) in [t0, t1].iter().enumerate() {
                let s = t.dot(&d);
                lo[k] = lo[k].min(s);
                hi[k] = hi[k].max(s);
            }
        }
        let on_plane = mean - normal * (normal.dot(&mean) - offset);
        let centre = on_plane + t0 * (lo[0] + hi[0]) / 2.0 + t1 * (lo[1] + hi[1]) / 2.0;
        Face {
            normal,
            offset,
            inliers: plane.inliers.clone(),
            centre: Point3::from(centre),
            tangents: [t0, t1],
            half: [(hi[0] - lo[0]) / 2.0, (hi[1] - lo[1]) / 2.0],
            top_z: plane
                .inliers
                .iter()
                .map(|i| points[*i].z)
                .fold(f64::NEG_INFINITY, f64::max),
        }
    }

    /// Whether the face looks up.
    pub fn is_top(&self) -> bool {
        self.normal.z > TOP_NORMAL_Z
    }

    /// Whether the face's normal is (close to) horizontal.
    pub fn is_side(&self) -> bool {
        self.normal.z.abs() < SIDE_NORMAL_Z
    }

    /// `p` projected onto the face's plane.
    pub fn project(&self, p: &Point3<f64>) -> Point3<f64> {
        p - self.normal * (self.normal.dot(&p.coords) - self.offset)
    }

    /// A uniform point of the face's extent within `fraction` of its half extents from the
    /// centre (on the plane).
    pub fn random_point<R: Rng + ?Sized>(&self, fraction: f64, rng: &mut R) -> Point3<f64> {
        let mut p = self.centre;
        for k in 0..2 {
            let h = self.half[k] * fraction;
            if h > 0.0 {
                p += self.tangents[k] * rng.random_range(-h..=h);
            }
        }
        p
    }
}

fn any_perpendicular(n: &Vector3<f64>) -> Vector3<f64> {
    let a = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    n.cross(&a).normalize()
}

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
