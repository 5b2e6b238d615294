//! The eight tables (row types, schemas) and their conversions from the simulation's and the
//! aggregator's types. The schema reference in the [`store`](super) module doc is generated
//! from these declarations ([`schema_markdown`](super::schema_markdown)) and a test keeps the two
//! in sync.

use crate::aggregate::{Criteria, Curve, GroupSummary, ReplicateMetrics, SummaryStats};
use crate::profile::sections::Levels;
use crate::simulation::{FailureMode, IncrementRecord, Snapshot, ValidityStop};
use crate::study::RealizationKey;
use crate::{Error, Result};

use super::column::table;

table! {
    /// `realizations`: one row per realization (status, seeds, lives, final state).
    RealizationRow = "realizations" {
        /// Case name (the paper's are "0"–"3").
        case: String [""],
        /// Subgrade rut exponent L2 of Eq 15.
        l2: f64 [""],
        /// Subgrade rut constant L1 of Eq 15 paired with `l2`.
        l1_mm: f64 ["mm"],
        /// Fleet name.
        fleet: String [""],
        /// Replicate number, 0-based.
        replicate: u32 [""],
        /// Seed of the surface-profile phase stream.
        surface_seed: u64 [""],
        /// Seed of the thickness-profile phase stream.
        thickness_seed: u64 [""],
        /// "ok" or "error".
        status: String [""],
        /// Error message when `status` = "error".
        error: Option<String> [""],
        /// Passes when the 95th-percentile rut first reached the critical depth.
        critical_rut_passes: Option<f64> ["passes"],
        /// Passes when the 95th-percentile fatigue first reached the critical damage.
        critical_fatigue_passes: Option<f64> ["passes"],
        /// Passes to critical conditions (earlier of the two).
        critical_passes: Option<f64> ["passes"],
        /// Passes when the 95th-percentile rut first reached the failure depth.
        failure_rut_passes: Option<f64> ["passes"],
        /// Passes when the 95th-percentile fatigue first reached the failure damage.
        failure_fatigue_passes: Option<f64> ["passes"],
        /// Passes to failure conditions (earlier of the two).
        failure_passes: Option<f64> ["passes"],
        /// "rut" or "fatigue" (the mode reached first; rut wins a tie); null if not failed.
        failure_mode: Option<String> [""],
        /// Cumulative passes at the end of the history.
        passes: Option<f64> ["passes"],
        /// Final mean rut depth.
        rut_mean_mm: Option<f64> ["mm"],
        /// Final 95th-percentile rut depth.
        rut_p95_mm: Option<f64> ["mm"],
        /// Final largest rut depth.
        rut_max_mm: Option<f64> ["mm"],
        /// Final mean asphalt (viscous) rut.
        rut_asphalt_mean_mm: Option<f64> ["mm"],
        /// Final mean subgrade + granular rut.
        rut_subgrade_mean_mm: Option<f64> ["mm"],
        /// Final 95th-percentile Miner fatigue damage.
        fatigue_p95: Option<f64> [""],
        /// Final largest Miner fatigue damage.
        fatigue_max: Option<f64> [""],
        /// Final IRI of the profile.
        iri_mm_per_m: Option<f64> ["mm/m"],
        /// Wheel lift-off events summed over the history.
        liftoff_events: Option<u64> [""],
        /// Passes at which the realization reached the model-validity stop (criteria.stop_rut_mm); null if it ran to the horizon.
        stopped_passes: Option<f64> ["passes"],
        /// Spatial repeatability (Cole and Cebon): share-weighted mean correlation of the tyre forces along the section of corresponding axles (same axle index) of different vehicle types, pooled over axle positions, on the initial road; null for static loads or one vehicle type.
        force_correlation: Option<f64> [""],
        /// Spatial repeatability: 95th percentile of the fleet-normalised aggregate force Σ w·F⁴ / mean along the section, on the initial road; null for static loads.
        force_concentration: Option<f64> [""],
        /// As `force_concentration` with the fatigue law's exponent k2 (Eq 10) instead of 4.
        force_concentration_fatigue: Option<f64> [""],
        /// As `force_concentration` with the subgrade law's exponent L2 (Eq 15) instead of 4.
        force_concentration_subgrade: Option<f64> [""],
        /// 95th percentile of the aggregate force Σ w·F⁴ along the section over its static value Σ w·W⁴, on the initial road; null for static loads.
        aggregate_p95_static: Option<f64> [""],
        /// As `aggregate_p95_static` with the exponent k2.
        aggregate_p95_static_fatigue: Option<f64> [""],
        /// As `aggregate_p95_static` with the exponent L2.
        aggregate_p95_static_subgrade: Option<f64> [""],
        /// The model-validity limits that fired at `stopped_passes`: "rut_p95_mm" (criteria.stop_rut_mm), "rut_max_mm" (500 mm at any point) or both joined by "+"; null if none.
        stop_limit: Option<String> [""],
        /// How far the first of those measures went past its limit at the stop (at most the growth of the increment that crossed it); null if none.
        stop_past_limit_mm: Option<f64> ["mm"],
    }
}

