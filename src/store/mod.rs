//! Results store: Arrow schemas, deterministic atomic Parquet writing and reading, the run
//! manifest and summary.json (docs/model.md §4 "Store", §5).
//!
//! ## Layout of a results directory
//!
//! ```text
//! DIR/
//!   manifest.json                  run manifest (manifest-shard-IIII-of-NNNN.json per shard)
//!   summary.json                   deterministic summary (docs/model.md §5), pretty JSON + newline
//!   realizations/part-000000.parquet   per-realization tables, one part per finished chunk
//!   series/part-000000.parquet         (a chunk = a block of replicates of one law and fleet,
//!   histories/part-000000.parquet      every case of them: see study::plan)
//!   profiles/part-000000.parquet
//!   thickness/part-000000.parquet
//!   replicate_metrics.parquet      aggregated tables, written after a complete run or a merge
//!   group_summary.parquet
//!   curves.parquet
//!   .wlppm.lock, .wlppm-shard-IIII-of-NNNN.lock   empty lock files (see [`lock`])
//! ```
//!
//! A single instance (`wlppm simulate`) writes its tables whole as `DIR/<table>.parquet`. Part
//! numbers are chunk numbers (6 digits, zero padded, so file-name order is chunk order); readers
//! take every `*.parquet` of a table folder in sorted file-name order, which pandas, polars,
//! DuckDB and pyarrow also read as one dataset (`pq.read_table("DIR/histories")`).
//!
//! ## Determinism and atomicity
//!
//! The same rows and metadata give byte-identical files: one row group per file, SNAPPY
//! compression, a fixed writer configuration, key-value metadata in a fixed order and no
//! schema-level Arrow metadata (the Arrow schema is stored in the footer as `ARROW:schema`;
//! field metadata holds at most one key, `unit`). parquet-rs adds only `created_by =
//! "parquet-rs version <crate version>"`, a constant of the locked build. Every file — Parquet,
//! manifest, summary — is written by [`write_atomic`]: to `<name>.tmp-<pid>-<seq>` in the same
//! directory, flushed and fsynced, then renamed over `<name>` (and the directory fsynced), so a
//! crash never leaves a half-written file under the final name. Readers ignore the temporary
//! files (they do not end in `.parquet`).
//!
//! Key-value metadata of every Parquet file: `wlppm.study` (study name), `wlppm.seed` (decimal),
//! `wlppm.version` (crate version), `wlppm.table` (table name), `wlppm.schema_version`
//! ([`SCHEMA_VERSION`]). No timestamps, paths or thread counts — those go in the manifest.
//!
//! Corruption: the manifest records each part's size and FNV-1a 64 hash ([`fnv1a64`]); reading
//! a truncated or corrupt file, or one whose schema or `wlppm.table` differs from the expected
//! table, is an error naming the file.
//!
//! ## Schema reference
//!
//! Types are Arrow types (Parquet: Utf8 = BYTE_ARRAY/STRING, Float64 = DOUBLE, UInt32/UInt64 =
//! INT32/INT64 with the unsigned integer annotation). The key columns (`case`, `l2`, `l1_mm`,
//! `fleet`, `replicate`) flatten [`RealizationKey`](crate::study::RealizationKey). Units are
//! also stored as Arrow field metadata `unit`. "passes" are cumulative passes of the fleet.
//!
//! SCHEMA-REFERENCE-BEGIN
//! ### `realizations` — `DIR/realizations/part-NNNNNN.parquet`
//!
//! One row per realization; `status` "error" rows have only the key, seeds and `error`.
//!
//! | column | type | nullable | unit | meaning |
//! |---|---|---|---|---|
//! | `case` | Utf8 | no | – | Case name (the paper's are "0"–"3"). |
//! | `l2` | Float64 | no | – | Subgrade rut exponent L2 of Eq 15. |
//! | `l1_mm` | Float64 | no | mm | Subgrade rut constant L1 of Eq 15 paired with `l2`. |
//! | `fleet` | Utf8 | no | – | Fleet name. |
//! | `replicate` | UInt32 | no | – | Replicate number, 0-based. |
//! | `surface_seed` | UInt64 | no | – | Seed of the surface-profile phase stream. |
//! | `thickness_seed` | UInt64 | no | – | Seed of the thickness-profile phase stream. |
//! | `status` | Utf8 | no | – | "ok" or "error". |
//! | `error` | Utf8 | yes | – | Error message when `status` = "error". |
//! | `critical_rut_passes` | Float64 | yes | passes | Passes when the 95th-percentile rut first reached the critical depth. |
//! | `critical_fatigue_passes` | Float64 | yes | passes | Passes when the 95th-percentile fatigue first reached the critical damage. |
//! | `critical_passes` | Float64 | yes | passes | Passes to critical conditions (earlier of the two). |
//! | `failure_rut_passes` | Float64 | yes | passes | Passes when the 95th-percentile rut first reached the failure depth. |
//! | `failure_fatigue_passes` | Float64 | yes | passes | Passes when the 95th-percentile fatigue first reached the failure damage. |
//! | `failure_passes` | Float64 | yes | passes | Passes to failure conditions (earlier of the two). |
//! | `failure_mode` | Utf8 | yes | – | "rut" or "fatigue" (the mode reached first; rut wins a tie); null if not failed. |
//! | `passes` | Float64 | yes | passes | Cumulative passes at the end of the history. |
//! | `rut_mean_mm` | Float64 | yes | mm | Final mean rut depth. |
//! | `rut_p95_mm` | Float64 | yes | mm | Final 95th-percentile rut depth. |
//! | `rut_max_mm` | Float64 | yes | mm | Final largest rut depth. |
//! | `rut_asphalt_mean_mm` | Float64 | yes | mm | Final mean asphalt (viscous) rut. |
//! | `rut_subgrade_mean_mm` | Float64 | yes | mm | Final mean subgrade + granular rut. |
//! | `fatigue_p95` | Float64 | yes | – | Final 95th-percentile Miner fatigue damage. |
//! | `fatigue_max` | Float64 | yes | – | Final largest Miner fatigue damage. |
//! | `iri_mm_per_m` | Float64 | yes | mm/m | Final IRI of the profile. |
//! | `liftoff_events` | UInt64 | yes | – | Wheel lift-off events summed over the history. |
//! | `stopped_passes` | Float64 | yes | passes | Passes at which the realization reached the model-validity stop (criteria.stop_rut_mm); null if it ran to the horizon. |
//! | `force_correlation` | Float64 | yes | – | Spatial repeatability (Cole and Cebon): share-weighted mean correlation of the tyre forces along the section of corresponding axles (same axle index) of different vehicle types, pooled over axle positions, on the initial road; null for static loads or one vehicle type. |
//! | `force_concentration` | Float64 | yes | – | Spatial repeatability: 95th percentile of the fleet-normalised aggregate force Σ w·F⁴ / mean along the section, on the initial road; null for static loads. |
//! | `force_concentration_fatigue` | Float64 | yes | – | As `force_concentration` with the fatigue law's exponent k2 (Eq 10) instead of 4. |
//! | `force_concentration_subgrade` | Float64 | yes | – | As `force_concentration` with the subgrade law's exponent L2 (Eq 15) instead of 4. |
//! | `aggregate_p95_static` | Float64 | yes | – | 95th percentile of the aggregate force Σ w·F⁴ along the section over its static value Σ w·W⁴, on the initial road; null for static loads. |
//! | `aggregate_p95_static_fatigue` | Float64 | yes | – | As `aggregate_p95_static` with the exponent k2. |
//! | `aggregate_p95_static_subgrade` | Float64 | yes | – | As `aggregate_p95_static` with the exponent L2. |
//! | `stop_limit` | Utf8 | yes | – | The model-validity limits that fired at `stopped_passes`: "rut_p95_mm" (criteria.stop_rut_mm), "rut_max_mm" (500 mm at any point) or both joined by "+"; null if none. |
//! | `stop_past_limit_mm` | Float64 | yes | mm | How far the first of those measures went past its limit at the stop (at most the growth of the increment that crossed it); null if none. |
//!
//! ### `series` — `DIR/series/part-NNNNNN.parquet`
//!
//! One row per finished realization and increment (the aggregation's input, always written).
//!
//! | column | type | nullable | unit | meaning |
//! |---|---|---|---|---|
//! | `case` | Utf8 | no | – | Case name. |
//! | `l2` | Float64 | no | – | Subgrade rut exponent L2. |
//! | `l1_mm` | Float64 | no | mm | Subgrade rut constant L1. |
//! | `fleet` | Utf8 | no | – | Fleet name. |
//! | `replicate` | UInt32 | no | – | Replicate number. |
//! | `increment` | UInt32 | no | – | Increment number (0 = initial state). |
//! | `passes` | Float64 | no | passes | Cumulative passes of the whole fleet at the end of the increment. |
//! | `rut_p95_mm` | Float64 | no | mm | 95th-percentile rut depth over the points. |
//! | `fatigue_p95` | Float64 | no | – | 95th-percentile Miner fatigue damage. |
//!
//! ### `histories` — `DIR/histories/part-NNNNNN.parquet`
//!
//! One row per realization and increment, in increment order; row 0 is the initial state (the realizations `output.histories` keeps).
//!
//! | column | type | nullable | unit | meaning |
//! |---|---|---|---|---|
//! | `case` | Utf8 | no | – | Case name. |
//! | `l2` | Float64 | no | – | Subgrade rut exponent L2. |
//! | `l1_mm` | Float64 | no | mm | Subgrade rut constant L1. |
//! | `fleet` | Utf8 | no | – | Fleet name. |
//! | `replicate` | UInt32 | no | – | Replicate number. |
//! | `increment` | UInt32 | no | – | Increment number (0 = initial state). |
//! | `passes` | Float64 | no | passes | Cumulative passes of the whole fleet at the end of the increment. |
//! | `years` | Float64 | no | years | Elapsed time at the end of the increment. |
//! | `air_temperature_c` | Float64 | no | degC | Mean air temperature over the increment. |
//! | `rut_mean_mm` | Float64 | no | mm | Mean rut depth over the section's points. |
//! | `rut_p95_mm` | Float64 | no | mm | 95th-percentile rut depth over the points. |
//! | `rut_max_mm` | Float64 | no | mm | Largest rut depth. |
//! | `rut_asphalt_mean_mm` | Float64 | no | mm | Mean asphalt (viscous) rut. |
//! | `rut_subgrade_mean_mm` | Float64 | no | mm | Mean subgrade + granular rut. |
//! | `fatigue_mean` | Float64 | no | – | Mean Miner fatigue damage. |
//! | `fatigue_p95` | Float64 | no | – | 95th-percentile Miner fatigue damage. |
//! | `fatigue_max` | Float64 | no | – | Largest Miner fatigue damage. |
//! | `iri_mm_per_m` | Float64 | no | mm/m | IRI of the current profile. |
//! | `modulus_ratio_mean` | Float64 | no | – | Mean asphalt modulus ratio E/E0 over the sub-sections (Eq 16 levels). |
//! | `liftoff_events` | UInt64 | no | – | Wheel lift-off events in this increment. |
//!
//! ### `profiles` — `DIR/profiles/part-NNNNNN.parquet`
//!
//! Per point (0.1 m spacing) at chosen pass counts.
//!
//! | column | type | nullable | unit | meaning |
//! |---|---|---|---|---|
//! | `case` | Utf8 | no | – | Case name. |
//! | `l2` | Float64 | no | – | Subgrade rut exponent L2. |
//! | `l1_mm` | Float64 | no | mm | Subgrade rut constant L1. |
//! | `fleet` | Utf8 | no | – | Fleet name. |
//! | `replicate` | UInt32 | no | – | Replicate number. |
//! | `passes` | Float64 | no | passes | Cumulative passes at which the profile is taken. |
//! | `x_m` | Float64 | no | m | Distance along the section (direction of travel). |
//! | `elevation_m` | Float64 | no | m | Surface elevation (initial profile minus rut). |
//! | `rut_mm` | Float64 | no | mm | Rut depth (asphalt + subgrade). |
//! | `rut_asphalt_mm` | Float64 | no | mm | Asphalt (viscous) part of the rut. |
//! | `rut_subgrade_mm` | Float64 | no | mm | Subgrade + granular part of the rut. |
//! | `fatigue` | Float64 | no | – | Miner fatigue damage. |
//! | `thickness_m` | Float64 | no | m | Asphalt thickness of the point's sub-section (quantised level). |
//! | `modulus_ratio` | Float64 | no | – | Asphalt modulus ratio E/E0 of the point's sub-section. |
//!
//! ### `thickness` — `DIR/thickness/part-NNNNNN.parquet`
//!
//! Per 0.5 m sub-section.
//!
//! | column | type | nullable | unit | meaning |
//! |---|---|---|---|---|
//! | `case` | Utf8 | no | – | Case name. |
//! | `l2` | Float64 | no | – | Subgrade rut exponent L2. |
//! | `l1_mm` | Float64 | no | mm | Subgrade rut constant L1. |
//! | `fleet` | Utf8 | no | – | Fleet name. |
//! | `replicate` | UInt32 | no | – | Replicate number. |
//! | `x_m` | Float64 | no | m | Sub-section centre along the section. |
//! | `thickness_m` | Float64 | no | m | Sub-section mean of the continuous thickness profile. |
//! | `level` | UInt32 | no | – | Quantised thickness level, 0-based. |
//! | `level_thickness_m` | Float64 | no | m | Thickness of that level. |
//!
//! ### `replicate_metrics` — `DIR/replicate_metrics.parquet`
//!
//! Per realization with a history, groups in study order, then replicate.
//!
//! | column | type | nullable | unit | meaning |
//! |---|---|---|---|---|
//! | `case` | Utf8 | no | – | Case name. |
//! | `l2` | Float64 | no | – | Subgrade rut exponent L2. |
//! | `l1_mm` | Float64 | no | mm | Subgrade rut constant L1. |
//! | `fleet` | Utf8 | no | – | Fleet name. |
//! | `replicate` | UInt32 | no | – | Replicate number. |
//! | `plrf_percent` | Float64 | yes | % | Pavement Life Reduction Factor (Eq 18); null where undefined. |
//! | `se_percent` | Float64 | yes | % | Simulation Error (Eq 19); null where undefined. |
//!
//! ### `group_summary` — `DIR/group_summary.parquet`
//!
//! Per (L2, fleet, case) in study order; the groups of summary.json.
//!
//! | column | type | nullable | unit | meaning |
//! |---|---|---|---|---|
//! | `l2` | Float64 | no | – | Subgrade rut exponent L2. |
//! | `l1_mm` | Float64 | no | mm | Subgrade rut constant L1. |
//! | `fleet` | Utf8 | no | – | Fleet name. |
//! | `case` | Utf8 | no | – | Case name. |
//! | `replicates` | UInt32 | no | – | Replicates with a history. |
//! | `failed_realizations` | UInt32 | no | – | Realizations that ended in an error. |
//! | `validity_stops` | UInt32 | no | – | Realizations that reached the model-validity stop (realizations.stopped_passes set). |
//! | `failure_mode` | Utf8 | yes | – | "rut" or "fatigue": the mode by which most replicates fail (tie → rut); null if none. |
//! | `critical_passes_mean` | Float64 | yes | passes | Mean passes to critical conditions. |
//! | `critical_passes_median` | Float64 | yes | passes | Median passes to critical conditions. |
//! | `critical_passes_p05` | Float64 | yes | passes | 5th percentile of passes to critical conditions. |
//! | `critical_passes_q25` | Float64 | yes | passes | 25th percentile (lower quartile) of passes to critical conditions. |
//! | `critical_passes_q75` | Float64 | yes | passes | 75th percentile (upper quartile) of passes to critical conditions. |
//! | `critical_passes_p95` | Float64 | yes | passes | 95th percentile of passes to critical conditions. |
//! | `critical_passes_ci95_lo` | Float64 | yes | passes | Lower end of the 95 % CI of the mean passes to critical conditions. |
//! | `critical_passes_ci95_hi` | Float64 | yes | passes | Upper end of that CI. |
//! | `critical_passes_n` | UInt32 | no | – | Replicates that reached critical conditions. |
//! | `failure_passes_mean` | Float64 | yes | passes | Mean passes to failure conditions. |
//! | `failure_passes_median` | Float64 | yes | passes | Median passes to failure conditions. |
//! | `failure_passes_p05` | Float64 | yes | passes | 5th percentile of passes to failure conditions. |
//! | `failure_passes_q25` | Float64 | yes | passes | 25th percentile (lower quartile) of passes to failure conditions. |
//! | `failure_passes_q75` | Float64 | yes | passes | 75th percentile (upper quartile) of passes to failure conditions. |
//! | `failure_passes_p95` | Float64 | yes | passes | 95th percentile of passes to failure conditions. |
//! | `failure_passes_ci95_lo` | Float64 | yes | passes | Lower end of the 95 % CI of the mean passes to failure conditions. |
//! | `failure_passes_ci95_hi` | Float64 | yes | passes | Upper end of that CI. |
//! | `failure_passes_n` | UInt32 | no | – | Replicates that reached failure conditions. |
//! | `plrf_percent_mean` | Float64 | yes | % | Mean PLRF (Eq 18). |
//! | `plrf_percent_median` | Float64 | yes | % | Median PLRF. |
//! | `plrf_percent_p05` | Float64 | yes | % | 5th percentile of PLRF. |
//! | `plrf_percent_q25` | Float64 | yes | % | 25th percentile (lower quartile) of PLRF. |
//! | `plrf_percent_q75` | Float64 | yes | % | 75th percentile (upper quartile) of PLRF. |
//! | `plrf_percent_p95` | Float64 | yes | % | 95th percentile of PLRF. |
//! | `plrf_percent_ci95_lo` | Float64 | yes | % | Lower end of the 95 % CI of the mean PLRF. |
//! | `plrf_percent_ci95_hi` | Float64 | yes | % | Upper end of that CI. |
//! | `plrf_percent_n` | UInt32 | no | – | Replicates with a defined PLRF. |
//! | `se_percent_mean` | Float64 | yes | % | Mean SE (Eq 19). |
//! | `se_percent_median` | Float64 | yes | % | Median SE. |
//! | `se_percent_p05` | Float64 | yes | % | 5th percentile of SE. |
//! | `se_percent_q25` | Float64 | yes | % | 25th percentile (lower quartile) of SE. |
//! | `se_percent_q75` | Float64 | yes | % | 75th percentile (upper quartile) of SE. |
//! | `se_percent_p95` | Float64 | yes | % | 95th percentile of SE. |
//! | `se_percent_ci95_lo` | Float64 | yes | % | Lower end of the 95 % CI of the mean SE. |
//! | `se_percent_ci95_hi` | Float64 | yes | % | Upper end of that CI. |
//! | `se_percent_n` | UInt32 | no | – | Replicates with a defined SE. |
//!
//! ### `curves` — `DIR/curves.parquet`
//!
//! Per (L2, fleet, case) in study order and increment.
//!
//! | column | type | nullable | unit | meaning |
//! |---|---|---|---|---|
//! | `l2` | Float64 | no | – | Subgrade rut exponent L2. |
//! | `l1_mm` | Float64 | no | mm | Subgrade rut constant L1. |
//! | `fleet` | Utf8 | no | – | Fleet name. |
//! | `case` | Utf8 | no | – | Case name. |
//! | `replicates` | UInt32 | no | – | Replicates the band is computed from. |
//! | `increment` | UInt32 | no | – | Increment number (0 = initial state). |
//! | `passes` | Float64 | no | passes | Cumulative passes. |
//! | `rut_p95_median_mm` | Float64 | no | mm | Median over replicates of the 95th-percentile rut depth. |
//! | `rut_p95_p05_mm` | Float64 | no | mm | 5th percentile over replicates of the 95th-percentile rut depth. |
//! | `rut_p95_p95_mm` | Float64 | no | mm | 95th percentile over replicates of the 95th-percentile rut depth. |
//! | `fatigue_p95_median` | Float64 | no | – | Median over replicates of the 95th-percentile fatigue damage. |
//! | `fatigue_p95_p05` | Float64 | no | – | 5th percentile over replicates of the 95th-percentile fatigue damage. |
//! | `fatigue_p95_p95` | Float64 | no | – | 95th percentile over replicates of the 95th-percentile fatigue damage. |
//! SCHEMA-REFERENCE-END

