//! Reading a results directory for the report: only DIR's files (Parquet tables, summary.json and
//! the study copy), never in-memory state of a run.
//!
//! Two kinds of directory are recognised:
//!
//! * **run** (`wlppm run` / `wlppm merge`): `summary.json` ([`StudySummary`]),
//!   `group_summary.parquet`, `curves.parquet`, the part folders `realizations/`, `profiles/`,
//!   `thickness/`, and `study.toml` (or `study.json`);
//! * **instance** (`wlppm simulate`): `summary.json` (one realization), `histories.parquet`,
//!   `profiles.parquet`, `thickness.parquet`, written whole.
//!
//! What is read, and why:
//!
//! | figure / table | run | instance |
//! |---|---|---|
//! | group tables, PLRF/SE bars | `group_summary.parquet` | `summary.json` (lives only) |
//! | rut95 / fatigue95 vs passes | `curves.parquet` (median, 5–95 % band) | `histories.parquet` |
//! | surface profiles | `profiles/` (lowest replicate kept) | `profiles.parquet` |
//! | thickness field | `thickness/` (first part holding the chosen realization) | `thickness.parquet` |
//! | final mean rut, failed realizations | `realizations/` | `summary.json` |
//!
//! Every error names the file: a missing directory or file ([`Error::Io`] / [`Error::Input`] with
//! the fix), a corrupt or foreign table (from [`store::read_table_with_meta`]), a table of another
//! study than summary.json's.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use crate::aggregate::{value_at, Criteria, GroupSummary, StudySummary, SummaryStats};
use crate::simulation::FailureMode;
use crate::store::{
    self, CurveRow, GroupSummaryRow, HistoryRow, InstanceSummary, ProfileRow, RealizationRow, Table, ThicknessRow,
    SUMMARY_FILE,
};
use crate::study::spec::{self, CaseDef, StudyFile};
use crate::{Error, Result};

/// Which command wrote the directory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DirKind {
    /// `wlppm run` / `wlppm merge`: part folders, many replicates, aggregated tables.
    Run,
    /// `wlppm simulate`: one realization, tables written whole.
    Instance,
}

/// One case of the study, in study order.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseInfo {
    /// Case name (the paper's are "0"–"3").
    pub name: String,
    /// Its definition (from the study copy, or the paper's table for "0"–"3"); `None` if unknown.
    pub def: Option<CaseDef>,
}

/// What the report knows about the study.
#[derive(Debug, Clone)]
pub struct StudyInfo {
    /// Study name.
    pub name: String,
    /// Study seed.
    pub seed: u64,
    /// Realizations in the study's plan (run) or 1 (instance).
    pub realizations: u64,
    /// The study's free-text description, if the study copy has one.
    pub description: Option<String>,
    /// Critical/failure thresholds and the Eq 18/19 cases.
    pub criteria: Criteria,
    /// The file the criteria came from (`study.toml`), or `None` when they are the defaults.
    pub criteria_source: Option<String>,
    /// Cases in study order.
    pub cases: Vec<CaseInfo>,
    /// The parsed study copy, when DIR has one.
    pub file: Option<StudyFile>,
}

impl StudyInfo {
    /// Index of `case` in study order (for colours); cases not listed come last.
    pub fn case_index(&self, case: &str) -> usize {
        self.cases.iter().position(|c| c.name == case).unwrap_or(self.cases.len())
    }
}

/// Median and 5–95 % band over replicates of one quantity, per increment.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct BandSeries {
    /// Median over replicates (the single value for an instance).
    pub median: Vec<f64>,
    /// 5th percentile over replicates.
    pub p05: Vec<f64>,
    /// 95th percentile over replicates.
    pub p95: Vec<f64>,
}