table! {
    /// `series`: per realization and increment, the columns the aggregation uses (written for
    /// every finished realization, whatever `output.histories` says).
    SeriesRow = "series" {
        /// Case name.
        case: String [""],
        /// Subgrade rut exponent L2.
        l2: f64 [""],
        /// Subgrade rut constant L1.
        l1_mm: f64 ["mm"],
        /// Fleet name.
        fleet: String [""],
        /// Replicate number.
        replicate: u32 [""],
        /// Increment number (0 = initial state).
        increment: u32 [""],
        /// Cumulative passes of the whole fleet at the end of the increment.
        passes: f64 ["passes"],
        /// 95th-percentile rut depth over the points.
        rut_p95_mm: f64 ["mm"],
        /// 95th-percentile Miner fatigue damage.
        fatigue_p95: f64 [""],
    }
}

table! {
    /// `histories`: one row per realization and increment (row 0 = initial state).
    HistoryRow = "histories" {
        /// Case name.
        case: String [""],
        /// Subgrade rut exponent L2.
        l2: f64 [""],
        /// Subgrade rut constant L1.
        l1_mm: f64 ["mm"],
        /// Fleet name.
        fleet: String [""],
        /// Replicate number.
        replicate: u32 [""],
        /// Increment number (0 = initial state).
        increment: u32 [""],
        /// Cumulative passes of the whole fleet at the end of the increment.
        passes: f64 ["passes"],
        /// Elapsed time at the end of the increment.
        years: f64 ["years"],
        /// Mean air temperature over the increment.
        air_temperature_c: f64 ["degC"],
        /// Mean rut depth over the section's points.
        rut_mean_mm: f64 ["mm"],
        /// 95th-percentile rut depth over the points.
        rut_p95_mm: f64 ["mm"],
        /// Largest rut depth.
        rut_max_mm: f64 ["mm"],
        /// Mean asphalt (viscous) rut.
        rut_asphalt_mean_mm: f64 ["mm"],
        /// Mean subgrade + granular rut.
        rut_subgrade_mean_mm: f64 ["mm"],
        /// Mean Miner fatigue damage.
        fatigue_mean: f64 [""],
        /// 95th-percentile Miner fatigue damage.
        fatigue_p95: f64 [""],
        /// Largest Miner fatigue damage.
        fatigue_max: f64 [""],
        /// IRI of the current profile.
        iri_mm_per_m: f64 ["mm/m"],
        /// Mean asphalt modulus ratio E/E0 over the sub-sections (Eq 16 levels).
        modulus_ratio_mean: f64 [""],
        /// Wheel lift-off events in this increment.
        liftoff_events: u64 [""],
    }
}

table! {
    /// `replicate_metrics`: Eq 18 and Eq 19 per realization (computed within its replicate).
    ReplicateMetricsRow = "replicate_metrics" {
        /// Case name.
        case: String [""],
        /// Subgrade rut exponent L2.
        l2: f64 [""],
        /// Subgrade rut constant L1.
        l1_mm: f64 ["mm"],
        /// Fleet name.
        fleet: String [""],
        /// Replicate number.
        replicate: u32 [""],
        /// Pavement Life Reduction Factor (Eq 18); null where undefined.
        plrf_percent: Option<f64> ["%"],
        /// Simulation Error (Eq 19); null where undefined.
        se_percent: Option<f64> ["%"],
    }
}

