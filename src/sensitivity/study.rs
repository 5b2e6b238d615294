//! A sensitivity study: the study file with its `[sensitivity]` table, expanded into one
//! validated study plan per design point, run point by point by the ordinary runner, then
//! analysed.
//!
//! ## Layout of the results directory
//!
//! ```text
//! OUT/points/p00000/ …   one ordinary results directory per design point (manifest, parts,
//!                        aggregated tables, study.json: the point's own study file)
//! OUT/design.parquet, point_summary.parquet, sensitivity.parquet, sensitivity.json,
//! OUT/report.md, OUT/figures/*.svg
//! ```
//!
//! Every point is a complete study (so `--resume` and shards work per point, unchanged). The
//! replicate seeds depend only on the study seed and the replicate number (study::plan), and no
//! factor can change the seed, so replicate r has the same road and thickness phases at every
//! design point: common random numbers across the design.
//!
//! ## Influence tables
//!
//! Points with the same structure (nominal asphalt thickness, Poisson's ratio, layers below,
//! `dx`, viscous method, table resolution) share one table set, built once over the union of
//! their thickness ranges (which depend on the thickness CoV), modulus ranges and tyres — and
//! those of the factors' *corners* with that structure (every factor at the ends of its range or
//! at each of its values, [`corner_plans`]), so that the tables do not depend on how many points
//! the design has: the points of a study extended to a larger `sensitivity.samples` (or
//! `trajectories`) keep their bits, and an extended run equals a fresh run of the larger design
//! byte for byte (the ranges grow monotonically towards the corners; a design with more than
//! [`MAX_CORNERS`] corners uses the points alone, and an extension may then move the old points
//! in the last digits). A point's results can differ in the last digits (interpolation) from the
//! same study run alone; they do not depend on threads, shards or resume.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::Instant;

use crate::store::{self, TableMeta};
use crate::study::influences::{self, StudyInfluences};
use crate::study::plan;
use crate::study::run::{self as runner, RunOptions, RunReport};
use crate::study::spec::{self, StudyPlan, MAX_REALIZATIONS};
use crate::vehicle::Tyre;
use crate::{Error, Result};

use super::analysis::{self, Series};
use super::design::{self, MorrisDesign, SobolDesign};
use super::estimate::Bootstrap;
use super::factors::{self, DesignKind, Factor, SensitivitySpec, Target, PAPER_RULE_L1};
use super::qoi::{self, Obs, PointValues, QOIS};
use super::tables::{DesignRow, PointSummaryRow};

/// The fix offered when a factor's path does not lead to a value of the study file.
const FACTOR_PATH_FIX: &str = "point the factor at a field the study file has or may have (STUDY_FILE.md lists them), \
     e.g. path = \"pavement.asphalt.thickness_mm\"; an indexed path such as fleets[0].vehicles[1].speed_m_per_s needs that entry";

/// The expanded design.
#[derive(Debug, Clone)]
pub enum Layout {
    /// Full factorial.
    Grid,
    /// Base point then one factor moved per point (`moved[i]` for point i + 1).
    OneAtATime {
        /// The factor each point after the base moves.
        moved: Vec<usize>,
    },
    /// Morris trajectories.
    Morris(MorrisDesign),
    /// Saltelli A/B/AB.
    Sobol(SobolDesign),
    /// Points of a space-filling sequence (a history-matching wave: `crate::matching`).
    SpaceFilling,
}

/// A validated sensitivity study.
#[derive(Debug, Clone)]
pub struct SensitivityStudy {
    /// The `[sensitivity]` table.
    pub spec: SensitivitySpec,
    /// Its factors.
    pub factors: Vec<Factor>,
    /// The design.
    pub layout: Layout,
    /// Unit coordinates per point (NaN where a one-at-a-time base is the file's value).
    pub unit: Vec<Vec<f64>>,
    /// Factor values per point.
    pub values: Vec<Vec<toml::Value>>,
    /// One validated plan per point.
    pub plans: Vec<StudyPlan>,
    /// The point's study file (JSON of its tree): its manifest hash and `study.json` copy.
    pub point_bytes: Vec<Vec<u8>>,
    /// Study name and seed (the base study's).
    pub name: String,
    /// Study seed.
    pub seed: u64,
    /// Design and bootstrap seed.
    pub design_seed: u64,
    /// Default output directory.
    pub output_dir: PathBuf,
    /// The study file.
    pub source: PathBuf,
    /// The base study's tree (without `[sensitivity]`), into which the factors are written.
    pub tree: spec::Tree,
    /// The pass count every history must reach (the largest `at_passes`).
    pub needs_passes: f64,
}

/// Whether study text has a `[sensitivity]` table (a syntax error: `false`, the ordinary
/// loader reports it).
pub fn is_sensitivity(text: &str, path: &Path) -> bool {
    spec::parse_tree(text, path).is_ok_and(|t| t.contains_key("sensitivity"))
}

fn src(path: &Path) -> String {
    path.display().to_string()
}