/// The history curves of one (L2, fleet, case) group.
#[derive(Debug, Clone, PartialEq)]
pub struct CurveSeries {
    /// Subgrade rut exponent L2.
    pub l2: f64,
    /// Subgrade rut constant L1 (mm).
    pub l1_mm: f64,
    /// Fleet name.
    pub fleet: String,
    /// Case name.
    pub case: String,
    /// Replicates behind the band (1 for an instance: no band).
    pub replicates: u32,
    /// Cumulative passes per increment.
    pub passes: Vec<f64>,
    /// 95th-percentile rut depth (mm).
    pub rut_p95_mm: BandSeries,
    /// 95th-percentile fatigue damage (Miner sum).
    pub fatigue_p95: BandSeries,
    /// Mean rut depth (mm) and its asphalt part, per increment — instance only.
    pub rut_mean_mm: Option<(Vec<f64>, Vec<f64>)>,
    /// Passes by which half of the replicates had reached the model-validity stop
    /// (`realizations.stopped_passes`): from there on the median curve holds frozen states.
    /// `None` when fewer than half stopped (and for an instance, whose stop is not recorded).
    pub stop_half_passes: Option<f64>,
}

/// Final-state statistics of one group over its finished realizations.
#[derive(Debug, Clone, PartialEq)]
pub struct FinalState {
    /// Cumulative passes at the end of the histories (at most the horizon when it was extended:
    /// the final state is that at the horizon).
    pub passes: SummaryStats,
    /// Final mean rut depth (mm).
    pub rut_mean_mm: SummaryStats,
    /// Final mean asphalt (viscous) rut (mm).
    pub rut_asphalt_mean_mm: SummaryStats,
    /// Final 95th-percentile rut depth (mm).
    pub rut_p95_mm: SummaryStats,
    /// Spatial repeatability of the fleet's forces on the initial road (dynamic cases; n = 0
    /// otherwise): `realizations.force_correlation`.
    pub force_correlation: SummaryStats,
    /// `realizations.force_concentration`.
    pub force_concentration: SummaryStats,
    /// Realizations stopped by the model-validity stop before their failure life.
    pub stopped_before_failure: usize,
}

/// A realization that ended in an error.
#[derive(Debug, Clone, PartialEq)]
pub struct FailedRealization {
    /// Its key as text (`case=… l2=… fleet=… replicate=…`).
    pub id: String,
    /// The recorded error message.
    pub message: String,
}

/// The thickness field of the realization drawn in Fig 5.
#[derive(Debug, Clone, PartialEq)]
pub struct ThicknessPick {
    /// Why this realization (e.g. "replicate 0 of the reference case 3").
    pub which: String,
    /// Its rows (sub-sections in order).
    pub rows: Vec<ThicknessRow>,
}

/// Everything the figures and report.md are drawn from.
#[derive(Debug, Clone)]
pub struct ReportData {
    /// The results directory.
    pub dir: PathBuf,
    /// Which command wrote it.
    pub kind: DirKind,
    /// Study facts.
    pub study: StudyInfo,
    /// Per (L2, fleet, case), study order.
    pub groups: Vec<GroupSummary>,
    /// Final state per group, same order as `groups` (`None` where no realization finished).
    pub finals: Vec<Option<FinalState>>,
    /// History curves per group, study order.
    pub curves: Vec<CurveSeries>,
    /// Profile rows of the lowest replicate in the profiles table (empty if none).
    pub profiles: Vec<ProfileRow>,
    /// The thickness field for Fig 5, if the table has rows.
    pub thickness: Option<ThicknessPick>,
    /// Realizations that ended in an error.
    pub failed: Vec<FailedRealization>,
    /// Realizations that reached the model-validity stop (`realizations.stopped_passes` set).
    pub stopped: usize,
    /// Each of those: (L2, L1 mm, fleet, case, replicate, passes at the stop), in table order.
    pub stopped_at: Vec<(f64, f64, String, String, u32, f64)>,
    /// Instance warnings recorded in summary.json.
    pub warnings: Vec<String>,
    /// The files read, relative to DIR, in reading order (listed in report.md).
    pub sources: Vec<String>,
}

fn not_wlppm(dir: &Path, problem: &str) -> Error {
    Error::input(
        dir.display().to_string(),
        "(directory)",
        problem,
        Some("pass a results directory written by `wlppm run`, `wlppm merge` or `wlppm simulate`"),
    )
}

