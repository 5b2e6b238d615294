//! Aggregation of WLPPM histories: percentiles, criterion crossings, the Pavement Life Reduction
//! Factor (Eq 18), the Simulation Error (Eq 19) and summaries over Monte-Carlo replicates.
//! (Percentiles, crossings and [`Criteria`] are defined in [`crate::history`], below both the
//! simulation and this module, and re-exported here.)
//!
//! ## Definitions
//!
//! * **Percentile** ([`percentile`], [`percentile_select`]): linear interpolation between order
//!   statistics, Hyndman & Fan (1996) *type 7*, numpy's default `method="linear"`. For sorted
//!   values x₀ ≤ … ≤ x_{n−1} and a percentage q, h = (n − 1)·q/100, j = ⌊h⌋, γ = h − j and
//!   Q = x_j + γ·(x_{j+1} − x_j). The arithmetic is done exactly as numpy does it (`(n-1)*(q/100)`,
//!   and `x_{j+1} − (x_{j+1} − x_j)·(1 − γ)` when γ ≥ 0.5), so results agree with `np.percentile`
//!   to the last bit. Empty input → `None`; a NaN in the input → [`Error::Numerical`] (a NaN
//!   damage value means something upstream broke; silently skipping it would hide that).
//! * **Crossings** ([`first_crossing`], [`value_at`]): histories are piecewise linear in the
//!   cumulative pass count; row 0 is the initial state (passes 0). The first crossing of a
//!   threshold is interpolated linearly between the bracketing increments.
//! * **Critical** conditions (paper, "Parameter study"): the first point where the 95th-percentile
//!   rut depth reaches 10 mm or the 95th-percentile fatigue damage reaches 0.5. **Failure**: 20 mm
//!   or 1.0. Thresholds are configurable ([`Criteria`]).
//! * **PLRF** (Eq 18): PLRF_i = (N₀ − N_i)/N₀ × 100 %, N the pass count at critical conditions
//!   (the earlier of the rut and fatigue crossings); undefined when N₀ or N_i is not reached
//!   within the horizon (the paper: "extrapolation would be required").
//! * **SE** (Eq 19): SE_i = (F₃ − F_i)/F₃ × 100 %. The reference case (case 3) fails at N₃f by
//!   mode m (rut or fatigue); F is the 95th-percentile measure of that mode, F₃ its value in
//!   case 3 at N₃f (the threshold, by interpolation) and F_i case i's value at N₃f, interpolated
//!   in case i's history. Undefined when the reference case does not fail within the horizon.
//!   Both are computed per replicate (common random numbers: the cases of one replicate share
//!   the road and thickness realizations), then summarised over replicates. The PLRF of the
//!   baseline case itself and the SE of the reference case itself are undefined (`None`; Eq 18
//!   is defined for i = 1, 2, 3 and Eq 19 for i = 0, 1, 2), not 0.
//! * **Summary over replicates** ([`SummaryStats`]): mean, median, quartiles (25th, 75th), 5th
//!   and 95th percentiles (type 7) and the 95 % confidence interval of the mean, mean ± t₀.₉₇₅,ₙ₋₁·s/√n with s the
//!   sample standard deviation (n − 1 denominator) and the Student t quantile computed here
//!   ([`student_t_quantile`]) from the regularized incomplete beta function. Undefined values are
//!   excluded; `n` counts the defined ones; n = 0 → every statistic null, n = 1 → ci95 null.
//!
//! ## Order and determinism
//!
//! Every reduction is sequential in a fixed order: groups are (L2 law, fleet, case) in the order
//! the caller gives them (the planner's: L2 laws in study order, then fleets in study order, then
//! cases in study order) — floats are never sorted to order groups — and replicates in increasing
//! replicate number inside a group. [`StudyAggregator`] stores what it receives keyed by those
//! indices, so the order in which realizations arrive (threads, shards, part files) does not
//! change a single bit of the output.
//!
//! Units: pass counts are cumulative passes of the whole fleet, rut depths mm, fatigue damage is
//! Miner's sum (dimensionless), PLRF and SE in percent.
//!
//! Reference: Hyndman, R. J. & Fan, Y. (1996), "Sample quantiles in statistical packages",
//! *The American Statistician* 50(4), 361–365. Student t via Press et al., *Numerical Recipes*,
//! §6.4 (incomplete beta by Lentz's continued fraction).

use std::collections::{BTreeMap, BTreeSet};

use serde::{Deserialize, Serialize};

use crate::history::{check_no_nan, percentile_of_sorted};
pub use crate::history::{
    first_crossing, percentile, percentile_select, value_at, value_at_horizon, Criteria, Lives, STOP_RUT_MAX_MM,
};
use crate::simulation::{CriterionPasses, FailureMode, IncrementRecord};
use crate::study::RealizationKey;
use crate::{Error, Result};

// ---------------------------------------------------------------------------------------------
// PLRF, SE
// ---------------------------------------------------------------------------------------------

/// Eq 18. PLRF_i = (N₀ − N_i)/N₀ × 100 % from the critical pass counts of the baseline case
/// (`n0`) and of case i (`ni`); `None` if either is undefined or N₀ ≤ 0.
pub fn plrf_percent(n0: Option<f64>, ni: Option<f64>) -> Option<f64> {
    let (n0, ni) = (n0?, ni?);
    if n0 > 0.0 {
        Some((n0 - ni) / n0 * 100.0)
    } else {
        None
    }
}

/// Eq 19. SE_i = (F₃ − F_i)/F₃ × 100 % from the reference case's failure measure at its failure
/// (`f_ref`) and case i's value of the same measure at the same pass count (`f_i`); `None` if
/// F₃ ≤ 0 (cannot happen with positive thresholds) or a value is not finite.
pub fn se_percent(f_ref: f64, f_i: f64) -> Option<f64> {
    if f_ref > 0.0 && f_ref.is_finite() && f_i.is_finite() {
        Some((f_ref - f_i) / f_ref * 100.0)
    } else {
        None
    }
}

/// The columns of a history the aggregator needs.
#[derive(Debug, Clone, PartialEq)]
struct Series {
    increments: Vec<u32>,
    passes: Vec<f64>,
    rut_p95: Vec<f64>,
    fatigue_p95: Vec<f64>,
}

impl Series {
    fn from_history(history: &[IncrementRecord]) -> Series {
        Series {
            increments: history.iter().map(|r| r.increment).collect(),
            passes: history.iter().map(|r| r.passes).collect(),
            rut_p95: history.iter().map(|r| r.rut_p95_mm).collect(),
            fatigue_p95: history.iter().map(|r| r.fatigue_p95).collect(),
        }
    }
}

/// Per-case results of one replicate (one (L2, fleet, replicate) group).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CaseMetrics {
    /// Case name.
    pub case: String,
    /// Critical and failure pass counts.
    pub lives: Lives,
    /// Eq 18 against the baseline case of the same replicate; `None` where undefined.
    pub plrf_percent: Option<f64>,
    /// Eq 19 against the reference case of the same replicate; `None` where undefined.
    pub se_percent: Option<f64>,
}

/// Eq 18 and Eq 19 for the cases of one replicate, given as (case name, history) pairs. Cases
/// missing from `cases` (e.g. a realization that errored) simply do not appear; if the baseline
/// (reference) case is missing, every PLRF (SE) is `None`. Output is in the order of `cases`.
///
/// Errors if a history is empty, the histories do not share one pass grid, or a case appears
/// twice.
pub fn replicate_metrics(criteria: &Criteria, cases: &[(&str, &[IncrementRecord])]) -> Result<Vec<CaseMetrics>> {
    let mut seen = BTreeSet::new();
    let mut series = Vec::with_capacity(cases.len());
    let mut grid: Option<(&str, Series)> = None;
    for &(case, history) in cases {
        if !seen.insert(case) {
            return Err(Error::numerical("replicate metrics", format!("case {case:?} appears twice")));
        }
        let s = Series::from_history(history);
        check_history(case, &s)?;
        match &grid {
            None => grid = Some((case, s.clone())),
            Some((first, g)) => check_same_grid(first, g, case, &s)?,
        }
        let lives = criteria.crossings(&s.passes, &s.rut_p95, &s.fatigue_p95);
        series.push((case, s, lives));
    }
    let view: Vec<CaseView<'_>> = series
        .iter()
        .map(|(case, s, lives)| CaseView {
            case,
            passes: &s.passes,
            rut_p95: &s.rut_p95,
            fatigue_p95: &s.fatigue_p95,
            lives: *lives,
        })
        .collect();
    Ok(metrics_of_views(criteria, &view))
}

/// Borrowed view of one case's series inside one replicate.
struct CaseView<'a> {
    case: &'a str,
    passes: &'a [f64],
    rut_p95: &'a [f64],
    fatigue_p95: &'a [f64],
    lives: Lives,
}

