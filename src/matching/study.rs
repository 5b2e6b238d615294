//! A history-matching study: a study file with `[[targets]]`, a `[sensitivity]` table of the
//! open inputs with `design = "space-filling"`, and `[history_matching]`. `wlppm run` runs the
//! base study's own settings (`defaults/`), wave 1 (the first points of the scrambled Sobol'
//! sequence), rules points out by their targets' implausibility, picks wave 2 among fresh
//! points of the sequence that every earlier wave's emulated region keeps
//! ([`super::waves::next_wave`]), runs it, and so on.
//!
//! ```text
//! OUT/defaults/          the base study (every factor at the file's value), a plain results directory
//! OUT/wave-1/points/p00000/ …, OUT/wave-1/design.parquet     one sensitivity-like directory per wave
//! OUT/wave-2/ …
//! OUT/implausibility.parquet   per wave, point and target: I, score, mean, variance, dof, censored
//! OUT/history_matching.json, OUT/report.md, OUT/figures/*.svg
//! ```
//!
//! Every wave is a deterministic function of the study file and the earlier waves' results, so
//! `--resume` recomputes the same later waves and continues their points.

use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::implausibility::{not_ruled_out, Rule, TargetFit};
use super::targets;
use super::waves::{self, Region, TargetSurface};
use crate::sensitivity::study::{self as sens, SensitivityReport, SensitivityStudy};
use crate::store::{self, TableMeta};
use crate::study::spec::{self, StudyPlan, TargetSpec};
use crate::{Error, Result};

/// `[history_matching]` as written.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HistoryMatchingSpec {
    /// The cut-off c of the implausibility (default 3, Pukelsheim's three-sigma rule).
    #[serde(default = "d_cutoff")]
    pub cutoff: f64,
    /// "max", "second-max" or "third-max" (default "second-max", as Vernon et al. 2010 with
    /// many targets).
    #[serde(default = "d_rule")]
    pub rule: String,
    /// Points per wave, e.g. [128, 128].
    pub waves: Vec<usize>,
    /// Fresh space-filling candidates screened by the emulated region per later wave (default 16384).
    #[serde(default = "d_candidates")]
    pub candidates: usize,
    /// Bins per factor of the 2-D views (default 6).
    #[serde(default = "d_bins")]
    pub view_bins: usize,
}

fn d_cutoff() -> f64 {
    3.0
}
fn d_rule() -> String {
    "second-max".into()
}
fn d_candidates() -> usize {
    16384
}
fn d_bins() -> usize {
    6
}

impl HistoryMatchingSpec {
    /// The rule.
    pub fn rule(&self) -> Rule {
        match self.rule.as_str() {
            "max" => Rule::Max,
            "third-max" => Rule::ThirdMax,
            _ => Rule::SecondMax,
        }
    }
}

/// A validated history-matching study.
#[derive(Debug, Clone)]
pub struct MatchingStudy {
    /// `[history_matching]`.
    pub spec: HistoryMatchingSpec,
    /// Wave 1 (its points, factors, base tree).
    pub wave1: SensitivityStudy,
    /// The base study itself (every factor at the file's value).
    pub defaults: StudyPlan,
    /// The file's bytes of the base study as the defaults' point file.
    pub defaults_bytes: Vec<u8>,
    /// The targets.
    pub targets: Vec<TargetSpec>,
}

/// Whether study text has a `[history_matching]` table.
pub fn is_matching(text: &str, path: &Path) -> bool {
    spec::parse_tree(text, path).is_ok_and(|t| t.contains_key("history_matching"))
}

/// Whether `out` holds a history-matching run's results (finished or not).
pub fn holds_results(out: &Path) -> bool {
    out.join(MARKER).is_file() || out.join("wave-1").is_dir() || out.join("defaults").is_dir()
}

/// Whether `out` holds a finished history-matching study.
pub fn holds_finished(out: &Path) -> bool {
    out.join(MARKER).is_file()
}

/// The marker file of a finished history-matching directory.
pub const MARKER: &str = "history_matching.json";

fn bad(path: &Path, field: &str, problem: impl Into<String>, fix: &str) -> Error {
    Error::input(path.display().to_string(), field, problem, Some(fix))
}

