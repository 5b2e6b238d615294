//! Quantities of interest of one design point: per case and replicate, read back from the
//! point's results directory (the `realizations` parts and `replicate_metrics.parquet` the
//! ordinary runner and aggregator wrote), each marked known, censored or missing.
//!
//! ## Censoring
//!
//! A life not reached by the last pass count the realization ran to (its `passes`: the horizon,
//! or — with `output.curves = "to-outputs"` — where its lives and the other outputs were known,
//! so no life it needs is censored there) is **censored** at that count — a lower bound, not a
//! value. So is every quantity computed from it: PLRF (Eq 18) when the case or the baseline is
//! not critical, SE (Eq 19) when the reference case does not fail. The censoring count is read
//! from the realization, so a horizon that runs on (a larger `passes`) needs nothing here.
//! Two outputs are defined whatever the censoring, up to a pass count τ every realization
//! reached:
//!
//! * the **restricted life** `min(N, τ)` with τ the censoring bound — `traffic.max_horizon_passes`
//!   when the horizon extends on demand (every realization then either reaches its lives or runs
//!   to it), else `traffic.horizon_passes`: its mean over the replicates is the restricted mean
//!   survival time up to τ (Royston & Parmar 2013, BMC Med. Res. Methodol. 13:152; with every
//!   censoring count ≥ τ the Kaplan–Meier area up to τ is this plain mean);
//! * the **failure indicator** `1{N ≤ n}`: its mean is the probability of failure by n passes
//!   (the Kaplan–Meier estimate, again, when every realization reached n). `p_critical` and
//!   `p_failure` take n = `traffic.horizon_passes`, with or without an extension (the design
//!   horizon; `sensitivity.at_passes` adds other counts).
//!
//! A realization that stopped before τ (or n) without the life is censored for these too.

use std::collections::BTreeMap;
use std::path::Path;

use crate::aggregate::value_at_horizon;
use crate::store::{self, RealizationRow, ReplicateMetricsRow, SeriesRow};
use crate::study::plan;
use crate::study::spec::StudyPlan;
use crate::Result;

/// One replicate's value of an output.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Obs {
    /// Known.
    Value(f64),
    /// Censored: a life not reached, or a quantity that needs one. Holds the pass count the
    /// realization reached (a lower bound of the life), NaN where no bound is kept.
    Censored(f64),
    /// Not available: the realization failed, or the quantity does not exist for this case
    /// (the baseline's own PLRF, the reference's own SE).
    Missing,
}

impl Obs {
    /// The value, if known.
    pub fn value(self) -> Option<f64> {
        match self {
            Obs::Value(v) => Some(v),
            _ => None,
        }
    }
}

/// (name, unit, meaning) of every quantity of interest.
pub const QOIS: &[(&str, &str, &str)] = &[
    (
        "plrf_percent",
        "%",
        "Pavement Life Reduction Factor (Eq 18) of the replicate; censored when a critical life it needs is",
    ),
    ("se_percent", "%", "Simulation Error (Eq 19) of the replicate; censored when the reference case does not fail"),
    ("critical_passes", "passes", "passes to critical conditions; censored where not reached"),
    ("failure_passes", "passes", "passes to failure; censored where not reached"),
    (
        "critical_rmst_passes",
        "passes",
        "restricted critical life min(N, τ), τ = traffic.max_horizon_passes if set, else the horizon: its mean is the restricted mean life up to τ",
    ),
    (
        "failure_rmst_passes",
        "passes",
        "restricted failure life min(N, τ), τ = traffic.max_horizon_passes if set, else the horizon: its mean is the restricted mean life up to τ",
    ),
    ("p_critical", "", "1 if critical by the horizon, else 0 (its mean is the probability)"),
    ("p_failure", "", "1 if failed by the horizon, else 0 (its mean is the probability of failure)"),
    ("fatigue_failure_share", "", "1 if the replicate fails by fatigue first by the end of the run, else 0"),
    ("rut_p95_mm", "mm", "95th-percentile rut at the end of the run (horizon or model-validity stop)"),
    ("fatigue_p95", "", "95th-percentile Miner fatigue damage at the end of the run"),
    ("iri_mm_per_m", "mm/m", "IRI of the profile at the end of the run"),
];

