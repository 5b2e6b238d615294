//! What one instance's history is and the criteria read on it: the per-increment record
//! ([`IncrementRecord`]), percentiles over the section's points, crossings of thresholds in a
//! history, and the critical/failure [`Criteria`] with the lives they give.
//!
//! It sits below both the simulation (which computes the 95th-percentile columns and stops at
//! the model-validity limit) and the aggregator (which reads lives, PLRF and SE from histories),
//! so data flows one way: `history` ← `simulation` ← `aggregate`. The definitions (numpy's type 7
//! percentile, linear interpolation of crossings) are documented in [`crate::aggregate`].

use serde::{Deserialize, Serialize};

use crate::{Error, Result};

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

// ---------------------------------------------------------------------------------------------
// Percentiles
// ---------------------------------------------------------------------------------------------

fn check_percent(percent: f64) -> Result<f64> {
    if !(0.0..=100.0).contains(&percent) {
        return Err(Error::input(
            "percentile",
            "percent",
            format!("must be in [0, 100], got {percent}"),
            Some("pass a percentage such as 95, not a fraction such as 0.95"),
        ));
    }
    Ok(percent / 100.0)
}

pub(crate) fn check_no_nan(values: &[f64]) -> Result<()> {
    if let Some(i) = values.iter().position(|v| v.is_nan()) {
        return Err(Error::numerical("percentile", format!("value {i} of {} is NaN", values.len())));
    }
    Ok(())
}

/// numpy's `_lerp`: `a + (b − a)·t`, computed from the upper end when t ≥ 0.5.
#[inline]
fn lerp_numpy(a: f64, b: f64, t: f64) -> f64 {
    let d = b - a;
    if t >= 0.5 {
        b - d * (1.0 - t)
    } else {
        a + d * t
    }
}

/// Position of the type-7 percentile: (lower order-statistic index, weight γ), or the last
/// index with weight 0 when h ≥ n − 1.
#[inline]
fn type7_position(n: usize, q: f64) -> (usize, f64) {
    let h = (n - 1) as f64 * q;
    let j = h.floor();
    if h >= (n - 1) as f64 {
        (n - 1, 0.0)
    } else {
        (j as usize, h - j)
    }
}

/// The `percent`-th percentile (0–100) of `values`, type 7 (linear interpolation between order
/// statistics; numpy's default). `Ok(None)` for empty input; an error for a NaN value or a
/// percentage outside [0, 100]. Does not modify `values` (it sorts a copy); see
/// [`percentile_select`] for the allocation-free variant used in the simulation loop.
pub fn percentile(values: &[f64], percent: f64) -> Result<Option<f64>> {
    let q = check_percent(percent)?;
    check_no_nan(values)?;
    if values.is_empty() {
        return Ok(None);
    }
    let mut sorted = values.to_vec();
    sorted.sort_unstable_by(f64::total_cmp);
    Ok(Some(percentile_of_sorted(&sorted, q)))
}

/// Type-7 percentile of already sorted, NaN-free values with q a fraction.
pub(crate) fn percentile_of_sorted(sorted: &[f64], q: f64) -> f64 {
    let (j, g) = type7_position(sorted.len(), q);
    if j + 1 >= sorted.len() {
        return sorted[sorted.len() - 1];
    }
    lerp_numpy(sorted[j], sorted[j + 1], g)
}

/// Same result as [`percentile`] (bit for bit), computed by selection (`select_nth_unstable`,
/// O(n) expected) instead of a full sort. **Reorders `values`.** Intended for the per-increment
/// 95th percentile over the ~1000 points of a section.
pub fn percentile_select(values: &mut [f64], percent: f64) -> Result<Option<f64>> {
    let q = check_percent(percent)?;
    check_no_nan(values)?;
    let n = values.len();
    if n == 0 {
        return Ok(None);
    }
    let (j, g) = type7_position(n, q);
    let (_, &mut lo, upper) = values.select_nth_unstable_by(j, f64::total_cmp);
    if upper.is_empty() {
        return Ok(Some(lo));
    }
    // The (j+1)-th order statistic is the smallest of the elements above position j.
    // total_cmp, like the sort, so that even the sign of a zero agrees with `percentile`.
    let hi = upper.iter().copied().min_by(f64::total_cmp).unwrap_or(lo);
    Ok(Some(lerp_numpy(lo, hi, g)))
}

