//! The runner: executes a plan's groups on a rayon pool, streams each finished group to disk as
//! one chunk of part files, keeps the manifest current for `--resume`, and aggregates.
//!
//! ## Work, order and determinism
//!
//! A group (one law, fleet and replicate; every case of it) is the unit of work. Its result
//! depends only on the plan and its index — never on the thread that runs it — and it is written
//! to `DIR/<table>/part-<group:06>.parquet` as soon as it finishes, so memory does not grow with
//! the study. The manifest lists finished chunks with their files' sizes and hashes; it is
//! rewritten atomically after every chunk. The aggregated tables are computed afterwards from
//! the part files in chunk order, so they are byte-identical for any thread count, any shard
//! split (after `merge`) and after a resume.
//!
//! ## Shards
//!
//! Shard `i` of `n` runs the groups `g` with `g mod n = i` (round-robin, so every shard gets a
//! similar mix of cases and laws) and writes its own manifest `manifest-shard-IIII-of-NNNN.json`
//! into the shared directory. `merge` checks that the shards belong to one study run, that every
//! group is present and intact, and aggregates.
//!
//! ## Failures
//!
//! A realization that returns an error or panics is recorded in the `realizations` table with
//! status "error" and its message; the other realizations go on. The report counts them, the
//! summary lists `failed_realizations` per group and the CLI exits with code 2.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::{Path, PathBuf};
use std::sync::Mutex;

use rayon::prelude::*;

use crate::aggregate::{StudyAggregator, StudySummary};
use crate::simulation::{run_instance, InfluenceSource, Outcome};
use crate::store::{
    self, ChunkRecord, CurveRow, FileRecord, GroupSummaryRow, HistoryRow, Manifest, ProfileRow, RealizationRow,
    ReplicateMetricsRow, Shard, TableMeta, ThicknessRow,
};
use crate::study::plan::{self, Group, Realization};
use crate::study::spec::StudyPlan;
use crate::study::RealizationKey;
use crate::{Error, Result};

/// Environment variable naming a realization id (`RealizationKey::id`) that should fail on
/// purpose — a test hook for the failure path (a worker panic). Never set it in production.
pub const INJECT_FAILURE_ENV: &str = "WLPPM_INJECT_FAILURE";

/// Options of a run.
#[derive(Debug, Clone)]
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
}

/// What a run did.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct RunReport {
    /// Realizations in this run's slice (shard or whole study).
    pub realizations: u64,
    /// Groups computed now.
    pub groups_run: u64,
    /// Groups skipped because a resume found them finished and intact.
    pub groups_skipped: u64,
    /// Realizations that failed: (id, message).
    pub failed: Vec<(String, String)>,
    /// True when the aggregated tables and summary.json were written.
    pub aggregated: bool,
}

/// The rows one group produces.
#[derive(Debug, Clone, Default)]
pub struct GroupOutput {
    /// One per realization.
    pub realizations: Vec<RealizationRow>,
    /// Every increment of every finished realization.
    pub histories: Vec<HistoryRow>,
    /// Sub-section thickness of every finished realization.
    pub thickness: Vec<ThicknessRow>,
    /// Whole-profile snapshots (if requested).
    pub profiles: Vec<ProfileRow>,
    /// Failed realizations: (id, message).
    pub failed: Vec<(String, String)>,
}

fn table_meta(plan: &StudyPlan) -> TableMeta {
    TableMeta { study: plan.name.clone(), seed: plan.seed }
}

/// Runs one realization, turning a panic into an error.
fn run_one(plan: &StudyPlan, r: &Realization, rep: &plan::ReplicateInputs, influences: &dyn InfluenceSource, snapshots: bool) -> Result<(Outcome, crate::simulation::InstanceInputs)> {
    let id = r.key.id();
    let result = catch_unwind(AssertUnwindSafe(|| {
        if std::env::var(INJECT_FAILURE_ENV).is_ok_and(|v| v == id) {
            panic!("failure injected by {INJECT_FAILURE_ENV}");
        }
        let mut config = plan::instance_config(plan, r);
        if !snapshots {
            config.snapshot_passes.clear();
        }
        let inputs = plan::case_inputs(plan, &plan.cases[r.case], rep);
        run_instance(&config, &inputs, influences).map(|o| (o, inputs))
    }));
    match result {
        Ok(r) => r,
        Err(panic) => {
            let msg = panic
                .downcast_ref::<&str>()
                .map(|s| s.to_string())
                .or_else(|| panic.downcast_ref::<String>().cloned())
                .unwrap_or_else(|| "unknown panic".into());
            Err(Error::numerical(format!("realization {id}"), format!("worker panicked: {msg}")))
        }
    }
}