/// The outputs of [`QOIS`] defined at the end of the run (the horizon): a study that asks for
/// one runs every realization to the horizon (`output.curves = "to-horizon"`).
pub const END_OF_RUN: &[&str] = &["rut_p95_mm", "fatigue_p95", "iri_mm_per_m"];

/// Which of `outputs` (`None`: every output of [`QOIS`]) are end-of-run values ([`END_OF_RUN`]).
pub fn end_of_run(outputs: Option<&[String]>) -> Vec<String> {
    END_OF_RUN.iter().filter(|e| outputs.is_none_or(|o| o.iter().any(|x| x == *e))).map(|e| (*e).to_owned()).collect()
}

/// Derived quantities history-matching targets may compare (read with the law filter of
/// [`point_values_of_law`]; not sensitivity outputs).
pub const DERIVED: &[(&str, &str, &str)] = &[
    (
        "failure_after_critical_passes",
        "passes",
        "passes from critical to failure conditions; censored (at the count reached minus the critical life) where failure is not reached",
    ),
    ("p_fatigue_failure", "", "1 if the 95th-percentile fatigue reached the failure damage by the horizon, else 0"),
    ("rut_p95_at_failure_mm", "mm", "95th-percentile rut at the failure life; censored where failure is not reached"),
    ("fatigue_p95_at_failure", "", "95th-percentile fatigue damage at the failure life; censored where failure is not reached"),
];

/// Values of one point: `values[(case, output)][replicate]`.
pub type PointValues = BTreeMap<(String, String), Vec<Obs>>;

/// The unit of an output: that of its [`QOIS`] entry, or of the quantity before the `@` of an
/// `at_passes` output.
pub fn unit_of(output: &str) -> &'static str {
    let base = output.split('@').next().unwrap_or(output);
    QOIS.iter().chain(DERIVED).find(|q| q.0 == base).map_or("", |q| q.1)
}

/// The names of the outputs `sensitivity.at_passes` adds per pass count N (written as in the
/// study file's shortest decimal form): `rut_p95_mm@N`, `fatigue_p95@N`, `p_critical@N` and
/// `p_failure@N`.
pub fn at_pass_names(at_passes: &[f64]) -> Vec<String> {
    at_passes
        .iter()
        .flat_map(|p| {
            [format!("rut_p95_mm@{p}"), format!("fatigue_p95@{p}"), format!("p_critical@{p}"), format!("p_failure@{p}")]
        })
        .collect()
}

/// Whether a realization that ran to `reached` passes reached `n` (up to the rounding of a sum
/// of increments).
fn reached_count(reached: Option<f64>, n: f64) -> bool {
    reached.is_some_and(|c| c >= n * (1.0 - 1e-9))
}

/// The life `life` of a realization that ran to `reached`.
fn life(ok: bool, life: Option<f64>, reached: Option<f64>) -> Obs {
    match (ok, life) {
        (false, _) => Obs::Missing,
        (true, Some(t)) => Obs::Value(t),
        (true, None) => Obs::Censored(reached.unwrap_or(f64::NAN)),
    }
}

/// The restricted life `min(life, tau)`.
fn restricted(ok: bool, life: Option<f64>, reached: Option<f64>, tau: f64) -> Obs {
    match (ok, life) {
        (false, _) => Obs::Missing,
        (true, Some(t)) => Obs::Value(t.min(tau)),
        (true, None) if reached_count(reached, tau) => Obs::Value(tau),
        (true, None) => Obs::Censored(reached.unwrap_or(f64::NAN)),
    }
}

/// The indicator `1{life ≤ n}`.
fn by(ok: bool, life: Option<f64>, reached: Option<f64>, n: f64) -> Obs {
    match (ok, life) {
        (false, _) => Obs::Missing,
        (true, Some(t)) => Obs::Value(if t <= n { 1.0 } else { 0.0 }),
        (true, None) if reached_count(reached, n) => Obs::Value(0.0),
        (true, None) => Obs::Censored(reached.unwrap_or(f64::NAN)),
    }
}

/// Reads a finished point's quantities of interest from its results directory; with
/// `at_passes`, also the 95th-percentile rut and fatigue at those pass counts, interpolated in
/// each realization's `series` rows (censored for a realization that stopped before — the
/// model-validity stop — or whose run is shorter), and the critical and failure indicators.
pub fn point_values(plan: &StudyPlan, dir: &Path, at_passes: &[f64]) -> Result<PointValues> {
    point_values_of_law(plan, dir, at_passes, None)
}

