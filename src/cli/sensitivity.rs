//! Sensitivity studies from the command line: `wlppm run`, `plan` and `merge` on a study file
//! with a `[sensitivity]` table, and `wlppm plan --factors`.

use std::path::{Path, PathBuf};
use std::time::Instant;

use super::progress::Progress;
use super::study::{parse_shard, study_copy_name, threads_from, MergeArgs, RunArgs};
use super::{Verbosity, EXIT_ERROR, EXIT_OK};
use wlppm::sensitivity::factors::PAPER_L2;
use wlppm::sensitivity::study::{self as sens, SensitivityStudy};
use wlppm::study::spec::{self, FieldKind};

/// The unit of a field from its name's suffix (the study file's convention).
fn unit_of(path: &str) -> &'static str {
    const SUFFIXES: &[(&str, &str)] = &[
        ("_mm_per_m", "mm/m"),
        ("_ns_per_m", "N·s/m"),
        ("_n_per_m", "N/m"),
        ("_m_per_s", "m/s"),
        ("_c2_per_h", "°C²/h"),
        ("_mm", "mm"),
        ("_m", "m"),
        ("_mpa", "MPa"),
        ("_percent", "%"),
        ("_kg", "kg"),
        ("_c", "°C"),
        ("_passes", "passes"),
    ];
    let leaf = path.rsplit('.').next().unwrap_or(path);
    SUFFIXES.iter().find(|(s, _)| leaf.ends_with(s)).map_or("", |(_, u)| u)
}

/// `wlppm plan --factors`.
pub fn list_factors() -> anyhow::Result<i32> {
    println!("{:<66}  {:<8}  {:<34}  default", "path", "unit", "kind");
    for (path, kind, default) in spec::leaf_fields() {
        let k = match kind {
            FieldKind::Number => "number".to_owned(),
            FieldKind::Integer { .. } => "whole number".to_owned(),
            FieldKind::Bool => "true / false".to_owned(),
            FieldKind::Choice(o) => o.join(" | "),
            FieldKind::Text => continue,
        };
        let d = match default {
            Some(serde_json::Value::String(s)) => format!("{s:?}"),
            Some(v) => v.to_string(),
            None => "(required, or set by the file)".to_owned(),
        };
        println!("{path:<66}  {:<8}  {k:<34}  {d}", unit_of(&path));
    }
    println!("{PAPER_L2:<66}  {:<8}  {:<34}  (virtual: L2 of Eq 15, L1 by the paper's rule)", "", "number");
    println!("\n[*] reaches every entry of an array, [i] one; `scale = true` multiplies the file's value.");
    Ok(EXIT_OK)
}

fn load(path: &Path) -> anyhow::Result<Option<(SensitivityStudy, Vec<u8>)>> {
    // A history-matching study has a [sensitivity] table too; src/cli/matching.rs takes it.
    let is =
        |text: &str, path: &Path| sens::is_sensitivity(text, path) && !wlppm::matching::study::is_matching(text, path);
    super::study::load_kind(path, is, sens::load)
}

/// `wlppm plan` of a sensitivity study: the design points and their factor values.
/// `wlppm plan --estimate` of a sensitivity study: calibrates its base point (point 0) and scales
/// to every point. Points differ in cost (a thicker asphalt layer lives longer; a factor on the
/// structure needs its own influence tables), so this is an order of magnitude, not a promise.
pub fn estimate_if_sensitivity(path: &Path, threads: Option<usize>) -> anyhow::Result<Option<i32>> {
    let Some((s, _)) = load(path)? else { return Ok(None) };
    let threads = super::study::threads_from(threads).unwrap_or_else(rayon::current_num_threads).max(1);
    let base = &s.plans[0];
    println!("calibration of sensitivity study {} at design point 0 (one core):", s.name);
    let c = super::study::calibrate(base)?;
    let points = s.points() as f64;
    let core_s = c.core_s(base.replicates) * points;
    println!(
        "estimate: {} points × {} realizations ≈ {:.3} core-hours; wall ≈ {} on {threads} thread(s), plus \
         {} influence-table builds (one per distinct structure, ≈ {:.1} s each)",
        s.points(),
        wlppm::study::plan::realization_count(base),
        core_s / 3600.0,
        super::study::human_duration(core_s / threads as f64),
        sens::table_sets(&s),
        c.tables_s
    );
    Ok(Some(EXIT_OK))
}