pub mod column;
pub mod lock;
pub mod manifest;
pub mod staging;
pub mod tables;

use std::collections::BTreeMap;
use std::fs::File;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use parquet::arrow::arrow_reader::ParquetRecordBatchReaderBuilder;
use parquet::arrow::ArrowWriter;
use parquet::basic::Compression;
use parquet::file::metadata::KeyValue;
use parquet::file::properties::WriterProperties;

pub use column::{ColumnSpec, ColumnValue, Table};
pub use manifest::{ChunkRecord, FileRecord, Manifest, Shard, MANIFEST_FILE};
pub use tables::{
    CurveRow, GroupSummaryRow, HistoryRow, Keyed, ProfileRow, RealizationRow, ReplicateMetricsRow, SeriesRow,
    ThicknessRow,
};

use crate::aggregate::StudySummary;
use crate::{Error, Result};

/// Version of the table schemas, `wlppm.schema_version` in every file. Bump on any change to
/// a column (name, type, nullability, meaning).
pub const SCHEMA_VERSION: &str = "6";

/// Older schema versions this wlppm still reads: their tables are this version's minus trailing
/// nullable columns added since (schema 5 appended the `realizations` columns
/// `force_concentration_fatigue` … `aggregate_p95_static_subgrade`, schema 6 `stop_limit` and
/// `stop_past_limit_mm`; they read as null), so a committed baseline stays readable. Results
/// are always written in [`SCHEMA_VERSION`].
pub const READABLE_SCHEMA_VERSIONS: [&str; 2] = ["4", "5"];

