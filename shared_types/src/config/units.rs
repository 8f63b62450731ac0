//! Units that config keys are written in but code computes in: a key says its unit (`_deg`),
//! the value type converts where it is read, so no option is declared twice to hold a
//! converted copy.

use serde::{Deserialize, Serialize};

/// An angle written in degrees (a `_deg` key); the code reads it in radians.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Default, Serialize, Deserialize)]
#[serde(transparent)]
pub struct Degrees(pub f64);

impl Degrees {
    /// The angle in radians.
    pub fn rad(self) -> f64 {
        self.0.to_radians()
    }

    /// The angle in degrees, as written.
    pub fn deg(self) -> f64 {
        self.0
    }
}

impl std::fmt::Display for Degrees {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn degrees_read_from_toml_yield_radians() {
        #[derive(Deserialize)]
        struct T {
            a_deg: Degrees,
        }
        let t: T = toml::from_str("a_deg = 90.0").unwrap();
        assert_eq!(t.a_deg.deg(), 90.0);
        assert!((t.a_deg.rad() - std::f64::consts::FRAC_PI_2).abs() < 1e-12);
    }
}