/// Loads a results directory (see the module doc for what is read).
pub fn load(dir: &Path) -> Result<ReportData> {
    match std::fs::metadata(dir) {
        Ok(m) if m.is_dir() => {}
        Ok(_) => return Err(not_wlppm(dir, "is not a directory")),
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => {
            return Err(Error::input(
                dir.display().to_string(),
                "(directory)",
                "does not exist",
                Some("run `wlppm run STUDY --out DIR` or `wlppm simulate STUDY --out DIR` first"),
            ))
        }
        Err(e) => return Err(Error::io(dir, e)),
    }
    if dir.join("histories.parquet").is_file() {
        return load_instance(dir);
    }
    if store::whole_path(dir, GroupSummaryRow::NAME).is_file() {
        return load_run(dir);
    }
    if dir.join(store::MANIFEST_FILE).is_file() || dir.join(HistoryRow::NAME).is_dir() {
        return Err(Error::input(
            store::whole_path(dir, GroupSummaryRow::NAME).display().to_string(),
            "(file)",
            "is missing: the run is not complete or not aggregated yet",
            Some("finish it with `wlppm run STUDY --out DIR --resume`, or run `wlppm merge DIR` after the shards"),
        ));
    }
    Err(not_wlppm(dir, "has no summary.json with group_summary.parquet (run) or histories.parquet (simulate)"))
}

fn read_text(path: &Path) -> Result<String> {
    let bytes = std::fs::read(path).map_err(|e| Error::io(path, e))?;
    String::from_utf8(bytes).map_err(|_| {
        Error::input(
            path.display().to_string(),
            "(file)",
            "is not UTF-8 text",
            Some("this copy is damaged: rerun the study (or the instance) into this directory to rewrite it"),
        )
    })
}

fn check_study(path: &Path, meta: &store::FileMeta, study: &str, seed: u64) -> Result<()> {
    if meta.study != study || meta.seed != seed {
        return Err(Error::input(
            path.display().to_string(),
            "wlppm.study",
            format!(
                "belongs to study {:?} (seed {}), but summary.json is of study {:?} (seed {})",
                meta.study, meta.seed, study, seed
            ),
            Some("the directory mixes the output of two studies; rerun the study into an empty directory"),
        ));
    }
    Ok(())
}

/// Reads a whole table and checks it belongs to the study.
fn read_whole<T: Table>(dir: &Path, study: &str, seed: u64, sources: &mut Vec<String>) -> Result<Vec<T>> {
    let path = store::whole_path(dir, T::NAME);
    if !path.is_file() {
        return Err(Error::input(
            path.display().to_string(),
            "(file)",
            "is missing",
            Some("regenerate the directory with `wlppm run` / `wlppm merge` / `wlppm simulate`"),
        ));
    }
    let (rows, meta) = store::read_table_with_meta::<T>(&path)?;
    check_study(&path, &meta, study, seed)?;
    sources.push(format!("{}.parquet", T::NAME));
    Ok(rows)
}

/// Reads the study copy (`study.toml` / `study.json`) if there is one.
fn read_study_copy(dir: &Path, sources: &mut Vec<String>) -> Result<Option<StudyFile>> {
    for name in ["study.toml", "study.json"] {
        let path = dir.join(name);
        if path.is_file() {
            let text = read_text(&path)?;
            let file = spec::parse(&text, &path)?;
            sources.push(name.to_owned());
            return Ok(Some(file));
        }
    }
    Ok(None)
}

fn case_infos(names: &[String], file: Option<&StudyFile>) -> Vec<CaseInfo> {
    names
        .iter()
        .map(|n| {
            let def =
                file.and_then(|f| f.cases.custom.iter().find(|c| &c.name == n).cloned()).or_else(|| CaseDef::paper(n));
            CaseInfo { name: n.clone(), def }
        })
        .collect()
}

fn study_info(
    name: String,
    seed: u64,
    realizations: u64,
    case_names: &[String],
    file: Option<StudyFile>,
    copy_name: Option<&str>,
) -> StudyInfo {
    let criteria = file.as_ref().map(|f| f.criteria.clone()).unwrap_or_default();
    StudyInfo {
        name,
        seed,
        realizations,
        description: file.as_ref().and_then(|f| f.study.description.clone()),
        criteria,
        criteria_source: file.as_ref().and(copy_name.map(str::to_owned)),
        cases: case_infos(case_names, file.as_ref()),
        file,
    }
}

