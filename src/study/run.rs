//! The runner: executes a plan's chunks on a rayon pool, streams each finished chunk to disk as
//! part files, keeps the manifest current for `--resume`, and aggregates.
//!
//! ## Work, order and determinism
//!
//! A chunk ([`plan::Chunk`]: a block of replicates of one law and fleet, every case of them; one
//! replicate up to 1 024 replicates) is the unit of storage. The unit of parallel work is one
//! replicate block across every law and fleet, so a replicate's random inputs are generated
//! once. A chunk's result depends only on the plan and its index — never on the thread that
//! runs it — and it is written to `DIR/<table>/part-<chunk:06>.parquet` as soon as it finishes,
//! so memory does not grow with the study. One writer thread beside the workers writes the parts
//! and the manifest (the workers hand it at most one unit each in advance), so the files' fsyncs
//! wait beside the computation rather than stalling a worker. The manifest lists finished chunks
//! with their files' sizes and hashes; it is rewritten atomically after every chunk while it lists at most
//! [`MANIFEST_EVERY_CHUNK`] chunks, then at most once per [`MANIFEST_INTERVAL`] (a crash loses at
//! most that much bookkeeping: the chunks finished but not yet listed are recomputed by
//! `--resume`), and at the end. The aggregated tables are computed
//! afterwards by streaming the `series` and `realizations` parts in chunk order through the
//! [`StudyAggregator`], so they are byte-identical for any thread count, any shard split (after
//! `merge`) and after a resume.
//!
//! ## Shards
//!
//! Shard `i` of `n` runs the chunks `c` with `c mod n = i` (round-robin, so every shard gets a
//! similar mix of cases and laws) and writes its own manifest `manifest-shard-IIII-of-NNNN.json`
//! into the shared directory. `merge` checks that the shards belong to one study run, that every
//! chunk is present and intact, and aggregates.
//!
//! ## Crash safety and resume
//!
//! Every file is written to a temporary name, fsynced and renamed over its final name, so a
//! reader (or a resumed run) sees either the old file or the complete new one. The manifest is
//! rewritten (atomically) only *after* all part files of a chunk are in place, so it never lists
//! a chunk whose files are missing. After `kill -9` at any moment, `--resume`:
//!
//! * keeps the chunks the manifest lists whose files still match their recorded size and
//!   FNV-1a hash (they are not recomputed), and recomputes the rest — chunks written but not yet
//!   listed, and listed chunks whose files are truncated, corrupted or missing (never aggregated);
//! * recomputes chunks holding failed realizations (a resume finishes what is not finished);
//! * takes finished chunks from any manifest of the same study run in the directory (a whole
//!   run can resume the chunks of shards and vice versa), and removes the stale temporary files
//!   of its own chunks;
//! * refuses a different study file (by hash), study name or wlppm version, with the fix.
//!
//! Since every chunk depends only on the plan and its number, a resumed run's tables and
//! summary.json are byte-identical to an uninterrupted run's.
//!
//! Before anything is written, [`check_out_dir`] checks the request against the directory:
//! shard bounds, results of another study, a non-results directory, a resume of another study
//! file. Nothing is created or removed when it fails.
//!
//! ## Failures
//!
//! A realization that returns an error or panics (anywhere: replicate inputs, the instance, its
//! rows) is recorded in the `realizations` table with status "error" and its message; the other
//! realizations go on. The report counts them, the summary lists `failed_realizations` per group
//! and the CLI exits with code 2.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::{Mutex, OnceLock};

use rayon::prelude::*;

use crate::aggregate::{StudyAggregator, StudySummary};
use crate::simulation::{run_instance_until, InfluenceSource, Needs, Outcome};
use crate::store::lock::{DirLock, LockRole};
use crate::store::{
    self, ChunkRecord, CurveRow, FileRecord, GroupSummaryRow, HistoryRow, Manifest, ProfileRow, RealizationRow,
    ReplicateMetricsRow, SeriesRow, Shard, TableMeta, ThicknessRow,
};
use crate::study::plan::{self, Chunk, Group, Realization};
use crate::study::spec::{CurveOutput, StudyPlan};
use crate::study::RealizationKey;
use crate::{Error, Result};

/// Environment variable naming a realization id (`RealizationKey::id`) that should fail on
/// purpose — a test hook for the failure path (a worker panic). Never set it in production.
pub const INJECT_FAILURE_ENV: &str = "WLPPM_INJECT_FAILURE";

/// Options of a run.
#[derive(Debug, Clone, Default)]
pub struct RunOptions {
    /// Results directory.
    pub out_dir: PathBuf,
    /// Worker threads (`None`: all available cores).
    pub threads: Option<usize>,
    /// Run only this shard.
    pub shard: Option<Shard>,
    /// Continue an interrupted run in `out_dir`.
    pub resume: bool,
    /// Replicates (from 0) whose whole-profile snapshots are written, if the study asks for any.
    pub profile_replicates: u32,
    /// Set (by a signal handler) to stop the run: the units of work in flight finish and are
    /// written, no new one starts, and the run returns with [`RunReport::interrupted`].
    pub cancel: Option<std::sync::Arc<std::sync::atomic::AtomicBool>>,
}

impl RunOptions {
    /// True once [`RunOptions::cancel`] is set.
    pub fn cancelled(&self) -> bool {
        self.cancel.as_ref().is_some_and(|c| c.load(std::sync::atomic::Ordering::SeqCst))
    }
}

/// What a run did.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunReport {
    /// Realizations in this run's slice (shard or whole study).
    pub realizations: u64,
    /// Realizations computed now.
    pub realizations_run: u64,
    /// Realizations skipped because a resume found their chunks finished and intact.
    pub realizations_skipped: u64,
    /// Realizations that failed: (id, message).
    pub failed: Vec<(String, String)>,
    /// True when the aggregated tables and summary.json were written.
    pub aggregated: bool,
    /// True when [`RunOptions::cancel`] stopped the run before every chunk was done: the
    /// directory holds the finished chunks and a manifest that `--resume` continues.
    pub interrupted: bool,
}