/// Parses and validates a sensitivity study: the base study (as any study file), the
/// `[sensitivity]` table, the design size against the realization cap, and every design point's
/// study. Nothing is run or written.
pub fn load(text: &str, path: &Path) -> Result<SensitivityStudy> {
    let tree = spec::parse_tree(text, path)?;
    load_tree(tree, path, spec::fnv1a64(text.as_bytes()))
}

/// [`load`] of a parsed study tree (`hash`: the file's hash), for a caller that takes its own
/// tables out of the tree first (`[history_matching]`).
pub fn load_tree(mut tree: spec::Tree, path: &Path, hash: u64) -> Result<SensitivityStudy> {
    let table = tree.remove("sensitivity").ok_or_else(|| {
        Error::input(
            src(path),
            "sensitivity",
            "is missing",
            Some("add a [sensitivity] table with a design and factors"),
        )
    })?;
    // The base study first: its problems are reported as for any study file.
    let base = spec::from_tree(tree.clone(), path, hash)?;
    let (spec_, factors) = factors::parse_sensitivity(&table, &tree, &src(path))?;
    let several_laws = spec_.design == Some(DesignKind::SpaceFilling);
    if (base.laws.len() != 1 && !several_laws) || base.fleets.len() != 1 {
        return Err(Error::input(
            src(path),
            "subgrade_laws",
            format!(
                "a sensitivity study runs one subgrade law and one fleet per design point, the file has {} and {}",
                base.laws.len(),
                base.fleets.len()
            ),
            Some("keep one [[subgrade_laws]] and one [[fleets]] entry; vary them with factors (e.g. subgrade_laws[*].l2_with_paper_l1)"),
        ));
    }
    check_cases(&spec_, &base, path)?;
    let needs_passes = set_curves(&mut tree, &spec_, path)?;
    let design_seed = spec_.seed.unwrap_or(base.seed);
    let k = factors.len();
    let kind = spec_.design.expect("checked by parse_sensitivity");
    let levels = spec_.levels;
    let (layout, unit, base_values): (Layout, Vec<Vec<f64>>, Option<Vec<toml::Value>>) = match kind {
        DesignKind::Grid => {
            let lv: Vec<Vec<f64>> = factors.iter().map(|f| f.dist.grid_levels(levels.unwrap_or(3))).collect();
            // The size before enumerating it.
            let n: f64 = lv.iter().map(|l| l.len() as f64).product();
            check_cap(path, n, &base)?;
            (Layout::Grid, design::grid(&lv), None)
        }
        DesignKind::OneAtATime => {
            let lv: Vec<Vec<f64>> = factors
                .iter()
                .map(|f| match &f.dist {
                    factors::Dist::Discrete(..) => f.dist.grid_levels(0),
                    _ => vec![0.0, 1.0],
                })
                .collect();
            // Base: the factor's `base`, else the file's value (or its default), else the first value
            // (discrete) or the median.
            let mut bv = Vec::new();
            let mut bu = Vec::new();
            for f in &factors {
                let from_file = match &f.target {
                    Target::Field { path, scale: false, .. } => {
                        factors::file_value(&tree, path).or_else(|| factors::default_value(path))
                    }
                    _ => None,
                };
                match f.base.clone().or(from_file) {
                    Some(v) => {
                        bu.push(f64::NAN);
                        bv.push(v);
                    }
                    // No value in the file: a discrete factor's first value, else the median.
                    None => {
                        let u = match &f.dist {
                            factors::Dist::Discrete(_, w) => w[0] / 2.0,
                            _ => 0.5,
                        };
                        bu.push(u);
                        bv.push(f.dist.quantile(u));
                    }
                }
            }
            // A base value that is one of a discrete factor's values is that level (not run twice).
            for (i, f) in factors.iter().enumerate() {
                if let (factors::Dist::Discrete(vals, _), true) = (&f.dist, bu[i].is_nan()) {
                    let same = |a: &toml::Value, b: &toml::Value| match (factors::number(a), factors::number(b)) {
                        (Some(x), Some(y)) => x == y,
                        _ => a == b,
                    };
                    if let Some(k) = vals.iter().position(|v| same(v, &bv[i])) {
                        bu[i] = lv[i][k];
                    }
                }
            }
            let (pts, moved) = design::one_at_a_time(&bu, &lv);
            check_cap(path, pts.len() as f64, &base)?;
            (Layout::OneAtATime { moved }, pts, Some(bv))
        }
        DesignKind::Morris => {
            let (r, p) = (spec_.trajectories.unwrap_or(10), levels.unwrap_or(4));
            check_cap(path, (r * (k + 1)) as f64, &base)?;
            let d = design::morris(k, p, r, crate::rng::stream_seed(design_seed, "morris", &[]));
            let pts = d.points.clone();
            (Layout::Morris(d), pts, None)
        }
        DesignKind::Sobol => {
            let n = spec_.samples.expect("checked");
            let (groups, _) = factors::columns(&factors);
            let d = groups.iter().max().map_or(0, |g| g + 1);
            let width = if spec_.second_order { 2 * d + 2 } else { d + 2 };
            check_cap(path, (n * width) as f64, &base)?;
            let seed = crate::rng::stream_seed(design_seed, "sobol", &[]);
            let d = design::sobol_grouped(&groups, n, seed, spec_.second_order);
            let pts = d.points.clone();
            (Layout::Sobol(d), pts, None)
        }
        DesignKind::SpaceFilling => {
            let n = spec_.samples.expect("checked");
            check_cap(path, n as f64, &base)?;
            (Layout::SpaceFilling, space_filling_points(design_seed, k, 0, n), None)
        }
    };
    expand(
        Frame {
            spec: spec_,
            factors,
            tree,
            base_name: base.name.clone(),
            seed: base.seed,
            design_seed,
            output_dir: base.output_dir.clone(),
            source: path.to_path_buf(),
            needs_passes,
        },
        layout,
        unit,
        base_values,
    )
}