/// File name of the summary document.
pub const SUMMARY_FILE: &str = "summary.json";

/// The summary.json of one instance (`wlppm simulate`): written by the CLI, read by
/// `wlppm report` (one definition of the file, so the two cannot drift apart).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct InstanceSummary {
    /// Study name.
    pub study: String,
    /// Study seed.
    pub seed: u64,
    /// Case name.
    pub case: String,
    /// Subgrade rut exponent L2.
    pub l2: f64,
    /// Subgrade rut constant L1 (mm).
    pub l1_mm: f64,
    /// Fleet name.
    pub fleet: String,
    /// Replicate number.
    pub replicate: u32,
    /// Seed of the surface profile.
    pub surface_seed: u64,
    /// Seed of the thickness field.
    pub thickness_seed: u64,
    /// Cumulative passes at the end of the run.
    pub passes: f64,
    /// Final mean rut (mm).
    pub rut_mean_mm: f64,
    /// Final 95th-percentile rut (mm).
    pub rut_p95_mm: f64,
    /// Final largest rut (mm).
    pub rut_max_mm: f64,
    /// Final mean asphalt (viscous) rut (mm).
    pub rut_asphalt_mean_mm: f64,
    /// Final mean subgrade rut (mm).
    pub rut_subgrade_mean_mm: f64,
    /// Final 95th-percentile fatigue damage.
    pub fatigue_p95: f64,
    /// Final largest fatigue damage.
    pub fatigue_max: f64,
    /// Final IRI of the section (mm/m).
    pub iri_mm_per_m: f64,
    /// Wheel lift-off events over the whole run.
    pub liftoff_events: u64,
    /// Passes to critical conditions; null if not reached.
    pub critical_passes: Option<f64>,
    /// Passes to failure; null if not reached.
    pub failure_passes: Option<f64>,
    /// "rut" or "fatigue"; null if not failed.
    pub failure_mode: Option<String>,
    /// Spatial repeatability on the initial road (as `realizations.force_correlation`); null for
    /// static loads or one vehicle type.
    #[serde(default)]
    pub force_correlation: Option<f64>,
    /// As `realizations.force_concentration`; null for static loads.
    #[serde(default)]
    pub force_concentration: Option<f64>,
    /// When and why the model-validity stop fired (which limits, at which passes, how far past
    /// them); null if it did not.
    #[serde(default)]
    pub validity_stop: Option<crate::history::ValidityStop>,
    /// Distinct material-range warnings of the run, and the model-validity stop if it fired.
    #[serde(default)]
    pub warnings: Vec<String>,
}