/// The rows one group (or chunk) produces.
#[derive(Debug, Clone, Default)]
pub struct GroupOutput {
    /// One per realization.
    pub realizations: Vec<RealizationRow>,
    /// The aggregation's columns, every increment of every finished realization.
    pub series: Vec<SeriesRow>,
    /// Every increment of every finished realization `output.histories` keeps.
    pub histories: Vec<HistoryRow>,
    /// Sub-section thickness of every finished realization `output.histories` keeps.
    pub thickness: Vec<ThicknessRow>,
    /// Whole-profile snapshots (if requested).
    pub profiles: Vec<ProfileRow>,
    /// Failed realizations: (id, message).
    pub failed: Vec<(String, String)>,
}

fn table_meta(plan: &StudyPlan) -> TableMeta {
    TableMeta { study: plan.name.clone(), seed: plan.seed }
}

/// Runs `f`, turning a panic into an [`Error::Numerical`] naming `context`.
fn guarded<T>(context: impl FnOnce() -> String, f: impl FnOnce() -> Result<T>) -> Result<T> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(panic) => {
            let msg = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(Error::numerical(context(), format!("worker panicked: {msg}")))
        }
    }
}

impl GroupOutput {
    /// Appends `other`'s rows (a chunk's output is its groups' in replicate order).
    fn append(&mut self, mut other: GroupOutput) {
        self.realizations.append(&mut other.realizations);
        self.series.append(&mut other.series);
        self.histories.append(&mut other.histories);
        self.thickness.append(&mut other.thickness);
        self.profiles.append(&mut other.profiles);
        self.failed.append(&mut other.failed);
    }
}

/// The rows of one finished realization.
type RealizationRows = (RealizationRow, Vec<SeriesRow>, Vec<HistoryRow>, Vec<ThicknessRow>, Vec<ProfileRow>);

/// The outcomes of a run's deterministic instances, shared by the replicates.
///
/// A case without random input ([`crate::study::spec::CaseDef::is_deterministic`], the paper's
/// case 0) is the same instance in every replicate of one law and fleet. It is run once per run
/// (or shard), by whichever worker needs it first, and every replicate builds its rows from that
/// outcome: the same numbers as running it again, so the same bytes, at a hundredth of the cost
/// in a 100-replicate study. An instance that fails gives every replicate its message, as
/// running each would; a panic is not kept, so each replicate reports its own.
/// `SharedOutcomes::default()` shares nothing: every realization computes its own outcome.
#[derive(Debug, Default)]
pub struct SharedOutcomes {
    /// By (law, fleet, case); the outcome has the study's snapshots, whatever the replicate.
    cells: std::collections::HashMap<(usize, usize, usize), OnceLock<std::result::Result<Outcome, String>>>,
}

impl SharedOutcomes {
    /// One empty cell per deterministic (law, fleet, case) of `plan`.
    pub fn for_plan(plan: &StudyPlan) -> Self {
        let mut cells = std::collections::HashMap::new();
        for (c, case) in plan.cases.iter().enumerate() {
            if case.is_deterministic() {
                for law in 0..plan.laws.len() {
                    for fleet in 0..plan.fleets.len() {
                        cells.insert((law, fleet, c), OnceLock::new());
                    }
                }
            }
        }
        SharedOutcomes { cells }
    }

    fn cell(&self, r: &Realization) -> Option<&OnceLock<std::result::Result<Outcome, String>>> {
        self.cells.get(&(r.law, r.fleet, r.case))
    }
}

/// Runs one realization and builds its rows (and returns its failure life); a panic anywhere in
/// it becomes its error. With
/// `needs` it ends once they are known (`output.curves = "to-outputs"`), except a shared
/// deterministic instance, which serves every replicate and so runs to the horizon.
fn run_one(
    plan: &StudyPlan,
    r: &Realization,
    rep: &plan::ReplicateInputs,
    influences: &dyn InfluenceSource,
    shared: &SharedOutcomes,
    snapshots: bool,
    needs: Option<&Needs>,
) -> std::result::Result<(RealizationRows, Option<f64>), String> {
    let id = r.key.id();
    let rows = guarded(
        || format!("realization {id}"),
        || -> Result<std::result::Result<(RealizationRows, Option<f64>), String>> {
            if std::env::var(INJECT_FAILURE_ENV).is_ok_and(|v| v == id) {
                panic!("failure injected by {INJECT_FAILURE_ENV}");
            }
            let mut config = plan::instance_config(plan, r);
            let inputs = plan::case_inputs(plan, &plan.cases[r.case], rep);
            let computed;
            let outcome = match shared.cell(r) {
                Some(cell) => {
                    // It serves every replicate, so with an extended horizon it runs to the end
                    // of it: SE (Eq 19) reads it at any replicate's reference failure.
                    let all = Needs::past_horizon(config.traffic.censoring_passes());
                    let run =
                        || run_instance_until(&config, &inputs, influences, Some(&all)).map_err(|e| e.to_string());
                    match cell.get_or_init(run) {
                        Ok(o) => o,
                        Err(msg) => return Ok(Err(msg.clone())),
                    }
                }
                None => {
                    if !snapshots {
                        config.snapshot_passes.clear();
                    }
                    computed = run_instance_until(&config, &inputs, influences, needs)?;
                    &computed
                }
            };
            let mut row = RealizationRow::finished(
                &r.key,
                r.surface_seed,
                r.thickness_seed,
                &plan.base.criteria,
                &outcome.history,
                outcome.repeatability.as_ref(),
            )?;
            if !outcome.to_horizon {
                row = row.without_end_of_run();
            } else if outcome.beyond_horizon > 0 {
                row = row.with_end_of_run_of(outcome.to_horizon_rows());
            }
            let keep = plan.histories.keeps(r.key.replicate);
            Ok(Ok((
                (
                    row,
                    SeriesRow::from_history(&r.key, &outcome.history),
                    if keep { HistoryRow::from_history(&r.key, &outcome.history) } else { Vec::new() },
                    if keep { thickness_rows(plan, &r.key, &inputs)? } else { Vec::new() },
                    if snapshots { profile_rows(plan, &r.key, outcome)? } else { Vec::new() },
                ),
                outcome.failure.first().map(|(n, _)| n),
            )))
        },
    );
    rows.map_err(|e| e.to_string())?
}

