//! Rates with their 95 % intervals and medians, as the experiments report them.

use serde::{Deserialize, Serialize};

/// The normal quantile of a two-sided 95 % interval.
const Z95: f64 = 1.959_963_984_540_054;

/// `k` successes in `n` trials, with the Wilson score 95 % interval of the rate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Rate {
    /// Successes.
    pub k: usize,
    /// Trials.
    pub n: usize,
    /// `k / n` (0 when there were no trials).
    pub rate: f64,
    /// Lower end of the 95 % interval.
    pub lo: f64,
    /// Upper end of the 95 % interval.
    pub hi: f64,
}

impl Rate {
    /// The rate of `k` in `n` (`k` is capped at `n`).
    pub fn of(k: usize, n: usize) -> Rate {
        let k = k.min(n);
        if n == 0 {
            return Rate {
                k,
                n,
                rate: 0.0,
                lo: 0.0,
                hi: 1.0,
            };
        }
        let (kf, nf) = (k as f64, n as f64);
        let p = kf / nf;
        let z2 = Z95 * Z95;
        let centre = (p + z2 / (2.0 * nf)) / (1.0 + z2 / nf);
        let half = Z95 / (1.0 + z2 / nf) * (p * (1.0 - p) / nf + z2 / (4.0 * nf * nf)).sqrt();
        Rate {
            k,
            n,
            rate: p,
            lo: (centre - half).max(0.0),
            hi: (centre + half).min(1.0),
        }
    }

    /// The rate of the `true`s among `flags`.
    pub fn count(flags: impl IntoIterator<Item = bool>) -> Rate {
        let (mut k, mut n) = (0, 0);
        for f in flags {
            n += 1;
            k += usize::from(f);
        }
        Rate::of(k, n)
    }

    /// Whether the two intervals overlap (the rates are tied at 95 %, loosely).
    pub fn overlaps(&self, other: &Rate) -> bool {
        self.lo <= other.hi && other.lo <= self.hi
    }

    /// `0.83 [0.75, 0.89]`, or `–` without trials.
    pub fn cell(&self) -> String {
        if self.n == 0 {
            "–".to_string()
        } else {
            format!("{:.2} [{:.2}, {:.2}]", self.rate, self.lo, self.hi)
        }
    }
}

/// The median of `values` (the mean of the middle two for an even count); `None` when empty.
pub fn median(values: impl IntoIterator<Item = f64>) -> Option<f64> {
    let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
    if v.is_empty() {
        return None;
    }
    v.sort_by(f64::total_cmp);
    let m = v.len() / 2;
    Some(if v.len() % 2 == 1 {
        v[m]
    } else {
        (v[m - 1] + v[m]) / 2.0
    })
}

/// A median for a table cell, `–` when there is none.
pub fn cell(value: Option<f64>, decimals: usize) -> String {
    value.map_or_else(|| "–".to_string(), |v| format!("{v:.decimals$}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wilson_intervals_match_known_values() {
        // 8 of 10: the Wilson interval is [0.490, 0.943].
        let r = Rate::of(8, 10);
        assert!((r.rate - 0.8).abs() < 1e-12);
        assert!((r.lo - 0.4902).abs() < 1e-3, "{r:?}");
        assert!((r.hi - 0.9433).abs() < 1e-3, "{r:?}");
        // The ends stay inside [0, 1] and a certain rate keeps a finite interval.
        let all = Rate::of(20, 20);
        assert_eq!(all.hi, 1.0);
        assert!(all.lo > 0.8 && all.lo < 1.0);
        let none = Rate::of(0, 20);
        assert_eq!(none.lo, 0.0);
        assert!(none.hi > 0.0 && none.hi < 0.2);
        assert_eq!(Rate::of(0, 0).cell(), "–");
        assert!(Rate::of(8, 10).overlaps(&Rate::of(5, 10)));
        assert!(!Rate::of(100, 100).overlaps(&Rate::of(0, 100)));
    }

    #[test]
    fn medians_skip_non_finite_values() {
        assert_eq!(median([3.0, 1.0, 2.0]), Some(2.0));
        assert_eq!(median([4.0, 1.0, 2.0, 3.0]), Some(2.5));
        assert_eq!(median([f64::NAN, 1.0]), Some(1.0));
        assert_eq!(median(std::iter::empty()), None);
        assert_eq!(cell(None, 1), "–");
        assert_eq!(cell(Some(1.25), 1), "1.2");
    }
}