// ---------------------------------------------------------------------------------------------
// Crossings and interpolation in histories
// ---------------------------------------------------------------------------------------------

/// The first pass count at which `values` reaches `threshold` (`values ≥ threshold`), by linear
/// interpolation between the bracketing increments; `passes[0]` if the initial state already
/// reaches it; `None` if it is never reached within the history.
///
/// `passes` must be non-decreasing (a history's cumulative pass counts, starting at 0) and
/// `values` NaN-free ([`StudyAggregator`] and [`replicate_metrics`] reject NaN histories).
///
/// # Panics
/// If `passes` and `values` differ in length (they are two columns of one history).
pub fn first_crossing(passes: &[f64], values: &[f64], threshold: f64) -> Option<f64> {
    assert_eq!(passes.len(), values.len(), "first_crossing: passes and values differ in length");
    let i = values.iter().position(|&v| v >= threshold)?;
    if i == 0 {
        return Some(passes[0]);
    }
    let (p0, p1) = (passes[i - 1], passes[i]);
    let (v0, v1) = (values[i - 1], values[i]);
    // v0 < threshold ≤ v1, so v1 − v0 > 0.
    let t = (threshold - v0) / (v1 - v0);
    Some(p0 + t * (p1 - p0))
}

/// The value of the piecewise-linear history (`passes`, `values`) at pass count `at`; `None`
/// outside `[passes[0], passes[last]]` or for an empty history. At a repeated pass count the
/// first row with that count is used.
///
/// # Panics
/// If `passes` and `values` differ in length.
pub fn value_at(passes: &[f64], values: &[f64], at: f64) -> Option<f64> {
    assert_eq!(passes.len(), values.len(), "value_at: passes and values differ in length");
    let (&first, &last) = (passes.first()?, passes.last()?);
    if !(at >= first && at <= last) {
        return None;
    }
    let i = passes.partition_point(|&p| p < at);
    if passes[i] == at || i == 0 {
        return Some(values[i]);
    }
    let (p0, p1) = (passes[i - 1], passes[i]);
    let t = (at - p0) / (p1 - p0);
    Some(values[i - 1] + t * (values[i] - values[i - 1]))
}

/// [`value_at`], except that a pass count beyond the last row by at most 1e-9 relative (the
/// horizon itself, up to the rounding of a sum of increments) takes the last row.
pub fn value_at_horizon(passes: &[f64], values: &[f64], at: f64) -> Option<f64> {
    let last = *passes.last()?;
    let at = if at > last && at <= last * (1.0 + 1e-9) { last } else { at };
    value_at(passes, values, at)
}

// ---------------------------------------------------------------------------------------------
// Criteria, PLRF, SE
// ---------------------------------------------------------------------------------------------

fn default_percentile() -> f64 {
    95.0
}
fn default_critical_rut_mm() -> f64 {
    10.0
}
fn default_critical_fatigue() -> f64 {
    0.5
}
fn default_failure_rut_mm() -> f64 {
    20.0
}
fn default_failure_fatigue() -> f64 {
    1.0
}
fn default_baseline_case() -> String {
    "0".to_owned()
}
fn default_reference_case() -> String {
    "3".to_owned()
}