/// The order a group's realizations run in: the reference case of Eq 19 first, so that with
/// `output.curves = "to-outputs"` the others know how far SE needs them (its failure life),
/// then the rest in case order. Rows are written in case order whatever the run order.
fn run_order(plan: &StudyPlan, group: &Group) -> Vec<usize> {
    let reference = &plan.base.criteria.reference_case;
    let first = group.realizations.iter().position(|r| &plan.cases[r.case].name == reference);
    first.into_iter().chain((0..group.realizations.len()).filter(|&i| Some(i) != first)).collect()
}

/// What a realization must know before it ends (`None`: run to the horizon): with
/// `output.curves = "to-outputs"`, its lives, the study's pass count and — for the cases Eq 19
/// compares with the reference — the reference's failure life in the same replicate
/// (`reference_failure`, `None` when it did not fail or is not in the study: no SE then).
///
/// With an extended horizon (`traffic.max_horizon_passes`) the same needs decide how far a
/// realization runs past the horizon, in both modes.
fn needs_of(plan: &StudyPlan, reference_failure: Option<f64>) -> Option<Needs> {
    let passes = plan.needs_passes.max(reference_failure.unwrap_or(0.0));
    match plan.curves {
        CurveOutput::ToHorizon if plan.base.traffic.max_horizon_passes.is_none() => None,
        CurveOutput::ToHorizon => Some(Needs::past_horizon(passes)),
        CurveOutput::ToOutputs => Some(Needs::lives_and(passes)),
    }
}

/// Runs every realization of a group (deterministic: depends only on the plan and the group).
/// A failing realization is recorded (status "error", its message) and the others go on.
pub fn run_group(
    plan: &StudyPlan,
    group: &Group,
    influences: &dyn InfluenceSource,
    profile_replicates: u32,
) -> GroupOutput {
    let rep = group_inputs(plan, None, group);
    run_group_with(plan, group, influences, &SharedOutcomes::for_plan(plan), profile_replicates, &rep)
}

/// The random inputs of a group's replicate, from the study's [`plan::InputSynthesis`] when
/// given; an error (or panic) is the message every realization of the group fails with.
fn group_inputs(
    plan: &StudyPlan,
    synthesis: Option<&plan::InputSynthesis>,
    group: &Group,
) -> std::result::Result<plan::ReplicateInputs, String> {
    let first = &group.realizations[0];
    guarded(
        || format!("replicate {} inputs", group.replicate),
        || match synthesis {
            Some(s) => s.replicate_inputs(plan, first.surface_seed, first.thickness_seed),
            None => plan::replicate_inputs(plan, first.surface_seed, first.thickness_seed),
        },
    )
    .map_err(|e| format!("replicate {} inputs: {e}", group.replicate))
}

/// [`run_group`] with the replicate's inputs already generated (shared by the groups of one
/// replicate: every law and fleet sees the same road and thickness field).
pub fn run_group_with(
    plan: &StudyPlan,
    group: &Group,
    influences: &dyn InfluenceSource,
    shared: &SharedOutcomes,
    profile_replicates: u32,
    rep: &std::result::Result<plan::ReplicateInputs, String>,
) -> GroupOutput {
    let mut out = GroupOutput::default();
    let snapshots = group.replicate < profile_replicates;
    let mut results: Vec<Option<std::result::Result<RealizationRows, String>>> =
        group.realizations.iter().map(|_| None).collect();
    let mut reference_failure = None;
    for i in run_order(plan, group) {
        let r = &group.realizations[i];
        let needs = needs_of(plan, reference_failure);
        let result = match rep {
            Ok(rep) => run_one(plan, r, rep, influences, shared, snapshots, needs.as_ref()),
            Err(msg) => Err(msg.clone()),
        };
        if plan.cases[r.case].name == plan.base.criteria.reference_case {
            reference_failure = result.as_ref().ok().and_then(|(_, failure)| *failure);
        }
        results[i] = Some(result.map(|(rows, _)| rows));
    }
    for (r, result) in group.realizations.iter().zip(results) {
        match result.expect("every realization ran") {
            Ok((row, series, histories, thickness, profiles)) => {
                out.realizations.push(row);
                out.series.extend(series);
                out.histories.extend(histories);
                out.thickness.extend(thickness);
                out.profiles.extend(profiles);
            }
            Err(msg) => fail(&mut out, r, &msg),
        }
    }
    out
}

fn fail(out: &mut GroupOutput, r: &Realization, msg: &str) {
    out.realizations.push(RealizationRow::failed(&r.key, r.surface_seed, r.thickness_seed, msg));
    out.failed.push((r.key.id(), msg.to_owned()));
}

/// The `thickness` rows of one realization: every sub-section's mean and level.
pub fn thickness_rows(
    plan: &StudyPlan,
    key: &RealizationKey,
    inputs: &crate::simulation::InstanceInputs,
) -> Result<Vec<ThicknessRow>> {
    let lv = &inputs.thickness;
    ThicknessRow::from_levels(key, &lv.means, lv, plan.base.section.subsection_m)
}

/// The `profiles` rows of one realization's snapshots.
pub fn profile_rows(plan: &StudyPlan, key: &RealizationKey, outcome: &Outcome) -> Result<Vec<ProfileRow>> {
    let mut rows = Vec::new();
    for s in &outcome.snapshots {
        rows.extend(ProfileRow::from_snapshot(key, s, plan.base.section.dx_m)?);
    }
    Ok(rows)
}

/// Writes a chunk's parts (atomically) and returns its manifest record.
pub fn write_chunk(dir: &Path, plan: &StudyPlan, chunk: &Chunk, out: &GroupOutput) -> Result<ChunkRecord> {
    let meta = table_meta(plan);
    let c = chunk.index;
    let files: Vec<FileRecord> = vec![
        store::write_part(dir, c, &out.realizations, &meta)?,
        store::write_part(dir, c, &out.series, &meta)?,
        store::write_part(dir, c, &out.histories, &meta)?,
        store::write_part(dir, c, &out.thickness, &meta)?,
        store::write_part(dir, c, &out.profiles, &meta)?,
    ];
    let realizations =
        chunk.groups.clone().flat_map(|g| plan::group(plan, g).realizations.into_iter().map(|r| r.key.id())).collect();
    Ok(ChunkRecord { chunk: c, realizations, files })
}

/// The chunks of a shard (all chunks when `shard` is `None`).
pub fn shard_chunks(plan: &StudyPlan, shard: Option<Shard>) -> Vec<u64> {
    let n = plan::chunk_count(plan);
    match shard {
        None => (0..n).collect(),
        Some(s) => (0..n).filter(|c| c % u64::from(s.count) == u64::from(s.index)).collect(),
    }
}