fn same_law(a_l2: f64, a_l1: f64, b_l2: f64, b_l1: f64) -> bool {
    a_l2.to_bits() == b_l2.to_bits() && a_l1.to_bits() == b_l1.to_bits()
}

type GroupId = (u64, u64, String, String);

fn gid(l2: f64, l1: f64, fleet: &str, case: &str) -> GroupId {
    (l2.to_bits(), l1.to_bits(), fleet.to_owned(), case.to_owned())
}

fn load_run(dir: &Path) -> Result<ReportData> {
    let mut sources = Vec::new();
    let summary_path = dir.join(SUMMARY_FILE);
    let summary: StudySummary = serde_json::from_str(&read_text(&summary_path)?).map_err(|e| {
        Error::input(
            summary_path.display().to_string(),
            "(file)",
            format!("is not the summary.json of `wlppm run`: {e}"),
            Some("regenerate it with `wlppm merge DIR`"),
        )
    })?;
    sources.push(SUMMARY_FILE.to_owned());
    let (study, seed) = (summary.study.clone(), summary.seed);
    let file = read_study_copy(dir, &mut sources)?;
    let copy_name = sources.last().filter(|s| s.starts_with("study.")).cloned();

    let group_rows: Vec<GroupSummaryRow> = read_whole(dir, &study, seed, &mut sources)?;
    let gs_path = store::whole_path(dir, GroupSummaryRow::NAME);
    let groups: Vec<GroupSummary> = group_rows.iter().map(|r| r.to_group()).collect::<Result<_>>().map_err(|e| {
        Error::input(
            gs_path.display().to_string(),
            "failure_mode",
            e.to_string(),
            Some("the table is damaged: run `wlppm merge DIR` (or rerun the study) to rewrite it"),
        )
    })?;
    if groups.is_empty() {
        return Err(Error::input(
            gs_path.display().to_string(),
            "(rows)",
            "has no groups",
            Some("rerun `wlppm merge DIR`"),
        ));
    }
    let mut case_names: Vec<String> = Vec::new();
    for g in &groups {
        if !case_names.contains(&g.case) {
            case_names.push(g.case.clone());
        }
    }
    if let Some(f) = &file {
        // Study order of the copy wins when it lists the same cases.
        let run = &f.cases.run;
        if case_names.iter().all(|c| run.contains(c)) {
            case_names = run.iter().filter(|c| case_names.contains(c)).cloned().collect();
        }
    }
    let info = study_info(study.clone(), seed, summary.realizations, &case_names, file, copy_name.as_deref());

    // Curves: group consecutive rows of one (L2, L1, fleet, case).
    let curve_rows: Vec<CurveRow> = read_whole(dir, &study, seed, &mut sources)?;
    let mut curves: Vec<CurveSeries> = Vec::new();
    for r in &curve_rows {
        let same = curves
            .last()
            .is_some_and(|c| same_law(c.l2, c.l1_mm, r.l2, r.l1_mm) && c.fleet == r.fleet && c.case == r.case);
        if !same {
            curves.push(CurveSeries {
                l2: r.l2,
                l1_mm: r.l1_mm,
                fleet: r.fleet.clone(),
                case: r.case.clone(),
                replicates: r.replicates,
                passes: Vec::new(),
                rut_p95_mm: BandSeries::default(),
                fatigue_p95: BandSeries::default(),
                rut_mean_mm: None,
                stop_half_passes: None,
            });
        }
        let c = curves.last_mut().expect("pushed above");
        c.passes.push(r.passes);
        c.rut_p95_mm.median.push(r.rut_p95_median_mm);
        c.rut_p95_mm.p05.push(r.rut_p95_p05_mm);
        c.rut_p95_mm.p95.push(r.rut_p95_p95_mm);
        c.fatigue_p95.median.push(r.fatigue_p95_median);
        c.fatigue_p95.p05.push(r.fatigue_p95_p05);
        c.fatigue_p95.p95.push(r.fatigue_p95_p95);
    }

    // Realizations: failed ones and the final state per group.
    let mut failed = Vec::new();
    let mut per_group: BTreeMap<GroupId, Vec<&RealizationRow>> = BTreeMap::new();
    let real_files = store::part_files(dir, RealizationRow::NAME)?;
    let mut real_rows: Vec<RealizationRow> = Vec::new();
    for path in &real_files {
        let (mut rows, meta) = store::read_table_with_meta::<RealizationRow>(path)?;
        check_study(path, &meta, &study, seed)?;
        real_rows.append(&mut rows);
    }
    if !real_files.is_empty() {
        sources.push(format!("{}/ ({} parts)", RealizationRow::NAME, real_files.len()));
    }
    for r in &real_rows {
        if r.is_ok() {
            per_group.entry(gid(r.l2, r.l1_mm, &r.fleet, &r.case)).or_default().push(r);
        } else {
            failed.push(FailedRealization {
                id: r.key().id(),
                message: r.error.clone().unwrap_or_else(|| "(no message recorded)".to_owned()),
            });
        }
    }
    // With an extended horizon a realization's `passes` is how far it ran, while its values at
    // the end of the run are those at the horizon: the final state is at the horizon.
    let extended_from =
        info.file.as_ref().filter(|f| f.traffic.max_horizon_passes.is_some()).map(|f| f.traffic.horizon_passes);
    let mut finals = Vec::with_capacity(groups.len());
    for g in &groups {
        let rows = per_group.get(&gid(g.l2, g.l1_mm, &g.fleet, &g.case));
        finals.push(match rows {
            Some(rows) if !rows.is_empty() => {
                let mut sorted: Vec<&&RealizationRow> = rows.iter().collect();
                sorted.sort_by_key(|r| r.replicate);
                let stat = |f: &dyn Fn(&RealizationRow) -> Option<f64>| {
                    SummaryStats::from_options(sorted.iter().map(|r| f(r)))
                };
                Some(FinalState {
                    passes: stat(&|r| r.passes.map(|p| extended_from.map_or(p, |h| p.min(h))))?,
                    rut_mean_mm: stat(&|r| r.rut_mean_mm)?,
                    rut_asphalt_mean_mm: stat(&|r| r.rut_asphalt_mean_mm)?,
                    rut_p95_mm: stat(&|r| r.rut_p95_mm)?,
                    force_correlation: stat(&|r| r.force_correlation)?,
                    force_concentration: stat(&|r| r.force_concentration)?,
                    stopped_before_failure: sorted
                        .iter()
                        .filter(|r| r.stopped_passes.is_some() && r.failure_passes.is_none())
                        .count(),
                })
            }
            _ => None,
        });
    }

    let profiles = read_profile_parts(dir, &study, seed, &mut sources)?;
    let thickness = pick_thickness_parts(dir, &study, seed, &groups, &info, &mut sources)?;
    let stopped = real_rows.iter().filter(|r| r.stopped_passes.is_some()).count();
    for c in &mut curves {
        let mut at: Vec<f64> = real_rows
            .iter()
            .filter(|r| same_law(c.l2, c.l1_mm, r.l2, r.l1_mm) && r.fleet == c.fleet && r.case == c.case)
            .filter_map(|r| r.stopped_passes)
            .collect();
        at.sort_by(f64::total_cmp);
        // The ⌈n/2⌉-th stop of n replicates: from then on at least half are frozen.
        let half = (c.replicates as usize).div_ceil(2).max(1);
        c.stop_half_passes = at.get(half - 1).copied();
    }

    Ok(ReportData {
        dir: dir.to_path_buf(),
        kind: DirKind::Run,
        study: info,
        groups,
        finals,
        curves,
        profiles,
        thickness,
        failed,
        stopped,
        stopped_at: real_rows
            .iter()
            .filter_map(|r| {
                r.stopped_passes.map(|at| (r.l2, r.l1_mm, r.fleet.clone(), r.case.clone(), r.replicate, at))
            })
            .collect(),
        warnings: Vec::new(),
        sources,
    })
}