table! {
    /// `group_summary`: statistics over replicates per (L2, fleet, case) — the columns of
    /// summary.json's groups, flattened.
    GroupSummaryRow = "group_summary" {
        /// Subgrade rut exponent L2.
        l2: f64 [""],
        /// Subgrade rut constant L1.
        l1_mm: f64 ["mm"],
        /// Fleet name.
        fleet: String [""],
        /// Case name.
        case: String [""],
        /// Replicates with a history.
        replicates: u32 [""],
        /// Realizations that ended in an error.
        failed_realizations: u32 [""],
        /// Realizations that reached the model-validity stop (realizations.stopped_passes set).
        validity_stops: u32 [""],
        /// "rut" or "fatigue": the mode by which most replicates fail (tie → rut); null if none.
        failure_mode: Option<String> [""],
        /// Mean passes to critical conditions.
        critical_passes_mean: Option<f64> ["passes"],
        /// Median passes to critical conditions.
        critical_passes_median: Option<f64> ["passes"],
        /// 5th percentile of passes to critical conditions.
        critical_passes_p05: Option<f64> ["passes"],
        /// 25th percentile (lower quartile) of passes to critical conditions.
        critical_passes_q25: Option<f64> ["passes"],
        /// 75th percentile (upper quartile) of passes to critical conditions.
        critical_passes_q75: Option<f64> ["passes"],
        /// 95th percentile of passes to critical conditions.
        critical_passes_p95: Option<f64> ["passes"],
        /// Lower end of the 95 % CI of the mean passes to critical conditions.
        critical_passes_ci95_lo: Option<f64> ["passes"],
        /// Upper end of that CI.
        critical_passes_ci95_hi: Option<f64> ["passes"],
        /// Replicates that reached critical conditions.
        critical_passes_n: u32 [""],
        /// Mean passes to failure conditions.
        failure_passes_mean: Option<f64> ["passes"],
        /// Median passes to failure conditions.
        failure_passes_median: Option<f64> ["passes"],
        /// 5th percentile of passes to failure conditions.
        failure_passes_p05: Option<f64> ["passes"],
        /// 25th percentile (lower quartile) of passes to failure conditions.
        failure_passes_q25: Option<f64> ["passes"],
        /// 75th percentile (upper quartile) of passes to failure conditions.
        failure_passes_q75: Option<f64> ["passes"],
        /// 95th percentile of passes to failure conditions.
        failure_passes_p95: Option<f64> ["passes"],
        /// Lower end of the 95 % CI of the mean passes to failure conditions.
        failure_passes_ci95_lo: Option<f64> ["passes"],
        /// Upper end of that CI.
        failure_passes_ci95_hi: Option<f64> ["passes"],
        /// Replicates that reached failure conditions.
        failure_passes_n: u32 [""],
        /// Mean PLRF (Eq 18).
        plrf_percent_mean: Option<f64> ["%"],
        /// Median PLRF.
        plrf_percent_median: Option<f64> ["%"],
        /// 5th percentile of PLRF.
        plrf_percent_p05: Option<f64> ["%"],
        /// 25th percentile (lower quartile) of PLRF.
        plrf_percent_q25: Option<f64> ["%"],
        /// 75th percentile (upper quartile) of PLRF.
        plrf_percent_q75: Option<f64> ["%"],
        /// 95th percentile of PLRF.
        plrf_percent_p95: Option<f64> ["%"],
        /// Lower end of the 95 % CI of the mean PLRF.
        plrf_percent_ci95_lo: Option<f64> ["%"],
        /// Upper end of that CI.
        plrf_percent_ci95_hi: Option<f64> ["%"],
        /// Replicates with a defined PLRF.
        plrf_percent_n: u32 [""],
        /// Mean SE (Eq 19).
        se_percent_mean: Option<f64> ["%"],
        /// Median SE.
        se_percent_median: Option<f64> ["%"],
        /// 5th percentile of SE.
        se_percent_p05: Option<f64> ["%"],
        /// 25th percentile (lower quartile) of SE.
        se_percent_q25: Option<f64> ["%"],
        /// 75th percentile (upper quartile) of SE.
        se_percent_q75: Option<f64> ["%"],
        /// 95th percentile of SE.
        se_percent_p95: Option<f64> ["%"],
        /// Lower end of the 95 % CI of the mean SE.
        se_percent_ci95_lo: Option<f64> ["%"],
        /// Upper end of that CI.
        se_percent_ci95_hi: Option<f64> ["%"],
        /// Replicates with a defined SE.
        se_percent_n: u32 [""],
    }
}

table! {
    /// `curves`: per (L2, fleet, case) and increment, the median and 5–95 % band over
    /// replicates of the 95th-percentile rut depth and fatigue damage.
    CurveRow = "curves" {
        /// Subgrade rut exponent L2.
        l2: f64 [""],
        /// Subgrade rut constant L1.
        l1_mm: f64 ["mm"],
        /// Fleet name.
        fleet: String [""],
        /// Case name.
        case: String [""],
        /// Replicates the band is computed from.
        replicates: u32 [""],
        /// Increment number (0 = initial state).
        increment: u32 [""],
        /// Cumulative passes.
        passes: f64 ["passes"],
        /// Median over replicates of the 95th-percentile rut depth.
        rut_p95_median_mm: f64 ["mm"],
        /// 5th percentile over replicates of the 95th-percentile rut depth.
        rut_p95_p05_mm: f64 ["mm"],
        /// 95th percentile over replicates of the 95th-percentile rut depth.
        rut_p95_p95_mm: f64 ["mm"],
        /// Median over replicates of the 95th-percentile fatigue damage.
        fatigue_p95_median: f64 [""],
        /// 5th percentile over replicates of the 95th-percentile fatigue damage.
        fatigue_p95_p05: f64 [""],
        /// 95th percentile over replicates of the 95th-percentile fatigue damage.
        fatigue_p95_p95: f64 [""],
    }
}