/// Realizations of a shard (of the whole study when `shard` is `None`).
pub fn shard_realizations(plan: &StudyPlan, shard: Option<Shard>) -> u64 {
    let per_group = plan.cases.len() as u64;
    shard_chunks(plan, shard).into_iter().map(|c| plan::chunk(plan, c).groups.count() as u64 * per_group).sum()
}

/// Shortest time between two manifest rewrites during a run once it lists more than
/// [`MANIFEST_EVERY_CHUNK`] chunks (the last one is always written): rewriting a manifest of
/// 10⁵ realizations after each of its thousands of chunks would cost more than the work.
pub const MANIFEST_INTERVAL: std::time::Duration = std::time::Duration::from_secs(1);
/// Up to this many listed chunks the manifest (then small) is rewritten after every chunk.
pub const MANIFEST_EVERY_CHUNK: usize = 256;

fn now_unix_s() -> Option<u64> {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).ok().map(|d| d.as_secs())
}

/// Per-realization tables (one part file per chunk in `DIR/<table>/`).
const PART_TABLES: [&str; 5] = ["realizations", "series", "histories", "thickness", "profiles"];
/// Whole files written after the chunks.
const WHOLE_FILES: [&str; 4] =
    ["replicate_metrics.parquet", "group_summary.parquet", "curves.parquet", store::SUMMARY_FILE];

/// Whether `name` is something wlppm writes into a results directory.
fn is_ours(name: &str) -> bool {
    PART_TABLES.contains(&name)
        || WHOLE_FILES.contains(&name)
        || name.starts_with("manifest")
        || name.starts_with("study.")
        || name.starts_with("summary.json.tmp-")
        || name.contains(".parquet.tmp-")
        || REPORT_FILES.contains(&name)
        || store::lock::is_lock_file(name)
}

/// The report and its figures, drawn from the tables (never kept without them).
const REPORT_FILES: [&str; 2] = ["report.md", "figures"];

/// Removes the outputs of an earlier run of this study from `dir` (a fresh, non-resumed run),
/// its report and figures included.
fn clear_previous(dir: &Path) -> Result<()> {
    for table in PART_TABLES {
        let p = dir.join(table);
        if p.exists() {
            std::fs::remove_dir_all(&p).map_err(|e| Error::io(&p, e))?;
        }
    }
    for f in Manifest::find(dir)? {
        std::fs::remove_file(&f).map_err(|e| Error::io(&f, e))?;
    }
    for name in WHOLE_FILES {
        let p = dir.join(name);
        if p.exists() {
            std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
        }
    }
    for name in REPORT_FILES {
        let p = dir.join(name);
        if p.is_dir() {
            std::fs::remove_dir_all(&p).map_err(|e| Error::io(&p, e))?;
        } else if p.exists() {
            std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
        }
    }
    Ok(())
}

/// Removes temporary files of interrupted writes that belong to `chunks` or to the manifest
/// `manifest_name` (never another shard's: shards sharing a directory own disjoint chunks), and
/// with `whole` those of the aggregated files and the study copy.
fn remove_stale_temporaries(dir: &Path, chunks: &[u64], manifest_name: &str, whole: bool) -> Result<()> {
    let mine: std::collections::BTreeSet<String> =
        chunks.iter().map(|&g| format!("part-{g:06}.parquet.tmp-")).collect();
    let mut folders: Vec<PathBuf> = PART_TABLES.iter().map(|t| dir.join(t)).collect();
    folders.push(dir.to_path_buf());
    for folder in folders {
        let entries = match std::fs::read_dir(&folder) {
            Ok(e) => e,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => continue,
            Err(e) => return Err(Error::io(&folder, e)),
        };
        for entry in entries {
            let entry = entry.map_err(|e| Error::io(&folder, e))?;
            let name = entry.file_name().to_string_lossy().into_owned();
            let stale = match name.split_once(".tmp-") {
                Some((base, _)) if folder != dir => mine.contains(&format!("{base}.tmp-")),
                Some((base, _)) => {
                    base == manifest_name || (whole && (WHOLE_FILES.contains(&base) || base.starts_with("study.")))
                }
                None => false,
            };
            if stale {
                let p = entry.path();
                std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
            }
        }
    }
    Ok(())
}

/// The manifests in `dir` with their paths; an unreadable one is an error naming it.
fn manifests_in(dir: &Path) -> Result<Vec<(PathBuf, Manifest)>> {
    Manifest::find(dir)?.into_iter().map(|p| Manifest::load(&p).map(|m| (p, m))).collect()
}