/// `n` points of the space-filling design of `k` factors from index `start` (the scrambled
/// Sobol' sequence of `crate::matching::waves::sobol_points`, scrambled by the design seed):
/// wave 1 takes the first points, later waves' candidates the ones after.
pub fn space_filling_points(design_seed: u64, k: usize, start: usize, n: usize) -> Vec<Vec<f64>> {
    crate::matching::waves::sobol_points(k, start, n, crate::rng::stream_seed(design_seed, "space-filling", &[]))
}

/// What a design's points are expanded in: the `[sensitivity]` table, its factors, the base
/// study's tree and its identity.
struct Frame {
    spec: SensitivitySpec,
    factors: Vec<Factor>,
    tree: spec::Tree,
    base_name: String,
    seed: u64,
    design_seed: u64,
    output_dir: PathBuf,
    source: PathBuf,
    /// The pass count every history must reach ([`set_curves`]).
    needs_passes: f64,
}

/// Unit points → factor values → one validated study plan per point.
fn expand(
    frame: Frame,
    layout: Layout,
    unit: Vec<Vec<f64>>,
    base_values: Option<Vec<toml::Value>>,
) -> Result<SensitivityStudy> {
    let Frame { spec: spec_, factors, tree, base_name, seed, design_seed, output_dir, source, needs_passes } = frame;
    let path = source.as_path();
    // Values: a unit coordinate through the factor's quantile function (NaN: the base value).
    let values: Vec<Vec<toml::Value>> = unit
        .iter()
        .map(|u| {
            u.iter()
                .enumerate()
                .map(|(i, &x)| match (&base_values, x.is_nan()) {
                    (Some(b), true) => b[i].clone(),
                    _ => factor_value(&factors[i], x),
                })
                .collect()
        })
        .collect();
    // L1 by the paper's rule, once per distinct L2.
    let mut l1_cache: BTreeMap<u64, f64> = BTreeMap::new();
    let mut plans = Vec::with_capacity(values.len());
    let mut point_bytes = Vec::with_capacity(values.len());
    let mut failing: Vec<(usize, Error)> = Vec::new();
    for (p, vals) in values.iter().enumerate() {
        let mut t = tree.clone();
        let mut problems = Vec::new();
        for (f, v) in factors.iter().zip(vals) {
            match &f.target {
                Target::Field { path: fp, scale, .. } => {
                    if let Err(e) = factors::set(&mut t, fp, v, *scale) {
                        problems.push(Error::input(
                            src(path),
                            format!("sensitivity factor {}", f.name),
                            e,
                            Some(FACTOR_PATH_FIX),
                        ));
                    }
                }
                Target::PaperL2 => {
                    let l2 = factors::number(v).unwrap_or(f64::NAN);
                    let l1 = match l1_cache.get(&l2.to_bits()) {
                        Some(&l1) => l1,
                        None => {
                            let l1 = super::l1_rule::paper_l1(l2).map_err(|e| {
                                Error::input(
                                    src(path),
                                    format!("sensitivity factor {}", f.name),
                                    e.to_string(),
                                    Some("give finite L2 values > 0 (the paper's pairs span 1 to 4), e.g. values = [1.0, 3.5]"),
                                )
                            })?;
                            l1_cache.insert(l2.to_bits(), l1);
                            l1
                        }
                    };
                    let _ = factors::set(&mut t, "subgrade_laws[*].l2", &toml::Value::Float(l2), false);
                    let _ = factors::set(&mut t, "subgrade_laws[*].l1_mm", &toml::Value::Float(l1), false);
                }
                Target::PaperRuleL1 => {}
            }
        }
        // The paper-rule L1 after every other factor has set the laws' L2.
        let rule_l1 =
            factors.iter().zip(vals).any(|(f, v)| f.target == Target::PaperRuleL1 && v.as_bool() == Some(true));
        if rule_l1 {
            let n_laws = t.get("subgrade_laws").and_then(|v| v.as_array()).map_or(0, Vec::len);
            for i in 0..n_laws {
                let l2 = factors::file_value(&t, &format!("subgrade_laws[{i}].l2"))
                    .and_then(|v| factors::number(&v))
                    .unwrap_or(f64::NAN);
                let l1 = match l1_cache.get(&l2.to_bits()) {
                    Some(&l1) => l1,
                    None => {
                        let l1 = super::l1_rule::paper_l1(l2)
                            .map_err(|e| Error::input(src(path), PAPER_RULE_L1, e.to_string(), None))?;
                        l1_cache.insert(l2.to_bits(), l1);
                        l1
                    }
                };
                let _ = factors::set(&mut t, &format!("subgrade_laws[{i}].l1_mm"), &toml::Value::Float(l1), false);
            }
        }
        let bytes = serde_json::to_vec(&toml::Value::Table(t.clone())).unwrap_or_default();
        if problems.is_empty() {
            match spec::from_tree(t, path, spec::fnv1a64(&bytes)) {
                Ok(mut pl) => {
                    pl.name = base_name.clone();
                    pl.needs_passes = needs_passes;
                    plans.push(pl);
                }
                Err(e) => failing.push((p, e)),
            }
        } else {
            failing.push((p, Error::Inputs(problems)));
        }
        point_bytes.push(bytes);
    }
    let n_fail = failing.len();
    if let Some((p, e)) = failing.into_iter().next() {
        let shown: Vec<String> =
            factors.iter().zip(&values[p]).map(|(f, v)| format!("{} = {}", f.name, factors::text(v))).collect();
        let mut errs = Vec::new();
        flatten(e, &mut errs);
        let errs: Vec<Error> = errs
            .into_iter()
            .map(|e| match e {
                Error::Input { source_name, field, problem, fix } => Error::Input {
                    source_name,
                    field,
                    problem: format!(
                        "{problem} — at design point {p} ({}){}",
                        shown.join(", "),
                        if n_fail > 1 {
                            format!("; {} of {} points fail", n_fail, values.len())
                        } else {
                            String::new()
                        }
                    ),
                    fix: Some(fix.unwrap_or_else(|| "narrow the factor's range or levels in [sensitivity]".into())),
                },
                other => other,
            })
            .collect();
        return Err(if errs.len() == 1 { errs.into_iter().next().expect("one") } else { Error::Inputs(errs) });
    }
    Ok(SensitivityStudy {
        spec: spec_,
        factors,
        layout,
        unit,
        values,
        plans,
        point_bytes,
        name: base_name,
        seed,
        design_seed,
        output_dir,
        source,
        tree,
        needs_passes,
    })
}

