//! One training record as the model sees it, and the labels derived from it.

/// Errors of a record that cannot be fed to the model.
#[derive(Debug, thiserror::Error)]
pub enum SampleError {
    /// The cloud does not have the model's point count.
    #[error("sample: {found} points, the model takes {expected}")]
    PointCount {
        /// Points in the record.
        found: usize,
        /// Points the model takes.
        expected: usize,
    },
    /// The mask length differs from the point count.
    #[error("sample: mask has {found} entries for {points} points")]
    MaskLength {
        /// Mask entries.
        found: usize,
        /// Points.
        points: usize,
    },
    /// A coordinate is NaN or infinite.
    #[error("sample: `{field}` holds a NaN or infinite value")]
    NotFinite {
        /// The field holding it.
        field: &'static str,
    },
}

/// Pose as position xyz followed by quaternion xyzw; all zeros marks an unused palm.
pub type Pose7 = [f32; 7];

/// One record: a segmented cloud and the skill parameters that worked on it (world frame, f32).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Sample {
    /// Object points, world frame, metres.
    pub points: Vec<[f32; 3]>,
    /// Per point: does it touch the table after the subgoal.
    pub mask: Vec<bool>,
    /// Right palm pose (pos + quat xyzw), all zeros if unused.
    pub palm_right: Pose7,
    /// Left palm pose (pos + quat xyzw), all zeros if unused.
    pub palm_left: Pose7,
    /// Subgoal transform T (pos + quat xyzw), world frame.
    pub transform: Pose7,
}

impl Sample {
    /// Checks the record against the model's point count and for non-finite values.
    pub fn validate(&self, num_points: usize) -> Result<(), SampleError> {
        if self.points.len() != num_points {
            return Err(SampleError::PointCount {
                found: self.points.len(),
                expected: num_points,
            });
        }
        if self.mask.len() != self.points.len() {
            return Err(SampleError::MaskLength {
                found: self.mask.len(),
                points: self.points.len(),
            });
        }
        if !self.points.iter().flatten().all(|v| v.is_finite()) {
            return Err(SampleError::NotFinite { field: "points" });
        }
        for (field, pose) in [
            ("palm_right", &self.palm_right),
            ("palm_left", &self.palm_left),
            ("transform", &self.transform),
        ] {
            if !pose.iter().all(|v| v.is_finite()) {
                return Err(SampleError::NotFinite { field });
            }
        }
        Ok(())
    }

    /// The two palms, right first.
    pub fn palms(&self) -> [&Pose7; 2] {
        [&self.palm_right, &self.palm_left]
    }

    /// Centroid of the cloud.
    pub fn centroid(&self) -> [f32; 3] {
        centroid(&self.points)
    }
}

/// Whether a palm slot is used (any non-zero entry).
pub fn palm_present(pose: &Pose7) -> bool {
    pose.iter().any(|v| *v != 0.0)
}

/// Mean of the points (zero for an empty cloud).
pub fn centroid(points: &[[f32; 3]]) -> [f32; 3] {
    let mut c = [0.0f64; 3];
    for p in points {
        for a in 0..3 {
            c[a] += f64::from(p[a]);
        }
    }
    let n = points.len().max(1) as f64;
    [(c[0] / n) as f32, (c[1] / n) as f32, (c[2] / n) as f32]
}

/// The existence label: the `count` points nearest a palm contact position are `true`.
///
/// Ties in distance go to the lower index, so the label is a pure function of its inputs.
///
/// ```
/// let points = [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [0.1, 0.0, 0.0]];
/// assert_eq!(model::contact_labels(&points, [0.0; 3], 2), vec![true, false, true]);
/// ```
pub fn contact_labels(points: &[[f32; 3]], contact: [f32; 3], count: usize) -> Vec<bool> {
    let mut order: Vec<(f32, usize)> = points
        .iter()
        .enumerate()
        .map(|(i, p)| (dist2(p, &contact), i))
        .collect();
    order.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    let mut label = vec![false; points.len()];
    for &(_, i) in order.iter().take(count) {
        label[i] = true;
    }
    label
}

pub(crate) fn dist2(a: &[f32; 3], b: &[f32; 3]) -> f32 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)
}

/// Indices of the `k` largest values, largest first (ties to the lower index; NaN ranks last).
pub fn top_k_indices(values: &[f32], k: usize) -> Vec<usize> {
    let mut order: Vec<usize> = (0..values.len()).collect();
    let key = |i: usize| {
        if values[i].is_nan() {
            f32::NEG_INFINITY
        } else {
            values[i]
        }
    };
    order.sort_by(|&a, &b| key(b).total_cmp(&key(a)).then(a.cmp(&b)));
    order.truncate(k);
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn contact_labels_mark_exactly_the_nearest_points() {
        let points: Vec<[f32; 3]> = (0..50).map(|i| [i as f32 * 0.01, 0.0, 0.0]).collect();
        let label = contact_labels(&points, [0.105, 0.0, 0.0], 4);
        let marked: Vec<usize> = (0..50).filter(|&i| label[i]).collect();
        assert_eq!(marked, vec![9, 10, 11, 12]);
        assert_eq!(
            contact_labels(&points, [0.0; 3], 100)
                .iter()
                .filter(|b| **b)
                .count(),
            50
        );
        assert!(contact_labels(&[], [0.0; 3], 20).is_empty());
    }

    #[test]
    fn contact_label_ties_go_to_the_lower_index() {
        let points = [[1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]];
        assert_eq!(
            contact_labels(&points, [0.0; 3], 1),
            vec![true, false, false]
        );
    }

    #[test]
    fn validate_names_the_bad_field() {
        let mut s = Sample {
            points: vec![[0.0; 3]; 4],
            mask: vec![false; 4],
            ..Default::default()
        };
        s.validate(4).unwrap();
        assert!(matches!(
            s.validate(5),
            Err(SampleError::PointCount {
                found: 4,
                expected: 5
            })
        ));
        s.palm_left[2] = f32::NAN;
        assert!(s.validate(4).unwrap_err().to_string().contains("palm_left"));
        s.palm_left[2] = 0.0;
        s.mask.pop();
        assert!(matches!(s.validate(4), Err(SampleError::MaskLength { .. })));
    }
}