/// Checks a run request against its output directory without writing anything: the shard
/// exists; the directory (if it exists) is a directory, holds nothing but wlppm results, and no
/// results of another study; a `--resume` continues the same study file and wlppm version.
pub fn check_out_dir(plan: &StudyPlan, study_bytes: &[u8], opts: &RunOptions) -> Result<()> {
    let dir = &opts.out_dir;
    let shown = dir.display().to_string();
    if let Some(s) = opts.shard {
        if s.count == 0 || s.index >= s.count {
            return Err(Error::input(
                "command line",
                "--shard",
                format!("shard {}/{} does not exist", s.index, s.count),
                Some("use i/n with 0 ≤ i < n"),
            ));
        }
    }
    if opts.threads == Some(0) {
        return Err(Error::input(
            "command line",
            "--threads",
            "must be ≥ 1",
            Some("--threads 2, or leave it out to use every core"),
        ));
    }
    if !dir.exists() {
        return Ok(());
    }
    if !dir.is_dir() {
        return Err(Error::input(
            shown,
            "--out",
            "exists and is not a directory",
            Some("choose a new or existing results directory"),
        ));
    }
    let manifests = manifests_in(dir)?;
    if manifests.is_empty() {
        let entries = std::fs::read_dir(dir).map_err(|e| Error::io(dir, e))?;
        let mut foreign: Vec<String> = Vec::new();
        for entry in entries {
            let name = entry.map_err(|e| Error::io(dir, e))?.file_name().to_string_lossy().into_owned();
            if !is_ours(&name) {
                foreign.push(name);
            }
        }
        if !foreign.is_empty() {
            foreign.sort();
            return Err(Error::input(
                shown,
                "--out",
                format!(
                    "is not empty and holds no wlppm manifest (it has {})",
                    foreign.iter().take(3).cloned().collect::<Vec<_>>().join(", ")
                ),
                Some("point --out at a new or empty directory, or at the results directory of this study"),
            ));
        }
    }
    let fresh = Manifest::new(&plan.name, plan.seed, study_bytes, plan::realization_count(plan), opts.shard);
    for (path, m) in &manifests {
        if m.study != plan.name {
            return Err(Error::input(
                shown,
                "--out",
                format!("holds results of study {:?} ({}), not {:?}", m.study, path.display(), plan.name),
                Some("choose another --out directory"),
            ));
        }
        if opts.resume && m.study_hash != fresh.study_hash {
            return Err(Error::input(
                plan.source.display().to_string(),
                "--resume",
                format!(
                    "is not the study file {} was started with (its hash is {}, {} records {}): a resumed run must use the very same file",
                    shown,
                    fresh.study_hash,
                    path.display(),
                    m.study_hash
                ),
                Some("resume with the original study file, or run without --resume to start over (this recomputes everything)"),
            ));
        }
        if opts.resume && m.version != fresh.version {
            return Err(Error::input(
                shown,
                "--resume",
                format!("was written by wlppm {} ({}), this is wlppm {}", m.version, path.display(), fresh.version),
                Some("finish it with the same wlppm version, or run without --resume to start over"),
            ));
        }
        if opts.resume && m.seed != plan.seed {
            return Err(Error::input(
                shown,
                "--resume",
                format!("was run with seed {}, the study says {}", m.seed, plan.seed),
                Some("resume with the original study file"),
            ));
        }
    }
    Ok(())
}

/// Whether a verified chunk holds failed realizations (its `realizations` part says so).
fn chunk_has_failures(dir: &Path, c: u64) -> Result<bool> {
    let rows: Vec<RealizationRow> = store::read_table(&store::part_path(dir, "realizations", c))?;
    Ok(rows.iter().any(|r| !r.is_ok()))
}

/// Checks a run request ([`check_out_dir`]), creates the output directory and locks it for
/// this run or shard (see [`store::lock`]); checks again under the lock, since another process
/// may have written between the first check and the lock. Nothing else is written; a file
/// system without lock support gets a warning on stderr.
pub fn open_out_dir(plan: &StudyPlan, study_bytes: &[u8], opts: &RunOptions) -> Result<DirLock> {
    check_out_dir(plan, study_bytes, opts)?;
    let dir = &opts.out_dir;
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let lock = lock_out_dir(dir, opts.shard.map_or(LockRole::Whole, LockRole::Shard))?;
    check_out_dir(plan, study_bytes, opts)?;
    Ok(lock)
}

/// [`store::lock::lock_dir`], saying on stderr when the file system could not lock.
fn lock_out_dir(dir: &Path, role: LockRole) -> Result<DirLock> {
    let lock = store::lock::lock_dir(dir, role)?;
    if let Some(w) = &lock.warning {
        eprintln!("warning: {w}");
    }
    Ok(lock)
}

