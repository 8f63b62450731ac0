//! Volume and centre of mass of a convex point set (uniform density), from its hull.

use nalgebra::{Point3, Vector3};
use parry3d::math::Vector;
use parry3d::transformation::try_convex_hull;

/// Volume (m³) and centre of mass of the convex hull of `points`; `None` if they span no volume
/// or are not finite.
pub fn hull_mass(points: &[Point3<f64>]) -> Option<(f64, Point3<f64>)> {
    if points.len() < 4
        || points
            .iter()
            .any(|p| !p.coords.iter().all(|v| v.is_finite()))
    {
        return None;
    }
    // Relative to a point of the set, so f32 hulls of objects far from the origin stay exact.
    let origin = points[0];
    let local: Vec<Vector> = points
        .iter()
        .map(|p| {
            let d = p - origin;
            Vector::new(d.x as f32, d.y as f32, d.z as f32)
        })
        .collect();
    let (vertices, triangles) = try_convex_hull(&local).ok()?;
    let v = |i: u32| {
        let p = vertices[i as usize];
        Vector3::new(p.x as f64, p.y as f64, p.z as f64)
    };
    // Tetrahedra from the hull's first vertex to each triangle (outward-wound).
    let apex = v(0);
    let (mut volume, mut moment) = (0.0, Vector3::zeros());
    for t in &triangles {
        let (a, b, c) = (v(t[0]) - apex, v(t[1]) - apex, v(t[2]) - apex);
        let six_v = a.dot(&b.cross(&c));
        volume += six_v / 6.0;
        moment += (a + b + c) / 4.0 * (six_v / 6.0);
    }
    let size = points
        .iter()
        .map(|p| (p - origin).norm())
        .fold(0.0, f64::max);
    // Also refuses a NaN volume.
    if volume.is_nan() || volume <= 1e-9 * size.powi(3) {
        return None;
    }
    Some((volume, origin + apex + moment / volume))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pyramid_has_its_centre_a_quarter_up_and_a_third_of_its_prism_volume() {
        let (r, h) = (0.05, 0.12);
        let mut points: Vec<Point3<f64>> = (0..4)
            .map(|k| {
                let a = std::f64::consts::FRAC_PI_2 * k as f64;
                Point3::new(r * a.cos(), r * a.sin(), 0.3)
            })
            .collect();
        points.push(Point3::new(0.0, 0.0, 0.3 + h));
        let (volume, centre) = hull_mass(&points).unwrap();
        let base = 2.0 * r * r;
        assert!((volume - base * h / 3.0).abs() < 1e-6 * volume, "{volume}");
        assert!(
            (centre - Point3::new(0.0, 0.0, 0.3 + h / 4.0)).norm() < 1e-6,
            "{centre}"
        );
    }

    #[test]
    fn flat_or_broken_sets_have_no_mass() {
        let flat: Vec<Point3<f64>> = (0..6)
            .map(|k| Point3::new(k as f64 * 0.01, (k * k) as f64 * 0.01, 0.0))
            .collect();
        assert!(hull_mass(&flat).is_none());
        let mut nan = flat.clone();
        nan[2].z = f64::NAN;
        assert!(hull_mass(&nan).is_none());
        assert!(hull_mass(&flat[..3]).is_none());
    }
}