/// Critical and failure thresholds and the cases that Eq 18 and Eq 19 compare against.
/// Defaults are the paper's ("Parameter study").
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Criteria {
    /// The percentile over the section's points that the criteria apply to (paper: 95). The
    /// simulation computes the history's `rut_p95_mm` / `fatigue_p95` columns at this percentile.
    #[serde(default = "default_percentile")]
    pub percentile: f64,
    /// Critical rut depth (mm; paper: 10, "the point where overlaying is required").
    #[serde(default = "default_critical_rut_mm")]
    pub critical_rut_mm: f64,
    /// Critical fatigue damage (Miner sum; paper: 0.5).
    #[serde(default = "default_critical_fatigue")]
    pub critical_fatigue: f64,
    /// Failure rut depth (mm; paper: 20).
    #[serde(default = "default_failure_rut_mm")]
    pub failure_rut_mm: f64,
    /// Failure fatigue damage (Miner sum; paper: 1.0).
    #[serde(default = "default_failure_fatigue")]
    pub failure_fatigue: f64,
    /// The case N₀ of Eq 18 is taken from (paper: "0", smooth, uniform, static).
    #[serde(default = "default_baseline_case")]
    pub baseline_case: String,
    /// The case F₃ and N₃f of Eq 19 are taken from (paper: "3", random, random, dynamic).
    #[serde(default = "default_reference_case")]
    pub reference_case: String,
    /// Model-validity stop (mm; proposal: 40, twice the failure depth). Once the
    /// 95th-percentile rut reaches it (or the largest rut reaches [`STOP_RUT_MAX_MM`]), a
    /// realization stops accumulating damage: a linear quarter-car on a road rutted that deep is
    /// outside its validity, and the profile–load feedback runs away (rut ∝ F^L2 with impact
    /// forces after lift-off). Later history rows hold the state at the stop; the realizations
    /// table records `stopped_passes`.
    #[serde(default = "default_stop_rut_mm")]
    pub stop_rut_mm: f64,
}

/// Largest rut at any point (mm) beyond which a realization always stops (numerical safeguard:
/// deeper than any pavement layer the model describes).
pub const STOP_RUT_MAX_MM: f64 = 500.0;

fn default_stop_rut_mm() -> f64 {
    40.0
}

impl Default for Criteria {
    fn default() -> Self {
        Criteria {
            percentile: default_percentile(),
            critical_rut_mm: default_critical_rut_mm(),
            critical_fatigue: default_critical_fatigue(),
            failure_rut_mm: default_failure_rut_mm(),
            failure_fatigue: default_failure_fatigue(),
            baseline_case: default_baseline_case(),
            reference_case: default_reference_case(),
            stop_rut_mm: default_stop_rut_mm(),
        }
    }
}

/// The rut measure a model-validity limit applies to.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum StopMeasure {
    /// The 95th-percentile rut over the section's points ([`Criteria::stop_rut_mm`]).
    #[serde(rename = "rut_p95_mm")]
    RutP95,
    /// The largest rut at any point ([`STOP_RUT_MAX_MM`]).
    #[serde(rename = "rut_max_mm")]
    RutMax,
}

impl StopMeasure {
    /// The history column it reads: "rut_p95_mm" or "rut_max_mm".
    pub fn as_str(&self) -> &'static str {
        match self {
            StopMeasure::RutP95 => "rut_p95_mm",
            StopMeasure::RutMax => "rut_max_mm",
        }
    }
}

/// One model-validity limit that a history row reached.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StopReason {
    /// The measure and its limit.
    pub measure: StopMeasure,
    /// The limit (mm).
    pub limit_mm: f64,
    /// The measure at the row where the stop fired (mm); the state is held from there on.
    pub value_mm: f64,
    /// The measure one increment before (mm): `value_mm − previous_mm` is the growth of the
    /// increment that crossed the limit, the most the state can overshoot it by.
    pub previous_mm: f64,
    /// How far the state went past the limit (mm): `value_mm − limit_mm`.
    pub past_limit_mm: f64,
    /// Where the limit was reached within that increment, its growth taken as uniform in passes
    /// (`None` for a non-finite value).
    pub crossing_passes: Option<f64>,
}

/// When and why a realization reached the model-validity stop ([`Criteria::stop_rut_mm`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ValidityStop {
    /// The increment after which it fired.
    pub increment: u32,
    /// Cumulative passes at the end of that increment.
    pub passes: f64,
    /// Cumulative passes at its start.
    pub previous_passes: f64,
    /// Every limit that row reached, 95th-percentile first.
    pub reasons: Vec<StopReason>,
}