/// Runs every realization of a group (deterministic: depends only on the plan and the group).
pub fn run_group(plan: &StudyPlan, group: &Group, influences: &dyn InfluenceSource, profile_replicates: u32) -> GroupOutput {
    let mut out = GroupOutput::default();
    let first = &group.realizations[0];
    let rep = plan::replicate_inputs(plan, first.surface_seed, first.thickness_seed);
    let snapshots = group.replicate < profile_replicates;
    for r in &group.realizations {
        let result = rep.as_ref().map_err(|e| Error::numerical(format!("replicate {} inputs", group.replicate), e.to_string())).and_then(|rep| run_one(plan, r, rep, influences, snapshots));
        match result {
            Ok((outcome, inputs)) => {
                let row = RealizationRow::finished(&r.key, r.surface_seed, r.thickness_seed, &plan.base.criteria, &outcome.history);
                match row {
                    Ok(row) => {
                        out.realizations.push(row);
                        out.histories.extend(HistoryRow::from_history(&r.key, &outcome.history));
                        out.thickness.extend(thickness_rows(plan, &r.key, &inputs));
                        out.profiles.extend(profile_rows(plan, &r.key, &outcome));
                    }
                    Err(e) => fail(&mut out, r, &e.to_string()),
                }
            }
            Err(e) => fail(&mut out, r, &e.to_string()),
        }
    }
    out
}

fn fail(out: &mut GroupOutput, r: &Realization, msg: &str) {
    out.realizations.push(RealizationRow::failed(&r.key, r.surface_seed, r.thickness_seed, msg));
    out.failed.push((r.key.id(), msg.to_owned()));
}

/// The `thickness` rows of one realization: every sub-section's mean and level.
pub fn thickness_rows(plan: &StudyPlan, key: &RealizationKey, inputs: &crate::simulation::InstanceInputs) -> Vec<ThicknessRow> {
    let sec = plan.base.section;
    let lv = &inputs.thickness;
    (0..lv.index.len())
        .map(|s| ThicknessRow {
            case: key.case.clone(),
            l2: key.l2,
            l1_mm: key.l1_mm,
            fleet: key.fleet.clone(),
            replicate: key.replicate,
            x_m: ((s as f64 + 0.5) * sec.subsection_m).min(sec.length_m),
            thickness_m: lv.means[s],
            level: lv.index[s] as u32,
            level_thickness_m: lv.values[lv.index[s]],
        })
        .collect()
}

/// The `profiles` rows of one realization's snapshots.
pub fn profile_rows(plan: &StudyPlan, key: &RealizationKey, outcome: &Outcome) -> Vec<ProfileRow> {
    let dx = plan.base.section.dx_m;
    let mut rows = Vec::new();
    for s in &outcome.snapshots {
        for j in 0..s.elevation_m.len() {
            rows.push(ProfileRow {
                case: key.case.clone(),
                l2: key.l2,
                l1_mm: key.l1_mm,
                fleet: key.fleet.clone(),
                replicate: key.replicate,
                passes: s.passes,
                x_m: j as f64 * dx,
                elevation_m: s.elevation_m[j],
                rut_mm: 1e3 * (s.rut_asphalt_m[j] + s.rut_subgrade_m[j]),
                rut_asphalt_mm: 1e3 * s.rut_asphalt_m[j],
                rut_subgrade_mm: 1e3 * s.rut_subgrade_m[j],
                fatigue: s.fatigue[j],
                thickness_m: s.thickness_m[j],
                modulus_ratio: s.modulus_ratio[j],
            });
        }
    }
    rows
}

/// Writes a group's parts (atomically) and returns its manifest record.
pub fn write_group(dir: &Path, plan: &StudyPlan, group: &Group, out: &GroupOutput) -> Result<ChunkRecord> {
    let meta = table_meta(plan);
    let chunk = group.index;
    let files: Vec<FileRecord> = vec![
        store::write_part(dir, chunk, &out.realizations, &meta)?,
        store::write_part(dir, chunk, &out.histories, &meta)?,
        store::write_part(dir, chunk, &out.thickness, &meta)?,
        store::write_part(dir, chunk, &out.profiles, &meta)?,
    ];
    Ok(ChunkRecord { chunk, realizations: group.realizations.iter().map(|r| r.key.id()).collect(), files })
}