/// Parses and validates a history-matching study (nothing is run or written).
pub fn load(text: &str, path: &Path) -> Result<MatchingStudy> {
    let mut tree = spec::parse_tree(text, path)?;
    let hm = tree
        .remove("history_matching")
        .ok_or_else(|| bad(path, "history_matching", "is missing", "add [history_matching] with waves = [128, 128]"))?;
    let spec_ = HistoryMatchingSpec::deserialize(hm).map_err(|e| {
        bad(path, "history_matching", e.message().replace('\n', " "), "see [history_matching] in STUDY_FILE.md")
    })?;
    if spec_.waves.is_empty() || spec_.waves.iter().any(|n| !(8..=1 << 14).contains(n)) {
        return Err(bad(
            path,
            "history_matching.waves",
            format!("needs one or more waves of 8 to 16384 points, got {:?}", spec_.waves),
            "e.g. waves = [128, 128]",
        ));
    }
    if !(spec_.cutoff.is_finite() && spec_.cutoff > 0.0) {
        return Err(bad(path, "history_matching.cutoff", format!("must be > 0, got {}", spec_.cutoff), "use 3"));
    }
    if !["max", "second-max", "third-max"].contains(&spec_.rule.as_str()) {
        return Err(bad(
            path,
            "history_matching.rule",
            format!("unknown rule {:?}", spec_.rule),
            "\"max\", \"second-max\" or \"third-max\"",
        ));
    }
    if spec_.candidates < spec_.waves.iter().copied().max().unwrap_or(0) || spec_.candidates > 1 << 15 {
        return Err(bad(
            path,
            "history_matching.candidates",
            format!("must hold at least the largest wave and at most 32768, got {}", spec_.candidates),
            "use 16384",
        ));
    }
    if !(2..=20).contains(&spec_.view_bins) {
        return Err(bad(
            path,
            "history_matching.view_bins",
            format!("must be 2 to 20, got {}", spec_.view_bins),
            "use 6",
        ));
    }
    // Wave 1's size is the design's sample count.
    match tree.get_mut("sensitivity") {
        Some(toml::Value::Table(t)) => {
            if t.get("design").and_then(|d| d.as_str()) != Some("space-filling") {
                return Err(bad(
                    path,
                    "sensitivity.design",
                    "history matching needs the space-filling design",
                    "set design = \"space-filling\" in [sensitivity]",
                ));
            }
            t.insert("samples".into(), toml::Value::Integer(spec_.waves[0] as i64));
        }
        _ => {
            return Err(bad(
                path,
                "sensitivity",
                "history matching needs a [sensitivity] table of the open inputs",
                "add [sensitivity] with design = \"space-filling\" and [[sensitivity.factors]]",
            ))
        }
    }
    let hash = spec::fnv1a64(text.as_bytes());
    let wave1 = sens::load_tree(tree, path, hash)?;
    let defaults = spec::from_tree(wave1.tree.clone(), path, hash)?;
    if defaults.targets.is_empty() {
        return Err(bad(path, "targets", "history matching needs [[targets]]", "add [[targets]] entries"));
    }
    let defaults_bytes = serde_json::to_vec(&toml::Value::Table(wave1.tree.clone())).unwrap_or_default();
    let targets = defaults.targets.clone();
    Ok(MatchingStudy { spec: spec_, wave1, defaults, defaults_bytes, targets })
}

/// The directory of wave `w` (1-based).
pub fn wave_dir(out: &Path, w: usize) -> PathBuf {
    out.join(format!("wave-{w}"))
}

/// One evaluated wave.
#[derive(Debug, Clone)]
pub struct Wave {
    /// The wave's study (its points).
    pub study: SensitivityStudy,
    /// Per point, per target.
    pub fits: Vec<Vec<TargetFit>>,
    /// Per point: not ruled out by the rule.
    pub kept: Vec<bool>,
}

impl Wave {
    /// Point `p`'s target scores.
    pub fn scores(&self, p: usize) -> Vec<f64> {
        self.fits[p].iter().map(|f| f.score).collect()
    }
}

/// Every target's fits at every point of a finished wave in `dir`.
pub fn evaluate(m: &MatchingStudy, s: SensitivityStudy, dir: &Path) -> Result<Wave> {
    let c = m.spec.cutoff;
    let mut fits = Vec::with_capacity(s.points());
    for (p, pl) in s.plans.iter().enumerate() {
        let samples = targets::samples(pl, &SensitivityStudy::point_dir(dir, p))?;
        fits.push(targets::fits(&m.targets, &samples, c));
    }
    let kept =
        fits.iter().map(|f| not_ruled_out(&f.iter().map(|t| t.score).collect::<Vec<_>>(), m.spec.rule(), c)).collect();
    Ok(Wave { study: s, fits, kept })
}

/// The emulated region a wave leaves: one surface per target whose decided, uncensored points
/// are enough to fit (censored points — a bound, not a value — are left out of the fit).
pub fn region(m: &MatchingStudy, w: &Wave) -> Region {
    let mut surfaces = Vec::new();
    for (t, spec_t) in m.targets.iter().enumerate() {
        let means: Vec<f64> =
            w.fits.iter().map(|f| if f[t].bounded || f[t].undecided { f64::NAN } else { f[t].mean }).collect();
        let vars: Vec<f64> = w.fits.iter().map(|f| f[t].variance).collect();
        if let Some(sf) =
            TargetSurface::fit(spec_t.observed, targets::uncertainty(spec_t), &w.study.unit, &means, &vars)
        {
            surfaces.push(sf);
        }
    }
    Region { targets: surfaces, rule: m.spec.rule(), cutoff: m.spec.cutoff }
}

/// The candidates of wave `w` (≥ 2): the `candidates` points of the sequence after wave 1's and
/// after every earlier wave's candidates.
fn candidates(m: &MatchingStudy, w: usize) -> Vec<Vec<f64>> {
    let start = m.spec.waves[0] + (w - 2) * m.spec.candidates;
    sens::space_filling_points(m.wave1.design_seed, m.wave1.factors.len(), start, m.spec.candidates)
}

