//! One WLPPM instance: the whole-life loop (DESIGN.md §2, "One increment", "Criteria").
//!
//! (The loop itself is being written; this file currently holds the output types that the store
//! and the aggregator consume.)

use serde::{Deserialize, Serialize};

/// The damage mode by which a pavement reaches a criterion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum FailureMode {
    /// 95th-percentile rut depth reached the threshold.
    Rut,
    /// 95th-percentile fatigue damage reached the threshold.
    Fatigue,
}

impl FailureMode {
    /// "rut" or "fatigue", as written to tables and summary.json.
    pub fn as_str(&self) -> &'static str {
        match self {
            FailureMode::Rut => "rut",
            FailureMode::Fatigue => "fatigue",
        }
    }
}

/// Pass counts at which each criterion was first reached (linear interpolation between
/// increments), `None` if not reached within the horizon.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct CriterionPasses {
    /// 95th-percentile rut depth reached its threshold.
    pub rut: Option<f64>,
    /// 95th-percentile fatigue damage reached its threshold.
    pub fatigue: Option<f64>,
}

impl CriterionPasses {
    /// The earlier of the two, with its mode (rut wins an exact tie).
    pub fn first(&self) -> Option<(f64, FailureMode)> {
        match (self.rut, self.fatigue) {
            (Some(r), Some(f)) if f < r => Some((f, FailureMode::Fatigue)),
            (Some(r), _) => Some((r, FailureMode::Rut)),
            (None, Some(f)) => Some((f, FailureMode::Fatigue)),
            (None, None) => None,
        }
    }
}

/// The state of the section after one increment (one row of the history table).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct IncrementRecord {
    /// Increment number, 1-based (row 0 of a history is the initial state, increment 0).
    pub increment: u32,
    /// Cumulative passes of the whole fleet at the end of the increment.
    pub passes: f64,
    /// Elapsed time at the end of the increment (years).
    pub years: f64,
    /// Mean air temperature over the increment (°C).
    pub air_temperature_c: f64,
    /// Mean rut depth over the section's points (mm).
    pub rut_mean_mm: f64,
    /// 95th-percentile rut depth over the points (mm).
    pub rut_p95_mm: f64,
    /// Largest rut depth (mm).
    pub rut_max_mm: f64,
    /// Mean asphalt (viscous) part of the rut (mm).
    pub rut_asphalt_mean_mm: f64,
    /// Mean subgrade + granular part of the rut (mm).
    pub rut_subgrade_mean_mm: f64,
    /// Mean Miner fatigue damage over the points.
    pub fatigue_mean: f64,
    /// 95th-percentile fatigue damage.
    pub fatigue_p95: f64,
    /// Largest fatigue damage.
    pub fatigue_max: f64,
    /// IRI of the section's current profile (mm/m).
    pub iri_mm_per_m: f64,
    /// Mean asphalt modulus ratio E/E0 over the sub-sections (the discretised Eq 16 levels).
    pub modulus_ratio_mean: f64,
    /// Wheel lift-off events summed over the fleet's simulated runs in this increment.
    pub liftoff_events: u64,
}
