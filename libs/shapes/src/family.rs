//! Object families: each a parametric shape with parameter ranges, drawn from a seed, centred on
//! its centre of mass, with the symmetry it has.

use std::f64::consts::{PI, TAU};

use nalgebra::{Point3, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use shared_types::ObjectShape;
use shared_types::shape::MAX_MESH_VERTICES;
use thiserror::Error;

use crate::mass::hull_mass;
use shared_types::symmetry::Symmetry;

/// Segments around the axis of the round families' meshes (a multiple of 4, so their meshes keep
/// the half and quarter turns of the shape they approximate).
pub const ROUND_SEGMENTS: usize = 12;

/// A family of objects.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Family {
    /// Boxes (the paper's objects).
    Cuboid,
    /// Upright cylinders.
    Cylinder,
    /// Right prisms on a regular n-gon.
    Prism,
    /// Truncated regular pyramids (a round one with many sides).
    Frustum,
    /// Regular n-gon pyramids.
    Pyramid,
    /// Ellipsoids with three semi-axes.
    Ellipsoid,
    /// Capsules lying along their x axis.
    Capsule,
    /// The convex hull of points drawn on an ellipsoid.
    RandomHull,
}

/// Why a family list was refused.
#[derive(Debug, Error, PartialEq)]
pub enum FamilyError {
    /// A name that is no family.
    #[error("unknown shape family {name:?}; families: {known}")]
    Unknown {
        /// The name given.
        name: String,
        /// The known names.
        known: String,
    },
    /// An empty list.
    #[error("no shape family given; families: {known}")]
    Empty {
        /// The known names.
        known: String,
    },
}

/// One drawn object.
#[derive(Debug, Clone, PartialEq)]
pub struct Generated {
    /// Its family.
    pub family: Family,
    /// The shape (object frame: origin at the centre of mass).
    pub shape: ObjectShape,
    /// The rotations mapping it onto itself.
    pub symmetry: Symmetry,
    /// The drawn parameters, by name (m, or a count).
    pub params: Vec<(&'static str, f64)>,
}

impl Family {
    /// Every family, in a fixed order.
    pub const ALL: [Family; 8] = [
        Family::Cuboid,
        Family::Cylinder,
        Family::Prism,
        Family::Frustum,
        Family::Pyramid,
        Family::Ellipsoid,
        Family::Capsule,
        Family::RandomHull,
    ];

    /// The name used on command lines and in files (plural, as in `--shapes cuboids,prisms`).
    pub fn name(self) -> &'static str {
        match self {
            Family::Cuboid => "cuboids",
            Family::Cylinder => "cylinders",
            Family::Prism => "prisms",
            Family::Frustum => "frusta",
            Family::Pyramid => "pyramids",
            Family::Ellipsoid => "ellipsoids",
            Family::Capsule => "capsules",
            Family::RandomHull => "random_hulls",
        }
    }

    /// Parses a comma-separated list of family names (singular or plural); `all` is every family.
    pub fn parse_list(list: &str) -> Result<Vec<Family>, FamilyError> {
        let known = || {
            Family::ALL
                .iter()
                .map(|f| f.name())
                .collect::<Vec<_>>()
                .join(", ")
        };
        let mut families = Vec::new();
        for name in list.split(',').map(str::trim).filter(|n| !n.is_empty()) {
            if name == "all" {
                families.extend(Family::ALL);
                continue;
            }
            let family = Family::ALL
                .into_iter()
                .find(|f| {
                    let plural = f.name();
                    name == plural || plural.strip_suffix('s') == Some(name) || singular(*f) == name
                })
                .ok_or_else(|| FamilyError::Unknown {
                    name: name.to_string(),
                    known: known(),
                })?;
            if !families.contains(&family) {
                families.push(family);
            }
        }
        if families.is_empty() {
            return Err(FamilyError::Empty { known: known() });
        }
        Ok(families)
    }

    /// Whether the family is held out: its objects appear only in the test split, never in
    /// training or validation. Frusta lie between prisms and pyramids, capsules between
    /// cylinders and ellipsoids: a sampler that learnt surfaces, not families, handles them.
    pub fn held_out(self) -> bool {
        matches!(self, Family::Frustum | Family::Capsule)
    }

