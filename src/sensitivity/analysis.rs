//! From the design points' replicate values to everything a sensitivity study reports, per
//! (case, output): the censoring counts, the realization's share of the variance, the design's
//! indices (Morris, Sobol' plain and noise-corrected with second order, groups and convergence,
//! one-at-a-time, grid), the warnings, and the SALib-layout record of `sensitivity.json`.
//!
//! One rule holds throughout: a point's value is the mean over *all* its replicates, so a point
//! whose output is censored or missing at some replicate is left out ([`point_replicates`]) —
//! never averaged over the replicates that happen to be defined, which would compare different
//! roads at different points. The estimators then use the design units (trajectories' steps,
//! base rows, points) whose points are all usable, and say how many that was.

use std::collections::BTreeMap;

use serde_json::{json, Map, Value};

use super::estimate::{self, Bootstrap, Estimate};
use super::factors;
use super::qoi::{self, Obs};
use super::sobol::{self, SobolIndices, SobolResult};
use super::study::{Layout, SensitivityStudy};
use super::tables::{ConvergenceRow, SensitivityRow};
use super::variance;

/// One output of one case over the design: per point, the replicate values.
#[derive(Debug, Clone)]
pub struct Series {
    /// Case name.
    pub case: String,
    /// Quantity of interest.
    pub output: String,
    /// `per_point[p][r]`.
    pub per_point: Vec<Vec<Obs>>,
}

/// How many values of a series are known, censored or missing, and how many points are usable.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Counts {
    /// Point × replicate values.
    pub values: usize,
    /// Censored values.
    pub censored: usize,
    /// Missing values (failed realization, or not defined for the case).
    pub missing: usize,
    /// Design points.
    pub points: usize,
    /// Points known at every replicate.
    pub usable: usize,
    /// The lowest and highest pass count the censored values are censored at (those that keep
    /// one: lives and restricted lives; a PLRF or SE keeps none), `None` when none does.
    pub censored_at: Option<(f64, f64)>,
}

impl Counts {
    /// Counts of a series.
    pub fn of(per_point: &[Vec<Obs>]) -> Counts {
        let all = per_point.iter().flatten();
        Counts {
            values: all.clone().count(),
            censored: all.clone().filter(|o| matches!(o, Obs::Censored(_))).count(),
            missing: all.filter(|o| matches!(o, Obs::Missing)).count(),
            points: per_point.len(),
            usable: per_point.iter().filter(|v| !v.is_empty() && v.iter().all(|o| o.value().is_some())).count(),
            censored_at: per_point.iter().flatten().fold(None, |range, o| match (o, range) {
                (Obs::Censored(n), None) if n.is_finite() => Some((*n, *n)),
                (Obs::Censored(n), Some((lo, hi))) if n.is_finite() => Some((n.min(lo), n.max(hi))),
                _ => range,
            }),
        }
    }
}

/// The common-random-number rule: a point's replicate values when every one is known.
pub fn point_replicates(per_point: &[Vec<Obs>]) -> Vec<Option<Vec<f64>>> {
    per_point
        .iter()
        .map(|v| if v.is_empty() { None } else { v.iter().map(|o| o.value()).collect::<Option<Vec<f64>>>() })
        .collect()
}

/// Everything the analysis of a study produced.
#[derive(Debug, Clone, Default)]
pub struct Analysis {
    /// sensitivity.parquet rows.
    pub rows: Vec<SensitivityRow>,
    /// convergence.parquet rows (Sobol').
    pub convergence: Vec<ConvergenceRow>,
    /// Per (case, output): its counts.
    pub counts: BTreeMap<(String, String), Counts>,
    /// One record per (case, output) for sensitivity.json, in series order.
    pub results: Vec<Value>,
    /// Warnings, each naming the case and output.
    pub warnings: Vec<String>,
}

fn num(x: f64) -> Value {
    if x.is_finite() {
        json!(x)
    } else {
        Value::Null
    }
}

fn nums(x: impl IntoIterator<Item = f64>) -> Value {
    Value::Array(x.into_iter().map(num).collect())
}