pub fn plan_if_sensitivity(path: &Path, json: bool, _v: Verbosity) -> anyhow::Result<Option<i32>> {
    let Some((s, _)) = load(path)? else { return Ok(None) };
    if json {
        for p in 0..s.points() {
            println!("{}", serde_json::json!({"point": p, "values": s.values_json(p)}));
        }
        return Ok(Some(EXIT_OK));
    }
    println!(
        "sensitivity study {} (design {}, seed {}): {} points, {} realizations",
        s.name,
        s.spec.design.map_or("?", |d| d.name()),
        s.design_seed,
        s.points(),
        s.realizations()
    );
    let names: Vec<&str> = s.factors.iter().map(|f| f.name.as_str()).collect();
    println!("{:>6}  {}", "point", names.join("  "));
    for (p, vals) in s.values.iter().enumerate() {
        let v: Vec<String> = vals.iter().map(wlppm::sensitivity::factors::text).collect();
        println!("{p:>6}  {}", v.join("  "));
    }
    Ok(Some(EXIT_OK))
}

/// The analysis' warnings on stderr (also in report.md and sensitivity.json), unless quiet.
pub(super) fn print_warnings(warnings: &[String], v: Verbosity) {
    if v == Verbosity::Quiet {
        return;
    }
    const SHOWN: usize = 12;
    for w in warnings.iter().take(SHOWN) {
        eprintln!("warning: {w}");
    }
    if warnings.len() > SHOWN {
        eprintln!("warning: … and {} more (report.md and sensitivity.json list them all)", warnings.len() - SHOWN);
    }
}

/// Where a sensitivity run writes: `out` itself, or — over earlier results, without
/// `--resume` — a staging directory beside it that replaces `out` in one step once the run is
/// analysed (as for a plain study: `wlppm::study::destination`); `--resume` continues a staged
/// run if there is one. The top directory is locked for the whole run.
pub(super) struct SensitivityDestination {
    out: PathBuf,
    pub(super) staging: Option<PathBuf>,
    _locks: Vec<wlppm::store::lock::DirLock>,
}

impl SensitivityDestination {
    pub(super) fn open(out: &Path, resume: bool, shard: Option<wlppm::store::Shard>) -> anyhow::Result<Self> {
        use wlppm::store::{lock, staging};
        let sharded = shard.is_some();
        staging::recover_interrupted_exchange(out)?;
        let staged = staging::staging_path(out)?;
        if sharded && !resume && sens::holds_finished(out) {
            return Err(wlppm::Error::input(
                out.display().to_string(),
                "--out",
                "holds a finished sensitivity study (sensitivity.json): a shard would overwrite it point by point",
                Some("give the shards a new --out directory, or add --resume to keep the finished chunks"),
            )
            .into());
        }
        let stage = !sharded && ((resume && staged.is_dir()) || (!resume && sens::holds_results(out)));
        std::fs::create_dir_all(out).map_err(|e| wlppm::Error::io(out, e))?;
        // The shards of a run share the top directory, a whole run holds it alone (as for a plain
        // study's directory, `wlppm::store::lock`).
        let role = shard.map_or(lock::LockRole::Whole, lock::LockRole::Shard);
        let mut locks = vec![lock::lock_dir(out, role)?];
        if !stage {
            return Ok(SensitivityDestination { out: out.to_path_buf(), staging: None, _locks: locks });
        }
        if !resume {
            staging::remove_tree(&staged)?;
        }
        std::fs::create_dir_all(&staged).map_err(|e| wlppm::Error::io(&staged, e))?;
        locks.push(lock::lock_dir(&staged, lock::LockRole::Whole)?);
        Ok(SensitivityDestination { out: out.to_path_buf(), staging: Some(staged), _locks: locks })
    }