/// [`point_values`] of the realizations of one subgrade law (L2 = `law`; every law's rows when
/// `None`, for a study of one law), with the [`DERIVED`] quantities too.
pub fn point_values_of_law(plan: &StudyPlan, dir: &Path, at_passes: &[f64], law: Option<f64>) -> Result<PointValues> {
    let of_law = |l2: f64| law.is_none_or(|l| l.to_bits() == l2.to_bits());
    let reps = plan.replicates as usize;
    let horizon = plan.base.traffic.horizon_passes;
    let tau = plan.base.traffic.censoring_passes();
    let criteria = &plan.base.criteria;
    let mut out: PointValues = BTreeMap::new();
    let mut ok_of: BTreeMap<(String, u32), bool> = BTreeMap::new();
    let mut slot = |case: &str, q: &str, r: u32, v: Obs| {
        out.entry((case.to_owned(), q.to_owned())).or_insert_with(|| vec![Obs::Missing; reps])[r as usize] = v;
    };
    let names = at_pass_names(at_passes);
    let mut failure_of: BTreeMap<(String, u32), Option<f64>> = BTreeMap::new();
    for c in 0..plan::chunk_count(plan) {
        let rows: Vec<RealizationRow> = store::read_table(&store::part_path(dir, "realizations", c))?;
        for row in rows.into_iter().filter(|r| of_law(r.l2)) {
            let ok = row.is_ok();
            let (r, case, reached) = (row.replicate, row.case.as_str(), row.passes);
            ok_of.insert((case.to_owned(), r), ok);
            let known = |x: Option<f64>| x.filter(|_| ok).map_or(Obs::Missing, Obs::Value);
            slot(case, "critical_passes", r, life(ok, row.critical_passes, reached));
            slot(case, "failure_passes", r, life(ok, row.failure_passes, reached));
            slot(case, "critical_rmst_passes", r, restricted(ok, row.critical_passes, reached, tau));
            slot(case, "failure_rmst_passes", r, restricted(ok, row.failure_passes, reached, tau));
            slot(case, "p_critical", r, by(ok, row.critical_passes, reached, horizon));
            slot(case, "p_failure", r, by(ok, row.failure_passes, reached, horizon));
            let fat = row.failure_mode.as_deref().map_or(0.0, |m| if m == "fatigue" { 1.0 } else { 0.0 });
            slot(case, "fatigue_failure_share", r, if ok { Obs::Value(fat) } else { Obs::Missing });
            slot(case, "rut_p95_mm", r, known(row.rut_p95_mm));
            slot(case, "fatigue_p95", r, known(row.fatigue_p95));
            slot(case, "iri_mm_per_m", r, known(row.iri_mm_per_m));
            for (&n, q) in at_passes.iter().zip(names.chunks(4)) {
                slot(case, &q[2], r, by(ok, row.critical_passes, reached, n));
                slot(case, &q[3], r, by(ok, row.failure_passes, reached, n));
            }
            let gap = match (ok, row.critical_passes, row.failure_passes) {
                (false, ..) => Obs::Missing,
                (true, Some(c), Some(f)) => Obs::Value(f - c),
                // Failure not reached: at least the count reached minus the critical life.
                (true, Some(c), None) => Obs::Censored(reached.map_or(f64::NAN, |n| n - c)),
                (true, None, _) => Obs::Censored(f64::NAN),
            };
            slot(case, "failure_after_critical_passes", r, gap);
            slot(case, "p_fatigue_failure", r, by(ok, row.failure_fatigue_passes, reached, horizon));
            failure_of.insert((case.to_owned(), r), row.failure_passes.filter(|_| ok));
        }
        let rows: Vec<SeriesRow> = store::read_table(&store::part_path(dir, "series", c))?;
        SeriesRow::for_each_series(&rows, |key, _, passes, rut, fat| {
            if !of_law(key.l2) {
                return Ok(());
            }
            for (&p, q) in at_passes.iter().zip(names.chunks(4)) {
                let at = |v: &[f64]| value_at_horizon(&passes, v, p).map_or(Obs::Censored(f64::NAN), Obs::Value);
                slot(&key.case, &q[0], key.replicate, at(&rut));
                slot(&key.case, &q[1], key.replicate, at(&fat));
            }
            let at_failure = failure_of.get(&(key.case.clone(), key.replicate)).copied().flatten();
            let at = |v: &[f64]| match at_failure {
                Some(n) => value_at_horizon(&passes, v, n).map_or(Obs::Missing, Obs::Value),
                None => Obs::Censored(f64::NAN),
            };
            slot(&key.case, "rut_p95_at_failure_mm", key.replicate, at(&rut));
            slot(&key.case, "fatigue_p95_at_failure", key.replicate, at(&fat));
            Ok(())
        })?;
    }
    let metrics: Vec<ReplicateMetricsRow> = store::read_table(&store::whole_path(dir, "replicate_metrics"))?;
    let ok = |case: &str, r: u32| ok_of.get(&(case.to_owned(), r)).copied().unwrap_or(false);
    for m in metrics.into_iter().filter(|m| of_law(m.l2)) {
        let r = m.replicate;
        // Undefined: censored when both realizations it compares ran, else missing; the
        // baseline's own PLRF and the reference's own SE do not exist.
        let status = |v: Option<f64>, against: &str| match v {
            Some(v) => Obs::Value(v),
            None if m.case != against && ok(&m.case, r) && ok(against, r) => Obs::Censored(f64::NAN),
            None => Obs::Missing,
        };
        slot(&m.case, "plrf_percent", r, status(m.plrf_percent, &criteria.baseline_case));
        slot(&m.case, "se_percent", r, status(m.se_percent, &criteria.reference_case));
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A life not reached is censored at the count reached; the restricted life and the
    /// indicators are known whenever the realization reached τ (or n), whatever the life.
    #[test]
    fn censoring_rules_of_lives_restricted_lives_and_indicators() {
        let tau = 1.5e6;
        assert_eq!(life(true, None, Some(tau)), Obs::Censored(tau));
        assert_eq!(life(true, Some(4e5), Some(tau)), Obs::Value(4e5));
        assert_eq!(life(false, Some(4e5), Some(tau)), Obs::Missing);
        assert_eq!(restricted(true, None, Some(tau), tau), Obs::Value(tau));
        // A horizon that ran on: a life beyond τ counts τ; the same realization is known.
        assert_eq!(restricted(true, Some(2.2e6), Some(3e6), tau), Obs::Value(tau));
        // A run that stopped at 0.9 M without the life: censored for everything up to τ.
        assert_eq!(restricted(true, None, Some(9e5), tau), Obs::Censored(9e5));
        assert_eq!(by(true, None, Some(9e5), tau), Obs::Censored(9e5));
        assert_eq!(by(true, None, Some(9e5), 5e5), Obs::Value(0.0));
        assert_eq!(by(true, Some(4e5), Some(tau), 5e5), Obs::Value(1.0));
        assert_eq!(by(true, Some(6e5), Some(tau), 5e5), Obs::Value(0.0));
        // The horizon up to the rounding of a sum of increments counts as reached.
        assert_eq!(restricted(true, None, Some(tau * (1.0 - 1e-12)), tau), Obs::Value(tau));
    }

    /// The restricted mean life of a censored sample equals the Kaplan–Meier area up to τ
    /// when every censoring count is at least τ (here by hand: KM with administrative
    /// censoring at τ is the empirical survival function up to τ, whose area is the mean of
    /// min(N, τ)).
    #[test]
    fn restricted_mean_is_the_kaplan_meier_area_under_administrative_censoring() {
        let tau = 10.0;
        let lives = [Some(2.0), None, Some(7.0), Some(3.0), None];
        let obs: Vec<f64> = lives.iter().map(|l| restricted(true, *l, Some(tau), tau).value().unwrap()).collect();
        let mean = obs.iter().sum::<f64>() / 5.0;
        // KM: S = 1 on [0, 2), 4/5 on [2, 3), 3/5 on [3, 7), 2/5 on [7, 10].
        let area = 2.0 * 1.0 + 1.0 * 0.8 + 4.0 * 0.6 + 3.0 * 0.4;
        assert!((mean - area).abs() < 1e-12, "{mean} vs {area}");
    }
}