/// `v [lo, hi]` in four significant digits.
pub fn show(e: &Estimate) -> String {
    let g = super::report::g;
    if e.lo.is_finite() {
        format!("{} [{}, {}]", g(e.value), g(e.lo), g(e.hi))
    } else {
        g(e.value)
    }
}

struct Out<'a> {
    a: &'a mut Analysis,
    case: &'a str,
    output: &'a str,
}

impl Out<'_> {
    fn row(&mut self, factor: &str, index: &str, e: &Estimate, units: usize) {
        let f = |x: f64| Some(x).filter(|x| x.is_finite());
        self.a.rows.push(SensitivityRow {
            output: self.output.to_owned(),
            case: self.case.to_owned(),
            factor: factor.to_owned(),
            index: index.to_owned(),
            value: f(e.value),
            ci_low: f(e.lo),
            ci_high: f(e.hi),
            conf: f(e.conf),
            units: units as u32,
        });
    }

    fn warn(&mut self, text: String) {
        self.a.warnings.push(format!("case {}, {}: {text}", self.case, self.output));
    }
}

/// The SALib-layout fields of one set of Sobol' indices.
fn sobol_json(ix: &SobolIndices, d: usize) -> Map<String, Value> {
    let mut m = Map::new();
    m.insert("S1".into(), nums(ix.s1.iter().map(|e| e.value)));
    m.insert("S1_conf".into(), nums(ix.s1.iter().map(|e| e.conf)));
    m.insert("ST".into(), nums(ix.st.iter().map(|e| e.value)));
    m.insert("ST_conf".into(), nums(ix.st.iter().map(|e| e.conf)));
    if !ix.s2.is_empty() {
        let mut s2 = vec![vec![f64::NAN; d]; d];
        let mut s2c = vec![vec![f64::NAN; d]; d];
        for &(g, h, e) in &ix.s2 {
            s2[g][h] = e.value;
            s2c[g][h] = e.conf;
        }
        m.insert("S2".into(), Value::Array(s2.into_iter().map(nums).collect()));
        m.insert("S2_conf".into(), Value::Array(s2c.into_iter().map(nums).collect()));
    }
    m.insert("sum_S1".into(), num(ix.sum_s1.value));
    m
}

/// The warnings of one set of Sobol' indices (issue: intervals that leave [0, 1], S1 above ST,
/// ΣS1 above 1 — each a sign that N is too small for the output).
fn sobol_warnings(out: &mut Out<'_>, names: &[String], ix: &SobolIndices, which: &str, n: usize) {
    let fix = format!(
        "N = {n} is too small for it: raise sensitivity.samples and run again with --resume (the points run are kept)"
    );
    for (g, name) in names.iter().enumerate() {
        for (label, e) in [("S1", &ix.s1[g]), ("ST", &ix.st[g])] {
            if leaves_unit_interval(e) {
                out.warn(format!(
                    "{which} {label} of {name} = {} leaves [0, 1] by more than its width; {fix}",
                    show(e)
                ));
            }
        }
        let (s1, st) = (&ix.s1[g], &ix.st[g]);
        if s1.lo > st.hi {
            out.warn(format!(
                "{which} S1 of {name} = {} is above its ST = {} beyond both intervals; {fix}",
                show(s1),
                show(st)
            ));
        }
    }
    if ix.sum_s1.value > 1.0 {
        out.warn(format!("{which} ΣS1 = {} is above 1; {fix}", show(&ix.sum_s1)));
    }
}

/// Whether an index's interval leaves [0, 1] by more than its own width (the rule): for
/// an interval reaching below 0 that is an interval wholly below 0, so an index whose estimate
/// is negative by less than its spread (a near-zero index) is no warning, and one whose whole
/// interval lies outside [0, 1] is.
fn leaves_unit_interval(e: &Estimate) -> bool {
    if !(e.lo.is_finite() && e.hi.is_finite()) {
        return false;
    }
    let outside = (e.hi - 1.0).max(0.0) + (-e.lo).max(0.0);
    outside > e.hi - e.lo
}

/// The headline indices: the noise-corrected ones when there are replicates, else the plain.
pub fn headline(r: &SobolResult) -> (&SobolIndices, &'static str) {
    match &r.corrected {
        Some(c) => (c, "corrected"),
        None => (&r.plain, "plain"),
    }
}