    /// The parameter ranges, as a person reads them.
    pub fn ranges(self) -> &'static str {
        match self {
            Family::Cuboid => "edges 30-150 mm",
            Family::Cylinder => "radius 20-50 mm, height 40-150 mm",
            Family::Prism => "3-8 sides, circumradius 25-70 mm, height 40-150 mm",
            Family::Frustum => {
                "4-8 or 12 sides, bottom circumradius 30-70 mm, top 40-85 % of it, height 50-150 mm"
            }
            Family::Pyramid => "3-6 sides, circumradius 35-70 mm, height 50-130 mm",
            Family::Ellipsoid => "semi-axes 25-70 mm",
            Family::Capsule => "radius 20-45 mm, straight part 30-100 mm",
            Family::RandomHull => {
                "10-30 points on an ellipsoid of semi-axes 30-70 mm, 80-100 % out"
            }
        }
    }

    /// The family's own random stream of `seed`: a run drawing several families gives each the
    /// same objects whatever the others are.
    pub fn stream(self, seed: u64) -> ChaCha8Rng {
        ChaCha8Rng::seed_from_u64(seed ^ (self as u64 + 1).wrapping_mul(0x9e37_79b9_7f4a_7c15))
    }

    /// Draws one object of the family.
    pub fn draw<R: Rng + ?Sized>(self, rng: &mut R) -> Generated {
        match self {
            Family::Cuboid => draw_cuboid(rng),
            Family::Cylinder => draw_cylinder(rng),
            Family::Prism => draw_prism(rng),
            Family::Frustum => draw_frustum(rng),
            Family::Pyramid => draw_pyramid(rng),
            Family::Ellipsoid => draw_ellipsoid(rng),
            Family::Capsule => draw_capsule(rng),
            Family::RandomHull => draw_random_hull(rng),
        }
    }

    /// A convex mesh of `vertices`, moved so that its centre of mass is the origin.
    fn mesh(
        self,
        vertices: Vec<Point3<f64>>,
        symmetry: Symmetry,
        params: Vec<(&'static str, f64)>,
    ) -> Generated {
        debug_assert!(
            vertices.len() <= MAX_MESH_VERTICES,
            "{self:?}: {}",
            vertices.len()
        );
        // Every family's vertices span a volume by construction.
        let centre = hull_mass(&vertices).map_or(Point3::origin(), |(_, c)| c);
        Generated {
            family: self,
            shape: ObjectShape::ConvexMesh {
                vertices: vertices
                    .iter()
                    .map(|p| {
                        let d = p - centre;
                        [d.x, d.y, d.z]
                    })
                    .collect(),
            },
            symmetry,
            params,
        }
    }
}

/// A length drawn uniformly in [`lo`, `hi`] mm, in metres.
fn mm<R: Rng + ?Sized>(rng: &mut R, lo: f64, hi: f64) -> f64 {
    rng.random_range(lo..=hi) * 1e-3
}

/// One object of [`Family::Cuboid`].
fn draw_cuboid<R: Rng + ?Sized>(rng: &mut R) -> Generated {
    let dims = [
        mm(rng, 30.0, 150.0),
        mm(rng, 30.0, 150.0),
        mm(rng, 30.0, 150.0),
    ];
    Generated {
        family: Family::Cuboid,
        shape: ObjectShape::Cuboid { dims },
        symmetry: Symmetry::of_cuboid(&dims),
        params: vec![("x", dims[0]), ("y", dims[1]), ("z", dims[2])],
    }
}

/// One object of [`Family::Cylinder`].
fn draw_cylinder<R: Rng + ?Sized>(rng: &mut R) -> Generated {
    let (radius, height) = (mm(rng, 20.0, 50.0), mm(rng, 40.0, 150.0));
    Generated {
        family: Family::Cylinder,
        shape: ObjectShape::Cylinder { radius, height },
        symmetry: Symmetry::Revolution {
            axis: Vector3::z_axis(),
            flip: true,
        },
        params: vec![("radius", radius), ("height", height)],
    }
}

/// One object of [`Family::Prism`].
fn draw_prism<R: Rng + ?Sized>(rng: &mut R) -> Generated {
    let sides = rng.random_range(3..=8usize);
    let (r, h) = (mm(rng, 25.0, 70.0), mm(rng, 40.0, 150.0));
    let mut v = ring(sides, r, -h / 2.0);
    v.extend(ring(sides, r, h / 2.0));
    Family::Prism.mesh(
        v,
        Symmetry::about_z(sides, true),
        vec![("sides", sides as f64), ("circumradius", r), ("height", h)],
    )
}

/// One object of [`Family::Frustum`].
fn draw_frustum<R: Rng + ?Sized>(rng: &mut R) -> Generated {
    let sides = [4, 5, 6, 7, 8, ROUND_SEGMENTS][rng.random_range(0..6usize)];
    let r = mm(rng, 30.0, 70.0);
    let top = r * rng.random_range(0.40..=0.85);
    let h = mm(rng, 50.0, 150.0);
    let mut v = ring(sides, r, 0.0);
    v.extend(ring(sides, top, h));
    Family::Frustum.mesh(
        v,
        Symmetry::about_z(sides, false),
        vec![
            ("sides", sides as f64),
            ("bottom_circumradius", r),
            ("top_circumradius", top),
            ("height", h),
        ],
    )
}