/// `sensitivity.target_halfwidth`: the watched indices of this analysis (sensitivity.json's
/// `target`), with a warning when they are not yet narrow enough.
fn target_status(s: &SensitivityStudy, a: &mut analysis::Analysis) -> serde_json::Value {
    let Some(w) = super::target::Watch::of(&s.spec, &s.plans[0].base.criteria.reference_case) else {
        return serde_json::Value::Null;
    };
    let st = w.status(&serde_json::json!({ "results": a.results }));
    if !st.as_ref().is_some_and(|st| st.met) {
        a.warnings.push(format!("sensitivity.target_halfwidth at N = {}: {}", w.samples, w.describe(st.as_ref())));
    }
    let mut rec = serde_json::json!({"halfwidth": w.halfwidth, "output": w.output, "case": w.case,
                                     "samples": w.samples, "met": st.as_ref().is_some_and(|st| st.met)});
    if let Some(st) = st {
        let num = |x: f64| if x.is_finite() { serde_json::json!(x) } else { serde_json::Value::Null };
        rec["indices"] = serde_json::json!(st.which);
        rec["names"] = serde_json::json!(st.top.iter().map(|w| w.name.clone()).collect::<Vec<_>>());
        rec["ST"] = serde_json::json!(st.top.iter().map(|w| num(w.st)).collect::<Vec<_>>());
        rec["ST_conf"] = serde_json::json!(st.top.iter().map(|w| num(w.halfwidth)).collect::<Vec<_>>());
    }
    rec
}

/// `sensitivity.cases` and `sensitivity.target_case` must name cases the study runs.
fn check_cases(s: &SensitivitySpec, base: &StudyPlan, path: &Path) -> Result<()> {
    let run: Vec<&str> = base.cases.iter().map(|c| c.name.as_str()).collect();
    let named = s.cases.iter().flatten().enumerate().map(|(i, c)| (format!("sensitivity.cases[{i}]"), c));
    for (field, case) in named.chain(s.target_case.iter().map(|c| ("sensitivity.target_case".to_owned(), c))) {
        if !run.contains(&case.as_str()) {
            let fix = format!("name one of {}", run.join(", "));
            return Err(Error::input(
                src(path),
                field,
                format!("case {case:?} is not run by the study (cases.run: {})", run.join(", ")),
                Some(&fix),
            ));
        }
    }
    Ok(())
}