/// The per-study values recorded in every file's key-value metadata.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TableMeta {
    /// Study name (`wlppm.study`).
    pub study: String,
    /// Study seed (`wlppm.seed`).
    pub seed: u64,
}

/// The key-value metadata read back from a file.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FileMeta {
    /// `wlppm.study`.
    pub study: String,
    /// `wlppm.seed`.
    pub seed: u64,
    /// `wlppm.version`.
    pub version: String,
    /// `wlppm.table`.
    pub table: String,
    /// `wlppm.schema_version`.
    pub schema_version: String,
}

// ---------------------------------------------------------------------------------------------
// Hashing and atomic writes
// ---------------------------------------------------------------------------------------------

/// FNV-1a 64-bit hash (Fowler–Noll–Vo; offset basis 0xcbf29ce484222325, prime 0x100000001b3).
/// Detects corrupted or overwritten parts; not a cryptographic hash.
pub fn fnv1a64(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// A hash as 16 lower-case hex digits.
pub fn fnv1a64_hex(hash: u64) -> String {
    format!("{hash:016x}")
}

static TMP_SEQ: AtomicU64 = AtomicU64::new(0);

/// Writes `bytes` to `path` atomically: creates the parent directory if needed, writes
/// `<name>.tmp-<pid>-<seq>` next to it, flushes and fsyncs it, renames it over `path` and
/// fsyncs the directory. On error the temporary file is removed and the error names `path`.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let parent = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    std::fs::create_dir_all(&parent).map_err(|e| Error::io(&parent, e))?;
    let name = path
        .file_name()
        .ok_or_else(|| Error::io(path, std::io::Error::new(std::io::ErrorKind::InvalidInput, "not a file path")))?;
    let seq = TMP_SEQ.fetch_add(1, Ordering::Relaxed);
    let tmp = parent.join(format!("{}.tmp-{}-{}", name.to_string_lossy(), std::process::id(), seq));
    let result = (|| -> std::io::Result<()> {
        let mut f = File::create(&tmp)?;
        f.write_all(bytes)?;
        f.flush()?;
        f.sync_all()?;
        drop(f);
        std::fs::rename(&tmp, path)
    })();
    if let Err(e) = result {
        let _ = std::fs::remove_file(&tmp);
        return Err(Error::io(path, e));
    }
    // Make the rename durable. Best effort: not every platform can fsync a directory.
    if let Ok(d) = File::open(&parent) {
        let _ = d.sync_all();
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Layout
// ---------------------------------------------------------------------------------------------

/// `<table>/part-<chunk:06>.parquet`, the part's path relative to the results directory.
pub fn part_relative_path(table: &str, chunk: u64) -> String {
    format!("{table}/part-{chunk:06}.parquet")
}

/// `DIR/<table>/part-<chunk:06>.parquet`.
pub fn part_path(dir: &Path, table: &str, chunk: u64) -> PathBuf {
    dir.join(table).join(format!("part-{chunk:06}.parquet"))
}

/// `DIR/<table>.parquet`, a table written whole (aggregated tables, single-instance output).
pub fn whole_path(dir: &Path, table: &str) -> PathBuf {
    dir.join(format!("{table}.parquet"))
}

/// Every `*.parquet` file of `DIR/<table>/`, sorted by file name; empty if the folder does not
/// exist. Temporary files of interrupted writes are skipped.
pub fn part_files(dir: &Path, table: &str) -> Result<Vec<PathBuf>> {
    let folder = dir.join(table);
    let entries = match std::fs::read_dir(&folder) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(Error::io(&folder, e)),
    };
    let mut files = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| Error::io(&folder, e))?;
        let path = entry.path();
        if path.extension().is_some_and(|x| x == "parquet") && path.is_file() {
            files.push(path);
        }
    }
    files.sort();
    Ok(files)
}