fn sobol_rows(out: &mut Out<'_>, names: &[String], r: &SobolResult) {
    let sets: Vec<(&SobolIndices, &str)> =
        [Some((&r.plain, "")), r.corrected.as_ref().map(|c| (c, "_corrected"))].into_iter().flatten().collect();
    for (ix, suffix) in sets {
        for (g, name) in names.iter().enumerate() {
            out.row(name, &format!("S1{suffix}"), &ix.s1[g], r.rows);
            out.row(name, &format!("ST{suffix}"), &ix.st[g], r.rows);
        }
        for &(g, h, e) in &ix.s2 {
            out.row(&format!("{} × {}", names[g], names[h]), &format!("S2{suffix}"), &e, r.rows);
        }
        out.row("(sum)", &format!("S1{suffix}"), &ix.sum_s1, r.rows);
    }
}

fn convergence_rows(out: &mut Out<'_>, names: &[String], conv: &[SobolResult]) {
    for r in conv {
        let sets = [Some((&r.plain, "")), r.corrected.as_ref().map(|c| (c, "_corrected"))];
        for (ix, suffix) in sets.into_iter().flatten() {
            let mut push = |factor: &str, index: String, e: &Estimate| {
                let f = |x: f64| Some(x).filter(|x| x.is_finite());
                out.a.convergence.push(ConvergenceRow {
                    output: out.output.to_owned(),
                    case: out.case.to_owned(),
                    factor: factor.to_owned(),
                    index,
                    samples: r.samples as u32,
                    rows: r.rows as u32,
                    value: f(e.value),
                    ci_low: f(e.lo),
                    ci_high: f(e.hi),
                });
            };
            for (g, name) in names.iter().enumerate() {
                push(name, format!("S1{suffix}"), &ix.s1[g]);
                push(name, format!("ST{suffix}"), &ix.st[g]);
            }
            push("(sum)", format!("S1{suffix}"), &ix.sum_s1);
        }
    }
}

