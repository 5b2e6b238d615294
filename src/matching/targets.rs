//! A study's `[[targets]]` against its results: per target, the replicates' values at its case
//! and subgrade law, and their implausibility ([`super::implausibility::target_fit`]).
//!
//! This is what a plain study carrying targets reports about its single point ("are these
//! settings consistent with the observed numbers?"), and what a history-matching wave computes
//! at every design point.

use std::path::Path;

use serde::Serialize;

use super::implausibility::{not_ruled_out, target_fit, Rule, Sample, TargetFit, Uncertainty};
use crate::sensitivity::qoi::{self, Obs, PointValues, DERIVED, QOIS};
use crate::study::spec::{StudyPlan, TargetSpec};
use crate::Result;

/// The quantities `@N` may follow (the `sensitivity.at_passes` outputs).
const AT_PASS_BASES: &[&str] = &["rut_p95_mm", "fatigue_p95", "p_critical", "p_failure"];

/// Whether `q` is a quantity a target can compare: a [`QOIS`] output, a [`DERIVED`] one, or
/// `X@N` with X one of the `at_passes` outputs and N > 0 passes.
pub fn check_quantity(q: &str) -> std::result::Result<(), String> {
    if QOIS.iter().chain(DERIVED).any(|d| d.0 == q) {
        return Ok(());
    }
    if let Some((base, n)) = q.split_once('@') {
        if !AT_PASS_BASES.contains(&base) {
            return Err(format!("{base:?} has no value at a pass count (`@N` follows one of {AT_PASS_BASES:?})"));
        }
        return match n.parse::<f64>() {
            Ok(v) if v.is_finite() && v > 0.0 => Ok(()),
            _ => Err(format!("{n:?} is not a pass count > 0")),
        };
    }
    let known: Vec<&str> = QOIS.iter().chain(DERIVED).map(|d| d.0).collect();
    Err(format!("unknown quantity {q:?} (known: {})", known.join(", ")))
}

/// The pass counts of the targets' `@N` quantities (each once, in order of appearance).
pub fn at_passes(targets: &[TargetSpec]) -> Vec<f64> {
    let mut out: Vec<f64> = Vec::new();
    for t in targets {
        if let Some(n) = t.quantity.split_once('@').and_then(|(_, n)| n.parse::<f64>().ok()) {
            if !out.contains(&n) {
                out.push(n);
            }
        }
    }
    out
}

/// The name `qoi` gives the quantity of `t` (`@N` written in shortest form, as
/// [`qoi::at_pass_names`] does).
fn key_name(t: &TargetSpec) -> String {
    match t.quantity.split_once('@') {
        Some((base, n)) => format!("{base}@{}", n.parse::<f64>().unwrap_or(f64::NAN)),
        None => t.quantity.clone(),
    }
}

/// A target's uncertainties.
pub fn uncertainty(t: &TargetSpec) -> Uncertainty {
    Uncertainty {
        observation_sd: t.observation_sd,
        discrepancy_sd: t.discrepancy_sd,
        single_realization: t.single_realization,
    }
}

/// A qoi value as an implausibility sample.
pub fn sample(o: Obs) -> Sample {
    match o {
        Obs::Value(v) => Sample::Value(v),
        Obs::Censored(b) => Sample::AtLeast(b),
        Obs::Missing => Sample::Missing,
    }
}

/// Every target's replicate values at one point: one [`PointValues`] per distinct law, read from
/// the point's results directory `dir`.
pub fn samples(plan: &StudyPlan, dir: &Path) -> Result<Vec<Vec<Sample>>> {
    let at = at_passes(&plan.targets);
    let mut by_law: Vec<(f64, PointValues)> = Vec::new();
    let mut out = Vec::with_capacity(plan.targets.len());
    for t in &plan.targets {
        if !by_law.iter().any(|(l, _)| l.to_bits() == t.l2.to_bits()) {
            by_law.push((t.l2, qoi::point_values_of_law(plan, dir, &at, Some(t.l2))?));
        }
        let values = &by_law.iter().find(|(l, _)| l.to_bits() == t.l2.to_bits()).expect("read above").1;
        let v = values.get(&(t.case.clone(), key_name(t))).cloned().unwrap_or_default();
        out.push(v.into_iter().map(sample).collect());
    }
    Ok(out)
}