fn metrics_of_views(criteria: &Criteria, cases: &[CaseView<'_>]) -> Vec<CaseMetrics> {
    let baseline = cases.iter().find(|c| c.case == criteria.baseline_case);
    let n0 = baseline.and_then(|b| b.lives.critical.first()).map(|(p, _)| p);
    let reference = cases.iter().find(|c| c.case == criteria.reference_case);
    // (F3, failure mode, N3f)
    let reference_failure = reference.and_then(|r| {
        let (n3f, mode) = r.lives.failure.first()?;
        let f3 = failure_measure_at(r, mode, n3f)?;
        Some((f3, mode, n3f))
    });
    cases
        .iter()
        .map(|c| {
            let plrf = if c.case == criteria.baseline_case {
                None
            } else {
                plrf_percent(n0, c.lives.critical.first().map(|(p, _)| p))
            };
            let se = match reference_failure {
                Some((f3, mode, n3f)) if c.case != criteria.reference_case => {
                    failure_measure_at(c, mode, n3f).and_then(|fi| se_percent(f3, fi))
                }
                _ => None,
            };
            CaseMetrics { case: c.case.to_owned(), lives: c.lives, plrf_percent: plrf, se_percent: se }
        })
        .collect()
}

/// The 95th-percentile measure of `mode` in case `c`'s history at pass count `at`.
fn failure_measure_at(c: &CaseView<'_>, mode: FailureMode, at: f64) -> Option<f64> {
    match mode {
        FailureMode::Rut => value_at(c.passes, c.rut_p95, at),
        FailureMode::Fatigue => value_at(c.passes, c.fatigue_p95, at),
    }
}

fn check_history(what: &str, s: &Series) -> Result<()> {
    if s.passes.is_empty() {
        return Err(Error::numerical("aggregate", format!("{what}: empty history")));
    }
    if s.passes.iter().any(|p| !p.is_finite()) || s.passes.windows(2).any(|w| w[1] < w[0]) {
        return Err(Error::numerical(
            "aggregate",
            format!("{what}: cumulative passes are not finite and non-decreasing"),
        ));
    }
    if s.rut_p95.iter().chain(&s.fatigue_p95).any(|v| v.is_nan()) {
        return Err(Error::numerical("aggregate", format!("{what}: NaN in rut_p95_mm or fatigue_p95")));
    }
    Ok(())
}

/// Checks that `s` and the grid `g` share one pass grid: equal where both have rows, one a
/// prefix of the other (a realization that ended once its outputs were known,
/// `output.curves = "to-outputs"`, has a prefix of the horizon's grid).
fn check_same_grid(first: &str, g: &Series, what: &str, s: &Series) -> Result<()> {
    let n = g.passes.len().min(s.passes.len());
    let same_passes =
        g.passes[..n].iter().zip(&s.passes[..n]).all(|(a, b)| (a - b).abs() <= 1e-12 * a.abs().max(b.abs()).max(1.0));
    if g.increments[..n] != s.increments[..n] || !same_passes {
        return Err(Error::numerical(
            "aggregate",
            format!(
                "{what}: its history ({} rows, last at {} passes) does not share the pass grid of \
                 {first} ({} rows, last at {} passes); all histories of a study must use the same \
                 increments",
                s.passes.len(),
                s.passes.last().copied().unwrap_or(f64::NAN),
                g.passes.len(),
                g.passes.last().copied().unwrap_or(f64::NAN),
            ),
        ));
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Student t
// ---------------------------------------------------------------------------------------------

/// Regularized incomplete beta I_x(a, b) for 0 ≤ x ≤ 1, with `xc` = 1 − x given separately so
/// that tails near x = 1 keep their precision.
fn incomplete_beta(x: f64, xc: f64, a: f64, b: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    if xc <= 0.0 {
        return 1.0;
    }
    let ln_front = libm::lgamma(a + b) - libm::lgamma(a) - libm::lgamma(b) + a * x.ln() + b * xc.ln();
    let front = ln_front.exp();
    if x < (a + 1.0) / (a + b + 2.0) {
        front * beta_continued_fraction(x, a, b) / a
    } else {
        1.0 - front * beta_continued_fraction(xc, b, a) / b
    }
}

/// Continued fraction of the incomplete beta function, modified Lentz (Numerical Recipes §6.4).
fn beta_continued_fraction(x: f64, a: f64, b: f64) -> f64 {
    const TINY: f64 = 1e-300;
    const EPS: f64 = 1e-16;
    let (qab, qap, qam) = (a + b, a + 1.0, a - 1.0);
    let mut c = 1.0;
    let mut d = 1.0 - qab * x / qap;
    if d.abs() < TINY {
        d = TINY;
    }
    d = 1.0 / d;
    let mut h = d;
    // Converges in O(√max(a, b)) iterations; 100 000 covers ν up to ~1e9.
    for m in 1..100_000 {
        let m = m as f64;
        let m2 = 2.0 * m;
        let aa = m * (b - m) * x / ((qam + m2) * (a + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        h *= d * c;
        let aa = -(a + m) * (qab + m) * x / ((a + m2) * (qap + m2));
        d = 1.0 + aa * d;
        if d.abs() < TINY {
            d = TINY;
        }
        c = 1.0 + aa / c;
        if c.abs() < TINY {
            c = TINY;
        }
        d = 1.0 / d;
        let del = d * c;
        h *= del;
        if (del - 1.0).abs() < EPS {
            break;
        }
    }
    h
}

/// Upper tail P(T > t) of Student's t with `dof` degrees of freedom, for t ≥ 0:
/// ½·I_{ν/(ν+t²)}(ν/2, ½).
fn student_t_upper_tail(t: f64, dof: f64) -> f64 {
    let t2 = t * t;
    let x = dof / (dof + t2);
    let xc = t2 / (dof + t2);
    0.5 * incomplete_beta(x, xc, 0.5 * dof, 0.5)
}

/// Student t density.
fn student_t_pdf(t: f64, dof: f64) -> f64 {
    let ln_c = libm::lgamma(0.5 * (dof + 1.0)) - libm::lgamma(0.5 * dof) - 0.5 * (dof * std::f64::consts::PI).ln();
    (ln_c - 0.5 * (dof + 1.0) * (t * t / dof).ln_1p()).exp()
}

/// Degrees of freedom must be finite and > 0.
fn valid_dof(dof: f64) -> bool {
    dof.is_finite() && dof > 0.0
}

/// Cumulative distribution function of Student's t with `dof` > 0 degrees of freedom
/// (regularized incomplete beta, relative accuracy ≈ 1e-14). `None` for NaN input or
/// `dof` ≤ 0.
pub fn student_t_cdf(t: f64, dof: f64) -> Option<f64> {
    if t.is_nan() || !valid_dof(dof) {
        return None;
    }
    let tail = student_t_upper_tail(t.abs(), dof);
    Some(if t >= 0.0 { 1.0 - tail } else { tail })
}

/// The p-quantile of Student's t with `dof` > 0 degrees of freedom (e.g. p = 0.975, ν = 9 →
/// 2.262), solved from the upper tail by safeguarded Newton iteration on a bracket (bisection
/// when a Newton step leaves it) to ≈ 1e-13 relative. `None` unless 0 < p < 1 and `dof` > 0
/// is finite.
pub fn student_t_quantile(p: f64, dof: f64) -> Option<f64> {
    if p.is_nan() || p <= 0.0 || p >= 1.0 || !valid_dof(dof) {
        return None;
    }
    if p == 0.5 {
        return Some(0.0);
    }
    // Solve P(T > t) = q for t > 0, q < ½; symmetry for p < ½.
    let q = if p > 0.5 { 1.0 - p } else { p };
    let sign = if p > 0.5 { 1.0 } else { -1.0 };
    let f = |t: f64| student_t_upper_tail(t, dof) - q; // decreasing in t
    let (mut lo, mut hi) = (0.0_f64, 1.0_f64);
    while f(hi) > 0.0 {
        lo = hi;
        hi *= 2.0;
        if !hi.is_finite() {
            return None;
        }
    }
    let mut t = 0.5 * (lo + hi);
    for _ in 0..200 {
        let ft = f(t);
        if ft == 0.0 {
            break;
        }
        if ft > 0.0 {
            lo = t;
        } else {
            hi = t;
        }
        let newton = t + ft / student_t_pdf(t, dof);
        let next = if newton > lo && newton < hi { newton } else { 0.5 * (lo + hi) };
        if (next - t).abs() <= 1e-14 * t.abs() || hi - lo <= 1e-15 * hi {
            t = next;
            break;
        }
        t = next;
    }
    Some(sign * t)
}

// ---------------------------------------------------------------------------------------------
// Summaries over replicates
// ---------------------------------------------------------------------------------------------

/// Statistics of one quantity over replicates. Serialises exactly as
/// `{"mean","median","p05","q25","q75","p95","ci95":[lo,hi],"n"}` with `null` where undefined.
/// The quartiles sit beside the mean because lives and SE can have heavy tails (one replicate
/// whose reference case barely fails gives SE −900 %): the median and the interquartile range
/// then say what a typical replicate does, the mean and its CI do not.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SummaryStats {
    /// Arithmetic mean (summed in replicate order).
    pub mean: Option<f64>,
    /// Median (type-7 50th percentile).
    pub median: Option<f64>,
    /// 5th percentile (type 7).
    pub p05: Option<f64>,
    /// 25th percentile, the lower quartile (type 7). Absent in summaries written before it
    /// existed (read as `None`).
    #[serde(default)]
    pub q25: Option<f64>,
    /// 75th percentile, the upper quartile (type 7).
    #[serde(default)]
    pub q75: Option<f64>,
    /// 95th percentile (type 7).
    pub p95: Option<f64>,
    /// 95 % confidence interval of the mean, mean ± t₀.₉₇₅,ₙ₋₁·s/√n; `None` for n < 2.
    pub ci95: Option<[f64; 2]>,
    /// Number of defined values the statistics are computed from.
    pub n: u32,
}

impl SummaryStats {
    /// Statistics of the defined (`Some`) values, in the given order (the order fixes the
    /// floating-point summation). Errors on a NaN or infinite value.
    pub fn from_options<I: IntoIterator<Item = Option<f64>>>(values: I) -> Result<SummaryStats> {
        let v: Vec<f64> = values.into_iter().flatten().collect();
        SummaryStats::from_values(&v)
    }

    /// Statistics of `values` (all defined). Errors on a NaN or infinite value.
    pub fn from_values(values: &[f64]) -> Result<SummaryStats> {
        if let Some(i) = values.iter().position(|v| !v.is_finite()) {
            return Err(Error::numerical(
                "summary statistics",
                format!("value {i} of {} is {}", values.len(), values[i]),
            ));
        }
        let n = values.len();
        if n == 0 {
            return Ok(SummaryStats::default());
        }
        let mut sorted = values.to_vec();
        sorted.sort_unstable_by(f64::total_cmp);
        let mean = values.iter().sum::<f64>() / n as f64;
        let ci95 = if n >= 2 {
            let ss: f64 = values.iter().map(|v| (v - mean) * (v - mean)).sum();
            let sd = (ss / (n - 1) as f64).sqrt();
            let t = student_t_quantile(0.975, (n - 1) as f64)
                .ok_or_else(|| Error::numerical("summary statistics", "t quantile failed"))?;
            let half = t * sd / (n as f64).sqrt();
            Some([mean - half, mean + half])
        } else {
            None
        };
        Ok(SummaryStats {
            mean: Some(mean),
            median: Some(percentile_of_sorted(&sorted, 0.5)),
            p05: Some(percentile_of_sorted(&sorted, 0.05)),
            q25: Some(percentile_of_sorted(&sorted, 0.25)),
            q75: Some(percentile_of_sorted(&sorted, 0.75)),
            p95: Some(percentile_of_sorted(&sorted, 0.95)),
            ci95,
            n: n as u32,
        })
    }
}

/// One group of summary.json: a (L2 law, fleet, case) over its replicates.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GroupSummary {
    /// Subgrade rut exponent L2 (Eq 15).
    pub l2: f64,
    /// Subgrade rut constant L1 (mm) paired with `l2`.
    pub l1_mm: f64,
    /// Fleet name.
    pub fleet: String,
    /// Case name.
    pub case: String,
    /// Number of replicates with a history in this group.
    pub replicates: u32,
    /// Number of realizations of this group that ended in an error (no history).
    pub failed_realizations: u32,
    /// Number of its realizations that reached the model-validity stop
    /// ([`Criteria::stop_rut_mm`]; the realizations table says when, which limit, how far past).
    #[serde(default)]
    pub validity_stops: u32,
    /// The mode by which most replicates fail; `None` if none fails within the horizon. A tie
    /// between rut and fatigue goes to rut (the same rule as [`CriterionPasses::first`]).
    pub failure_mode: Option<FailureMode>,
    /// Passes to critical conditions (earlier of rut and fatigue).
    pub critical_passes: SummaryStats,
    /// Passes to failure conditions (earlier of rut and fatigue).
    pub failure_passes: SummaryStats,
    /// Eq 18 over replicates.
    pub plrf_percent: SummaryStats,
    /// Eq 19 over replicates.
    pub se_percent: SummaryStats,
}

/// The `DIR/summary.json` document of `wlppm run` / `wlppm merge` (docs/model.md §5). Contains only
/// deterministic values (no timestamps, paths or thread counts).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StudySummary {
    /// Study name.
    pub study: String,
    /// Study seed.
    pub seed: u64,
    /// Number of realizations in the study's plan.
    pub realizations: u64,
    /// One entry per (L2 law, fleet, case), L2 laws in study order, then fleets, then cases.
    pub groups: Vec<GroupSummary>,
}

impl StudySummary {
    /// Pretty-printed JSON with a trailing newline — the exact bytes of summary.json.
    pub fn to_json_pretty(&self) -> Result<String> {
        let mut s = serde_json::to_string_pretty(self).map_err(|e| Error::numerical("summary.json", e.to_string()))?;
        s.push('\n');
        Ok(s)
    }
}

/// Median and 5–95 % band of one quantity over replicates at one pass count.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Band {
    /// Median over replicates.
    pub median: f64,
    /// 5th percentile over replicates.
    pub p05: f64,
    /// 95th percentile over replicates.
    pub p95: f64,
}

/// One point of a replicate-band curve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CurvePoint {
    /// Increment number (0 = initial state).
    pub increment: u32,
    /// Cumulative passes.
    pub passes: f64,
    /// 95th-percentile rut depth (mm) over replicates.
    pub rut_p95_mm: Band,
    /// 95th-percentile fatigue damage over replicates.
    pub fatigue_p95: Band,
}