/// Runs a study (or one shard of it) into `opts.out_dir`, which `lock` (from [`open_out_dir`])
/// holds. `on_group(n, reused)` is called after each finished chunk with its realization count,
/// and once at the start with the count a resume keeps (`reused` true), for a progress display.
pub fn run_study(
    plan: &StudyPlan,
    study_bytes: &[u8],
    influences: &dyn InfluenceSource,
    opts: &RunOptions,
    lock: &DirLock,
    on_group: &(dyn Fn(u64, bool) + Sync),
) -> Result<RunReport> {
    assert_eq!(lock.dir(), opts.out_dir, "run_study needs the lock of its own output directory");
    let dir = &opts.out_dir;
    let manifest_name = Manifest::file_name(opts.shard);
    let manifest_path = dir.join(&manifest_name);
    let mut fresh = Manifest::new(&plan.name, plan.seed, study_bytes, plan::realization_count(plan), opts.shard);
    fresh.study_file = std::fs::canonicalize(&plan.source).ok().map(|p| p.display().to_string());
    let mine = shard_chunks(plan, opts.shard);

    // Finished chunks a resume may keep: this run's manifest first, then those of the other
    // manifests of the same study run (shards of it, or a whole run); `check_out_dir` has
    // refused any other study file or version.
    let mut candidates: Vec<ChunkRecord> = Vec::new();
    let mut manifest = fresh.clone();
    if opts.resume {
        let mut all = manifests_in(dir)?;
        all.sort_by_key(|(p, _)| *p != manifest_path);
        let mut seen = std::collections::BTreeSet::new();
        for (_, m) in all {
            for c in m.chunks {
                if seen.insert(c.chunk) {
                    candidates.push(c);
                }
            }
        }
    } else if opts.shard.is_none() {
        clear_previous(dir)?;
    } else if manifest_path.exists() {
        std::fs::remove_file(&manifest_path).map_err(|e| Error::io(&manifest_path, e))?;
    }
    remove_stale_temporaries(dir, &mine, &manifest_name, opts.shard.is_none())?;

    let per_group = plan.cases.len() as u64;
    let chunk_realizations = |c: u64| plan::chunk(plan, c).groups.count() as u64 * per_group;
    let by_chunk: std::collections::BTreeMap<u64, ChunkRecord> = candidates.into_iter().map(|c| (c.chunk, c)).collect();
    let mut todo = Vec::new();
    let mut skipped = 0u64;
    for &c in &mine {
        // A finished chunk is kept only if all its files are intact (size and hash) and all its
        // realizations finished; a truncated or corrupted part is recomputed, never aggregated.
        let keep = match by_chunk.get(&c) {
            Some(r) => r.files.iter().all(|f| f.verify(dir).is_ok()) && !chunk_has_failures(dir, c).unwrap_or(true),
            None => false,
        };
        if keep {
            manifest.add_chunk(by_chunk[&c].clone());
            skipped += chunk_realizations(c);
        } else {
            todo.push(c);
        }
    }
    manifest.complete = false;
    manifest.threads = Some(opts.threads.unwrap_or_else(rayon::current_num_threads) as u32);
    manifest.updated_unix_s = now_unix_s();
    manifest.save(&manifest_path)?;
    if skipped > 0 {
        on_group(skipped, true);
    }

    // The manifest, whether it has chunks not yet saved, and when it was last saved.
    let manifest = Mutex::new((manifest, false, std::time::Instant::now()));
    let failed = Mutex::new(Vec::new());
    // The unit of parallel work is a replicate block's chunks (every law and fleet of it): each
    // replicate's random inputs are generated once, from syntheses planned once per study, and
    // used by every law and fleet. Each chunk is still written on its own. If planning fails,
    // every group generates its own inputs (and records the error as before).
    let synthesis = plan::InputSynthesis::new(plan).ok();
    let shared = SharedOutcomes::for_plan(plan);
    let mut units: Vec<Vec<Chunk>> = Vec::new();
    {
        let mut by_block: std::collections::BTreeMap<u64, usize> = std::collections::BTreeMap::new();
        for &c in &todo {
            let chunk = plan::chunk(plan, c);
            let u = *by_block.entry(chunk.block).or_insert_with(|| {
                units.push(Vec::new());
                units.len() - 1
            });
            units[u].push(chunk);
        }
    }
    // The workers compute units and hand them to one writer thread, which writes each chunk's
    // parts and then the manifest: the files' fsyncs wait beside the computation, not in it.
    // At most `queue` computed units wait to be written, so memory stays bounded.
    let queue = opts.threads.unwrap_or_else(rayon::current_num_threads).max(1);
    // A computed unit: its index in `units` and its chunks' outputs.
    type Computed = (usize, Vec<GroupOutput>);
    let (to_writer, written) = std::sync::mpsc::sync_channel::<Computed>(queue);
    let write = |written: std::sync::mpsc::Receiver<Computed>| -> Result<()> {
        for (u, outputs) in written {
            for (chunk, out) in units[u].iter().zip(outputs) {
                // All part files first, then the manifest: it never lists a chunk whose files are
                // not all in place.
                let record = write_chunk(dir, plan, chunk, &out)?;
                {
                    let mut guard = manifest.lock().unwrap_or_else(|e| e.into_inner());
                    let (m, dirty, saved) = &mut *guard;
                    m.add_chunk(record);
                    *dirty = true;
                    if m.chunks.len() <= MANIFEST_EVERY_CHUNK || saved.elapsed() >= MANIFEST_INTERVAL {
                        m.updated_unix_s = now_unix_s();
                        m.save(&manifest_path)?;
                        *dirty = false;
                        *saved = std::time::Instant::now();
                    }
                }
                failed.lock().unwrap_or_else(|e| e.into_inner()).extend(out.failed);
                on_group(chunk_realizations(chunk.index), false);
            }
        }
        Ok(())
    };
    let work = |to_writer: std::sync::mpsc::SyncSender<Computed>| -> Result<()> {
        units.par_iter().enumerate().try_for_each(|(u, unit)| -> Result<()> {
            // After a cancel nothing new starts; the units in flight finish and are written.
            if opts.cancelled() {
                return Ok(());
            }
            let mut outputs: Vec<GroupOutput> = vec![GroupOutput::default(); unit.len()];
            let groups_per_chunk = unit[0].groups.end - unit[0].groups.start;
            for k in 0..groups_per_chunk {
                let mut rep = None;
                for (chunk, out) in unit.iter().zip(outputs.iter_mut()) {
                    let group = plan::group(plan, chunk.groups.start + k);
                    let rep = rep.get_or_insert_with(|| group_inputs(plan, synthesis.as_ref(), &group));
                    out.append(run_group_with(plan, &group, influences, &shared, opts.profile_replicates, rep));
                }
            }
            // The writer has stopped only on an error, which it returns (below).
            to_writer.send((u, outputs)).map_err(|_| Error::numerical("writer", "stopped".to_owned()))
        })
    };
    let (computed, wrote) = std::thread::scope(|s| {
        let writer = s.spawn(move || write(written));
        let computed = with_threads(opts.threads, move || work(to_writer));
        (computed, writer.join().unwrap_or_else(|p| std::panic::resume_unwind(p)))
    });
    // A write error is the cause of a worker's failed hand-over: report it first.
    let result = wrote.and(computed?);
    let (mut manifest, dirty, _) = manifest.into_inner().unwrap_or_else(|e| e.into_inner());
    if dirty {
        // Whatever happened, record the chunks that are in place (a resume then keeps them).
        manifest.updated_unix_s = now_unix_s();
        manifest.save(&manifest_path)?;
    }
    result?;
    let mut failed = failed.into_inner().unwrap_or_else(|e| e.into_inner());
    failed.sort();

    let total: u64 = mine.iter().map(|&c| chunk_realizations(c)).sum();
    let done: u64 = manifest.chunks.iter().map(|c| chunk_realizations(c.chunk)).sum();
    let mut report = RunReport {
        realizations: total,
        realizations_run: done - skipped,
        realizations_skipped: skipped,
        failed,
        aggregated: false,
        interrupted: done < total,
    };
    if report.interrupted {
        // `opts.cancel` stopped the run: the manifest lists what is finished, for `--resume`.
        manifest.updated_unix_s = now_unix_s();
        manifest.save(&manifest_path)?;
        return Ok(report);
    }
    if opts.shard.is_none() {
        let outputs = aggregate_dir(plan, dir)?;
        manifest.outputs = outputs;
        report.aggregated = true;
    }
    manifest.complete = true;
    manifest.updated_unix_s = now_unix_s();
    manifest.save(&manifest_path)?;
    Ok(report)
}

/// Runs `f` on a pool of `threads` workers (`None`: the current pool, all cores by default).
/// Every parallel stage of a run goes through it — the influence tables as well as the
/// realizations — so a job given one core (`--threads 1`, `SLURM_CPUS_PER_TASK=1`) uses one.
pub fn with_threads<T: Send>(threads: Option<usize>, f: impl FnOnce() -> T + Send) -> Result<T> {
    match threads {
        Some(n) => Ok(rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()
            .map_err(|e| Error::numerical("thread pool", e.to_string()))?
            .install(f)),
        None => Ok(f()),
    }
}

