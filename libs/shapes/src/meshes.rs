//! Closed triangle meshes built from 2-D outlines: prisms of a simple polygon (the L- and
//! T-shaped compounds) and solids of revolution of a profile (bottles, mugs). Every mesh is
//! watertight and wound counter-clockwise seen from outside, so it passes
//! `ObjectShape::validate` once centred.

use std::f64::consts::TAU;

use nalgebra::Point3;
use shared_types::ObjectShape;

/// The mesh of a simple polygon `outline` (counter-clockwise in the xy plane) extruded from
/// z = 0 to z = `height`: vertices and triangles.
pub fn extrude(outline: &[[f64; 2]], height: f64) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let n = outline.len() as u32;
    let mut vertices: Vec<[f64; 3]> = outline.iter().map(|p| [p[0], p[1], 0.0]).collect();
    vertices.extend(outline.iter().map(|p| [p[0], p[1], height]));
    let mut triangles = Vec::new();
    for [a, b, c] in ear_clip(outline) {
        // The top faces up as the outline winds; the bottom faces down, so it winds back.
        triangles.push([a + n, b + n, c + n]);
        triangles.push([a, c, b]);
    }
    for i in 0..n {
        let j = (i + 1) % n;
        triangles.push([i, j, j + n]);
        triangles.push([i, j + n, i + n]);
    }
    (vertices, triangles)
}

/// Revolution segments that give the reference bottle and mug 2 000 triangles (four rings and
/// two fans: 8 triangles per segment).
pub const REFERENCE_SEGMENTS: usize = 250;

/// The profile of the reference bottle the cost benchmark and the camera's tests use: radius
/// 35 mm, body 90 mm, a neck of 15 mm radius to 135 mm.
pub const REFERENCE_BOTTLE: [[f64; 2]; 6] = [
    [0.0, 0.0],
    [0.035, 0.0],
    [0.035, 0.09],
    [0.015, 0.11],
    [0.015, 0.135],
    [0.0, 0.135],
];

/// The profile of the reference mug: radius 40 mm, height 100 mm, wall 6 mm, bottom 8 mm, open
/// at the top.
pub const REFERENCE_MUG: [[f64; 2]; 6] = [
    [0.0, 0.0],
    [0.04, 0.0],
    [0.04, 0.1],
    [0.034, 0.1],
    [0.034, 0.008],
    [0.0, 0.008],
];

/// A reference profile revolved in [`REFERENCE_SEGMENTS`] steps, centred on its centre of mass.
pub fn reference_object(profile: &[[f64; 2]]) -> ObjectShape {
    let (vertices, triangles) = revolve(profile, REFERENCE_SEGMENTS);
    ObjectShape::centred_trimesh(vertices, triangles)
}

/// The mesh of `profile` (points `(r, z)`, r ≥ 0, first and last on the axis r = 0, running so
/// that the solid lies on its left: outward along r at the bottom) revolved about the z axis in
/// `segments` steps.
pub fn revolve(profile: &[[f64; 2]], segments: usize) -> (Vec<[f64; 3]>, Vec<[u32; 3]>) {
    let on_axis = |p: &[f64; 2]| p[0] <= 0.0;
    let mut vertices = Vec::new();
    // The first vertex of each profile point: one on the axis, or a ring of `segments`.
    let mut first = Vec::with_capacity(profile.len());
    for p in profile {
        first.push(vertices.len() as u32);
        if on_axis(p) {
            vertices.push([0.0, 0.0, p[1]]);
        } else {
            vertices.extend((0..segments).map(|j| {
                let a = TAU * j as f64 / segments as f64;
                [p[0] * a.cos(), p[0] * a.sin(), p[1]]
            }));
        }
    }
    let s = segments as u32;
    let mut triangles = Vec::new();
    for k in 0..profile.len() - 1 {
        let (a, b) = (first[k], first[k + 1]);
        for j in 0..s {
            let next = (j + 1) % s;
            match (on_axis(&profile[k]), on_axis(&profile[k + 1])) {
                (true, false) => triangles.push([a, b + next, b + j]),
                (false, true) => triangles.push([a + j, a + next, b]),
                (false, false) => {
                    triangles.push([a + j, a + next, b + next]);
                    triangles.push([a + j, b + next, b + j]);
                }
                // Two axis points in a row bound nothing.
                (true, true) => {}
            }
        }
    }
    (vertices, triangles)
}