/// Analyses every series of a study with bootstrap settings `boot` (its seed is replaced by
/// one per series, from the design seed, the case and the output).
pub fn analyse(s: &SensitivityStudy, series: &[Series], boot: Bootstrap) -> Analysis {
    let mut a = Analysis::default();
    for sr in series {
        let counts = Counts::of(&sr.per_point);
        a.counts.insert((sr.case.clone(), sr.output.clone()), counts);
        let b =
            Bootstrap { seed: crate::rng::stream_seed(s.design_seed, "bootstrap", &[&sr.case, &sr.output]), ..boot };
        let y = point_replicates(&sr.per_point);
        let mut rec = Map::new();
        rec.insert("case".into(), json!(sr.case));
        rec.insert("output".into(), json!(sr.output));
        rec.insert("unit".into(), json!(qoi::unit_of(&sr.output)));
        rec.insert(
            "counts".into(),
            json!({"values": counts.values, "censored": counts.censored, "missing": counts.missing,
                   "points": counts.points, "usable_points": counts.usable}),
        );
        let mut out = Out { a: &mut a, case: &sr.case, output: &sr.output };
        if counts.censored > 0 {
            out.warn(format!(
                "{} of {} values are censored (not reached by the pass count the realization ran to); indices use the {} of {} points known at every replicate",
                counts.censored, counts.values, counts.usable, counts.points
            ));
        }
        if let Some(sh) = variance::shares(&y, b) {
            out.row("(realization)", "main_share", &sh.realization_main, sh.points);
            out.row("(realization)", "total_share", &sh.realization_total, sh.points);
            out.row("(design)", "main_share", &sh.design_main, sh.points);
            rec.insert(
                "realization".into(),
                json!({"main_share": num(sh.realization_main.value), "main_share_conf": num(sh.realization_main.conf),
                       "total_share": num(sh.realization_total.value), "total_share_conf": num(sh.realization_total.conf),
                       "design_main_share": num(sh.design_main.value), "design_main_share_conf": num(sh.design_main.conf),
                       "points": sh.points, "replicates": sh.replicates}),
            );
        }
        match &s.layout {
            Layout::Morris(d) => {
                let names: Vec<String> = s.factors.iter().map(|f| f.name.clone()).collect();
                let idx = estimate::morris_indices(d, &y, b);
                if idx.iter().all(|m| m.effects == 0) {
                    out.a.results.push(Value::Object(rec));
                    continue;
                }
                for (n, m) in names.iter().zip(&idx) {
                    out.row(n, "mu", &m.mu, m.effects);
                    out.row(n, "mu_star", &m.mu_star, m.effects);
                    out.row(n, "sigma", &m.sigma, m.effects);
                }
                rec.insert("names".into(), json!(names));
                rec.insert("mu".into(), nums(idx.iter().map(|m| m.mu.value)));
                rec.insert("mu_star".into(), nums(idx.iter().map(|m| m.mu_star.value)));
                rec.insert("sigma".into(), nums(idx.iter().map(|m| m.sigma.value)));
                rec.insert("mu_star_conf".into(), nums(idx.iter().map(|m| m.mu_star.conf)));
                rec.insert("effects".into(), json!(idx.iter().map(|m| m.effects).collect::<Vec<_>>()));
            }
            Layout::Sobol(d) => {
                let names = factors::columns(&s.factors).1;
                let conv = sobol::convergence(d, &y, b);
                let Some(last) = conv.last().filter(|r| r.samples == d.n) else {
                    out.a.results.push(Value::Object(rec));
                    continue;
                };
                sobol_rows(&mut out, &names, last);
                convergence_rows(&mut out, &names, &conv);
                let (head, which) = headline(last);
                sobol_warnings(&mut out, &names, head, which, d.n);
                rec.insert("names".into(), json!(names));
                rec.insert("samples".into(), json!(d.n));
                rec.insert("rows_used".into(), json!(last.rows));
                rec.extend(sobol_json(&last.plain, d.d));
                if let Some(c) = &last.corrected {
                    rec.insert("corrected".into(), Value::Object(sobol_json(c, d.d)));
                }
                let stage = |f: &dyn Fn(&SobolIndices) -> Vec<f64>| -> Value {
                    Value::Array(conv.iter().map(|r| nums(f(headline(r).0))).collect())
                };
                rec.insert(
                    "convergence".into(),
                    json!({"indices": which, "samples": conv.iter().map(|r| r.samples).collect::<Vec<_>>(),
                           "rows_used": conv.iter().map(|r| r.rows).collect::<Vec<_>>(),
                           "S1": stage(&|i| i.s1.iter().map(|e| e.value).collect()),
                           "S1_conf": stage(&|i| i.s1.iter().map(|e| e.conf).collect()),
                           "ST": stage(&|i| i.st.iter().map(|e| e.value).collect()),
                           "ST_conf": stage(&|i| i.st.iter().map(|e| e.conf).collect())}),
                );
            }
            Layout::OneAtATime { moved } => {
                let m: Vec<Option<f64>> = y.iter().map(|v| v.as_ref().map(|v| estimate::mean(v))).collect();
                if let Some(base) = m[0] {
                    for (i, f) in s.factors.iter().enumerate() {
                        let ys: Vec<f64> =
                            moved.iter().enumerate().filter(|(_, &k)| k == i).filter_map(|(j, _)| m[j + 1]).collect();
                        if ys.is_empty() {
                            continue;
                        }
                        let lo = ys.iter().copied().fold(f64::INFINITY, f64::min);
                        let hi = ys.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                        out.row(&f.name, "oat_low", &Estimate::bare(lo - base), ys.len());
                        out.row(&f.name, "oat_high", &Estimate::bare(hi - base), ys.len());
                    }
                }
            }
            // A history-matching wave has no indices (its analysis is `crate::matching`'s).
            Layout::SpaceFilling => {}
            Layout::Grid => {
                let m: Vec<Option<f64>> = y.iter().map(|v| v.as_ref().map(|v| estimate::mean(v))).collect();
                for (i, f) in s.factors.iter().enumerate() {
                    let mut by: BTreeMap<String, (f64, usize)> = BTreeMap::new();
                    for (p, v) in s.values.iter().enumerate() {
                        if let Some(y) = m[p] {
                            let e = by.entry(factors::text(&v[i])).or_insert((0.0, 0));
                            e.0 += y;
                            e.1 += 1;
                        }
                    }
                    if by.len() < 2 {
                        continue;
                    }
                    let means: Vec<f64> = by.values().map(|(s, n)| s / *n as f64).collect();
                    let lo = means.iter().copied().fold(f64::INFINITY, f64::min);
                    let hi = means.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                    out.row(&f.name, "main_effect_range", &Estimate::bare(hi - lo), counts.usable);
                }
            }
        }
        a.results.push(Value::Object(rec));
    }
    a
}