table! {
    /// `profiles`: per point of the section at chosen pass counts (single-instance output).
    ProfileRow = "profiles" {
        /// Case name.
        case: String [""],
        /// Subgrade rut exponent L2.
        l2: f64 [""],
        /// Subgrade rut constant L1.
        l1_mm: f64 ["mm"],
        /// Fleet name.
        fleet: String [""],
        /// Replicate number.
        replicate: u32 [""],
        /// Cumulative passes at which the profile is taken.
        passes: f64 ["passes"],
        /// Distance along the section (direction of travel).
        x_m: f64 ["m"],
        /// Surface elevation (initial profile minus rut).
        elevation_m: f64 ["m"],
        /// Rut depth (asphalt + subgrade).
        rut_mm: f64 ["mm"],
        /// Asphalt (viscous) part of the rut.
        rut_asphalt_mm: f64 ["mm"],
        /// Subgrade + granular part of the rut.
        rut_subgrade_mm: f64 ["mm"],
        /// Miner fatigue damage.
        fatigue: f64 [""],
        /// Asphalt thickness of the point's sub-section (quantised level).
        thickness_m: f64 ["m"],
        /// Asphalt modulus ratio E/E0 of the point's sub-section.
        modulus_ratio: f64 [""],
    }
}

table! {
    /// `thickness`: the asphalt thickness field per sub-section (for the thickness figure).
    ThicknessRow = "thickness" {
        /// Case name.
        case: String [""],
        /// Subgrade rut exponent L2.
        l2: f64 [""],
        /// Subgrade rut constant L1.
        l1_mm: f64 ["mm"],
        /// Fleet name.
        fleet: String [""],
        /// Replicate number.
        replicate: u32 [""],
        /// Sub-section centre along the section.
        x_m: f64 ["m"],
        /// Sub-section mean of the continuous thickness profile.
        thickness_m: f64 ["m"],
        /// Quantised thickness level, 0-based.
        level: u32 [""],
        /// Thickness of that level.
        level_thickness_m: f64 ["m"],
    }
}

/// Rows that carry a flattened [`RealizationKey`].
pub trait Keyed {
    /// The realization key of this row.
    fn key(&self) -> RealizationKey;
}

macro_rules! keyed {
    ($($t:ty),*) => {$(
        impl $t {
            /// The realization key of this row.
            pub fn key(&self) -> RealizationKey {
                RealizationKey {
                    case: self.case.clone(),
                    l2: self.l2,
                    l1_mm: self.l1_mm,
                    fleet: self.fleet.clone(),
                    replicate: self.replicate,
                }
            }
        }
        impl Keyed for $t {
            fn key(&self) -> RealizationKey {
                <$t>::key(self)
            }
        }
    )*};
}
keyed!(RealizationRow, SeriesRow, HistoryRow, ReplicateMetricsRow, ProfileRow, ThicknessRow);

/// The key of `row` equals `key` (floats compared bit for bit: both come from the same plan).
fn same_key(row: &HistoryRow, key: &RealizationKey) -> bool {
    row.replicate == key.replicate
        && row.l2.to_bits() == key.l2.to_bits()
        && row.l1_mm.to_bits() == key.l1_mm.to_bits()
        && row.case == key.case
        && row.fleet == key.fleet
}

impl RealizationRow {
    /// The row of a realization that finished with `history` (rows in increment order, row 0
    /// the initial state); lives are computed with `criteria`. Errors on an empty history.
    pub fn finished(
        key: &RealizationKey,
        surface_seed: u64,
        thickness_seed: u64,
        criteria: &Criteria,
        history: &[IncrementRecord],
        repeatability: Option<&crate::simulation::FleetRepeatability>,
    ) -> Result<RealizationRow> {
        let last = history
            .last()
            .ok_or_else(|| Error::numerical("realizations table", format!("{}: empty history", key.id())))?;
        let lives = criteria.lives(history);
        let first = lives.failure.first();
        let stop = criteria.validity_stop(history);
        Ok(RealizationRow {
            case: key.case.clone(),
            l2: key.l2,
            l1_mm: key.l1_mm,
            fleet: key.fleet.clone(),
            replicate: key.replicate,
            surface_seed,
            thickness_seed,
            status: "ok".to_owned(),
            error: None,
            critical_rut_passes: lives.critical.rut,
            critical_fatigue_passes: lives.critical.fatigue,
            critical_passes: lives.critical.first().map(|(p, _)| p),
            failure_rut_passes: lives.failure.rut,
            failure_fatigue_passes: lives.failure.fatigue,
            failure_passes: first.map(|(p, _)| p),
            failure_mode: first.map(|(_, m)| m.as_str().to_owned()),
            passes: Some(last.passes),
            rut_mean_mm: Some(last.rut_mean_mm),
            rut_p95_mm: Some(last.rut_p95_mm),
            rut_max_mm: Some(last.rut_max_mm),
            rut_asphalt_mean_mm: Some(last.rut_asphalt_mean_mm),
            rut_subgrade_mean_mm: Some(last.rut_subgrade_mean_mm),
            fatigue_p95: Some(last.fatigue_p95),
            fatigue_max: Some(last.fatigue_max),
            iri_mm_per_m: Some(last.iri_mm_per_m),
            liftoff_events: Some(history.iter().map(|r| r.liftoff_events).sum()),
            stopped_passes: stop.as_ref().map(|s| s.passes),
            stop_limit: stop.as_ref().map(ValidityStop::limits),
            stop_past_limit_mm: stop.as_ref().and_then(|s| s.reasons.first()).map(|r| r.past_limit_mm),
            force_correlation: repeatability.and_then(|r| r.force_correlation),
            force_concentration: repeatability.map(|r| r.force_concentration),
            force_concentration_fatigue: repeatability.map(|r| r.force_concentration_fatigue),
            force_concentration_subgrade: repeatability.map(|r| r.force_concentration_subgrade),
            aggregate_p95_static: repeatability.map(|r| r.aggregate_p95_static),
            aggregate_p95_static_fatigue: repeatability.map(|r| r.aggregate_p95_static_fatigue),
            aggregate_p95_static_subgrade: repeatability.map(|r| r.aggregate_p95_static_subgrade),
        })
    }