    pub(super) fn write_dir(&self) -> &Path {
        self.staging.as_deref().unwrap_or(&self.out)
    }

    pub(super) fn commit(&self) -> anyhow::Result<()> {
        if let Some(staged) = &self.staging {
            wlppm::store::staging::exchange(staged, &self.out)?;
            wlppm::store::staging::remove_tree(staged)?;
        }
        Ok(())
    }
}

/// `wlppm run` of a sensitivity study.
pub fn run_if_sensitivity(args: &RunArgs, v: Verbosity) -> anyhow::Result<Option<i32>> {
    let Some((s, bytes)) = load(&args.study)? else { return Ok(None) };
    let interrupt = super::interrupt::Interrupt::install();
    let shard = args.shard.as_deref().map(parse_shard).transpose()?;
    let out = args.out.clone().unwrap_or_else(|| s.output_dir.clone());
    let threads = threads_from(args.threads);
    let staged = wlppm::store::staging::staging_path(&out)?;
    let check_dir = if shard.is_none() && args.resume && staged.is_dir() { staged.clone() } else { out.clone() };
    sens::check_out(&s, &check_dir, threads, shard, args.resume)?;
    let total = s.plans.iter().map(|p| wlppm::study::run::shard_realizations(p, shard)).sum();
    let dest = SensitivityDestination::open(&out, args.resume, shard)?;
    let dir = dest.write_dir().to_path_buf();
    if dest.staging.is_some() && v != Verbosity::Quiet {
        eprintln!(
            "{} holds earlier results; they stay in place until this run is complete, then are replaced in one step",
            out.display()
        );
    }
    // `sensitivity.target_halfwidth`: after each analysis, N doubles (the new points only run)
    // until the watched half-widths are narrow enough (src/sensitivity/target.rs).
    let (mut s, mut bytes, mut total, mut resume) = (s, bytes, total, args.resume);
    loop {
        match run_round(&s, &bytes, args, &out, &dir, (threads, shard, resume, total), &interrupt, &dest, v)? {
            Round::Stopped(code) => return Ok(Some(code)),
            Round::Failed => return Ok(Some(EXIT_ERROR)),
            Round::Done if shard.is_some() => break,
            Round::Done => {}
        }
        let Some(next) = extension(&s, &dir, v)? else { break };
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let text = wlppm::sensitivity::target::with_samples(&text, &args.study, next)?;
        s = sens::load(&text, &args.study)?;
        bytes = text.into_bytes();
        total = s.plans.iter().map(|p| wlppm::study::run::shard_realizations(p, None)).sum();
        resume = true;
    }
    dest.commit()?;
    if shard.is_some() && v != Verbosity::Quiet {
        eprintln!("shard done; when every shard has finished, run `wlppm merge {}`", out.display());
    }
    Ok(Some(EXIT_OK))
}

enum Round {
    Done,
    Failed,
    Stopped(i32),
}