/// The groups of a shard (all groups when `shard` is `None`).
pub fn shard_groups(plan: &StudyPlan, shard: Option<Shard>) -> Vec<u64> {
    let n = plan::group_count(plan);
    match shard {
        None => (0..n).collect(),
        Some(s) => (0..n).filter(|g| g % u64::from(s.count) == u64::from(s.index)).collect(),
    }
}

fn now_unix_s() -> Option<u64> {
    std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).ok().map(|d| d.as_secs())
}

/// Removes the outputs of an earlier run of this study from `dir` (a fresh, non-resumed run).
fn clear_previous(dir: &Path) -> Result<()> {
    for table in ["realizations", "histories", "thickness", "profiles"] {
        let p = dir.join(table);
        if p.exists() {
            std::fs::remove_dir_all(&p).map_err(|e| Error::io(&p, e))?;
        }
    }
    for f in Manifest::find(dir)? {
        std::fs::remove_file(&f).map_err(|e| Error::io(&f, e))?;
    }
    for name in ["replicate_metrics.parquet", "group_summary.parquet", "curves.parquet", store::SUMMARY_FILE] {
        let p = dir.join(name);
        if p.exists() {
            std::fs::remove_file(&p).map_err(|e| Error::io(&p, e))?;
        }
    }
    Ok(())
}