// ---------------------------------------------------------------------------------------------
// Writing
// ---------------------------------------------------------------------------------------------

fn writer_properties(table: &str, meta: &TableMeta) -> WriterProperties {
    let kv = |k: &str, v: String| KeyValue { key: k.to_owned(), value: Some(v) };
    WriterProperties::builder()
        .set_compression(Compression::SNAPPY)
        .set_key_value_metadata(Some(vec![
            kv("wlppm.study", meta.study.clone()),
            kv("wlppm.seed", meta.seed.to_string()),
            kv("wlppm.version", crate::version().to_owned()),
            kv("wlppm.table", table.to_owned()),
            kv("wlppm.schema_version", SCHEMA_VERSION.to_owned()),
        ]))
        // One row group per file for any realistic part; keeps files simple to reason about.
        .set_max_row_group_size(1 << 22)
        .build()
}

/// The Parquet bytes of `rows` (deterministic: the same rows and `meta` give the same bytes).
pub fn encode_table<T: Table>(rows: &[T], meta: &TableMeta) -> Result<Vec<u8>> {
    let context = || format!("writing table {}", T::NAME);
    let batch = T::to_batch(rows).map_err(|e| Error::numerical(context(), e))?;
    let mut buf = Vec::with_capacity(256 + rows.len() * 64);
    let mut writer = ArrowWriter::try_new(&mut buf, T::schema(), Some(writer_properties(T::NAME, meta)))
        .map_err(|e| Error::numerical(context(), e.to_string()))?;
    writer.write(&batch).map_err(|e| Error::numerical(context(), e.to_string()))?;
    writer.close().map_err(|e| Error::numerical(context(), e.to_string()))?;
    Ok(buf)
}

