//! Spatial repeatability of the fleet's tyre forces over the section on the initial road
//! ([`FleetRepeatability`], from [`crate::vehicle::repeatability`]): the loop collects the
//! force histories of its first increment ([`section_forces`]) and reduces them here.
//! (Kept in one place: the vehicle model owns what the measure means.)

use crate::vehicle::repeatability::VehicleRun;
use crate::vehicle::AxleForces;

/// How alike the fleet's vehicles load the section's spots, from their tyre forces over the
/// initial road ([`crate::vehicle::repeatability`]): one number each per realization.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FleetRepeatability {
    /// Spatial repeatability (Cole and Cebon): share-weighted mean Pearson correlation of the
    /// force histories (by road position) of **corresponding axles** of different vehicle types,
    /// pooled over axle positions; `None` for a fleet of one vehicle type.
    pub force_correlation: Option<f64>,
    /// 95th percentile of the fleet-normalised aggregate force `Σ_k w_k F_k(x)⁴ / mean` along
    /// the section (1 when every spot is loaded alike).
    pub force_concentration: f64,
    /// The same with the fatigue law's exponent k2 (Eq 10).
    pub force_concentration_fatigue: f64,
    /// The same with the subgrade law's exponent L2 (Eq 15).
    pub force_concentration_subgrade: f64,
    /// 95th percentile of `Σ_k w_k F_k(x)⁴` over its static value `Σ_k w_k W_k⁴`.
    pub aggregate_p95_static: f64,
    /// The same with the exponent k2.
    pub aggregate_p95_static_fatigue: f64,
    /// The same with the exponent L2.
    pub aggregate_p95_static_subgrade: f64,
}

/// The exponent of [`FleetRepeatability::force_concentration`] (the fourth-power law).
pub const REPEATABILITY_EXPONENT: f64 = 4.0;

/// Force histories by section point: series `k` starts at road sample `starts[k]`; the result
/// holds each series' forces at road samples `i0 .. i0 + n` (every series must cover them).
pub(super) fn section_forces(series: &[&[f64]], starts: &[usize], i0: usize, n: usize) -> AxleForces {
    AxleForces {
        first_index: vec![0; series.len()],
        forces_n: series.iter().zip(starts).map(|(f, &s)| f[i0 - s..i0 - s + n].to_vec()).collect(),
    }
}

/// [`FleetRepeatability`] of the fleet's runs, the aggregate force at the exponents 4, `k2`
/// (fatigue) and `l2` (subgrade).
pub(super) fn fleet_repeatability(runs: &[VehicleRun], k2: f64, l2: f64) -> FleetRepeatability {
    let m = crate::vehicle::repeatability::fleet_measures(runs, &[REPEATABILITY_EXPONENT, k2, l2]);
    let a = &m.aggregate;
    FleetRepeatability {
        force_correlation: m.axle_correlation,
        force_concentration: a[0].concentration(),
        force_concentration_fatigue: a[1].concentration(),
        force_concentration_subgrade: a[2].concentration(),
        aggregate_p95_static: a[0].p95_over_static(),
        aggregate_p95_static_fatigue: a[1].p95_over_static(),
        aggregate_p95_static_subgrade: a[2].p95_over_static(),
    }
}