/// One target's fit at a point, as written to `implausibility.parquet` / `targets.json`.
#[derive(Debug, Clone, Serialize)]
pub struct FitRecord {
    /// Target name.
    pub target: String,
    /// Its quantity.
    pub quantity: String,
    /// Case.
    pub case: String,
    /// Law L2.
    pub l2: f64,
    /// "printed" or "implied".
    pub kind: String,
    /// Observed value.
    pub observed: f64,
    /// The fit.
    #[serde(flatten)]
    pub fit: FitNumbers,
}

/// The numbers of a [`TargetFit`] (JSON-friendly: non-finite values as null).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct FitNumbers {
    /// I (a bound when censored).
    pub implausibility: Option<f64>,
    /// I·c/c_ν.
    pub score: Option<f64>,
    /// Replicate mean.
    pub mean: Option<f64>,
    /// Replicate variance.
    pub variance: Option<f64>,
    /// Welch–Satterthwaite degrees of freedom (null: infinite).
    pub dof: Option<f64>,
    /// Replicates used.
    pub used: u32,
    /// Replicates censored.
    pub censored: u32,
    /// Undecided (I = 0 by convention).
    pub undecided: bool,
}

impl From<&TargetFit> for FitNumbers {
    fn from(f: &TargetFit) -> Self {
        let fin = |x: f64| Some(x).filter(|x| x.is_finite());
        FitNumbers {
            implausibility: fin(f.implausibility),
            score: fin(f.score),
            mean: fin(f.mean),
            variance: fin(f.variance),
            dof: fin(f.dof),
            used: f.used,
            censored: f.censored,
            undecided: f.undecided,
        }
    }
}

/// Every target's fit from its samples, at cut-off `cutoff`.
pub fn fits(targets: &[TargetSpec], samples: &[Vec<Sample>], cutoff: f64) -> Vec<TargetFit> {
    targets.iter().zip(samples).map(|(t, s)| target_fit(t.observed, s, &uncertainty(t), cutoff)).collect()
}

/// The JSON document of a plain study's targets (`targets.json`): each target's fit, the
/// largest and second-largest scores and whether the point is ruled out by each rule at c = 3.
pub fn point_document(targets: &[TargetSpec], fits: &[TargetFit], cutoff: f64) -> serde_json::Value {
    let records: Vec<FitRecord> = targets
        .iter()
        .zip(fits)
        .map(|(t, f)| FitRecord {
            target: t.name.clone(),
            quantity: t.quantity.clone(),
            case: t.case.clone(),
            l2: t.l2,
            kind: t.kind.clone(),
            observed: t.observed,
            fit: f.into(),
        })
        .collect();
    let scores: Vec<f64> = fits.iter().map(|f| f.score).collect();
    let mut sorted = scores.clone();
    sorted.sort_by(|a, b| b.total_cmp(a));
    let kept = |r: Rule| not_ruled_out(&scores, r, cutoff);
    serde_json::json!({
        "cutoff": cutoff,
        "max_score": sorted.first().copied().filter(|x| x.is_finite()),
        "second_max_score": sorted.get(1).copied().filter(|x| x.is_finite()),
        "not_ruled_out": {"max": kept(Rule::Max), "second-max": kept(Rule::SecondMax), "third-max": kept(Rule::ThirdMax)},
        "targets": records,
    })
}