/// One run of every point of `s` into `dir` and its analysis (`wlppm run` of a sensitivity
/// study; several with `sensitivity.target_halfwidth`).
#[allow(clippy::too_many_arguments)]
fn run_round(
    s: &SensitivityStudy,
    bytes: &[u8],
    args: &RunArgs,
    out: &Path,
    dir: &Path,
    (threads, shard, resume, total): (Option<usize>, Option<wlppm::store::Shard>, bool, u64),
    interrupt: &super::interrupt::Interrupt,
    dest: &SensitivityDestination,
    v: Verbosity,
) -> anyhow::Result<Round> {
    let bar = Progress::new(&s.name, total, v);
    let t0 = Instant::now();
    wlppm::store::write_atomic(&dir.join(study_copy_name(&args.study)), bytes)?;
    let finished = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let announcer = (v != Verbosity::Quiet).then(|| interrupt.announce(&s.name, finished.clone()));
    let report =
        sens::run(s, dir, threads, shard, resume, Some(interrupt.any.clone()), &|n, reused| bar.on_group(n, reused));
    finished.store(true, std::sync::atomic::Ordering::SeqCst);
    if let Some(a) = announcer {
        let _ = a.join();
    }
    let report = report?;
    bar.finish_and_clear();
    let wall = t0.elapsed().as_secs_f64();
    if report.interrupted {
        let done: u64 = report.runs.iter().map(|r| r.realizations_run + r.realizations_skipped).sum();
        let kept = if dest.staging.is_some() {
            format!("; the earlier results in {} are untouched", out.display())
        } else {
            String::new()
        };
        eprintln!(
            "{}: {} after {done} of {total} realizations ({wall:.1} s); the finished ones are kept{kept}. Resume with: {}",
            s.name,
            interrupt.name(),
            super::study::resume_command(args, out)
        );
        return Ok(Round::Stopped(interrupt.exit_code()));
    }
    let failed: Vec<&(String, String)> = report.runs.iter().flat_map(|r| r.failed.iter()).collect();
    let computed: u64 = report.runs.iter().map(|r| r.realizations_run).sum();
    if v != Verbosity::Quiet {
        eprintln!(
            "{}: {} design points, {} realizations ({computed} computed) in {wall:.1} s — {:.1} realizations/s; \
             influence tables: {} structures built in {:.2} s ({:.1} % of the wall time); results in {}",
            s.name,
            s.points(),
            s.realizations(),
            computed as f64 / report.run_s.max(1e-9),
            report.tables.0,
            report.tables.1,
            100.0 * report.tables.1 / wall.max(1e-9),
            out.display()
        );
    }
    for (id, msg) in &failed {
        eprintln!("error: realization {id} failed: {msg}");
    }
    print_warnings(&report.warnings, v);
    if !failed.is_empty() {
        dest.commit()?;
        return Ok(Round::Failed);
    }
    Ok(Round::Done)
}

/// The N a `sensitivity.target_halfwidth` study runs next: `None` once the watched indices are
/// narrow enough, the study is sharded, or `max_samples` is reached (then a warning says so).
fn extension(s: &SensitivityStudy, dir: &Path, v: Verbosity) -> anyhow::Result<Option<usize>> {
    use wlppm::sensitivity::target;
    let Some(w) = target::Watch::of(&s.spec, &s.plans[0].base.criteria.reference_case) else { return Ok(None) };
    let n = w.samples;
    let status = w.status_in(dir)?;
    let line = w.describe(status.as_ref());
    if status.as_ref().is_some_and(|st| st.met) {
        if v != Verbosity::Quiet {
            eprintln!("{}: target reached at N = {n}: {line}", s.name);
        }
        return Ok(None);
    }
    match target::next_samples(&s.spec) {
        Some(next) => {
            if v != Verbosity::Quiet {
                eprintln!("{}: at N = {n}, {line}; doubling to N = {next} (only the new points run)", s.name);
            }
            Ok(Some(next))
        }
        None => {
            if v != Verbosity::Quiet {
                eprintln!(
                    "warning: {}: sensitivity.target_halfwidth not reached at max_samples = {n}: {line}; raise max_samples and run with --resume",
                    s.name
                );
            }
            Ok(None)
        }
    }
}

/// `wlppm merge` of a sensitivity results directory.
pub fn merge_if_sensitivity(args: &MergeArgs, v: Verbosity) -> anyhow::Result<Option<i32>> {
    if !args.dir.join("points").is_dir() {
        return Ok(None);
    }
    let path = match &args.study {
        Some(p) => p.clone(),
        None => ["study.toml", "study.json"]
            .iter()
            .map(|n| args.dir.join(n))
            .find(|p| p.exists())
            .unwrap_or_else(|| args.dir.join("study.toml")),
    };
    let Some((s, _)) = load(&path)? else { return Ok(None) };
    // No shard may still be writing, and no second merge.
    let _lock = wlppm::store::lock::lock_dir(&args.dir, wlppm::store::lock::LockRole::Merge)?;
    let warnings = sens::merge(&s, &args.dir)?;
    print_warnings(&warnings, v);
    if v != Verbosity::Quiet {
        eprintln!("merged {} design points of {} into {}", s.points(), s.name, args.dir.display());
    }
    Ok(Some(EXIT_OK))
}