/// The distance from an object-frame point to the surface of `shape`: a triangle mesh's own
/// triangles, any other shape's convex hull (a cylinder polygonised); `None` for a shape that
/// spans no volume.
pub fn distance_to_surface(shape: &ObjectShape) -> Option<impl Fn(&Point3<f64>) -> f64 + use<>> {
    use parry3d::math::{Pose, Vector};
    use parry3d::shape::{SharedShape, TriMeshFlags};
    let f = |p: &Point3<f64>| Vector::new(p.x as f32, p.y as f32, p.z as f32);
    let vertices: Vec<Vector> = shape.hull_vertices().iter().map(f).collect();
    let surface = match shape {
        ObjectShape::TriMesh { triangles, .. } => {
            SharedShape::trimesh_with_flags(vertices, triangles.clone(), TriMeshFlags::ORIENTED)
                .ok()?
        }
        _ => SharedShape::convex_hull(&vertices)?,
    };
    Some(move |p: &Point3<f64>| {
        let projected = surface.project_point(&Pose::identity(), f(p), false);
        (projected.point - f(p)).length() as f64
    })
}

/// Triangles of a simple polygon (counter-clockwise) by ear clipping, as indices into it.
fn ear_clip(outline: &[[f64; 2]]) -> Vec<[u32; 3]> {
    let cross = |o: [f64; 2], a: [f64; 2], b: [f64; 2]| {
        (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])
    };
    let mut left: Vec<usize> = (0..outline.len()).collect();
    let mut triangles = Vec::with_capacity(outline.len().saturating_sub(2));
    while left.len() > 3 {
        let m = left.len();
        let ear = (0..m).find(|&i| {
            let (a, b, c) = (left[(i + m - 1) % m], left[i], left[(i + 1) % m]);
            let (pa, pb, pc) = (outline[a], outline[b], outline[c]);
            cross(pa, pb, pc) > 0.0
                && left.iter().all(|&k| {
                    k == a
                        || k == b
                        || k == c
                        || !(cross(pa, pb, outline[k]) >= 0.0
                            && cross(pb, pc, outline[k]) >= 0.0
                            && cross(pc, pa, outline[k]) >= 0.0)
                })
        });
        // A simple counter-clockwise polygon always has an ear; stop rather than loop if not.
        let Some(i) = ear else { break };
        let (a, b, c) = (left[(i + m - 1) % m], left[i], left[(i + 1) % m]);
        triangles.push([a as u32, b as u32, c as u32]);
        left.remove(i);
    }
    if left.len() == 3 {
        triangles.push([left[0] as u32, left[1] as u32, left[2] as u32]);
    }
    triangles
}

#[cfg(test)]
mod tests {
    use super::*;
    use shared_types::shape::mesh_volume_centroid;

    #[test]
    fn an_extruded_l_is_closed_and_holds_its_area_times_height() {
        let l = [
            [0.0, 0.0],
            [0.1, 0.0],
            [0.1, 0.03],
            [0.03, 0.03],
            [0.03, 0.08],
            [0.0, 0.08],
        ];
        let (v, t) = extrude(&l, 0.05);
        let (volume, _) = mesh_volume_centroid(&v, &t);
        let area = 0.1 * 0.03 + 0.03 * 0.05;
        assert!((volume - area * 0.05).abs() < 1e-12, "{volume}");
        ObjectShape::centred_trimesh(v, t).validate().unwrap();
    }

    #[test]
    fn a_revolved_cup_is_closed_and_holds_its_volume() {
        let (r, h, wall, bottom) = (0.04, 0.1, 0.005, 0.008);
        let profile = [
            [0.0, 0.0],
            [r, 0.0],
            [r, h],
            [r - wall, h],
            [r - wall, bottom],
            [0.0, bottom],
        ];
        let n = 64;
        let (v, t) = revolve(&profile, n);
        let (volume, _) = mesh_volume_centroid(&v, &t);
        // A regular n-gon of circumradius r has area n r² sin(2π/n) / 2.
        let area = |r: f64| n as f64 * r * r * (TAU / n as f64).sin() / 2.0;
        let expected = area(r) * h - area(r - wall) * (h - bottom);
        assert!((volume - expected).abs() < 1e-12, "{volume} vs {expected}");
        ObjectShape::centred_trimesh(v, t).validate().unwrap();
    }
}