/// One object of [`Family::Pyramid`].
fn draw_pyramid<R: Rng + ?Sized>(rng: &mut R) -> Generated {
    let sides = rng.random_range(3..=6usize);
    let (r, h) = (mm(rng, 35.0, 70.0), mm(rng, 50.0, 130.0));
    let mut v = ring(sides, r, 0.0);
    v.push(Point3::new(0.0, 0.0, h));
    Family::Pyramid.mesh(
        v,
        Symmetry::about_z(sides, false),
        vec![("sides", sides as f64), ("circumradius", r), ("height", h)],
    )
}

/// One object of [`Family::Ellipsoid`].
fn draw_ellipsoid<R: Rng + ?Sized>(rng: &mut R) -> Generated {
    let axes = Vector3::new(
        mm(rng, 25.0, 70.0),
        mm(rng, 25.0, 70.0),
        mm(rng, 25.0, 70.0),
    );
    let v = sphere_mesh(8)
        .into_iter()
        .map(|p| p.coords.component_mul(&axes).into())
        .collect();
    // The mesh keeps the three half turns of an ellipsoid with three semi-axes.
    Family::Ellipsoid.mesh(
        v,
        Symmetry::half_turns(),
        vec![("a", axes.x), ("b", axes.y), ("c", axes.z)],
    )
}

/// One object of [`Family::Capsule`].
fn draw_capsule<R: Rng + ?Sized>(rng: &mut R) -> Generated {
    let (r, length) = (mm(rng, 20.0, 45.0), mm(rng, 30.0, 100.0));
    // A sphere mesh split at its equator, the halves moved apart along z, then laid
    // along x.
    let v = sphere_mesh(6)
        .into_iter()
        .flat_map(|p| {
            let p = p * r;
            let shift = length / 2.0 * p.z.signum();
            if p.z.abs() < 1e-12 {
                vec![
                    Point3::new(p.z - length / 2.0, p.y, p.x),
                    Point3::new(p.z + length / 2.0, p.y, p.x),
                ]
            } else {
                vec![Point3::new(p.z + shift, p.y, p.x)]
            }
        })
        .collect();
    Family::Capsule.mesh(
        v,
        Symmetry::Revolution {
            axis: Vector3::x_axis(),
            flip: true,
        },
        vec![("radius", r), ("length", length)],
    )
}

/// One object of [`Family::RandomHull`].
fn draw_random_hull<R: Rng + ?Sized>(rng: &mut R) -> Generated {
    let n = rng.random_range(10..=30usize);
    let axes = Vector3::new(
        mm(rng, 30.0, 70.0),
        mm(rng, 30.0, 70.0),
        mm(rng, 30.0, 70.0),
    );
    let v = (0..n)
        .map(|_| {
            let z: f64 = rng.random_range(-1.0..=1.0);
            let a: f64 = rng.random_range(0.0..TAU);
            let s = (1.0 - z * z).sqrt();
            let radial: f64 = rng.random_range(0.8..=1.0);
            Point3::from(Vector3::new(s * a.cos(), s * a.sin(), z).component_mul(&axes) * radial)
        })
        .collect();
    Family::RandomHull.mesh(
        v,
        Symmetry::none(),
        vec![
            ("points", n as f64),
            ("a", axes.x),
            ("b", axes.y),
            ("c", axes.z),
        ],
    )
}

fn singular(f: Family) -> &'static str {
    match f {
        Family::Frustum => "frustum",
        Family::RandomHull => "random_hull",
        other => other.name().strip_suffix('s').unwrap_or(other.name()),
    }
}

/// `n` points of a regular n-gon of circumradius `r` at height `z`, the first on +x.
fn ring(n: usize, r: f64, z: f64) -> Vec<Point3<f64>> {
    (0..n)
        .map(|k| {
            let a = TAU * k as f64 / n as f64;
            Point3::new(r * a.cos(), r * a.sin(), z)
        })
        .collect()
}

/// A unit sphere of `rings + 1` latitudes (poles included) and [`ROUND_SEGMENTS`] longitudes.
/// With an even `rings` it has an equator.
fn sphere_mesh(rings: usize) -> Vec<Point3<f64>> {
    let mut v = vec![Point3::new(0.0, 0.0, -1.0)];
    for i in 1..rings {
        let polar = PI * i as f64 / rings as f64;
        let (z, s) = (-polar.cos(), polar.sin());
        v.extend(ring(ROUND_SEGMENTS, s, z));
    }
    v.push(Point3::new(0.0, 0.0, 1.0));
    v
}