/// How far a sensitivity study's realizations run, written into the points' study files (so each
/// point's `study.json` says so) unless the file sets it: `output.curves = "to-outputs"`, or
/// `"to-horizon"` when an output is an end-of-run value ([`qoi::END_OF_RUN`]). Returns the
/// pass count every history must reach for `at_passes`.
fn set_curves(tree: &mut spec::Tree, s: &SensitivitySpec, path: &Path) -> Result<f64> {
    let mut end = qoi::end_of_run(s.outputs.as_deref());
    // A history-matching design's targets may be values at the horizon (p_fatigue_failure, a
    // quantity @N of any N): its realizations run to the horizon.
    if s.design == Some(DesignKind::SpaceFilling) && end.is_empty() {
        end.push("the history-matching targets".to_owned());
    }
    let set = tree.get("output").and_then(|o| o.get("curves")).and_then(|c| c.as_str()).map(str::to_owned);
    match set.as_deref() {
        Some("to-outputs") if !end.is_empty() => {
            return Err(Error::input(
                src(path),
                "output.curves",
                format!(
                    "\"to-outputs\" ends realizations before the horizon, but sensitivity.outputs {} {} at the end of the run",
                    if s.outputs.is_none() { "(all, by default) include" } else { "include" },
                    end.join(", ")
                ),
                Some("use their values at stated pass counts (sensitivity.at_passes, e.g. rut_p95_mm@1500000) instead, or set output.curves = \"to-horizon\""),
            ));
        }
        None => {
            let output = tree.entry("output").or_insert_with(|| toml::Value::Table(Default::default()));
            let mode = if end.is_empty() { "to-outputs" } else { "to-horizon" };
            if let Some(t) = output.as_table_mut() {
                t.insert("curves".into(), toml::Value::String(mode.into()));
            }
        }
        _ => {}
    }
    Ok(s.at_passes.iter().copied().fold(0.0, f64::max))
}

fn flatten(e: Error, out: &mut Vec<Error>) {
    match e {
        Error::Inputs(v) => v.into_iter().for_each(|e| flatten(e, out)),
        other => out.push(other),
    }
}

fn check_cap(path: &Path, points: f64, base: &StudyPlan) -> Result<()> {
    let per_point = plan::realization_count(base) as f64;
    let total = points * per_point;
    if total > MAX_REALIZATIONS as f64 {
        return Err(Error::input(
            src(path),
            "sensitivity",
            format!(
                "the design expands to {total:.0} realizations ({points:.0} points × {per_point:.0} per point), more than {MAX_REALIZATIONS}"
            ),
            Some("use fewer trajectories, samples or levels, or fewer study.replicates"),
        ));
    }
    Ok(())
}

impl SensitivityStudy {
    /// The same study at other unit points of its factors (a later history-matching wave):
    /// every point validated as at [`load`].
    pub fn with_points(&self, unit: Vec<Vec<f64>>) -> Result<SensitivityStudy> {
        let frame = Frame {
            spec: self.spec.clone(),
            factors: self.factors.clone(),
            tree: self.tree.clone(),
            base_name: self.name.clone(),
            seed: self.seed,
            design_seed: self.design_seed,
            output_dir: self.output_dir.clone(),
            source: self.source.clone(),
            needs_passes: self.needs_passes,
        };
        expand(frame, Layout::SpaceFilling, unit, None)
    }

    /// `design.parquet`: every point's factor values and unit coordinates.
    pub fn design_rows(&self) -> Vec<DesignRow> {
        let mut rows = Vec::new();
        for (p, vals) in self.values.iter().enumerate() {
            for (i, v) in vals.iter().enumerate() {
                rows.push(DesignRow {
                    point: p as u32,
                    factor: self.factors[i].name.clone(),
                    value: factors::number(v),
                    label: factors::text(v),
                    unit_coordinate: Some(self.unit[p][i]).filter(|x| x.is_finite()),
                });
            }
        }
        rows
    }

    /// Point `p`'s factor values by factor name (`wlppm plan --json`).
    pub fn values_json(&self, p: usize) -> serde_json::Map<String, serde_json::Value> {
        self.factors
            .iter()
            .zip(&self.values[p])
            .map(|(f, v)| (f.name.clone(), serde_json::to_value(v).unwrap_or_default()))
            .collect()
    }

    /// Design points.
    pub fn points(&self) -> usize {
        self.plans.len()
    }

    /// Realizations over all points.
    pub fn realizations(&self) -> u64 {
        self.plans.iter().map(plan::realization_count).sum()
    }

    /// The directory of point `p` under `out`.
    pub fn point_dir(out: &Path, p: usize) -> PathBuf {
        out.join("points").join(format!("p{p:05}"))
    }
}

/// What a sensitivity run did.
#[derive(Debug, Clone, Default)]
pub struct SensitivityReport {
    /// Per point runner reports.
    pub runs: Vec<RunReport>,
    /// Distinct structures (table sets) and the seconds spent building them.
    pub tables: (usize, f64),
    /// Seconds running the points.
    pub run_s: f64,
    /// True when the analysis was written (a whole run; shards need `merge`).
    pub analysed: bool,
    /// The analysis' warnings (intervals outside [0, 1], S1 above ST, ΣS1 above 1, censoring).
    pub warnings: Vec<String>,
    /// True when `cancel` stopped the run before every point was done (resumable).
    pub interrupted: bool,
}