    /// The row of a realization that ended before the horizon once its outputs were known
    /// (`output.curves = "to-outputs"`): the values at the end of the run (rut, fatigue, IRI of
    /// the last row, the lift-off count over the run) are null, since the run did not reach the
    /// horizon they are defined at; `passes` says how far it ran, the lives and validity-stop
    /// columns are unchanged (a life not reached by `passes` is null, as always).
    pub fn without_end_of_run(self) -> RealizationRow {
        RealizationRow {
            rut_mean_mm: None,
            rut_p95_mm: None,
            rut_max_mm: None,
            rut_asphalt_mean_mm: None,
            rut_subgrade_mean_mm: None,
            fatigue_p95: None,
            fatigue_max: None,
            iri_mm_per_m: None,
            liftoff_events: None,
            ..self
        }
    }

    /// The row of a realization whose horizon was extended ([`crate::simulation::Traffic::max_horizon_passes`]):
    /// the values at the end of the run (rut, fatigue, IRI, the lift-off count) are those of
    /// `to_horizon`, its history up to the horizon, so they keep their meaning; the lives,
    /// `passes` and validity-stop columns are those of the whole run.
    pub fn with_end_of_run_of(self, to_horizon: &[IncrementRecord]) -> RealizationRow {
        let Some(last) = to_horizon.last() else { return self };
        RealizationRow {
            rut_mean_mm: Some(last.rut_mean_mm),
            rut_p95_mm: Some(last.rut_p95_mm),
            rut_max_mm: Some(last.rut_max_mm),
            rut_asphalt_mean_mm: Some(last.rut_asphalt_mean_mm),
            rut_subgrade_mean_mm: Some(last.rut_subgrade_mean_mm),
            fatigue_p95: Some(last.fatigue_p95),
            fatigue_max: Some(last.fatigue_max),
            iri_mm_per_m: Some(last.iri_mm_per_m),
            liftoff_events: Some(to_horizon.iter().map(|r| r.liftoff_events).sum()),
            ..self
        }
    }

    /// The row of a realization that ended in an error (`message`): everything but the key,
    /// seeds and status is null.
    pub fn failed(key: &RealizationKey, surface_seed: u64, thickness_seed: u64, message: &str) -> RealizationRow {
        RealizationRow {
            case: key.case.clone(),
            l2: key.l2,
            l1_mm: key.l1_mm,
            fleet: key.fleet.clone(),
            replicate: key.replicate,
            surface_seed,
            thickness_seed,
            status: "error".to_owned(),
            error: Some(message.to_owned()),
            critical_rut_passes: None,
            critical_fatigue_passes: None,
            critical_passes: None,
            failure_rut_passes: None,
            failure_fatigue_passes: None,
            failure_passes: None,
            failure_mode: None,
            passes: None,
            rut_mean_mm: None,
            rut_p95_mm: None,
            rut_max_mm: None,
            rut_asphalt_mean_mm: None,
            rut_subgrade_mean_mm: None,
            fatigue_p95: None,
            fatigue_max: None,
            iri_mm_per_m: None,
            liftoff_events: None,
            stopped_passes: None,
            stop_limit: None,
            stop_past_limit_mm: None,
            force_correlation: None,
            force_concentration: None,
            force_concentration_fatigue: None,
            force_concentration_subgrade: None,
            aggregate_p95_static: None,
            aggregate_p95_static_fatigue: None,
            aggregate_p95_static_subgrade: None,
        }
    }

    /// True if the realization finished (`status` = "ok").
    pub fn is_ok(&self) -> bool {
        self.status == "ok"
    }
}

