//! One planar face of the object's cloud, as RANSAC finds it.

use nalgebra::{Point3, Vector3};
use rand::Rng;

use cloud::plane::Plane;

/// A face normal within this of vertical (|n_z| above it) is a top face.
pub const TOP_NORMAL_Z: f64 = 0.9;
/// A face normal within this of horizontal (|n_z| below it) is a side face.
pub const SIDE_NORMAL_Z: f64 = 0.3;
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
    /// The face of `plane`, its normal turned away from `centroid`.
    pub(super) fn from_plane(
        plane: &Plane,
        points: &[Point3<f64>],
        centroid: &Point3<f64>,
    ) -> Face {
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