impl ValidityStop {
    /// The limits that fired, e.g. "rut_p95_mm" or "rut_p95_mm+rut_max_mm".
    pub fn limits(&self) -> String {
        self.reasons.iter().map(|r| r.measure.as_str()).collect::<Vec<_>>().join("+")
    }

    /// One sentence for a warning or a log line.
    pub fn describe(&self) -> String {
        let parts: Vec<String> = self
            .reasons
            .iter()
            .map(|r| {
                let what = match r.measure {
                    StopMeasure::RutP95 => "95th-percentile rut",
                    StopMeasure::RutMax => "largest rut",
                };
                let crossing =
                    r.crossing_passes.map(|p| format!(", reached at ≈ {:.4} M passes", p / 1e6)).unwrap_or_default();
                format!(
                    "{what} {:.2} mm ≥ {:.0} mm (past it by {:.2} mm; the increment grew it from {:.2} mm{crossing})",
                    r.value_mm, r.limit_mm, r.past_limit_mm, r.previous_mm
                )
            })
            .collect();
        format!(
            "model-validity stop after increment {} ({:.4} M passes): {}; later history rows hold the state at the stop",
            self.increment,
            self.passes / 1e6,
            parts.join(" and ")
        )
    }
}

/// Critical and failure pass counts of one realization.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Lives {
    /// When each critical threshold was first reached.
    pub critical: CriterionPasses,
    /// When each failure threshold was first reached.
    pub failure: CriterionPasses,
}

impl Criteria {
    /// Checks every field; `source` names where the criteria came from (e.g. the study file) and
    /// `prefix` the field path of this table (e.g. `criteria`). Reports all problems at once.
    pub fn validate(&self, source: &str, prefix: &str) -> Result<()> {
        let mut problems = Vec::new();
        let field = |name: &str| {
            if prefix.is_empty() {
                name.to_owned()
            } else {
                format!("{prefix}.{name}")
            }
        };
        if !(self.percentile > 0.0 && self.percentile <= 100.0) {
            problems.push(Error::input(
                source,
                field("percentile"),
                format!("must be in (0, 100], got {}", self.percentile),
                Some("use 95 for the paper's 95th percentile"),
            ));
        }
        for (name, v) in [
            ("critical_rut_mm", self.critical_rut_mm),
            ("critical_fatigue", self.critical_fatigue),
            ("failure_rut_mm", self.failure_rut_mm),
            ("failure_fatigue", self.failure_fatigue),
        ] {
            if !(v.is_finite() && v > 0.0) {
                problems.push(Error::input(
                    source,
                    field(name),
                    format!("must be finite and > 0, got {v}"),
                    Some("the paper: critical 10 mm rut / 0.5 fatigue, failure 20 mm / 1.0"),
                ));
            }
        }
        for (name, c, f) in [
            ("failure_rut_mm", self.critical_rut_mm, self.failure_rut_mm),
            ("failure_fatigue", self.critical_fatigue, self.failure_fatigue),
        ] {
            if c.is_finite() && f.is_finite() && f < c {
                problems.push(Error::input(
                    source,
                    field(name),
                    format!("failure threshold {f} is below the critical threshold {c}"),
                    Some("failure must be at least as severe as critical (paper: 20 mm / 1.0 vs 10 mm / 0.5)"),
                ));
            }
        }
        if !(self.stop_rut_mm.is_finite() && self.stop_rut_mm >= self.failure_rut_mm) {
            problems.push(Error::input(
                source,
                field("stop_rut_mm"),
                format!("must be ≥ failure_rut_mm ({}), got {}", self.failure_rut_mm, self.stop_rut_mm),
                Some("the stop only ends realizations well past failure; 40 mm is twice the paper's failure depth"),
            ));
        }
        for (name, v) in [("baseline_case", &self.baseline_case), ("reference_case", &self.reference_case)] {
            if v.is_empty() {
                problems.push(Error::input(
                    source,
                    field(name),
                    "must not be empty",
                    Some("name a case of cases.run; the paper compares with case \"0\" (Eq 18) and case \"3\" (Eq 19)"),
                ));
            }
        }
        match problems.len() {
            0 => Ok(()),
            1 => Err(problems.pop().expect("one problem")),
            _ => Err(Error::Inputs(problems)),
        }
    }