impl HistoryRow {
    /// One history row from the realization's key and one increment record.
    pub fn new(key: &RealizationKey, r: &IncrementRecord) -> HistoryRow {
        HistoryRow {
            case: key.case.clone(),
            l2: key.l2,
            l1_mm: key.l1_mm,
            fleet: key.fleet.clone(),
            replicate: key.replicate,
            increment: r.increment,
            passes: r.passes,
            years: r.years,
            air_temperature_c: r.air_temperature_c,
            rut_mean_mm: r.rut_mean_mm,
            rut_p95_mm: r.rut_p95_mm,
            rut_max_mm: r.rut_max_mm,
            rut_asphalt_mean_mm: r.rut_asphalt_mean_mm,
            rut_subgrade_mean_mm: r.rut_subgrade_mean_mm,
            fatigue_mean: r.fatigue_mean,
            fatigue_p95: r.fatigue_p95,
            fatigue_max: r.fatigue_max,
            iri_mm_per_m: r.iri_mm_per_m,
            modulus_ratio_mean: r.modulus_ratio_mean,
            liftoff_events: r.liftoff_events,
        }
    }

    /// All rows of one realization's history.
    pub fn from_history(key: &RealizationKey, history: &[IncrementRecord]) -> Vec<HistoryRow> {
        history.iter().map(|r| HistoryRow::new(key, r)).collect()
    }

    /// The increment record of this row (without the key).
    pub fn record(&self) -> IncrementRecord {
        IncrementRecord {
            increment: self.increment,
            passes: self.passes,
            years: self.years,
            air_temperature_c: self.air_temperature_c,
            rut_mean_mm: self.rut_mean_mm,
            rut_p95_mm: self.rut_p95_mm,
            rut_max_mm: self.rut_max_mm,
            rut_asphalt_mean_mm: self.rut_asphalt_mean_mm,
            rut_subgrade_mean_mm: self.rut_subgrade_mean_mm,
            fatigue_mean: self.fatigue_mean,
            fatigue_p95: self.fatigue_p95,
            fatigue_max: self.fatigue_max,
            iri_mm_per_m: self.iri_mm_per_m,
            modulus_ratio_mean: self.modulus_ratio_mean,
            liftoff_events: self.liftoff_events,
        }
    }

    /// Splits rows (as read from a histories part) into one history per realization: runs of
    /// consecutive rows with the same key, in file order. A realization whose rows are not
    /// contiguous comes out twice (the aggregator rejects the duplicate).
    pub fn into_histories(rows: &[HistoryRow]) -> Vec<(RealizationKey, Vec<IncrementRecord>)> {
        let mut out: Vec<(RealizationKey, Vec<IncrementRecord>)> = Vec::new();
        for row in rows {
            match out.last_mut() {
                Some((key, hist)) if same_key(row, key) => hist.push(row.record()),
                _ => out.push((row.key(), vec![row.record()])),
            }
        }
        out
    }
}

impl SeriesRow {
    /// The series rows of one realization's history.
    pub fn from_history(key: &RealizationKey, history: &[IncrementRecord]) -> Vec<SeriesRow> {
        history
            .iter()
            .map(|r| SeriesRow {
                case: key.case.clone(),
                l2: key.l2,
                l1_mm: key.l1_mm,
                fleet: key.fleet.clone(),
                replicate: key.replicate,
                increment: r.increment,
                passes: r.passes,
                rut_p95_mm: r.rut_p95_mm,
                fatigue_p95: r.fatigue_p95,
            })
            .collect()
    }

    /// Feeds rows (as read from a series part: each realization's rows contiguous, in
    /// increment order) to `add` as (key, increments, passes, rut_p95, fatigue_p95) per
    /// realization. A realization whose rows are not contiguous comes out twice (the aggregator
    /// rejects the duplicate).
    pub fn for_each_series(
        rows: &[SeriesRow],
        mut add: impl FnMut(RealizationKey, Vec<u32>, Vec<f64>, Vec<f64>, Vec<f64>) -> Result<()>,
    ) -> Result<()> {
        let mut i = 0;
        while i < rows.len() {
            let first = &rows[i];
            let mut j = i + 1;
            while j < rows.len()
                && rows[j].replicate == first.replicate
                && rows[j].l2.to_bits() == first.l2.to_bits()
                && rows[j].l1_mm.to_bits() == first.l1_mm.to_bits()
                && rows[j].case == first.case
                && rows[j].fleet == first.fleet
            {
                j += 1;
            }
            let run = &rows[i..j];
            add(
                first.key(),
                run.iter().map(|r| r.increment).collect(),
                run.iter().map(|r| r.passes).collect(),
                run.iter().map(|r| r.rut_p95_mm).collect(),
                run.iter().map(|r| r.fatigue_p95).collect(),
            )?;
            i = j;
        }
        Ok(())
    }
}

