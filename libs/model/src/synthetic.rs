//! Synthetic grasp-reorient records on cuboids, for tests, benches and smoke training.
//!
//! A box with edges in 3–15 cm rests on the table at a random yaw; the two palms sit on a pair of
//! opposite side faces (right palm on the face towards −y); the subgoal turns the box a quarter
//! turn about the palm axis so that one adjacent face (the mask) lands on the table.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::sample::{Pose7, Sample};

type V3 = [f32; 3];

fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn scaled(a: V3, s: f32) -> V3 {
    [a[0] * s, a[1] * s, a[2] * s]
}

fn add(a: V3, b: V3) -> V3 {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// Quaternion xyzw of the rotation matrix with columns `x`, `y`, `z`.
pub fn quat_from_axes(x: V3, y: V3, z: V3) -> [f32; 4] {
    let (m00, m11, m22) = (x[0], y[1], z[2]);
    let trace = m00 + m11 + m22;
    let q = if trace > 0.0 {
        let s = (trace + 1.0).sqrt() * 2.0;
        [
            (y[2] - z[1]) / s,
            (z[0] - x[2]) / s,
            (x[1] - y[0]) / s,
            0.25 * s,
        ]
    } else if m00 > m11 && m00 > m22 {
        let s = (1.0 + m00 - m11 - m22).sqrt() * 2.0;
        [
            0.25 * s,
            (y[0] + x[1]) / s,
            (z[0] + x[2]) / s,
            (y[2] - z[1]) / s,
        ]
    } else if m11 > m22 {
        let s = (1.0 + m11 - m00 - m22).sqrt() * 2.0;
        [
            (y[0] + x[1]) / s,
            0.25 * s,
            (z[1] + y[2]) / s,
            (z[0] - x[2]) / s,
        ]
    } else {
        let s = (1.0 + m22 - m00 - m11).sqrt() * 2.0;
        [
            (z[0] + x[2]) / s,
            (z[1] + y[2]) / s,
            0.25 * s,
            (x[1] - y[0]) / s,
        ]
    };
    if q[3] < 0.0 {
        [-q[0], -q[1], -q[2], -q[3]]
    } else {
        q
    }
}

/// Rotates `v` by the unit quaternion `q` (xyzw).
pub fn rotate(q: [f32; 4], v: V3) -> V3 {
    let u = [q[0], q[1], q[2]];
    let t = scaled(cross(u, v), 2.0);
    add(add(v, scaled(t, q[3])), cross(u, t))
}

/// A box resting on the table: its edges, its centre and its axes in the world.
struct Cuboid {
    dims: V3,
    centre: V3,
    axes: [V3; 3],
}

impl Cuboid {
    /// A box with edges in 3–15 cm at a random yaw and place in the grasp region.
    fn random(rng: &mut ChaCha8Rng) -> Cuboid {
        let dims: V3 = [
            rng.random_range(0.03..0.15),
            rng.random_range(0.03..0.15),
            rng.random_range(0.03..0.15),
        ];
        let yaw: f32 = rng.random_range(-std::f32::consts::PI..std::f32::consts::PI);
        let centre: V3 = [
            rng.random_range(0.35..0.45),
            rng.random_range(-0.1..0.1),
            dims[2] / 2.0,
        ];
        let axes: [V3; 3] = [
            [yaw.cos(), yaw.sin(), 0.0],
            [-yaw.sin(), yaw.cos(), 0.0],
            [0.0, 0.0, 1.0],
        ];
        Cuboid { dims, centre, axes }
    }

    /// The world point of box coordinates `local`.
    fn world(&self, local: V3) -> V3 {
        let mut p = self.centre;
        for (axis, l) in self.axes.iter().zip(local) {
            p = add(p, scaled(*axis, l));
        }
        p
    }

    /// `num_points` points on the six faces, by area, and which of them lie on the mask face
    /// (the `s`·`b` one).
    fn surface_points(
        &self,
        num_points: usize,
        (b, s): (usize, f32),
        rng: &mut ChaCha8Rng,
    ) -> (Vec<V3>, Vec<bool>) {
        let dims = self.dims;
        let areas: Vec<f32> = (0..6)
            .map(|f| {
                let axis = f / 2;
                dims[(axis + 1) % 3] * dims[(axis + 2) % 3]
            })
            .collect();
        let total: f32 = areas.iter().sum();
        let mut points = Vec::with_capacity(num_points);
        let mut mask = Vec::with_capacity(num_points);
        for _ in 0..num_points {
            let mut pick = rng.random_range(0.0..total);
            let mut face = 5;
            for (f, area) in areas.iter().enumerate() {
                if pick < *area {
                    face = f;
                    break;
                }
                pick -= area;
            }
            let (axis, sign) = (face / 2, if face % 2 == 0 { 1.0 } else { -1.0 });
            let mut local = [0.0f32; 3];
            for (k, l) in local.iter_mut().enumerate() {
                *l = if k == axis {
                    sign * dims[k] / 2.0
                } else {
                    rng.random_range(-0.5..0.5) * dims[k]
                };
            }
            points.push(self.world(local));
            mask.push(axis == b && sign == s);
        }
        (points, mask)
    }

    /// The right and left palms on the ±`a` faces near their middles: y axis into the object,
    /// z up; the right palm on the face towards −y.
    fn palms(&self, (a, b): (usize, usize), rng: &mut ChaCha8Rng) -> (Pose7, Pose7) {
        let palm = |sign: f32, rng: &mut ChaCha8Rng| -> Pose7 {
            let mut local = [0.0f32; 3];
            local[a] = sign * self.dims[a] / 2.0;
            local[b] = rng.random_range(-0.3..0.3) * self.dims[b];
            local[2] = rng.random_range(-0.3..0.3) * self.dims[2];
            let p = self.world(local);
            let y = scaled(self.axes[a], -sign);
            let z = [0.0, 0.0, 1.0];
            let q = quat_from_axes(cross(y, z), y, z);
            [p[0], p[1], p[2], q[0], q[1], q[2], q[3]]
        };
        let plus_towards_minus_y = self.axes[a][1] < 0.0;
        let (right_sign, left_sign) = if plus_towards_minus_y {
            (1.0, -1.0)
        } else {
            (-1.0, 1.0)
        };
        let palm_right = palm(right_sign, rng);
        let palm_left = palm(left_sign, rng);
        (palm_right, palm_left)
    }

    /// T: a quarter turn about the `a` axis taking the `s`·`b` face's normal to −z, then onto
    /// the table.
    fn quarter_turn(&self, (a, b): (usize, usize), s: f32) -> Pose7 {
        let axes = self.axes;
        let sigma = cross(axes[a], axes[b])[2];
        let theta = -s * sigma * std::f32::consts::FRAC_PI_2;
        let half = theta / 2.0;
        let q = [
            axes[a][0] * half.sin(),
            axes[a][1] * half.sin(),
            axes[a][2] * half.sin(),
            half.cos(),
        ];
        let centre = self.centre;
        let new_centre = [centre[0], centre[1], self.dims[b] / 2.0];
        let moved = rotate(q, centre);
        let t = [
            new_centre[0] - moved[0],
            new_centre[1] - moved[1],
            new_centre[2] - moved[2],
        ];
        [t[0], t[1], t[2], q[0], q[1], q[2], q[3]]
    }
}

/// One record on a random cuboid of `num_points` surface points.
pub fn cuboid_sample(rng: &mut ChaCha8Rng, num_points: usize) -> Sample {
    let cuboid = Cuboid::random(rng);
    // Palms on the ±a faces, the mask on the s·b face.
    let a = rng.random_range(0..2usize);
    let b = 1 - a;
    let s: f32 = if rng.random_bool(0.5) { 1.0 } else { -1.0 };
    let (points, mask) = cuboid.surface_points(num_points, (b, s), rng);
    let (palm_right, palm_left) = cuboid.palms((a, b), rng);
    Sample {
        points,
        mask,
        palm_right,
        palm_left,
        transform: cuboid.quarter_turn((a, b), s),
    }
}

/// `count` seeded cuboid records.
pub fn cuboid_dataset(count: usize, num_points: usize, seed: u64) -> Vec<Sample> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    (0..count)
        .map(|_| cuboid_sample(&mut rng, num_points))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cuboid_records_put_the_mask_face_on_the_table_and_palms_on_the_cloud() {
        for s in cuboid_dataset(50, 100, 7) {
            s.validate(100).unwrap();
            assert!(s.mask.iter().any(|m| *m));
            assert!(s.points.iter().all(|p| p[2] >= -1e-6));
            let q = [
                s.transform[3],
                s.transform[4],
                s.transform[5],
                s.transform[6],
            ];
            let t = [s.transform[0], s.transform[1], s.transform[2]];
            let after: Vec<V3> = s.points.iter().map(|p| add(rotate(q, *p), t)).collect();
            let lowest = after.iter().map(|p| p[2]).fold(f32::INFINITY, f32::min);
            assert!(lowest.abs() < 1e-4, "lowest point after T at {lowest}");
            for (p, m) in after.iter().zip(&s.mask) {
                if *m {
                    assert!(p[2].abs() < 1e-4, "masked point ends at z = {}", p[2]);
                }
            }
            // The right palm's y axis points into the object from its −y side.
            let qr = [
                s.palm_right[3],
                s.palm_right[4],
                s.palm_right[5],
                s.palm_right[6],
            ];
            assert!(rotate(qr, [0.0, 1.0, 0.0])[1] >= -1e-6);
        }
    }
}