/// Wave `w`'s study (≥ 2) from the earlier waves: the first candidates every earlier region
/// keeps, with the share of candidates kept (the emulated non-implausible fraction of the space).
/// `None` when no candidate is kept.
pub fn next_study(m: &MatchingStudy, earlier: &[Wave]) -> Result<(Option<SensitivityStudy>, f64)> {
    let w = earlier.len() + 1;
    let regions: Vec<Region> = earlier.iter().map(|e| region(m, e)).collect();
    let cands = candidates(m, w);
    let all = waves::next_wave(&cands, &regions, usize::MAX);
    let share = all.len() as f64 / cands.len() as f64;
    // After the last wave only the share is wanted.
    let Some(&n) = m.spec.waves.get(w - 1).filter(|_| !all.is_empty()) else { return Ok((None, share)) };
    let chosen: Vec<Vec<f64>> = all.iter().take(n).map(|&c| cands[c].clone()).collect();
    Ok((Some(m.wave1.with_points(chosen)?), share))
}

/// Whether every point of wave study `s` has finished (aggregated) in `dir`.
pub fn wave_finished(s: &SensitivityStudy, dir: &Path) -> bool {
    (0..s.points()).all(|p| SensitivityStudy::point_dir(dir, p).join(store::SUMMARY_FILE).is_file())
}

/// The waves whose points are known without running anything: wave 1, and each later wave whose
/// predecessors have finished in `out` (what `wlppm plan` lists).
pub fn known_waves(m: &MatchingStudy, out: &Path) -> Result<Vec<SensitivityStudy>> {
    let mut studies = vec![m.wave1.clone()];
    let mut done: Vec<Wave> = Vec::new();
    for w in 1..m.spec.waves.len() {
        let s = studies[w - 1].clone();
        let dir = wave_dir(out, w);
        if !wave_finished(&s, &dir) {
            break;
        }
        done.push(evaluate(m, s, &dir)?);
        match next_study(m, &done)? {
            (Some(next), _) => studies.push(next),
            (None, _) => break,
        }
    }
    Ok(studies)
}

/// What a history-matching run did.
#[derive(Debug, Default)]
pub struct MatchingReport {
    /// Per wave, the points' runs.
    pub waves: Vec<SensitivityReport>,
    /// True when stopped by `cancel` (resumable).
    pub interrupted: bool,
    /// Realizations run or reused.
    pub realizations: u64,
}

/// Runs the defaults and every wave into `out`, then writes the tables, JSON and report.
pub fn run(
    m: &MatchingStudy,
    out: &Path,
    threads: Option<usize>,
    resume: bool,
    cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
    on_group: &(dyn Fn(u64, bool) + Sync),
) -> Result<MatchingReport> {
    let mut report = MatchingReport::default();
    std::fs::create_dir_all(out).map_err(|e| Error::io(out, e))?;
    // The defaults: one point, the base study as written.
    let def_dir = out.join("defaults");
    {
        let influences = crate::study::run::with_threads(threads, || {
            crate::study::influences::StudyInfluences::for_plan(&m.defaults)
        })??;
        let opts = crate::study::run::RunOptions {
            out_dir: def_dir.clone(),
            threads,
            resume,
            cancel: cancel.clone(),
            ..Default::default()
        };
        let lock = crate::study::run::open_out_dir(&m.defaults, &m.defaults_bytes, &opts)?;
        let r = crate::study::run::run_study(&m.defaults, &m.defaults_bytes, &influences, &opts, &lock, on_group)?;
        if r.interrupted {
            report.interrupted = true;
            return Ok(report);
        }
        report.realizations += r.realizations;
        targets::write_point(&m.defaults, &def_dir)?;
    }
    let mut done: Vec<Wave> = Vec::new();
    let mut shares: Vec<f64> = Vec::new();
    let mut current = Some(m.wave1.clone());
    for w in 1..=m.spec.waves.len() {
        let Some(s) = current.take() else { break };
        let dir = wave_dir(out, w);
        let r = sens::run_points(&s, &dir, threads, None, resume, cancel.clone(), on_group)?;
        let interrupted = r.interrupted;
        report.realizations += s.realizations();
        report.waves.push(r);
        if interrupted {
            report.interrupted = true;
            return Ok(report);
        }
        write_design(&s, &dir)?;
        done.push(evaluate(m, s, &dir)?);
        let (next, share) = next_study(m, &done)?;
        shares.push(share);
        if w < m.spec.waves.len() {
            current = next;
        }
    }
    let def_fits = {
        let samples = targets::samples(&m.defaults, &def_dir)?;
        targets::fits(&m.targets, &samples, m.spec.cutoff)
    };
    super::report::write(m, out, &done, &shares, &def_fits)?;
    Ok(report)
}

/// `design.parquet` of a wave (as a sensitivity study's).
fn write_design(s: &SensitivityStudy, dir: &Path) -> Result<()> {
    store::write_whole(dir, &s.design_rows(), &TableMeta { study: s.name.clone(), seed: s.seed })?;
    Ok(())
}