/// Streams every finished chunk's `series` and `realizations` parts, in chunk order, through
/// the [`StudyAggregator`] (PLRF/SE per replicate, the group summaries and the replicate
/// bands), and writes `replicate_metrics.parquet`, `group_summary.parquet`, `curves.parquet`
/// and `summary.json`. One chunk's rows are in memory at a time.
pub fn aggregate_dir(plan: &StudyPlan, dir: &Path) -> Result<Vec<FileRecord>> {
    let mut agg = StudyAggregator::new(
        plan.base.criteria.clone(),
        plan.laws.iter().map(|l| (l.l2, l.l1_mm)).collect(),
        plan.fleets.iter().map(|f| f.0.clone()).collect(),
        plan.cases.iter().map(|c| c.name.clone()).collect(),
    )?;
    for c in 0..plan::chunk_count(plan) {
        let rpath = store::part_path(dir, "realizations", c);
        let spath = store::part_path(dir, "series", c);
        let reals: Vec<RealizationRow> = store::read_table(&rpath)?;
        let series: Vec<SeriesRow> = store::read_table(&spath)?;
        SeriesRow::for_each_series(&series, |key, inc, passes, rut, fat| agg.add_series(&key, inc, passes, rut, fat))?;
        for r in reals.iter().filter(|r| !r.is_ok()) {
            agg.add_failed(&r.key())?;
        }
        for r in reals.iter().filter(|r| r.stopped_passes.is_some()) {
            agg.add_validity_stop(&r.key())?;
        }
    }
    let result = agg.finish(&plan.name, plan.seed, plan::realization_count(plan))?;
    let meta = table_meta(plan);
    let metrics: Vec<ReplicateMetricsRow> = result.replicate_metrics.iter().map(ReplicateMetricsRow::new).collect();
    let groups: Vec<GroupSummaryRow> = result.summary.groups.iter().map(GroupSummaryRow::new).collect();
    let curves = CurveRow::from_curves(&result.curves);
    Ok(vec![
        store::write_whole(dir, &metrics, &meta)?,
        store::write_whole(dir, &groups, &meta)?,
        store::write_whole(dir, &curves, &meta)?,
        store::write_summary(dir, &result.summary)?,
    ])
}