/// The replicate band of the 95th-percentile rut and fatigue histories of one group.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Curve {
    /// Subgrade rut exponent L2.
    pub l2: f64,
    /// Subgrade rut constant L1 (mm).
    pub l1_mm: f64,
    /// Fleet name.
    pub fleet: String,
    /// Case name.
    pub case: String,
    /// Number of replicates the band is computed from (all of the group's, up to
    /// [`CURVE_REPLICATES`]).
    pub replicates: u32,
    /// One point per increment of the shared pass grid.
    pub points: Vec<CurvePoint>,
}

/// Per-replicate PLRF/SE with the realization's key.
#[derive(Debug, Clone, PartialEq)]
pub struct ReplicateMetrics {
    /// The realization.
    pub key: RealizationKey,
    /// Its critical and failure lives, PLRF and SE.
    pub metrics: CaseMetrics,
}

/// Everything [`StudyAggregator::finish`] produces.
#[derive(Debug, Clone, PartialEq)]
pub struct StudyAggregates {
    /// The summary.json document.
    pub summary: StudySummary,
    /// Per-realization PLRF/SE, in group order, then replicate order.
    pub replicate_metrics: Vec<ReplicateMetrics>,
    /// Replicate bands per group, in group order (groups without any history are omitted).
    pub curves: Vec<Curve>,
}

/// Most replicates of one group whose series the replicate bands ([`Curve`]) are computed from.
/// A group with at most this many replicates gets exact bands over all of them; beyond it, the
/// bands are exact percentiles of replicates 0 … 4 095 only — an i.i.d. subsample, chosen by
/// replicate number so the choice does not depend on arrival order, threads or shards — and
/// [`Curve::replicates`] says 4 096. This bounds the aggregator's memory for the curves at
/// 4 096 × increments × 16 B per group (63 MB for 240 monthly increments and four cases); the
/// sampling error of a 95th percentile from 4 096 draws is ±0.7 percentile points (two standard
/// errors of the empirical CDF, 2·√(0.05·0.95/4096)). Every scalar statistic (lives, PLRF, SE
/// and their summaries) stays exact over all replicates.
pub const CURVE_REPLICATES: u32 = 4096;

/// The two columns of one realization's history the aggregator needs until its replicate is
/// complete (and, for replicates below [`CURVE_REPLICATES`], until [`StudyAggregator::finish`]).
#[derive(Debug, Clone)]
struct Stored {
    lives: Lives,
    rut_p95: Vec<f64>,
    fatigue_p95: Vec<f64>,
}

/// What stays of a realization once its replicate is complete: its scalars (≈ 100 B).
#[derive(Debug, Clone, Copy)]
struct Scalars {
    lives: Lives,
    plrf_percent: Option<f64>,
    se_percent: Option<f64>,
}

/// Index of a realization: (law, fleet, replicate, case) — replicate before case so that one
/// replicate's cases are adjacent.
type Slot = (usize, usize, u32, usize);
/// Index of a replicate: (law, fleet, replicate).
type ReplicateSlot = (usize, usize, u32);

/// Streaming study aggregation: feed it every realization's series (in any order), then
/// [`finish`](Self::finish). A replicate's series are held only until all its cases have
/// arrived (finished or failed): then its PLRF/SE are computed and only its scalars are kept,
/// plus the series of replicates below [`CURVE_REPLICATES`] for the curves. Memory is therefore
/// ≈ 100 B per realization plus a bounded curve store, whatever the order parts arrive in, so
/// `run` and `merge` stream part files through it.
#[derive(Debug, Clone)]
pub struct StudyAggregator {
    criteria: Criteria,
    laws: Vec<(f64, f64)>,
    fleets: Vec<String>,
    cases: Vec<String>,
    grid: Option<(String, Series)>,
    /// Finished realizations of replicates not yet complete, by replicate, with case index.
    pending: BTreeMap<ReplicateSlot, Vec<(usize, Stored)>>,
    /// Cases of a pending replicate that arrived as failures.
    pending_failed: BTreeMap<ReplicateSlot, usize>,
    /// Scalars of finished realizations of complete replicates.
    scalars: BTreeMap<Slot, Scalars>,
    /// Series kept for the curves (replicates below [`CURVE_REPLICATES`]).
    curve_series: BTreeMap<Slot, Stored>,
    failed: BTreeSet<Slot>,
    /// Realizations that reached the model-validity stop.
    validity_stops: BTreeSet<Slot>,
}