impl ReplicateMetricsRow {
    /// The row of one realization's Eq 18 / Eq 19 values.
    pub fn new(m: &ReplicateMetrics) -> ReplicateMetricsRow {
        ReplicateMetricsRow {
            case: m.key.case.clone(),
            l2: m.key.l2,
            l1_mm: m.key.l1_mm,
            fleet: m.key.fleet.clone(),
            replicate: m.key.replicate,
            plrf_percent: m.metrics.plrf_percent,
            se_percent: m.metrics.se_percent,
        }
    }
}

fn ci_lo(s: &SummaryStats) -> Option<f64> {
    s.ci95.map(|c| c[0])
}
fn ci_hi(s: &SummaryStats) -> Option<f64> {
    s.ci95.map(|c| c[1])
}
#[allow(clippy::too_many_arguments)]
fn stats(
    mean: Option<f64>,
    median: Option<f64>,
    p05: Option<f64>,
    q25: Option<f64>,
    q75: Option<f64>,
    p95: Option<f64>,
    lo: Option<f64>,
    hi: Option<f64>,
    n: u32,
) -> SummaryStats {
    SummaryStats { mean, median, p05, q25, q75, p95, ci95: lo.zip(hi).map(|(l, h)| [l, h]), n }
}

fn parse_mode(s: &Option<String>) -> Result<Option<FailureMode>> {
    match s.as_deref() {
        None => Ok(None),
        Some("rut") => Ok(Some(FailureMode::Rut)),
        Some("fatigue") => Ok(Some(FailureMode::Fatigue)),
        Some(other) => Err(Error::input(
            "group_summary",
            "failure_mode",
            format!("must be \"rut\", \"fatigue\" or null, got {other:?}"),
            Some("the table is damaged: run `wlppm merge DIR` (or rerun the study) to rewrite it"),
        )),
    }
}

impl GroupSummaryRow {
    /// Flattens one group of summary.json.
    pub fn new(g: &GroupSummary) -> GroupSummaryRow {
        let (c, f, p, s) = (&g.critical_passes, &g.failure_passes, &g.plrf_percent, &g.se_percent);
        GroupSummaryRow {
            l2: g.l2,
            l1_mm: g.l1_mm,
            fleet: g.fleet.clone(),
            case: g.case.clone(),
            replicates: g.replicates,
            failed_realizations: g.failed_realizations,
            validity_stops: g.validity_stops,
            failure_mode: g.failure_mode.map(|m| m.as_str().to_owned()),
            critical_passes_mean: c.mean,
            critical_passes_median: c.median,
            critical_passes_p05: c.p05,
            critical_passes_q25: c.q25,
            critical_passes_q75: c.q75,
            critical_passes_p95: c.p95,
            critical_passes_ci95_lo: ci_lo(c),
            critical_passes_ci95_hi: ci_hi(c),
            critical_passes_n: c.n,
            failure_passes_mean: f.mean,
            failure_passes_median: f.median,
            failure_passes_p05: f.p05,
            failure_passes_q25: f.q25,
            failure_passes_q75: f.q75,
            failure_passes_p95: f.p95,
            failure_passes_ci95_lo: ci_lo(f),
            failure_passes_ci95_hi: ci_hi(f),
            failure_passes_n: f.n,
            plrf_percent_mean: p.mean,
            plrf_percent_median: p.median,
            plrf_percent_p05: p.p05,
            plrf_percent_q25: p.q25,
            plrf_percent_q75: p.q75,
            plrf_percent_p95: p.p95,
            plrf_percent_ci95_lo: ci_lo(p),
            plrf_percent_ci95_hi: ci_hi(p),
            plrf_percent_n: p.n,
            se_percent_mean: s.mean,
            se_percent_median: s.median,
            se_percent_p05: s.p05,
            se_percent_q25: s.q25,
            se_percent_q75: s.q75,
            se_percent_p95: s.p95,
            se_percent_ci95_lo: ci_lo(s),
            se_percent_ci95_hi: ci_hi(s),
            se_percent_n: s.n,
        }
    }