/// Profile rows of the lowest replicate over every part (keeps memory small when many
/// replicates have whole profiles).
fn read_profile_parts(dir: &Path, study: &str, seed: u64, sources: &mut Vec<String>) -> Result<Vec<ProfileRow>> {
    let files = store::part_files(dir, ProfileRow::NAME)?;
    let mut kept: Vec<ProfileRow> = Vec::new();
    let mut lowest: Option<u32> = None;
    for path in &files {
        let (rows, meta) = store::read_table_with_meta::<ProfileRow>(path)?;
        check_study(path, &meta, study, seed)?;
        for r in rows {
            match lowest {
                Some(l) if r.replicate > l => {}
                Some(l) if r.replicate == l => kept.push(r),
                _ => {
                    lowest = Some(r.replicate);
                    kept.clear();
                    kept.push(r);
                }
            }
        }
    }
    if !files.is_empty() {
        sources.push(format!("{}/ ({} parts)", ProfileRow::NAME, files.len()));
    }
    Ok(kept)
}

/// The case whose thickness Fig 5 shows: the SE reference case if it is present, else the last
/// case with a random thickness, else the first case.
fn fig5_case(info: &StudyInfo, available: &[String]) -> Option<String> {
    use crate::study::spec::ThicknessKind;
    let reference = &info.criteria.reference_case;
    if available.contains(reference) {
        return Some(reference.clone());
    }
    let random =
        info.cases.iter().rev().find(|c| {
            available.contains(&c.name) && c.def.as_ref().is_some_and(|d| d.thickness == ThicknessKind::Random)
        });
    random.map(|c| c.name.clone()).or_else(|| available.first().cloned())
}