impl StudyAggregator {
    /// A new aggregator for a study whose factors are, in study (planner) order, the subgrade
    /// laws `laws` as (L2, L1 mm) pairs, the `fleets` and the `cases`. Errors on invalid
    /// criteria or duplicate factor values.
    pub fn new(
        criteria: Criteria,
        laws: Vec<(f64, f64)>,
        fleets: Vec<String>,
        cases: Vec<String>,
    ) -> Result<StudyAggregator> {
        criteria.validate("aggregate", "criteria")?;
        for (i, a) in laws.iter().enumerate() {
            if laws[..i].iter().any(|b| a.0.to_bits() == b.0.to_bits() && a.1.to_bits() == b.1.to_bits()) {
                return Err(Error::input("aggregate", "laws", format!("duplicate law {a:?}"), None));
            }
        }
        for (what, list) in [("fleets", &fleets), ("cases", &cases)] {
            for (i, a) in list.iter().enumerate() {
                if list[..i].contains(a) {
                    return Err(Error::input("aggregate", what, format!("duplicate {a:?}"), None));
                }
            }
        }
        Ok(StudyAggregator {
            criteria,
            laws,
            fleets,
            cases,
            grid: None,
            pending: BTreeMap::new(),
            pending_failed: BTreeMap::new(),
            scalars: BTreeMap::new(),
            curve_series: BTreeMap::new(),
            failed: BTreeSet::new(),
            validity_stops: BTreeSet::new(),
        })
    }

    fn slot(&self, key: &RealizationKey) -> Result<Slot> {
        let law = self
            .laws
            .iter()
            .position(|&(l2, l1)| l2.to_bits() == key.l2.to_bits() && l1.to_bits() == key.l1_mm.to_bits())
            .ok_or_else(|| {
                Error::input(
                    "aggregate",
                    "l2",
                    format!(
                        "realization {} has (L2, L1) = ({}, {} mm), not one of the study's laws {:?}",
                        key.id(),
                        key.l2,
                        key.l1_mm,
                        self.laws
                    ),
                    Some("aggregate only parts written by this study"),
                )
            })?;
        let fleet = self.fleets.iter().position(|f| *f == key.fleet).ok_or_else(|| {
            Error::input(
                "aggregate",
                "fleet",
                format!("realization {} has fleet {:?}, not one of {:?}", key.id(), key.fleet, self.fleets),
                Some("aggregate only parts written by this study"),
            )
        })?;
        let case = self.cases.iter().position(|c| *c == key.case).ok_or_else(|| {
            Error::input(
                "aggregate",
                "case",
                format!("realization {} has case {:?}, not one of {:?}", key.id(), key.case, self.cases),
                Some("aggregate only parts written by this study"),
            )
        })?;
        Ok((law, fleet, key.replicate, case))
    }

    fn check_new(&self, key: &RealizationKey, slot: &Slot) -> Result<()> {
        let (l, f, r, c) = *slot;
        let pending = self.pending.get(&(l, f, r)).is_some_and(|v| v.iter().any(|(pc, _)| *pc == c));
        if pending || self.scalars.contains_key(slot) || self.failed.contains(slot) {
            return Err(Error::numerical(
                "aggregate",
                format!("realization {} was added twice (duplicate part file?)", key.id()),
            ));
        }
        Ok(())
    }

    /// Adds a finished realization's history (rows in increment order, row 0 the initial
    /// state). Errors on an unknown key, a duplicate, an empty history or a pass grid that
    /// differs from the histories already added.
    pub fn add_history(&mut self, key: &RealizationKey, history: &[IncrementRecord]) -> Result<()> {
        let s = Series::from_history(history);
        self.add_series(key, s.increments, s.passes, s.rut_p95, s.fatigue_p95)
    }

    /// [`add_history`](Self::add_history) from the four columns the aggregation uses (as the
    /// `series` table stores them).
    pub fn add_series(
        &mut self,
        key: &RealizationKey,
        increments: Vec<u32>,
        passes: Vec<f64>,
        rut_p95: Vec<f64>,
        fatigue_p95: Vec<f64>,
    ) -> Result<()> {
        let slot = self.slot(key)?;
        self.check_new(key, &slot)?;
        let s = Series { increments, passes, rut_p95, fatigue_p95 };
        check_history(&key.id(), &s)?;
        if s.rut_p95.len() != s.passes.len() || s.fatigue_p95.len() != s.passes.len() {
            return Err(Error::numerical("aggregate", format!("{}: series of unequal lengths", key.id())));
        }
        match &self.grid {
            Some((first, g)) => {
                check_same_grid(first, g, &key.id(), &s)?;
                // The grid is the longest history's (a shorter one ended once its outputs were known).
                if s.passes.len() > g.passes.len() {
                    self.grid = Some((key.id(), s.clone()));
                }
            }
            None => self.grid = Some((key.id(), s.clone())),
        }
        let lives = self.criteria.crossings(&s.passes, &s.rut_p95, &s.fatigue_p95);
        let rep = (slot.0, slot.1, slot.2);
        self.pending
            .entry(rep)
            .or_default()
            .push((slot.3, Stored { lives, rut_p95: s.rut_p95, fatigue_p95: s.fatigue_p95 }));
        self.complete_if_done(rep);
        Ok(())
    }

    /// Records that a realization (added with its history) reached the model-validity stop;
    /// counted in the group's `validity_stops`.
    pub fn add_validity_stop(&mut self, key: &RealizationKey) -> Result<()> {
        let slot = self.slot(key)?;
        if !self.validity_stops.insert(slot) {
            return Err(Error::numerical("aggregate", format!("validity stop of {} added twice", key.id())));
        }
        Ok(())
    }

    /// Records a realization that ended in an error (it has no history; it is counted in
    /// `failed_realizations` and excluded from every statistic).
    pub fn add_failed(&mut self, key: &RealizationKey) -> Result<()> {
        let slot = self.slot(key)?;
        self.check_new(key, &slot)?;
        self.failed.insert(slot);
        let rep = (slot.0, slot.1, slot.2);
        *self.pending_failed.entry(rep).or_default() += 1;
        self.complete_if_done(rep);
        Ok(())
    }

    /// Once every case of replicate `rep` has arrived, computes its PLRF/SE and keeps only what
    /// the summaries and curves need.
    fn complete_if_done(&mut self, rep: ReplicateSlot) {
        let arrived = self.pending.get(&rep).map_or(0, Vec::len) + self.pending_failed.get(&rep).copied().unwrap_or(0);
        if arrived == self.cases.len() {
            self.complete(rep);
        }
    }

    fn complete(&mut self, rep: ReplicateSlot) {
        self.pending_failed.remove(&rep);
        let Some(mut members) = self.pending.remove(&rep) else { return };
        members.sort_by_key(|(c, _)| *c);
        let empty = Vec::new();
        let passes = self.grid.as_ref().map(|(_, g)| &g.passes).unwrap_or(&empty);
        let views: Vec<CaseView<'_>> = members
            .iter()
            .map(|(c, st)| CaseView {
                case: &self.cases[*c],
                passes: &passes[..st.rut_p95.len()],
                rut_p95: &st.rut_p95,
                fatigue_p95: &st.fatigue_p95,
                lives: st.lives,
            })
            .collect();
        let metrics = metrics_of_views(&self.criteria, &views);
        for ((c, st), m) in members.into_iter().zip(metrics) {
            let slot = (rep.0, rep.1, rep.2, c);
            self.scalars
                .insert(slot, Scalars { lives: m.lives, plrf_percent: m.plrf_percent, se_percent: m.se_percent });
            if rep.2 < CURVE_REPLICATES {
                self.curve_series.insert(slot, st);
            }
        }
    }

    /// Number of realizations added so far (with or without history).
    pub fn len(&self) -> usize {
        self.pending.values().map(Vec::len).sum::<usize>() + self.scalars.len() + self.failed.len()
    }