/// Key of a structure's tables: the layers (nominal asphalt thickness, Poisson's ratio, the
/// layers below), `dx`, the viscous method and the table resolution. The thickness range (which
/// also depends on the thickness CoV), the modulus range and the tyres are unions over the points.
fn structure_key(p: &StudyPlan) -> String {
    format!(
        "{:?}|{:?}|{:?}|{:?}|{:?}|{:?}|{}|{}",
        p.base.lower,
        p.base.asphalt.thickness_m,
        p.base.asphalt.poisson,
        p.base.section.dx_m,
        p.base.damage.viscous_method,
        p.base.damage.subgrade_strain_position,
        p.numerics.table_thickness_nodes,
        p.numerics.table_modulus_nodes
    )
}

/// How many table sets [`build_tables`] builds: the design's distinct structures.
pub fn table_sets(s: &SensitivityStudy) -> usize {
    let keys: std::collections::HashSet<String> = s.plans.iter().map(structure_key).collect();
    keys.len()
}

/// Most factor corners [`corner_plans`] builds (beyond it the tables span the points alone).
pub const MAX_CORNERS: usize = 4096;

/// The study at every corner of the factors: each continuous factor at both ends of its range,
/// each discrete factor at each value (the paper-rule L2 at the base study's law: the subgrade
/// law does not enter the influence tables). Corners the study validation refuses are left out;
/// more than [`MAX_CORNERS`] corners give none.
pub fn corner_plans(s: &SensitivityStudy) -> Vec<StudyPlan> {
    let choices: Vec<Vec<Option<toml::Value>>> = s
        .factors
        .iter()
        .map(|f| match (&f.target, &f.dist) {
            (Target::PaperL2 | Target::PaperRuleL1, _) => vec![None],
            (_, factors::Dist::Discrete(v, _)) => v.iter().cloned().map(Some).collect(),
            _ => vec![Some(factor_value(f, 0.0)), Some(factor_value(f, 1.0))],
        })
        .collect();
    let count = choices.iter().try_fold(1usize, |n, c| n.checked_mul(c.len()));
    if count.is_none_or(|n| n > MAX_CORNERS) {
        return Vec::new();
    }
    let mut corners: Vec<Vec<&Option<toml::Value>>> = vec![Vec::new()];
    for c in &choices {
        corners = corners.into_iter().flat_map(|p| c.iter().map(move |v| [p.clone(), vec![v]].concat())).collect();
    }
    corners
        .into_iter()
        .filter_map(|vals| {
            let mut t = s.tree.clone();
            for (f, v) in s.factors.iter().zip(vals) {
                if let (Target::Field { path, scale, .. }, Some(v)) = (&f.target, v) {
                    factors::set(&mut t, path, v, *scale).ok()?;
                }
            }
            spec::from_tree(t, &s.source, 0).ok()
        })
        .collect()
}

/// Factor `f`'s study-file value at unit coordinate `u` (its quantile, typed as its field).
fn factor_value(f: &Factor, u: f64) -> toml::Value {
    let v = f.dist.quantile(u);
    match (&f.target, factors::number(&v)) {
        (Target::Field { kind, scale: false, .. }, Some(n)) => factors::typed_number(n, *kind),
        _ => v,
    }
}

/// Builds one table set per distinct structure of the design (union of modulus ranges and
/// tyres); returns the sets and each point's set index.
pub fn build_tables(s: &SensitivityStudy) -> Result<(Vec<StudyInfluences>, Vec<usize>)> {
    /// One table set being gathered: the first design point with its structure, the union of
    /// the points' thickness and modulus ranges, and their tyres.
    struct Gathered {
        first: usize,
        thickness: (f64, f64),
        modulus: (f64, f64),
        tyres: Vec<Tyre>,
    }
    let mut keys: Vec<String> = Vec::new();
    let mut acc: Vec<Gathered> = Vec::new();
    let mut of_point = Vec::with_capacity(s.plans.len());
    for (i, p) in s.plans.iter().enumerate() {
        let key = structure_key(p);
        let h = StudyInfluences::thickness_range(p);
        let fleets: Vec<&crate::vehicle::Fleet> = p.fleets.iter().map(|f| &f.1).collect();
        let e = influences::modulus_range(&p.base, fleets.iter().copied(), h);
        let tyres = influences::tyres_of(fleets.iter().copied());
        let k = match keys.iter().position(|x| *x == key) {
            Some(k) => k,
            None => {
                keys.push(key);
                acc.push(Gathered { first: i, thickness: h, modulus: e, tyres: Vec::new() });
                keys.len() - 1
            }
        };
        let a = &mut acc[k];
        a.thickness = (a.thickness.0.min(h.0), a.thickness.1.max(h.1));
        a.modulus = (a.modulus.0.min(e.0), a.modulus.1.max(e.1));
        for t in tyres {
            if !a.tyres.contains(&t) {
                a.tyres.push(t);
            }
        }
        of_point.push(k);
    }
    // The corners widen the ranges of the structures they share with the design.
    for p in corner_plans(s) {
        let Some(k) = keys.iter().position(|x| *x == structure_key(&p)) else { continue };
        let h = StudyInfluences::thickness_range(&p);
        let fleets: Vec<&crate::vehicle::Fleet> = p.fleets.iter().map(|f| &f.1).collect();
        let e = influences::modulus_range(&p.base, fleets.iter().copied(), h);
        let a = &mut acc[k];
        a.thickness = (a.thickness.0.min(h.0), a.thickness.1.max(h.1));
        a.modulus = (a.modulus.0.min(e.0), a.modulus.1.max(e.1));
        for t in influences::tyres_of(fleets.iter().copied()) {
            if !a.tyres.contains(&t) {
                a.tyres.push(t);
            }
        }
    }
    let sets = acc
        .iter()
        .map(|a| {
            let p = &s.plans[a.first];
            StudyInfluences::build_ranges(
                &p.base,
                &a.tyres,
                a.thickness,
                a.modulus,
                p.numerics.table_thickness_nodes,
                p.numerics.table_modulus_nodes,
            )
        })
        .collect::<Result<Vec<_>>>()?;
    Ok((sets, of_point))
}