/// The markdown section of a plain study's targets (appended to report.md).
pub fn point_markdown(targets: &[TargetSpec], fits: &[TargetFit], cutoff: f64) -> String {
    let mut s = String::from("\n## Targets (implausibility of this study's settings)\n\n");
    s.push_str(&format!(
        "I = |z − mean| / √(s²(1/R + ρ) + σ_obs² + σ_disc²) per target; the score is I scaled to the \
         cut-off's tail at its degrees of freedom; a score above {cutoff} rules the settings out for that target.\n\n"
    ));
    s.push_str("| target | kind | case | L2 | quantity | observed | mean | I | score | censored |\n");
    s.push_str("|---|---|---|---|---|---|---|---|---|---|\n");
    let g = |x: f64| if x.is_finite() { format!("{x:.4}") } else { "—".to_owned() };
    for (t, f) in targets.iter().zip(fits) {
        s.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {}{} | {}/{} |\n",
            t.name,
            t.kind,
            t.case,
            t.l2,
            t.quantity,
            t.observed,
            g(f.mean),
            g(f.implausibility),
            g(f.score),
            if f.undecided { " (undecided)" } else { "" },
            f.censored,
            f.used
        ));
    }
    let scores: Vec<f64> = fits.iter().map(|f| f.score).collect();
    let out: Vec<&str> =
        targets.iter().zip(&scores).filter(|(_, &s)| s > cutoff).map(|(t, _)| t.name.as_str()).collect();
    s.push_str(&format!(
        "\n{} of {} targets exceed the cut-off{}; by the maximum rule these settings are {}, by the \
         second-maximum rule {}.\n",
        out.len(),
        targets.len(),
        if out.is_empty() { String::new() } else { format!(" ({})", out.join(", ")) },
        if not_ruled_out(&scores, Rule::Max, cutoff) { "not ruled out" } else { "ruled out" },
        if not_ruled_out(&scores, Rule::SecondMax, cutoff) { "not ruled out" } else { "ruled out" },
    ));
    s
}

/// For a finished plain study in `dir` with targets: writes `targets.json` and appends the
/// targets' section to `report.md` (if there is one). Nothing without targets.
pub fn write_point(plan: &StudyPlan, dir: &Path) -> Result<()> {
    if plan.targets.is_empty() {
        return Ok(());
    }
    let cutoff = 3.0;
    let samples = samples(plan, dir)?;
    let fits = fits(&plan.targets, &samples, cutoff);
    let doc = point_document(&plan.targets, &fits, cutoff);
    let text =
        serde_json::to_string_pretty(&doc).map_err(|e| crate::Error::numerical("targets.json", e.to_string()))?;
    crate::store::write_atomic(&dir.join(TARGETS_FILE), (text + "\n").as_bytes())?;
    let report = dir.join("report.md");
    if let Ok(mut md) = std::fs::read_to_string(&report) {
        if !md.contains("\n## Targets (implausibility") {
            md.push_str(&point_markdown(&plan.targets, &fits, cutoff));
            crate::store::write_atomic(&report, md.as_bytes())?;
        }
    }
    Ok(())
}

/// The file a plain study's target fits go to.
pub const TARGETS_FILE: &str = "targets.json";

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn quantities_are_checked() {
        assert!(check_quantity("failure_passes").is_ok());
        assert!(check_quantity("rut_p95_at_failure_mm").is_ok());
        assert!(check_quantity("rut_p95_mm@480000").is_ok());
        assert!(check_quantity("rut_p95_mm@4.8e5").is_ok());
        assert!(check_quantity("plrf_percent@5").is_err());
        assert!(check_quantity("rut_p95_mm@-1").is_err());
        assert!(check_quantity("life").unwrap_err().contains("failure_passes"));
    }

    #[test]
    fn at_pass_keys_match_the_qoi_names() {
        assert_eq!(qoi::at_pass_names(&[4.8e5])[0], "rut_p95_mm@480000");
        let t = TargetSpec {
            name: "x".into(),
            quantity: "rut_p95_mm@4.8e5".into(),
            case: "0".into(),
            l2: 3.5,
            observed: 7.4,
            observation_sd: 0.0,
            discrepancy_sd: 0.0,
            single_realization: true,
            kind: "implied".into(),
            source: None,
        };
        assert_eq!(key_name(&t), "rut_p95_mm@480000");
        assert_eq!(at_passes(&[t.clone(), t]), vec![4.8e5]);
    }
}