fn thickness_pick(rows: Vec<ThicknessRow>, info: &StudyInfo, kind: DirKind) -> Option<ThicknessPick> {
    let mut cases: Vec<String> = Vec::new();
    for r in &rows {
        if !cases.contains(&r.case) {
            cases.push(r.case.clone());
        }
    }
    let case = fig5_case(info, &cases)?;
    let chosen: Vec<ThicknessRow> = rows.into_iter().filter(|r| r.case == case).collect();
    let first = chosen.first()?;
    let role = if case == info.criteria.reference_case && kind == DirKind::Run {
        format!("the SE reference case {case}")
    } else {
        format!("case {case}")
    };
    let which = format!(
        "replicate {} of {role}, L2 = {}, fleet {}",
        first.replicate,
        crate::report::fmt_l2(first.l2),
        first.fleet
    );
    Some(ThicknessPick { which, rows: chosen })
}

/// Reads thickness parts in file order until the first (law, fleet) group's lowest replicate is
/// complete: a part holds every case of one replicate, so one or two parts suffice.
fn pick_thickness_parts(
    dir: &Path,
    study: &str,
    seed: u64,
    groups: &[GroupSummary],
    info: &StudyInfo,
    sources: &mut Vec<String>,
) -> Result<Option<ThicknessPick>> {
    let files = store::part_files(dir, ThicknessRow::NAME)?;
    let Some(g0) = groups.first() else { return Ok(None) };
    let mut found: Vec<ThicknessRow> = Vec::new();
    let mut read = 0usize;
    for path in &files {
        let (rows, meta) = store::read_table_with_meta::<ThicknessRow>(path)?;
        check_study(path, &meta, study, seed)?;
        read += 1;
        let lowest = rows
            .iter()
            .filter(|r| same_law(r.l2, r.l1_mm, g0.l2, g0.l1_mm) && r.fleet == g0.fleet)
            .map(|r| r.replicate)
            .min();
        if let Some(rep) = lowest {
            found = rows
                .into_iter()
                .filter(|r| same_law(r.l2, r.l1_mm, g0.l2, g0.l1_mm) && r.fleet == g0.fleet && r.replicate == rep)
                .collect();
            break;
        }
    }
    if read > 0 {
        sources.push(format!("{}/ ({} of {} parts)", ThicknessRow::NAME, read, files.len()));
    }
    Ok(thickness_pick(found, info, DirKind::Run))
}

fn single(v: Option<f64>) -> Result<SummaryStats> {
    SummaryStats::from_options([v])
}