/// Writes `rows` as a Parquet file at `path` atomically; returns the file's record (with
/// `relative` as its path) for the manifest.
pub fn write_table<T: Table>(path: &Path, relative: &str, rows: &[T], meta: &TableMeta) -> Result<FileRecord> {
    let bytes = encode_table(rows, meta)?;
    write_atomic(path, &bytes)?;
    Ok(FileRecord::of_bytes(relative, &bytes))
}

/// Writes chunk `chunk` of a per-realization table: `DIR/<table>/part-<chunk:06>.parquet`.
pub fn write_part<T: Table>(dir: &Path, chunk: u64, rows: &[T], meta: &TableMeta) -> Result<FileRecord> {
    write_table(&part_path(dir, T::NAME, chunk), &part_relative_path(T::NAME, chunk), rows, meta)
}

/// Writes a whole table: `DIR/<table>.parquet`.
pub fn write_whole<T: Table>(dir: &Path, rows: &[T], meta: &TableMeta) -> Result<FileRecord> {
    write_table(&whole_path(dir, T::NAME), &format!("{}.parquet", T::NAME), rows, meta)
}

/// Writes `DIR/summary.json` atomically (pretty JSON with a trailing newline).
pub fn write_summary(dir: &Path, summary: &StudySummary) -> Result<FileRecord> {
    let text = summary.to_json_pretty()?;
    write_atomic(&dir.join(SUMMARY_FILE), text.as_bytes())?;
    Ok(FileRecord::of_bytes(SUMMARY_FILE, text.as_bytes()))
}

