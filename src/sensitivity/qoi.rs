//! Quantities of interest of one design point: per case and replicate, read back from the
//! point's results directory (the `realizations` parts and `replicate_metrics.parquet` the
//! ordinary runner and aggregator wrote).

use std::collections::BTreeMap;
use std::path::Path;

use crate::aggregate::value_at_horizon;
use crate::store::{self, RealizationRow, ReplicateMetricsRow, SeriesRow};
use crate::study::plan;
use crate::study::spec::StudyPlan;
use crate::Result;

/// (name, unit, meaning) of every quantity of interest.
pub const QOIS: &[(&str, &str, &str)] = &[
    ("plrf_percent", "%", "Pavement Life Reduction Factor (Eq 18) of the replicate"),
    ("se_percent", "%", "Simulation Error (Eq 19) of the replicate"),
    (
        "critical_passes",
        "passes",
        "passes to critical conditions; a replicate that does not reach them counts at the horizon (censored)",
    ),
    ("failure_passes", "passes", "passes to failure; a replicate that does not fail counts at the horizon (censored)"),
    ("fatigue_failure_share", "", "1 if the replicate fails by fatigue first, else 0 (its mean is the share)"),
    ("rut_p95_mm", "mm", "95th-percentile rut at the end of the run (horizon or model-validity stop)"),
    ("fatigue_p95", "", "95th-percentile Miner fatigue damage at the end of the run"),
    ("iri_mm_per_m", "mm/m", "IRI of the profile at the end of the run"),
];

/// Values of one point: `values[(case, output)][replicate]`, `None` where undefined (PLRF
/// without a failing baseline, a failed realization).
pub type PointValues = BTreeMap<(String, String), Vec<Option<f64>>>;

/// The unit of an output: that of its [`QOIS`] entry, or of the quantity before the `@` of an
/// `at_passes` output.
pub fn unit_of(output: &str) -> &'static str {
    let base = output.split('@').next().unwrap_or(output);
    QOIS.iter().find(|q| q.0 == base).map_or("", |q| q.1)
}

/// The names of the outputs `sensitivity.at_passes` adds: `rut_p95_mm@N` and `fatigue_p95@N`
/// per pass count N (written as in the study file's shortest decimal form).
pub fn at_pass_names(at_passes: &[f64]) -> Vec<String> {
    at_passes.iter().flat_map(|p| [format!("rut_p95_mm@{p}"), format!("fatigue_p95@{p}")]).collect()
}

/// Reads a finished point's quantities of interest from its results directory; with
/// `at_passes`, also the 95th-percentile rut and fatigue at those pass counts, interpolated in
/// each realization's `series` rows (undefined for a realization that stopped before — the
/// model-validity stop — or whose horizon is shorter).
pub fn point_values(plan: &StudyPlan, dir: &Path, at_passes: &[f64]) -> Result<PointValues> {
    let reps = plan.replicates as usize;
    let horizon = plan.base.traffic.horizon_passes;
    let mut out: PointValues = BTreeMap::new();
    let mut slot = |case: &str, q: &str, r: u32, v: Option<f64>| {
        out.entry((case.to_owned(), q.to_owned())).or_insert_with(|| vec![None; reps])[r as usize] = v;
    };
    for c in 0..plan::chunk_count(plan) {
        let rows: Vec<RealizationRow> = store::read_table(&store::part_path(dir, "realizations", c))?;
        for row in rows {
            let ok = row.is_ok();
            let r = row.replicate;
            let c = row.case.clone();
            let censor = |x: Option<f64>| if ok { Some(x.unwrap_or(horizon)) } else { None };
            slot(&c, "critical_passes", r, censor(row.critical_passes));
            slot(&c, "failure_passes", r, censor(row.failure_passes));
            let fat = row.failure_mode.as_deref().map_or(0.0, |m| if m == "fatigue" { 1.0 } else { 0.0 });
            slot(&c, "fatigue_failure_share", r, ok.then_some(fat));
            slot(&c, "rut_p95_mm", r, row.rut_p95_mm.filter(|_| ok));
            slot(&c, "fatigue_p95", r, row.fatigue_p95.filter(|_| ok));
            slot(&c, "iri_mm_per_m", r, row.iri_mm_per_m.filter(|_| ok));
        }
        if !at_passes.is_empty() {
            let rows: Vec<SeriesRow> = store::read_table(&store::part_path(dir, "series", c))?;
            SeriesRow::for_each_series(&rows, |key, _, passes, rut, fat| {
                for (&p, names) in at_passes.iter().zip(at_pass_names(at_passes).chunks(2)) {
                    slot(&key.case, &names[0], key.replicate, value_at_horizon(&passes, &rut, p));
                    slot(&key.case, &names[1], key.replicate, value_at_horizon(&passes, &fat, p));
                }
                Ok(())
            })?;
        }
    }
    let metrics: Vec<ReplicateMetricsRow> = store::read_table(&store::whole_path(dir, "replicate_metrics"))?;
    for m in metrics {
        slot(&m.case, "plrf_percent", m.replicate, m.plrf_percent);
        slot(&m.case, "se_percent", m.replicate, m.se_percent);
    }
    Ok(out)
}