fn load_instance(dir: &Path) -> Result<ReportData> {
    let mut sources = Vec::new();
    let summary_path = dir.join(SUMMARY_FILE);
    let s: InstanceSummary = serde_json::from_str(&read_text(&summary_path)?).map_err(|e| {
        Error::input(
            summary_path.display().to_string(),
            "(file)",
            format!("is not the summary.json of `wlppm simulate`: {e}"),
            Some("rerun `wlppm simulate STUDY --out DIR`"),
        )
    })?;
    sources.push(SUMMARY_FILE.to_owned());
    let file = read_study_copy(dir, &mut sources)?;
    let copy_name = sources.last().filter(|n| n.starts_with("study.")).cloned();
    let info = study_info(s.study.clone(), s.seed, 1, std::slice::from_ref(&s.case), file, copy_name.as_deref());

    let failure_mode = match s.failure_mode.as_deref() {
        None => None,
        Some("rut") => Some(FailureMode::Rut),
        Some("fatigue") => Some(FailureMode::Fatigue),
        Some(other) => {
            return Err(Error::input(
                summary_path.display().to_string(),
                "failure_mode",
                format!("must be \"rut\", \"fatigue\" or null, got {other:?}"),
                Some("summary.json is damaged: run `wlppm merge DIR` (or rerun the study) to rewrite it"),
            ))
        }
    };
    let group = GroupSummary {
        l2: s.l2,
        l1_mm: s.l1_mm,
        fleet: s.fleet.clone(),
        case: s.case.clone(),
        replicates: 1,
        failed_realizations: 0,
        validity_stops: u32::from(s.validity_stop.is_some()),
        failure_mode,
        critical_passes: single(s.critical_passes)?,
        failure_passes: single(s.failure_passes)?,
        plrf_percent: single(None)?,
        se_percent: single(None)?,
    };
    let finals = vec![Some(FinalState {
        passes: single(Some(s.passes))?,
        rut_mean_mm: single(Some(s.rut_mean_mm))?,
        rut_asphalt_mean_mm: single(Some(s.rut_asphalt_mean_mm))?,
        rut_p95_mm: single(Some(s.rut_p95_mm))?,
        force_correlation: single(None)?,
        force_concentration: single(None)?,
        stopped_before_failure: 0,
    })];

    let hist: Vec<HistoryRow> = read_whole(dir, &s.study, s.seed, &mut sources)?;
    let hist_path = store::whole_path(dir, HistoryRow::NAME);
    let mine: Vec<&HistoryRow> = hist.iter().filter(|r| r.case == s.case && r.replicate == s.replicate).collect();
    if mine.is_empty() {
        return Err(Error::input(
            hist_path.display().to_string(),
            "(rows)",
            format!("has no rows of case {:?}, replicate {} named in summary.json", s.case, s.replicate),
            Some("rerun `wlppm simulate STUDY --out DIR`"),
        ));
    }
    let col = |f: &dyn Fn(&HistoryRow) -> f64| -> Vec<f64> { mine.iter().map(|r| f(r)).collect() };
    let band = |v: Vec<f64>| BandSeries { median: v.clone(), p05: v.clone(), p95: v };
    let curves = vec![CurveSeries {
        l2: s.l2,
        l1_mm: s.l1_mm,
        fleet: s.fleet.clone(),
        case: s.case.clone(),
        replicates: 1,
        passes: col(&|r| r.passes),
        rut_p95_mm: band(col(&|r| r.rut_p95_mm)),
        fatigue_p95: band(col(&|r| r.fatigue_p95)),
        rut_mean_mm: Some((col(&|r| r.rut_mean_mm), col(&|r| r.rut_asphalt_mean_mm))),
        stop_half_passes: None,
    }];

    let profiles: Vec<ProfileRow> = read_whole(dir, &s.study, s.seed, &mut sources)?;
    let thickness_rows: Vec<ThicknessRow> = read_whole(dir, &s.study, s.seed, &mut sources)?;

    Ok(ReportData {
        dir: dir.to_path_buf(),
        kind: DirKind::Instance,
        study: info.clone(),
        groups: vec![group],
        finals,
        curves,
        profiles,
        thickness: thickness_pick(thickness_rows, &info, DirKind::Instance),
        failed: Vec::new(),
        stopped: 0,
        stopped_at: Vec::new(),
        warnings: s.warnings,
        sources,
    })
}

/// Median, 5th and 95th percentile of a band at `passes`, interpolated along the pass grid.
pub fn band_at(passes: &[f64], band: &BandSeries, at: f64) -> Option<(f64, f64, f64)> {
    Some((value_at(passes, &band.median, at)?, value_at(passes, &band.p05, at)?, value_at(passes, &band.p95, at)?))
}