/// The marker file of a sensitivity results directory.
pub const MARKER: &str = "sensitivity.json";

/// Checks the output directory and every point directory without writing anything.
pub fn check_out(
    s: &SensitivityStudy,
    out: &Path,
    threads: Option<usize>,
    shard: Option<store::Shard>,
    resume: bool,
) -> Result<()> {
    if out.exists() {
        let foreign = std::fs::read_dir(out)
            .map_err(|e| Error::io(out, e))?
            .filter_map(|e| e.ok())
            .map(|e| e.file_name().to_string_lossy().into_owned())
            .filter(|n| !is_ours(n))
            .collect::<Vec<_>>();
        if !foreign.is_empty() {
            return Err(Error::input(
                out.display().to_string(),
                "--out",
                format!("holds files that are not a sensitivity study's results ({})", foreign.join(", ")),
                Some("point --out at a new or empty directory, or at this sensitivity study's results"),
            ));
        }
    }
    for (p, pl) in s.plans.iter().enumerate() {
        let opts = point_options(out, p, threads, shard, resume);
        runner::check_out_dir(pl, &s.point_bytes[p], &opts)?;
    }
    Ok(())
}

fn is_ours(name: &str) -> bool {
    ["points", "figures", "report.md", MARKER, "sensitivity.csv", "study.toml", "study.json"].contains(&name)
        || name.ends_with(".parquet")
        || name.contains(".tmp-")
        || store::lock::is_lock_file(name)
}

fn point_options(
    out: &Path,
    p: usize,
    threads: Option<usize>,
    shard: Option<store::Shard>,
    resume: bool,
) -> RunOptions {
    RunOptions { out_dir: SensitivityStudy::point_dir(out, p), threads, shard, resume, ..RunOptions::default() }
}

/// Whether `out` holds a sensitivity run's results (finished or not).
pub fn holds_results(out: &Path) -> bool {
    out.join(MARKER).is_file() || out.join("points").is_dir() || crate::matching::study::holds_results(out)
}

/// Whether `out` holds a finished, analysed sensitivity study.
pub fn holds_finished(out: &Path) -> bool {
    out.join(MARKER).is_file() || crate::matching::study::holds_finished(out)
}

/// Runs every design point (or one shard of each) into `out`, then, for a whole run, analyses.
/// `on_group` is called after each finished group with its realization count.
pub fn run(
    s: &SensitivityStudy,
    out: &Path,
    threads: Option<usize>,
    shard: Option<store::Shard>,
    resume: bool,
    cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    on_group: &(dyn Fn(u64, bool) + Sync),
) -> Result<SensitivityReport> {
    let mut report = run_points(s, out, threads, shard, resume, cancel, on_group)?;
    if shard.is_none() && !report.interrupted {
        report.warnings = analyse(s, out)?;
        report.analysed = true;
    }
    Ok(report)
}

/// [`run`] without the analysis: every design point (or one shard of each) into `out`.
pub fn run_points(
    s: &SensitivityStudy,
    out: &Path,
    threads: Option<usize>,
    shard: Option<store::Shard>,
    resume: bool,
    cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    on_group: &(dyn Fn(u64, bool) + Sync),
) -> Result<SensitivityReport> {
    check_out(s, out, threads, shard, resume)?;
    let t0 = Instant::now();
    let (sets, of_point) = runner::with_threads(threads, || build_tables(s))??;
    let table_s = t0.elapsed().as_secs_f64();
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    let t1 = Instant::now();
    let mut runs = Vec::with_capacity(s.points());
    let mut interrupted = false;
    for (p, pl) in s.plans.iter().enumerate() {
        let opts = RunOptions { cancel: cancel.clone(), ..point_options(out, p, threads, shard, resume) };
        if opts.cancelled() {
            interrupted = true;
            break;
        }
        let lock = runner::open_out_dir(pl, &s.point_bytes[p], &opts)?;
        store::write_atomic(&opts.out_dir.join("study.json"), &s.point_bytes[p])?;
        let r = runner::run_study(pl, &s.point_bytes[p], &sets[of_point[p]], &opts, &lock, on_group)?;
        interrupted |= r.interrupted;
        runs.push(r);
        if interrupted {
            break;
        }
    }
    let run_s = t1.elapsed().as_secs_f64();
    Ok(SensitivityReport {
        runs,
        tables: (sets.len(), table_s),
        run_s,
        analysed: false,
        warnings: Vec::new(),
        interrupted,
    })
}