/// Joins the shards of a study run in `dir`: checks that their manifests belong to the same run
/// and together cover every group with intact files (size and hash: a truncated or corrupted
/// part is refused, never aggregated), aggregates, and writes `manifest.json`.
///
/// The shard manifests are used when there are any (a `manifest.json` left by an earlier merge
/// or whole run is then ignored); otherwise `manifest.json` itself (re-merging a whole run).
pub fn merge(plan: &StudyPlan, study_bytes: &[u8], dir: &Path) -> Result<StudySummary> {
    let shown = dir.display().to_string();
    if !dir.is_dir() {
        let problem = if dir.exists() { "is not a directory" } else { "does not exist" };
        return Err(Error::input(shown, "DIR", problem, Some("point `merge` at the --out directory of the shards")));
    }
    // No shard may still be writing, and no second merge.
    let _lock = lock_out_dir(dir, LockRole::Merge)?;
    let expected = Manifest::new(&plan.name, plan.seed, study_bytes, plan::realization_count(plan), None);
    let mut manifests = manifests_in(dir)?;
    if manifests.iter().any(|(_, m)| m.shard.is_some()) {
        manifests.retain(|(_, m)| m.shard.is_some());
    }
    if manifests.is_empty() {
        return Err(Error::input(
            shown,
            "manifest",
            "no manifest found",
            Some("point `merge` at the --out directory of the shards"),
        ));
    }
    let mut merged = expected.clone();
    merged.study_file = manifests.iter().find_map(|(_, m)| m.study_file.clone());
    for (p, m) in &manifests {
        expected.check_compatible(m, p)?;
        for c in &m.chunks {
            merged.add_chunk(c.clone());
        }
    }
    let chunks = plan::chunk_count(plan);
    let missing: Vec<u64> = (0..chunks).filter(|&c| merged.chunk(c).is_none()).collect();
    if !missing.is_empty() {
        let unfinished: Vec<String> = manifests
            .iter()
            .filter(|(_, m)| !m.complete)
            .map(|(p, _)| p.file_name().unwrap_or_default().to_string_lossy().into_owned())
            .collect();
        let counts: Vec<u32> = manifests.iter().filter_map(|(_, m)| m.shard.map(|s| s.count)).collect();
        let found: Vec<String> = manifests.iter().filter_map(|(_, m)| m.shard.map(|s| s.index.to_string())).collect();
        let mut why = format!("{} of {chunks} chunks are not finished (first missing: {})", missing.len(), missing[0]);
        if let Some(&n) = counts.first() {
            why.push_str(&format!("; shard manifests found for indices [{}] of {n}", found.join(", ")));
        }
        if !unfinished.is_empty() {
            why.push_str(&format!("; unfinished: {}", unfinished.join(", ")));
        }
        return Err(Error::input(
            shown,
            "shards",
            why,
            Some("run the missing shards (or rerun unfinished ones with --resume) before merging"),
        ));
    }
    for g in 0..chunks {
        let c = merged.chunk(g).expect("checked above");
        for f in &c.files {
            f.verify(dir).map_err(|e| {
                let owner = manifests.iter().find(|(_, m)| m.chunk(g).is_some()).and_then(|(_, m)| m.shard);
                let rerun = match owner {
                    Some(s) => {
                        format!("rerun shard {}/{} with --resume (it recomputes the damaged chunk)", s.index, s.count)
                    }
                    None => "rerun with --resume (it recomputes the damaged chunk)".to_owned(),
                };
                Error::input(shown.clone(), format!("chunk {g}"), format!("{e}"), Some(&rerun))
            })?;
        }
    }
    merged.outputs = aggregate_dir(plan, dir)?;
    merged.complete = true;
    merged.updated_unix_s = now_unix_s();
    merged.save(&dir.join(store::MANIFEST_FILE))?;
    let text = std::fs::read_to_string(dir.join(store::SUMMARY_FILE))
        .map_err(|e| Error::io(dir.join(store::SUMMARY_FILE), e))?;
    serde_json::from_str(&text).map_err(|e| Error::numerical("summary.json", e.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::simulation::InfluenceSet;
    use crate::study::influences::StudyInfluences;
    use crate::study::spec;
    use crate::vehicle::Tyre;

    /// The study's influence functions, gone wrong for the thicknesses `faulty(h)` picks (an
    /// error, or NaN strains), counting the calls.
    struct Faulty<'a> {
        inner: &'a StudyInfluences,
        faulty: &'a (dyn Fn(f64) -> bool + Sync),
        nan: bool,
        calls: std::sync::atomic::AtomicUsize,
    }

    impl InfluenceSource for Faulty<'_> {
        fn influence(&self, tyre: &Tyre, h_m: f64, e_mpa: f64, out: &mut InfluenceSet) -> Result<()> {
            self.calls.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            self.inner.influence(tyre, h_m, e_mpa, out)?;
            if (self.faulty)(h_m) {
                if !self.nan {
                    return Err(Error::numerical("test influence source", format!("no functions for h = {h_m} m")));
                }
                out.strain_bottom.iter_mut().for_each(|v| *v = f64::NAN);
            }
            Ok(())
        }
        fn dx_m(&self) -> f64 {
            self.inner.dx_m()
        }
        fn max_len(&self) -> usize {
            self.inner.max_len()
        }
    }

    /// `with_threads` runs its closure on exactly the pool asked for (the influence tables of a
    /// `--threads 1` run are built on one thread), and on the current pool without a count.
    #[test]
    fn with_threads_runs_on_the_pool_asked_for() {
        for n in [1, 3] {
            assert_eq!(with_threads(Some(n), rayon::current_num_threads).unwrap(), n);
        }
        let current = rayon::current_num_threads();
        assert_eq!(with_threads(None, rayon::current_num_threads).unwrap(), current);
    }

    /// The deterministic case 0 is computed once for all replicates of a law and fleet, and
    /// every replicate's rows — with snapshots for replicate 0, without for the others, and a
    /// failure's message — are what computing it for that replicate gives.
    #[test]
    fn a_deterministic_case_runs_once_and_every_replicate_gets_the_rows_it_would_compute() {
        let plan = spec::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/smoke.toml")).unwrap();
        assert!(plan.cases[0].is_deterministic() && plan.cases[1..].iter().all(|c| !c.is_deterministic()));
        assert!(plan.replicates >= 3 && !plan.base.snapshot_passes.is_empty());
        let inner = StudyInfluences::for_plan(&plan).unwrap();
        let case0 = |g: &Group| Group { realizations: vec![g.realizations[0].clone()], ..g.clone() };
        let rows = |o: &GroupOutput| {
            format!("{:?}", (&o.realizations, &o.series, &o.histories, &o.thickness, &o.profiles, &o.failed))
        };
        for fail in [None, Some(plan.base.asphalt.thickness_m)] {
            // With `fail`, the nominal thickness fails, so case 0 does.
            let faulty = |h: f64| fail.is_some_and(|f| (f - h).abs() < 1e-12);
            let source = Faulty { inner: &inner, faulty: &faulty, nan: false, calls: 0.into() };
            let calls = || source.calls.swap(0, std::sync::atomic::Ordering::Relaxed);
            let shared = SharedOutcomes::for_plan(&plan);
            let mut direct_calls = 0;
            for g in 0..u64::from(plan.replicates) {
                let group = plan::group(&plan, g);
                let rep = group_inputs(&plan, None, &group);
                let one = case0(&group);
                let alone = run_group_with(&plan, &one, &source, &SharedOutcomes::default(), 1, &rep);
                direct_calls = calls();
                assert!(direct_calls > 0);
                let first = run_group_with(&plan, &one, &source, &shared, 1, &rep);
                assert_eq!(calls(), if g == 0 { direct_calls } else { 0 }, "replicate {g}: case 0 is computed once");
                assert_eq!(rows(&first), rows(&alone), "replicate {g}, failing {fail:?}");
                assert_eq!(alone.profiles.is_empty(), g > 0 || fail.is_some(), "snapshots for replicate 0 only");
                assert_eq!(alone.failed.len(), usize::from(fail.is_some()));
                // The whole group: the other cases are computed as before.
                let all = run_group_with(&plan, &group, &source, &shared, 1, &rep);
                calls();
                let all_alone = run_group_with(&plan, &group, &source, &SharedOutcomes::default(), 1, &rep);
                assert_eq!(rows(&all), rows(&all_alone), "replicate {g}, failing {fail:?}");
            }
            assert!(direct_calls > 0);
        }
    }

    /// Numerical trouble (an error, or NaN strains) in some realizations of a group is recorded
    /// per realization with its key and message; the others give exactly a clean run's rows.
    #[test]
    fn numerical_trouble_fails_only_the_affected_realizations() {
        let plan = spec::load(&std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("studies/smoke.toml")).unwrap();
        let inner = StudyInfluences::for_plan(&plan).unwrap();
        let group = plan::group(&plan, 0);
        let clean = run_group(&plan, &group, &inner, 0);
        assert!(clean.failed.is_empty());
        for nan in [false, true] {
            // Every thickness but the nominal one: the cases with random thickness fail.
            let nominal_m = plan.base.asphalt.thickness_m;
            let faulty = |h: f64| (h - nominal_m).abs() > 1e-12;
            let source = Faulty { inner: &inner, faulty: &faulty, nan, calls: 0.into() };
            let out = run_group(&plan, &group, &source, 0);
            let status: Vec<(&str, &str)> =
                out.realizations.iter().map(|r| (r.case.as_str(), r.status.as_str())).collect();
            assert_eq!(status, vec![("0", "ok"), ("1", "ok"), ("2", "error"), ("3", "error")], "nan = {nan}");
            let ids: Vec<&str> = out.failed.iter().map(|f| f.0.as_str()).collect();
            assert_eq!(ids, vec!["case=2/l2=3.5/fleet=minor-road/rep=0000", "case=3/l2=3.5/fleet=minor-road/rep=0000"]);
            for (r, (_, msg)) in out.realizations[2..].iter().zip(&out.failed) {
                assert_eq!(r.error.as_deref(), Some(msg.as_str()));
            }
            if !nan {
                assert!(out.failed[0].1.contains("no functions for h"), "{}", out.failed[0].1);
            }
            let ok = |rows: &[HistoryRow]| {
                rows.iter().filter(|h| h.case == "0" || h.case == "1").cloned().collect::<Vec<_>>()
            };
            assert_eq!(out.histories, ok(&clean.histories), "nan = {nan}");
        }
    }
}