// ---------------------------------------------------------------------------------------------
// Reading
// ---------------------------------------------------------------------------------------------

fn corrupt(path: &Path, what: impl std::fmt::Display) -> Error {
    Error::io(
        path,
        std::io::Error::new(
            std::io::ErrorKind::InvalidData,
            format!("not a readable Parquet file (truncated or corrupt?): {what}"),
        ),
    )
}

fn mismatch(path: &Path, field: &str, problem: String) -> Error {
    Error::input(
        path.display().to_string(),
        field,
        problem,
        Some(
            "the file was written by another wlppm version or is another table; regenerate it with this version \
             (`wlppm merge DIR` rebuilds a results directory's summary.json, group_summary, curves and report from its \
             realization parts; parts of an unreadable schema need `wlppm run STUDY --out DIR`)",
        ),
    )
}

/// Reads a table file into rows and its key-value metadata. Errors name the file: unreadable
/// (truncated, corrupt) → [`Error::Io`]; another table, schema version or schema (column
/// names, types, nullability, order) → [`Error::Input`].
pub fn read_table_with_meta<T: Table>(path: &Path) -> Result<(Vec<T>, FileMeta)> {
    let file = File::open(path).map_err(|e| Error::io(path, e))?;
    let builder = ParquetRecordBatchReaderBuilder::try_new(file).map_err(|e| corrupt(path, e))?;
    let kv: BTreeMap<String, String> = builder
        .metadata()
        .file_metadata()
        .key_value_metadata()
        .map(|v| v.iter().filter_map(|kv| Some((kv.key.clone(), kv.value.clone()?))).collect())
        .unwrap_or_default();
    let get = |k: &str| -> Result<String> {
        kv.get(k)
            .cloned()
            .ok_or_else(|| mismatch(path, k, format!("key-value metadata `{k}` is missing: not a wlppm table file")))
    };
    let meta = FileMeta {
        study: get("wlppm.study")?,
        seed: get("wlppm.seed")?
            .parse()
            .map_err(|_| mismatch(path, "wlppm.seed", "is not an unsigned integer".to_owned()))?,
        version: get("wlppm.version")?,
        table: get("wlppm.table")?,
        schema_version: get("wlppm.schema_version")?,
    };
    if meta.table != T::NAME {
        return Err(mismatch(path, "wlppm.table", format!("is {:?}, expected {:?}", meta.table, T::NAME)));
    }
    let older = READABLE_SCHEMA_VERSIONS.contains(&meta.schema_version.as_str());
    if meta.schema_version != SCHEMA_VERSION && !older {
        return Err(mismatch(
            path,
            "wlppm.schema_version",
            format!("is {:?}, this wlppm reads {:?}", meta.schema_version, SCHEMA_VERSION),
        ));
    }
    check_schema::<T>(path, builder.schema(), older)?;
    let reader = builder.with_batch_size(65_536).build().map_err(|e| corrupt(path, e))?;
    let mut rows = Vec::new();
    for batch in reader {
        let batch = batch.map_err(|e| corrupt(path, e))?;
        let mut part = T::from_batch(&batch).map_err(|e| mismatch(path, T::NAME, e))?;
        rows.append(&mut part);
    }
    Ok((rows, meta))
}