    /// True if nothing was added yet.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Computes the per-replicate metrics, the group summaries and the replicate bands.
    /// `realizations` is the plan's realization count, written to summary.json as is.
    /// Replicates with cases still missing (none, for a complete study) are completed with
    /// the cases they have.
    pub fn finish(mut self, study: &str, seed: u64, realizations: u64) -> Result<StudyAggregates> {
        let open: Vec<ReplicateSlot> = self.pending.keys().copied().collect();
        for rep in open {
            self.complete(rep);
        }
        let empty = Vec::new();
        let passes = self.grid.as_ref().map(|(_, g)| &g.passes).unwrap_or(&empty);
        let increments: Vec<u32> = self.grid.as_ref().map(|(_, g)| g.increments.clone()).unwrap_or_default();

        let mut groups = Vec::new();
        let mut replicate_metrics = Vec::new();
        let mut curves = Vec::new();
        for (li, &(l2, l1_mm)) in self.laws.iter().enumerate() {
            for (fi, fleet) in self.fleets.iter().enumerate() {
                for (ci, case) in self.cases.iter().enumerate() {
                    // Replicates of this group in increasing replicate number.
                    let members: Vec<(&Slot, &Scalars)> = self
                        .scalars
                        .range((li, fi, 0, 0)..=(li, fi, u32::MAX, usize::MAX))
                        .filter(|(s, _)| s.3 == ci)
                        .collect();
                    let failed = self
                        .failed
                        .range((li, fi, 0, 0)..=(li, fi, u32::MAX, usize::MAX))
                        .filter(|s| s.3 == ci)
                        .count() as u32;
                    let validity_stops = self
                        .validity_stops
                        .range((li, fi, 0, 0)..=(li, fi, u32::MAX, usize::MAX))
                        .filter(|s| s.3 == ci)
                        .count() as u32;
                    let (mut n_rut, mut n_fat) = (0u32, 0u32);
                    for (_, m) in &members {
                        match m.lives.failure.first() {
                            Some((_, FailureMode::Rut)) => n_rut += 1,
                            Some((_, FailureMode::Fatigue)) => n_fat += 1,
                            None => {}
                        }
                    }
                    let failure_mode = if n_rut + n_fat == 0 {
                        None
                    } else if n_rut >= n_fat {
                        Some(FailureMode::Rut)
                    } else {
                        Some(FailureMode::Fatigue)
                    };
                    let first = |c: &CriterionPasses| c.first().map(|(p, _)| p);
                    groups.push(GroupSummary {
                        l2,
                        l1_mm,
                        fleet: fleet.clone(),
                        case: case.clone(),
                        replicates: members.len() as u32,
                        failed_realizations: failed,
                        validity_stops,
                        failure_mode,
                        critical_passes: SummaryStats::from_options(
                            members.iter().map(|(_, m)| first(&m.lives.critical)),
                        )?,
                        failure_passes: SummaryStats::from_options(
                            members.iter().map(|(_, m)| first(&m.lives.failure)),
                        )?,
                        plrf_percent: SummaryStats::from_options(members.iter().map(|(_, m)| m.plrf_percent))?,
                        se_percent: SummaryStats::from_options(members.iter().map(|(_, m)| m.se_percent))?,
                    });
                    for (slot, m) in &members {
                        replicate_metrics.push(ReplicateMetrics {
                            key: RealizationKey {
                                case: case.clone(),
                                l2,
                                l1_mm,
                                fleet: fleet.clone(),
                                replicate: slot.2,
                            },
                            metrics: CaseMetrics {
                                case: case.clone(),
                                lives: m.lives,
                                plrf_percent: m.plrf_percent,
                                se_percent: m.se_percent,
                            },
                        });
                    }
                    let stored: Vec<&Stored> = self
                        .curve_series
                        .range((li, fi, 0, 0)..=(li, fi, u32::MAX, usize::MAX))
                        .filter(|(s, _)| s.3 == ci)
                        .map(|(_, st)| st)
                        .collect();
                    if !stored.is_empty() {
                        // The bands end where the first replicate's history does (ended once
                        // its outputs were known): every point drawn is over all replicates.
                        let rows = stored.iter().map(|s| s.rut_p95.len()).min().unwrap_or(0);
                        let mut points = Vec::with_capacity(rows);
                        let mut buf = Vec::with_capacity(stored.len());
                        for (k, (&inc, &p)) in increments.iter().zip(passes.iter()).take(rows).enumerate() {
                            buf.clear();
                            buf.extend(stored.iter().map(|s| s.rut_p95[k]));
                            let rut = band(&mut buf)?;
                            buf.clear();
                            buf.extend(stored.iter().map(|s| s.fatigue_p95[k]));
                            let fat = band(&mut buf)?;
                            points.push(CurvePoint { increment: inc, passes: p, rut_p95_mm: rut, fatigue_p95: fat });
                        }
                        curves.push(Curve {
                            l2,
                            l1_mm,
                            fleet: fleet.clone(),
                            case: case.clone(),
                            replicates: stored.len() as u32,
                            points,
                        });
                    }
                }
            }
        }
        Ok(StudyAggregates {
            summary: StudySummary { study: study.to_owned(), seed, realizations, groups },
            replicate_metrics,
            curves,
        })
    }
}