/// Runs a study (or one shard of it) into `opts.out_dir`. `on_group` is called after each
/// finished group with its realization count (for a progress bar).
pub fn run_study(
    plan: &StudyPlan,
    study_bytes: &[u8],
    influences: &dyn InfluenceSource,
    opts: &RunOptions,
    on_group: &(dyn Fn(u64) + Sync),
) -> Result<RunReport> {
    let dir = &opts.out_dir;
    if let Some(s) = opts.shard {
        if s.count == 0 || s.index >= s.count {
            return Err(Error::input("command line", "--shard", format!("shard {}/{} does not exist", s.index, s.count), Some("use i/n with 0 ≤ i < n")));
        }
    }
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))?;
    let manifest_path = dir.join(Manifest::file_name(opts.shard));
    let fresh = Manifest::new(&plan.name, plan.seed, study_bytes, plan::realization_count(plan), opts.shard);
    let mut manifest = if opts.resume && manifest_path.exists() {
        let old = Manifest::load(&manifest_path)?;
        fresh.check_compatible(&old, &manifest_path)?;
        old
    } else {
        // Refuse to mix studies in one directory; restart this study's run otherwise.
        for other in Manifest::find(dir)? {
            let m = Manifest::load(&other)?;
            if m.study != plan.name {
                return Err(Error::input(
                    dir.display().to_string(),
                    "--out",
                    format!("holds results of study {:?} ({}), not {:?}", m.study, other.display(), plan.name),
                    Some("choose another --out directory"),
                ));
            }
        }
        if opts.shard.is_none() {
            clear_previous(dir)?;
        } else if manifest_path.exists() {
            std::fs::remove_file(&manifest_path).map_err(|e| Error::io(&manifest_path, e))?;
        }
        fresh
    };
    manifest.complete = false;
    manifest.threads = Some(opts.threads.unwrap_or_else(rayon::current_num_threads) as u32);
    manifest.updated_unix_s = now_unix_s();
    manifest.save(&manifest_path)?;

    let mine = shard_groups(plan, opts.shard);
    let mut todo = Vec::new();
    let mut skipped = 0u64;
    for &g in &mine {
        // A finished chunk is reused only if all its files are intact; a corrupted or truncated
        // part is recomputed, never aggregated.
        match manifest.verify_chunk(dir, g) {
            Ok(true) => skipped += 1,
            Ok(false) | Err(_) => todo.push(g),
        }
    }
    for &g in &todo {
        manifest.chunks.retain(|c| c.chunk != g);
    }
    let per_group = plan.cases.len() as u64;
    for _ in 0..skipped {
        on_group(per_group);
    }

    let manifest = Mutex::new(manifest);
    let failed = Mutex::new(Vec::new());
    let work = || -> Result<()> {
        todo.par_iter().try_for_each(|&g| -> Result<()> {
            let group = plan::group(plan, g);
            let out = run_group(plan, &group, influences, opts.profile_replicates);
            let record = write_group(dir, plan, &group, &out)?;
            {
                let mut m = manifest.lock().expect("manifest lock");
                m.add_chunk(record);
                m.updated_unix_s = now_unix_s();
                m.save(&manifest_path)?;
            }
            failed.lock().expect("failure list").extend(out.failed);
            on_group(per_group);
            Ok(())
        })
    };
    match opts.threads {
        Some(n) => rayon::ThreadPoolBuilder::new()
            .num_threads(n.max(1))
            .build()
            .map_err(|e| Error::numerical("thread pool", e.to_string()))?
            .install(work)?,
        None => work()?,
    }
    let mut manifest = manifest.into_inner().expect("manifest lock");
    let mut failed = failed.into_inner().expect("failure list");
    failed.sort();

    let mut report = RunReport {
        realizations: mine.len() as u64 * per_group,
        groups_run: todo.len() as u64,
        groups_skipped: skipped,
        failed,
        aggregated: false,
    };
    // Failures recorded in reused chunks still count.
    if skipped > 0 {
        report.failed = failures_in_dir(dir, &manifest, &mine)?;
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

/// Failed realizations recorded in the `realizations` parts of the given chunks.
fn failures_in_dir(dir: &Path, manifest: &Manifest, chunks: &[u64]) -> Result<Vec<(String, String)>> {
    let mut out = Vec::new();
    for &g in chunks {
        if manifest.chunk(g).is_some() {
            let rows: Vec<RealizationRow> = store::read_table(&store::part_path(dir, "realizations", g))?;
            for r in rows.into_iter().filter(|r| !r.is_ok()) {
                out.push((r.key().id(), r.error.clone().unwrap_or_default()));
            }
        }
    }
    out.sort();
    Ok(out)
}

/// Reads every finished chunk's `realizations` and `histories` parts in chunk order, computes
/// PLRF/SE per replicate, the group summaries and the replicate bands, and writes
/// `replicate_metrics.parquet`, `group_summary.parquet`, `curves.parquet` and `summary.json`.
pub fn aggregate_dir(plan: &StudyPlan, dir: &Path) -> Result<Vec<FileRecord>> {
    let mut agg = StudyAggregator::new(
        plan.base.criteria.clone(),
        plan.laws.iter().map(|l| (l.l2, l.l1_mm)).collect(),
        plan.fleets.iter().map(|f| f.0.clone()).collect(),
        plan.cases.iter().map(|c| c.name.clone()).collect(),
    )?;
    for g in 0..plan::group_count(plan) {
        let rpath = store::part_path(dir, "realizations", g);
        let hpath = store::part_path(dir, "histories", g);
        let reals: Vec<RealizationRow> = store::read_table(&rpath)?;
        let hist: Vec<HistoryRow> = store::read_table(&hpath)?;
        for (key, h) in HistoryRow::into_histories(&hist) {
            agg.add_history(&key, &h)?;
        }
        for r in reals.iter().filter(|r| !r.is_ok()) {
            agg.add_failed(&r.key())?;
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
/// and together cover every group with intact files, aggregates, and writes `manifest.json`.
pub fn merge(plan: &StudyPlan, study_bytes: &[u8], dir: &Path) -> Result<StudySummary> {
    let expected = Manifest::new(&plan.name, plan.seed, study_bytes, plan::realization_count(plan), None);
    let paths = Manifest::find(dir)?;
    if paths.is_empty() {
        return Err(Error::input(dir.display().to_string(), "manifest", "no manifest found", Some("point `merge` at the --out directory of the shards")));
    }
    let mut merged = expected.clone();
    for p in &paths {
        let m = Manifest::load(p)?;
        expected.check_compatible(&m, p)?;
        for c in m.chunks {
            merged.add_chunk(c);
        }
    }
    let missing: Vec<u64> = (0..plan::group_count(plan)).filter(|&g| merged.chunk(g).is_none()).collect();
    if !missing.is_empty() {
        return Err(Error::input(
            dir.display().to_string(),
            "shards",
            format!("{} of {} groups are not finished (first missing: {})", missing.len(), plan::group_count(plan), missing[0]),
            Some("run the missing shards (or rerun them with --resume) before merging"),
        ));
    }
    for g in 0..plan::group_count(plan) {
        merged.verify_chunk(dir, g)?;
    }
    merged.outputs = aggregate_dir(plan, dir)?;
    merged.complete = true;
    merged.updated_unix_s = now_unix_s();
    merged.save(&dir.join(store::MANIFEST_FILE))?;
    let text = std::fs::read_to_string(dir.join(store::SUMMARY_FILE)).map_err(|e| Error::io(dir.join(store::SUMMARY_FILE), e))?;
    serde_json::from_str(&text).map_err(|e| Error::numerical("summary.json", e.to_string()))
}