fn check_schema<T: Table>(path: &Path, found: &arrow_schema::Schema, older: bool) -> Result<()> {
    let want = T::columns();
    let names: Vec<&str> = found.fields().iter().map(|f| f.name().as_str()).collect();
    for (i, c) in want.iter().enumerate() {
        let Some(f) = found.fields().get(i) else {
            // An older schema's file may lack trailing nullable columns (read as null).
            if older && want[i..].iter().all(|c| c.nullable) {
                break;
            }
            return Err(mismatch(path, c.name, format!("column missing (the file has {names:?})")));
        };
        if f.name() != c.name {
            return Err(mismatch(path, c.name, format!("column {i} is `{}`, expected `{}`", f.name(), c.name)));
        }
        if *f.data_type() != c.data_type || f.is_nullable() != c.nullable {
            return Err(mismatch(
                path,
                c.name,
                format!(
                    "is {}{}, expected {}{}",
                    f.data_type(),
                    if f.is_nullable() { " (nullable)" } else { "" },
                    c.data_type,
                    if c.nullable { " (nullable)" } else { "" }
                ),
            ));
        }
    }
    if found.fields().len() > want.len() {
        return Err(mismatch(
            path,
            found.fields()[want.len()].name(),
            format!("unexpected extra column(s): the file has {} columns, expected {}", names.len(), want.len()),
        ));
    }
    Ok(())
}

/// Reads a table file into rows (see [`read_table_with_meta`]).
pub fn read_table<T: Table>(path: &Path) -> Result<Vec<T>> {
    Ok(read_table_with_meta(path)?.0)
}

/// Reads every part of `DIR/<table>/` in file-name order and concatenates the rows. For large
/// studies prefer iterating [`part_files`] and reading one part at a time.
pub fn read_parts<T: Table>(dir: &Path) -> Result<Vec<T>> {
    let mut rows = Vec::new();
    for path in part_files(dir, T::NAME)? {
        rows.append(&mut read_table(&path)?);
    }
    Ok(rows)
}

// ---------------------------------------------------------------------------------------------
// Schema reference
// ---------------------------------------------------------------------------------------------

fn markdown_of<T: Table>(out: &mut String, location: &str, intro: &str) {
    let location = location.replace("{}", T::NAME);
    out.push_str(&format!("### `{}` — {location}\n\n{intro}\n\n", T::NAME));
    out.push_str("| column | type | nullable | unit | meaning |\n|---|---|---|---|---|\n");
    for c in T::columns() {
        out.push_str(&format!(
            "| `{}` | {} | {} | {} | {} |\n",
            c.name,
            c.data_type,
            if c.nullable { "yes" } else { "no" },
            if c.unit.is_empty() { "–" } else { c.unit },
            c.doc
        ));
    }
    out.push('\n');
}

/// The schema reference of every table as Markdown (the text between the SCHEMA-REFERENCE
/// markers of this module's documentation; a test keeps the two identical).
pub fn schema_markdown() -> String {
    let mut s = String::new();
    let parts = "`DIR/{}/part-NNNNNN.parquet`";
    let whole = "`DIR/{}.parquet`";
    markdown_of::<RealizationRow>(
        &mut s,
        parts,
        "One row per realization; `status` \"error\" rows have only the key, seeds and `error`.",
    );
    markdown_of::<SeriesRow>(
        &mut s,
        parts,
        "One row per finished realization and increment (the aggregation's input, always written).",
    );
    markdown_of::<HistoryRow>(
        &mut s,
        parts,
        "One row per realization and increment, in increment order; row 0 is the initial state \
         (the realizations `output.histories` keeps).",
    );
    markdown_of::<ProfileRow>(&mut s, parts, "Per point (0.1 m spacing) at chosen pass counts.");
    markdown_of::<ThicknessRow>(&mut s, parts, "Per 0.5 m sub-section.");
    markdown_of::<ReplicateMetricsRow>(
        &mut s,
        whole,
        "Per realization with a history, groups in study order, then replicate.",
    );
    markdown_of::<GroupSummaryRow>(&mut s, whole, "Per (L2, fleet, case) in study order; the groups of summary.json.");
    markdown_of::<CurveRow>(&mut s, whole, "Per (L2, fleet, case) in study order and increment.");
    s.truncate(s.trim_end().len());
    s.push('\n');
    s
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fnv1a64_known_answers() {
        // Published FNV-1a 64 test vectors (Fowler/Noll/Vo reference implementation).
        assert_eq!(fnv1a64(b""), 0xcbf29ce484222325);
        assert_eq!(fnv1a64(b"a"), 0xaf63dc4c8601ec8c);
        assert_eq!(fnv1a64(b"foobar"), 0x85944171f73967e8);
        assert_eq!(fnv1a64_hex(0xab), "00000000000000ab");
    }

    #[test]
    fn module_doc_holds_the_generated_schema_reference() {
        let src = include_str!("mod.rs");
        let begin =
            src.find("//! SCHEMA-REFERENCE-BEGIN\n").expect("begin marker") + "//! SCHEMA-REFERENCE-BEGIN\n".len();
        let end = src.find("//! SCHEMA-REFERENCE-END").expect("end marker");
        let doc: String = src[begin..end]
            .lines()
            .map(|l| l.strip_prefix("//! ").or_else(|| l.strip_prefix("//!")).unwrap_or(l))
            .map(|l| format!("{l}\n"))
            .collect();
        let want = schema_markdown();
        if doc != want {
            panic!("module doc schema reference is stale; replace it with:\n{want}");
        }
    }
}