    /// The group of summary.json this row flattens (inverse of [`GroupSummaryRow::new`]).
    pub fn to_group(&self) -> Result<GroupSummary> {
        Ok(GroupSummary {
            l2: self.l2,
            l1_mm: self.l1_mm,
            fleet: self.fleet.clone(),
            case: self.case.clone(),
            replicates: self.replicates,
            failed_realizations: self.failed_realizations,
            validity_stops: self.validity_stops,
            failure_mode: parse_mode(&self.failure_mode)?,
            critical_passes: stats(
                self.critical_passes_mean,
                self.critical_passes_median,
                self.critical_passes_p05,
                self.critical_passes_q25,
                self.critical_passes_q75,
                self.critical_passes_p95,
                self.critical_passes_ci95_lo,
                self.critical_passes_ci95_hi,
                self.critical_passes_n,
            ),
            failure_passes: stats(
                self.failure_passes_mean,
                self.failure_passes_median,
                self.failure_passes_p05,
                self.failure_passes_q25,
                self.failure_passes_q75,
                self.failure_passes_p95,
                self.failure_passes_ci95_lo,
                self.failure_passes_ci95_hi,
                self.failure_passes_n,
            ),
            plrf_percent: stats(
                self.plrf_percent_mean,
                self.plrf_percent_median,
                self.plrf_percent_p05,
                self.plrf_percent_q25,
                self.plrf_percent_q75,
                self.plrf_percent_p95,
                self.plrf_percent_ci95_lo,
                self.plrf_percent_ci95_hi,
                self.plrf_percent_n,
            ),
            se_percent: stats(
                self.se_percent_mean,
                self.se_percent_median,
                self.se_percent_p05,
                self.se_percent_q25,
                self.se_percent_q75,
                self.se_percent_p95,
                self.se_percent_ci95_lo,
                self.se_percent_ci95_hi,
                self.se_percent_n,
            ),
        })
    }
}

impl CurveRow {
    /// One row per point of each curve, curves in the given order.
    pub fn from_curves(curves: &[Curve]) -> Vec<CurveRow> {
        curves
            .iter()
            .flat_map(|c| {
                c.points.iter().map(move |p| CurveRow {
                    l2: c.l2,
                    l1_mm: c.l1_mm,
                    fleet: c.fleet.clone(),
                    case: c.case.clone(),
                    replicates: c.replicates,
                    increment: p.increment,
                    passes: p.passes,
                    rut_p95_median_mm: p.rut_p95_mm.median,
                    rut_p95_p05_mm: p.rut_p95_mm.p05,
                    rut_p95_p95_mm: p.rut_p95_mm.p95,
                    fatigue_p95_median: p.fatigue_p95.median,
                    fatigue_p95_p05: p.fatigue_p95.p05,
                    fatigue_p95_p95: p.fatigue_p95.p95,
                })
            })
            .collect()
    }
}

impl ProfileRow {
    /// The rows of one snapshot: point i at x = i·`dx_m` from the section entrance;
    /// `rut_mm` = asphalt + subgrade rut. Errors if the snapshot's per-point vectors differ in
    /// length.
    pub fn from_snapshot(key: &RealizationKey, snapshot: &Snapshot, dx_m: f64) -> Result<Vec<ProfileRow>> {
        let n = snapshot.elevation_m.len();
        let lens = [
            snapshot.rut_asphalt_m.len(),
            snapshot.rut_subgrade_m.len(),
            snapshot.fatigue.len(),
            snapshot.thickness_m.len(),
            snapshot.modulus_ratio.len(),
        ];
        if lens.iter().any(|&l| l != n) {
            return Err(Error::numerical(
                "profiles table",
                format!("{}: snapshot vectors differ in length ({n} elevations, others {lens:?})", key.id()),
            ));
        }
        Ok((0..n)
            .map(|i| ProfileRow {
                case: key.case.clone(),
                l2: key.l2,
                l1_mm: key.l1_mm,
                fleet: key.fleet.clone(),
                replicate: key.replicate,
                passes: snapshot.passes,
                x_m: i as f64 * dx_m,
                elevation_m: snapshot.elevation_m[i],
                rut_mm: 1e3 * (snapshot.rut_asphalt_m[i] + snapshot.rut_subgrade_m[i]),
                rut_asphalt_mm: 1e3 * snapshot.rut_asphalt_m[i],
                rut_subgrade_mm: 1e3 * snapshot.rut_subgrade_m[i],
                fatigue: snapshot.fatigue[i],
                thickness_m: snapshot.thickness_m[i],
                modulus_ratio: snapshot.modulus_ratio[i],
            })
            .collect())
    }
}

impl ThicknessRow {
    /// The rows of a thickness field: sub-section j (length `subsection_m`) at its nominal
    /// centre (j + ½)·`subsection_m`, with its mean thickness `means[j]` (m) and its level.
    /// Errors if `means` and the levels' sub-section count differ.
    pub fn from_levels(
        key: &RealizationKey,
        means: &[f64],
        levels: &Levels,
        subsection_m: f64,
    ) -> Result<Vec<ThicknessRow>> {
        if levels.index.len() != means.len() {
            return Err(Error::numerical(
                "thickness table",
                format!("{}: {} sub-section means but {} levels", key.id(), means.len(), levels.index.len()),
            ));
        }
        Ok(means
            .iter()
            .zip(&levels.index)
            .enumerate()
            .map(|(j, (&mean, &level))| ThicknessRow {
                case: key.case.clone(),
                l2: key.l2,
                l1_mm: key.l1_mm,
                fleet: key.fleet.clone(),
                replicate: key.replicate,
                x_m: (j as f64 + 0.5) * subsection_m,
                thickness_m: mean,
                level: level as u32,
                level_thickness_m: levels.values[level],
            })
            .collect())
    }
}
