//! Shortest Dubins paths (forward-only, bounded curvature) between planar poses.

use std::f64::consts::TAU;

/// One of the six Dubins words; L = left turn, R = right turn, S = straight.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Word {
    /// Left, straight, left.
    Lsl,
    /// Right, straight, right.
    Rsr,
    /// Left, straight, right.
    Lsr,
    /// Right, straight, left.
    Rsl,
    /// Right, left, right.
    Rlr,
    /// Left, right, left.
    Lrl,
}

/// A Dubins path: start pose, turning radius, word and segment lengths (normalised by radius).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DubinsPath {
    /// Start (x, y, heading).
    pub start: (f64, f64, f64),
    /// Turning radius (m).
    pub radius: f64,
    /// The word.
    pub word: Word,
    /// Segment lengths divided by the radius.
    pub lengths: [f64; 3],
}

fn m2pi(a: f64) -> f64 {
    a.rem_euclid(TAU)
}

/// The shortest path from `start` to `goal` (x, y, heading) with turning `radius`.
pub fn dubins_path(
    start: (f64, f64, f64),
    goal: (f64, f64, f64),
    radius: f64,
) -> Option<DubinsPath> {
    if radius.is_nan()
        || radius <= 0.0
        || [start.0, start.1, start.2, goal.0, goal.1, goal.2]
            .iter()
            .any(|v| !v.is_finite())
    {
        return None;
    }
    let dx = goal.0 - start.0;
    let dy = goal.1 - start.1;
    let d = (dx * dx + dy * dy).sqrt() / radius;
    let theta = m2pi(dy.atan2(dx));
    let a = m2pi(start.2 - theta);
    let b = m2pi(goal.2 - theta);
    let (sa, ca, sb, cb) = (a.sin(), a.cos(), b.sin(), b.cos());
    let cab = (a - b).cos();
    let mut best: Option<(f64, Word, [f64; 3])> = None;
    let mut consider = |word, l: Option<[f64; 3]>| {
        if let Some(l) = l {
            let total = l[0] + l[1] + l[2];
            if best.map(|b| total < b.0).unwrap_or(true) {
                best = Some((total, word, l));
            }
        }
    };
    // LSL
    let p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sa - sb);
    consider(
        Word::Lsl,
        (p2 >= 0.0).then(|| {
            let tmp = (cb - ca).atan2(d + sa - sb);
            [m2pi(tmp - a), p2.sqrt(), m2pi(b - tmp)]
        }),
    );
    // RSR
    let p2 = 2.0 + d * d - 2.0 * cab + 2.0 * d * (sb - sa);
    consider(
        Word::Rsr,
        (p2 >= 0.0).then(|| {
            let tmp = (ca - cb).atan2(d - sa + sb);
            [m2pi(a - tmp), p2.sqrt(), m2pi(tmp - b)]
        }),
    );
    // LSR
    let p2 = -2.0 + d * d + 2.0 * cab + 2.0 * d * (sa + sb);
    consider(
        Word::Lsr,
        (p2 >= 0.0).then(|| {
            let p = p2.sqrt();
            let tmp = (-ca - cb).atan2(d + sa + sb) - (-2.0f64).atan2(p);
            [m2pi(tmp - a), p, m2pi(tmp - b)]
        }),
    );
    // RSL
    let p2 = -2.0 + d * d + 2.0 * cab - 2.0 * d * (sa + sb);
    consider(
        Word::Rsl,
        (p2 >= 0.0).then(|| {
            let p = p2.sqrt();
            let tmp = (ca + cb).atan2(d - sa - sb) - 2.0f64.atan2(p);
            [m2pi(a - tmp), p, m2pi(b - tmp)]
        }),
    );
    // RLR
    let tmp = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sa - sb)) / 8.0;
    consider(
        Word::Rlr,
        (tmp.abs() <= 1.0).then(|| {
            let p = m2pi(TAU - tmp.acos());
            let t = m2pi(a - (ca - cb).atan2(d - sa + sb) + p / 2.0);
            [t, p, m2pi(a - b - t + p)]
        }),
    );
    // LRL
    let tmp = (6.0 - d * d + 2.0 * cab + 2.0 * d * (sb - sa)) / 8.0;
    consider(
        Word::Lrl,
        (tmp.abs() <= 1.0).then(|| {
            let p = m2pi(TAU - tmp.acos());
            let t = m2pi(-a - (ca - cb).atan2(d + sa - sb) + p / 2.0);
            [t, p, m2pi(m2pi(b) - a - t + p)]
        }),
    );
    best.map(|(_, word, lengths)| DubinsPath {
        start,
        radius,
        word,
        lengths,
    })
}