/// `sensitivity.csv`: the rows of sensitivity.parquet as comma-separated text.
pub fn csv(rows: &[SensitivityRow]) -> String {
    let field = |s: &str| {
        if s.contains([',', '"', '\n']) {
            format!("\"{}\"", s.replace('"', "\"\""))
        } else {
            s.to_owned()
        }
    };
    let opt = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v:?}"));
    let mut t = String::from("output,case,factor,index,value,ci_low,ci_high,conf,units\n");
    for r in rows {
        t.push_str(&format!(
            "{},{},{},{},{},{},{},{},{}\n",
            field(&r.output),
            field(&r.case),
            field(&r.factor),
            field(&r.index),
            opt(r.value),
            opt(r.ci_low),
            opt(r.ci_high),
            opt(r.conf),
            r.units
        ));
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A point with one censored replicate is unusable: its value is never the mean of the
    /// other replicates. The counts say so.
    #[test]
    fn a_point_with_a_censored_replicate_is_left_out_and_counted() {
        let per_point = vec![
            vec![Obs::Value(1.0), Obs::Value(3.0)],
            vec![Obs::Value(2.0), Obs::Censored(1.5e6)],
            vec![Obs::Missing, Obs::Value(5.0)],
        ];
        assert_eq!(point_replicates(&per_point), vec![Some(vec![1.0, 3.0]), None, None]);
        let c = Counts::of(&per_point);
        assert_eq!(
            c,
            Counts { values: 6, censored: 1, missing: 1, points: 3, usable: 1, censored_at: Some((1.5e6, 1.5e6)) }
        );
    }

    /// The warning rule: an interval that leaves [0, 1] by more than its width.
    #[test]
    fn an_interval_warns_only_when_it_leaves_the_unit_interval_by_more_than_its_width() {
        let e = |lo: f64, hi: f64| Estimate { value: 0.5 * (lo + hi), lo, hi, conf: 0.5 * (hi - lo) };
        // A near-zero index: negative estimate, interval straddling 0 (0.0198 outside, width 0.0386).
        assert!(!leaves_unit_interval(&e(-0.0198, 0.0188)));
        // Inside, or touching the ends.
        assert!(!leaves_unit_interval(&e(0.1, 0.4)));
        assert!(!leaves_unit_interval(&e(0.0, 1.0)));
        // Wholly below 0 or above 1: outside by more than the width.
        assert!(leaves_unit_interval(&e(-0.07, -0.007)));
        assert!(leaves_unit_interval(&e(1.05, 1.2)));
        // Above 1 by 0.3 with width 0.4: no; an interval over both ends is outside by its width
        // less 1, never by more than its width.
        assert!(!leaves_unit_interval(&e(0.9, 1.3)));
        assert!(!leaves_unit_interval(&e(-0.8, 1.9)));
        // No resamples: no interval, no warning.
        assert!(!leaves_unit_interval(&e(f64::NAN, f64::NAN)));
    }

    #[test]
    fn csv_quotes_fields_with_commas() {
        let r = SensitivityRow {
            output: "o".into(),
            case: "3".into(),
            factor: "a, b × c".into(),
            index: "S2".into(),
            value: Some(0.5),
            ci_low: None,
            ci_high: Some(1.0),
            conf: None,
            units: 4,
        };
        assert_eq!(
            csv(&[r]),
            "output,case,factor,index,value,ci_low,ci_high,conf,units\no,3,\"a, b × c\",S2,0.5,,1.0,,4\n"
        );
    }
}
