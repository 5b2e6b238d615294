//! Tyre contact geometry: how one wheel's force is spread over circular contact areas.
//!
//! Contact radii from the paper ("Pavement primary response model"): single 108 mm, super-single
//! 135 mm; duals are two circles of 108 mm. Dual spacing 0.35 m centre to centre (docs/model.md §2).
//! The response line (the wheel path whose points are evaluated) runs under the centre of the first
//! circle. Pressures are uniform over each circle.

use serde::{Deserialize, Serialize};

/// One circular contact area, positioned relative to the response line.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactCircle {
    /// Lateral offset of the circle centre from the response line (m).
    pub lateral_m: f64,
    /// Contact radius (m).
    pub radius_m: f64,
    /// Fraction of the wheel force carried by this circle (the fractions of a tyre sum to 1).
    pub load_fraction: f64,
}

/// Tyre configuration of one wheel (one quarter-car).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Tyre {
    /// One wide tyre on one circle (paper: r = 0.135 m).
    SuperSingle {
        /// Contact radius (m).
        radius_m: f64,
    },
    /// One conventional tyre on one circle (paper: r = 0.108 m).
    Single {
        /// Contact radius (m).
        radius_m: f64,
    },
    /// Two equal tyres side by side, each carrying half the wheel force; the response line runs
    /// under the centre of one of them.
    Dual {
        /// Contact radius of each tyre (m).
        radius_m: f64,
        /// Centre-to-centre spacing (m).
        spacing_m: f64,
    },
}

impl Tyre {
    /// The paper's super-single: r = 0.135 m.
    pub const fn super_single() -> Self {
        Tyre::SuperSingle { radius_m: 0.135 }
    }
    /// The paper's single tyre: r = 0.108 m.
    pub const fn single() -> Self {
        Tyre::Single { radius_m: 0.108 }
    }
    /// The paper's dual: two circles r = 0.108 m, 0.35 m apart (spacing from docs/model.md §2).
    pub const fn dual() -> Self {
        Tyre::Dual { radius_m: 0.108, spacing_m: 0.35 }
    }

    /// The contact circles, relative to the response line, with their share of the wheel force.
    pub fn circles(&self) -> Vec<ContactCircle> {
        match *self {
            Tyre::SuperSingle { radius_m } | Tyre::Single { radius_m } => {
                vec![ContactCircle { lateral_m: 0.0, radius_m, load_fraction: 1.0 }]
            }
            Tyre::Dual { radius_m, spacing_m } => vec![
                ContactCircle { lateral_m: 0.0, radius_m, load_fraction: 0.5 },
                ContactCircle { lateral_m: spacing_m, radius_m, load_fraction: 0.5 },
            ],
        }
    }

    /// A short stable name, used in keys and table file names.
    pub fn name(&self) -> &'static str {
        match self {
            Tyre::SuperSingle { .. } => "super-single",
            Tyre::Single { .. } => "single",
            Tyre::Dual { .. } => "dual",
        }
    }

    /// Checks the geometry: radii > 0, dual spacing at least two radii (the circles must not overlap).
    pub fn validate(&self) -> Result<(), String> {
        let (r, s) = match *self {
            Tyre::SuperSingle { radius_m } | Tyre::Single { radius_m } => (radius_m, None),
            Tyre::Dual { radius_m, spacing_m } => (radius_m, Some(spacing_m)),
        };
        if !(r.is_finite() && r > 0.0) {
            return Err(format!("radius_m must be a finite number > 0, got {r}"));
        }
        if let Some(s) = s {
            if !(s.is_finite() && s >= 2.0 * r) {
                return Err(format!("spacing_m must be ≥ 2·radius_m = {} (no overlap), got {s}", 2.0 * r));
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn load_fractions_sum_to_one() {
        for t in [Tyre::super_single(), Tyre::single(), Tyre::dual()] {
            let s: f64 = t.circles().iter().map(|c| c.load_fraction).sum();
            assert!((s - 1.0).abs() < 1e-15, "{t:?}");
            assert!(t.validate().is_ok());
        }
        assert!(Tyre::Dual { radius_m: 0.108, spacing_m: 0.2 }.validate().is_err());
        assert!(Tyre::Single { radius_m: -0.1 }.validate().is_err());
    }
}