    /// Critical and failure crossings of given pass, rut and fatigue columns.
    pub(crate) fn crossings(&self, passes: &[f64], rut: &[f64], fatigue: &[f64]) -> Lives {
        Lives {
            critical: CriterionPasses {
                rut: first_crossing(passes, rut, self.critical_rut_mm),
                fatigue: first_crossing(passes, fatigue, self.critical_fatigue),
            },
            failure: CriterionPasses {
                rut: first_crossing(passes, rut, self.failure_rut_mm),
                fatigue: first_crossing(passes, fatigue, self.failure_fatigue),
            },
        }
    }

    /// True when a history row reaches the model-validity stop (see [`Criteria::stop_rut_mm`]).
    pub fn stops(&self, row: &IncrementRecord) -> bool {
        row.rut_p95_mm >= self.stop_rut_mm || row.rut_max_mm >= STOP_RUT_MAX_MM || !row.rut_max_mm.is_finite()
    }

    /// The pass count of the first history row that reached the stop, if any.
    pub fn stop_passes(&self, history: &[IncrementRecord]) -> Option<f64> {
        history.iter().find(|r| self.stops(r)).map(|r| r.passes)
    }

    /// When and why the model-validity stop fired in `history` (its first row that reaches it,
    /// with the row before), if it did.
    pub fn validity_stop(&self, history: &[IncrementRecord]) -> Option<ValidityStop> {
        let i = history.iter().position(|r| self.stops(r))?;
        let row = &history[i];
        let prev = &history[i.saturating_sub(1)];
        let limits = [
            (StopMeasure::RutP95, self.stop_rut_mm, row.rut_p95_mm, prev.rut_p95_mm),
            (StopMeasure::RutMax, STOP_RUT_MAX_MM, row.rut_max_mm, prev.rut_max_mm),
        ];
        let reasons = limits
            .into_iter()
            .filter(|&(_, limit, value, _)| value >= limit || !value.is_finite())
            .map(|(measure, limit_mm, value_mm, previous_mm)| {
                // Where the limit was reached, the increment's growth taken as uniform in passes.
                let t = (limit_mm - previous_mm) / (value_mm - previous_mm);
                let crossing = (value_mm.is_finite() && previous_mm < limit_mm)
                    .then_some(prev.passes + t * (row.passes - prev.passes));
                StopReason {
                    measure,
                    limit_mm,
                    value_mm,
                    previous_mm,
                    past_limit_mm: value_mm - limit_mm,
                    crossing_passes: crossing,
                }
            })
            .collect();
        Some(ValidityStop { increment: row.increment, passes: row.passes, previous_passes: prev.passes, reasons })
    }

    /// Critical and failure pass counts of a history (rows in increment order, row 0 the
    /// initial state), from its `rut_p95_mm` and `fatigue_p95` columns.
    pub fn lives(&self, history: &[IncrementRecord]) -> Lives {
        let passes: Vec<f64> = history.iter().map(|r| r.passes).collect();
        let rut: Vec<f64> = history.iter().map(|r| r.rut_p95_mm).collect();
        let fatigue: Vec<f64> = history.iter().map(|r| r.fatigue_p95).collect();
        self.crossings(&passes, &rut, &fatigue)
    }

    /// When the critical thresholds were first reached in `history`.
    pub fn critical_passes(&self, history: &[IncrementRecord]) -> CriterionPasses {
        self.lives(history).critical
    }

    /// When the failure thresholds were first reached in `history`.
    pub fn failure_passes(&self, history: &[IncrementRecord]) -> CriterionPasses {
        self.lives(history).failure
    }
}