impl DubinsPath {
    /// Path length (m).
    pub fn length(&self) -> f64 {
        self.lengths.iter().sum::<f64>() * self.radius
    }

    fn kinds(&self) -> [char; 3] {
        match self.word {
            Word::Lsl => ['L', 'S', 'L'],
            Word::Rsr => ['R', 'S', 'R'],
            Word::Lsr => ['L', 'S', 'R'],
            Word::Rsl => ['R', 'S', 'L'],
            Word::Rlr => ['R', 'L', 'R'],
            Word::Lrl => ['L', 'R', 'L'],
        }
    }

    /// The pose at arc length `s` (m) from the start.
    pub fn at(&self, s: f64) -> (f64, f64, f64) {
        let r = self.radius;
        let mut remaining = (s / r).clamp(0.0, self.lengths.iter().sum());
        let (mut x, mut y, mut th) = (0.0, 0.0, self.start.2);
        for (kind, len) in self.kinds().into_iter().zip(self.lengths) {
            let seg = remaining.min(len);
            match kind {
                'L' => {
                    x += (th + seg).sin() - th.sin();
                    y += -(th + seg).cos() + th.cos();
                    th += seg;
                }
                'R' => {
                    x += -(th - seg).sin() + th.sin();
                    y += (th - seg).cos() - th.cos();
                    th -= seg;
                }
                _ => {
                    x += seg * th.cos();
                    y += seg * th.sin();
                }
            }
            remaining -= seg;
            if remaining <= 0.0 {
                break;
            }
        }
        (self.start.0 + x * r, self.start.1 + y * r, th)
    }

    /// Poses every `step` metres, the start excluded and the end included.
    pub fn sample(&self, step: f64) -> Vec<(f64, f64, f64)> {
        let len = self.length();
        let n = ((len / step).ceil() as usize).max(1);
        (1..=n)
            .map(|i| self.at(len * i as f64 / n as f64))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: (f64, f64, f64), b: (f64, f64, f64)) -> bool {
        let dth = (a.2 - b.2).sin().abs() + (1.0 - (a.2 - b.2).cos()).abs();
        (a.0 - b.0).abs() < 1e-6 && (a.1 - b.1).abs() < 1e-6 && dth < 1e-6
    }

    #[test]
    fn reaches_the_goal_for_many_pairs() {
        let mut seed = 1u64;
        let mut next = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        for _ in 0..500 {
            let s = (next() - 0.5, next() - 0.5, (next() - 0.5) * 6.0);
            let g = (next() - 0.5, next() - 0.5, (next() - 0.5) * 6.0);
            let p = dubins_path(s, g, 0.125).expect("a Dubins path always exists");
            assert!(
                close(p.at(p.length()), g),
                "{:?} -> {:?}: {:?} {:?}",
                s,
                g,
                p.word,
                p.at(p.length())
            );
            assert!(p.length() >= ((g.0 - s.0).powi(2) + (g.1 - s.1).powi(2)).sqrt() - 1e-9);
        }
    }

    #[test]
    fn straight_ahead_is_a_straight_line() {
        let p = dubins_path((0.0, 0.0, 0.0), (0.3, 0.0, 0.0), 0.125).unwrap();
        assert!((p.length() - 0.3).abs() < 1e-9);
        let samples = p.sample(0.015);
        assert_eq!(samples.len(), 20);
        assert!(samples.iter().all(|s| s.1.abs() < 1e-9));
    }
}