/// Median and 5–95 % band of non-empty `values` (reorders them).
fn band(values: &mut [f64]) -> Result<Band> {
    check_no_nan(values)?;
    values.sort_unstable_by(f64::total_cmp);
    Ok(Band {
        median: percentile_of_sorted(values, 0.5),
        p05: percentile_of_sorted(values, 0.05),
        p95: percentile_of_sorted(values, 0.95),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use approx::assert_abs_diff_eq;
    use proptest::prelude::*;

    // ---- percentiles ------------------------------------------------------------------------

    #[test]
    fn percentile_type7_matches_hand_values() {
        // Sorted [1, 2, 3, 4]: h = 3q. q = 0.5 → h = 1.5 → 2.5; q = 0.95 → h = 2.85 → 3.85;
        // q = 0.05 → h = 0.15 → 1.15; the ends are the min and max.
        let v = [4.0, 1.0, 3.0, 2.0];
        for (p, want) in [(50.0, 2.5), (95.0, 3.85), (5.0, 1.15), (0.0, 1.0), (100.0, 4.0)] {
            assert_abs_diff_eq!(percentile(&v, p).unwrap().unwrap(), want, epsilon = 1e-12);
        }
        // Sorted [0, 5, 10]: q = 0.25 → h = 0.5 → 2.5; q = 0.95 → h = 1.9 → 9.5.
        let v = [10.0, 0.0, 5.0];
        assert_abs_diff_eq!(percentile(&v, 25.0).unwrap().unwrap(), 2.5, epsilon = 1e-12);
        assert_abs_diff_eq!(percentile(&v, 95.0).unwrap().unwrap(), 9.5, epsilon = 1e-12);
        assert_eq!(percentile(&[7.0], 95.0).unwrap(), Some(7.0));
        assert_eq!(percentile(&[], 95.0).unwrap(), None);
        let mut empty: [f64; 0] = [];
        assert_eq!(percentile_select(&mut empty, 95.0).unwrap(), None);
    }

    #[test]
    fn percentile_is_bit_identical_to_numpy() {
        // np.percentile(a, q) with numpy 2.4 (default method "linear"), printed with repr().
        let a = [0.1, 0.7, 0.2, 0.35, 1e-3, 0.333, 0.9, 0.45, 0.123456789, 0.3];
        let numpy = [
            (5.0, 0.04555000000000001),
            (50.0, 0.3165),
            (95.0, 0.8099999999999998),
            (37.5, 0.2375),
            (99.9, 0.8982000000000003),
            (0.0, 0.001),
            (100.0, 0.9),
        ];
        for (q, want) in numpy {
            assert_eq!(percentile(&a, q).unwrap().unwrap().to_bits(), f64::to_bits(want), "q = {q}");
            let mut b = a;
            assert_eq!(percentile_select(&mut b, q).unwrap().unwrap().to_bits(), f64::to_bits(want));
        }
    }

    #[test]
    fn percentile_rejects_nan_and_bad_percent() {
        assert!(matches!(percentile(&[1.0, f64::NAN], 50.0), Err(Error::Numerical { .. })));
        assert!(matches!(percentile_select(&mut [1.0, f64::NAN], 50.0), Err(Error::Numerical { .. })));
        assert!(matches!(percentile(&[1.0], 0.95 * 200.0), Err(Error::Input { .. })));
        assert!(matches!(percentile(&[1.0], -1.0), Err(Error::Input { .. })));
        assert!(matches!(percentile(&[1.0], f64::NAN), Err(Error::Input { .. })));
    }

    proptest! {
        // A fixed seed unless PROPTEST_RNG_SEED is set (see tests/proptest_inputs.rs).
        #![proptest_config(proptest::test_runner::Config {
            rng_seed: if std::env::var_os("PROPTEST_RNG_SEED").is_some() {
                proptest::test_runner::Config::default().rng_seed
            } else {
                proptest::test_runner::RngSeed::Fixed(20261213)
            },
            failure_persistence: None,
            ..proptest::test_runner::Config::default()
        })]
        #[test]
        fn percentile_select_equals_sorted_definition(
            values in proptest::collection::vec(-1e3f64..1e3, 1..300),
            dup in 0usize..4,
            p in 0.0f64..=100.0,
        ) {
            // Duplicates exercise ties between order statistics.
            let mut v = values.clone();
            for k in 0..dup.min(v.len()) { let x = v[k]; v.push(x); }
            if dup == 3 { v.push(0.0); v.push(-0.0); }
            let sorted = percentile(&v, p).unwrap().unwrap();
            let mut w = v.clone();
            let selected = percentile_select(&mut w, p).unwrap().unwrap();
            prop_assert_eq!(sorted.to_bits(), selected.to_bits());
            for fixed in [5.0, 50.0, 95.0] {
                let mut w = v.clone();
                prop_assert_eq!(percentile(&v, fixed).unwrap().unwrap().to_bits(),
                                percentile_select(&mut w, fixed).unwrap().unwrap().to_bits());
            }
        }
    }

    // ---- crossings --------------------------------------------------------------------------

    #[test]
    fn value_at_horizon_takes_the_horizon_up_to_rounding() {
        let passes = [0.0, 1.0, 2.0];
        let v = [0.0, 10.0, 30.0];
        assert_eq!(value_at_horizon(&passes, &v, 1.5), Some(20.0));
        assert_eq!(value_at_horizon(&passes, &v, 2.0 * (1.0 + 1e-12)), Some(30.0));
        assert_eq!(value_at_horizon(&passes, &v, 2.1), None);
    }

    #[test]
    fn first_crossing_and_value_at_interpolate_linearly() {
        let p = [0.0, 100.0, 200.0, 300.0];
        let v = [0.0, 4.0, 12.0, 20.0];
        // 10 lies between 4 (100) and 12 (200): 100 + 6/8·100 = 175.
        assert_abs_diff_eq!(first_crossing(&p, &v, 10.0).unwrap(), 175.0, epsilon = 1e-12);
        assert_abs_diff_eq!(first_crossing(&p, &v, 20.0).unwrap(), 300.0, epsilon = 1e-12);
        assert_eq!(first_crossing(&p, &v, 0.0), Some(0.0));
        assert_eq!(first_crossing(&p, &v, 20.5), None);
        assert_abs_diff_eq!(value_at(&p, &v, 150.0).unwrap(), 8.0, epsilon = 1e-12);
        assert_abs_diff_eq!(value_at(&p, &v, 300.0).unwrap(), 20.0, epsilon = 1e-12);
        assert_abs_diff_eq!(value_at(&p, &v, 0.0).unwrap(), 0.0, epsilon = 1e-12);
        assert_eq!(value_at(&p, &v, 300.0001), None);
        assert_eq!(value_at(&p, &v, -1.0), None);
        assert_eq!(value_at(&[], &[], 0.0), None);
        // The value at a crossing is the threshold.
        let c = first_crossing(&p, &v, 13.0).unwrap();
        assert_abs_diff_eq!(value_at(&p, &v, c).unwrap(), 13.0, epsilon = 1e-12);
    }

    // ---- Student t --------------------------------------------------------------------------

    #[test]
    fn student_t_quantile_matches_tables_and_closed_forms() {
        // Two-sided 95 % critical values (any statistics table, to 3 decimals).
        for (dof, table) in [(1.0, 12.706), (2.0, 4.303), (5.0, 2.571), (9.0, 2.262), (30.0, 2.042), (120.0, 1.980)] {
            let t = student_t_quantile(0.975, dof).unwrap();
            assert_abs_diff_eq!(t, table, epsilon = 5e-4);
        }
        // Closed forms: ν = 1 (Cauchy) t = tan(π(p − ½)); ν = 2 t = (2p − 1)/√(2p(1 − p));
        // ν = 4 t = 2·√(cos(⅓·acos √α)/√α − 1), α = 4p(1 − p).
        for p in [0.6, 0.9, 0.975, 0.995, 0.9999] {
            let cauchy = (std::f64::consts::PI * (p - 0.5)).tan();
            assert_abs_diff_eq!(student_t_quantile(p, 1.0).unwrap(), cauchy, epsilon = 1e-10 * cauchy);
            let two = (2.0 * p - 1.0) / (2.0 * p * (1.0 - p)).sqrt();
            assert_abs_diff_eq!(student_t_quantile(p, 2.0).unwrap(), two, epsilon = 1e-11 * two);
            let alpha = 4.0 * p * (1.0 - p);
            let four = 2.0 * ((alpha.sqrt().acos() / 3.0).cos() / alpha.sqrt() - 1.0).sqrt();
            assert_abs_diff_eq!(student_t_quantile(p, 4.0).unwrap(), four, epsilon = 1e-10 * four);
            // Symmetry.
            assert_abs_diff_eq!(student_t_quantile(1.0 - p, 4.0).unwrap(), -four, epsilon = 1e-10 * four);
        }
        assert_eq!(student_t_quantile(0.5, 3.0), Some(0.0));
        assert_eq!(student_t_quantile(1.0, 3.0), None);
        assert_eq!(student_t_quantile(0.9, 0.0), None);
    }

    #[test]
    fn student_t_quantile_tends_to_the_normal() {
        // Cornish–Fisher: t_p(ν) = z + (z³ + z)/(4ν) + (5z⁵ + 16z³ + 3z)/(96ν²) + O(ν⁻³),
        // z = Φ⁻¹(0.975) = 1.959963984540054.
        let z: f64 = 1.959963984540054;
        for dof in [1e3, 1e4, 1e6] {
            let cf =
                z + (z.powi(3) + z) / (4.0 * dof) + (5.0 * z.powi(5) + 16.0 * z.powi(3) + 3.0 * z) / (96.0 * dof * dof);
            assert_abs_diff_eq!(student_t_quantile(0.975, dof).unwrap(), cf, epsilon = 1e-8);
        }
    }

    #[test]
    fn student_t_cdf_inverts_the_quantile_and_matches_cauchy() {
        for t in [-30.0, -2.0, -0.3, 0.0, 0.7, 5.0, 100.0] {
            let cauchy = 0.5 + f64::atan(t) / std::f64::consts::PI;
            assert_abs_diff_eq!(student_t_cdf(t, 1.0).unwrap(), cauchy, epsilon = 1e-14);
        }
        for dof in [0.5, 1.0, 2.5, 3.0, 7.0, 50.0, 1e5] {
            for p in [0.001, 0.05, 0.3, 0.75, 0.975, 0.999999] {
                let t = student_t_quantile(p, dof).unwrap();
                assert_abs_diff_eq!(student_t_cdf(t, dof).unwrap(), p, epsilon = 1e-12);
            }
        }
    }

    // ---- summary statistics -----------------------------------------------------------------

    #[test]
    fn summary_stats_of_one_to_four() {
        let s = SummaryStats::from_values(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!(s.n, 4);
        assert_abs_diff_eq!(s.mean.unwrap(), 2.5, epsilon = 1e-12);
        assert_abs_diff_eq!(s.median.unwrap(), 2.5, epsilon = 1e-12);
        assert_abs_diff_eq!(s.p05.unwrap(), 1.15, epsilon = 1e-12);
        assert_abs_diff_eq!(s.p95.unwrap(), 3.85, epsilon = 1e-12);
        // Type 7: h = 3q, so q25 = x₀ + 0.75·(x₁ − x₀) = 1.75 and q75 = x₂ + 0.25·(x₃ − x₂) = 3.25
        // (numpy.percentile([1, 2, 3, 4], [25, 75]) = [1.75, 3.25]).
        assert_abs_diff_eq!(s.q25.unwrap(), 1.75, epsilon = 1e-12);
        assert_abs_diff_eq!(s.q75.unwrap(), 3.25, epsilon = 1e-12);
        // sd = √(5/3); t₀.₉₇₅,₃ = 3.182 (table; 3.18245 to 5 decimals).
        let half = 3.182446305 * (5.0f64 / 3.0).sqrt() / 2.0;
        let [lo, hi] = s.ci95.unwrap();
        assert_abs_diff_eq!(lo, 2.5 - half, epsilon = 1e-8);
        assert_abs_diff_eq!(hi, 2.5 + half, epsilon = 1e-8);
    }

    #[test]
    fn summary_stats_serialise_exactly() {
        let s = SummaryStats::from_options([None, Some(3.0), None]).unwrap();
        assert_eq!(
            serde_json::to_string(&s).unwrap(),
            r#"{"mean":3.0,"median":3.0,"p05":3.0,"q25":3.0,"q75":3.0,"p95":3.0,"ci95":null,"n":1}"#
        );
        let s = SummaryStats::from_options([None, None]).unwrap();
        assert_eq!(
            serde_json::to_string(&s).unwrap(),
            r#"{"mean":null,"median":null,"p05":null,"q25":null,"q75":null,"p95":null,"ci95":null,"n":0}"#
        );
        let s = SummaryStats::from_values(&[2.0, 2.0]).unwrap();
        assert_eq!(
            serde_json::to_string(&s).unwrap(),
            r#"{"mean":2.0,"median":2.0,"p05":2.0,"q25":2.0,"q75":2.0,"p95":2.0,"ci95":[2.0,2.0],"n":2}"#
        );
        let back: SummaryStats = serde_json::from_str(&serde_json::to_string(&s).unwrap()).unwrap();
        assert_eq!(back, s);
        assert!(SummaryStats::from_values(&[1.0, f64::INFINITY]).is_err());
    }

    // ---- criteria, PLRF, SE: a three-replicate example worked by hand ---------------------

    const GRID: [f64; 5] = [0.0, 1000.0, 2000.0, 3000.0, 4000.0];

    fn history(rut: [f64; 5], fatigue: [f64; 5]) -> Vec<IncrementRecord> {
        (0..5)
            .map(|i| IncrementRecord {
                increment: i as u32,
                passes: GRID[i],
                years: i as f64 / 12.0,
                air_temperature_c: 10.0,
                rut_mean_mm: 0.5 * rut[i],
                rut_p95_mm: rut[i],
                rut_max_mm: 1.5 * rut[i],
                rut_asphalt_mean_mm: 0.25 * rut[i],
                rut_subgrade_mean_mm: 0.25 * rut[i],
                fatigue_mean: 0.5 * fatigue[i],
                fatigue_p95: fatigue[i],
                fatigue_max: 1.5 * fatigue[i],
                iri_mm_per_m: 3.0,
                modulus_ratio_mean: 1.0,
                liftoff_events: 0,
            })
            .collect()
    }

    fn key(case: &str, replicate: u32) -> RealizationKey {
        RealizationKey { case: case.into(), l2: 3.5, l1_mm: 4.63e6, fleet: "minor-road".into(), replicate }
    }

    const Z: [f64; 5] = [0.0; 5];

    /// The hand-worked study: replicate 0 (reference fails by rut), replicate 1 (by fatigue;
    /// case 2 errored), replicate 2 (reference does not fail; baseline never critical).
    fn example() -> Vec<(RealizationKey, Option<Vec<IncrementRecord>>)> {
        vec![
            (key("0", 0), Some(history([0., 3., 6., 9., 12.], [0., 0.05, 0.1, 0.15, 0.2]))),
            (key("1", 0), Some(history([0., 4., 8., 12., 16.], [0., 0.2, 0.4, 0.6, 0.8]))),
            (key("2", 0), Some(history([0., 5., 10., 15., 20.], [0., 0.1, 0.3, 0.6, 1.2]))),
            (key("3", 0), Some(history([0., 6., 12., 18., 24.], [0., 0.1, 0.2, 0.3, 0.4]))),
            (key("0", 1), Some(history([0., 2., 4., 6., 8.], [0., 0.2, 0.4, 0.6, 0.8]))),
            (key("1", 1), Some(history([0., 1., 2., 3., 4.], [0., 0.3, 0.6, 0.9, 1.2]))),
            (key("2", 1), None),
            (key("3", 1), Some(history([0., 2., 4., 6., 8.], [0., 0.4, 0.8, 1.2, 1.6]))),
            (key("0", 2), Some(history([0., 1., 2., 3., 4.], Z))),
            (key("1", 2), Some(history([0., 3., 6., 9., 11.], Z))),
            (key("2", 2), Some(history([0., 1., 2., 3., 4.], [0., 0.1, 0.2, 0.3, 0.4]))),
            (key("3", 2), Some(history([0., 2., 4., 6., 8.], [0., 0.1, 0.2, 0.3, 0.6]))),
        ]
    }

    /// The aggregator of [`example`] with its realizations added in `order`.
    fn fed(order: &[usize]) -> StudyAggregator {
        let ex = example();
        let mut agg = StudyAggregator::new(
            Criteria::default(),
            vec![(3.5, 4.63e6)],
            vec!["minor-road".into()],
            vec!["0".into(), "1".into(), "2".into(), "3".into()],
        )
        .unwrap();
        for &i in order {
            match &ex[i].1 {
                Some(h) => agg.add_history(&ex[i].0, h).unwrap(),
                None => agg.add_failed(&ex[i].0).unwrap(),
            }
        }
        agg
    }

    fn aggregate(order: &[usize]) -> StudyAggregates {
        fed(order).finish("hand", 7, 12).unwrap()
    }

    #[test]
    fn validity_stops_are_counted_per_group_once() {
        let mut agg = fed(&(0..example().len()).collect::<Vec<_>>());
        agg.add_validity_stop(&key("3", 0)).unwrap();
        agg.add_validity_stop(&key("3", 2)).unwrap();
        agg.add_validity_stop(&key("1", 1)).unwrap();
        assert!(agg.add_validity_stop(&key("3", 0)).is_err(), "a duplicate is an error");
        let out = agg.finish("hand", 7, 12).unwrap();
        let stops: Vec<u32> = out.summary.groups.iter().map(|g| g.validity_stops).collect();
        assert_eq!(stops, vec![0, 1, 0, 2]);
    }

    #[test]
    fn criteria_lives_of_hand_histories() {
        let c = Criteria::default();
        let ex = example();
        // Case 2, replicate 0: rut reaches 10 exactly at 2000; fatigue 0.5 at 2000 + 2/3·1000;
        // failure: rut 20 at 4000, fatigue 1.0 at 3000 + (0.4/0.6)·1000 = 3666.67.
        let l = c.lives(ex[2].1.as_ref().unwrap());
        assert_abs_diff_eq!(l.critical.rut.unwrap(), 2000.0, epsilon = 1e-9);
        assert_abs_diff_eq!(l.critical.fatigue.unwrap(), 2000.0 + 2000.0 / 3.0, epsilon = 1e-9);
        assert_abs_diff_eq!(l.failure.rut.unwrap(), 4000.0, epsilon = 1e-9);
        assert_abs_diff_eq!(l.failure.fatigue.unwrap(), 3000.0 + 4000.0 / 6.0, epsilon = 1e-9);
        assert_eq!(l.failure.first().unwrap().1, FailureMode::Fatigue);
        // Case 0, replicate 0: critical rut 10 at 3000 + 1/3·1000; nothing else.
        let l = c.lives(ex[0].1.as_ref().unwrap());
        assert_abs_diff_eq!(l.critical.rut.unwrap(), 3000.0 + 1000.0 / 3.0, epsilon = 1e-9);
        assert_eq!((l.critical.fatigue, l.failure.rut, l.failure.fatigue), (None, None, None));
        assert_eq!(c.critical_passes(ex[0].1.as_ref().unwrap()), l.critical);
        assert_eq!(c.failure_passes(ex[0].1.as_ref().unwrap()), l.failure);
    }

    #[test]
    fn eq18_eq19_replicate_metrics_by_hand() {
        let ex = example();
        let cases: Vec<(&str, &[IncrementRecord])> =
            ex[0..4].iter().map(|(k, h)| (k.case.as_str(), h.as_deref().unwrap())).collect();
        let m = replicate_metrics(&Criteria::default(), &cases).unwrap();
        let n0 = 10000.0 / 3.0;
        // PLRF: case 1 critical at 2500 (rut and fatigue tie), case 2 at 2000, case 3 at
        // 1000 + 4/6·1000.
        assert_eq!(m[0].plrf_percent, None);
        assert_abs_diff_eq!(m[1].plrf_percent.unwrap(), (n0 - 2500.0) / n0 * 100.0, epsilon = 1e-9);
        assert_abs_diff_eq!(m[1].plrf_percent.unwrap(), 25.0, epsilon = 1e-9);
        assert_abs_diff_eq!(m[2].plrf_percent.unwrap(), 40.0, epsilon = 1e-9);
        assert_abs_diff_eq!(m[3].plrf_percent.unwrap(), 50.0, epsilon = 1e-9);
        // SE: case 3 fails by rut (20 mm) at N3f = 3000 + 1/3·1000; there case 0 has 10 mm,
        // case 1 13.33 mm and case 2 16.67 mm.
        assert_abs_diff_eq!(m[0].se_percent.unwrap(), 50.0, epsilon = 1e-9);
        assert_abs_diff_eq!(m[1].se_percent.unwrap(), 100.0 / 3.0, epsilon = 1e-9);
        assert_abs_diff_eq!(m[2].se_percent.unwrap(), 100.0 / 6.0, epsilon = 1e-9);
        assert_eq!(m[3].se_percent, None);

        // Replicate 1 without case 2: case 3 fails by fatigue at 2500, where case 0 has 0.5 and
        // case 1 0.75; N0 = 2500, case 1 critical at 1000 + 2/3·1000, case 3 at 1250.
        let cases: Vec<(&str, &[IncrementRecord])> =
            [4, 5, 7].iter().map(|&i| (ex[i].0.case.as_str(), ex[i].1.as_deref().unwrap())).collect();
        let m = replicate_metrics(&Criteria::default(), &cases).unwrap();
        assert_eq!(m.len(), 3);
        assert_abs_diff_eq!(m[0].se_percent.unwrap(), 50.0, epsilon = 1e-9);
        assert_abs_diff_eq!(m[1].se_percent.unwrap(), 25.0, epsilon = 1e-9);
        assert_abs_diff_eq!(m[1].plrf_percent.unwrap(), 100.0 / 3.0, epsilon = 1e-9);
        assert_abs_diff_eq!(m[2].plrf_percent.unwrap(), 50.0, epsilon = 1e-9);

        // Replicate 2: reference never fails, baseline never critical → all undefined.
        let cases: Vec<(&str, &[IncrementRecord])> =
            ex[8..12].iter().map(|(k, h)| (k.case.as_str(), h.as_deref().unwrap())).collect();
        let m = replicate_metrics(&Criteria::default(), &cases).unwrap();
        assert!(m.iter().all(|c| c.plrf_percent.is_none() && c.se_percent.is_none()));
        assert_abs_diff_eq!(m[1].lives.critical.rut.unwrap(), 3500.0, epsilon = 1e-9);
    }

    #[test]
    fn eq18_eq19_direct() {
        assert_abs_diff_eq!(plrf_percent(Some(1000.0), Some(333.0)).unwrap(), 66.7, epsilon = 1e-12);
        assert_eq!(plrf_percent(None, Some(1.0)), None);
        assert_eq!(plrf_percent(Some(1.0), None), None);
        assert_eq!(plrf_percent(Some(0.0), Some(0.0)), None);
        assert_abs_diff_eq!(se_percent(20.0, 7.38).unwrap(), 63.1, epsilon = 1e-12);
        assert_eq!(se_percent(0.0, 1.0), None);
    }

    #[test]
    fn group_summary_of_hand_example() {
        let out = aggregate(&(0..12).collect::<Vec<_>>());
        let g = &out.summary.groups;
        assert_eq!(g.len(), 4);
        assert_eq!(g.iter().map(|g| g.case.as_str()).collect::<Vec<_>>(), ["0", "1", "2", "3"]);
        // Case "0": never fails; SE 50, 50; critical 3333.33, 2500.
        assert_eq!(g[0].failure_mode, None);
        assert_eq!(g[0].plrf_percent.n, 0);
        assert_eq!(g[0].se_percent.n, 2);
        assert_abs_diff_eq!(g[0].se_percent.mean.unwrap(), 50.0, epsilon = 1e-9);
        assert_abs_diff_eq!(g[0].critical_passes.mean.unwrap(), (10000.0 / 3.0 + 2500.0) / 2.0, epsilon = 1e-9);
        // Case "1": PLRF 25, 33.33 → mean 29.17; critical 2500, 1666.67, 3500 → median 2500;
        // one fatigue failure (3333.33), so n = 1 and no CI.
        assert_abs_diff_eq!(g[1].plrf_percent.mean.unwrap(), (25.0 + 100.0 / 3.0) / 2.0, epsilon = 1e-9);
        assert_abs_diff_eq!(g[1].critical_passes.median.unwrap(), 2500.0, epsilon = 1e-9);
        assert_abs_diff_eq!(g[1].critical_passes.mean.unwrap(), (2500.0 + 5000.0 / 3.0 + 3500.0) / 3.0, epsilon = 1e-9);
        assert_eq!(g[1].failure_mode, Some(FailureMode::Fatigue));
        assert_eq!(g[1].failure_passes.n, 1);
        assert_eq!(g[1].failure_passes.ci95, None);
        // CI of SE {33.33, 25}: mean 29.17, sd = 8.33/√2, t₀.₉₇₅,₁ = 12.706.
        let sd = (100.0 / 3.0 - 25.0) / 2f64.sqrt();
        let [lo, hi] = g[1].se_percent.ci95.unwrap();
        assert_abs_diff_eq!(hi - lo, 2.0 * 12.7062047362 * sd / 2f64.sqrt(), epsilon = 1e-6);
        // Case "2": one errored realization, two replicates; fails by fatigue once.
        assert_eq!((g[2].replicates, g[2].failed_realizations), (2, 1));
        assert_eq!(g[2].failure_mode, Some(FailureMode::Fatigue));
        assert_eq!(g[2].plrf_percent.n, 1);
        assert_abs_diff_eq!(g[2].plrf_percent.mean.unwrap(), 40.0, epsilon = 1e-9);
        // Case "3": one rut failure, one fatigue failure → tie → rut. PLRF 50, 50: CI [50, 50].
        assert_eq!(g[3].failure_mode, Some(FailureMode::Rut));
        assert_eq!(g[3].failure_passes.n, 2);
        assert_eq!(g[3].se_percent.n, 0);
        let [lo, hi] = g[3].plrf_percent.ci95.unwrap();
        assert_abs_diff_eq!(lo, 50.0, epsilon = 1e-9);
        assert_abs_diff_eq!(hi, 50.0, epsilon = 1e-9);

        // Replicate metrics: group order, then replicate; 11 realizations with history.
        assert_eq!(out.replicate_metrics.len(), 11);
        assert_eq!(out.replicate_metrics[0].key, key("0", 0));
        assert_eq!(out.replicate_metrics[3].key, key("1", 0));

        // Curves: case 0 at the last increment, rut 12, 8, 4 → median 8, p05 4.4, p95 11.6.
        let c0 = &out.curves[0];
        assert_eq!((c0.case.as_str(), c0.replicates, c0.points.len()), ("0", 3, 5));
        let last = c0.points[4];
        assert_eq!((last.increment, last.passes), (4, 4000.0));
        assert_abs_diff_eq!(last.rut_p95_mm.median, 8.0, epsilon = 1e-12);
        assert_abs_diff_eq!(last.rut_p95_mm.p05, 4.4, epsilon = 1e-12);
        assert_abs_diff_eq!(last.rut_p95_mm.p95, 11.6, epsilon = 1e-12);
        assert_abs_diff_eq!(last.fatigue_p95.median, 0.2, epsilon = 1e-12);
    }

    #[test]
    fn aggregation_does_not_depend_on_arrival_order() {
        let a = aggregate(&(0..12).collect::<Vec<_>>());
        let b = aggregate(&[11, 3, 7, 0, 5, 9, 1, 10, 2, 6, 8, 4]);
        assert_eq!(a, b);
        let ja = a.summary.to_json_pretty().unwrap();
        assert_eq!(ja, b.summary.to_json_pretty().unwrap());
        assert!(ja.ends_with("}\n"));
    }

    /// A complete replicate's series are released at once (only scalars stay), and the curves
    /// of a group with more than CURVE_REPLICATES replicates are the exact bands of replicates
    /// 0 … CURVE_REPLICATES − 1, computed here by hand from the same values.
    #[test]
    fn streaming_releases_complete_replicates_and_bounds_the_curve_store() {
        let n = CURVE_REPLICATES + 50;
        let mut agg = StudyAggregator::new(
            Criteria::default(),
            vec![(3.5, 4.63e6)],
            vec!["minor-road".into()],
            vec!["0".into(), "3".into()],
        )
        .unwrap();
        // Replicate r's rut grows at rate 1 + (r·7919 mod 1000)/1000 per increment.
        let rate = |r: u32| 1.0 + f64::from((r * 7919) % 1000) / 1000.0;
        for r in (0..n).rev() {
            let k = rate(r);
            agg.add_history(&key("0", r), &history([0., k, 2. * k, 3. * k, 4. * k], Z)).unwrap();
            assert_eq!(agg.pending.len(), 1, "replicate {r} waits for its second case");
            agg.add_history(&key("3", r), &history([0., 2. * k, 4. * k, 6. * k, 8. * k], Z)).unwrap();
            assert!(agg.pending.is_empty(), "replicate {r} is complete");
        }
        assert_eq!(agg.len(), 2 * n as usize);
        assert_eq!(agg.curve_series.len(), 2 * CURVE_REPLICATES as usize);
        let out = agg.finish("big", 1, 2 * u64::from(n)).unwrap();
        // Scalars are over every replicate; curves over the first CURVE_REPLICATES.
        assert_eq!(out.summary.groups[0].replicates, n);
        assert_eq!(out.replicate_metrics.len(), 2 * n as usize);
        assert_eq!(out.curves[0].replicates, CURVE_REPLICATES);
        let mut last: Vec<f64> = (0..CURVE_REPLICATES).map(|r| 4. * rate(r)).collect();
        last.sort_by(f64::total_cmp);
        let p = |q: f64| {
            let h = (last.len() - 1) as f64 * q;
            let j = h.floor() as usize;
            last[j] + (h - j as f64) * (last[j + 1] - last[j])
        };
        let band = out.curves[0].points[4].rut_p95_mm;
        assert!((band.median - p(0.5)).abs() < 1e-12 && (band.p95 - p(0.95)).abs() < 1e-12, "{band:?}");
    }

    #[test]
    fn summary_json_has_the_documented_shape() {
        let out = aggregate(&(0..12).collect::<Vec<_>>());
        let v: serde_json::Value = serde_json::from_str(&out.summary.to_json_pretty().unwrap()).unwrap();
        for f in ["study", "seed", "realizations", "groups"] {
            assert!(v.get(f).is_some(), "{f}");
        }
        let g = &v["groups"][3];
        for f in
            ["l2", "fleet", "case", "failure_mode", "critical_passes", "failure_passes", "plrf_percent", "se_percent"]
        {
            assert!(g.get(f).is_some(), "{f}");
        }
        assert_eq!(g["failure_mode"], "rut");
        assert_eq!(v["groups"][0]["failure_mode"], serde_json::Value::Null);
        let stats = g["plrf_percent"].as_object().unwrap();
        assert_eq!(
            stats.keys().cloned().collect::<Vec<_>>(),
            ["ci95", "mean", "median", "n", "p05", "p95", "q25", "q75"]
        );
        assert_eq!(g["plrf_percent"]["ci95"].as_array().unwrap().len(), 2);
        assert_eq!(g["se_percent"]["mean"], serde_json::Value::Null);
        // Reads back (serde_json's default float parser may differ in the last ulp, so compare
        // the structure and one value with a tolerance).
        let back: StudySummary = serde_json::from_value(v).unwrap();
        assert_eq!(back.groups.len(), out.summary.groups.len());
        assert_abs_diff_eq!(back.groups[3].critical_passes.median.unwrap(), 5000.0 / 3.0, epsilon = 1e-9);
    }

    #[test]
    fn aggregator_rejects_unknown_duplicate_and_mismatched_grids() {
        let mut agg = StudyAggregator::new(
            Criteria::default(),
            vec![(3.5, 4.63e6)],
            vec!["minor-road".into()],
            vec!["0".into(), "3".into()],
        )
        .unwrap();
        let h = history([0., 1., 2., 3., 4.], Z);
        agg.add_history(&key("0", 0), &h).unwrap();
        assert!(agg.add_history(&key("0", 0), &h).is_err());
        assert!(agg.add_failed(&key("0", 0)).is_err());
        assert!(matches!(agg.add_history(&key("9", 0), &h), Err(Error::Input { .. })));
        let mut other = key("3", 0);
        other.l2 = 1.0;
        assert!(matches!(agg.add_history(&other, &h), Err(Error::Input { .. })));
        let mut shifted = h.clone();
        shifted[2].passes = 2500.0;
        assert!(agg.add_history(&key("3", 0), &shifted).is_err());
        assert!(agg.add_history(&key("3", 0), &[]).is_err());
        let mut nan = h.clone();
        nan[1].fatigue_p95 = f64::NAN;
        assert!(matches!(agg.add_history(&key("3", 0), &nan), Err(Error::Numerical { .. })));
        assert_eq!(agg.len(), 1);
        // A prefix of the grid is accepted (a realization that ended once its outputs were
        // known), a shifted prefix is not.
        let mut shifted_prefix = h[..3].to_vec();
        shifted_prefix[2].passes = 2500.0;
        assert!(agg.add_history(&key("3", 0), &shifted_prefix).is_err());
        agg.add_history(&key("3", 0), &h[..4]).unwrap();
        assert_eq!(agg.len(), 2);
        assert!(StudyAggregator::new(Criteria::default(), vec![], vec![], vec!["0".into(), "0".into()]).is_err());
    }

    #[test]
    fn criteria_defaults_serde_and_validation() {
        // Integers are accepted where floats are expected (`percentile = 95`).
        let c: Criteria = toml::from_str("percentile = 95\ncritical_rut_mm = 12").unwrap();
        assert_eq!(c, Criteria { critical_rut_mm: 12.0, ..Criteria::default() });
        assert!(toml::from_str::<Criteria>("critical_rut = 12.0").is_err());
        let d = Criteria::default();
        assert_eq!(
            (d.percentile, d.critical_rut_mm, d.critical_fatigue, d.failure_rut_mm, d.failure_fatigue),
            (95.0, 10.0, 0.5, 20.0, 1.0)
        );
        assert_eq!((d.baseline_case.as_str(), d.reference_case.as_str()), ("0", "3"));
        d.validate("study.toml", "criteria").unwrap();
        let bad = Criteria { percentile: 0.0, failure_rut_mm: 5.0, critical_fatigue: f64::NAN, ..d };
        let msg = bad.validate("study.toml", "criteria").unwrap_err().to_string();
        assert!(
            msg.contains("criteria.percentile")
                && msg.contains("criteria.failure_rut_mm")
                && msg.contains("criteria.critical_fatigue"),
            "{msg}"
        );
    }
}
