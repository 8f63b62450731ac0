//! Object families: each a parametric shape with parameter ranges, drawn from a seed, centred on
//! its centre of mass, with the symmetry it has.

use std::f64::consts::{PI, TAU};

use nalgebra::{Point3, UnitQuaternion, Vector3};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};
use shared_types::ObjectShape;
use shared_types::shape::MAX_MESH_VERTICES;
use thiserror::Error;

use crate::mass::hull_mass;
use crate::meshes;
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
    /// L-shaped slabs: two bars joined at a right angle (not convex).
    LShape,
    /// T-shaped slabs: a bar with a stem from its middle (not convex).
    TShape,
    /// Bottles: a round body, a shoulder and a neck (not convex).
    Bottle,
    /// Mugs: round cups open at the top, without a handle (not convex).
    Mug,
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
    pub const ALL: [Family; 12] = [
        Family::Cuboid,
        Family::Cylinder,
        Family::Prism,
        Family::Frustum,
        Family::Pyramid,
        Family::Ellipsoid,
        Family::Capsule,
        Family::RandomHull,
        Family::LShape,
        Family::TShape,
        Family::Bottle,
        Family::Mug,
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
            Family::LShape => "l_shapes",
            Family::TShape => "t_shapes",
            Family::Bottle => "bottles",
            Family::Mug => "mugs",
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
    /// cylinders and ellipsoids, T-shapes beside L-shapes and mugs beside bottles: a sampler
    /// that learnt surfaces, not families, handles them.
    pub fn held_out(self) -> bool {
        matches!(
            self,
            Family::Frustum | Family::Capsule | Family::TShape | Family::Mug
        )
    }

    /// Whether the family's objects are their own convex hulls.
    pub fn convex(self) -> bool {
        !matches!(
            self,
            Family::LShape | Family::TShape | Family::Bottle | Family::Mug
        )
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
            Family::LShape => "legs 70-150 mm long, 25-50 mm wide, 40-90 mm thick",
            Family::TShape => {
                "bar 80-150 mm, stem 50-110 mm beyond it, each 25-45 mm wide, 40-90 mm thick"
            }
            Family::Bottle => {
                "radius 25-45 mm, body 60-110 mm, shoulder 15-30 mm, neck 35-55 % of the \
                 radius and 15-35 mm long"
            }
            Family::Mug => "radius 30-50 mm, height 60-120 mm, wall 4-8 mm, bottom 6-10 mm",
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
            Family::LShape => draw_l_shape(rng),
            Family::TShape => draw_t_shape(rng),
            Family::Bottle => draw_bottle(rng),
            Family::Mug => draw_mug(rng),
        }
    }

    /// A closed triangle mesh, moved so that its centre of mass is the origin.
    fn trimesh(
        self,
        (vertices, triangles): (Vec<[f64; 3]>, Vec<[u32; 3]>),
        symmetry: Symmetry,
        params: Vec<(&'static str, f64)>,
    ) -> Generated {
        Generated {
            family: self,
            shape: ObjectShape::centred_trimesh(vertices, triangles),
            symmetry,
            params,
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
    // along x. Rings every 15°: with coarser ones, the fan of facets round a pole is flat
    // enough for a short capsule to stand on its end, which a round one cannot.
    let v = sphere_mesh(12)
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

/// One object of [`Family::LShape`].
fn draw_l_shape<R: Rng + ?Sized>(rng: &mut R) -> Generated {
    let (a, b) = (mm(rng, 70.0, 150.0), mm(rng, 70.0, 150.0));
    let (wa, wb) = (mm(rng, 25.0, 50.0), mm(rng, 25.0, 50.0));
    let h = mm(rng, 40.0, 90.0);
    // Leg a along x, leg b along y, meeting at the origin's corner.
    let outline = [[0.0, 0.0], [a, 0.0], [a, wa], [wb, wa], [wb, b], [0.0, b]];
    Family::LShape.trimesh(
        meshes::extrude(&outline, h),
        Symmetry::none(),
        vec![
            ("leg_x", a),
            ("leg_y", b),
            ("width_x", wa),
            ("width_y", wb),
            ("thickness", h),
        ],
    )
}

/// One object of [`Family::TShape`].
fn draw_t_shape<R: Rng + ?Sized>(rng: &mut R) -> Generated {
    let (bar, stem) = (mm(rng, 80.0, 150.0), mm(rng, 50.0, 110.0));
    let (wb, ws) = (mm(rng, 25.0, 45.0), mm(rng, 25.0, 45.0));
    let h = mm(rng, 40.0, 90.0);
    // The bar along x on top (y in [0, wb]), the stem down the y axis.
    let (x, s) = (bar / 2.0, ws / 2.0);
    let outline = [
        [-s, -stem],
        [s, -stem],
        [s, 0.0],
        [x, 0.0],
        [x, wb],
        [-x, wb],
        [-x, 0.0],
        [-s, 0.0],
    ];
    // Mirror-symmetric across the stem: the half turn about the stem's axis (y, through the
    // centre of mass at mid-thickness) maps it onto itself.
    Family::TShape.trimesh(
        meshes::extrude(&outline, h),
        Symmetry::Discrete(vec![
            UnitQuaternion::identity(),
            UnitQuaternion::from_axis_angle(&Vector3::y_axis(), PI),
        ]),
        vec![
            ("bar", bar),
            ("stem", stem),
            ("bar_width", wb),
            ("stem_width", ws),
            ("thickness", h),
        ],
    )
}

/// Segments about the axis of the bottles' and mugs' meshes.
pub const REVOLVED_SEGMENTS: usize = 24;

/// One object of [`Family::Bottle`].
fn draw_bottle<R: Rng + ?Sized>(rng: &mut R) -> Generated {
    let (r, body, shoulder) = (
        mm(rng, 25.0, 45.0),
        mm(rng, 60.0, 110.0),
        mm(rng, 15.0, 30.0),
    );
    let neck_r = r * rng.random_range(0.35..=0.55);
    let neck = mm(rng, 15.0, 35.0);
    let top = body + shoulder + neck;
    let profile = [
        [0.0, 0.0],
        [r, 0.0],
        [r, body],
        [neck_r, body + shoulder],
        [neck_r, top],
        [0.0, top],
    ];
    Family::Bottle.trimesh(
        meshes::revolve(&profile, REVOLVED_SEGMENTS),
        Symmetry::Revolution {
            axis: Vector3::z_axis(),
            flip: false,
        },
        vec![
            ("radius", r),
            ("body", body),
            ("shoulder", shoulder),
            ("neck_radius", neck_r),
            ("neck", neck),
        ],
    )
}

/// One object of [`Family::Mug`].
fn draw_mug<R: Rng + ?Sized>(rng: &mut R) -> Generated {
    let (r, h) = (mm(rng, 30.0, 50.0), mm(rng, 60.0, 120.0));
    let (wall, bottom) = (mm(rng, 4.0, 8.0), mm(rng, 6.0, 10.0));
    let profile = [
        [0.0, 0.0],
        [r, 0.0],
        [r, h],
        [r - wall, h],
        [r - wall, bottom],
        [0.0, bottom],
    ];
    Family::Mug.trimesh(
        meshes::revolve(&profile, REVOLVED_SEGMENTS),
        Symmetry::Revolution {
            axis: Vector3::z_axis(),
            flip: false,
        },
        vec![
            ("radius", r),
            ("height", h),
            ("wall", wall),
            ("bottom", bottom),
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