/// Merges the shards of every point (`wlppm merge` on a sensitivity directory), then analyses;
/// returns the analysis' warnings.
pub fn merge(s: &SensitivityStudy, out: &Path) -> Result<Vec<String>> {
    for (p, pl) in s.plans.iter().enumerate() {
        runner::merge(pl, &s.point_bytes[p], &SensitivityStudy::point_dir(out, p))?;
    }
    analyse(s, out)
}

/// Statistics of one point's replicates for point_summary: (mean, median, sd), only when
/// every replicate is known (the common-random-number rule of the indices).
fn summary_of(v: &[Obs]) -> (Option<f64>, Option<f64>, Option<f64>) {
    let Some(mut d) = v.iter().map(|o| o.value()).collect::<Option<Vec<f64>>>().filter(|d| !d.is_empty()) else {
        return (None, None, None);
    };
    let n = d.len();
    let mean = d.iter().sum::<f64>() / n as f64;
    let sd = (n >= 2).then(|| (d.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64).sqrt());
    d.sort_by(f64::total_cmp);
    let median = if n % 2 == 1 { d[n / 2] } else { 0.5 * (d[n / 2 - 1] + d[n / 2]) };
    (Some(mean), Some(median), sd)
}

/// Reads every point's quantities and writes design.parquet, point_summary.parquet,
/// sensitivity.parquet (and .csv), convergence.parquet (Sobol'), sensitivity.json, report.md
/// and the figures. Returns the analysis' warnings.
pub fn analyse(s: &SensitivityStudy, out: &Path) -> Result<Vec<String>> {
    let mut values: Vec<PointValues> = Vec::with_capacity(s.points());
    for (p, pl) in s.plans.iter().enumerate() {
        values.push(qoi::point_values(pl, &SensitivityStudy::point_dir(out, p), &s.spec.at_passes)?);
    }
    let mut outputs: Vec<String> = match &s.spec.outputs {
        Some(o) => o.clone(),
        None => QOIS.iter().map(|q| q.0.to_owned()).collect(),
    };
    for name in qoi::at_pass_names(&s.spec.at_passes) {
        if !outputs.contains(&name) {
            outputs.push(name);
        }
    }
    let cases: Vec<String> = match &s.spec.cases {
        Some(c) => c.clone(),
        None => s.plans[0].cases.iter().map(|c| c.name.clone()).collect(),
    };
    let mut series = Vec::new();
    for case in &cases {
        for o in &outputs {
            let key = (case.clone(), o.clone());
            let per_point = values.iter().map(|v| v.get(&key).cloned().unwrap_or_default()).collect();
            series.push(Series { case: case.clone(), output: o.clone(), per_point });
        }
    }
    let meta = TableMeta { study: s.name.clone(), seed: s.seed };

    let design_rows = s.design_rows();
    // point_summary.parquet
    let mut summary_rows = Vec::new();
    for sr in &series {
        for (p, v) in sr.per_point.iter().enumerate() {
            let (mean, median, sd) = summary_of(v);
            summary_rows.push(PointSummaryRow {
                point: p as u32,
                case: sr.case.clone(),
                output: sr.output.clone(),
                replicates: v.len() as u32,
                defined: v.iter().filter(|o| o.value().is_some()).count() as u32,
                censored: v.iter().filter(|o| matches!(o, Obs::Censored(_))).count() as u32,
                mean,
                median,
                sd,
            });
        }
    }
    let level = s.spec.confidence.unwrap_or(factors::DEFAULT_CONFIDENCE);
    let boot = Bootstrap { resamples: s.spec.bootstrap.unwrap_or(1000), level, seed: 0 };
    let mut a = analysis::analyse(s, &series, boot);
    let target = target_status(s, &mut a);
    store::write_whole(out, &design_rows, &meta)?;
    store::write_whole(out, &summary_rows, &meta)?;
    store::write_whole(out, &a.rows, &meta)?;
    if matches!(s.layout, Layout::Sobol(_)) {
        store::write_whole(out, &a.convergence, &meta)?;
    }
    store::write_atomic(&out.join("sensitivity.csv"), analysis::csv(&a.rows).as_bytes())?;
    let (_, columns) = factors::columns(&s.factors);
    let doc = serde_json::json!({
        "study": s.name, "seed": s.seed, "design": s.spec.design.map(|d| d.name()),
        "design_seed": s.design_seed, "points": s.points(), "realizations": s.realizations(),
        "replicates": s.plans[0].replicates, "confidence_level": level, "bootstrap_resamples": boot.resamples,
        "second_order": s.spec.second_order,
        "factors": s.factors.iter().map(|f| f.name.clone()).collect::<Vec<_>>(),
        "names": columns,
        "results": a.results,
        "target": target,
        "warnings": a.warnings,
    });
    let text =
        serde_json::to_string_pretty(&doc).map_err(|e| Error::numerical("sensitivity.json", e.to_string()))? + "\n";
    store::write_atomic(&out.join(MARKER), text.as_bytes())?;
    super::report::write(s, out, &a, &summary_rows)?;
    Ok(a.warnings)
}
